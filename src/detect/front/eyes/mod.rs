//! Eyes in the front photo: pupils as the two strongest dark blobs (a difference of
//! Gaussians at the iris's scale: dark iris and lashes inside, bright sclera and lid skin
//! around) in the upper half of the face box, chosen as a pair at similar heights whose
//! surroundings are mirror images of each other (a face is nearly symmetric; an iris and
//! the other eye's corner, or a socket shadow, are not); then the
//! canthi and lid margins as the ends of the eye opening (the non-skin region around the
//! iris) along and across the eye's axis, the canthi then refined by template matching
//! ([`crate::detect::template`]). Blob-plus-edges needs no training data, works on
//! any iris colour (the iris is darker than its surround in every natural photo) and on grey
//! photos.

mod corners;
mod glasses;
mod mirror;
mod pupils;

pub use corners::eye_corners_and_lids;
pub use pupils::pupils;

use super::face::FaceBox;
use crate::geometry::PixelPoint;

/// A candidate pupil.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Blob {
    at: PixelPoint,
    response: f64,
}

#[cfg(test)]
mod tests;
