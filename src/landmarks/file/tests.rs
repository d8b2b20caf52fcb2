//! Loading, validation, saving, merging and photo checks of landmark files, driven mostly
//! by one-field edits of the example in `docs/formats.md`.

use super::photo::SHORT_HASH_DIGITS;
use super::*;
use crate::geometry::Side;
use crate::landmarks::scheme::{Lateral, Midline};

/// The example of `docs/formats.md`, verbatim.
const SPEC_EXAMPLE: &str = include_str!("../../../tests/data/landmarks/spec-example.json");

const PRONASALE: LandmarkId = LandmarkId::Midline(Midline::Pronasale);
const LEFT_EXOCANTHION: LandmarkId = LandmarkId::Lateral(Side::Left, Lateral::Exocanthion);

fn parse(text: &str) -> Result<LandmarkFile> {
    LandmarkFile::from_json_str(text, Path::new("s001/landmarks.json"))
}

/// The refusal message for the spec example with `from` replaced by `to`.
fn refusal(from: &str, to: &str) -> String {
    assert!(SPEC_EXAMPLE.contains(from), "{from}");
    let text = SPEC_EXAMPLE.replacen(from, to, 1);
    let err = parse(&text).expect_err(&text).to_string();
    assert!(err.starts_with("s001/landmarks.json: "), "{err}");
    assert!(!err.contains('\n'), "one line: {err}");
    err
}

fn assert_contains(haystack: &str, needles: &[&str]) {
    for n in needles {
        assert!(haystack.contains(n), "'{n}' not in: {haystack}");
    }
}

fn views(width: u32, height: u32) -> Views {
    Views::new(
        Some(ViewInfo::new("front.png", width, height, None, None)),
        Some(ViewInfo::new(
            "side.png",
            width,
            height,
            None,
            Some(Facing::Left),
        )),
    )
}

#[test]
fn the_spec_example_loads_with_every_field_in_place() {
    let f = parse(SPEC_EXAMPLE).unwrap();
    assert_eq!(f.subject, "s001");
    assert!(f.has_view(View::Front) && f.has_view(View::Side));
    assert_eq!(f.facing(), Facing::Left);
    assert_eq!(f.view(View::Front).unwrap().width, 1024);
    assert_eq!(
        f.seen(PRONASALE, View::Front),
        Some(PixelPoint::new(512.4, 700.1))
    );
    match f.observation(PRONASALE, View::Front) {
        Some(Observation::Seen(s)) => {
            assert_eq!(s.source, Source::Auto);
            assert_eq!(s.confidence, Some(0.93));
        }
        other => panic!("{other:?}"),
    }
    assert_eq!(
        f.observation(PRONASALE, View::Side)
            .map(Observation::source),
        Some(Source::Manual)
    );
    assert_eq!(
        f.observation(LEFT_EXOCANTHION, View::Side),
        Some(&Observation::hidden(Source::Auto))
    );
    assert_eq!(f.seen(LEFT_EXOCANTHION, View::Side), None);
    assert_eq!(
        f.observation(LandmarkId::Midline(Midline::Menton), View::Front),
        None
    );
}

#[test]
fn load_save_load_save_is_byte_identical() {
    let dir = tempfile::tempdir().unwrap();
    let (a, b) = (dir.path().join("a.json"), dir.path().join("b.json"));
    std::fs::write(&a, SPEC_EXAMPLE).unwrap();
    let first = LandmarkFile::load(&a).unwrap();
    first.save(&b).unwrap();
    let second = LandmarkFile::load(&b).unwrap();
    assert_eq!(first, second);
    second.save(&a).unwrap();
    assert_eq!(std::fs::read(&a).unwrap(), std::fs::read(&b).unwrap());
}

#[test]
fn saved_points_follow_the_scheme_order_not_the_file_order() {
    let text = SPEC_EXAMPLE.replace("\"pronasale\"", "\"nasion\"");
    let f = parse(&text).unwrap();
    let out = serde_json::to_string_pretty(&f).unwrap();
    let nasion = out.find("\"nasion\"").unwrap();
    let exo = out.find("\"left.exocanthion\"").unwrap();
    assert!(nasion < exo, "midline before left: {out}");
}

