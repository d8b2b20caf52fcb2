//! `facefit eval` as a user runs it: the real binary in a temp dir, on a tiny set made by
//! `facefit synth`; the NME it reports is recomputed here from the files it read and wrote,
//! by code independent of the library's.

use serde_json::Value;
use std::path::Path;

mod common;
use common::{facefit, stderr};

/// Small photos keep the test quick; at 400 x 500 the detector still finds the faces.
const SIZE: &str = "400x500";
const COUNT: &str = "3";

fn load(p: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap()
}

fn xy(v: &Value) -> Option<(f64, f64)> {
    Some((v.get("x")?.as_f64()?, v.get("y")?.as_f64()?))
}

/// The spec's NME (docs/landmarks.md) of `got` against `truth` in `view`, written from the
/// spec's text: front over the exocanthia's distance, side over sqrt(w h) of the truth's
/// seen points' box; truth-hidden points skipped; a visible point the detector hid costs 1.
fn independent_nme(got: &Value, truth: &Value, view: &str) -> f64 {
    let pts = truth["points"].as_object().unwrap();
    let seen: Vec<(&String, (f64, f64))> = pts
        .iter()
        .filter_map(|(k, p)| xy(&p[view]).map(|q| (k, q)))
        .collect();
    let norm = if view == "front" {
        let a = xy(&pts["left.exocanthion"]["front"]).unwrap();
        let b = xy(&pts["right.exocanthion"]["front"]).unwrap();
        ((a.0 - b.0).powi(2) + (a.1 - b.1).powi(2)).sqrt()
    } else {
        let xs: Vec<f64> = seen.iter().map(|(_, p)| p.0).collect();
        let ys: Vec<f64> = seen.iter().map(|(_, p)| p.1).collect();
        let span = |v: &[f64]| {
            v.iter().cloned().fold(f64::NEG_INFINITY, f64::max)
                - v.iter().cloned().fold(f64::INFINITY, f64::min)
        };
        (span(&xs) * span(&ys)).sqrt()
    };
    let total: f64 = seen
        .iter()
        .map(|(k, (tx, ty))| match xy(&got["points"][k.as_str()][view]) {
            Some((gx, gy)) => ((gx - tx).powi(2) + (gy - ty).powi(2)).sqrt() / norm,
            None => 1.0,
        })
        .sum();
    total / seen.len() as f64
}

