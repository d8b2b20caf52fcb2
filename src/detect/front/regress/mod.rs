//! The front's eye, nose and mouth points placed jointly by cascaded regression (the
//! supervised descent method of Xiong and De la Torre), learnt from real photos.
//!
//! The local detectors measure each feature alone near where the generic face's proportions
//! put it; on real photos a nose tip, a moustache or a lower lip's shadow then takes a
//! point a feature away, and nothing ties the points together. Here the mean shape is
//! placed by the detected eye centres and moved by a few linear maps, each from the gradient
//! orientation histograms around every current point to every point's step: the maps are
//! learnt from real faces, so they carry both what real skin looks like around each point
//! and how the points sit relative to one another. The model ships in
//! `templates/detect/regressor.bin`; `cargo run --release --example train_regressor` makes
//! it (templates/detect/README.md). Operator points are held where they were placed.

pub mod features;
mod file;
pub mod train;

use crate::detect::plane::{self, Plane};
use crate::detect::{Finding, ViewDetection};
use crate::error::{Error, Result};
use crate::geometry::{PixelPoint, Side};
use crate::landmarks::scheme::{LandmarkId, Lateral, Midline};
use features::{eye_centres, Field, Frame, CANVAS, EYES, PER_POINT, SMOOTH_SIGMA};
use image::RgbImage;
use std::collections::BTreeMap;
use std::sync::OnceLock;

pub use train::{train, TrainConfig, TrainingPhoto};

/// Points in [`POINTS`] order, in one image's pixels.
pub type Shape = Vec<(f64, f64)>;

/// Whether the front reading's points are re-placed by the bundled regressor.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Regression {
    /// The local detectors' points stand.
    Off,
    /// The points the regressor knows are re-placed by it, started from the detected eye
    /// corners.
    #[default]
    Bundled,
}

/// The points the regressor places, in its order: the eye corners first (they fix the
/// canonical frame), then the nose, the mouth and the chin.
pub const POINTS: [LandmarkId; 15] = [
    LandmarkId::Lateral(Side::Right, Lateral::Exocanthion),
    LandmarkId::Lateral(Side::Right, Lateral::Endocanthion),
    LandmarkId::Lateral(Side::Left, Lateral::Endocanthion),
    LandmarkId::Lateral(Side::Left, Lateral::Exocanthion),
    LandmarkId::Midline(Midline::Nasion),
    LandmarkId::Midline(Midline::Pronasale),
    LandmarkId::Midline(Midline::Subnasale),
    LandmarkId::Lateral(Side::Right, Lateral::Alare),
    LandmarkId::Lateral(Side::Left, Lateral::Alare),
    LandmarkId::Lateral(Side::Right, Lateral::Cheilion),
    LandmarkId::Lateral(Side::Left, Lateral::Cheilion),
    LandmarkId::Midline(Midline::LabraleSuperius),
    LandmarkId::Midline(Midline::Stomion),
    LandmarkId::Midline(Midline::LabraleInferius),
    LandmarkId::Midline(Midline::Menton),
];

/// Largest eye-centre distance, in photo pixels, the canonical frame is sampled from; a
/// larger face is first reduced by area averaging, so that the warp (48 px between the
/// eyes) never skips pixels by more than two and a 6000 px photo costs what a 600 px one
/// does.
pub const MAX_EYE_PIXELS: f64 = 96.0;

/// The starts a reading is regressed from, as (shift right, shift down, scale) of the
/// mean shape placed by the eye corners, shifts in eye-corner distances: the detected start
/// and four a few per cent off it. Their mean is the answer, their spread the confidence:
/// where the photo pins a point, every start ends on it.
const STARTS: [(f64, f64, f64); 5] = [
    (0.0, 0.0, 1.0),
    (0.03, 0.0, 1.0),
    (-0.03, 0.0, 1.0),
    (0.0, 0.03, 1.05),
    (0.0, -0.03, 0.95),
];
/// Spread of the starts' ends, in eye-corner distances, at which a point's confidence has
/// fallen to its floor: starts that end a twentieth of the eye distance apart found nothing
/// that holds them.
const UNSETTLED_SPREAD: f64 = 0.05;
/// Confidence bounds of a regressed point.
const CONFIDENCE: (f64, f64) = (0.2, 0.9);

