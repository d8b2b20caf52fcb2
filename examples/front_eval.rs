//! Front-photo detection accuracy on a synthetic set, in-process (no landmark files are
//! written): for every subject folder with a `truth.json`, runs the front detector on
//! `front.png` and prints the NME (mean point error over the truth's outer-eye-corner
//! distance, the spec's normalisation, docs in landmarks.md), the failure rate at 0.08, the
//! per-point mean errors, the mean error per confidence band and the worst subjects.
//!
//! `cargo run --release --example front_eval -- DIR [WORST]` (WORST defaults to 10).
//! `facefit eval DIR` measures both views through the whole pipeline; this is the quicker
//! loop for the front alone.

use facefit::detect::{detect_front_photo, DetectConfig, Finding};
use facefit::geometry::{PixelPoint, View};
use facefit::landmarks::scheme::LandmarkId;
use facefit::model::generic::bundled_generic;
use rayon::prelude::*;
use serde_json::Value;
use std::collections::BTreeMap;
use std::path::PathBuf;

/// The failure threshold of the issue: NME above 0.08 of the eye-corner distance.
const FAILURE_NME: f64 = 0.08;
/// Confidence bands reported (fifths of [0, 1]).
const BANDS: usize = 5;

fn truth_point(truth: &Value, id: LandmarkId) -> Option<PixelPoint> {
    let p = &truth["points"][id.to_string()][View::Front.name()];
    Some(PixelPoint::new(
        p.get("x")?.as_f64()?,
        p.get("y")?.as_f64()?,
    ))
}

