//! Template refinement's effect on the front points, in-process: for every subject folder
//! with a `truth.json`, runs the front detector with the templates off, with intensity
//! templates and with gradient templates at every template point, and prints each
//! variant's mean normalised error (truth outer-eye-corner distance, as `facefit eval`) at
//! the canthi, alare and cheilia and over all 35 points.
//!
//! `cargo run --release --example template_eval -- DIR`. `facefit eval` is the measure of
//! record; this is the quick loop for choosing where templates help.

use facefit::detect::template::{TemplateConfig, TemplateKind, Use};
use facefit::detect::{detect_front_photo, DetectConfig, Finding};
use facefit::geometry::{PixelPoint, Side, View};
use facefit::landmarks::scheme::{LandmarkId, Lateral};
use facefit::model::generic::bundled_generic;
use rayon::prelude::*;
use serde_json::Value;
use std::collections::BTreeMap;
use std::path::PathBuf;

const POINTS: [Lateral; 4] = [
    Lateral::Exocanthion,
    Lateral::Endocanthion,
    Lateral::Alare,
    Lateral::Cheilion,
];

fn truth_point(truth: &Value, id: LandmarkId) -> Option<PixelPoint> {
    let p = &truth["points"][id.to_string()][View::Front.name()];
    Some(PixelPoint::new(
        p.get("x")?.as_f64()?,
        p.get("y")?.as_f64()?,
    ))
}

fn variant(u: Use) -> TemplateConfig {
    TemplateConfig {
        exocanthion: u,
        endocanthion: u,
        alare: u,
        cheilion: u,
        ..TemplateConfig::default()
    }
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let root = PathBuf::from(std::env::args().nth(1).ok_or("usage: template_eval DIR")?);
    let generic = bundled_generic()?;
    let variants = [
        ("off", variant(Use::Off)),
        ("intensity", variant(Use::On(TemplateKind::Intensity))),
        ("gradient", variant(Use::On(TemplateKind::Gradient))),
    ];
    let mut subjects: Vec<PathBuf> = std::fs::read_dir(&root)?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.join("truth.json").is_file())
        .collect();
    subjects.sort();
    // Per subject, per variant: (per-point errors of POINTS x sides, all-point NME).
    type Row = Vec<Option<(Vec<f64>, f64)>>;
    let rows: Vec<Row> = subjects
        .par_iter()
        .map(|s| {
            let Some(truth) = std::fs::read_to_string(s.join("truth.json"))
                .ok()
                .and_then(|t| serde_json::from_str::<Value>(&t).ok())
            else {
                return vec![None; variants.len()];
            };
            let photo = s.join("front.png");
            let Ok(img) = facefit::photo::load_photo(&photo) else {
                return vec![None; variants.len()];
            };
            let exo = |side| truth_point(&truth, LandmarkId::Lateral(side, Lateral::Exocanthion));
            let (Some(a), Some(b)) = (exo(Side::Left), exo(Side::Right)) else {
                return vec![None; variants.len()];
            };
            let norm = a.distance(b);
            variants
                .iter()
                .map(|(_, t)| {
                    let mut cfg = DetectConfig::default();
                    cfg.front.templates = t.clone();
                    let d =
                        detect_front_photo(&img, &photo, &BTreeMap::new(), &generic, &cfg).ok()?;
                    let err = |id: LandmarkId| -> Option<f64> {
                        let t = truth_point(&truth, id)?;
                        Some(match d.points.get(&id) {
                            Some(Finding::Seen { position, .. }) => position.distance(t) / norm,
                            _ => 1.0,
                        })
                    };
                    let all: Vec<f64> = LandmarkId::all().filter_map(err).collect();
                    let pts = POINTS
                        .iter()
                        .flat_map(|l| Side::ALL.map(|s| LandmarkId::Lateral(s, *l)))
                        .map(|id| err(id).unwrap_or(f64::NAN))
                        .collect();
                    Some((pts, all.iter().sum::<f64>() / all.len().max(1) as f64))
                })
                .collect()
        })
        .collect();
    println!("{}: {} subjects", root.display(), subjects.len());
    print!("{:24}", "point");
    for (name, _) in &variants {
        print!(" {name:>10}");
    }
    println!();
    let names: Vec<String> = POINTS
        .iter()
        .flat_map(|l| Side::ALL.map(|s| LandmarkId::Lateral(s, *l).to_string()))
        .collect();
    for (k, name) in names.iter().enumerate() {
        print!("{name:24}");
        for v in 0..variants.len() {
            let e: Vec<f64> = rows
                .iter()
                .filter_map(|r| r[v].as_ref().map(|x| x.0[k]))
                .filter(|e| e.is_finite())
                .collect();
            print!(" {:>10.4}", e.iter().sum::<f64>() / e.len().max(1) as f64);
        }
        println!();
    }
    print!("{:24}", "front NME (35 points)");
    for v in 0..variants.len() {
        let e: Vec<f64> = rows
            .iter()
            .filter_map(|r| r[v].as_ref().map(|x| x.1))
            .collect();
        print!(" {:>10.4}", e.iter().sum::<f64>() / e.len().max(1) as f64);
    }
    println!();
    Ok(())
}
