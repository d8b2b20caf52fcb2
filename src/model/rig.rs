//! The face's rig beyond its muscles: what lets a mouth open and eyes close on every
//! customized face. The generic model carries it and the fitter keeps it (the topology, and
//! so every per-vertex weight, is shared), so it is data in `model.json` rather than code:
//! - the **lip seam**: the lips are two edges, not one sheet. Each vertex on the lip line
//!   between the cheilions (the corners stay shared) has a duplicate used by the lower
//!   lip's triangles; at rest the two coincide, and [`FaceModel::welded_triangles`] joins
//!   them again for normals and for drawing, so a closed mouth looks exactly as an unsplit
//!   mesh did;
//! - **jaw weights**: how much of the mandible's rotation each vertex follows (1 on the
//!   chin and the lower lip, fading into the cheeks, 0 on the upper lip and above);
//! - **lip weights**: how far each vertex follows the lips' parting beyond the jaw,
//!   positive upward on the upper lip, negative downward on the lower one;
//! - **lid weights** and the **lid margins**: how much of its margin's closing each lid
//!   vertex follows (positive on the upper lid, negative on the lower), and the margins
//!   themselves, from endocanthion to exocanthion, which the blink closes onto each other.
//!
//! How the weights are built is [`crate::model::generic`]'s business (`docs/method.md`,
//! "Speech rig"); how they move the face is [`crate::anim::posed`].

use crate::geometry::Side;
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};
use std::borrow::Cow;
use std::collections::BTreeMap;

/// One eye's lid margins, each a chain of vertex indices from the endocanthion to the
/// exocanthion (both canthi at both chains' ends).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct LidMargins {
    /// The upper lid's margin.
    pub upper: Vec<u32>,
    /// The lower lid's margin.
    pub lower: Vec<u32>,
}

/// The jaw, lips and lids of a face (see the module documentation).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Rig {
    /// The lip line's vertex pairs `[upper, lower]`, from the subject's right cheilion to
    /// the left one (increasing x on the generic face); the cheilions themselves are not
    /// split.
    pub lip_seam: Vec<[u32; 2]>,
    /// Per vertex, the fraction of the jaw's rotation it follows, 0..=1.
    pub jaw: Vec<f64>,
    /// Per vertex, the fraction of the lips' parting it follows, -1..=1: positive moves up
    /// (upper lip), negative down (lower lip).
    pub lips: Vec<f64>,
    /// Per vertex, the fraction of its margin's closing it follows, -1..=1: positive on
    /// the upper lid, negative on the lower.
    pub lids: Vec<f64>,
    /// Each eye's lid margins.
    pub lid_margins: BTreeMap<Side, LidMargins>,
}

/// Seam pairs closer than this are treated as one vertex (mm): far below any visible
/// parting, far above rounding.
pub const SEAM_WELD_MM: f64 = 1e-6;

impl Rig {
    /// The first inconsistency of the rig with a mesh at `positions`, if any: weight
    /// arrays neither empty nor one per vertex, weights out of range, indices out of range,
    /// seam pairs apart at rest. Empty weights are a face without that control (a test
    /// sheet, say), which then simply does not move for it.
    pub fn problem(&self, positions: &[Vector3<f64>]) -> Option<String> {
        let n = positions.len();
        for (name, w, lo) in [
            ("jaw", &self.jaw, 0.0),
            ("lips", &self.lips, -1.0),
            ("lids", &self.lids, -1.0),
        ] {
            if !w.is_empty() && w.len() != n {
                return Some(format!(
                    "rig.{name} has {} weights for {n} vertices",
                    w.len()
                ));
            }
            if let Some(i) = w.iter().position(|v| !(lo..=1.0).contains(v)) {
                return Some(format!(
                    "rig.{name} weight of vertex {i} is outside {lo}..=1"
                ));
            }
        }
        for (k, pair) in self.lip_seam.iter().enumerate() {
            let [u, l] = pair.map(|i| i as usize);
            if u >= n || l >= n {
                return Some(format!(
                    "rig.lip_seam pair {k} refers to a vertex beyond {n}"
                ));
            }
            if (positions[u] - positions[l]).norm() > SEAM_WELD_MM {
                return Some(format!(
                    "rig.lip_seam pair {k} (vertices {u} and {l}) is apart at rest"
                ));
            }
        }
        for (side, m) in &self.lid_margins {
            if m.upper.len() < 2 || m.lower.len() < 2 {
                return Some(format!(
                    "rig.lid_margins.{} has a margin of under 2 vertices",
                    side.name()
                ));
            }
            if m.upper.iter().chain(&m.lower).any(|&i| i as usize >= n) {
                return Some(format!(
                    "rig.lid_margins.{} refers to a vertex beyond {n}",
                    side.name()
                ));
            }
        }
        None
    }

    /// `triangles` with each lower seam vertex replaced by its upper twin wherever the two
    /// coincide in `positions` (borrowed unchanged when none does): the closed lips drawn
    /// and shaded as one sheet, so their normals do not crease along the lip line.
    pub fn welded<'t>(
        &self,
        triangles: &'t [[u32; 3]],
        positions: &[Vector3<f64>],
    ) -> Cow<'t, [[u32; 3]]> {
        let mut twin: BTreeMap<u32, u32> = BTreeMap::new();
        for &[u, l] in &self.lip_seam {
            let (Some(pu), Some(pl)) = (positions.get(u as usize), positions.get(l as usize))
            else {
                continue;
            };
            if (pu - pl).norm() <= SEAM_WELD_MM {
                twin.insert(l, u);
            }
        }
        if twin.is_empty() {
            return Cow::Borrowed(triangles);
        }
        Cow::Owned(
            triangles
                .iter()
                .map(|t| t.map(|i| twin.get(&i).copied().unwrap_or(i)))
                .collect(),
        )
    }
}
