//! Runs the Khronos glTF validator (npm `gltf-validator`, via tests/support/validate.mjs)
//! on exported `.glb` files and requires zero errors. The validator is the reference
//! implementation of the spec's rules, which a hand-written parse-back cannot match.
//!
//! It needs Node.js and the validator installed (`bash scripts/setup.sh --tests`); when
//! either is missing the test fails saying so, rather than passing without checking.

use facefit::anim::expression::ExpressionSet;
use facefit::export::{
    testing, write_glb, write_glb_with, ExportConfig, ExportInput, Interpolation,
};
use std::path::{Path, PathBuf};
use std::process::Command;

fn support_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/support")
}

/// Runs the validator on `glb`: whether it passed, and its stdout. Panics with set-up
/// instructions when the validator cannot run.
fn run_validator(glb: &Path) -> (bool, String, String) {
    let support = support_dir();
    assert!(
        support.join("node_modules/gltf-validator").is_dir(),
        "the Khronos glTF validator is not installed in {}: run `bash scripts/setup.sh --tests`",
        support.display()
    );
    let output = match Command::new("node")
        .arg(support.join("validate.mjs"))
        .arg(glb)
        .output()
    {
        Ok(o) => o,
        Err(e) => panic!("cannot run node ({e}): run `bash scripts/setup.sh --tests`"),
    };
    (
        output.status.success(),
        String::from_utf8_lossy(&output.stdout).into_owned(),
        String::from_utf8_lossy(&output.stderr).into_owned(),
    )
}

/// Validates `glb` and returns the validator's JSON summary; panics with the report when
/// there are errors.
fn validate(glb: &Path) -> serde_json::Value {
    let (passed, stdout, stderr) = run_validator(glb);
    assert!(
        passed,
        "the glTF validator rejects {}:\n{stdout}\n{}",
        glb.display(),
        stderr
    );
    let report: serde_json::Value = serde_json::from_str(&stdout)
        .unwrap_or_else(|e| panic!("unreadable validator output ({e}):\n{stdout}"));
    println!("{}: {report}", glb.display());
    report
}

#[test]
fn the_exported_glb_passes_the_khronos_validator_with_no_errors() {
    let dir = tempfile::tempdir().unwrap();
    let model = testing::curved_patch_model();
    let tex = testing::patch_texture();
    let set = ExpressionSet::bundled().unwrap();
    let path = dir.path().join("face.glb");
    write_glb(&path, &ExportInput::new(&model, &tex, &set, [70, 110, 150])).unwrap();
    let report = validate(&path);
    assert_eq!(report["errors"], 0, "{report}");
}

#[test]
fn the_smoothstep_variant_passes_the_khronos_validator_too() {
    let dir = tempfile::tempdir().unwrap();
    let model = testing::curved_patch_model();
    let tex = testing::patch_texture();
    let set = testing::patch_expressions();
    let input = ExportInput::new(&model, &tex, &set, [70, 110, 150]);
    let config = ExportConfig {
        interpolation: Interpolation::SmoothStep,
        ..ExportConfig::default()
    };
    let path = dir.path().join("face.glb");
    write_glb_with(&path, &input, &config).unwrap();
    let report = validate(&path);
    assert_eq!(report["errors"], 0, "{report}");
}

#[test]
fn the_validator_rejects_a_glb_whose_binary_chunk_is_cut_short() {
    // Proves the harness can fail: the same export with its last 1000 bytes removed.
    let dir = tempfile::tempdir().unwrap();
    let model = testing::curved_patch_model();
    let tex = testing::patch_texture();
    let set = testing::patch_expressions();
    let bytes =
        facefit::export::glb_bytes(&ExportInput::new(&model, &tex, &set, [70, 110, 150])).unwrap();
    let path = dir.path().join("cut.glb");
    std::fs::write(&path, &bytes[..bytes.len() - 1000]).unwrap();
    let (passed, stdout, _) = run_validator(&path);
    assert!(!passed, "a truncated file passed:\n{stdout}");
}

#[test]
fn the_fitted_sample_faces_glb_passes_the_khronos_validator() {
    use facefit::pipeline::{fit_subject, write_outputs, FitOptions};
    let generic = facefit::model::generic::bundled_generic().unwrap();
    let landmarks = facefit::sample::sample_truth_path();
    let (file, result) = fit_subject(&generic, &landmarks, &FitOptions::default()).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let expressions = ExpressionSet::bundled().unwrap();
    write_outputs(dir.path(), &landmarks, &file, &result, &expressions).unwrap();
    let report = validate(&dir.path().join("face.glb"));
    assert_eq!(report["errors"], 0, "{report}");
    let glb = std::fs::read(dir.path().join("face.glb")).unwrap();
    // 18 muscles + 6 expressions + jaw, lips, blink + 9 visemes, named in
    // mesh.extras.targetNames.
    let json_len = u32::from_le_bytes(glb[12..16].try_into().unwrap()) as usize;
    let doc: serde_json::Value = serde_json::from_slice(&glb[20..20 + json_len]).unwrap();
    let names = doc["meshes"][0]["extras"]["targetNames"]
        .as_array()
        .unwrap();
    assert_eq!(names.len(), 36, "{names:?}");
    assert_eq!(doc["animations"].as_array().unwrap().len(), 6);
}

#[test]
fn a_face_with_a_baked_speech_track_passes_the_khronos_validator() {
    use facefit::anim::pose::Pose;
    use facefit::anim::speech::visemes::VisemeSet;
    let model = facefit::model::generic::bundled_generic().unwrap();
    let visemes = VisemeSet::bundled().unwrap();
    let poses: Vec<Pose> = ["X", "A", "D", "E", "F", "X"]
        .iter()
        .map(|s| visemes.shape(s).unwrap().clone())
        .collect();
    let glb =
        facefit::cli::animate::speech_glb(&model, None, [70, 110, 150], &poses, 25.0).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("face.glb");
    std::fs::write(&path, glb).unwrap();
    let report = validate(&path);
    assert_eq!(report["errors"], 0, "{report}");
    assert_eq!(report["warnings"], 0, "{report}");
}
