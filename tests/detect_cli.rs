//! `facefit detect` as a user runs it: the real binary in a temp dir, on the bundled sample
//! photos (one `facefit synth` subject, with exact truth), on altered copies of them
//! (grey, small, mirrored) and on photos with no face.

use image::{GrayImage, RgbImage};
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::Output;

mod common;
use common::{facefit, stderr};

// The bounds below are measured values on the bundled sample (`facefit synth --seed 1
// --index 4`, see scripts/make_sample.sh; dev profile, the detector at the end of 2026-12-15) plus a
// stated margin: room for small detector or renderer changes, but a lost eye or mouth
// (> 0.03 on its own) fails. Re-measure when the sample is remade: the failure messages
// print the value.

/// Front NME bound on the bundled sample (mean error over the outer-eye-corner distance):
/// measured 0.0324 (0.0322 with a second, smaller face beside it) + margin 0.025, rounded
/// up. (0.0515 before this stop's templates and zygion range.)
const SAMPLE_FRONT_NME: f64 = 0.06;
/// Side NME bound on the bundled sample (mean error over sqrt(w h) of the truth box):
/// measured 0.0363 + margin 0.025, rounded up. (0.0593 before this stop's side work; the
/// earlier hand-made sample, plain skin on a light backdrop, measured 0.013.)
const SAMPLE_SIDE_NME: f64 = 0.065;
/// Side NME bound on the mirrored (right-facing) copy of the sample's side photo, midline
/// points only (normalised by their own, smaller box, so not comparable with the bound
/// above): measured 0.0704 + margin 0.025, rounded up (0.1159 before this stop's side
/// work; the old hand-made sample passed 0.03 here).
const MIRRORED_SIDE_NME: f64 = 0.1;
/// Front NME bound on altered copies: measured 0.0206 (grey), 0.0403 (320 x 400) +
/// margin 0.025.
const ALTERED_FRONT_NME: f64 = 0.065;

fn sample() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("data/samples/s001")
}

fn truth() -> Value {
    serde_json::from_str(&std::fs::read_to_string(sample().join("truth.json")).unwrap()).unwrap()
}

fn load(p: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap()
}

fn xy(v: &Value) -> Option<(f64, f64)> {
    Some((v.get("x")?.as_f64()?, v.get("y")?.as_f64()?))
}

/// NME of `got` against `want` in `view`, the spec's normalisation, with `scale` applied to
/// the truth (for resized copies) and an optional horizontal mirror of width `mirror`.
fn nme(got: &Value, want: &Value, view: &str, scale: f64, mirror: Option<f64>) -> f64 {
    let t = |id: &str| {
        let (x, y) = xy(&want["points"][id][view])?;
        let x = mirror.map_or(x, |w| w - x);
        Some((x * scale, y * scale))
    };
    let ids: Vec<String> = want["points"]
        .as_object()
        .unwrap()
        .keys()
        .filter(|k| xy(&want["points"][k.as_str()][view]).is_some())
        .cloned()
        .collect();
    let norm = if view == "front" {
        let (a, b) = (
            t("left.exocanthion").unwrap(),
            t("right.exocanthion").unwrap(),
        );
        (a.0 - b.0).hypot(a.1 - b.1)
    } else {
        let pts: Vec<_> = ids.iter().filter_map(|i| t(i)).collect();
        let (x0, x1) = pts
            .iter()
            .fold((f64::MAX, f64::MIN), |(a, b), p| (a.min(p.0), b.max(p.0)));
        let (y0, y1) = pts
            .iter()
            .fold((f64::MAX, f64::MIN), |(a, b), p| (a.min(p.1), b.max(p.1)));
        ((x1 - x0) * (y1 - y0)).sqrt()
    };
    let errs: Vec<f64> = ids
        .iter()
        .map(|id| {
            let (tx, ty) = t(id).unwrap();
            let (gx, gy) = xy(&got["points"][id.as_str()][view])
                .unwrap_or_else(|| panic!("{id} missing in the {view} view"));
            (gx - tx).hypot(gy - ty) / norm
        })
        .collect();
    errs.iter().sum::<f64>() / errs.len() as f64
}

fn detect(dir: &Path, args: &[&str]) -> Output {
    let mut a = vec!["detect"];
    a.extend_from_slice(args);
    facefit(&a, dir)
}