#[test]
fn eval_on_a_tiny_synthetic_set_reports_nme_that_recomputes_exactly() {
    let dir = tempfile::tempdir().unwrap();
    let o = facefit(
        &[
            "synth", "--count", COUNT, "--seed", "21", "--size", SIZE, "-o", "set",
        ],
        dir.path(),
    );
    assert_eq!(o.status.code(), Some(0), "synth: {}", stderr(&o));
    // A subject folder without truth is skipped with a warning, not fatal.
    std::fs::create_dir_all(dir.path().join("set/notes")).unwrap();
    let before: Vec<_> = walk(&dir.path().join("set"));

    let o = facefit(&["eval", "set", "-o", "out", "--jobs", "2"], dir.path());
    assert_eq!(o.status.code(), Some(0), "eval: {}", stderr(&o));
    assert!(
        stderr(&o).contains("notes: no truth.json, skipped"),
        "{}",
        stderr(&o)
    );
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(
        stdout.contains("front:") && stdout.contains("fit from truth points"),
        "{stdout}"
    );
    // Nothing was written into the set.
    assert_eq!(walk(&dir.path().join("set")), before);

    let out = dir.path().join("out");
    let report = load(&out.join("eval.json"));
    assert_eq!(report["format"], "facefit-eval");
    assert_eq!(report["subjects_evaluated"], 3);
    assert_eq!(report["skipped"], serde_json::json!(["notes"]));
    for view in ["front", "side"] {
        let d = &report["detection"][view];
        assert_eq!(d["count"], 3, "{view}");
        for k in ["nme_mean", "nme_median", "failure_rate", "auc"] {
            assert!(d.get(k).is_some(), "{view} {k}");
        }
        let auc = d["auc"].as_f64().unwrap();
        assert!((0.0..=1.0).contains(&auc), "{view} AUC {auc}");
        assert_eq!(d["ced"].as_array().unwrap().len(), 101);
        assert!(d["points"].as_object().unwrap().len() >= 9);
        assert_eq!(d["confidence"]["bands"].as_array().unwrap().len(), 5);
    }
    for src in ["auto", "truth"] {
        let f = &report["fit"][src];
        assert!(f["measured"].as_u64().unwrap() + f["failed"].as_u64().unwrap() == 3);
    }
    // From truth points the fit must be measured on every subject, and close: the clean
    // preset's truth points are exact.
    let t = &report["fit"]["truth"];
    assert_eq!(t["measured"], 3);
    let rmse = t["facemask"]["rmse_mm"].as_f64().unwrap();
    assert!(rmse > 0.0 && rmse < 5.0, "fit from truth: {rmse} mm");
    for r in ["eyes", "nose", "mouth", "outline"] {
        assert!(t["regions"][r]["rmse_mm"].as_f64().is_some(), "{r}");
    }

    // The NME of every subject and view, recomputed independently, to 1e-9.
    let subjects = report["subjects"].as_array().unwrap();
    assert_eq!(subjects.len(), 3);
    let ids: Vec<&str> = subjects.iter().map(|s| s["id"].as_str().unwrap()).collect();
    assert_eq!(ids, ["s0000", "s0001", "s0002"], "sorted by id");
    let mut checked = 0;
    for s in subjects {
        let id = s["id"].as_str().unwrap();
        let truth = load(&dir.path().join("set").join(id).join("truth.json"));
        let lm = out.join(id).join("landmarks.json");
        for view in ["front", "side"] {
            let rec = &s["views"][view];
            if rec["refused"] == true {
                assert!(rec["nme"].is_null());
                continue;
            }
            let got = load(&lm);
            let mine = independent_nme(&got, &truth, view);
            let theirs = rec["nme"].as_f64().unwrap();
            assert!(
                (mine - theirs).abs() <= 1e-9,
                "{id} {view}: {mine} vs {theirs}"
            );
            checked += 1;
        }
    }
    assert!(checked >= 4, "only {checked} views answered");
    // The set's mean front NME is the mean of the subjects' front NMEs.
    let fronts: Vec<f64> = subjects
        .iter()
        .filter_map(|s| s["views"]["front"]["nme"].as_f64())
        .collect();
    let mean = fronts.iter().sum::<f64>() / fronts.len() as f64;
    let reported = report["detection"]["front"]["nme_mean"].as_f64().unwrap();
    assert!((mean - reported).abs() < 1e-12);

    let html = std::fs::read_to_string(out.join("report.html")).unwrap();
    assert!(html.contains("<svg") && html.contains("worst.png"));
    // Self-contained: no script and nothing fetched from elsewhere.
    for needle in ["<script", "src=\"http", "href=\"http", "<link"] {
        assert!(!html.contains(needle), "report.html contains {needle}");
    }
    assert!(!html.contains("{{"));
    let sheet = image::open(out.join("worst.png")).unwrap();
    assert!(sheet.width() > 0);

    // A second run gives the same eval.json but for the timings.
    let o = facefit(&["eval", "set", "-o", "out", "--jobs", "1"], dir.path());
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let mut again = load(&out.join("eval.json"));
    let mut first = report.clone();
    again["timings"] = Value::Null;
    first["timings"] = Value::Null;
    assert!(again == first, "eval.json differs between runs");
}

fn walk(dir: &Path) -> Vec<(String, u64)> {
    let mut v = Vec::new();
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            v.extend(walk(&p));
        } else {
            v.push((p.display().to_string(), p.metadata().unwrap().len()));
        }
    }
    v.sort();
    v
}

#[test]
fn a_missing_set_is_a_usage_error_naming_it() {
    let dir = tempfile::tempdir().unwrap();
    let o = facefit(&["eval", "nowhere"], dir.path());
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("nowhere"), "{}", stderr(&o));
    assert_eq!(stderr(&o).trim_end().lines().count(), 1);
}

#[test]
fn a_set_without_any_truth_file_fails_with_one_clear_line() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::create_dir_all(dir.path().join("set/a")).unwrap();
    let o = facefit(&["eval", "set"], dir.path());
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    let err = stderr(&o);
    assert!(err.contains("no subject folder has a truth.json"), "{err}");
    assert!(!dir.path().join("set/eval/eval.json").exists());
}

#[test]
fn a_corrupt_truth_file_is_recorded_and_the_other_subjects_go_on() {
    let dir = tempfile::tempdir().unwrap();
    let o = facefit(
        &[
            "synth", "--count", "2", "--seed", "4", "--size", SIZE, "-o", "set",
        ],
        dir.path(),
    );
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    std::fs::write(dir.path().join("set/s0001/truth.json"), "{ not json").unwrap();
    let o = facefit(&["eval", "set", "--worst", "1"], dir.path());
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("s0001: not evaluated"),
        "{}",
        stderr(&o)
    );
    let report = load(&dir.path().join("set/eval/eval.json"));
    assert_eq!(report["subjects_failed"], 1);
    let bad = &report["subjects"][1];
    assert_eq!(bad["id"], "s0001");
    assert!(
        bad["error"].as_str().unwrap().contains("truth.json"),
        "{bad}"
    );
    assert_eq!(report["detection"]["front"]["count"], 1);
}
