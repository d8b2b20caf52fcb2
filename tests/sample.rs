//! The bundled sample (data/samples/s001) is exactly what the command line in
//! scripts/make_sample.sh makes: the test reads that line from the script, runs it with the
//! real binary into a temp dir and compares the bytes, so the script and the shipped files
//! cannot drift apart.

use facefit::landmarks::file::LandmarkFile;
use std::path::Path;

mod common;
use common::{facefit, stderr};

/// The script's line holding the command, `SAMPLE_ARGS=(synth ...)`.
const ARGS_PREFIX: &str = "SAMPLE_ARGS=(";

/// The files synth writes for one subject, all shipped.
const SHIPPED: [&str; 3] = ["front.png", "side.png", "truth.json"];

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

/// The arguments of `facefit` in scripts/make_sample.sh (plain words, no quoting).
fn script_args() -> Vec<String> {
    let script = std::fs::read_to_string(root().join("scripts/make_sample.sh")).unwrap();
    let lines: Vec<&str> = script
        .lines()
        .filter_map(|l| l.trim().strip_prefix(ARGS_PREFIX))
        .collect();
    assert_eq!(lines.len(), 1, "one {ARGS_PREFIX}...) line in the script");
    let words = lines[0]
        .strip_suffix(')')
        .expect("the args line ends with ')'");
    assert!(
        !words.contains(['"', '\'', '$', '\\']),
        "the args are plain words: {words}"
    );
    words.split_whitespace().map(String::from).collect()
}

#[test]
fn the_script_makes_one_clean_subject_named_s001() {
    let args = script_args();
    assert_eq!(args[0], "synth");
    let flag = |name: &str| {
        args.iter()
            .position(|a| a == name)
            .map(|i| args[i + 1].as_str())
    };
    assert_eq!(flag("--id"), Some(facefit::sample::SAMPLE_ID));
    assert_eq!(flag("--preset"), Some("clean"));
    assert!(flag("--index").is_some() && flag("--count").is_none());
    assert!(!args.iter().any(|a| a == "-o" || a == "--out"));
}

#[test]
fn the_shipped_sample_is_what_the_scripts_command_makes() {
    let dir = tempfile::tempdir().unwrap();
    let owned = script_args();
    let mut args: Vec<&str> = owned.iter().map(String::as_str).collect();
    args.extend(["-o", "out"]);
    let o = facefit(&args, dir.path());
    assert_eq!(o.status.code(), Some(0), "stderr: {}", stderr(&o));
    let made = dir.path().join("out").join(facefit::sample::SAMPLE_ID);
    let shipped = facefit::sample::sample_dir();
    for f in SHIPPED {
        let a = std::fs::read(made.join(f)).unwrap();
        let b = std::fs::read(shipped.join(f)).unwrap();
        assert!(
            a == b,
            "data/samples/s001/{f} is not what `facefit {}` makes now: if the renderer or the \
             generator changed on purpose, run scripts/make_sample.sh and look at the new sample",
            owned.join(" ")
        );
    }
    let truth = LandmarkFile::load(&shipped.join("truth.json")).unwrap();
    truth.check_images(&shipped).unwrap();
    let extra: Vec<_> = std::fs::read_dir(&shipped)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| !SHIPPED.contains(&n.as_str()))
        .collect();
    assert!(
        extra.is_empty(),
        "files the script does not make: {extra:?}"
    );
}
