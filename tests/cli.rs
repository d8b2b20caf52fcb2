//! The real `facefit` binary in a temp dir: stdout, stderr and exit codes, for good input and
//! for every kind of bad input the core refuses.

use std::path::{Path, PathBuf};

mod common;
use common::{facefit, stderr};

/// A copy of the bundled sample in a fresh temp dir; returns (dir, landmarks.json path).
fn sample_copy() -> (tempfile::TempDir, PathBuf) {
    let dir = tempfile::tempdir().unwrap();
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("data/samples/s001");
    let dst = dir.path().join("s001");
    std::fs::create_dir_all(&dst).unwrap();
    for f in ["front.png", "side.png"] {
        std::fs::copy(src.join(f), dst.join(f)).unwrap();
    }
    // The sample's seen truth points as an operator's file, the shape these tests edit.
    facefit::sample::sample_landmarks()
        .unwrap()
        .save(&dst.join("landmarks.json"))
        .unwrap();
    (dir, dst.join("landmarks.json"))
}

fn edit_json(path: &Path, edit: impl FnOnce(&mut serde_json::Value)) {
    let mut v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    edit(&mut v);
    std::fs::write(path, serde_json::to_string_pretty(&v).unwrap()).unwrap();
}

/// Runs `fit` and checks the refusal: exit 1, one line naming `needle`, no output left.
fn assert_fit_refused(dir: &Path, landmarks: &Path, needle: &str) {
    let out = dir.join("out");
    let o = facefit(
        &[
            "fit",
            landmarks.to_str().unwrap(),
            "-o",
            out.to_str().unwrap(),
        ],
        dir,
    );
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(1), "stderr: {err}");
    assert_eq!(err.trim_end().lines().count(), 1, "one line: {err}");
    assert!(err.contains(needle), "expected '{needle}' in: {err}");
    assert!(
        !out.exists() || std::fs::read_dir(&out).unwrap().next().is_none(),
        "no output files"
    );
}

/// Fits the sample copy into `dir/fit` with the real binary and returns that folder.
fn fit_sample(dir: &Path, landmarks: &Path) -> PathBuf {
    let out = dir.join("fit");
    let o = facefit(
        &[
            "fit",
            landmarks.to_str().unwrap(),
            "-o",
            out.to_str().unwrap(),
        ],
        dir,
    );
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    out
}

#[test]
fn fit_on_the_sample_writes_every_output_and_says_where() {
    let (dir, lm) = sample_copy();
    let out = dir.path().join("out");
    let o = facefit(
        &["fit", lm.to_str().unwrap(), "-o", out.to_str().unwrap()],
        dir.path(),
    );
    assert_eq!(o.status.code(), Some(0), "stderr: {}", stderr(&o));
    let stdout = String::from_utf8_lossy(&o.stdout);
    for f in [
        "model.json",
        "face.glb",
        "face.obj",
        "face.mtl",
        "fit-report.json",
    ] {
        assert!(out.join(f).is_file(), "{f} missing");
        assert!(stdout.contains(f), "stdout names {f}: {stdout}");
    }
    let leftovers: Vec<_> = std::fs::read_dir(&out)
        .unwrap()
        .filter_map(|e| e.ok())
        .filter(|e| e.file_name().to_string_lossy().ends_with(".tmp"))
        .collect();
    assert!(leftovers.is_empty(), "temporary files left: {leftovers:?}");
}

/// The torn face: a side view whose facing says right and whose lateral points are
/// named for the right side (so the file is consistent and validation accepts it), while
/// every point sits where the photo, which faces left, shows it.
fn side_named_for_the_wrong_facing(lm: &Path) {
    edit_json(lm, |v| {
        v["views"]["side"]["facing"] = serde_json::json!("right");
        let points = v["points"].as_object_mut().unwrap();
        let swap = |id: &str| match id.split_once('.') {
            Some(("left", p)) => format!("right.{p}"),
            Some(("right", p)) => format!("left.{p}"),
            _ => id.to_string(),
        };
        let sides: Vec<(String, serde_json::Value)> = points
            .iter_mut()
            .filter_map(|(id, p)| {
                let side = p.as_object_mut()?.remove("side")?;
                Some((swap(id), side))
            })
            .collect();
        for (id, side) in sides {
            points.entry(id).or_insert_with(|| serde_json::json!({}))["side"] = side;
        }
    });
}

#[test]
fn a_side_view_named_for_the_wrong_facing_is_refused_as_folded_naming_landmarks() {
    let (dir, lm) = sample_copy();
    side_named_for_the_wrong_facing(&lm);
    assert_fit_refused(dir.path(), &lm, "the fitted mesh folds");
    let out = dir.path().join("out");
    let o = facefit(
        &["fit", lm.to_str().unwrap(), "-o", out.to_str().unwrap()],
        dir.path(),
    );
    let err = stderr(&o);
    assert!(err.contains("triangles turned over"), "{err}");
    assert!(
        err.contains("caused by the points") && err.contains("--allow-folds"),
        "{err}"
    );
}

