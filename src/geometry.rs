//! Coordinate newtypes, so that pixel, image and model space cannot be mixed.
//!
//! Conventions, stated once and used everywhere:
//! - **Model space** ([`ModelPoint`]): right-handed, millimetres, +y up, +z out of the face
//!   towards the front camera, +x towards the *subject's* left. The generic model is symmetric
//!   about x = 0.
//! - **Pixel space** ([`PixelPoint`]): continuous pixel coordinates of one photo, origin at
//!   the top-left corner of the image, x right, y down. Pixel (col, row) covers the square
//!   `[col, col + 1) x [row, row + 1)`, so its centre is at `(col + 0.5, row + 0.5)`.
//!   (OpenCV reports integer pixel centres; code that takes a position from OpenCV adds 0.5.)
//! - The front photo looks along -z: image x grows with model x (the subject's left eye is on
//!   the image's right). The side photo looks along -x from the subject's left, so the nose
//!   points to the image's left ([`Facing::Left`]); a right-profile photo is the mirror case.

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

/// Which of the two photos.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum View {
    /// The portrait, looking along -z.
    Front,
    /// The profile, looking along -x (or +x when the photo is mirrored).
    Side,
}

impl View {
    /// Both views, front first.
    pub const ALL: [View; 2] = [View::Front, View::Side];

    /// The lower-case name used in files ("front", "side").
    pub fn name(self) -> &'static str {
        match self {
            View::Front => "front",
            View::Side => "side",
        }
    }
}

impl std::fmt::Display for View {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// Where the nose points in a side photo.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum Facing {
    /// Nose towards the image's left: the camera is on the subject's left (the paper's case).
    #[default]
    Left,
    /// Nose towards the image's right: the mirror case.
    Right,
}

/// The subject's side of a lateral landmark, muscle or eye.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Side {
    /// The subject's left: +x in model space.
    Left,
    /// The subject's right: -x in model space.
    Right,
}

impl Side {
    /// Both sides, left first.
    pub const ALL: [Side; 2] = [Side::Left, Side::Right];

    /// The prefix used in ids ("left", "right").
    pub fn name(self) -> &'static str {
        match self {
            Side::Left => "left",
            Side::Right => "right",
        }
    }

    /// The other side.
    pub fn opposite(self) -> Side {
        match self {
            Side::Left => Side::Right,
            Side::Right => Side::Left,
        }
    }

    /// +1 for the left (+x), -1 for the right.
    pub fn x_sign(self) -> f64 {
        match self {
            Side::Left => 1.0,
            Side::Right => -1.0,
        }
    }
}

/// A position in one photo, in pixels (see the module docs for the convention).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, Default)]
pub struct PixelPoint {
    /// Column coordinate, growing to the right.
    pub x: f64,
    /// Row coordinate, growing downwards.
    pub y: f64,
}

impl PixelPoint {
    /// A pixel point from its coordinates.
    pub fn new(x: f64, y: f64) -> Self {
        Self { x, y }
    }

    /// Euclidean distance in pixels.
    pub fn distance(self, other: PixelPoint) -> f64 {
        (self.x - other.x).hypot(self.y - other.y)
    }

    /// True when both coordinates are finite numbers.
    pub fn is_finite(self) -> bool {
        self.x.is_finite() && self.y.is_finite()
    }
}

/// A position in model space, in millimetres (see the module docs for the axes).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, Default)]
#[serde(transparent)]
pub struct ModelPoint(pub Vector3<f64>);

impl ModelPoint {
    /// A model point from its coordinates in millimetres.
    pub fn new(x: f64, y: f64, z: f64) -> Self {
        Self(Vector3::new(x, y, z))
    }

    /// x, towards the subject's left.
    pub fn x(self) -> f64 {
        self.0.x
    }

    /// y, up.
    pub fn y(self) -> f64 {
        self.0.y
    }

    /// z, towards the front camera.
    pub fn z(self) -> f64 {
        self.0.z
    }

    /// The point mirrored across the symmetry plane x = 0.
    pub fn mirrored(self) -> Self {
        Self::new(-self.0.x, self.0.y, self.0.z)
    }

    /// Euclidean distance in millimetres.
    pub fn distance(self, other: ModelPoint) -> f64 {
        (self.0 - other.0).norm()
    }
}

impl From<Vector3<f64>> for ModelPoint {
    fn from(v: Vector3<f64>) -> Self {
        Self(v)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mirroring_twice_gives_the_same_point() {
        let p = ModelPoint::new(12.5, -3.0, 40.0);
        assert_eq!(p.mirrored().mirrored(), p);
        assert_eq!(p.mirrored().x(), -12.5);
    }

    #[test]
    fn views_and_sides_serialise_in_lower_case() {
        assert_eq!(serde_json::to_string(&View::Front).unwrap(), "\"front\"");
        assert_eq!(serde_json::to_string(&Facing::Right).unwrap(), "\"right\"");
        assert_eq!(Side::Left.opposite(), Side::Right);
    }
}
