//! A pose: everything that moves the face at one instant. Expressions move only the
//! muscles; speech also opens the jaw, parts the lips and closes the eyelids, so a pose
//! carries all four. Visemes, speech tracks and blinks produce poses; the deformer turns a
//! pose into vertex positions.
//!
//! Each control is in a unit that is the same on every face (degrees, fractions), so the
//! same pose gives the same movement, scaled to the face, on every customized model.

use crate::anim::expression::blend;
use crate::anim::muscle::Contractions;
use serde::{Deserialize, Serialize};

/// The widest jaw opening a pose may ask for, degrees about the temporomandibular axis;
/// a wide-open human jaw rotates about 25 to 30 degrees.
pub const JAW_MAX_DEGREES: f64 = 30.0;

/// The controls of the face at one instant.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Pose {
    /// Muscle contractions by muscle name, as in an expression.
    #[serde(default)]
    pub contractions: Contractions,
    /// Jaw opening, degrees of rotation about the axis through both temporomandibular
    /// joints, 0 (closed) to [`JAW_MAX_DEGREES`].
    #[serde(default)]
    pub jaw: f64,
    /// Parting of the lips beyond what the jaw gives (upper lip up, lower lip down), as a
    /// fraction 0 (lips together) to 1 (the model's full parting).
    #[serde(default)]
    pub lips: f64,
    /// Eyelid closure, 0 (open) to 1 (closed), both eyes.
    #[serde(default)]
    pub blink: f64,
}

impl Pose {
    /// The rest pose: muscles relaxed, jaw and lips closed, eyes open.
    pub fn neutral() -> Pose {
        Pose::default()
    }

    /// A pose of muscle contractions only (an expression).
    pub fn from_contractions(contractions: Contractions) -> Pose {
        Pose {
            contractions,
            ..Pose::default()
        }
    }

    /// `(1 - s) self + s other`, control by control (muscles over the union of both).
    pub fn blend(&self, other: &Pose, s: f64) -> Pose {
        let mix = |a: f64, b: f64| (1.0 - s) * a + s * b;
        Pose {
            contractions: blend(&self.contractions, &other.contractions, s),
            jaw: mix(self.jaw, other.jaw),
            lips: mix(self.lips, other.lips),
            blink: mix(self.blink, other.blink),
        }
    }

    /// The controls held to their ranges: jaw 0..=[`JAW_MAX_DEGREES`], lips and blink
    /// 0..=1. Blending and coarticulation can overshoot slightly; the deformer is only
    /// defined inside the ranges.
    pub fn clamped(mut self) -> Pose {
        self.jaw = self.jaw.clamp(0.0, JAW_MAX_DEGREES);
        self.lips = self.lips.clamp(0.0, 1.0);
        self.blink = self.blink.clamp(0.0, 1.0);
        self
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn open() -> Pose {
        Pose {
            contractions: [("left.zygomatic_major".to_string(), 1.0)]
                .into_iter()
                .collect(),
            jaw: 20.0,
            lips: 0.5,
            blink: 1.0,
        }
    }

    #[test]
    fn blending_halfway_halves_every_control() {
        let half = Pose::neutral().blend(&open(), 0.5);
        assert_eq!(half.jaw, 10.0);
        assert_eq!(half.lips, 0.25);
        assert_eq!(half.blink, 0.5);
        assert_eq!(half.contractions["left.zygomatic_major"], 0.5);
    }

    #[test]
    fn blending_at_the_ends_gives_either_pose() {
        assert_eq!(Pose::neutral().blend(&open(), 1.0), open());
        let start = Pose::neutral().blend(&open(), 0.0);
        assert_eq!(start.jaw, 0.0);
        assert_eq!(start.contractions["left.zygomatic_major"], 0.0);
    }

    #[test]
    fn clamping_holds_overshoot_to_the_ranges() {
        let p = Pose {
            jaw: 31.0,
            lips: -0.1,
            blink: 1.2,
            ..Pose::neutral()
        }
        .clamped();
        assert_eq!((p.jaw, p.lips, p.blink), (JAW_MAX_DEGREES, 0.0, 1.0));
    }

    #[test]
    fn a_pose_file_may_leave_out_any_control() {
        let p: Pose = serde_json::from_str(r#"{"jaw": 12}"#).unwrap();
        assert_eq!(p.jaw, 12.0);
        assert!(p.contractions.is_empty());
        assert_eq!(p.blink, 0.0);
    }
}
