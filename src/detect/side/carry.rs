//! An operator's correction of a lateral point carried to its neighbours. The side view's
//! lateral points come from the generic face fitted through the midline, so where the
//! generic face's proportions miss this face, they miss it together: an eye corner dragged
//! down by 15 px means the pupil and lids beside it are 15 px too high as well. Each manual
//! lateral point's residual against the fitted generic face is carried to the other lateral
//! points with a Gaussian weight of their distance on the generic face
//! ([`ProfileConfig::carry_mm`]).

use super::config::ProfileConfig;
use crate::detect::prior::{ShapePrior, Similarity};
use crate::geometry::PixelPoint;
use crate::landmarks::scheme::LandmarkId;
use std::collections::BTreeMap;

/// The manual lateral points' residuals (pixels) at their places on the generic face (model
/// units), and how far they carry.
pub(super) struct Carry {
    residuals: Vec<((f64, f64), (f64, f64))>,
    sigma: f64,
}

impl Carry {
    /// The residuals of the `manual` lateral points against `sim` applied to `prior`.
    pub(super) fn of(
        prior: &ShapePrior,
        sim: &Similarity,
        manual: &BTreeMap<LandmarkId, PixelPoint>,
        cfg: &ProfileConfig,
    ) -> Self {
        let residuals = manual
            .iter()
            .filter(|(id, _)| matches!(id, LandmarkId::Lateral(..)))
            .map(|(id, p)| {
                let model = prior.get(*id);
                let fitted = sim.apply(model);
                (model, (p.x - fitted.x, p.y - fitted.y))
            })
            .collect();
        Self {
            residuals,
            sigma: cfg.carry_mm,
        }
    }

    /// The shift (pixels) carried to the point at `model` on the generic face: the
    /// residuals weighed by exp(-d^2 / 2 sigma^2), divided by the weights' sum when that
    /// exceeds one (two manual points side by side are averaged, not added).
    pub(super) fn at(&self, model: (f64, f64)) -> (f64, f64) {
        if self.sigma <= 0.0 {
            return (0.0, 0.0);
        }
        let (mut sx, mut sy, mut sw) = (0.0, 0.0, 0.0);
        for ((mx, my), (rx, ry)) in &self.residuals {
            let d2 = (mx - model.0).powi(2) + (my - model.1).powi(2);
            let w = (-0.5 * d2 / (self.sigma * self.sigma)).exp();
            sx += w * rx;
            sy += w * ry;
            sw += w;
        }
        let n = sw.max(1.0);
        (sx / n, sy / n)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::Side;
    use crate::geometry::{Facing, View};
    use crate::landmarks::scheme::Lateral;

    fn setup() -> (ShapePrior, Similarity) {
        let generic = crate::model::generic::bundled_generic().unwrap();
        let prior = ShapePrior::new(&generic, View::Side, Facing::Left);
        let id = |l| LandmarkId::Lateral(Side::Left, l);
        let anchors: Vec<_> = [Lateral::Exocanthion, Lateral::Alare, Lateral::Cheilion]
            .iter()
            .map(|l| {
                let (x, y) = prior.get(id(*l));
                (
                    id(*l),
                    PixelPoint::new(2.0 * x + 400.0, 2.0 * y + 300.0),
                    1.0,
                )
            })
            .collect();
        let sim = prior
            .align(&anchors, crate::detect::prior::Rotation::Fitted)
            .unwrap();
        (prior, sim)
    }

    #[test]
    fn a_dragged_eye_corner_carries_the_pupil_nearly_all_the_way_and_the_mouth_corner_little() {
        let (prior, sim) = setup();
        let exo = LandmarkId::Lateral(Side::Left, Lateral::Exocanthion);
        let at = sim.apply(prior.get(exo));
        let manual = BTreeMap::from([(exo, PixelPoint::new(at.x, at.y + 20.0))]);
        let carry = Carry::of(&prior, &sim, &manual, &ProfileConfig::default());
        let pupil = carry.at(prior.get(LandmarkId::Lateral(Side::Left, Lateral::Pupil)));
        let mouth = carry.at(prior.get(LandmarkId::Lateral(Side::Left, Lateral::Cheilion)));
        assert!(pupil.1 > 18.0 && pupil.0.abs() < 1e-6, "{pupil:?}");
        assert!(mouth.1 < 2.0, "{mouth:?}");
    }

    #[test]
    fn without_manual_lateral_points_nothing_moves() {
        let (prior, sim) = setup();
        let nose = LandmarkId::Midline(crate::landmarks::scheme::Midline::Pronasale);
        let manual = BTreeMap::from([(nose, PixelPoint::new(10.0, 10.0))]);
        let carry = Carry::of(&prior, &sim, &manual, &ProfileConfig::default());
        assert_eq!(carry.at((0.0, 0.0)), (0.0, 0.0));
    }
}
