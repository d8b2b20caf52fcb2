//! Learns the front regressor (`templates/detect/regressor.bin`) from a real-photo set with
//! reference points in the layout of the team's development set: `reference.json` with
//! `images[]` of `file`, `view` and `points {id: [x, y]}` in full-image pixels.
//!
//! `cargo run --release --example train_regressor -- SET_DIR [OUT] [--synthetic DIR]...`
//! (OUT defaults to the crate's `templates/detect/regressor.bin`; each DIR is a set
//! `facefit synth` wrote, whose front photos are learnt with their truth points). Only the
//! fronts of people whose S-number is even are learnt from (several photos show one
//! person, so the split is by person); the others are held out for measuring. The recipe
//! the shipped model was made by is in templates/detect/README.md. Each training photo starts from what the detector
//! itself finds (with the regressor off), so the cascade learns to correct the detector's
//! own eye corners. Rebuild afterwards: the model is embedded in the binary.

use facefit::detect::front::regress::{
    self, features::eye_centres, train, Regression, TrainConfig, TrainingPhoto, POINTS,
};
use facefit::detect::{detect_front_photo, DetectConfig};
use facefit::model::generic::bundled_generic;
use facefit::photo::load_photo;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

type Failure = Box<dyn std::error::Error>;

/// Whether a photo's person is in the training half: an even S-number.
fn learnt_from(file: &str) -> bool {
    let name = Path::new(file)
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    name.strip_prefix('S')
        .and_then(|r| r.get(..3))
        .and_then(|d| d.parse::<u32>().ok())
        .is_some_and(|n| n % 2 == 0)
}

/// The reference points of a real-set image (`points: {id: [x, y]}`).
fn real_points(image: &serde_json::Value) -> Option<Vec<(f64, f64)>> {
    let points = &image["points"];
    POINTS
        .iter()
        .map(|id| {
            let p = &points[id.to_string()];
            Some((p[0].as_f64()?, p[1].as_f64()?))
        })
        .collect()
}

/// The front truth points of a synthetic subject's truth.json (`points: {id: {front: {x, y}}}`).
fn truth_points(truth: &serde_json::Value) -> Option<Vec<(f64, f64)>> {
    POINTS
        .iter()
        .map(|id| {
            let p = &truth["points"][id.to_string()]["front"];
            Some((p["x"].as_f64()?, p["y"].as_f64()?))
        })
        .collect()
}

/// The training photo of `path` with `reference` points, started from the detector's eye
/// corners.
fn photo(
    path: &Path,
    reference: Option<Vec<(f64, f64)>>,
    cfg: &DetectConfig,
) -> Result<Option<TrainingPhoto>, Failure> {
    let Some(reference) = reference else {
        return Ok(None);
    };
    let img = load_photo(path)?;
    let generic = bundled_generic()?;
    let d = detect_front_photo(&img, path, &BTreeMap::new(), &generic, cfg)?;
    let corners: Option<Vec<(f64, f64)>> = POINTS[..4]
        .iter()
        .map(|&id| d.position(id).map(|p| (p.x, p.y)))
        .collect();
    let Some(corners) = corners else {
        return Ok(None);
    };
    let (r, l) = eye_centres(&corners);
    let (field, f) = regress::working_field(&img, (l.0 - r.0).hypot(l.1 - r.1))?;
    let scale = |v: Vec<(f64, f64)>| v.into_iter().map(|p| (p.0 / f, p.1 / f)).collect();
    Ok(Some(TrainingPhoto {
        field,
        reference: scale(reference),
        corners: scale(corners),
    }))
}

const USAGE: &str = "usage: train_regressor SET_DIR [OUT] [--synthetic SYNTH_SET]...";

/// A training photo and its mirror image added, or why not reported.
fn add(photos: &mut Vec<TrainingPhoto>, name: &str, p: Result<Option<TrainingPhoto>, Failure>) {
    match p {
        Ok(Some(p)) => {
            photos.push(p.mirrored());
            photos.push(p);
        }
        Ok(None) => eprintln!("{name}: skipped (a point missing)"),
        Err(e) => eprintln!("{name}: skipped ({e})"),
    }
}

fn main() -> Result<(), Failure> {
    let mut args: Vec<PathBuf> = std::env::args_os().skip(1).map(PathBuf::from).collect();
    let mut synthetic = Vec::new();
    while let Some(i) = args.iter().position(|a| a.as_os_str() == "--synthetic") {
        args.remove(i);
        if i < args.len() {
            synthetic.push(args.remove(i));
        }
    }
    let mut args = args.into_iter();
    let set = args.next().ok_or(USAGE)?;
    let out = args.next().unwrap_or_else(|| {
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("templates/detect/regressor.bin")
    });
    let reference: serde_json::Value =
        serde_json::from_slice(&std::fs::read(set.join("reference.json"))?)?;
    let mut cfg = DetectConfig::default();
    cfg.front.regression = Regression::Off;
    let started = std::time::Instant::now();
    let mut photos = Vec::new();
    let images = reference["images"]
        .as_array()
        .ok_or("reference.json: no images[]")?;
    for image in images {
        let file = image["file"].as_str().unwrap_or_default();
        if image["view"] != "front" || !learnt_from(file) {
            continue;
        }
        add(
            &mut photos,
            file,
            photo(&set.join(file), real_points(image), &cfg),
        );
    }
    let real = photos.len() / 2;
    for dir in &synthetic {
        let mut subjects: Vec<_> = std::fs::read_dir(dir)?
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| p.join("truth.json").is_file())
            .collect();
        subjects.sort();
        for s in subjects {
            let truth: serde_json::Value =
                serde_json::from_slice(&std::fs::read(s.join("truth.json"))?)?;
            let name = s.display().to_string();
            add(
                &mut photos,
                &name,
                photo(&s.join("front.png"), truth_points(&truth), &cfg),
            );
        }
    }
    let tc = TrainConfig::default();
    let model = train(&photos, &tc)?;
    let trained_on = format!(
        "{real} real fronts of the even-numbered people of {} and {} synthetic fronts of {}, each with its mirror image; {} stages, {} starts a photo, ridge {}, seed {}",
        set.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default(),
        photos.len() / 2 - real,
        synthetic
            .iter()
            .map(|d| d.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default())
            .collect::<Vec<_>>()
            .join(", "),
        tc.stages,
        tc.starts,
        tc.ridge,
        tc.seed
    );
    let tmp = out.with_extension("bin.tmp");
    std::fs::write(&tmp, model.to_bytes(&trained_on))?;
    std::fs::rename(&tmp, &out)?;
    println!(
        "{}: {trained_on}, in {:.1} s",
        out.display(),
        started.elapsed().as_secs_f64()
    );
    Ok(())
}