/// A learnt cascade: the mean shape in the canonical frame and one linear map per stage.
#[derive(Clone, Debug, PartialEq)]
pub struct Regressor {
    /// The mean of the training shapes, canonical pixels, in [`POINTS`] order.
    pub mean: Vec<(f64, f64)>,
    /// Per stage, a `(POINTS.len() * PER_POINT + 1) x (2 * POINTS.len())` map, row-major:
    /// descriptors (and a constant 1) to each point's (x, y) step.
    pub stages: Vec<Vec<f32>>,
}

/// Values in one stage's map.
pub fn stage_len() -> usize {
    (POINTS.len() * PER_POINT + 1) * 2 * POINTS.len()
}

impl Regressor {
    /// The model shipped in the binary.
    ///
    /// # Errors
    /// [`Error::Invalid`] naming the file when the embedded model is malformed (a build
    /// error, caught by the tests).
    pub fn bundled() -> Result<&'static Regressor> {
        static MODEL: OnceLock<std::result::Result<Regressor, String>> = OnceLock::new();
        MODEL
            .get_or_init(|| {
                file::parse(include_bytes!("../../../../templates/detect/regressor.bin"))
            })
            .as_ref()
            .map_err(|e| Error::invalid(file::NAME, e.clone()))
    }

    /// The model as file bytes, `trained_on` saying what it was learnt from.
    pub fn to_bytes(&self, trained_on: &str) -> Vec<u8> {
        file::to_bytes(self, trained_on)
    }

    /// The mean shape placed in a photo by its four eye corners (photo pixels).
    pub fn start(&self, corners: &[(f64, f64)]) -> Option<Vec<(f64, f64)>> {
        let (r, l) = eye_centres(corners);
        let back = Frame::from_eyes(r, l)?.inverse();
        Some(self.mean.iter().map(|&p| back.apply(p)).collect())
    }

    /// The shape moved from `shape` through every stage on `field` (photo pixels); points
    /// with a `fixed` position are put back there after each stage. `None` when the eye
    /// corners collapse onto one point.
    pub fn run(
        &self,
        field: &Field,
        mut shape: Shape,
        fixed: &[Option<(f64, f64)>],
    ) -> Option<Shape> {
        for map in &self.stages {
            let (r, l) = eye_centres(&shape);
            let frame = Frame::from_eyes(r, l)?;
            let canonical: Vec<_> = shape.iter().map(|&p| frame.apply(p)).collect();
            let steps = step(map, &describe(field, &frame, &canonical));
            let back = frame.inverse();
            for (i, p) in shape.iter_mut().enumerate() {
                let (dx, dy) = (f64::from(steps[2 * i]), f64::from(steps[2 * i + 1]));
                *p = fixed[i]
                    .unwrap_or_else(|| back.apply((canonical[i].0 + dx, canonical[i].1 + dy)));
            }
        }
        Some(shape)
    }
}

/// Every point's descriptor in the canonical view of `field` through `frame`, and a
/// constant 1.
pub fn describe(field: &Field, frame: &Frame, canonical: &[(f64, f64)]) -> Vec<f32> {
    let mut phi = Vec::with_capacity(canonical.len() * PER_POINT + 1);
    for &p in canonical {
        field.describe(frame, p, &mut phi);
    }
    phi.push(1.0);
    phi
}

/// `phi` times a row-major map of `phi.len()` rows.
fn step(map: &[f32], phi: &[f32]) -> Vec<f32> {
    let cols = map.len() / phi.len();
    let mut out = vec![0f32; cols];
    for (row, &v) in map.chunks_exact(cols).zip(phi) {
        if v != 0.0 {
            out.iter_mut().zip(row).for_each(|(o, m)| *o += v * m);
        }
    }
    out
}

