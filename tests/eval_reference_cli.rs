//! `facefit eval --reference` as a user runs it: the real binary on three real photos with
//! reference points (tests/data/realdev: two fronts of one person, a profile of another).
//! Each figure it reports is recomputed here from the files it read and wrote, and
//! references made from the detector's own output, as it is and shifted, check that the
//! scoring gives exactly zero and exactly the shift.

use serde_json::{json, Value};
use std::path::{Path, PathBuf};

mod common;
use common::{facefit, stderr};

const FRONTS: [&str; 2] = ["images/S001-01-t10_01.jpg", "images/S001-02-t10_01.jpg"];
const PROFILE: &str = "images/S027-01-t10_02.jpg";

/// The three-photo set copied into `dir/set` (outputs must not land in the repository).
fn copy_set(dir: &Path) -> PathBuf {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/realdev");
    let set = dir.join("set");
    std::fs::create_dir_all(set.join("images")).unwrap();
    std::fs::copy(src.join("reference.json"), set.join("reference.json")).unwrap();
    for f in FRONTS.iter().chain([&PROFILE]) {
        std::fs::copy(src.join(f), set.join(f)).unwrap();
    }
    set
}

fn load(p: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap()
}

fn dist(a: (f64, f64), b: (f64, f64)) -> f64 {
    ((a.0 - b.0).powi(2) + (a.1 - b.1).powi(2)).sqrt()
}

fn pair(v: &Value) -> (f64, f64) {
    (v[0].as_f64().unwrap(), v[1].as_f64().unwrap())
}

/// The NME of a detected landmark file against one reference entry, written from the
/// README's rule: fronts over the outer-eye-corner distance, sides over sqrt(w h) of the
/// reference points' box; a point the reading lacks or hides costs 1.
fn independent_nme(image: &Value, reading: &Value) -> f64 {
    let view = if image["view"] == "front" {
        "front"
    } else {
        "side"
    };
    let pts = image["points"].as_object().unwrap();
    let norm = if view == "front" {
        dist(
            pair(&pts["right.exocanthion"]),
            pair(&pts["left.exocanthion"]),
        )
    } else {
        let xs: Vec<f64> = pts.values().map(|p| pair(p).0).collect();
        let ys: Vec<f64> = pts.values().map(|p| pair(p).1).collect();
        let span = |v: &[f64]| {
            v.iter().cloned().fold(f64::MIN, f64::max) - v.iter().cloned().fold(f64::MAX, f64::min)
        };
        (span(&xs) * span(&ys)).sqrt()
    };
    let total: f64 = pts
        .iter()
        .map(|(id, p)| {
            let o = &reading["points"][id.as_str()][view];
            match (o["x"].as_f64(), o["y"].as_f64()) {
                (Some(x), Some(y)) if o["hidden"] != true => dist((x, y), pair(p)) / norm,
                _ => 1.0,
            }
        })
        .sum();
    total / pts.len() as f64
}

/// The detected file of `file` under `out`.
fn reading(out: &Path, file: &str) -> Value {
    load(
        &out.join(Path::new(file).with_extension(""))
            .join("landmarks.json"),
    )
}

fn eval(dir: &Path, reference: &str, out: &str) -> std::process::Output {
    facefit(
        &["eval", "--reference", reference, "-o", out, "--jobs", "2"],
        dir,
    )
}

fn photo<'a>(report: &'a Value, id: &str) -> &'a Value {
    report["photos"]
        .as_array()
        .unwrap()
        .iter()
        .find(|p| p["id"] == id)
        .unwrap()
}

