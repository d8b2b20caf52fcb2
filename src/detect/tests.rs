//! Whole-photo detection on synthetic subjects and the bundled sample: working copies,
//! face search retries, turned readings, glasses, side readings.

use super::front::face;
use super::front::photo::{confirmed, faces_in};
use super::front::roll;
use super::pipeline::image_name;
use super::*;
use crate::error::Error;
use crate::geometry::View;

#[test]
fn a_large_photo_is_reduced_to_the_working_size_and_maps_back() {
    let img = RgbImage::new(3000, 2000);
    let (small, f) = working_copy(&img, 800);
    assert_eq!(small.dimensions(), (800, 533));
    assert!((f * 800.0 - 3000.0).abs() < 3.0);
    let (same, one) = working_copy(&RgbImage::new(300, 400), 800);
    assert_eq!((same.dimensions(), one), ((300, 400), 1.0));
}

#[test]
fn a_photo_in_a_sibling_folder_is_named_relative_to_the_landmark_file() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::create_dir_all(dir.path().join("photos")).unwrap();
    std::fs::create_dir_all(dir.path().join("out")).unwrap();
    let photo = dir.path().join("photos/front.jpg");
    std::fs::write(&photo, b"x").unwrap();
    let name = image_name(&photo, &dir.path().join("out/landmarks.json"));
    assert_eq!(name, "../photos/front.jpg");
}

#[test]
fn a_profile_reading_whose_face_leaves_the_photo_loses_to_the_whole_face() {
    // Synth hard seed 20261223, subject 119: a profile against a grey-to-dark-red
    // gradient. The reading facing the wrong way took the shoulder for the nose and put
    // the chin below the frame (side NME 1.23); counting only the part of the face that
    // is inside the photo, the true reading wins.
    let e = side_tip_error(crate::synth::Preset::Hard, 20261223, 119);
    assert!(e < TIP_TOLERANCE_PX, "{e}");
}

#[test]
fn a_head_touching_the_photos_edge_does_not_flood_the_face_as_backdrop() {
    // Synth hard seed 20261227, subject 25: the hair and the neck touch the photo's
    // back edge over a seventh of its border, which raised the backdrop's spread tenfold
    // (threshold 86 levels); the face was flooded as backdrop and the profile read
    // from the back of the head (side NME 1.04).
    let e = side_tip_error(crate::synth::Preset::Hard, 20261227, 25);
    assert!(e < TIP_TOLERANCE_PX, "{e}");
}

#[test]
fn a_head_whose_hair_runs_off_the_top_and_back_is_read_from_the_backdrop_ahead_of_it() {
    // Synth hard seed 20261231, subject 70: a large head, its hair running off the top
    // and the back edge (over two fifths of the border). Fitted to the whole border the
    // backdrop took in the hair, its spread rose to 73 levels, and the face was flooded
    // as backdrop (side NME 1.20); learnt ahead of the face, the profile is whole.
    // Clean seed 20261231, subject 192, is the same (side NME 1.27 before).
    for (preset, seed, index) in [
        (crate::synth::Preset::Hard, 20261231, 70),
        (crate::synth::Preset::Clean, 20261231, 192),
    ] {
        let e = side_tip_error(preset, seed, index);
        assert!(e < TIP_TOLERANCE_PX, "{seed} {index}: {e}");
    }
}