type Errors = Vec<(LandmarkId, f64, f64)>;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let root = PathBuf::from(args.get(1).ok_or("usage: front_eval DIR [WORST]")?);
    let worst: usize = args.get(2).map_or(Ok(10), |a| a.parse())?;
    let generic = bundled_generic()?;
    let cfg = DetectConfig::default();
    let mut subjects: Vec<PathBuf> = std::fs::read_dir(&root)?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.join("truth.json").is_file())
        .collect();
    subjects.sort();
    let started = std::time::Instant::now();
    let results: Vec<(PathBuf, Option<Errors>)> = subjects
        .par_iter()
        .map(|s| -> Result<_, String> {
            let truth: Value = serde_json::from_str(
                &std::fs::read_to_string(s.join("truth.json")).map_err(|e| e.to_string())?,
            )
            .map_err(|e| e.to_string())?;
            let photo = s.join("front.png");
            let img = facefit::photo::load_photo(&photo).map_err(|e| e.to_string())?;
            let exo = |side| {
                truth_point(
                    &truth,
                    LandmarkId::Lateral(side, facefit::landmarks::scheme::Lateral::Exocanthion),
                )
            };
            let (Some(a), Some(b)) = (
                exo(facefit::geometry::Side::Left),
                exo(facefit::geometry::Side::Right),
            ) else {
                return Ok((s.clone(), None));
            };
            let norm = a.distance(b);
            if std::env::var_os("FRONT_EVAL_BOX").is_some() {
                // Where the cascade box sits relative to the truth pupils (tuning aid).
                let (small, f) = facefit::detect::working_copy(&img, cfg.cascade_long_side);
                let faces = facefit::detect::front::face::find_faces(
                    &facefit::detect::plane::Plane::luma(&small),
                    &photo,
                    &cfg.front.face,
                )
                .map_err(|e| e.to_string())?;
                let pupil = |side| {
                    truth_point(
                        &truth,
                        LandmarkId::Lateral(side, facefit::landmarks::scheme::Lateral::Pupil),
                    )
                };
                if let (Some(bx), Some(l), Some(r)) = (
                    faces.boxes.first(),
                    pupil(facefit::geometry::Side::Left),
                    pupil(facefit::geometry::Side::Right),
                ) {
                    let w = bx.w * f;
                    println!(
                        "box {}: gap {:.3} mid {:.3} rows {:.3} exo/box {:.3}",
                        s.display(),
                        l.distance(r) / w,
                        ((l.x + r.x) / 2.0 - (bx.x + bx.w / 2.0) * f) / w,
                        ((l.y + r.y) / 2.0 - bx.y * f) / (bx.h * f),
                        norm / w
                    );
                }
            }
            let d = match detect_front_photo(&img, &photo, &BTreeMap::new(), &generic, &cfg) {
                Ok(d) => d,
                Err(e) => {
                    eprintln!("{e}");
                    return Ok((s.clone(), None));
                }
            };
            let errs = LandmarkId::all()
                .filter_map(|id| {
                    let t = truth_point(&truth, id)?;
                    Some(match d.points.get(&id) {
                        Some(Finding::Seen {
                            position,
                            confidence,
                        }) => (id, position.distance(t) / norm, *confidence),
                        _ => (id, 1.0, 0.0),
                    })
                })
                .collect();
            Ok((s.clone(), Some(errs)))
        })
        .collect::<Result<_, _>>()?;
    let elapsed = started.elapsed().as_secs_f64();
    let mut nmes: Vec<(f64, &PathBuf)> = Vec::new();
    let mut per_point: BTreeMap<LandmarkId, Vec<f64>> = BTreeMap::new();
    let mut bands = [(0.0f64, 0usize); BANDS];
    let mut refused = 0;
    for (s, r) in &results {
        let Some(errs) = r else {
            refused += 1;
            continue;
        };
        let nme = errs.iter().map(|e| e.1).sum::<f64>() / errs.len().max(1) as f64;
        nmes.push((nme, s));
        for (id, e, c) in errs {
            per_point.entry(*id).or_default().push(*e);
            let b = ((c * BANDS as f64) as usize).min(BANDS - 1);
            bands[b].0 += e;
            bands[b].1 += 1;
        }
    }
    let mut sorted: Vec<f64> = nmes.iter().map(|n| n.0).collect();
    sorted.sort_by(f64::total_cmp);
    let n = sorted.len().max(1);
    println!(
        "{}: {} subjects, {refused} refused, {elapsed:.1} s",
        root.display(),
        subjects.len()
    );
    println!(
        "front NME mean {:.4} median {:.4} failure@{FAILURE_NME} {:.3}",
        sorted.iter().sum::<f64>() / n as f64,
        sorted.get(sorted.len() / 2).copied().unwrap_or(f64::NAN),
        sorted.iter().filter(|x| **x > FAILURE_NME).count() as f64 / n as f64
    );
    println!("per point (mean, median):");
    for (id, v) in &per_point {
        let mut s = v.clone();
        s.sort_by(f64::total_cmp);
        println!(
            "  {:24} {:.4} {:.4}",
            id.to_string(),
            v.iter().sum::<f64>() / v.len() as f64,
            s[s.len() / 2]
        );
    }
    println!("confidence band: mean error (points)");
    for (i, (sum, k)) in bands.iter().enumerate() {
        println!(
            "  {:.1}-{:.1}: {:.4} ({k})",
            i as f64 / BANDS as f64,
            (i + 1) as f64 / BANDS as f64,
            if *k > 0 { sum / *k as f64 } else { f64::NAN }
        );
    }
    nmes.sort_by(|a, b| b.0.total_cmp(&a.0));
    println!("worst:");
    let by_subject: BTreeMap<&PathBuf, &Errors> = results
        .iter()
        .filter_map(|(s, r)| r.as_ref().map(|e| (s, e)))
        .collect();
    for (nme, s) in nmes.iter().take(worst) {
        // The three points furthest off: what the failure is made of.
        let mut errs: Vec<_> = by_subject.get(s).map(|e| e.to_vec()).unwrap_or_default();
        errs.sort_by(|a, b| b.1.total_cmp(&a.1));
        let top: Vec<String> = errs
            .iter()
            .take(3)
            .map(|(id, e, c)| format!("{id} {e:.3} (c {c:.2})"))
            .collect();
        println!("  {:.4} {}  {}", nme, s.display(), top.join(", "));
    }
    Ok(())
}
