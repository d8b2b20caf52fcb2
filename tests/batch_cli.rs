//! `facefit batch` as a user runs it: the real binary in a temp dir, over small photo sets
//! made of copies of the bundled sample photos (so detection is known to work) plus one
//! subject of every broken kind, checking statuses, reasons, exit codes, resuming after a
//! SIGKILL, skipping what is up to date, and sharding with a merge.

use serde_json::Value;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant, SystemTime};

mod common;
use common::facefit;

/// A small atlas keeps each fit quick; batch mechanics do not depend on it.
const TEXTURE: &str = "128";

fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

fn sample() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("data/samples/s001")
}

fn batch(cwd: &Path, extra: &[&str]) -> Output {
    batch_to(cwd, "out", extra)
}

fn batch_to(cwd: &Path, out: &str, extra: &[&str]) -> Output {
    let mut args = vec!["batch", "in", "-o", out, "--texture-size", TEXTURE];
    args.extend_from_slice(extra);
    facefit(&args, cwd)
}

/// A subject folder `in/<id>` with copies of the sample's photos.
fn good_subject(root: &Path, id: &str) -> PathBuf {
    let d = root.join("in").join(id);
    std::fs::create_dir_all(&d).unwrap();
    for f in ["front.png", "side.png"] {
        std::fs::copy(sample().join(f), d.join(f)).unwrap();
    }
    d
}

/// The sample's seen truth points as manual ones, cut down to two operator points (front
/// view), the rest left for the detector: what an operator's partial correction looks like.
fn operator_file(x: f64) -> String {
    let full: Value = serde_json::to_value(facefit::sample::sample_landmarks().unwrap()).unwrap();
    let mut file = full.clone();
    let points = file["points"].as_object_mut().unwrap();
    points.clear();
    for id in ["glabella", "pronasale"] {
        let mut p = full["points"][id]["front"].clone();
        if id == "pronasale" {
            p["x"] = Value::from(x);
        }
        points.insert(id.into(), serde_json::json!({ "front": p }));
    }
    serde_json::to_string_pretty(&file).unwrap()
}

/// Every broken kind of the issue, plus good subjects: returns the ids of the broken ones.
fn broken_subjects(root: &Path) {
    let input = root.join("in");
    // A truncated JPEG: the sample's front photo encoded as JPEG and cut in half.
    let d = good_subject(root, "bad-jpeg");
    std::fs::remove_file(d.join("front.png")).unwrap();
    let img = image::open(sample().join("front.png")).unwrap();
    let mut jpg = Vec::new();
    img.write_to(
        &mut std::io::Cursor::new(&mut jpg),
        image::ImageFormat::Jpeg,
    )
    .unwrap();
    std::fs::write(d.join("front.jpg"), &jpg[..jpg.len() / 2]).unwrap();
    // A photo of a wall for the front.
    let d = good_subject(root, "wall");
    let wall = image::RgbImage::from_fn(480, 600, |x, y| {
        let t = ((x * 7 + y * 13) % 5) as u8;
        image::Rgb([200 + t, 195 + (y / 60) as u8, 185 + t])
    });
    wall.save(d.join("front.png")).unwrap();
    // No side photo.
    let d = good_subject(root, "front-only");
    std::fs::remove_file(d.join("side.png")).unwrap();
    // A landmark file with NaN.
    let d = good_subject(root, "nan");
    let nan = operator_file(400.0).replacen("\"x\": 400.0", "\"x\": NaN", 1);
    assert!(nan.contains("NaN"));
    std::fs::write(d.join("landmarks.json"), nan).unwrap();
    // An empty folder.
    std::fs::create_dir_all(input.join("empty")).unwrap();
}

fn summary(root: &Path) -> Value {
    summary_at(&root.join("out"))
}

fn summary_at(out: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap()
}

fn records(s: &Value) -> BTreeMap<String, Value> {
    s["subjects"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| (r["subject"].as_str().unwrap().to_owned(), r.clone()))
        .collect()
}

