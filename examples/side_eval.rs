//! Side-view accuracy on a synthetic set, fast: runs the side detector alone (or, with
//! `both`, the whole two-view run with the cross-check, and with `both-noagree` without it)
//! on every subject of a folder made by `facefit synth`, and prints the side view's NME
//! (docs/landmarks.md normalisation: the square root of the truth points' bounding-box
//! area), the failure rate at 0.08, per-point mean errors, error by confidence band and
//! the worst subjects. The same measure as the ignored test in tests/detect_cli.rs, without
//! a process per subject.
//!
//! `cargo run --release --example side_eval -- DIR [side|both|both-noagree]`; with
//! `SIDE_EVAL_CSV=FILE` it also writes every placed point's signed error (x, y over the
//! normalisation) to FILE.

use facefit::detect::{detect_files, detect_side_photo, DetectConfig, Finding, Photos};
use facefit::landmarks::scheme::LandmarkId;
use facefit::model::generic::bundled_generic;
use rayon::prelude::*;
use serde_json::Value;
use std::collections::BTreeMap;
use std::path::PathBuf;

/// The failure threshold of the issue.
const FAIL_AT: f64 = 0.08;
/// Worst subjects listed.
const WORST: usize = 12;

fn xy(v: &Value) -> Option<(f64, f64)> {
    Some((v.get("x")?.as_f64()?, v.get("y")?.as_f64()?))
}