fn assert_one_line_failure(o: &Output, needles: &[&str]) {
    let err = stderr(o);
    assert_eq!(o.status.code(), Some(1), "stderr: {err}");
    assert_eq!(err.trim_end().lines().count(), 1, "one line: {err}");
    for n in needles {
        assert!(err.contains(n), "expected '{n}' in: {err}");
    }
}

#[test]
fn a_photo_of_a_plain_wall_exits_1_saying_no_face_and_writes_nothing() {
    let dir = tempfile::tempdir().unwrap();
    // A wall: a smooth light gradient with a little deterministic texture.
    let wall = RgbImage::from_fn(480, 600, |x, y| {
        let t = ((x * 7 + y * 13) % 5) as u8;
        image::Rgb([200 + t, 195 + (y / 60) as u8, 185 + t])
    });
    wall.save(dir.path().join("wall.png")).unwrap();
    for flag in ["--front", "--side"] {
        let o = detect(dir.path(), &[flag, "wall.png", "-o", "lm.json"]);
        assert_one_line_failure(&o, &["no face found in", "wall.png"]);
        assert!(!dir.path().join("lm.json").exists());
    }
}

#[test]
fn a_side_photo_without_a_face_still_writes_the_front_points_and_exits_1_naming_it() {
    let dir = tempfile::tempdir().unwrap();
    // A plain wall as the side photo, the sample's front photo as the front.
    let wall = RgbImage::from_fn(480, 600, |x, y| {
        let t = ((x * 7 + y * 13) % 5) as u8;
        image::Rgb([200 + t, 195 + (y / 60) as u8, 185 + t])
    });
    wall.save(dir.path().join("wall.png")).unwrap();
    let f = sample().join("front.png");
    let o = detect(
        dir.path(),
        &[
            "--front",
            f.to_str().unwrap(),
            "--side",
            "wall.png",
            "-o",
            "lm.json",
        ],
    );
    assert_one_line_failure(&o, &["no face found in", "wall.png", "lm.json"]);
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(out.contains("wrote lm.json"), "stdout: {out}");
    let got = load(&dir.path().join("lm.json"));
    assert!(got["views"].get("side").is_none(), "{}", got["views"]);
    assert!(got["views"].get("front").is_some());
    assert_eq!(got["points"].as_object().unwrap().len(), 35);
    let n = nme(&got, &truth(), "front", 1.0, None);
    assert!(n <= SAMPLE_FRONT_NME, "front NME {n:.4}");
}

#[test]
fn a_front_photo_without_a_face_still_writes_the_side_points_and_exits_1() {
    let dir = tempfile::tempdir().unwrap();
    let wall = RgbImage::from_fn(480, 600, |x, y| {
        let t = ((x * 7 + y * 13) % 5) as u8;
        image::Rgb([200 + t, 195 + (y / 60) as u8, 185 + t])
    });
    wall.save(dir.path().join("wall.png")).unwrap();
    let s = sample().join("side.png");
    let o = detect(
        dir.path(),
        &[
            "--front",
            "wall.png",
            "--side",
            s.to_str().unwrap(),
            "-o",
            "lm.json",
        ],
    );
    assert_one_line_failure(&o, &["no face found in", "wall.png", "lm.json"]);
    let got = load(&dir.path().join("lm.json"));
    assert!(got["views"].get("front").is_none(), "{}", got["views"]);
    assert_eq!(got["views"]["side"]["facing"], "left");
}

#[test]
fn a_corrupt_image_exits_1_naming_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let bytes = std::fs::read(sample().join("front.png")).unwrap();
    std::fs::write(dir.path().join("front.png"), &bytes[..bytes.len() / 3]).unwrap();
    let o = detect(dir.path(), &["--front", "front.png", "-o", "lm.json"]);
    assert_one_line_failure(&o, &["front.png"]);
    assert!(!dir.path().join("lm.json").exists());
}

#[test]
fn a_broken_landmark_file_is_reported_before_a_broken_photo_and_left_as_it_was() {
    let dir = tempfile::tempdir().unwrap();
    let bytes = std::fs::read(sample().join("front.png")).unwrap();
    std::fs::write(dir.path().join("front.png"), &bytes[..bytes.len() / 3]).unwrap();
    let broken = b"{\"format\": \"facefit-landmarks\", \"points\": ";
    std::fs::write(dir.path().join("lm.json"), broken).unwrap();
    let o = detect(dir.path(), &["--front", "front.png", "-o", "lm.json"]);
    assert_one_line_failure(&o, &["lm.json"]);
    assert!(!stderr(&o).contains("front.png"), "{}", stderr(&o));
    assert_eq!(std::fs::read(dir.path().join("lm.json")).unwrap(), broken);
}

