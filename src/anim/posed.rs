//! A [`Pose`] made into a face: the muscles (as an expression), then the lips' parting and
//! the jaw ([`crate::anim::mouth`]), then the lids ([`crate::anim::eyelids`]), and the
//! mouth's inside ([`crate::anim::interior`]) for that jaw and those lips.
//!
//! The order matters and is the anatomy's: the muscles act on the skin at rest; the lips
//! part before the jaw turns, so the lower lip's parting turns with the jaw; the lids
//! close last, over whatever the brow muscles made of them. Each stage leaves the positions
//! untouched when its control is 0, so [`Pose::neutral`] gives exactly the muscle-only face.

use crate::anim::eyelids::close_lids;
use crate::anim::frame::FaceFrame;
use crate::anim::interior::{mouth_interior, MouthInterior};
use crate::anim::mouth::{open_jaw, part_lips, Jaw};
use crate::anim::muscle::deform;
use crate::anim::pose::Pose;
use crate::model::FaceModel;
use nalgebra::Vector3;

/// A face at one pose: the facemask and the mouth's inside.
#[derive(Clone, Debug, PartialEq)]
pub struct PosedFace {
    /// The facemask's positions, one per model vertex (lids included).
    pub positions: Vec<Vector3<f64>>,
    /// The mouth's inside at this pose.
    pub interior: MouthInterior,
}

/// `model` at `pose` (held to its ranges first, see [`Pose::clamped`]).
pub fn deform_pose(model: &FaceModel, pose: &Pose) -> PosedFace {
    let pose = pose.clone().clamped();
    let frame = FaceFrame::of(model);
    let jaw = Jaw::of(&frame);
    let mut positions = deform(model, &pose.contractions);
    part_lips(model, &frame, pose.lips, &mut positions);
    open_jaw(model, &jaw, pose.jaw, &mut positions);
    close_lids(model, &frame, pose.blink, &mut positions);
    let interior = mouth_interior(model, &frame, &jaw, pose.jaw, &positions);
    PosedFace {
        positions,
        interior,
    }
}

#[cfg(test)]
#[path = "posed_tests.rs"]
mod tests;