struct Outcome {
    name: String,
    nme: Option<f64>,
    points: Vec<(String, f64, f64)>,
    /// Per point: id, detected minus truth (x, y) over the normalisation, for `SIDE_EVAL_CSV`.
    signed: Vec<(String, f64, f64)>,
    note: String,
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let Some(root) = args.get(1).map(PathBuf::from) else {
        eprintln!("usage: side_eval DIR [side|both|both-noagree]");
        std::process::exit(2);
    };
    let mode = args.get(2).map_or("side", String::as_str).to_string();
    let generic = match bundled_generic() {
        Ok(g) => g,
        Err(e) => {
            eprintln!("{e}");
            std::process::exit(1);
        }
    };
    let mut cfg = DetectConfig::default();
    if mode == "both-noagree" {
        cfg.agree.min_points = usize::MAX;
    }
    let mut subjects: Vec<PathBuf> = std::fs::read_dir(&root)
        .map(|r| r.filter_map(|e| e.ok().map(|e| e.path())).collect())
        .unwrap_or_default();
    subjects.retain(|p| p.join("truth.json").is_file());
    subjects.sort();
    let out = std::env::temp_dir().join(format!("side_eval_{}", std::process::id()));
    let _ = std::fs::create_dir_all(&out);
    let outcomes: Vec<Outcome> = subjects
        .par_iter()
        .map(|s| {
            let name = s
                .file_name()
                .map(|n| n.to_string_lossy().into_owned())
                .unwrap_or_default();
            let want: Value = std::fs::read_to_string(s.join("truth.json"))
                .ok()
                .and_then(|t| serde_json::from_str(&t).ok())
                .unwrap_or(Value::Null);
            let side = s.join("side.png");
            let det = if mode == "side" {
                facefit::photo::load_photo(&side).and_then(|img| {
                    detect_side_photo(&img, &side, &BTreeMap::new(), None, &generic, &cfg)
                })
            } else {
                let photos = Photos {
                    front: Some(s.join("front.png")),
                    side: Some(side.clone()),
                };
                detect_files(
                    &photos,
                    &out.join(format!("{name}.json")),
                    &name,
                    &generic,
                    &cfg,
                )
                .and_then(|o| {
                    o.detections
                        .get(&facefit::geometry::View::Side)
                        .cloned()
                        .ok_or(facefit::error::Error::NoFace(side.clone()))
                })
            };
            let d = match det {
                Ok(d) => d,
                Err(e) => {
                    return Outcome {
                        name,
                        nme: None,
                        points: vec![],
                        signed: vec![],
                        note: e.to_string(),
                    }
                }
            };
            let truth: Vec<(String, (f64, f64))> = want["points"]
                .as_object()
                .map(|o| {
                    o.iter()
                        .filter_map(|(k, v)| xy(&v["side"]).map(|p| (k.clone(), p)))
                        .collect()
                })
                .unwrap_or_default();
            let (x0, x1, y0, y1) = truth.iter().fold(
                (f64::MAX, f64::MIN, f64::MAX, f64::MIN),
                |(a, b, c, e), (_, p)| (a.min(p.0), b.max(p.0), c.min(p.1), e.max(p.1)),
            );
            let norm = ((x1 - x0) * (y1 - y0)).sqrt();
            let mut points = Vec::new();
            let mut signed = Vec::new();
            for (id, (tx, ty)) in &truth {
                let got = LandmarkId::all()
                    .find(|l| l.to_string() == *id)
                    .and_then(|l| d.points.get(&l));
                let (e, c) = match got {
                    Some(Finding::Seen {
                        position,
                        confidence,
                    }) => {
                        signed.push((
                            id.clone(),
                            (position.x - tx) / norm,
                            (position.y - ty) / norm,
                        ));
                        ((position.x - tx).hypot(position.y - ty) / norm, *confidence)
                    }
                    _ => (1.0, 0.0),
                };
                points.push((id.clone(), e, c));
            }
            let nme = points.iter().map(|p| p.1).sum::<f64>() / points.len().max(1) as f64;
            Outcome {
                name,
                nme: Some(nme),
                points,
                signed,
                note: format!("{:?}", d.facing),
            }
        })
        .collect();
    let _ = std::fs::remove_dir_all(&out);
    // `SIDE_EVAL_CSV=FILE`: every placed point's signed error, for plots.
    if let Ok(csv) = std::env::var("SIDE_EVAL_CSV") {
        let mut text = String::from("subject,point,dx,dy\n");
        for o in &outcomes {
            for (id, dx, dy) in &o.signed {
                text.push_str(&format!("{},{id},{dx:.5},{dy:.5}\n", o.name));
            }
        }
        if let Err(e) = std::fs::write(&csv, text) {
            eprintln!("{csv}: {e}");
        }
    }
    let ok: Vec<&Outcome> = outcomes.iter().filter(|o| o.nme.is_some()).collect();
    let mut v: Vec<f64> = ok.iter().filter_map(|o| o.nme).collect();
    v.sort_by(f64::total_cmp);
    let refused: Vec<&Outcome> = outcomes.iter().filter(|o| o.nme.is_none()).collect();
    let fail = v.iter().filter(|x| **x > FAIL_AT).count();
    println!(
        "{} ({mode}): {} subjects, {} refused; side NME mean {:.4} median {:.4} failure@{FAIL_AT} {:.3} ({} of {})",
        root.display(),
        outcomes.len(),
        refused.len(),
        v.iter().sum::<f64>() / v.len().max(1) as f64,
        v.get(v.len() / 2).copied().unwrap_or(f64::NAN),
        fail as f64 / v.len().max(1) as f64,
        fail,
        v.len()
    );
    let mut per_point: BTreeMap<String, Vec<f64>> = BTreeMap::new();
    let mut bands = [[0.0f64; 2]; 5];
    for o in &ok {
        for (id, e, c) in &o.points {
            per_point.entry(id.clone()).or_default().push(*e);
            let b = ((c * 5.0) as usize).min(4);
            bands[b][0] += e;
            bands[b][1] += 1.0;
        }
    }
    for (k, e) in &per_point {
        let mut s = e.clone();
        s.sort_by(f64::total_cmp);
        println!(
            "  {k:28} mean {:.4} median {:.4}",
            e.iter().sum::<f64>() / e.len() as f64,
            s[s.len() / 2]
        );
    }
    for (b, [sum, n]) in bands.iter().enumerate() {
        if *n > 0.0 {
            println!(
                "  confidence [{:.1}, {:.1}): {n} points, mean error {:.4}",
                b as f64 / 5.0,
                (b + 1) as f64 / 5.0,
                sum / n
            );
        }
    }
    let mut worst: Vec<&&Outcome> = ok.iter().collect();
    worst.sort_by(|a, b| b.nme.unwrap_or(0.0).total_cmp(&a.nme.unwrap_or(0.0)));
    for o in worst.iter().take(WORST) {
        println!("  worst {} {:.4} {}", o.name, o.nme.unwrap_or(0.0), o.note);
    }
    for o in &refused {
        println!("  refused {}: {}", o.name, o.note);
    }
}
