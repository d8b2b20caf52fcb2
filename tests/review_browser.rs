//! The review page end to end in a real headless Chromium (Debian's `/usr/bin/chromium`)
//! driven by playwright-core from `tests/support/review_e2e.mjs`: drag a pin and find it in
//! the file as manual, mark a point hidden with the keyboard, undo, reload, see the
//! renders refresh, and play the spoken clip of the fitted face. Missing tools fail the
//! test with the command that installs them.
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

/// Runs `review_redetect.mjs` on the subject at `landmarks` with the drop described by
/// `drop` (point, target, reference), returning its output; fails with it when it fails.
fn run_redetect_script(
    landmarks: &Path,
    subjects: Vec<PathBuf>,
    drop: &serde_json::Value,
    mode: Option<&str>,
) -> String {
    let drop_file = landmarks.with_file_name("drop.json");
    std::fs::write(&drop_file, drop.to_string()).unwrap();
    let server = start(subjects);
    let mut cmd = std::process::Command::new("node");
    cmd.current_dir(support_dir())
        .arg("review_redetect.mjs")
        .arg(server.url())
        .arg(landmarks)
        .arg(&drop_file);
    if let Some(m) = mode {
        cmd.arg(m);
    }
    let out = cmd.output().unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout).into_owned();
    let stderr = String::from_utf8_lossy(&out.stderr);
    println!("{stdout}");
    server.stop();
    assert!(
        out.status.success(),
        "browser test failed:\n{stdout}\n{stderr}"
    );
    stdout
}

/// Mean distance of a view's non-manual seen points to `reference` (id -> [x, y]).
fn mean_error(
    file: &facefit::landmarks::file::LandmarkFile,
    view: View,
    reference: &serde_json::Value,
) -> f64 {
    let d: Vec<f64> = reference
        .as_object()
        .unwrap()
        .iter()
        .filter_map(|(id, xy)| {
            let id = facefit::landmarks::scheme::LandmarkId::parse(id)?;
            let o = file.observation(id, view)?;
            if o.source() == Source::Manual {
                return None;
            }
            let p = o.position()?;
            Some(p.distance(facefit::geometry::PixelPoint::new(
                xy[0].as_f64()?,
                xy[1].as_f64()?,
            )))
        })
        .collect();
    d.iter().sum::<f64>() / d.len() as f64
}

/// How far the made-up misreading of the profile is off, photo pixels (the profile faces
/// left, so +x is towards the back of the head).
const MISREAD: (f64, f64) = (25.0, 60.0);

#[test]
fn an_operator_corrects_a_misread_profile_by_one_drag_and_the_detector_places_the_rest() {
    require_browser_tools();
    // The ponytail profile the detector misreads (its largest bump is hair), with a front
    // photo of the same person, detected as `facefit detect` would.
    let data = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/realdev");
    let dir = tempfile::tempdir().unwrap();
    let front = dir.path().join("front.jpg");
    let side = dir.path().join("side.jpg");
    std::fs::copy(data.join("images/S001-01-t10_01.jpg"), &front).unwrap();
    std::fs::copy(data.join("S001-08-t10_02-side.jpg"), &side).unwrap();
    let landmarks = dir.path().join("landmarks.json");
    let generic = facefit::model::generic::bundled_generic().unwrap();
    let photos = facefit::detect::Photos {
        front: Some(front),
        side: Some(side),
    };
    let detected = facefit::detect::detect_files(
        &photos,
        &landmarks,
        "S001-08",
        &generic,
        &facefit::detect::DetectConfig::default(),
    )
    .unwrap();
    let mut file = detected.file;
    // Today's detector reads this profile well, so the misreading is made: every side
    // point 60 px too low and 25 px back, as a reading that took a lower bump of the
    // silhouette for the nose would be.
    let side_points: Vec<_> = file
        .observations_in(View::Side)
        .filter_map(|(id, o)| o.position().map(|p| (id, p)))
        .collect();
    let info = file.view(View::Side).unwrap().clone();
    for (id, p) in side_points {
        let x = (p.x + MISREAD.0).clamp(0.0, f64::from(info.width));
        let y = (p.y + MISREAD.1).clamp(0.0, f64::from(info.height));
        let moved = facefit::landmarks::file::Observation::auto(
            facefit::geometry::PixelPoint::new(x, y),
            0.3,
        );
        file.set(id, View::Side, moved);
    }
    // One front point left out, for the page to offer.
    let gonion = facefit::landmarks::scheme::LandmarkId::parse("right.gonion").unwrap();
    if let Some(p) = file.points.get_mut(&gonion) {
        p.set(View::Front, None);
    }
    file.points.retain(|_, o| !o.is_empty());
    file.save(&landmarks).unwrap();
    let first = load(&landmarks);

    let refs: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(data.join("side-reference.json")).unwrap())
            .unwrap();
    let reference = refs["images"][0]["points"].clone();
    let nose = &reference["pronasale"];
    let drop = serde_json::json!({
        "id": "pronasale", "view": "side", "x": nose[0], "y": nose[1], "reference": reference,
    });
    let out = run_redetect_script(&landmarks, vec![landmarks.clone()], &drop, None);
    assert!(out.matches("ok: ").count() >= 15, "{out}");

    // Independently of the script: the dragged nose tip is manual where it was dropped,
    // the other side points are closer to the hand-placed reference than the first
    // reading, and the previous version is kept.
    let now = load(&landmarks);
    let pronasale = facefit::landmarks::scheme::LandmarkId::parse("pronasale").unwrap();
    let placed = now.observation(pronasale, View::Side).unwrap();
    assert_eq!(placed.source(), Source::Manual);
    let at = placed.position().unwrap();
    let want =
        facefit::geometry::PixelPoint::new(nose[0].as_f64().unwrap(), nose[1].as_f64().unwrap());
    assert!(at.distance(want) < 2.0, "{at:?} vs {want:?}");
    let (was, is) = (
        mean_error(&first, View::Side, &reference),
        mean_error(&now, View::Side, &reference),
    );
    assert!(is < was, "side error {was:.1} px -> {is:.1} px");
    println!("side points other than the nose tip: mean error {was:.1} px -> {is:.1} px");
    assert!(facefit::review::store::backup_path(&landmarks).is_file());
}

#[test]
fn a_redetection_of_the_bundled_pair_is_timed_in_chromium() {
    require_browser_tools();
    let s = Subject {
        landmarks: PathBuf::new(),
        dir: tempfile::tempdir().unwrap(),
    };
    let landmarks = sample_subject_in(&s.dir.path().join("s001"), 0.0);
    let pronasale = facefit::landmarks::scheme::LandmarkId::parse("pronasale").unwrap();
    let nose = load(&landmarks).seen(pronasale, View::Side).unwrap();
    let drop = serde_json::json!({
        "id": "pronasale", "view": "side", "x": nose.x + 8.0, "y": nose.y + 5.0, "reference": {},
    });
    let out = run_redetect_script(&landmarks, vec![landmarks.clone()], &drop, Some("timing"));
    // Reported, not asserted: the machine is shared with other builds.
    assert!(
        out.contains("time: drop to re-detected points shown"),
        "{out}"
    );
}