fn status_of(s: &Value) -> BTreeMap<String, String> {
    records(s)
        .into_iter()
        .map(|(k, r)| (k, r["status"].as_str().unwrap().to_owned()))
        .collect()
}

/// A summary's subjects without what legitimately differs between two runs of the same set:
/// timings, and "skipped" (done by an earlier run) versus "done".
fn comparable(s: &Value) -> Value {
    let mut s = s.clone();
    for r in s["subjects"].as_array_mut().unwrap() {
        r.as_object_mut().unwrap().remove("timings_ms");
        if r["status"] == "skipped" {
            r["status"] = "done".into();
        }
    }
    s["subjects"].clone()
}

/// Every file under `dir` with its modification time.
fn mtimes(dir: &Path) -> BTreeMap<PathBuf, SystemTime> {
    let mut out = BTreeMap::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap().flatten() {
            let p = e.path();
            if p.is_dir() {
                stack.push(p);
            } else {
                out.insert(p.clone(), e.metadata().unwrap().modified().unwrap());
            }
        }
    }
    out
}

/// Every `.json` under `dir` parses, and no file but a temporary is unfinished.
fn assert_every_json_parses(dir: &Path) {
    for p in mtimes(dir).keys() {
        let name = p.file_name().unwrap().to_string_lossy();
        if name.ends_with(".tmp") {
            continue;
        }
        if name.ends_with(".json") {
            let t = std::fs::read_to_string(p).unwrap();
            serde_json::from_str::<Value>(&t)
                .unwrap_or_else(|e| panic!("{} is half-written: {e}", p.display()));
        }
    }
}

fn digest_tree(dir: &Path) -> BTreeMap<PathBuf, Vec<u8>> {
    mtimes(dir)
        .into_keys()
        .map(|p| {
            let b = std::fs::read(&p).unwrap();
            (p, b)
        })
        .collect()
}