/// The gradient field of the photo at a size where the eyes are at most
/// [`MAX_EYE_PIXELS`] apart, smoothed by about one canonical pixel, and the factor from its
/// pixels to the photo's.
///
/// # Errors
/// [`Plane::blurred`]'s.
pub fn working_field(img: &RgbImage, eye_distance: f64) -> Result<(Field, f64)> {
    let f = (eye_distance / MAX_EYE_PIXELS).max(1.0);
    let (gray, f) = if f <= 1.0 {
        (Plane::luma(img), 1.0)
    } else {
        let w = ((f64::from(img.width()) / f).round() as u32).max(1);
        let h = ((f64::from(img.height()) / f).round() as u32).max(1);
        let small = plane::shrink(img, w, h);
        (Plane::luma(&small), f64::from(img.width()) / f64::from(w))
    };
    let canonical_px = (eye_distance / f) / (EYES[1].0 - EYES[0].0);
    Ok((Field::of(&gray, SMOOTH_SIGMA * canonical_px)?, f))
}

/// The points of a front reading the regressor knows, re-placed by it on `img` (the
/// photo the reading's positions refer to), starting from the reading's eye corners;
/// `manual` points stay. Leaves the reading alone when it lacks an eye corner.
///
/// # Errors
/// [`Plane::blurred`]'s.
pub fn refine(
    img: &RgbImage,
    reading: &mut ViewDetection,
    manual: &BTreeMap<LandmarkId, PixelPoint>,
    model: &Regressor,
) -> Result<()> {
    let seen = |id| reading.position(id).map(features::tuple);
    let Some(corners) = POINTS[..4]
        .iter()
        .map(|&id| seen(id))
        .collect::<Option<Vec<_>>>()
    else {
        return Ok(());
    };
    let (r, l) = eye_centres(&corners);
    let eye_distance = (l.0 - r.0).hypot(l.1 - r.1);
    let (field, f) = working_field(img, eye_distance)?;
    let to_work = |p: (f64, f64)| (p.0 / f, p.1 / f);
    let corners: Vec<_> = corners.into_iter().map(to_work).collect();
    let Some(start) = model.start(&corners) else {
        return Ok(());
    };
    // The operator's points, and those a cue the regressor does not know measured.
    let held = |id: &LandmarkId| {
        manual.get(id).copied().or_else(|| {
            reading
                .anchored
                .contains(id)
                .then(|| reading.position(*id))
                .flatten()
        })
    };
    let fixed: Vec<_> = POINTS
        .iter()
        .map(|id| held(id).map(|p| to_work(features::tuple(p))))
        .collect();
    let Some((shape, spread)) = settle(model, &field, &start, &fixed) else {
        return Ok(());
    };
    for ((id, p), spread) in POINTS.iter().zip(shape).zip(spread) {
        if fixed_at(&fixed, id) || !(p.0.is_finite() && p.1.is_finite()) {
            continue;
        }
        let settled = 1.0 - spread / UNSETTLED_SPREAD;
        reading.points.insert(
            *id,
            Finding::Seen {
                position: PixelPoint::new(p.0 * f, p.1 * f),
                confidence: settled.clamp(CONFIDENCE.0, CONFIDENCE.1),
            },
        );
    }
    Ok(())
}

/// Whether `id` is held fixed.
fn fixed_at(fixed: &[Option<(f64, f64)>], id: &LandmarkId) -> bool {
    POINTS
        .iter()
        .position(|p| p == id)
        .is_some_and(|i| fixed[i].is_some())
}

/// The mean of the cascade's ends from each of [`STARTS`] about `start`, and each point's
/// spread (root mean square distance of the ends from their mean) in eye-corner distances.
fn settle(
    model: &Regressor,
    field: &Field,
    start: &[(f64, f64)],
    fixed: &[Option<(f64, f64)>],
) -> Option<(Shape, Vec<f64>)> {
    let span = (start[3].0 - start[0].0).hypot(start[3].1 - start[0].1);
    let n = start.len() as f64;
    let c = start
        .iter()
        .fold((0.0, 0.0), |s, q| (s.0 + q.0 / n, s.1 + q.1 / n));
    let mut ends = Vec::with_capacity(STARTS.len());
    for (dx, dy, k) in STARTS {
        let moved = start
            .iter()
            .zip(fixed)
            .map(|(q, m)| {
                m.unwrap_or((
                    c.0 + k * (q.0 - c.0) + dx * span,
                    c.1 + k * (q.1 - c.1) + dy * span,
                ))
            })
            .collect();
        ends.push(model.run(field, moved, fixed)?);
    }
    let m = ends.len() as f64;
    let mean: Vec<(f64, f64)> = (0..start.len())
        .map(|i| {
            let s = ends
                .iter()
                .fold((0.0, 0.0), |s, e| (s.0 + e[i].0, s.1 + e[i].1));
            (s.0 / m, s.1 / m)
        })
        .collect();
    let spread = mean
        .iter()
        .enumerate()
        .map(|(i, p)| {
            let ss: f64 = ends
                .iter()
                .map(|e| (e[i].0 - p.0).powi(2) + (e[i].1 - p.1).powi(2))
                .sum();
            (ss / m).sqrt() / span.max(f64::EPSILON)
        })
        .collect();
    Some((mean, spread))
}