#[test]
fn a_profile_cropped_through_the_hair_and_behind_the_ear_is_read_facing_its_nose() {
    // Clean seed 1, subject 41, its side photo cut 0.8 face heights (nasion to menton)
    // above the nasion and 1.5 behind the nose tip: hair runs off the top and the back
    // of the head off the far edge. The whole border's reading took the hairline for a
    // profile facing the back (score 0.42, NME 0.74); the backdrop learnt ahead of the
    // face, tried because half the border is head, reads the face.
    let (generic, subject, img) = synth_photo(crate::synth::Preset::Clean, 1, 41, View::Side);
    let truth = |m| match subject.truth.points[&LandmarkId::Midline(m)].get(View::Side) {
        Some(crate::landmarks::file::Observation::Seen(s)) => s.position,
        other => panic!("{other:?}"),
    };
    use crate::landmarks::scheme::Midline;
    let (n, me, tip) = (
        truth(Midline::Nasion),
        truth(Midline::Menton),
        truth(Midline::Pronasale),
    );
    let face = me.y - n.y;
    let (top, right) = ((n.y - 0.8 * face) as u32, (tip.x + 1.5 * face) as u32);
    let cropped = image::imageops::crop_imm(&img, 0, top, right, img.height() - top).to_image();
    let read = |cfg: &DetectConfig| {
        let d = detect_side_photo(
            &cropped,
            Path::new("side.png"),
            &BTreeMap::new(),
            None,
            &generic,
            cfg,
        )
        .unwrap();
        let at = d.position(LandmarkId::Midline(Midline::Pronasale)).unwrap();
        at.distance(PixelPoint::new(tip.x, tip.y - f64::from(top)))
    };
    let e = read(&DetectConfig::default());
    assert!(e < TIP_TOLERANCE_PX, "{e}");
    // Tried only on a weak reading, the profile cascade and the skin along each front
    // still put the face the right way round.
    let mut weak_only = DetectConfig::default();
    weak_only.side.head_on_border = 1.0;
    let e = read(&weak_only);
    assert!(e < TIP_TOLERANCE_PX, "{e}");
    // Without them either, by the silhouette's shape alone, the hairline wins.
    weak_only.side.facing.cascades.clear();
    weak_only.side.facing.skin_weight = 0.0;
    let off = read(&weak_only);
    assert!(off > 10.0 * TIP_TOLERANCE_PX, "{off}");
}

/// Synthesises `seed`'s subject `index` of `preset` and detects its side photo alone;
/// returns the nose tip's error, full-size pixels.
fn side_tip_error(preset: crate::synth::Preset, seed: u64, index: u64) -> f64 {
    let (generic, subject, img) = synth_photo(preset, seed, index, View::Side);
    let d = detect_side_photo(
        &img,
        Path::new("side.png"),
        &BTreeMap::new(),
        None,
        &generic,
        &DetectConfig::default(),
    )
    .unwrap();
    let id = LandmarkId::Midline(crate::landmarks::scheme::Midline::Pronasale);
    let truth = match subject.truth.points[&id].get(View::Side) {
        Some(crate::landmarks::file::Observation::Seen(s)) => s.position,
        other => panic!("{other:?}"),
    };
    match d.points[&id] {
        Finding::Seen { position, .. } => position.distance(truth),
        ref other => panic!("{other:?}"),
    }
}

#[test]
fn a_face_rolled_thirty_degrees_is_read_on_a_turned_copy() {
    // The sample's front turned 30 degrees anticlockwise: upright, no cascade finds the
    // face; turned back by 15 degrees it is read, and its points are the upright
    // photo's turned with it.
    let photo = crate::sample::sample_dir().join("front.png");
    let img = crate::photo::load_photo(&photo).unwrap();
    let generic = crate::model::generic::bundled_generic().unwrap();
    let none = BTreeMap::new();
    let cfg = DetectConfig::default();
    let upright = detect_front_photo(&img, &photo, &none, &generic, &cfg).unwrap();
    let turn = roll::Turn::about_centre(img.width(), img.height(), -30.0);
    let rolled = turn.apply(&img).unwrap();
    let plain = DetectConfig {
        roll: roll::RollConfig::off(),
        ..DetectConfig::default()
    };
    assert!(matches!(
        detect_front_photo(&rolled, &photo, &none, &generic, &plain),
        Err(Error::NoFace(_))
    ));
    let d = detect_front_photo(&rolled, &photo, &none, &generic, &cfg).unwrap();
    let seen = |d: &ViewDetection, id| d.position(id).unwrap();
    let exo = |side| LandmarkId::Lateral(side, crate::landmarks::scheme::Lateral::Exocanthion);
    let iod = seen(&upright, exo(crate::geometry::Side::Left))
        .distance(seen(&upright, exo(crate::geometry::Side::Right)));
    let errors: Vec<f64> = upright
        .seen()
        .map(|(id, p, _)| turn.forward(p).distance(seen(&d, id)) / iod)
        .collect();
    let mean = errors.iter().sum::<f64>() / errors.len() as f64;
    assert!(mean < ROLLED_MEAN_TOLERANCE, "{mean} {errors:?}");
    assert!(
        d.warnings
            .iter()
            .any(|w| w.contains("turned by 15 degrees")),
        "{:?}",
        d.warnings
    );
}