#[test]
fn a_set_with_every_broken_kind_fits_the_rest_exits_3_and_a_rerun_redoes_only_edits() {
    let dir = tempfile::tempdir().unwrap();
    let root = dir.path();
    good_subject(root, "good-a");
    good_subject(root, "good-b");
    let op = good_subject(root, "operator");
    std::fs::write(op.join("landmarks.json"), operator_file(401.5)).unwrap();
    broken_subjects(root);
    let input_before = digest_tree(&root.join("in"));

    let o = batch(root, &["--jobs", "2"]);
    let (out, err) = (text(&o.stdout), text(&o.stderr));
    assert_eq!(o.status.code(), Some(3), "stdout: {out}\nstderr: {err}");
    let s = summary(root);
    let r = records(&s);
    let want = [
        ("bad-jpeg", "failed"),
        ("empty", "failed"),
        ("front-only", "done"),
        ("good-a", "done"),
        ("good-b", "done"),
        ("nan", "failed"),
        ("operator", "done"),
        ("wall", "failed"),
    ];
    let got = status_of(&s);
    assert_eq!(
        got,
        want.iter()
            .map(|(a, b)| (a.to_string(), b.to_string()))
            .collect(),
    );
    assert!(
        out.contains("4 done, 0 skipped, 4 failed; summary in out/summary.json"),
        "{out}"
    );
    // Not a terminal: no progress bar, one line per failed subject.
    assert!(!err.contains('\r') && !err.contains("ETA"), "{err}");
    assert_eq!(err.lines().count(), 4, "{err}");
    let reason = |id: &str| r[id]["reason"].as_str().unwrap().to_owned();
    for (id, needles) in [
        ("bad-jpeg", &["front.jpg", "truncated"][..]),
        ("wall", &["no face found in", "wall/front.png"][..]),
        ("nan", &["nan/landmarks.json", "NaN"][..]),
        ("empty", &["empty", "no photo"][..]),
    ] {
        let why = reason(id);
        assert!(!why.contains('\n'), "{id}: one line: {why}");
        for n in needles {
            assert!(why.contains(n), "{id}: expected '{n}' in: {why}");
        }
    }
    let front_only = &r["front-only"];
    assert_eq!(front_only["views"], "front");
    let warned = front_only["warnings"].as_array().unwrap();
    assert!(
        warned[0].as_str().unwrap().contains("side photo missing"),
        "{warned:?}"
    );
    for id in ["good-a", "front-only", "operator"] {
        for f in [
            "landmarks.json",
            "model.json",
            "face.glb",
            "face.obj",
            "batch.json",
        ] {
            assert!(root.join("out").join(id).join(f).is_file(), "{id}/{f}");
        }
        assert!(
            r[id]["confidence_min"].as_f64().unwrap() <= r[id]["confidence_mean"].as_f64().unwrap()
        );
    }
    let csv = std::fs::read_to_string(root.join("out/summary.csv")).unwrap();
    assert_eq!(csv.lines().count(), 9, "{csv}");
    assert!(csv.lines().nth(1).unwrap().starts_with("bad-jpeg,failed,"));
    // The operator's points are kept exactly, the photos named from OUT, IN untouched.
    let lm: Value = serde_json::from_str(
        &std::fs::read_to_string(root.join("out/operator/landmarks.json")).unwrap(),
    )
    .unwrap();
    assert_eq!(lm["points"]["pronasale"]["front"]["x"], 401.5);
    assert_eq!(lm["points"]["pronasale"]["front"]["source"], "manual");
    assert_eq!(lm["views"]["front"]["image"], "front.png");
    assert_eq!(
        std::fs::read(root.join("out/operator/front.png")).unwrap(),
        std::fs::read(op.join("front.png")).unwrap()
    );
    assert!(
        digest_tree(&root.join("in")) == input_before,
        "IN was written"
    );
    assert_every_json_parses(&root.join("out"));

    // Nothing changed: everything done is skipped, nothing is rewritten but the summary.
    let before = mtimes(&root.join("out"));
    let started = Instant::now();
    let o = batch(root, &["--jobs", "2"]);
    assert_eq!(o.status.code(), Some(3), "{}", text(&o.stderr));
    assert!(
        text(&o.stdout).contains("0 done, 4 skipped, 4 failed"),
        "{}",
        text(&o.stdout)
    );
    assert!(started.elapsed() < Duration::from_secs(20));
    let after = mtimes(&root.join("out"));
    for (p, t) in &before {
        let in_done = ["good-a", "good-b", "operator", "front-only"]
            .iter()
            .any(|id| p.starts_with(root.join("out").join(id)));
        if in_done {
            assert_eq!(after.get(p), Some(t), "{} was rewritten", p.display());
        }
    }
    assert_eq!(comparable(&summary(root)), comparable(&s));

    // The operator moves a point: only that subject is redone, and follows the edit.
    std::fs::write(op.join("landmarks.json"), operator_file(404.0)).unwrap();
    let o = batch(root, &["--jobs", "2"]);
    assert_eq!(o.status.code(), Some(3));
    let st = status_of(&summary(root));
    assert_eq!(st["operator"], "done");
    for id in ["good-a", "good-b", "front-only"] {
        assert_eq!(st[id], "skipped", "{id}");
    }
    let lm: Value = serde_json::from_str(
        &std::fs::read_to_string(root.join("out/operator/landmarks.json")).unwrap(),
    )
    .unwrap();
    assert_eq!(lm["points"]["pronasale"]["front"]["x"], 404.0);

    // An edit in review (of OUT's landmark file) is kept and redoes that subject only.
    let out_lm = root.join("out/good-a/landmarks.json");
    let mut edited: Value =
        serde_json::from_str(&std::fs::read_to_string(&out_lm).unwrap()).unwrap();
    edited["points"]["stomion"]["front"] =
        serde_json::json!({"x": 398.25, "y": 640.5, "source": "manual"});
    std::fs::write(&out_lm, serde_json::to_string_pretty(&edited).unwrap()).unwrap();
    // A fixed subject is retried: the wall's front photo replaced by a real one.
    std::fs::copy(sample().join("front.png"), root.join("in/wall/front.png")).unwrap();
    let o = batch(root, &["--jobs", "2"]);
    assert_eq!(o.status.code(), Some(3));
    let st = status_of(&summary(root));
    assert_eq!(st["wall"], "done");
    assert_eq!(st["good-a"], "done");
    assert_eq!(st["good-b"], "skipped");
    let lm: Value = serde_json::from_str(&std::fs::read_to_string(&out_lm).unwrap()).unwrap();
    assert_eq!(lm["points"]["stomion"]["front"]["x"], 398.25);
    assert_eq!(lm["points"]["stomion"]["front"]["source"], "manual");

    // --force redoes every subject.
    let o = batch(root, &["--jobs", "2", "--force"]);
    assert!(text(&o.stdout).contains("5 done, 0 skipped, 3 failed"));
}

