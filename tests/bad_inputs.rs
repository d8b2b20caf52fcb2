//! The bad-input corpus (`tests/data/bad/`: photos, landmarks, sequences and speech tracks,
//! written by `scripts/make_bad_corpus.py`, plus the cases only a running system can make:
//! a device, a FIFO, a folder, a file above its limit, broken models) through the real
//! binary. Every case must exit 1 with one line on
//! stderr naming the file, leave no output behind, print no number of 20 digits or more,
//! and keep the child's peak memory under [`MAX_CHILD_RSS_KIB`].
//!
//! One test in its own crate: the peak is read from `getrusage(RUSAGE_CHILDREN)`, which
//! covers every child this process waited for, so no other test may run children beside it.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::time::{Duration, Instant};

/// Peak resident memory allowed to any child, KiB: a refusal costs no more than starting
/// up (19 MiB measured, the most of any case); 64 MiB leaves room for a larger build, and
/// is far below what an unbounded read costs (`/dev/zero` as a photo grew past 20 GB).
const MAX_CHILD_RSS_KIB: i64 = 64 * 1024;
/// Longest any refusal may take: a FIFO or device must not block.
const MAX_CASE_TIME: Duration = Duration::from_secs(20);
/// The fewest cases the corpus must hold (the issue asked for 60).
const MIN_CASES: usize = 60;

fn corpus(kind: &str) -> Vec<PathBuf> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data/bad")
        .join(kind);
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    files.sort();
    files
}

fn run(args: &[&str], env: &[(&str, &str)]) -> (Output, Duration) {
    let start = Instant::now();
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_facefit"));
    cmd.args(args);
    for (k, v) in env {
        cmd.env(k, v);
    }
    let o = cmd.output().expect("the facefit binary runs");
    (o, start.elapsed())
}

/// A fit folder as `animate` requires it: `model` as model.json and the other outputs'
/// names present (their contents are not read before the model and sequence are).
fn fit_folder(root: &Path, name: &str, model: &[u8]) -> PathBuf {
    let dir = root.join(name);
    std::fs::create_dir_all(&dir).unwrap();
    for f in facefit::pipeline::OUTPUT_FILES {
        std::fs::write(dir.join(f), b"").unwrap();
    }
    std::fs::write(dir.join("model.json"), model).unwrap();
    dir.join("model.json")
}

/// A change that breaks a model.
type Edit = Box<dyn Fn(&mut serde_json::Value)>;

/// Broken models, from the generic one.
fn model_cases(root: &Path) -> Vec<PathBuf> {
    let generic =
        std::fs::read(Path::new(env!("CARGO_MANIFEST_DIR")).join("data/generic_model.json"))
            .unwrap();
    let value: serde_json::Value = serde_json::from_slice(&generic).unwrap();
    let edits: Vec<(&str, Edit)> = vec![
        (
            "format",
            Box::new(|v| v["format"] = "facefit-landmarks".into()),
        ),
        ("version", Box::new(|v| v["version"] = 9.into())),
        (
            "vertices-null",
            Box::new(|v| v["vertices"] = serde_json::Value::Null),
        ),
        (
            "triangle-past-end",
            Box::new(|v| v["triangles"][0][0] = 1_000_000.into()),
        ),
        (
            "vertex-1e308",
            Box::new(|v| v["vertices"][0][0] = 1e308.into()),
        ),
        (
            "uvs-short",
            Box::new(|v| {
                v["uvs"].as_array_mut().unwrap().pop();
            }),
        ),
        (
            "muscle-fs-after-fe",
            Box::new(|v| v["muscles"][0]["fs"] = 1e6.into()),
        ),
        (
            "no-landmarks",
            Box::new(|v| v["landmarks"] = serde_json::json!({})),
        ),
    ];
    let mut cases = Vec::new();
    for (name, edit) in edits {
        let mut v = value.clone();
        edit(&mut v);
        cases.push(fit_folder(
            root,
            &format!("model-{name}"),
            &serde_json::to_vec(&v).unwrap(),
        ));
    }
    for (name, bytes) in [
        ("empty", &b""[..]),
        ("truncated", &generic[..generic.len() / 2]),
    ] {
        cases.push(fit_folder(root, &format!("model-{name}"), bytes));
    }
    cases
}

/// Checks one refusal; a description of what failed, if anything did.
fn check(case: &Path, out: &Path, (o, took): (Output, Duration)) -> Option<String> {
    let err = String::from_utf8_lossy(&o.stderr).into_owned();
    let name = case.file_name().unwrap().to_string_lossy().into_owned();
    let long_number = err
        .split(|c: char| !c.is_ascii_digit())
        .any(|run| run.len() >= 20);
    let left = out.exists() && std::fs::read_dir(out).map_or(true, |mut d| d.next().is_some());
    let problems: Vec<&str> = [
        (o.status.code() != Some(1), "exit code is not 1"),
        (
            err.trim_end().lines().count() != 1,
            "stderr is not one line",
        ),
        (!err.contains(&name), "stderr does not name the file"),
        (long_number, "stderr prints a number of 20 digits or more"),
        (left, "output was left behind"),
        (took > MAX_CASE_TIME, "took too long"),
    ]
    .into_iter()
    .filter_map(|(bad, what)| bad.then_some(what))
    .collect();
    (!problems.is_empty()).then(|| {
        format!(
            "{}: {} (exit {:?}, stderr: {err})",
            case.display(),
            problems.join(", "),
            o.status.code()
        )
    })
}