/// How near the upright reading's points a rolled copy's must be on average (iod): the
/// two are different resamplings of the photo (0.003 measured).
const ROLLED_MEAN_TOLERANCE: f64 = 0.02;

#[test]
fn a_mouth_open_over_the_teeth_has_its_stomion_between_the_lips() {
    // The sample's closed mouth opened by a tenth of its eye-corner distance: between
    // the mouth corners everything below the lip line moved down, the gap filled with
    // teeth whose lower edge is in the lower lip's shadow.
    use crate::landmarks::scheme::Midline;
    let photo = crate::sample::sample_dir().join("front.png");
    let (mut img, truth) = sample_front();
    let at = |name: &str| truth[name];
    let iod = at("left.exocanthion").distance(at("right.exocanthion"));
    let (st, li) = (at("stomion"), at("labrale_inferius"));
    let gap = (0.1 * iod).round() as u32;
    let (x0, x1) = (
        at("right.cheilion").x as u32 + 10,
        at("left.cheilion").x as u32 - 10,
    );
    let top = st.y as u32 + 2;
    for x in x0..x1 {
        for y in (top + gap..img.height()).rev() {
            let p = *img.get_pixel(x, y - gap);
            img.put_pixel(x, y, p);
        }
        for y in top..top + gap {
            let shade = if y + 3 >= top + gap {
                [70, 45, 45]
            } else {
                [232, 228, 220]
            };
            img.put_pixel(x, y, image::Rgb(shade));
        }
    }
    let generic = crate::model::generic::bundled_generic().unwrap();
    let d = detect_front_photo(
        &img,
        &photo,
        &BTreeMap::new(),
        &generic,
        &DetectConfig::default(),
    )
    .unwrap();
    let seen = |m| d.position(LandmarkId::Midline(m)).unwrap();
    let open_st = PixelPoint::new(st.x, f64::from(top) + f64::from(gap) / 2.0);
    let open_li = PixelPoint::new(li.x, li.y + f64::from(gap));
    let e_st = seen(Midline::Stomion).distance(open_st) / iod;
    let e_li = seen(Midline::LabraleInferius).distance(open_li) / iod;
    assert!(e_st < OPEN_MOUTH_TOLERANCE, "stomion {e_st}");
    assert!(e_li < OPEN_MOUTH_TOLERANCE, "labrale inferius {e_li}");
}

/// The bundled sample's front photo and its truth's seen front points by name.
fn sample_front() -> (RgbImage, BTreeMap<String, PixelPoint>) {
    let dir = crate::sample::sample_dir();
    let img = crate::photo::load_photo(&dir.join("front.png")).unwrap();
    let truth: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("truth.json")).unwrap()).unwrap();
    let points = truth["points"]
        .as_object()
        .unwrap()
        .iter()
        .filter_map(|(name, p)| {
            let f = &p["front"];
            Some((
                name.clone(),
                PixelPoint::new(f["x"].as_f64()?, f["y"].as_f64()?),
            ))
        })
        .collect();
    (img, points)
}

/// What of a glasses frame [`in_glasses`] paints.
#[derive(Clone, Copy, PartialEq)]
enum Frame {
    /// The two lens rims and a bridge along their tops.
    Rims,
    /// Rims, a bridge and temples leaving the rims' sides a third of the way down
    /// (where a frame's bars meet, a round dark blob).
    RimsAndTemples,
}

/// The sample's front photo in glasses, as [`in_glasses`].
fn sample_in_glasses(frame: Frame) -> (RgbImage, [PixelPoint; 2], f64) {
    let (img, truth) = sample_front();
    in_glasses(img, &truth, frame)
}