/// Subject folders `in/k00..` of sample copies.
fn sample_set(root: &Path, n: usize) -> Vec<String> {
    (0..n)
        .map(|i| {
            let id = format!("k{i:02}");
            good_subject(root, &id);
            id
        })
        .collect()
}

#[test]
fn a_batch_killed_midway_resumes_to_the_same_summary_as_an_uninterrupted_run() {
    let dir = tempfile::tempdir().unwrap();
    let root = dir.path();
    let n = 6;
    sample_set(root, n);
    std::fs::create_dir_all(root.join("in/zz-empty")).unwrap();
    let o = batch_to(root, "whole", &["--jobs", "1"]);
    assert_eq!(o.status.code(), Some(3), "{}", text(&o.stderr));
    let uninterrupted = summary_at(&root.join("whole"));

    let mut child = Command::new(env!("CARGO_BIN_EXE_facefit"))
        .args([
            "batch",
            "in",
            "-o",
            "out",
            "--texture-size",
            TEXTURE,
            "--jobs",
            "1",
        ])
        .current_dir(root)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let markers = || {
        std::fs::read_dir(root.join("out"))
            .map(|d| {
                d.flatten()
                    .filter(|e| e.path().join("batch.json").is_file())
                    .count()
            })
            .unwrap_or(0)
    };
    let deadline = Instant::now() + Duration::from_secs(120);
    while markers() < 2 && Instant::now() < deadline {
        std::thread::sleep(Duration::from_millis(5));
    }
    child.kill().unwrap(); // SIGKILL on unix
    child.wait().unwrap();
    let finished = markers();
    assert!(
        (2..n + 1).contains(&finished),
        "killed after {finished} of {} subjects: not midway",
        n + 1
    );
    assert!(!root.join("out/summary.json").exists());
    assert_every_json_parses(&root.join("out"));

    let o = batch(root, &["--jobs", "1"]);
    assert_eq!(o.status.code(), Some(3), "{}", text(&o.stderr));
    let resumed = summary(root);
    let skipped = resumed["counts"]["skipped"].as_u64().unwrap() as usize;
    assert!(skipped >= 2 && skipped < n, "{skipped} skipped");
    assert_eq!(comparable(&resumed), comparable(&uninterrupted));
    // No temporary is left behind by the resumed run.
    let temps: Vec<_> = mtimes(&root.join("out"))
        .into_keys()
        .filter(|p| p.to_string_lossy().ends_with(".tmp"))
        .collect();
    assert!(temps.is_empty(), "{temps:?}");
}

