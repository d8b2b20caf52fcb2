//! Do the synthetic photos look like faces to a detector that knows nothing about facefit?
//! Runs OpenCV's stock Haar cascades over `N` synthetic subjects: the frontal-face cascade
//! on the front photos, the profile cascade on the side photos (and on their mirror image,
//! since the cascade was trained on one facing only), and prints the detection rates as
//! JSON.
//!
//! A detection counts when its box contains the truth point the face is centred on: the
//! nasion in the front photo; in the profile, the mean of the near exocanthion, the
//! subnasale and the pronasale (those the truth shows).
//!
//! `profile_raw_windows_*` is a diagnostic: per subject, the profile cascade's raw windows
//! (minNeighbors 0, before grouping) that contain the centre point; their mean is a
//! smoother objective than the rate, and subjects with none are far from a hit.
//!
//! `cargo run --example synth_haar -- [COUNT] [SEED] [clean|hard]` (defaults 200, 1, clean).

use facefit::anim::expression::ExpressionSet;
use facefit::geometry::{PixelPoint, View};
use facefit::landmarks::scheme::{LandmarkId, Lateral, Midline};
use facefit::model::generic::bundled_generic;
use facefit::synth::{Preset, SynthConfig, Synthesiser};
use opencv::core::{Rect, Size, Vector};
use opencv::objdetect::CascadeClassifier;
use opencv::prelude::*;
use opencv::{imgcodecs, imgproc};
use rayon::prelude::*;

const CASCADES: &str = "/usr/share/opencv4/haarcascades";
/// OpenCV's documented defaults for detectMultiScale: 10% scale steps, 3 neighbours.
const SCALE_FACTOR: f64 = 1.1;
const MIN_NEIGHBOURS: i32 = 3;
/// Smallest face searched, pixels (a face here is ~400 px wide; this only skips noise).
const MIN_FACE_PX: i32 = 60;
/// Subjects rendered at once before detection (bounds the memory held).
const BATCH: u64 = 16;

fn contains(r: &Rect, p: PixelPoint) -> bool {
    let (x, y) = (p.x, p.y);
    x >= f64::from(r.x)
        && x < f64::from(r.x + r.width)
        && y >= f64::from(r.y)
        && y < f64::from(r.y + r.height)
}

fn detect(cc: &mut CascadeClassifier, gray: &Mat) -> opencv::Result<Vec<Rect>> {
    let mut faces = Vector::<Rect>::new();
    cc.detect_multi_scale(
        gray,
        &mut faces,
        SCALE_FACTOR,
        MIN_NEIGHBOURS,
        0,
        Size::new(MIN_FACE_PX, MIN_FACE_PX),
        Size::new(0, 0),
    )?;
    Ok(faces.to_vec())
}

/// How many raw windows of `cc` (before grouping: minNeighbors 0) contain `p`: a smoother
/// measure of how face-like the cascade finds the image than the hit itself (a hit needs
/// 3 overlapping windows).
fn raw_windows(cc: &mut CascadeClassifier, gray: &Mat, p: PixelPoint) -> opencv::Result<usize> {
    let mut faces = Vector::<Rect>::new();
    cc.detect_multi_scale(
        gray,
        &mut faces,
        SCALE_FACTOR,
        0,
        0,
        Size::new(MIN_FACE_PX, MIN_FACE_PX),
        Size::new(0, 0),
    )?;
    Ok(faces.iter().filter(|r| contains(r, p)).count())
}