/// `seed`'s synthetic subject `index` of `preset` in glasses, as [`in_glasses`].
fn synth_in_glasses(
    preset: crate::synth::Preset,
    seed: u64,
    index: u64,
    frame: Frame,
) -> (RgbImage, [PixelPoint; 2], f64) {
    use crate::landmarks::file::Observation;
    let (_, subject, img) = synth_photo(preset, seed, index, View::Front);
    let truth = subject
        .truth
        .points
        .iter()
        .filter_map(|(id, o)| match o.get(View::Front) {
            Some(Observation::Seen(s)) => Some((id.to_string(), s.position)),
            _ => None,
        })
        .collect();
    in_glasses(img, &truth, frame)
}

/// A front photo with thick dark glasses painted on from its `truth` points (rims
/// 0.045 of the eye-corner distance thick, about 4 mm: acetate frames), the truth's
/// pupils and iod.
fn in_glasses(
    mut img: RgbImage,
    truth: &BTreeMap<String, PixelPoint>,
    frame: Frame,
) -> (RgbImage, [PixelPoint; 2], f64) {
    let at = |name: &str| truth[name];
    let iod = at("left.exocanthion").distance(at("right.exocanthion"));
    let rim = (0.045 * iod).round() as i64;
    let mut paint = |x0: f64, y0: f64, x1: f64, y1: f64| {
        for y in y0.round() as i64..y1.round() as i64 {
            for x in x0.round() as i64..x1.round() as i64 {
                if x >= 0 && y >= 0 && x < i64::from(img.width()) && y < i64::from(img.height()) {
                    img.put_pixel(x as u32, y as u32, image::Rgb([20, 15, 10]));
                }
            }
        }
    };
    let mut lenses = Vec::new();
    for side in ["left", "right"] {
        let (ex, en) = (
            at(&format!("{side}.exocanthion")),
            at(&format!("{side}.endocanthion")),
        );
        let (cx, cy) = ((ex.x + en.x) / 2.0, (ex.y + en.y) / 2.0);
        let w = (ex.x - en.x).abs() * 1.7;
        let h = 0.75 * w;
        let (x0, y0, x1, y1) = (cx - w / 2.0, cy - 0.45 * h, cx + w / 2.0, cy + 0.55 * h);
        let t = rim as f64;
        paint(x0, y0, x1, y0 + t);
        paint(x0, y1 - t, x1, y1);
        paint(x0, y0, x0 + t, y1);
        paint(x1 - t, y0, x1, y1);
        lenses.push((x0, y0, x1));
    }
    lenses.sort_by(|a, b| a.0.total_cmp(&b.0));
    let (l, r) = (lenses[0], lenses[1]);
    let t = rim as f64;
    match frame {
        Frame::Rims => paint(l.2, l.1 + t, r.0, l.1 + 2.0 * t),
        Frame::RimsAndTemples => {
            // A third of the way down the lens, as the real photos' painted frames.
            let y = l.1 + 0.3 * (0.75 * (l.2 - l.0));
            paint(l.2, y, r.0, y + t);
            paint(l.0 - 0.25 * iod, y, l.0, y + t);
            paint(r.2, y, r.2 + 0.25 * iod, y + t);
        }
    }
    (img, [at("right.pupil"), at("left.pupil")], iod)
}

/// The larger of the two pupils' errors (iod) when `img` is read with `cfg`.
fn worst_pupil(img: &RgbImage, truth: [PixelPoint; 2], iod: f64, cfg: &DetectConfig) -> f64 {
    let photo = crate::sample::sample_dir().join("front.png");
    let generic = crate::model::generic::bundled_generic().unwrap();
    let d = detect_front_photo(img, &photo, &BTreeMap::new(), &generic, cfg).unwrap();
    [crate::geometry::Side::Right, crate::geometry::Side::Left]
        .into_iter()
        .zip(truth)
        .map(|(side, t)| {
            let id = LandmarkId::Lateral(side, crate::landmarks::scheme::Lateral::Pupil);
            d.position(id).unwrap().distance(t) / iod
        })
        .fold(0.0, f64::max)
}