#[test]
fn real_photos_are_scored_per_photo_and_per_person_as_the_reference_rule_says() {
    let dir = tempfile::tempdir().unwrap();
    let set = copy_set(dir.path());
    let o = eval(dir.path(), "set/reference.json", "out");
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(
        stdout.contains("front: 2 photos") && stdout.contains("per person: 1 people"),
        "{stdout}"
    );
    let out = dir.path().join("out");
    let report = load(&out.join("eval.json"));
    assert_eq!(report["format"], "facefit-eval-reference");
    assert_eq!(
        (
            report["photos_evaluated"].as_u64(),
            report["people_evaluated"].as_u64()
        ),
        (Some(3), Some(2))
    );
    let reference = load(&set.join("reference.json"));
    let mut fronts = Vec::new();
    for image in reference["images"].as_array().unwrap() {
        let file = image["file"].as_str().unwrap();
        let p = photo(&report, file);
        assert_eq!(p["outcome"], "read", "{file}");
        let mine = independent_nme(image, &reading(&out, file));
        let theirs = p["nme"].as_f64().unwrap();
        assert!((mine - theirs).abs() < 1e-12, "{file}: {mine} vs {theirs}");
        if image["view"] == "front" {
            fronts.push(theirs);
        }
    }
    // One person, S001, with both fronts: their NME is the mean of the two.
    let people = &report["people"]["front"];
    assert_eq!(people["count"], 1);
    let s001 = &people["people"][0];
    assert_eq!(
        (s001["person"].as_str(), s001["photos"].as_u64()),
        (Some("S001"), Some(2))
    );
    let mean = (fronts[0] + fronts[1]) / 2.0;
    assert!((s001["nme"].as_f64().unwrap() - mean).abs() < 1e-12);
    assert!((people["nme_mean"].as_f64().unwrap() - mean).abs() < 1e-12);
    let d = &report["detection"]["front"];
    assert_eq!(d["count"], 2);
    assert_eq!(d["ced"].as_array().unwrap().len(), 101);
    for k in ["auc", "failure_rate", "nme_median"] {
        assert!(d[k].as_f64().is_some(), "{k}");
    }
    assert!(d["points"]["pronasale"]["count"] == 2);
    assert_eq!(report["detection"]["side"]["count"], 1);
    assert_eq!(report["people"]["side"]["people"][0]["person"], "S027");
    assert_eq!(report["facing"]["read"], 1);
    let html = std::fs::read_to_string(out.join("report.html")).unwrap();
    assert!(html.contains("Per person") && html.contains("worst.png") && !html.contains("{{"));
    for needle in ["<script", "src=\"http", "<link"] {
        assert!(!html.contains(needle), "report.html contains {needle}");
    }
    assert!(image::open(out.join("worst.png")).unwrap().width() > 0);
}

/// A reference made of the detector's own placed points in `out`, each moved by `shift`;
/// the profile's `person` set to S001 (the optional key wins over the file name).
fn own_reference(set: &Path, out: &Path, shift: (f64, f64)) -> Value {
    let mut reference = load(&set.join("reference.json"));
    for image in reference["images"].as_array_mut().unwrap() {
        let file = image["file"].as_str().unwrap().to_string();
        let view = if image["view"] == "front" {
            "front"
        } else {
            "side"
        };
        let got = reading(out, &file);
        let mut points = serde_json::Map::new();
        for (id, obs) in got["points"].as_object().unwrap() {
            let o = &obs[view];
            if let (Some(x), Some(y)) = (o["x"].as_f64(), o["y"].as_f64()) {
                points.insert(id.clone(), json!([x + shift.0, y + shift.1]));
            }
        }
        image["points"] = Value::Object(points);
        if view == "side" {
            image["facing"] = got["views"]["side"]["facing"].clone();
            image["person"] = json!("S001");
        }
    }
    reference
}

#[test]
fn a_reference_equal_to_the_detectors_output_scores_zero_and_a_shifted_one_the_shift() {
    let dir = tempfile::tempdir().unwrap();
    let set = copy_set(dir.path());
    let o = eval(dir.path(), "set/reference.json", "first");
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let first = dir.path().join("first");
    // A 3-4-5 shift: every point 5 px off; a shift changes neither the eye-corner
    // distance nor the box, so each photo's NME is 5 px over its normaliser.
    for (name, shift, px) in [("own", (0.0, 0.0), 0.0), ("shifted", (3.0, 4.0), 5.0)] {
        let reference = own_reference(&set, &first, shift);
        let file = set.join(format!("{name}.json"));
        std::fs::write(&file, serde_json::to_string(&reference).unwrap()).unwrap();
        let o = eval(dir.path(), &format!("set/{name}.json"), name);
        assert_eq!(o.status.code(), Some(0), "{name}: {}", stderr(&o));
        let report = load(&dir.path().join(name).join("eval.json"));
        for p in report["photos"].as_array().unwrap() {
            let want = px / p["norm_px"].as_f64().unwrap();
            let got = p["nme"].as_f64().unwrap();
            assert!(
                (got - want).abs() < 1e-9,
                "{name} {}: {got} vs {want}",
                p["id"]
            );
        }
        // The profile now belongs to S001: one person in each view.
        assert_eq!(report["people"]["side"]["people"][0]["person"], "S001");
        assert_eq!(report["people_evaluated"], 1);
    }
}

