//! How far two renders of the same synthetic set are apart, pixel by pixel: for two set
//! folders made with the same seed and preset (e.g. by an old and a new binary), per view
//! the mean absolute difference per channel (grey levels), the largest, and the share of
//! channel values differing by more than 1 and by more than 2 levels. Printed as JSON.
//!
//! `cargo run --release --example synth_diff -- OLD_SET NEW_SET`

use std::path::Path;

/// Per view: sum of absolute differences, channel values compared, largest difference,
/// values beyond 1 level, beyond 2 levels, photos compared.
#[derive(Default)]
struct Tally {
    sum: u64,
    values: u64,
    max: u8,
    over1: u64,
    over2: u64,
    photos: u32,
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let (Some(old), Some(new)) = (args.get(1), args.get(2)) else {
        return Err("usage: synth_diff OLD_SET NEW_SET".into());
    };
    let mut subjects: Vec<_> = std::fs::read_dir(old)?
        .filter_map(|e| e.ok())
        .filter(|e| e.path().is_dir())
        .map(|e| e.file_name())
        .collect();
    subjects.sort();
    let mut tallies = [Tally::default(), Tally::default()];
    for id in &subjects {
        for (view, tally) in ["front", "side"].iter().zip(tallies.iter_mut()) {
            let find = |dir: &Path| {
                ["png", "jpg"]
                    .iter()
                    .map(|ext| dir.join(id).join(format!("{view}.{ext}")))
                    .find(|p| p.exists())
            };
            let (Some(a), Some(b)) = (find(Path::new(old)), find(Path::new(new))) else {
                continue;
            };
            let (a, b) = (image::open(a)?.to_rgb8(), image::open(b)?.to_rgb8());
            if a.dimensions() != b.dimensions() {
                return Err(format!("{id:?} {view}: the photos' sizes differ").into());
            }
            for (x, y) in a.as_raw().iter().zip(b.as_raw()) {
                let d = x.abs_diff(*y);
                tally.sum += u64::from(d);
                tally.max = tally.max.max(d);
                tally.over1 += u64::from(d > 1);
                tally.over2 += u64::from(d > 2);
            }
            tally.values += a.as_raw().len() as u64;
            tally.photos += 1;
        }
    }
    let report: serde_json::Map<String, serde_json::Value> = ["front", "side"]
        .iter()
        .zip(&tallies)
        .map(|(view, t)| {
            let share = |n: u64| n as f64 / t.values.max(1) as f64;
            (
                (*view).to_string(),
                serde_json::json!({
                    "photos": t.photos,
                    "mean_abs_levels": share(t.sum),
                    "max_abs_levels": t.max,
                    "share_over_1_level": share(t.over1),
                    "share_over_2_levels": share(t.over2),
                }),
            )
        })
        .collect();
    println!("{}", serde_json::to_string_pretty(&report)?);
    Ok(())
}