#[test]
fn the_rims_of_thick_glasses_are_not_taken_for_pupils() {
    let (img, truth, iod) = sample_in_glasses(Frame::Rims);
    let with = worst_pupil(&img, truth, iod, &DetectConfig::default());
    assert!(with < GLASSES_TOLERANCE, "pupil {with}");
    // Both tests off: a junction also counts as a bar.
    let mut without = DetectConfig::default();
    without.front.bar_penalty = 1.0;
    without.front.junction_dark = 0.0;
    let off = worst_pupil(&img, truth, iod, &without);
    assert!(
        off > GLASSES_TOLERANCE,
        "without the bar test the rims win, {off}"
    );
}

#[test]
fn where_the_temples_meet_the_rims_is_not_taken_for_a_pupil() {
    // Hard seed 1 subject 19 with temples painted as on the real photos: without the
    // test a pupil is put on the frame, where bars meet.
    let (img, truth, iod) =
        synth_in_glasses(crate::synth::Preset::Hard, 1, 19, Frame::RimsAndTemples);
    let with = worst_pupil(&img, truth, iod, &DetectConfig::default());
    assert!(with < GLASSES_TOLERANCE, "pupil {with}");
    let mut without = DetectConfig::default();
    without.front.junction_dark = 0.0;
    let off = worst_pupil(&img, truth, iod, &without);
    assert!(
        off > GLASSES_TOLERANCE,
        "without the junction test a junction wins, {off}"
    );
}

/// How near the pupils behind painted glasses must be found (iod): the bare sample's
/// are within 0.01; a rim is at least 0.15 from them.
const GLASSES_TOLERANCE: f64 = 0.05;

/// How near the opened mouth's stomion and lower lip must be found (iod): the closed
/// sample's are within 0.02; the lip line alone is half the opening, 0.05, off.
const OPEN_MOUTH_TOLERANCE: f64 = 0.03;

/// The bundled generic model, `seed`'s subject `index` of `preset` rendered in memory,
/// and its photo of `view`.
fn synth_photo(
    preset: crate::synth::Preset,
    seed: u64,
    index: u64,
    view: View,
) -> (FaceModel, crate::synth::SynthSubject, RgbImage) {
    use crate::synth::{SynthConfig, Synthesiser};
    let generic = crate::model::generic::bundled_generic().unwrap();
    let library = crate::anim::expression::ExpressionSet::bundled().unwrap();
    let maker = Synthesiser::new(&generic, &library, &SynthConfig::preset(preset)).unwrap();
    let subject = maker.subject(seed, index).unwrap();
    let k = match view {
        View::Front => 0,
        View::Side => 1,
    };
    let img = image::load_from_memory(&subject.photos[k].bytes)
        .unwrap()
        .to_rgb8();
    (generic, subject, img)
}

/// Synthesises `seed`'s subject `index` of `preset` and detects its front photo alone;
/// returns the error of `id` in units of the truth's exocanthion distance.
fn front_error(preset: crate::synth::Preset, seed: u64, index: u64, id: LandmarkId) -> f64 {
    use crate::geometry::Side;
    use crate::landmarks::file::Observation;
    use crate::landmarks::scheme::Lateral;
    let (generic, subject, img) = synth_photo(preset, seed, index, View::Front);
    let d = detect_front_photo(
        &img,
        Path::new("front.png"),
        &BTreeMap::new(),
        &generic,
        &DetectConfig::default(),
    )
    .unwrap();
    let truth = |id: LandmarkId| match subject.truth.points[&id].get(View::Front) {
        Some(Observation::Seen(s)) => s.position,
        other => panic!("{other:?}"),
    };
    let exo = |side| truth(LandmarkId::Lateral(side, Lateral::Exocanthion));
    let iod = exo(Side::Left).distance(exo(Side::Right));
    match d.points[&id] {
        Finding::Seen { position, .. } => position.distance(truth(id)) / iod,
        ref other => panic!("{other:?}"),
    }
}

#[test]
fn a_face_box_beside_its_eyes_is_moved_onto_them() {
    // Synth hard seed 20261220, subject 192 (dark skin, side light): only the LBP
    // cascade found the face, its box off the face, and no eye confirmed
    // it; the pupils were sought in that box and the whole face followed them (front
    // NME 0.22). A box shifted onto the face holds an eye in each half.
    use crate::landmarks::scheme::Lateral;
    for side in [crate::geometry::Side::Left, crate::geometry::Side::Right] {
        let id = LandmarkId::Lateral(side, Lateral::Pupil);
        let e = front_error(crate::synth::Preset::Hard, 20261220, 192, id);
        assert!(e < PUPIL_TOLERANCE, "{side:?} {e}");
    }
}