/// The canonical frame's size and eye positions, for the model file's header.
pub(crate) fn canonical_layout() -> ((usize, usize), [(f64, f64); 2]) {
    (CANVAS, EYES)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::detect::{detect_front_photo, DetectConfig};

    /// The bundled sample's front read with the regressor off, and the photo.
    fn sample_reading() -> (RgbImage, ViewDetection) {
        let photo = crate::sample::sample_dir().join("front.png");
        let img = crate::photo::load_photo(&photo).unwrap();
        let generic = crate::model::generic::bundled_generic().unwrap();
        let mut cfg = DetectConfig::default();
        cfg.front.regression = Regression::Off;
        let d = detect_front_photo(&img, &photo, &BTreeMap::new(), &generic, &cfg).unwrap();
        (img, d)
    }

    #[test]
    fn an_operators_point_stays_where_it_was_placed() {
        let (img, mut d) = sample_reading();
        let menton = LandmarkId::Midline(Midline::Menton);
        let p = d.position(menton).unwrap();
        let placed = PixelPoint::new(p.x + 7.0, p.y + 11.0);
        let manual = BTreeMap::from([(menton, placed)]);
        d.points.insert(
            menton,
            Finding::Seen {
                position: placed,
                confidence: 1.0,
            },
        );
        refine(&img, &mut d, &manual, Regressor::bundled().unwrap()).unwrap();
        assert_eq!(d.position(menton), Some(placed));
    }

    #[test]
    fn a_reading_without_an_eye_corner_is_left_alone() {
        let (img, mut d) = sample_reading();
        d.points.insert(POINTS[0], Finding::Hidden);
        let before = d.clone();
        refine(
            &img,
            &mut d,
            &BTreeMap::new(),
            Regressor::bundled().unwrap(),
        )
        .unwrap();
        assert_eq!(d, before);
    }

    #[test]
    fn refined_points_stay_near_a_clean_renders_detected_ones() {
        // On the bundled synthetic sample the local detectors are within about 2% of the
        // truth; the regressor, learnt mostly from real photos, must not move them far.
        let (img, d) = sample_reading();
        let mut r = d.clone();
        refine(
            &img,
            &mut r,
            &BTreeMap::new(),
            Regressor::bundled().unwrap(),
        )
        .unwrap();
        let iod = d
            .position(POINTS[0])
            .unwrap()
            .distance(d.position(POINTS[3]).unwrap());
        for id in POINTS {
            let moved = d.position(id).unwrap().distance(r.position(id).unwrap()) / iod;
            assert!(moved < 0.08, "{id} moved {moved:.3} iod");
        }
    }

    #[test]
    fn the_mean_of_identical_ends_has_no_spread() {
        // A model whose maps are zero leaves every start where it was: the ends differ by
        // the starts' own offsets, and a point fixed by the operator has none.
        let model = Regressor {
            mean: Regressor::bundled().unwrap().mean.clone(),
            stages: vec![vec![0.0; stage_len()]],
        };
        let field = Field::of(&Plane::filled(300, 300, 100.0), 1.0).unwrap();
        let start = model.start(&[
            (100.0, 120.0),
            (130.0, 121.0),
            (170.0, 121.0),
            (200.0, 120.0),
        ]);
        let start = start.unwrap();
        let mut fixed = vec![None; POINTS.len()];
        fixed[14] = Some((150.0, 260.0));
        let (mean, spread) = settle(&model, &field, &start, &fixed).unwrap();
        assert_eq!(mean[14], (150.0, 260.0));
        assert_eq!(spread[14], 0.0);
        assert!(spread[5] > 0.01, "{}", spread[5]);
    }
}