#[test]
fn overlays_in_the_photos_folder_leave_the_photos_alone_and_one_over_an_input_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let front = dir.path().join("front.png");
    std::fs::copy(sample().join("front.png"), &front).unwrap();
    let photo = std::fs::read(&front).unwrap();
    let o = detect(
        dir.path(),
        &["--front", "front.png", "-o", "lm.json", "--overlay", "."],
    );
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert_eq!(std::fs::read(&front).unwrap(), photo);
    assert!(dir.path().join("front.overlay.png").is_file());
    // A landmark file named as the picture would be: refused, one line, nothing written.
    std::fs::write(dir.path().join("front.overlay.png"), b"keep").unwrap();
    let o = detect(
        dir.path(),
        &[
            "--front",
            "front.png",
            "-o",
            "front.overlay.png",
            "--overlay",
            ".",
        ],
    );
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert_eq!(err.trim_end().lines().count(), 1, "{err}");
    assert!(err.contains("would overwrite"), "{err}");
    assert_eq!(
        std::fs::read(dir.path().join("front.overlay.png")).unwrap(),
        b"keep"
    );
}

#[test]
fn no_photo_at_all_is_a_usage_error() {
    let dir = tempfile::tempdir().unwrap();
    let o = detect(dir.path(), &["-o", "lm.json"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
}

#[test]
fn both_sample_photos_give_every_point_within_the_stated_accuracy() {
    let dir = tempfile::tempdir().unwrap();
    let (f, s) = (sample().join("front.png"), sample().join("side.png"));
    let out = dir.path().join("out/lm.json");
    let o = detect(
        dir.path(),
        &[
            "--front",
            f.to_str().unwrap(),
            "--side",
            s.to_str().unwrap(),
            "-o",
            out.to_str().unwrap(),
            "--overlay",
            "review",
        ],
    );
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let got = load(&out);
    let (fn_, sn) = (
        nme(&got, &truth(), "front", 1.0, None),
        nme(&got, &truth(), "side", 1.0, None),
    );
    assert!(fn_ <= SAMPLE_FRONT_NME, "front NME {fn_:.4}");
    assert!(sn <= SAMPLE_SIDE_NME, "side NME {sn:.4}");
    assert_eq!(got["views"]["side"]["facing"], "left");
    // Images are named relative to the landmark file's folder.
    let img = got["views"]["front"]["image"].as_str().unwrap();
    assert!(out.parent().unwrap().join(img).is_file(), "{img}");
    for (id, p) in got["points"].as_object().unwrap() {
        for view in ["front", "side"] {
            let Some(o) = p.get(view) else { continue };
            if o.get("hidden").is_some() {
                continue;
            }
            assert_eq!(o["source"], "auto", "{id} {view}");
            let c = o["confidence"].as_f64().unwrap();
            assert!((0.0..=1.0).contains(&c), "{id} {view} {c}");
        }
    }
    assert_eq!(got["points"]["left.endocanthion"]["side"]["hidden"], true);
    assert_eq!(got["points"]["left.zygion"]["side"]["hidden"], true);
    assert_eq!(got["points"]["right.pupil"]["side"]["hidden"], true);
    for v in ["front", "side"] {
        let pic = image::open(dir.path().join(format!("review/{v}.overlay.png"))).unwrap();
        assert_eq!((pic.width(), pic.height()), (800, 1000));
    }
}

#[test]
fn a_re_run_keeps_an_operators_points_byte_identical_and_follows_them() {
    let dir = tempfile::tempdir().unwrap();
    for f in ["front.png", "side.png"] {
        std::fs::copy(sample().join(f), dir.path().join(f)).unwrap();
    }
    let args = [
        "--front",
        "front.png",
        "--side",
        "side.png",
        "-o",
        "lm.json",
    ];
    assert_eq!(detect(dir.path(), &args).status.code(), Some(0));
    // The operator moves the left eye's corners and hides a point by hand.
    let path = dir.path().join("lm.json");
    let mut v = load(&path);
    let t = truth();
    for id in ["left.exocanthion", "left.endocanthion"] {
        let (x, y) = xy(&t["points"][id]["front"]).unwrap();
        v["points"][id]["front"] =
            serde_json::json!({"x": x + 0.125, "y": y - 0.375, "source": "manual"});
    }
    v["points"]["menton"]["side"] = serde_json::json!({"hidden": true, "source": "manual"});
    std::fs::write(&path, serde_json::to_string_pretty(&v).unwrap()).unwrap();
    let before = std::fs::read_to_string(&path).unwrap();
    let snippet = |text: &str, id: &str| -> String {
        let v: Value = serde_json::from_str(text).unwrap();
        serde_json::to_string(&v["points"][id]).unwrap()
    };
    assert_eq!(detect(dir.path(), &args).status.code(), Some(0));
    let after = std::fs::read_to_string(&path).unwrap();
    for id in ["left.exocanthion", "left.endocanthion"] {
        let a: Value = serde_json::from_str(&before).unwrap();
        let b: Value = serde_json::from_str(&after).unwrap();
        assert_eq!(
            serde_json::to_string(&a["points"][id]["front"]).unwrap(),
            serde_json::to_string(&b["points"][id]["front"]).unwrap()
        );
        // The exact decimal text of the coordinates survives too.
        let x = a["points"][id]["front"]["x"].as_f64().unwrap();
        assert!(after.contains(&format!("{x}")), "{id}: {x}");
    }
    assert_eq!(
        snippet(&before, "menton").contains("\"hidden\":true"),
        snippet(&after, "menton").contains("\"hidden\":true")
    );
    let b = load(&path);
    assert_eq!(b["points"]["menton"]["side"]["source"], "manual");
    // The lids are searched between the moved corners: they stay between them.
    let (ex, _) = xy(&b["points"]["left.exocanthion"]["front"]).unwrap();
    let (en, _) = xy(&b["points"]["left.endocanthion"]["front"]).unwrap();
    let (ps, _) = xy(&b["points"]["left.palpebrale_superius"]["front"]).unwrap();
    assert!(ps > en.min(ex) && ps < en.max(ex), "{en} {ps} {ex}");
    // And a third run changes nothing at all.
    assert_eq!(detect(dir.path(), &args).status.code(), Some(0));
    assert_eq!(std::fs::read_to_string(&path).unwrap(), after);
}

#[test]
fn the_front_photo_alone_gives_a_front_only_file() {
    let dir = tempfile::tempdir().unwrap();
    let f = sample().join("front.png");
    let o = detect(
        dir.path(),
        &["--front", f.to_str().unwrap(), "-o", "lm.json"],
    );
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let got = load(&dir.path().join("lm.json"));
    assert!(got["views"].get("side").is_none());
    assert_eq!(got["points"].as_object().unwrap().len(), 35);
    let n = nme(&got, &truth(), "front", 1.0, None);
    assert!(n <= SAMPLE_FRONT_NME, "front NME {n:.4}");
}

#[test]
fn a_side_photo_facing_right_alone_is_recognised_as_such() {
    let dir = tempfile::tempdir().unwrap();
    let img = image::open(sample().join("side.png")).unwrap().to_rgb8();
    image::imageops::flip_horizontal(&img)
        .save(dir.path().join("side.png"))
        .unwrap();
    let o = detect(dir.path(), &["--side", "side.png", "-o", "lm.json"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let got = load(&dir.path().join("lm.json"));
    assert_eq!(got["views"]["side"]["facing"], "right");
    assert!(got["views"].get("front").is_none());
    // The near side is now the subject's right.
    assert_eq!(got["points"]["left.exocanthion"]["side"]["hidden"], true);
    assert!(xy(&got["points"]["right.exocanthion"]["side"]).is_some());
    // Midline points only: the mirrored truth's lateral points belong to the other side.
    let mut t = truth();
    let keep: Vec<String> = t["points"]
        .as_object()
        .unwrap()
        .keys()
        .filter(|k| !k.contains('.'))
        .cloned()
        .collect();
    let pts = t["points"].as_object().unwrap().clone();
    t["points"] = Value::Object(keep.iter().map(|k| (k.clone(), pts[k].clone())).collect());
    let n = nme(&got, &t, "side", 1.0, Some(800.0));
    assert!(n <= MIRRORED_SIDE_NME, "side NME {n:.4}");
}

#[test]
fn a_grey_photo_and_a_small_photo_still_work() {
    let dir = tempfile::tempdir().unwrap();
    let img = image::open(sample().join("front.png")).unwrap();
    let grey: GrayImage = img.to_luma8();
    grey.save(dir.path().join("grey.png")).unwrap();
    let small = image::imageops::resize(
        &img.to_rgb8(),
        320,
        400,
        image::imageops::FilterType::Triangle,
    );
    small.save(dir.path().join("small.png")).unwrap();
    for (name, scale) in [("grey.png", 1.0), ("small.png", 0.4)] {
        let out = format!("{name}.json");
        let o = detect(dir.path(), &["--front", name, "-o", &out]);
        assert_eq!(o.status.code(), Some(0), "{name}: {}", stderr(&o));
        let got = load(&dir.path().join(&out));
        let n = nme(&got, &truth(), "front", scale, None);
        assert!(n <= ALTERED_FRONT_NME, "{name}: front NME {n:.4}");
    }
}

#[test]
fn two_faces_give_the_larger_ones_points_with_a_warning() {
    let dir = tempfile::tempdir().unwrap();
    let face = image::open(sample().join("front.png")).unwrap().to_rgb8();
    // The second face is 0.7 of the first: big enough for both the fast seeding cascade
    // and alt2 to find it, small enough that "the largest" is unambiguous. (At 0.6, on
    // this canvas, alt2 still found it but the LBP seed cascade did not, so the seeded
    // search took the large face alone and no warning was given; at 0.5 neither finds it.)
    let small = image::imageops::resize(&face, 560, 700, image::imageops::FilterType::Triangle);
    let mut both = RgbImage::from_pixel(1460, 1000, image::Rgb([214, 219, 224]));
    image::imageops::replace(&mut both, &face, 0, 0);
    image::imageops::replace(&mut both, &small, 880, 150);
    both.save(dir.path().join("two.png")).unwrap();
    let o = detect(dir.path(), &["--front", "two.png", "-o", "lm.json"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("2 faces found; using the largest"),
        "{}",
        stderr(&o)
    );
    let got = load(&dir.path().join("lm.json"));
    // The truth of the large face holds unchanged: it sits at the origin.
    let n = nme(&got, &truth(), "front", 1.0, None);
    assert!(n <= SAMPLE_FRONT_NME, "front NME {n:.4}");
}

/// Subjects of a small synthetic set whose zygia are checked: enough to cover several
/// head shapes, skin tones and hair, few enough for the dev profile.
const ZYGION_SUBJECTS: usize = 6;
/// Bound on the mean zygion error over those subjects' 12 zygia (outer-eye-corner
/// distance): measured 0.057 (dev profile, 2026-12-15) with the zygion held to adults'
/// face-width spread at a given eye spacing, + margin 0.033; 0.164 when the search reached
/// 20% beyond the prior and 40% inside it, taking the ears' outer edges or a shading edge
/// inside the cheek.
const ZYGION_MEAN_ERROR: f64 = 0.09;

#[test]
fn the_zygia_are_found_on_the_cheeks_not_on_the_ears() {
    let dir = tempfile::tempdir().unwrap();
    let count = ZYGION_SUBJECTS.to_string();
    let o = facefit(
        &["synth", "--count", &count, "--seed", "5", "-o", "set"],
        dir.path(),
    );
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let mut errors = Vec::new();
    for k in 0..ZYGION_SUBJECTS {
        let s = dir.path().join(format!("set/s{k:04}"));
        let f = s.join("front.png");
        let lm = dir.path().join(format!("lm{k}.json"));
        let o = detect(
            dir.path(),
            &["--front", f.to_str().unwrap(), "-o", lm.to_str().unwrap()],
        );
        assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
        let (got, want) = (load(&lm), load(&s.join("truth.json")));
        let p = |v: &Value, id: &str| xy(&v["points"][id]["front"]).unwrap();
        let (l, r) = (p(&want, "left.exocanthion"), p(&want, "right.exocanthion"));
        let iod = (l.0 - r.0).hypot(l.1 - r.1);
        for id in ["left.zygion", "right.zygion"] {
            let (g, w) = (p(&got, id), p(&want, id));
            errors.push((g.0 - w.0).hypot(g.1 - w.1) / iod);
        }
    }
    let mean = errors.iter().sum::<f64>() / errors.len() as f64;
    assert!(
        mean <= ZYGION_MEAN_ERROR,
        "mean zygion error {mean:.3} over {errors:.3?}"
    );
}
