//! What a detector reports per point and per view: a position with a confidence, or
//! hidden, and the view's warnings. Every detector, the cross-check and the landmark-file
//! merge speak this one type, so a view's reading can be moved between image pixels as one.

use crate::geometry::{Facing, PixelPoint};
use crate::landmarks::scheme::LandmarkId;
use std::collections::{BTreeMap, BTreeSet};

/// One point's outcome in one view.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Finding {
    /// Found at a position with a confidence in [0, 1].
    Seen {
        /// Where (pixels of the image the detection ran on).
        position: PixelPoint,
        /// Confidence in [0, 1].
        confidence: f64,
    },
    /// The point cannot be seen in this view.
    Hidden,
}

/// One view's detections.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ViewDetection {
    /// Every point the view proposes.
    pub points: BTreeMap<LandmarkId, Finding>,
    /// Where the nose points (side view only).
    pub facing: Option<Facing>,
    /// How sure the facing is (side view only): the chosen facing's share of its and the
    /// other facing's best scores, 1/2 a coin toss, 1 no rival.
    pub facing_confidence: Option<f64>,
    /// Things the operator should know (several faces, a weak silhouette, ...).
    pub warnings: Vec<String>,
    /// Points measured by a cue the joint placement does not know (a mouth open over the
    /// teeth): they stay where found and constrain the others, as an operator's would.
    pub anchored: BTreeSet<LandmarkId>,
}

impl ViewDetection {
    /// The seen points with confidences.
    pub fn seen(&self) -> impl Iterator<Item = (LandmarkId, PixelPoint, f64)> + '_ {
        self.points.iter().filter_map(|(id, f)| match f {
            Finding::Seen {
                position,
                confidence,
            } => Some((*id, *position, *confidence)),
            Finding::Hidden => None,
        })
    }

    /// Where `id` was seen; `None` when hidden or not proposed.
    pub fn position(&self, id: LandmarkId) -> Option<PixelPoint> {
        match self.points.get(&id) {
            Some(Finding::Seen { position, .. }) => Some(*position),
            _ => None,
        }
    }

    /// The same reading with every seen point moved by `to` (into another image's pixels).
    pub fn moved(mut self, to: impl Fn(PixelPoint) -> PixelPoint) -> Self {
        for f in self.points.values_mut() {
            if let Finding::Seen { position, .. } = f {
                *position = to(*position);
            }
        }
        self
    }

    pub(super) fn scaled(self, factor: f64) -> Self {
        self.moved(|p| PixelPoint::new(p.x * factor, p.y * factor))
    }
}