#[test]
fn subject_folders_with_reference_landmark_files_are_read_too() {
    let dir = tempfile::tempdir().unwrap();
    let set = copy_set(dir.path());
    let o = eval(dir.path(), "set/reference.json", "first");
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    // Each photo in its own subject folder with the detector's file as its reference.
    let subjects = dir.path().join("subjects");
    for (i, file) in FRONTS.iter().chain([&PROFILE]).enumerate() {
        let sub = subjects.join(format!("S00{i}-x"));
        std::fs::create_dir_all(&sub).unwrap();
        std::fs::copy(set.join(file), sub.join("photo.jpg")).unwrap();
        let mut lm = reading(&dir.path().join("first"), file);
        for v in ["front", "side"] {
            if lm["views"].get(v).is_some() {
                lm["views"][v]["image"] = json!("photo.jpg");
            }
        }
        std::fs::write(sub.join("reference.json"), lm.to_string()).unwrap();
    }
    std::fs::create_dir_all(subjects.join("notes")).unwrap();
    let o = eval(dir.path(), "subjects", "folders");
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("notes: no reference.json, skipped"),
        "{}",
        stderr(&o)
    );
    let report = load(&dir.path().join("folders/eval.json"));
    assert_eq!(report["photos_evaluated"], 3);
    assert_eq!(
        report["people_evaluated"], 3,
        "S000, S001, S002 from the folder names"
    );
    for p in report["photos"].as_array().unwrap() {
        assert_eq!(p["nme"].as_f64(), Some(0.0), "{}", p["id"]);
    }
}

#[test]
fn a_missing_photo_is_reported_as_failed_and_the_others_go_on() {
    let dir = tempfile::tempdir().unwrap();
    let set = copy_set(dir.path());
    std::fs::remove_file(set.join(FRONTS[1])).unwrap();
    let o = eval(dir.path(), "set/reference.json", "out");
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("S001-02-t10_01.jpg: not read"),
        "{}",
        stderr(&o)
    );
    let report = load(&dir.path().join("out/eval.json"));
    assert_eq!(report["photos_failed"], 1);
    let p = photo(&report, FRONTS[1]);
    assert_eq!(
        (p["outcome"].as_str(), p["refused"].as_bool()),
        (Some("failed"), Some(true))
    );
    let d = &report["detection"]["front"];
    assert_eq!(
        (d["count"].as_u64(), d["refused"].as_u64()),
        (Some(2), Some(1))
    );
    assert!(
        d["failure_rate"].as_f64().unwrap() >= 0.5,
        "the failure counts"
    );
    assert!(
        report["people"]["front"]["people"][0]["nme"].is_null(),
        "S001 fails"
    );
    assert_eq!(photo(&report, FRONTS[0])["outcome"], "read");
    // With no photo left, the command fails with one line.
    for f in FRONTS[..1].iter().chain([&PROFILE]) {
        std::fs::remove_file(set.join(f)).unwrap();
    }
    let o = eval(dir.path(), "set/reference.json", "out");
    assert_eq!(o.status.code(), Some(1));
    assert!(
        stderr(&o).contains("none of 3 photos could be read"),
        "{}",
        stderr(&o)
    );
}

#[test]
fn a_bad_reference_file_is_one_line_naming_it_and_the_problem() {
    let dir = tempfile::tempdir().unwrap();
    let set = copy_set(dir.path());
    let mut reference = load(&set.join("reference.json"));
    reference["images"][2]["points"]["left.cheek"] = json!([10, 10]);
    std::fs::write(set.join("bad.json"), reference.to_string()).unwrap();
    std::fs::write(set.join("broken.json"), "{\"images\": [").unwrap();
    for (file, needle, code) in [
        (
            "set/bad.json",
            "images[2]: images/S027-01-t10_02.jpg: points: unknown landmark id 'left.cheek'",
            1,
        ),
        ("set/broken.json", "not valid JSON", 1),
        (
            "set/none.json",
            "--reference set/none.json: no such file",
            2,
        ),
    ] {
        let o = eval(dir.path(), file, "out");
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(code), "{file}: {err}");
        assert!(err.contains(file) && err.contains(needle), "{file}: {err}");
        assert_eq!(err.trim_end().lines().count(), 1, "{err}");
        assert!(!dir.path().join("out/eval.json").exists());
    }
    // A set and a reference together is a usage error.
    let o = facefit(
        &["eval", "set", "--reference", "set/reference.json"],
        dir.path(),
    );
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
}