fn peak_child_rss_kib() -> i64 {
    // SAFETY: getrusage fills the struct it is given.
    let mut usage: libc::rusage = unsafe { std::mem::zeroed() };
    assert_eq!(
        unsafe { libc::getrusage(libc::RUSAGE_CHILDREN, &mut usage) },
        0
    );
    usage.ru_maxrss
}

#[test]
fn every_bad_input_is_refused_in_one_line_naming_it_with_nothing_left_and_little_memory() {
    let tmp = tempfile::tempdir().unwrap();
    let root = tmp.path();
    let out = root.join("out");
    let mut failures = Vec::new();
    let mut count = 0;
    let photo = |case: &Path, env: &[(&str, &str)]| {
        let lm = out.join("landmarks.json");
        let r = run(
            &[
                "detect",
                "--front",
                case.to_str().unwrap(),
                "-o",
                lm.to_str().unwrap(),
            ],
            env,
        );
        check(case, &out, r)
    };
    // Photos: the corpus, then what only a running system has.
    let fifo = root.join("fifo.png");
    let c = std::ffi::CString::new(fifo.to_str().unwrap()).unwrap();
    // SAFETY: a valid NUL-terminated path.
    assert_eq!(unsafe { libc::mkfifo(c.as_ptr(), 0o600) }, 0);
    let folder = root.join("front.png");
    std::fs::create_dir(&folder).unwrap();
    let mut photos = corpus("photo");
    photos.extend([
        PathBuf::from("/dev/zero"),
        PathBuf::from("/dev/urandom"),
        fifo,
        folder,
    ]);
    for case in &photos {
        count += 1;
        failures.extend(photo(case, &[]));
    }
    let big = corpus("photo")
        .into_iter()
        .find(|p| p.ends_with("random.jpg"))
        .unwrap();
    count += 1;
    failures.extend(photo(&big, &[("FACEFIT_MAX_PHOTO_BYTES", "1000")]));
    // Landmark files.
    for case in corpus("landmarks") {
        count += 1;
        let r = run(
            &["fit", case.to_str().unwrap(), "-o", out.to_str().unwrap()],
            &[],
        );
        failures.extend(check(&case, &out, r));
    }
    // Sequences, on the generic model.
    let generic =
        std::fs::read(Path::new(env!("CARGO_MANIFEST_DIR")).join("data/generic_model.json"))
            .unwrap();
    let model = fit_folder(root, "generic", &generic);
    for case in corpus("sequence") {
        count += 1;
        let args = [
            "animate",
            model.to_str().unwrap(),
            "--sequence",
            case.to_str().unwrap(),
            "-o",
            out.to_str().unwrap(),
        ];
        failures.extend(check(&case, &out, run(&args, &[])));
    }
    // Speech tracks, on the generic model; then one within its format but over the
    // sequence size limit.
    let speech = |case: &Path, env: &[(&str, &str)]| {
        let args = [
            "animate",
            model.to_str().unwrap(),
            "--speech",
            case.to_str().unwrap(),
            "-o",
            out.to_str().unwrap(),
        ];
        check(case, &out, run(&args, env))
    };
    for case in corpus("speech") {
        count += 1;
        failures.extend(speech(&case, &[]));
    }
    let good = Path::new(env!("CARGO_MANIFEST_DIR")).join("data/speech/hello.tsv");
    count += 1;
    failures.extend(speech(&good, &[("FACEFIT_MAX_SEQUENCE_BYTES", "100")]));
    // Models.
    for case in model_cases(root) {
        count += 1;
        let args = [
            "animate",
            case.to_str().unwrap(),
            "--expression",
            "happiness",
            "-o",
            out.to_str().unwrap(),
        ];
        // Named by its folder: every case's file is model.json.
        let r = run(&args, &[]);
        let folder = case.parent().unwrap().to_path_buf();
        failures.extend(check(&folder, &out, r));
    }
    let peak = peak_child_rss_kib();
    eprintln!(
        "{count} bad inputs refused; peak child RSS {} MiB",
        peak / 1024
    );
    assert!(count >= MIN_CASES, "only {count} cases");
    assert!(
        failures.is_empty(),
        "{} of {count} cases failed:\n{}",
        failures.len(),
        failures.join("\n")
    );
    assert!(
        peak < MAX_CHILD_RSS_KIB,
        "a child peaked at {} MiB",
        peak / 1024
    );
}
