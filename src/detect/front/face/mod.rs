//! Finding the face in a front photo: OpenCV's frontal-face cascades (Viola-Jones Haar and
//! LBP, trained on real photographs and shipped with OpenCV), then a skin model adapted to
//! that face's own colours. Cascades are the classical, dependable way to get a face box on
//! real photos of any skin tone and lighting; the skin model is learnt per photo from the
//! centre of the box (cheeks and nose) rather than fixed colour ranges, so it follows the
//! person, the light and the camera, and it degrades to a luminance model on grey photos.

pub(crate) mod cascade;
pub mod config;
mod confirm;
mod recentre;
mod search;
mod skin;

pub use config::FaceConfig;
pub use confirm::find_eyes;
pub use recentre::recentre;
pub use search::find_faces;
pub use skin::SkinModel;

/// A face box in working-image pixels (continuous coordinates).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FaceBox {
    /// Left edge.
    pub x: f64,
    /// Top edge.
    pub y: f64,
    /// Width.
    pub w: f64,
    /// Height.
    pub h: f64,
}

impl FaceBox {
    /// The point at fractions (fx, fy) of the box.
    pub fn at(&self, fx: f64, fy: f64) -> (f64, f64) {
        (self.x + fx * self.w, self.y + fy * self.h)
    }

    pub(super) fn area(&self) -> f64 {
        self.w * self.h
    }

    pub(super) fn overlaps(&self, o: &FaceBox) -> bool {
        self.x < o.x + o.w && o.x < self.x + self.w && self.y < o.y + o.h && o.y < self.y + self.h
    }
}

/// The faces a photo shows, largest first.
#[derive(Clone, Debug)]
pub struct Faces {
    /// Distinct (non-overlapping) faces, largest first.
    pub boxes: Vec<FaceBox>,
    /// Per box, the eye cascade's boxes that confirmed it (same pixels as the boxes);
    /// empty for a box no eye confirmed.
    pub eyes: Vec<Vec<FaceBox>>,
    /// The cascade that found them.
    pub cascade: String,
    /// How many cascade searches of the photo were run to find them (each cascade at each
    /// size setting is one), for diagnostics: 1 for a face the first cascade confirmed.
    pub searches: usize,
}

#[cfg(test)]
mod tests;
