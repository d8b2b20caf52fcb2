//! The review page end to end in a real headless Chromium (Debian's `/usr/bin/chromium`)
//! driven by playwright-core from `tests/support/review_e2e.mjs`: drag a pin and find it in
//! the file as manual, mark a point hidden with the keyboard, undo, reload, and see the
//! renders refresh. Missing tools fail the test with the command that installs them.
//!
//! `REGENERATE=1` also writes the README's screenshot, `docs/review.png`.

// The review tests' shared set-up, a module of each test that uses it (not a test of its own).
#[path = "common/review.rs"]
mod review_common;

use facefit::geometry::View;
use facefit::landmarks::file::Source;
use review_common::*;
use std::path::{Path, PathBuf};

const CHROMIUM: &str = "/usr/bin/chromium";

fn support_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/support")
}

/// Fails, naming the fix, when Chromium, Node.js or playwright-core is missing.
fn require_browser_tools() {
    let setup = "run `bash scripts/setup.sh --tests` to install it";
    assert!(
        Path::new(CHROMIUM).is_file(),
        "{CHROMIUM} is missing (Debian's chromium package): {setup}"
    );
    let node = std::process::Command::new("node").arg("--version").output();
    assert!(
        node.is_ok_and(|o| o.status.success()),
        "node is missing: {setup}"
    );
    assert!(
        support_dir().join("node_modules/playwright-core").is_dir(),
        "tests/support/node_modules/playwright-core is missing: {setup}"
    );
}

#[test]
fn an_operator_drags_hides_undoes_and_reloads_in_chromium() {
    require_browser_tools();
    // A queue of two subjects; the script edits the first, the least confident.
    let dir = tempfile::tempdir().unwrap();
    sample_subject_in(&dir.path().join("s001"), 0.0);
    let mut other = sample_subject_in(&dir.path().join("s002"), 0.5);
    let mut second = load(&other);
    second.subject = "s002".into();
    second.save(&other).unwrap();
    let (queue, _) = facefit::review::queue(dir.path()).unwrap();
    assert_eq!(queue.len(), 2);
    let first = queue[0].clone();
    other = queue[1].clone();
    let original = load(&first);
    let untouched = std::fs::read(&other).unwrap();
    let s = Subject {
        dir,
        landmarks: first,
    };
    let server = start(queue);
    let mut cmd = std::process::Command::new("node");
    cmd.current_dir(support_dir())
        .arg("review_e2e.mjs")
        .arg(server.url())
        .arg(&s.landmarks);
    if std::env::var_os("REGENERATE").is_some() {
        cmd.arg(Path::new(env!("CARGO_MANIFEST_DIR")).join("docs/review.png"));
    }
    let out = cmd.output().unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    let stderr = String::from_utf8_lossy(&out.stderr);
    println!("{stdout}");
    server.stop();
    assert!(
        out.status.success(),
        "browser test failed:\n{stdout}\n{stderr}"
    );
    assert!(stdout.matches("ok: ").count() >= 10, "{stdout}");

    // Independently of the script: exactly one front point moved, and it is manual now;
    // the hidden-then-undone point is back as it was.
    let now = load(&s.landmarks);
    let changed: Vec<_> = now
        .observations_in(View::Front)
        .filter(|(id, o)| original.observation(*id, View::Front) != Some(*o))
        .collect();
    assert_eq!(changed.len(), 1, "{changed:?}");
    assert_eq!(changed[0].1.source(), Source::Manual);
    let moved = changed[0].1.position().unwrap();
    let was = original.seen(changed[0].0, View::Front).unwrap();
    assert!(moved.distance(was) > 1.0, "{moved:?} vs {was:?}");
    assert!(facefit::review::store::backup_path(&s.landmarks).is_file());
    assert_eq!(now.extra()["review"]["accepted"], true);
    // Visiting the other subject changed nothing there.
    assert!(std::fs::read(&other).unwrap() == untouched);
}