#[test]
fn allowed_folds_are_written_with_a_loud_warning_and_a_folds_section() {
    let (dir, lm) = sample_copy();
    side_named_for_the_wrong_facing(&lm);
    let out = dir.path().join("out");
    let o = facefit(
        &[
            "fit",
            lm.to_str().unwrap(),
            "-o",
            out.to_str().unwrap(),
            "--allow-folds",
        ],
        dir.path(),
    );
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(0), "{err}");
    assert!(err.contains("FOLDED MESH"), "{err}");
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("fit-report.json")).unwrap())
            .unwrap();
    let folds = &report["fit"]["folds"];
    assert_eq!(folds["policy"], "allow", "{folds}");
    let turned = &folds["kinds"]["turned_triangles"];
    assert!(turned["count"].as_u64().unwrap() > 53, "{folds}");
    assert_eq!(turned["beyond_limit"], true, "{folds}");
    assert!(
        !folds["landmarks"].as_array().unwrap().is_empty(),
        "{folds}"
    );
}

#[test]
fn the_sample_fits_without_folds() {
    let (dir, lm) = sample_copy();
    let out = fit_sample(dir.path(), &lm);
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("fit-report.json")).unwrap())
            .unwrap();
    let folds = &report["fit"]["folds"];
    for (kind, c) in folds["kinds"].as_object().unwrap() {
        assert_eq!(c["count"], 0, "{kind}: {folds}");
    }
    assert!(folds["landmarks"].as_array().unwrap().is_empty(), "{folds}");
}

#[test]
fn a_landmark_file_without_the_reference_points_is_refused() {
    let (dir, lm) = sample_copy();
    edit_json(&lm, |v| {
        let points = v["points"].as_object_mut().unwrap();
        points.remove("nasion");
        points.remove("menton");
    });
    assert_fit_refused(dir.path(), &lm, "menton");
}

#[test]
fn a_nan_coordinate_is_refused_naming_the_point() {
    let (dir, lm) = sample_copy();
    let text = std::fs::read_to_string(&lm).unwrap();
    let at = text.find("\"pronasale\"").unwrap();
    let x = at + text[at..].find("\"x\": ").unwrap() + 5;
    let end = x + text[x..].find(',').unwrap();
    std::fs::write(&lm, format!("{}NaN{}", &text[..x], &text[end..])).unwrap();
    assert_fit_refused(dir.path(), &lm, "pronasale");
}

#[test]
fn an_unknown_landmark_id_is_refused() {
    let (dir, lm) = sample_copy();
    edit_json(&lm, |v| {
        let p = v["points"]["pronasale"].clone();
        v["points"]
            .as_object_mut()
            .unwrap()
            .insert("nose_tip".into(), p);
    });
    assert_fit_refused(dir.path(), &lm, "nose_tip");
}

#[test]
fn a_wrong_format_or_version_is_refused() {
    let (dir, lm) = sample_copy();
    edit_json(&lm, |v| v["version"] = serde_json::json!(7));
    assert_fit_refused(dir.path(), &lm, "version");
    let (dir, lm) = sample_copy();
    edit_json(&lm, |v| v["format"] = serde_json::json!("something-else"));
    assert_fit_refused(dir.path(), &lm, "format");
}

#[test]
fn photos_that_contradict_each_other_are_refused() {
    let (dir, lm) = sample_copy();
    // The face three times taller in the side photo than the front one allows.
    edit_json(&lm, |v| {
        let h = v["views"]["side"]["height"].as_f64().unwrap();
        v["views"]["side"]["height"] = serde_json::json!(h * 3.0);
        v["views"]["side"]["sha256"] = serde_json::Value::Null;
        for (_, p) in v["points"].as_object_mut().unwrap() {
            if let Some(y) = p
                .get("side")
                .and_then(|s| s.get("y"))
                .and_then(|y| y.as_f64())
            {
                p["side"]["y"] = serde_json::json!(y * 3.0);
            }
        }
    });
    let text = std::fs::read_to_string(&lm)
        .unwrap()
        .replace("\"sha256\": null,", "");
    std::fs::write(&lm, text).unwrap();
    // The side photo on disk no longer matches the declared size either: remove it, the
    // fit falls back to plain skin there and must still refuse on geometry.
    std::fs::remove_file(lm.parent().unwrap().join("side.png")).unwrap();
    assert_fit_refused(dir.path(), &lm, "contradict");
}