#[test]
fn coordinates_keep_full_precision_through_a_round_trip() {
    // Values whose shortest decimal has 17 digits need a correctly rounded parser.
    let mut state: u64 = 0x9e37_79b9_7f4a_7c15;
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("l.json");
    let mut f = parse(SPEC_EXAMPLE).unwrap();
    let mut written = Vec::new();
    for id in LandmarkId::all() {
        // A 64-bit LCG (Knuth's MMIX constants): deterministic coordinates.
        state = state
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        let x = (state >> 11) as f64 / (1u64 << 53) as f64 * 1024.0;
        let y = (state & 0xffff_ffff) as f64 / f64::from(u32::MAX) * 1280.0;
        f.set(id, View::Front, Observation::manual(PixelPoint::new(x, y)));
        written.push((id, x, y));
    }
    f.save(&path).unwrap();
    let back = LandmarkFile::load(&path).unwrap();
    for (id, x, y) in written {
        let p = back.seen(id, View::Front).unwrap();
        assert_eq!(
            (p.x.to_bits(), p.y.to_bits()),
            (x.to_bits(), y.to_bits()),
            "{id}"
        );
    }
}

#[test]
fn save_leaves_only_the_finished_file_in_the_directory() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("landmarks.json");
    parse(SPEC_EXAMPLE).unwrap().save(&path).unwrap();
    let names: Vec<_> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(names, vec![std::ffi::OsString::from("landmarks.json")]);
}

#[test]
fn an_unknown_id_is_refused_with_the_closest_known_id() {
    let err = refusal("\"pronasale\"", "\"pronasal\"");
    assert_contains(
        &err,
        &["unknown point id 'pronasal'", "did you mean 'pronasale'"],
    );
    let err = refusal("\"left.exocanthion\"", "\"left_exocanthion\"");
    assert_contains(&err, &["did you mean 'left.exocanthion'"]);
}

#[test]
fn a_literal_nan_is_named_with_its_point_view_and_axis() {
    let err = refusal("\"x\": 512.4", "\"x\": NaN");
    assert_contains(&err, &["point 'pronasale' front: x is NaN"]);
}

#[test]
fn infinite_and_overflowing_coordinates_are_named() {
    let err = refusal("\"y\": 702.5", "\"y\": -Infinity");
    assert_contains(&err, &["point 'pronasale' side: y is negative infinite"]);
    let err = refusal("\"x\": 590.2", "\"x\": 1e400");
    assert_contains(&err, &["point 'left.exocanthion' front: x is infinite"]);
}

#[test]
fn a_coordinate_that_is_not_a_number_is_named() {
    let err = refusal("\"x\": 512.4", "\"x\": \"512.4\"");
    assert_contains(
        &err,
        &["point 'pronasale' front: x is the string \"512.4\""],
    );
    let err = refusal("\"x\": 512.4", "\"x\": null");
    assert_contains(&err, &["point 'pronasale' front: x is null"]);
}

#[test]
fn a_syntax_error_gives_line_column_and_the_enclosing_point() {
    let err = refusal("\"y\": 702.5,", "\"y\": 702.5");
    assert_contains(
        &err,
        &["not valid JSON", "line 11", "point 'pronasale' side"],
    );
}

#[test]
fn a_syntax_error_after_a_nan_still_gives_the_original_column() {
    let text = "{\"a\": NaN, \"b\" 1}";
    let err = parse(text).unwrap_err().to_string();
    let column = text.find("1}").unwrap() + 1;
    assert_contains(&err, &[&format!("line 1 column {column}")]);
}

#[test]
fn coordinates_off_the_image_are_refused() {
    let err = refusal("\"x\": 512.4", "\"x\": 1024.5");
    assert_contains(
        &err,
        &["point 'pronasale' front: x = 1024.5 is off the image"],
    );
    let err = refusal("\"y\": 560.8", "\"y\": -0.5");
    assert_contains(
        &err,
        &["point 'left.exocanthion' front: y = -0.5 is off the image"],
    );
}

#[test]
fn coordinates_on_the_image_border_are_accepted() {
    let text = SPEC_EXAMPLE
        .replacen("\"x\": 512.4", "\"x\": 1024", 1)
        .replacen("\"y\": 700.1", "\"y\": 0", 1);
    assert_eq!(
        parse(&text).unwrap().seen(PRONASALE, View::Front),
        Some(PixelPoint::new(1024.0, 0.0))
    );
}