#[test]
fn shards_split_the_set_disjointly_and_merge_into_the_unsharded_summary() {
    let dir = tempfile::tempdir().unwrap();
    let root = dir.path();
    // Mostly empty folders: they fail at once, and sharding only looks at ids.
    sample_set(root, 2);
    for i in 0..14 {
        std::fs::create_dir_all(root.join(format!("in/e{i:02}"))).unwrap();
    }
    let o = batch(root, &[]);
    assert_eq!(o.status.code(), Some(3), "{}", text(&o.stderr));
    let whole = summary(root);
    std::fs::rename(root.join("out"), root.join("whole")).unwrap();

    let mut seen = BTreeMap::new();
    for k in 0..3 {
        let shard = format!("{k}/3");
        let o = batch(root, &["--shard", &shard]);
        assert!(
            matches!(o.status.code(), Some(0 | 3)),
            "{}",
            text(&o.stderr)
        );
        assert!(text(&o.stdout).contains(&format!("(shard {shard})")));
        let part: Value = serde_json::from_str(
            &std::fs::read_to_string(root.join(format!("out/summary-shard-{k}-of-3.json")))
                .unwrap(),
        )
        .unwrap();
        assert_eq!(part["shard"]["index"], k);
        for id in records(&part).into_keys() {
            assert!(seen.insert(id.clone(), k).is_none(), "{id} in two shards");
        }
    }
    assert_eq!(seen.len(), 16);
    assert!(!root.join("out/summary.json").exists());
    let o = facefit(&["batch", "--merge", "out"], root);
    assert_eq!(o.status.code(), Some(3), "{}", text(&o.stderr));
    assert_eq!(comparable(&summary(root)), comparable(&whole));

    // Adding subjects moves none of the existing ones to another shard.
    for i in 14..40 {
        std::fs::create_dir_all(root.join(format!("in/e{i:02}"))).unwrap();
    }
    let o = batch_to(root, "out2", &["--shard", "1/3"]);
    assert!(matches!(o.status.code(), Some(0 | 3)));
    let part: Value = serde_json::from_str(
        &std::fs::read_to_string(root.join("out2/summary-shard-1-of-3.json")).unwrap(),
    )
    .unwrap();
    let now: Vec<String> = records(&part).into_keys().collect();
    for (id, k) in &seen {
        assert_eq!(now.contains(id), *k == 1, "{id} moved");
    }
}

#[test]
fn bad_flags_are_refused_with_exit_2_and_one_line_before_any_work() {
    let dir = tempfile::tempdir().unwrap();
    let root = dir.path();
    std::fs::create_dir_all(root.join("in/s1")).unwrap();
    std::fs::write(root.join("file"), b"x").unwrap();
    for (args, needle) in [
        (vec!["batch", "in", "-o", "out", "--jobs", "0"], "--jobs 0"),
        (
            vec!["batch", "in", "-o", "out", "--shard", "3/3"],
            "--shard 3/3",
        ),
        (
            vec!["batch", "in", "-o", "out", "--shard", "x"],
            "--shard x",
        ),
        (
            vec!["batch", "in", "-o", "in/s1/out"],
            "inside the photo set",
        ),
        (
            vec!["batch", "missing", "-o", "out"],
            "missing: is not a folder",
        ),
        (
            vec!["batch", "in", "-o", "file"],
            "exists and is not a folder",
        ),
        (vec!["batch", "--merge", "nowhere"], "--merge nowhere"),
    ] {
        let o = facefit(&args, root);
        let err = text(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        assert_eq!(err.trim_end().lines().count(), 1, "{args:?}: {err}");
        assert!(
            err.contains(needle),
            "{args:?}: expected '{needle}' in {err}"
        );
        assert!(!root.join("out").exists(), "{args:?} did work");
    }
    // A merge with no shard summaries is a failure naming the folder.
    std::fs::create_dir_all(root.join("empty")).unwrap();
    let o = facefit(&["batch", "--merge", "empty"], root);
    assert_eq!(o.status.code(), Some(1));
    assert!(text(&o.stderr).contains("no summary-shard-K-of-N.json"));
}
