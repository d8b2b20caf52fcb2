//! The face's own axes and size, from its landmarks: lateral (towards the subject's left,
//! zygion to zygion), up (menton to nasion, made square to lateral) and forward (out of the
//! face). The jaw, the lips and the lids move in this frame and in proportion to this size,
//! so a pose moves a tilted, small or large face the way it moves the generic one.

use crate::geometry::Side;
use crate::landmarks::scheme::{LandmarkId, Lateral, Midline};
use crate::model::generic::anatomy::{N_GN, ZY_ZY};
use crate::model::FaceModel;
use nalgebra::Vector3;

/// A face's axes and size.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FaceFrame {
    /// Unit vector from the right zygion to the left.
    pub lateral: Vector3<f64>,
    /// Unit vector from the menton towards the nasion, square to `lateral`.
    pub up: Vector3<f64>,
    /// `lateral x up`: out of the face.
    pub forward: Vector3<f64>,
    /// The midpoint of the two zygions.
    pub zygion_mid: Vector3<f64>,
    /// The bizygomatic width, mm.
    pub width: f64,
    /// The face height nasion to menton, mm.
    pub height: f64,
    /// The face's size relative to the generic face: the geometric mean of its width and
    /// height ratios (1 on the generic face).
    pub scale: f64,
}

impl FaceFrame {
    /// The frame of `model`'s neutral landmarks. Degenerate landmarks (coincident
    /// zygions, say) fall back to the model's axes, so a broken model still poses.
    pub fn of(model: &FaceModel) -> FaceFrame {
        let p = |id| model.landmark_position(id).0;
        let zl = p(LandmarkId::Lateral(Side::Left, Lateral::Zygion));
        let zr = p(LandmarkId::Lateral(Side::Right, Lateral::Zygion));
        let n = p(LandmarkId::Midline(Midline::Nasion));
        let me = p(LandmarkId::Midline(Midline::Menton));
        let lateral = (zl - zr)
            .try_normalize(f64::EPSILON)
            .unwrap_or(Vector3::x());
        let rise = n - me;
        let up = (rise - lateral * rise.dot(&lateral))
            .try_normalize(f64::EPSILON)
            .unwrap_or(Vector3::y());
        let forward = lateral.cross(&up);
        let (width, height) = ((zl - zr).norm(), rise.norm());
        FaceFrame {
            lateral,
            up,
            forward,
            zygion_mid: (zl + zr) / 2.0,
            width,
            height,
            scale: (width * height / (ZY_ZY * N_GN)).sqrt(),
        }
    }

    /// `d` in the frame's coordinates (lateral, up, forward).
    pub fn local(&self, d: &Vector3<f64>) -> Vector3<f64> {
        Vector3::new(d.dot(&self.lateral), d.dot(&self.up), d.dot(&self.forward))
    }

    /// The model-space vector of frame coordinates (lateral, up, forward).
    pub fn world(&self, l: &Vector3<f64>) -> Vector3<f64> {
        self.lateral * l.x + self.up * l.y + self.forward * l.z
    }
}