#[test]
fn a_confidence_outside_the_unit_interval_is_refused() {
    let err = refusal("0.93", "1.5");
    assert_contains(
        &err,
        &["point 'pronasale' front: confidence = 1.5 is outside [0, 1]"],
    );
}

#[test]
fn a_confidence_on_a_manual_point_is_refused() {
    let err = refusal(
        "\"source\": \"manual\"",
        "\"source\": \"manual\", \"confidence\": 0.5",
    );
    assert_contains(
        &err,
        &["point 'pronasale' side: confidence is only for auto points"],
    );
}

#[test]
fn a_point_in_an_undeclared_view_is_refused() {
    let text = SPEC_EXAMPLE.replacen(
        r#""side":  {"image": "side.jpg",  "width": 1024, "height": 1280, "sha256": "...",
              "facing": "left"}"#,
        r#""sideways": 1"#,
        1,
    );
    let err = parse(&text).unwrap_err().to_string();
    assert_contains(&err, &["unknown view 'sideways'"]);
    let text = SPEC_EXAMPLE.replacen(
        r#",
    "side":  {"image": "side.jpg",  "width": 1024, "height": 1280, "sha256": "...",
              "facing": "left"}"#,
        "",
        1,
    );
    let err = parse(&text).unwrap_err().to_string();
    assert_contains(
        &err,
        &["point 'pronasale' side: the file declares no side view"],
    );
}

#[test]
fn a_wrong_format_version_or_scheme_is_refused() {
    let err = refusal("\"facefit-landmarks\"", "\"facefit-model\"");
    assert_contains(
        &err,
        &["format is 'facefit-model', expected 'facefit-landmarks'"],
    );
    let err = refusal("\"version\": 1", "\"version\": 2");
    assert_contains(&err, &["version 2 is newer"]);
    let err = refusal("\"version\": 1", "\"version\": \"1\"");
    assert_contains(&err, &["version is the string \"1\", expected 1"]);
    let err = refusal("\"facefit-22\"", "\"ibug-68\"");
    assert_contains(&err, &["scheme is 'ibug-68', expected 'facefit-22'"]);
}

#[test]
fn a_side_view_without_facing_is_refused() {
    let err = refusal(",\n              \"facing\": \"left\"", "");
    assert_contains(&err, &["views.side: 'facing' is missing"]);
    let err = refusal("\"facing\": \"left\"", "\"facing\": \"up\"");
    assert_contains(&err, &["views.side.facing is the string \"up\""]);
}

#[test]
fn a_zero_width_or_height_is_refused() {
    let err = refusal("\"width\": 1024", "\"width\": 0");
    assert_contains(&err, &["views.front.width is 0"]);
    let err = refusal("\"height\": 1280", "\"height\": 12.5");
    assert_contains(&err, &["views.front.height = 12.5 is not a whole number"]);
}

#[test]
fn a_whole_valued_float_size_is_read_as_whole_pixels() {
    let text = SPEC_EXAMPLE.replacen("\"width\": 1024", "\"width\": 1024.0", 1);
    assert_eq!(parse(&text).unwrap().view(View::Front).unwrap().width, 1024);
}

