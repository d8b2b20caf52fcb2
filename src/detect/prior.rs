//! The shape prior: where each landmark should be, given a few found ones. The prior is the
//! generic model's own landmarks projected orthographically (front: (x, -y); side: (-+z, -y)),
//! placed into the photo by a least-squares similarity transform through the points found so
//! far. Using the project's generic face (anthropometric proportions, `model::generic`)
//! rather than numbers fitted to any photo set keeps the prior independent of our renderer
//! and of the test data; each detector then searches only near its prior, which is what makes
//! simple local measurements (darkest row, skin edge) reliable.

use crate::geometry::{Facing, PixelPoint, View};
use crate::landmarks::scheme::LandmarkId;
use crate::model::FaceModel;
use std::collections::BTreeMap;

/// A 2D similarity transform `p -> s R p + t`, stored as (a, b) = s (cos, sin).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Similarity {
    a: f64,
    b: f64,
    tx: f64,
    ty: f64,
}

impl Similarity {
    /// Applies the transform.
    pub fn apply(&self, p: (f64, f64)) -> PixelPoint {
        PixelPoint::new(
            self.a * p.0 - self.b * p.1 + self.tx,
            self.b * p.0 + self.a * p.1 + self.ty,
        )
    }

    /// The scale (pixels per model unit).
    pub fn scale(&self) -> f64 {
        self.a.hypot(self.b)
    }

    /// The rotation in radians.
    pub fn angle(&self) -> f64 {
        self.b.atan2(self.a)
    }

    /// The least-squares similarity mapping `from` onto `to` (weighted); `None` with fewer
    /// than two distinct points. With `rotation` false only scale and shift are fitted.
    pub fn fit(pairs: &[((f64, f64), PixelPoint, f64)], rotation: Rotation) -> Option<Similarity> {
        let wsum: f64 = pairs.iter().map(|p| p.2).sum();
        if pairs.len() < 2 || wsum <= 0.0 {
            return None;
        }
        let (mut mx, mut my, mut nx, mut ny) = (0.0, 0.0, 0.0, 0.0);
        for (m, p, w) in pairs {
            mx += w * m.0 / wsum;
            my += w * m.1 / wsum;
            nx += w * p.x / wsum;
            ny += w * p.y / wsum;
        }
        let (mut sxx, mut sab, mut sba) = (0.0, 0.0, 0.0);
        for (m, p, w) in pairs {
            let (u, v) = (m.0 - mx, m.1 - my);
            let (x, y) = (p.x - nx, p.y - ny);
            sxx += w * (u * u + v * v);
            sab += w * (u * x + v * y);
            sba += w * (u * y - v * x);
        }
        if sxx <= f64::EPSILON {
            return None;
        }
        let (a, b) = match rotation {
            Rotation::Fitted => (sab / sxx, sba / sxx),
            Rotation::None => (sab / sxx, 0.0),
        };
        if a.hypot(b).partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater) {
            return None;
        }
        Some(Similarity {
            a,
            b,
            tx: nx - (a * mx - b * my),
            ty: ny - (b * mx + a * my),
        })
    }
}

/// Whether a fitted similarity may rotate.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Rotation {
    /// Scale, shift and rotation.
    Fitted,
    /// Scale and shift only (the side view, where head pitch is small and rotation would
    /// absorb genuine shape differences).
    None,
}

/// The generic model's landmarks as a view would see them, in model millimetres with image
/// axes (y down).
#[derive(Clone, Debug, PartialEq)]
pub struct ShapePrior {
    points: BTreeMap<LandmarkId, (f64, f64)>,
}

impl ShapePrior {
    /// The prior of `view` (the side as seen with `facing`).
    pub fn new(model: &FaceModel, view: View, facing: Facing) -> Self {
        let points = LandmarkId::all()
            .map(|id| {
                let p = model.landmark_position(id);
                let u = match (view, facing) {
                    (View::Front, _) => p.x(),
                    (View::Side, Facing::Left) => -p.z(),
                    (View::Side, Facing::Right) => p.z(),
                };
                (id, (u, -p.y()))
            })
            .collect();
        Self { points }
    }

    /// The prior position of `id` in model units.
    pub fn get(&self, id: LandmarkId) -> (f64, f64) {
        self.points.get(&id).copied().unwrap_or((0.0, 0.0))
    }

    /// The similarity through the given found points (weights are confidences).
    pub fn align(
        &self,
        found: &[(LandmarkId, PixelPoint, f64)],
        rotation: Rotation,
    ) -> Option<Similarity> {
        let pairs: Vec<_> = found
            .iter()
            .map(|(id, p, w)| (self.get(*id), *p, *w))
            .collect();
        Similarity::fit(&pairs, rotation)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_similarity_through_two_points_maps_them_exactly() {
        let pairs = [
            ((0.0, 0.0), PixelPoint::new(10.0, 20.0), 1.0),
            ((1.0, 0.0), PixelPoint::new(10.0, 22.0), 1.0),
        ];
        let s = Similarity::fit(&pairs, Rotation::Fitted).unwrap();
        let q = s.apply((1.0, 0.0));
        assert!((q.x - 10.0).abs() < 1e-9 && (q.y - 22.0).abs() < 1e-9);
        assert!((s.scale() - 2.0).abs() < 1e-9);
        assert!((s.angle() - std::f64::consts::FRAC_PI_2).abs() < 1e-9);
    }

    #[test]
    fn one_point_does_not_determine_a_similarity() {
        let pairs = [((0.0, 0.0), PixelPoint::new(1.0, 1.0), 1.0)];
        assert!(Similarity::fit(&pairs, Rotation::None).is_none());
    }
}