/// Real fronts read within this NME of their reference: about twice what the detector
/// scores on these two photos, and below the 0.068 and 0.076 of the local detectors alone.
const HELD_OUT_FRONT_NME: f64 = 0.04;

#[test]
fn fronts_of_a_person_the_regressor_never_learnt_from_are_read_within_four_percent() {
    // S001's number is odd: the front regressor was learnt from the even-numbered people.
    let dir = tempfile::tempdir().unwrap();
    let set = copy_set(dir.path());
    let out = eval(dir.path(), "set/reference.json", "out");
    assert!(out.status.success(), "{}", stderr(&out));
    let reference = load(&set.join("reference.json"));
    for image in reference["images"].as_array().unwrap() {
        let file = image["file"].as_str().unwrap();
        if image["view"] != "front" {
            continue;
        }
        let nme = independent_nme(image, &reading(&dir.path().join("out"), file));
        assert!(nme < HELD_OUT_FRONT_NME, "{file}: NME {nme:.4}");
    }
}

#[test]
fn the_operator_loop_counts_manual_points_until_each_photo_is_within_its_target() {
    let dir = tempfile::tempdir().unwrap();
    let set = copy_set(dir.path());
    let reference = set.join("reference.json");
    let o = facefit(
        &[
            "eval",
            "--reference",
            reference.to_str().unwrap(),
            "-o",
            "out",
            "--jobs",
            "2",
            "--operator",
        ],
        dir.path(),
    );
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(stdout.contains("operator front:"), "{stdout}");
    let report = load(&dir.path().join("out/eval.json"));
    let op = &report["operator"];
    let refs = load(&reference);
    let max = op["config"]["max_points"].as_u64().unwrap();
    for run in op["runs"].as_array().unwrap() {
        let id = run["id"].as_str().unwrap();
        let target = op["views"][run["view"].as_str().unwrap()]["target"]
            .as_f64()
            .unwrap();
        // Every test photo converges within the cap, to an NME within its target.
        let n = run["manual_points"]
            .as_u64()
            .unwrap_or_else(|| panic!("{run}"));
        assert!(n <= max, "{run}");
        assert_eq!(run["steps"].as_array().unwrap().len() as u64, n, "{run}");
        assert!(run["nme_end"].as_f64().unwrap() <= target, "{run}");
        // A view already within its target counts 0, one beyond it at least 1.
        let start = run["nme_start"].as_f64().unwrap();
        assert_eq!(n == 0, start <= target, "{run}");
        // The final file holds each placed point as manual at its reference position,
        // and its NME recomputed from the README's rule is the one reported.
        let file = load(
            &dir.path()
                .join("out/operator")
                .join(Path::new(id).with_extension(""))
                .join("landmarks.json"),
        );
        let image = refs["images"]
            .as_array()
            .unwrap()
            .iter()
            .find(|i| i["file"] == id)
            .unwrap();
        let view = if image["view"] == "front" {
            "front"
        } else {
            "side"
        };
        for step in run["steps"].as_array().unwrap() {
            let pid = step[0].as_str().unwrap();
            let o = &file["points"][pid][view];
            assert_eq!(o["source"], "manual", "{pid} in {id}");
            let at = pair(&image["points"][pid]);
            assert!(dist((o["x"].as_f64().unwrap(), o["y"].as_f64().unwrap()), at) < 1e-6);
        }
        let nme = independent_nme(image, &file);
        assert!(
            (nme - run["nme_end"].as_f64().unwrap()).abs() < 1e-9,
            "{id}: {nme} vs {run}"
        );
    }
    let front = &op["views"]["front"];
    assert_eq!(front["photos"], 2);
    let counts: u64 = front["distribution"]
        .as_object()
        .unwrap()
        .values()
        .map(|v| v.as_u64().unwrap())
        .sum();
    assert_eq!(counts, front["converged"].as_u64().unwrap());
    let html = std::fs::read_to_string(dir.path().join("out/report.html")).unwrap();
    assert!(
        html.contains("Operator effort"),
        "the HTML report has the figures"
    );
}
