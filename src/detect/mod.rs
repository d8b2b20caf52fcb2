//! Automatic landmarks (`facefit detect`): proposes the 35 front points and the side
//! photo's visible points with a confidence each, for the operator to correct.
//!
//! Classical detectors, as the paper's semi-automatic design asks, chosen for real photos:
//! OpenCV's frontal-face cascades find the face ([`front::face`]), a skin model learnt from
//! that face segments it, and each feature is then measured locally ([`front::eyes`],
//! [`front::brows`], [`front::nose`], [`front::mouth`], [`front::outline`]) around where the generic face's proportions put it
//! ([`prior`]); the side photo's silhouette against its background gives the profile curve,
//! whose ordered bumps and hollows are the midline points ([`side`]); the two views are
//! then cross-checked ([`agree`]). Every photo is processed on a copy whose long side is at
//! most [`DetectConfig::working_long_side`] pixels and reported in full-size pixels, so a
//! 300 px and a 6000 px photo cost about the same and behave the same.
//!
//! Operator points (`manual` in an existing landmark file) are never changed and are used
//! as constraints: they anchor the prior, and a detector whose point the operator placed
//! uses that position for the points that depend on it (eyelids between moved canthi, mouth
//! corners along a moved stomion's line).
//!
//! Layout: [`front`] holds the front photo's detectors, the side photo's sit beside it, and
//! the parts both use stay here: the findings ([`finding`]), one run over both views
//! ([`pipeline`]), the shape prior, image planes, ray scans, templates, the cross-check and
//! the overlay drawing.

pub mod agree;
pub mod finding;
pub mod front;
pub mod overlay;
pub mod pipeline;
pub mod plane;
pub mod prior;
pub mod scan;
pub mod side;
pub mod template;

pub use finding::{Finding, ViewDetection};
pub use front::photo::{detect_front_photo, detect_front_upright};
pub(crate) use pipeline::require_a_photo;
pub use pipeline::{
    detect_files, detect_images, detect_images_with, existing_landmarks, relative_to,
    DetectOutcome, Photos,
};

use crate::error::Result;
use crate::geometry::PixelPoint;
use crate::landmarks::scheme::LandmarkId;
use crate::model::FaceModel;
use image::RgbImage;
use std::collections::BTreeMap;
use std::path::Path;

/// Every tunable of detection.
#[derive(Clone, Debug, PartialEq)]
pub struct DetectConfig {
    /// Long side of the working copy, pixels: 800 px keeps a face's eye at ~40 px across
    /// in a portrait (enough for lids and corners) while one view costs milliseconds.
    pub working_long_side: u32,
    /// Long side of the copy the face cascade searches, pixels: the cascade's cost grows
    /// with the area, and at 480 px a face filling a tenth of the frame is still 48 px,
    /// twice the cascade's window.
    pub cascade_long_side: u32,
    /// Long side of the copy the face search is repeated on when no face found on the
    /// [`DetectConfig::cascade_long_side`] copy was confirmed by the eye cascade; the
    /// working copy's size by default. At 480 px the eyes of a face in hard side light can
    /// be too few pixels for the eye cascade, and the unconfirmed box taken then may be a
    /// pattern in the backdrop. Only such photos pay for the second search. 0 turns it off.
    pub confirm_long_side: u32,
    /// Width the face box is scaled to for measuring the features, pixels: ~4 px per
    /// millimetre of face, so an eye is ~100 px wide.
    pub face_width: f64,
    /// Margin of the crop around the face box, in box sizes: the cascade's box is tighter
    /// than the face's outline and chin.
    pub crop_margin: f64,
    /// Front detectors.
    pub front: front::FrontConfig,
    /// Side detectors.
    pub side: side::ProfileConfig,
    /// Cross-view check.
    pub agree: agree::AgreeConfig,
    /// When a rolled or weak front reading is tried again on turned copies.
    pub roll: front::roll::RollConfig,
}

impl Default for DetectConfig {
    fn default() -> Self {
        Self {
            working_long_side: 800,
            cascade_long_side: 480,
            confirm_long_side: 800,
            face_width: 400.0,
            crop_margin: 0.5,
            front: front::FrontConfig::default(),
            side: side::ProfileConfig::default(),
            agree: agree::AgreeConfig::default(),
            roll: front::roll::RollConfig::default(),
        }
    }
}
/// A photo reduced to the working size, and the factor back to full-size pixels.
pub fn working_copy(img: &RgbImage, long_side: u32) -> (RgbImage, f64) {
    let (w, h) = img.dimensions();
    let long = w.max(h);
    if long <= long_side || long_side == 0 {
        return (img.clone(), 1.0);
    }
    let factor = f64::from(long) / f64::from(long_side);
    let nw = ((f64::from(w) / factor).round() as u32).max(1);
    let nh = ((f64::from(h) / factor).round() as u32).max(1);
    let small = plane::shrink(img, nw, nh);
    // The exact per-axis factors differ from `factor` by the rounding; use the mean so a
    // point maps back within a fraction of a full-size pixel.
    let back = 0.5 * (f64::from(w) / f64::from(nw) + f64::from(h) / f64::from(nh));
    (small, back)
}

fn to_working(
    manual: &BTreeMap<LandmarkId, PixelPoint>,
    factor: f64,
) -> BTreeMap<LandmarkId, PixelPoint> {
    manual
        .iter()
        .map(|(id, p)| (*id, PixelPoint::new(p.x / factor, p.y / factor)))
        .collect()
}
/// Detects the side points of a full-size photo; positions in its pixels. `facing` is the
/// one an operator fixed, `None` to let the detector choose.
///
/// # Errors
/// [`crate::error::Error::NoFace`] naming `photo` when no head silhouette is found (the
/// `facing` way round, when fixed).
pub fn detect_side_photo(
    img: &RgbImage,
    photo: &Path,
    manual: &BTreeMap<LandmarkId, PixelPoint>,
    facing: Option<crate::geometry::Facing>,
    generic: &FaceModel,
    cfg: &DetectConfig,
) -> Result<ViewDetection> {
    let (small, factor) = working_copy(img, cfg.working_long_side);
    let d = side::detect_side(
        &small,
        photo,
        &to_working(manual, factor),
        facing,
        generic,
        &cfg.side,
    )?;
    Ok(d.scaled(factor))
}
#[cfg(test)]
mod tests;
