//! Bounded resources and whole output sets, through the real binary: a write that fails
//! mid-set leaves the previous set or none, `animate` refuses an incomplete fit, and the
//! memory and thread budget refuses settings with their figures.
//!
//! A full disk is simulated with a file-size limit (`ulimit -f`, SIGXFSZ ignored so the
//! write fails with EFBIG instead of killing the process): the small files of a set fit
//! under it and the large ones do not, so the failure comes in the middle of the set, as a
//! disk filling up would make it.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

mod common;
use common::{facefit, stderr};

/// Runs facefit with its files limited to `kib` KiB each.
fn facefit_limited(kib: u64, args: &[&str], cwd: &Path) -> Output {
    Command::new("bash")
        .arg("-c")
        .arg(format!("ulimit -f {kib}; trap '' XFSZ; exec \"$0\" \"$@\""))
        .arg(env!("CARGO_BIN_EXE_facefit"))
        .args(args)
        .current_dir(cwd)
        .output()
        .expect("bash runs")
}

/// The bundled sample's photos and truth file in a fresh folder; (dir, landmarks path).
fn sample() -> (tempfile::TempDir, PathBuf) {
    let dir = tempfile::tempdir().unwrap();
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("data/samples/s001");
    for f in ["front.png", "side.png", "truth.json"] {
        std::fs::copy(src.join(f), dir.path().join(f)).unwrap();
    }
    let lm = dir.path().join("truth.json");
    (dir, lm)
}

fn names(dir: &Path) -> Vec<String> {
    let mut n: Vec<String> = std::fs::read_dir(dir)
        .map(|d| {
            d.map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
                .collect()
        })
        .unwrap_or_default();
    n.sort();
    n
}

/// Under the limit model.json (350 KB) is written and face.glb (1.3 MB) is not.
const FIT_LIMIT_KIB: u64 = 1000;

#[test]
fn a_fit_that_fails_mid_set_leaves_no_files_and_keeps_a_previous_set() {
    let (dir, lm) = sample();
    let out = dir.path().join("fit");
    let args = ["fit", lm.to_str().unwrap(), "-o", out.to_str().unwrap()];
    let o = facefit_limited(FIT_LIMIT_KIB, &args, dir.path());
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(stderr(&o).contains("face.glb"), "{}", stderr(&o));
    assert_eq!(names(&out), Vec::<String>::new(), "no partial set");

    // A complete set at 256 texels, then a failed refit at 1024: the 256 set stays whole.
    let small = [
        "fit",
        lm.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
        "--texture-size",
        "256",
    ];
    let o = facefit(&small, dir.path());
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let before: Vec<Vec<u8>> = facefit::pipeline::OUTPUT_FILES
        .iter()
        .map(|f| std::fs::read(out.join(f)).unwrap())
        .collect();
    let o = facefit_limited(FIT_LIMIT_KIB, &args, dir.path());
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    for (f, b) in facefit::pipeline::OUTPUT_FILES.iter().zip(&before) {
        assert_eq!(&std::fs::read(out.join(f)).unwrap(), b, "{f} changed");
    }
    assert_eq!(names(&out).len(), before.len(), "no temporaries left");
}

#[test]
fn detect_with_overlays_that_fails_mid_set_leaves_no_landmark_file() {
    let (dir, _) = sample();
    let out = dir.path().join("new/landmarks.json");
    let review = dir.path().join("review");
    let args = [
        "detect",
        "--front",
        "front.png",
        "--side",
        "side.png",
        "-o",
        out.to_str().unwrap(),
        "--overlay",
        review.to_str().unwrap(),
    ];
    // The landmark file (11 KB) fits under 100 KiB, an overlay picture does not.
    let o = facefit_limited(100, &args, dir.path());
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(stderr(&o).contains("overlay.png"), "{}", stderr(&o));
    assert!(!out.exists(), "landmarks.json without its overlays");
    assert_eq!(names(&review), Vec::<String>::new());
    assert_eq!(names(out.parent().unwrap()), Vec::<String>::new());
}

#[test]
fn animate_refuses_a_fit_folder_without_its_complete_set_naming_the_missing_file() {
    let (dir, lm) = sample();
    let out = dir.path().join("fit");
    let fit = [
        "fit",
        lm.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
        "--texture-size",
        "64",
    ];
    assert_eq!(facefit(&fit, dir.path()).status.code(), Some(0));
    std::fs::remove_file(out.join("face.glb")).unwrap();
    let model = out.join("model.json");
    let anim = dir.path().join("anim");
    let o = facefit(
        &[
            "animate",
            model.to_str().unwrap(),
            "--expression",
            "happiness",
            "-o",
            anim.to_str().unwrap(),
        ],
        dir.path(),
    );
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(
        err.contains("face.glb") && err.contains("incomplete"),
        "{err}"
    );
    assert_eq!(err.trim_end().lines().count(), 1, "{err}");
    assert!(!anim.exists());
}

#[test]
fn a_texture_beyond_the_memory_budget_is_refused_with_the_figures() {
    let (dir, lm) = sample();
    let out = dir.path().join("fit");
    let o = Command::new(env!("CARGO_BIN_EXE_facefit"))
        .args([
            "fit",
            lm.to_str().unwrap(),
            "-o",
            out.to_str().unwrap(),
            "--texture-size",
            "8192",
        ])
        .env("FACEFIT_MEMORY_BUDGET", (6u64 << 30).to_string())
        .output()
        .unwrap();
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains("--texture-size 8192 needs about") && err.contains("6 GiB"),
        "{err}"
    );
    assert!(!out.exists());
}

#[test]
fn batch_jobs_far_above_the_cores_are_refused_before_any_thread_starts() {
    let (dir, _) = sample();
    let set = dir.path().join("set");
    std::fs::create_dir_all(set.join("s1")).unwrap();
    let out = dir.path().join("out");
    let o = facefit(
        &[
            "batch",
            set.to_str().unwrap(),
            "-o",
            out.to_str().unwrap(),
            "--jobs",
            "100000",
        ],
        dir.path(),
    );
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains("--jobs 100000 is above") && err.contains("--force-jobs"),
        "{err}"
    );
    assert!(!out.exists());
}

#[test]
fn a_second_batch_on_a_folder_in_use_is_refused_and_a_killed_runs_lock_taken_over() {
    let (dir, _) = sample();
    let set = dir.path().join("set");
    std::fs::create_dir_all(set.join("s1")).unwrap();
    let out = dir.path().join("out");
    std::fs::create_dir_all(&out).unwrap();
    let batch = ["batch", set.to_str().unwrap(), "-o", out.to_str().unwrap()];
    // This process holds the lock, as a running batch would.
    let held = facefit::batch::lock::BatchLock::take(&out, ".facefit-batch.lock").unwrap();
    let o = facefit(&batch, dir.path());
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(1), "{err}");
    let pid = format!("pid {}", std::process::id());
    assert!(
        err.contains(".facefit-batch.lock") && err.contains(&pid),
        "{err}"
    );
    assert!(!out.join("summary.json").exists());
    drop(held);
    // A lock file naming a pid that no longer holds it: taken over with a warning.
    std::fs::write(out.join(".facefit-batch.lock"), "4242\n").unwrap();
    let o = facefit(&batch, dir.path());
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(3), "the empty subject fails: {err}");
    assert!(err.contains("took over the lock of pid 4242"), "{err}");
    assert!(out.join("summary.json").is_file());
}