fn gray(bytes: &[u8]) -> opencv::Result<Mat> {
    let img = imgcodecs::imdecode(
        &Vector::<u8>::from_slice(bytes),
        imgcodecs::IMREAD_GRAYSCALE,
    )?;
    let mut eq = Mat::default();
    imgproc::equalize_hist(&img, &mut eq)?;
    Ok(eq)
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let count: u64 = args.get(1).map_or(Ok(200), |a| a.parse())?;
    let seed: u64 = args.get(2).map_or(Ok(1), |a| a.parse())?;
    let preset = match args.get(3).map(String::as_str) {
        None | Some("clean") => Preset::Clean,
        Some("hard") => Preset::Hard,
        Some(other) => return Err(format!("preset '{other}' is not clean or hard").into()),
    };
    let config = SynthConfig::preset(preset);
    let generic = bundled_generic()?;
    let library = ExpressionSet::bundled()?;
    let mut frontal =
        CascadeClassifier::new(format!("{CASCADES}/haarcascade_frontalface_default.xml"))?;
    let mut profile = CascadeClassifier::new(format!("{CASCADES}/haarcascade_profileface.xml"))?;
    let (mut front_hits, mut side_hits, mut side_hits_mirrored_only) = (0u64, 0u64, 0u64);
    let mut misses = Vec::new();
    // Per subject, the profile's raw windows round the centre (the better of direct and
    // mirrored).
    let mut raw_counts: Vec<usize> = Vec::new();
    let started = std::time::Instant::now();
    let maker = Synthesiser::new(&generic, &library, &config)?;
    let mut first = 0;
    while first < count {
        let last = (first + BATCH).min(count);
        let subjects: Vec<_> = (first..last)
            .into_par_iter()
            .map(|i| maker.subject(seed, i))
            .collect::<Result<_, _>>()?;
        for s in &subjects {
            let nasion = s
                .truth
                .seen(LandmarkId::Midline(Midline::Nasion), View::Front)
                .ok_or("nasion hidden in the front photo")?;
            let g = gray(&s.photos[0].bytes)?;
            let front_ok = detect(&mut frontal, &g)?
                .iter()
                .any(|r| contains(r, nasion));
            // The profile's centre: the mean of whichever of the near exocanthion, the
            // subnasale and the pronasale the truth shows (a turned head may hide one).
            let near: Vec<PixelPoint> = [
                LandmarkId::Lateral(facefit::geometry::Side::Left, Lateral::Exocanthion),
                LandmarkId::Lateral(facefit::geometry::Side::Right, Lateral::Exocanthion),
                LandmarkId::Midline(Midline::Subnasale),
                LandmarkId::Midline(Midline::Pronasale),
            ]
            .iter()
            .filter_map(|&id| s.truth.seen(id, View::Side))
            .collect();
            if near.is_empty() {
                return Err(format!("{}: no profile centre point is seen", s.id).into());
            }
            let k = near.len() as f64;
            let centre = PixelPoint::new(
                near.iter().map(|p| p.x).sum::<f64>() / k,
                near.iter().map(|p| p.y).sum::<f64>() / k,
            );
            let g = gray(&s.photos[1].bytes)?;
            let boxes = detect(&mut profile, &g)?;
            let direct = boxes.iter().any(|r| contains(r, centre));
            // SYNTH_HAAR_DEBUG=DIR writes each profile with its detections drawn.
            if let Some(dir) = std::env::var_os("SYNTH_HAAR_DEBUG") {
                let mut shown = imgcodecs::imdecode(
                    &Vector::<u8>::from_slice(&s.photos[1].bytes),
                    imgcodecs::IMREAD_COLOR,
                )?;
                for r in &boxes {
                    imgproc::rectangle(
                        &mut shown,
                        *r,
                        opencv::core::Scalar::new(0.0, 255.0, 0.0, 0.0),
                        3,
                        imgproc::LINE_8,
                        0,
                    )?;
                }
                let path = std::path::Path::new(&dir).join(format!("{}-side.png", s.id));
                imgcodecs::imwrite(&path, &shown, &Vector::new())?;
            }
            let mut flipped = Mat::default();
            opencv::core::flip(&g, &mut flipped, 1)?;
            let w = f64::from(g.cols());
            let mirrored_centre = PixelPoint::new(w - centre.x, centre.y);
            let mirrored = detect(&mut profile, &flipped)?
                .iter()
                .any(|r| contains(r, mirrored_centre));
            raw_counts.push(raw_windows(&mut profile, &g, centre)?.max(raw_windows(
                &mut profile,
                &flipped,
                mirrored_centre,
            )?));
            front_hits += u64::from(front_ok);
            side_hits += u64::from(direct || mirrored);
            side_hits_mirrored_only += u64::from(mirrored && !direct);
            if !front_ok || !(direct || mirrored) {
                misses.push(format!(
                    "{}{}{}",
                    s.id,
                    if front_ok { "" } else { " front" },
                    if direct || mirrored { "" } else { " side" }
                ));
            }
        }
        first = last;
    }
    let n = count.max(1) as f64;
    println!(
        "{}",
        serde_json::to_string_pretty(&serde_json::json!({
            "preset": preset,
            "seed": seed,
            "subjects": count,
            "size": [config.width, config.height],
            "frontal_cascade_rate": front_hits as f64 / n,
            "profile_cascade_rate": side_hits as f64 / n,
            "profile_found_only_in_mirror": side_hits_mirrored_only,
            "profile_raw_windows_mean": raw_counts.iter().sum::<usize>() as f64 / n,
            "profile_raw_windows_none": raw_counts.iter().filter(|&&c| c == 0).count(),
            "profile_raw_windows_one_or_two": raw_counts.iter().filter(|&&c| (1..3).contains(&c)).count(),
            "misses": misses,
            "seconds": started.elapsed().as_secs_f64(),
        }))?
    );
    Ok(())
}