/// How near the truth a pupil must be found above (iod): its usual error is 0.01.
const PUPIL_TOLERANCE: f64 = 0.05;

/// How near the truth the nose tip must be found above, full-size pixels: the profile's
/// usual error is a few pixels, the wrong reading's was hundreds.
const TIP_TOLERANCE_PX: f64 = 15.0;

#[test]
fn a_photo_without_a_face_is_searched_once_not_again_on_the_larger_copy() {
    // Grey noise: no cascade finds a face, at either copy's size.
    let mut state = 7u32;
    let img = RgbImage::from_fn(900, 1120, |_, _| {
        state = state.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
        let v = 100 + (state >> 28) as u8;
        image::Rgb([v, v, v])
    });
    let (faces, factor) = faces_in(&img, Path::new("noise.png"), &DetectConfig::default()).unwrap();
    assert!(faces.boxes.is_empty(), "{faces:?}");
    // The 480 px copy's factor (its sides are rounded to whole pixels).
    assert!((factor - 1120.0 / 480.0).abs() < 0.01, "{factor}");
    // Every pass of one copy, three passes of each cascade and the seeded search: the
    // 800 px copy was not searched (it counts its own searches too).
    assert_eq!(
        faces.searches,
        3 * face::FaceConfig::default().cascades.len() + 1
    );
}

#[test]
fn a_face_the_small_copy_cannot_confirm_is_searched_again_at_the_working_size() {
    // At 100 px the sample's eyes are a few pixels, too few for the eye cascade, so
    // the face found there is not confirmed; at 800 px it is.
    let photo = crate::sample::sample_dir().join("front.png");
    let img = crate::photo::load_photo(&photo).unwrap();
    let cfg = |confirm| DetectConfig {
        cascade_long_side: 100,
        confirm_long_side: confirm,
        ..DetectConfig::default()
    };
    let (once, small) = faces_in(&img, &photo, &cfg(0)).unwrap();
    assert!(!once.boxes.is_empty() && !confirmed(&once));
    let (again, factor) = faces_in(&img, &photo, &cfg(800)).unwrap();
    assert!(confirmed(&again));
    assert!(factor < small, "{factor} {small}");
}

#[test]
fn a_facing_the_operator_set_is_the_only_one_the_side_detector_reads() {
    let generic = crate::model::generic::bundled_generic().unwrap();
    let dir = tempfile::tempdir().unwrap();
    let side = dir.path().join("side.png");
    std::fs::copy(crate::sample::sample_dir().join("side.png"), &side).unwrap();
    let photos = Photos {
        front: None,
        side: Some(side),
    }
    .load()
    .unwrap();
    let landmarks = dir.path().join("landmarks.json");
    let cfg = DetectConfig::default();
    let first = detect_images(&photos, &landmarks, "s", &generic, &cfg).unwrap();
    // Turned round, the sample's profile is read the other way only, where its silhouette
    // shows no face.
    let turned = first.file.flip_facing().unwrap();
    assert_ne!(turned.facing(), first.file.facing());
    let wrong = detect_images_with(
        &photos,
        Some(turned.clone()),
        &landmarks,
        "s",
        &generic,
        &cfg,
    );
    assert!(matches!(wrong, Err(Error::NoFace(_))), "{wrong:?}");
    // Turned back by hand, it is read as at first, with the facing recorded as the
    // operator's (no detector confidence).
    let back = turned.flip_facing().unwrap();
    let again = detect_images_with(&photos, Some(back), &landmarks, "s", &generic, &cfg).unwrap();
    assert_eq!(
        again.detections[&View::Side].facing,
        Some(first.file.facing())
    );
    let info = again.file.view(View::Side).unwrap();
    assert_eq!(
        (info.facing_source, info.facing_confidence),
        (Some(crate::landmarks::file::Source::Manual), None)
    );
}
