//! The side view's pupil: by default where the generic face fitted through the midline
//! points puts it, or (with [`SidePupil::DarkBlob`]) the darkest difference-of-Gaussians
//! blob near that prior, inside the head and clear of its outline. In profile the iris is
//! a sliver behind the cornea, so the prior is the safer default.

use super::config::{ProfileConfig, SidePupil};
use super::hypothesis::Hypothesis;
use crate::detect::plane::Plane;
use crate::error::Result;
use crate::geometry::{Facing, PixelPoint, Side};
use crate::landmarks::scheme::{LandmarkId, Lateral, Midline};
use image::RgbImage;
use std::collections::BTreeMap;

/// Surround-to-centre ratio of the pupil's difference of Gaussians (the classical 3:1).
const SURROUND_RATIO: f64 = 3.0;
/// Grid steps across the pupil's search square, each way.
const BLOB_STEPS: usize = 24;

/// The placed pupil: its landmark, position and confidence, and its prior position (the
/// lids and canthi move with the pupil's offset from it).
pub(super) struct Pupil {
    pub(super) id: LandmarkId,
    pub(super) at: PixelPoint,
    pub(super) confidence: f64,
    pub(super) prior: PixelPoint,
}

/// The near side's pupil for the reading `best`, whose raw outwardness curve is `raw`: a
/// manual point, else as [`ProfileConfig::pupil`] says.
///
/// # Errors
/// [`Plane::blurred`]'s.
pub(super) fn place_pupil(
    img: &RgbImage,
    best: &Hypothesis,
    raw: &[Option<f64>],
    near: Side,
    manual: &BTreeMap<LandmarkId, PixelPoint>,
    cfg: &ProfileConfig,
) -> Result<Pupil> {
    let h = img.height() as f64;
    let nose_len = best
        .found
        .get(&LandmarkId::Midline(Midline::Nasion))
        .map_or(cfg.nose_up * h, |(n, _)| best.prn_y as f64 - n)
        .max(1.0);
    let id = LandmarkId::Lateral(near, Lateral::Pupil);
    let prior = best.sim.apply(best.prior.get(id));
    let blob = darkest_blob(img, raw, best.facing, prior, nose_len, cfg)?;
    let (at, confidence) = match manual.get(&id) {
        Some(p) => (*p, 1.0),
        None => match (cfg.pupil, blob) {
            (SidePupil::DarkBlob, Some((r, p))) if r > 0.0 => (p, r / (r + cfg.blob_half)),
            _ => (prior, cfg.prior_confidence),
        },
    };
    Ok(Pupil {
        id,
        at,
        confidence,
        prior,
    })
}

/// The strongest dark blob (response, position) on a grid within
/// [`ProfileConfig::eye_reach`] of `prior`, only inside the head and clear of its outline
/// (where the background's contrast makes a stronger "blob" than any eye), the response
/// pulled towards the prior; `None` when no grid point is inside.
///
/// # Errors
/// [`Plane::blurred`]'s.
fn darkest_blob(
    img: &RgbImage,
    raw: &[Option<f64>],
    facing: Facing,
    prior: PixelPoint,
    nose_len: f64,
    cfg: &ProfileConfig,
) -> Result<Option<(f64, PixelPoint)>> {
    let gray = Plane::luma(img);
    let s = (cfg.iris_sigma * nose_len).max(0.7);
    let reach = cfg.eye_reach * nose_len;
    let resp = gray.dark_blobs(
        s,
        SURROUND_RATIO,
        (
            prior.x - reach,
            prior.y - reach,
            prior.x + reach,
            prior.y + reach,
        ),
    )?;
    let mut best: Option<(f64, PixelPoint)> = None;
    let steps = BLOB_STEPS;
    for i in 0..=steps {
        for j in 0..=steps {
            let p = PixelPoint::new(
                prior.x + reach * (2.0 * i as f64 / steps as f64 - 1.0),
                prior.y + reach * (2.0 * j as f64 / steps as f64 - 1.0),
            );
            let row = (p.y.max(0.0) as usize).min(raw.len() - 1);
            let inside = match (raw[row], facing) {
                (Some(o), Facing::Left) => p.x > -o + 3.0 * s,
                (Some(o), Facing::Right) => p.x < o - 3.0 * s,
                (None, _) => false,
            };
            if !inside {
                continue;
            }
            let d = p.distance(prior) / reach;
            let r = f64::from(resp.sample(p.x, p.y)) * (-0.5 * d * d).exp();
            if best.is_none_or(|(b, _)| r > b) {
                best = Some((r, p));
            }
        }
    }
    Ok(best)
}