#[test]
fn a_landmark_file_for_another_photo_is_refused() {
    let (dir, lm) = sample_copy();
    let front = lm.parent().unwrap().join("front.png");
    let side = lm.parent().unwrap().join("side.png");
    std::fs::copy(&side, &front).unwrap();
    assert_fit_refused(dir.path(), &lm, "another photo");
}

#[test]
fn a_missing_landmark_file_is_one_clear_line() {
    let dir = tempfile::tempdir().unwrap();
    assert_fit_refused(dir.path(), &dir.path().join("nope.json"), "nope.json");
}

#[test]
fn bad_usage_exits_with_code_2() {
    let dir = tempfile::tempdir().unwrap();
    let o = facefit(&["fit"], dir.path());
    assert_eq!(o.status.code(), Some(2));
    let o = facefit(
        &["fit", "x.json", "-o", "out", "--texture-size", "3"],
        dir.path(),
    );
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("--texture-size 3"));
}

#[test]
fn every_command_has_help_with_an_example() {
    let dir = tempfile::tempdir().unwrap();
    for cmd in ["demo", "fit", "animate"] {
        let o = facefit(&[cmd, "--help"], dir.path());
        assert_eq!(o.status.code(), Some(0));
        let text = String::from_utf8_lossy(&o.stdout);
        assert!(text.contains("Example"), "{cmd} --help: {text}");
    }
}

#[test]
fn animate_renders_frames_and_a_gif_of_a_fitted_model() {
    let (dir, lm) = sample_copy();
    let out = fit_sample(dir.path(), &lm);
    let anim = dir.path().join("anim");
    let model = out.join("model.json");
    let o = facefit(
        &[
            "animate",
            model.to_str().unwrap(),
            "--expression",
            "surprise",
            "-o",
            anim.to_str().unwrap(),
            "--width",
            "96",
            "--height",
            "120",
            "--fps",
            "5",
        ],
        dir.path(),
    );
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let gif = std::fs::read(anim.join("animation.gif")).unwrap();
    assert_eq!(&gif[..6], b"GIF89a");
    // 2.2 s at 5 fps: frames at 0, 0.2, ..., 2.2.
    assert!(anim.join("frame_0011.png").is_file());
    assert!(!anim.join("frame_0012.png").exists());
    let o = facefit(
        &[
            "animate",
            model.to_str().unwrap(),
            "--expression",
            "grin",
            "-o",
            "x",
        ],
        dir.path(),
    );
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("unknown expression 'grin'"),
        "{}",
        stderr(&o)
    );
}

#[test]
fn animate_plays_the_bundled_sequence_file() {
    let (dir, lm) = sample_copy();
    let out = fit_sample(dir.path(), &lm);
    let seq = Path::new(env!("CARGO_MANIFEST_DIR")).join("data/sequences/greeting.json");
    let anim = dir.path().join("greeting");
    let o = facefit(
        &[
            "animate",
            out.join("model.json").to_str().unwrap(),
            "--sequence",
            seq.to_str().unwrap(),
            "-o",
            anim.to_str().unwrap(),
            "--width",
            "64",
            "--height",
            "80",
        ],
        dir.path(),
    );
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert!(String::from_utf8_lossy(&o.stdout).contains("101 frames"));
    // A broken sequence file is one line naming it.
    let bad = dir.path().join("bad.json");
    std::fs::write(
        &bad,
        "{\"format\": \"facefit-sequence\", \"version\": 1, \"fps\": 0, \"keyframes\": []}",
    )
    .unwrap();
    let o = facefit(
        &[
            "animate",
            out.join("model.json").to_str().unwrap(),
            "--sequence",
            bad.to_str().unwrap(),
            "-o",
            "x",
        ],
        dir.path(),
    );
    assert_eq!(o.status.code(), Some(1));
    assert!(
        stderr(&o).contains("bad.json") && stderr(&o).contains("fps"),
        "{}",
        stderr(&o)
    );
}

#[test]
fn the_lip_seam_stays_closed_through_a_fit_of_the_sample_and_the_fitted_mouth_opens() {
    let (dir, lm) = sample_copy();
    let out = fit_sample(dir.path(), &lm);
    let model = facefit::model::FaceModel::load(&out.join("model.json")).unwrap();
    assert!(model.rig.lip_seam.len() >= 15);
    for &[u, l] in &model.rig.lip_seam {
        assert_eq!(
            model.vertices[u as usize], model.vertices[l as usize],
            "{u} {l}"
        );
    }
    let [u, l] = model.stomion_pair().unwrap();
    let pose = facefit::anim::pose::Pose {
        jaw: 12.0,
        ..Default::default()
    };
    let posed = facefit::anim::deform_pose(&model, &pose);
    let gap = (posed.positions[u] - posed.positions[l]).norm();
    assert!(gap > 8.0, "{gap}");
}
