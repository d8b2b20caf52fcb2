//! `facefit synth` as a user runs it: the real binary in a temp dir.

use facefit::landmarks::file::LandmarkFile;

mod common;
use common::{facefit, stderr};

/// A small size keeps the test quick; the layout does not depend on it.
const SIZE: &str = "200x250";

#[test]
fn two_subjects_are_written_in_the_photo_set_layout_with_loadable_truth() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("set");
    let o = facefit(
        &[
            "synth", "--count", "2", "--seed", "5", "--size", SIZE, "-o", "set",
        ],
        dir.path(),
    );
    assert_eq!(o.status.code(), Some(0), "stderr: {}", stderr(&o));
    for id in ["s0000", "s0001"] {
        let folder = out.join(id);
        for f in ["front.png", "side.png", "truth.json"] {
            assert!(folder.join(f).is_file(), "{id}/{f} missing");
        }
        let truth = LandmarkFile::load(&folder.join("truth.json")).unwrap();
        truth.check_images(&folder).unwrap();
        assert_eq!(truth.subject, id);
        for key in ["mesh", "cameras", "synth"] {
            assert!(truth.extra().contains_key(key), "{id}: no {key}");
        }
    }
    assert!(!out.join("s0002").exists());
}

#[test]
fn a_subject_is_the_same_whatever_the_count_and_jpeg_output_works() {
    let dir = tempfile::tempdir().unwrap();
    let run = |count: &str, out: &str, format: &str| {
        let o = facefit(
            &[
                "synth", "--count", count, "--seed", "9", "--preset", "hard", "--size", SIZE,
                "--format", format, "-o", out,
            ],
            dir.path(),
        );
        assert_eq!(o.status.code(), Some(0), "stderr: {}", stderr(&o));
    };
    run("1", "one", "png");
    run("3", "three", "png");
    for f in ["front.png", "side.png", "truth.json"] {
        let a = std::fs::read(dir.path().join("one/s0000").join(f)).unwrap();
        let b = std::fs::read(dir.path().join("three/s0000").join(f)).unwrap();
        assert!(a == b, "s0000/{f} depends on --count");
    }
    run("1", "jpg", "jpg");
    let truth = LandmarkFile::load(&dir.path().join("jpg/s0000/truth.json")).unwrap();
    truth.check_images(&dir.path().join("jpg/s0000")).unwrap();
    let bytes = std::fs::read(dir.path().join("jpg/s0000/front.jpg")).unwrap();
    assert_eq!(&bytes[..2], &[0xff, 0xd8], "a JPEG file");
}

#[test]
fn one_index_makes_that_subject_of_the_set_under_the_given_id() {
    let dir = tempfile::tempdir().unwrap();
    let run = |args: &[&str]| {
        let mut a = vec!["synth", "--seed", "3", "--size", SIZE];
        a.extend_from_slice(args);
        let o = facefit(&a, dir.path());
        assert_eq!(o.status.code(), Some(0), "stderr: {}", stderr(&o));
    };
    run(&["--count", "3", "-o", "set"]);
    run(&["--index", "2", "--id", "demo", "-o", "one"]);
    run(&["--index", "2", "-o", "plain"]);
    let set = dir.path().join("set/s0002");
    let one = dir.path().join("one/demo");
    for f in ["front.png", "side.png"] {
        let a = std::fs::read(set.join(f)).unwrap();
        assert!(a == std::fs::read(one.join(f)).unwrap(), "{f} differs");
    }
    let truth = LandmarkFile::load(&one.join("truth.json")).unwrap();
    assert_eq!(truth.subject, "demo");
    let mut renamed = truth.clone();
    renamed.subject = "s0002".into();
    assert_eq!(
        renamed,
        LandmarkFile::load(&set.join("truth.json")).unwrap()
    );
    let plain = std::fs::read(dir.path().join("plain/s0002/truth.json")).unwrap();
    assert!(plain == std::fs::read(set.join("truth.json")).unwrap());
    assert_eq!(
        std::fs::read_dir(dir.path().join("one")).unwrap().count(),
        1
    );
}

#[test]
fn bad_flags_are_refused_with_exit_2_and_one_line() {
    let dir = tempfile::tempdir().unwrap();
    for (args, needle) in [
        (
            vec!["synth", "--count", "0", "--seed", "1", "-o", "x"],
            "--count 0",
        ),
        (
            vec![
                "synth", "--count", "1", "--seed", "1", "--size", "big", "-o", "x",
            ],
            "--size 'big'",
        ),
        (
            vec![
                "synth", "--count", "1", "--seed", "1", "--size", "10x10", "-o", "x",
            ],
            "10x10",
        ),
        (
            vec![
                "synth", "--count", "1", "--seed", "1", "--preset", "medium", "-o", "x",
            ],
            "medium",
        ),
        (vec!["synth", "--count", "1", "-o", "x"], "--seed"),
        (vec!["synth", "--seed", "1", "-o", "x"], "--count"),
        (
            vec![
                "synth", "--count", "2", "--index", "1", "--seed", "1", "-o", "x",
            ],
            "--index",
        ),
        (
            vec![
                "synth", "--count", "1", "--id", "a", "--seed", "1", "-o", "x",
            ],
            "--index",
        ),
        (
            vec![
                "synth", "--index", "1", "--id", "../up", "--seed", "1", "-o", "x",
            ],
            "--id '../up'",
        ),
    ] {
        let o = facefit(&args, dir.path());
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        assert!(
            err.contains(needle),
            "{args:?}: expected '{needle}' in {err}"
        );
        // Our own refusals are one line; clap's parse errors carry its hint lines.
        if err.starts_with("facefit:") {
            assert_eq!(err.trim_end().lines().count(), 1, "{args:?}: {err}");
        }
    }
    assert!(!dir.path().join("x").exists(), "nothing written");
}

#[test]
fn an_unwritable_output_folder_fails_with_exit_1_naming_it() {
    let dir = tempfile::tempdir().unwrap();
    // A folder under a regular file cannot be created, even by root.
    std::fs::write(dir.path().join("file"), b"not a folder").unwrap();
    let o = facefit(
        &[
            "synth", "--count", "1", "--seed", "1", "--size", SIZE, "-o", "file/set",
        ],
        dir.path(),
    );
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert_eq!(err.trim_end().lines().count(), 1, "{err}");
    assert!(err.contains("file/set"), "{err}");
}

#[test]
fn help_shows_an_example() {
    let dir = tempfile::tempdir().unwrap();
    let o = facefit(&["synth", "--help"], dir.path());
    assert_eq!(o.status.code(), Some(0));
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(
        text.contains("facefit synth --count 200 --seed 1"),
        "{text}"
    );
}
