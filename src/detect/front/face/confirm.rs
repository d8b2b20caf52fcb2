//! Confirming a face box by OpenCV's eye cascade: a box with eyes in its upper part is a
//! face, not a patch of backdrop or clothing; a face lit from one side has its shaded half
//! searched again with its own histogram.

use super::cascade::{cascade_boxes, equalised, find_cascade, reduced, to_mat8};
use super::{FaceBox, FaceConfig};
use crate::detect::plane::Plane;
use crate::error::Result;
use std::path::Path;

/// Eye boxes inside the upper part of `face` found by OpenCV's eye cascade (the variant
/// trained to work with and without glasses); empty when the cascade is not installed.
/// When the whole face gives boxes in one half only, the other half is searched again on
/// its own (see `eyes_between`): a face lit from one side keeps its shaded eye.
///
/// # Errors
/// [`crate::error::Error::OpenCv`] when OpenCV fails.
pub fn find_eyes(gray: &Plane, face: &FaceBox, cfg: &FaceConfig) -> Result<Vec<FaceBox>> {
    let Some(path) = find_cascade(cfg, &cfg.eye_cascade) else {
        return Ok(Vec::new());
    };
    let mut boxes = eyes_between(gray, face, cfg, &path, (face.x, face.x + face.w))?;
    if boxes.is_empty() {
        return Ok(boxes);
    }
    // A face lit from one side: one histogram for the whole face leaves the shaded eye too
    // dark for the cascade. A half of the face without an eye box is searched again with
    // its own histogram, only once the face has one eye, so no new face is confirmed by
    // it.
    let mid = face.x + face.w / 2.0;
    for image_left in [true, false] {
        let in_half = |b: &FaceBox| (b.x + b.w / 2.0 < mid) == image_left;
        if boxes.iter().any(in_half) {
            continue;
        }
        let span = if image_left {
            (face.x, mid + HALF_OVERLAP * face.w)
        } else {
            (mid - HALF_OVERLAP * face.w, face.x + face.w)
        };
        let found = eyes_between(gray, face, cfg, &path, span)?;
        boxes.extend(found.into_iter().filter(|b| in_half(b)));
    }
    Ok(boxes)
}

/// The eye cascade's boxes in the columns `span` (x0, x1) of the upper part of `face`,
/// that part's histogram equalised on its own.
///
/// # Errors
/// [`crate::error::Error::OpenCv`] when OpenCV fails.
pub(super) fn eyes_between(
    gray: &Plane,
    face: &FaceBox,
    cfg: &FaceConfig,
    path: &Path,
    span: (f64, f64),
) -> Result<Vec<FaceBox>> {
    // Only the upper part of the face, scaled so the face is `eye_face_width` wide: the
    // cascade's cost grows with the area and the number of scales searched.
    let (win, off) = gray.window(
        span.0,
        face.y + face.h * EYE_ROWS.0,
        span.1,
        face.y + face.h * EYE_ROWS.1,
    );
    let shrink = (face.w / cfg.eye_face_width).max(1.0);
    let mat = equalised(&reduced(&to_mat8(&win)?, shrink)?)?;
    let width = face.w / shrink;
    let sizes = (width * cfg.min_eye_fraction, width * MAX_EYE_FRACTION);
    cascade_boxes(path, &mat, cfg, cfg.eye_scale_factor, sizes, shrink, off)
}

/// How far past the face box's middle a half searched on its own reaches, box widths: an
/// eye box is ~0.25 wide, so an inner eye corner near the middle still fits.
pub(super) const HALF_OVERLAP: f64 = 0.1;

/// Largest eye box searched, as a fraction of the face box width: an eye cascade box is
/// ~0.25 of it; half the face is a brow-and-eye patch or a nose, never one eye.
pub(super) const MAX_EYE_FRACTION: f64 = 0.5;

/// The rows of the face box the eye cascade searches (fractions of its height from the
/// top): the eyes lie at ~40% of it, and an eye box is ~25% tall; from 15% to 60% holds
/// both with room for a tilted head, and leaves out the forehead, which costs as much.
pub(super) const EYE_ROWS: (f64, f64) = (0.15, 0.6);