#[test]
fn a_hidden_point_keeps_its_source_and_auto_stays_implicit_as_in_the_spec() {
    let mut f = parse(SPEC_EXAMPLE).unwrap();
    f.set(PRONASALE, View::Side, Observation::hidden(Source::Manual));
    let out = serde_json::to_string(&f).unwrap();
    assert!(
        out.contains(r#""side":{"hidden":true,"source":"manual"}"#),
        "{out}"
    );
    assert!(out.contains(r#""side":{"hidden":true}}"#), "{out}");
    let back = parse(&out).unwrap();
    assert_eq!(
        back.observation(PRONASALE, View::Side),
        Some(&Observation::hidden(Source::Manual))
    );
    assert_eq!(back, f);
}

#[test]
fn text_quoted_from_the_file_keeps_the_message_on_one_line() {
    let err = refusal("\"x\": 512.4", "\"x\": \"line one\\nline two\"");
    assert_contains(&err, &["x is the string \"line one\\nline two\""]);
    let long = "a".repeat(500);
    let err = refusal("\"pronasale\"", &format!("\"{long}\""));
    assert!(err.len() < 200, "{err}");
}

#[test]
fn a_point_given_twice_is_refused_rather_than_silently_dropped() {
    let err = refusal(
        "\"left.exocanthion\": {\"front\"",
        "\"pronasale\": {\"front\"",
    );
    assert_contains(&err, &["point 'pronasale' is given twice", "line 12"]);
}

#[test]
fn a_misspelt_field_in_a_point_is_refused_with_a_suggestion() {
    let err = refusal("\"source\": \"manual\"", "\"sorce\": \"manual\"");
    assert_contains(
        &err,
        &["point 'pronasale' side: unknown field 'sorce'", "'source'"],
    );
}

#[test]
fn a_hidden_point_with_coordinates_is_refused() {
    let err = refusal("{\"hidden\": true}", "{\"hidden\": true, \"x\": 3}");
    assert_contains(
        &err,
        &["point 'left.exocanthion' side: a hidden point has no 'x'"],
    );
}

#[test]
fn unknown_top_level_and_view_fields_are_kept_through_a_save() {
    let text = SPEC_EXAMPLE
        .replacen(
            "\"subject\": \"s001\",",
            "\"subject\": \"s001\", \"mesh\": {\"vertices\": [[1, 2, 3]]},",
            1,
        )
        .replacen(
            "\"facing\": \"left\"",
            "\"facing\": \"left\", \"camera\": \"phone\"",
            1,
        );
    let f = parse(&text).unwrap();
    assert_eq!(f.extra()["mesh"]["vertices"][0][2], 3);
    let out = serde_json::to_string(&f).unwrap();
    let again = parse(&out).unwrap();
    assert_eq!(again.view(View::Side).unwrap().extra()["camera"], "phone");
    assert_eq!(again, f);
}

#[test]
fn an_unknown_top_level_field_close_to_a_known_one_is_taken_for_a_typo() {
    let err = refusal(
        "\"subject\": \"s001\",",
        "\"subject\": \"s001\", \"point\": {},",
    );
    assert_contains(&err, &["unknown field 'point' (did you mean 'points'?)"]);
}

#[test]
fn a_file_built_in_memory_is_validated_like_a_loaded_one() {
    let mut positions = BTreeMap::new();
    positions.insert(PRONASALE, [Some(PixelPoint::new(10.0, 20.0)), None]);
    let ok = LandmarkFile::from_positions("syn", views(64, 64), Source::Truth, &positions);
    assert_eq!(
        ok.unwrap().seen(PRONASALE, View::Front),
        Some(PixelPoint::new(10.0, 20.0))
    );
    positions.insert(
        LEFT_EXOCANTHION,
        [None, Some(PixelPoint::new(f64::NAN, 1.0))],
    );
    let err = LandmarkFile::from_positions("syn", views(64, 64), Source::Truth, &positions)
        .unwrap_err()
        .to_string();
    assert_contains(
        &err,
        &[
            "landmarks of 'syn'",
            "point 'left.exocanthion' side: x is NaN",
        ],
    );
}

#[test]
fn save_refuses_a_file_edited_into_an_invalid_state() {
    let mut f = parse(SPEC_EXAMPLE).unwrap();
    f.set(
        PRONASALE,
        View::Front,
        Observation::auto(PixelPoint::new(1.0, 1.0), 2.0),
    );
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("l.json");
    let err = f.save(&path).unwrap_err().to_string();
    assert_contains(&err, &["refusing to write", "confidence = 2 is outside"]);
    assert!(!path.exists());
}

#[test]
fn merge_keeps_manual_points_byte_identical_and_replaces_auto_ones() {
    let existing = parse(SPEC_EXAMPLE).unwrap();
    let mut proposed = existing.clone();
    proposed.points.clear();
    let moved = PixelPoint::new(100.25, 200.75);
    for view in View::ALL {
        proposed.set(PRONASALE, view, Observation::auto(moved, 0.5));
        proposed.set(LEFT_EXOCANTHION, view, Observation::auto(moved, 0.4));
    }
    let menton = LandmarkId::Midline(Midline::Menton);
    proposed.set(menton, View::Front, Observation::auto(moved, 0.3));
    let merged = existing.merge(&proposed).unwrap();

    let as_json = |f: &LandmarkFile, id, view| {
        serde_json::to_string(f.observation(id, view).unwrap()).unwrap()
    };
    assert_eq!(
        as_json(&merged, PRONASALE, View::Side),
        as_json(&existing, PRONASALE, View::Side),
        "the operator's point"
    );
    assert_eq!(
        as_json(&merged, PRONASALE, View::Side),
        r#"{"x":231.0,"y":702.5,"source":"manual"}"#
    );
    assert_eq!(merged.seen(PRONASALE, View::Front), Some(moved));
    assert_eq!(
        merged.seen(LEFT_EXOCANTHION, View::Side),
        Some(moved),
        "auto hidden replaced"
    );
    assert_eq!(
        merged.seen(menton, View::Front),
        Some(moved),
        "new point added"
    );
    assert_eq!(merged.manual_points().len(), 1);
}

#[test]
fn merge_keeps_points_the_proposal_lacks_and_operator_hidden_points() {
    let mut existing = parse(SPEC_EXAMPLE).unwrap();
    existing.set(
        LEFT_EXOCANTHION,
        View::Side,
        Observation::hidden(Source::Manual),
    );
    let mut proposed = existing.clone();
    proposed.points.clear();
    proposed.set(
        LEFT_EXOCANTHION,
        View::Side,
        Observation::auto(PixelPoint::new(5.0, 5.0), 0.9),
    );
    let merged = existing.merge(&proposed).unwrap();
    assert_eq!(
        merged.observation(LEFT_EXOCANTHION, View::Side),
        Some(&Observation::hidden(Source::Manual))
    );
    assert_eq!(
        merged.seen(PRONASALE, View::Front),
        Some(PixelPoint::new(512.4, 700.1))
    );
}

#[test]
fn merge_refuses_a_proposal_made_on_another_photo() {
    let existing = parse(SPEC_EXAMPLE).unwrap();
    let mut proposed = existing.clone();
    if let Some(front) = proposed.views.front.as_mut() {
        front.sha256 = Some("ab".repeat(32));
    }
    let err = existing.merge(&proposed).unwrap_err().to_string();
    assert_contains(
        &err,
        &["front.jpg", "made for another photo", "abababababab"],
    );
}

#[test]
fn observations_in_a_view_come_in_scheme_order() {
    let f = parse(SPEC_EXAMPLE).unwrap();
    let side: Vec<_> = f
        .observations_in(View::Side)
        .map(|(id, o)| (id, o.source()))
        .collect();
    assert_eq!(
        side,
        vec![
            (PRONASALE, Source::Manual),
            (LEFT_EXOCANTHION, Source::Auto)
        ]
    );
}

#[test]
fn manual_points_lists_only_operator_observations_in_scheme_order() {
    let mut f = parse(SPEC_EXAMPLE).unwrap();
    f.set(
        LEFT_EXOCANTHION,
        View::Front,
        Observation::manual(PixelPoint::new(1.0, 2.0)),
    );
    let listed: Vec<_> = f
        .manual_points()
        .into_iter()
        .map(|(id, v, _)| (id, v))
        .collect();
    assert_eq!(
        listed,
        vec![(PRONASALE, View::Side), (LEFT_EXOCANTHION, View::Front)]
    );
}

fn write_png(path: &Path, width: u32, height: u32, shade: u8) {
    let img = image::RgbImage::from_pixel(width, height, image::Rgb([shade, 0, 0]));
    img.save(path).unwrap();
}

#[test]
fn view_info_for_an_image_reads_its_size_and_hash() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("front.png");
    write_png(&path, 12, 7, 3);
    let info = ViewInfo::for_image(&path, None).unwrap();
    assert_eq!(
        (info.image.as_str(), info.width, info.height),
        ("front.png", 12, 7)
    );
    assert_eq!(
        info.sha256,
        Some(sha256_hex(&std::fs::read(&path).unwrap()))
    );
}

#[test]
fn sha256_hex_matches_the_published_test_vector() {
    // FIPS 180-2 example "abc".
    assert_eq!(
        sha256_hex(b"abc"),
        "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad"
    );
}

#[test]
fn check_images_accepts_the_photos_the_file_was_made_for() {
    let dir = tempfile::tempdir().unwrap();
    write_png(&dir.path().join("front.png"), 16, 16, 1);
    write_png(&dir.path().join("side.png"), 16, 16, 2);
    let v = Views::new(
        Some(ViewInfo::for_image(&dir.path().join("front.png"), None).unwrap()),
        Some(ViewInfo::for_image(&dir.path().join("side.png"), Some(Facing::Right)).unwrap()),
    );
    let f = LandmarkFile::new("s", v, BTreeMap::new()).unwrap();
    f.check_images(dir.path()).unwrap();
    assert_eq!(f.facing(), Facing::Right);
    // Photos that are not there are not checked.
    f.check_images(&dir.path().join("elsewhere")).unwrap();
}

#[test]
fn check_images_refuses_a_photo_with_another_hash_naming_both_hashes() {
    let dir = tempfile::tempdir().unwrap();
    let front = dir.path().join("front.png");
    write_png(&front, 16, 16, 1);
    let info = ViewInfo::for_image(&front, None).unwrap();
    let recorded = info.sha256.clone().unwrap();
    let f = LandmarkFile::new("s", Views::new(Some(info), None), BTreeMap::new()).unwrap();
    write_png(&front, 16, 16, 200);
    let actual = sha256_hex(&std::fs::read(&front).unwrap());
    let err = f.check_images(dir.path()).unwrap_err().to_string();
    assert_contains(
        &err,
        &[
            "front.png",
            "this landmark file was made for another photo",
            &recorded[..SHORT_HASH_DIGITS],
            &actual[..SHORT_HASH_DIGITS],
        ],
    );
}

#[test]
fn check_images_refuses_a_photo_of_another_size() {
    let dir = tempfile::tempdir().unwrap();
    write_png(&dir.path().join("front.png"), 20, 10, 1);
    let f = LandmarkFile::new("s", views(16, 16), BTreeMap::new()).unwrap();
    let err = f.check_images(dir.path()).unwrap_err().to_string();
    assert_contains(
        &err,
        &[
            "made for another photo",
            "16x16 in the landmark file, 20x10",
        ],
    );
}

#[test]
fn a_side_views_facing_confidence_loads_and_saves_back_and_one_off_the_unit_interval_is_refused() {
    let side = r#""facing": "left"}"#;
    let text = SPEC_EXAMPLE.replacen(side, r#""facing": "left", "facing_confidence": 0.55}"#, 1);
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("landmarks.json");
    std::fs::write(&path, &text).unwrap();
    let file = LandmarkFile::load(&path).unwrap();
    assert_eq!(file.view(View::Side).unwrap().facing_confidence, Some(0.55));
    file.save(&path).unwrap();
    assert!(std::fs::read_to_string(&path)
        .unwrap()
        .contains("\"facing_confidence\": 0.55"));
    // Files without it (every older one) still load, and write none back.
    let old = parse(SPEC_EXAMPLE).unwrap();
    assert_eq!(old.view(View::Side).unwrap().facing_confidence, None);
    let err = refusal(side, r#""facing": "left", "facing_confidence": 1.5}"#);
    assert_contains(
        &err,
        &["facing_confidence is 1.5, expected a number in [0, 1]"],
    );
}

#[test]
fn a_side_point_on_the_far_side_of_the_head_is_refused() {
    // The example's side view faces left (it shows the left side): a right alare seen
    // there contradicts it, and a fit of both tears the face.
    let mut f = parse(SPEC_EXAMPLE).unwrap();
    let alare = LandmarkId::Lateral(Side::Right, Lateral::Alare);
    f.set(
        alare,
        View::Side,
        Observation::auto(PixelPoint::new(200.0, 600.0), 0.5),
    );
    let dir = tempfile::tempdir().unwrap();
    let err = f.save(&dir.path().join("l.json")).unwrap_err().to_string();
    assert_contains(
        &err,
        &[
            "right.alare",
            "views.side.facing is 'left'",
            "shows the left side",
        ],
    );
    // Hidden there, it is fine.
    f.set(alare, View::Side, Observation::hidden(Source::Auto));
    f.save(&dir.path().join("l.json")).unwrap();
}

#[test]
fn a_redetection_that_turns_the_side_writes_its_facing_and_drops_the_old_sides_estimates() {
    // The detector first read the profile facing right; the operator placed the nose tip
    // and re-ran it, and it now reads the photo facing left.
    let mut existing = parse(SPEC_EXAMPLE).unwrap();
    let side = |f: &mut LandmarkFile, facing| {
        if let Some(s) = f.views.side.as_mut() {
            s.facing = Some(facing);
        }
    };
    side(&mut existing, Facing::Right);
    existing
        .points
        .retain(|id, _| matches!(id, LandmarkId::Midline(_)));
    let right_alare = LandmarkId::Lateral(Side::Right, Lateral::Alare);
    let left_alare = LandmarkId::Lateral(Side::Left, Lateral::Alare);
    let at = PixelPoint::new(250.0, 650.0);
    existing.set(right_alare, View::Side, Observation::auto(at, 0.6));
    existing.set(right_alare, View::Front, Observation::auto(at, 0.6));
    let mut proposed = existing.clone();
    proposed.points.clear();
    side(&mut proposed, Facing::Left);
    proposed.set(left_alare, View::Side, Observation::auto(at, 0.7));
    let merged = existing.merge(&proposed).unwrap();
    assert_eq!(merged.facing(), Facing::Left);
    assert_eq!(merged.observation(right_alare, View::Side), None);
    assert!(
        merged.observation(right_alare, View::Front).is_some(),
        "the front keeps it"
    );
    assert_eq!(merged.seen(left_alare, View::Side), Some(at));
    assert_eq!(
        merged.observation(PRONASALE, View::Side),
        existing.observation(PRONASALE, View::Side),
        "the operator's point"
    );
    let dir = tempfile::tempdir().unwrap();
    merged.save(&dir.path().join("l.json")).unwrap();
}

#[test]
fn an_operators_facing_is_kept_by_a_redetection_and_saved_back() {
    let mut existing = parse(SPEC_EXAMPLE).unwrap();
    if let Some(s) = existing.views.side.as_mut() {
        s.facing = Some(Facing::Right);
        s.facing_source = Some(Source::Manual);
    }
    existing
        .points
        .retain(|id, _| matches!(id, LandmarkId::Midline(_)));
    let mut proposed = existing.clone();
    if let Some(s) = proposed.views.side.as_mut() {
        s.facing = Some(Facing::Left);
        s.facing_source = None;
        s.facing_confidence = Some(0.6);
    }
    let merged = existing.merge(&proposed).unwrap();
    assert_eq!(merged.facing(), Facing::Right);
    let side = merged.view(View::Side).unwrap();
    assert_eq!(
        (side.facing_source, side.facing_confidence),
        (Some(Source::Manual), None)
    );
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("l.json");
    merged.save(&path).unwrap();
    assert!(std::fs::read_to_string(&path)
        .unwrap()
        .contains("\"facing_source\": \"manual\""));
    assert_eq!(LandmarkFile::load(&path).unwrap(), merged);
    let err = refusal(
        r#""facing": "left"}"#,
        r#""facing": "left", "facing_source": "truth"}"#,
    );
    assert_contains(&err, &["facing_source is the string \"truth\""]);
}

#[test]
fn turning_the_side_round_renames_the_operators_side_points_and_drops_the_estimates() {
    // The example's side faces left: the detector read it so, the operator disagrees.
    let mut f = parse(SPEC_EXAMPLE).unwrap();
    let left_alare = LandmarkId::Lateral(Side::Left, Lateral::Alare);
    let left_cheilion = LandmarkId::Lateral(Side::Left, Lateral::Cheilion);
    let placed = PixelPoint::new(240.0, 640.0);
    f.set(left_alare, View::Side, Observation::manual(placed));
    f.set(left_cheilion, View::Side, Observation::auto(placed, 0.4));
    f.set(left_cheilion, View::Front, Observation::auto(placed, 0.4));
    let flipped = f.flip_facing().unwrap();
    assert_eq!(flipped.facing(), Facing::Right);
    assert_eq!(
        flipped.view(View::Side).unwrap().facing_source,
        Some(Source::Manual)
    );
    assert_eq!(
        flipped.observation(left_alare.mirrored(), View::Side),
        Some(&Observation::manual(placed))
    );
    assert_eq!(flipped.observation(left_alare, View::Side), None);
    assert_eq!(flipped.observation(left_cheilion, View::Side), None);
    assert!(flipped.observation(left_cheilion, View::Front).is_some());
    assert_eq!(
        flipped.observation(PRONASALE, View::Side),
        f.observation(PRONASALE, View::Side)
    );
    let dir = tempfile::tempdir().unwrap();
    flipped.save(&dir.path().join("l.json")).unwrap();
    assert_eq!(flipped.flip_facing().unwrap().facing(), Facing::Left);
}
