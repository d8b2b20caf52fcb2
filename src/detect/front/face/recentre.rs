//! The retry for a face box no eye confirmed: nearby shifted and enlarged boxes are
//! searched for a pair of eyes, since a cascade's box on a blurred or side-lit face can sit
//! beside the face while the face itself is right there.

use super::confirm::find_eyes;
use super::{FaceBox, FaceConfig};
use crate::detect::plane::Plane;
use crate::error::Result;

/// Shifts tried around a face no eye confirmed, in box sizes, each way: a cascade's box on
/// a blurred or side-lit face can sit well off the face; a false face further away (a box
/// on the neck) is beyond these shifts.
pub(super) const RECENTRE_SHIFTS: [f64; 3] = [-0.25, 0.0, 0.25];
/// Sizes tried there, in box sizes: such a box is often smaller than the face too.
pub(super) const RECENTRE_SIZES: [f64; 2] = [1.0, 1.4];
/// Where a face box's eyes lie, as box fractions (x, y) of their midpoint: centred, at
/// ~40% of the height (see [`super::confirm::EYE_ROWS`]).
pub(super) const EYE_MIDPOINT: (f64, f64) = (0.5, 0.4);

/// A box near `face` in which the eye cascade finds an eye in each half, with those eye
/// boxes: `face` shifted by up to a quarter of its size or enlarged, the one whose eyes'
/// midpoint lies nearest where a face box has it. For a face that no eye confirmed;
/// `None` when no nearby box has two eyes either.
///
/// # Errors
/// [`crate::error::Error::OpenCv`] when OpenCV fails.
pub fn recentre(
    gray: &Plane,
    face: &FaceBox,
    cfg: &FaceConfig,
) -> Result<Option<(FaceBox, Vec<FaceBox>)>> {
    let (cx, cy) = face.at(0.5, 0.5);
    let (iw, ih) = (gray.width as f64, gray.height as f64);
    let mut best: Option<(f64, FaceBox, Vec<FaceBox>)> = None;
    for size in RECENTRE_SIZES {
        for dy in RECENTRE_SHIFTS {
            for dx in RECENTRE_SHIFTS {
                let (w, h) = (face.w * size, face.h * size);
                let b = FaceBox {
                    x: cx + dx * face.w - w / 2.0,
                    y: cy + dy * face.h - h / 2.0,
                    w,
                    h,
                };
                if b.x < 0.0 || b.y < 0.0 || b.x + b.w > iw || b.y + b.h > ih {
                    continue;
                }
                let eyes = find_eyes(gray, &b, cfg)?;
                let mid = b.x + b.w / 2.0;
                let centre = |e: &FaceBox| e.at(0.5, 0.5);
                let left = eyes.iter().find(|e| centre(e).0 < mid);
                let right = eyes.iter().find(|e| centre(e).0 >= mid);
                let (Some(l), Some(r)) = (left, right) else {
                    continue;
                };
                let (lx, ly) = centre(l);
                let (rx, ry) = centre(r);
                let (ex, ey) = b.at(EYE_MIDPOINT.0, EYE_MIDPOINT.1);
                let cost = ((lx + rx) / 2.0 - ex).abs() / b.w + ((ly + ry) / 2.0 - ey).abs() / b.h;
                if best.as_ref().is_none_or(|(c, _, _)| cost < *c) {
                    best = Some((cost, b, eyes));
                }
            }
        }
    }
    Ok(best.map(|(_, b, e)| (b, e)))
}
