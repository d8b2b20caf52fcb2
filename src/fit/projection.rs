//! Projection recovery (paper eq. 4, `docs/method.md` step 2).
//!
//! Each photo is an orthographic projection with one scale and two offsets:
//! front `u = c1 x + tx1`, `v = -c1 y + ty1`; side (facing left) `u = -c2 z + tz2`,
//! `v = -c2 y + ty2`, and `u = +c2 z + tz2` when the photo faces right. The minus signs
//! carry image y pointing down and the side camera's facing. With reference points whose 3D
//! positions are assumed known (those of the scaled generic model, as in the paper), each
//! view's three unknowns are linear, so we solve them by linear least squares: two points
//! determine them, more average out the operator's clicking error.

use crate::error::{Error, Result};
use crate::geometry::{Facing, ModelPoint, PixelPoint, View};
use nalgebra::{Matrix3, Vector3};
use serde::{Deserialize, Serialize};

/// One photo's orthographic projection.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ViewProjection {
    /// Which photo.
    pub view: View,
    /// Pixels per millimetre (c1 or c2), always positive.
    pub scale: f64,
    /// Horizontal offset in pixels (tx1 or tz2).
    pub tu: f64,
    /// Vertical offset in pixels (ty1 or ty2).
    pub tv: f64,
    /// Where the nose points (side view only; `Left` for the front view).
    pub facing: Facing,
}

impl ViewProjection {
    /// The sign with which the horizontal model coordinate enters `u`.
    fn u_sign(&self) -> f64 {
        match (self.view, self.facing) {
            (View::Front, _) | (View::Side, Facing::Right) => 1.0,
            (View::Side, Facing::Left) => -1.0,
        }
    }

    /// The model coordinate this view sees horizontally: x for the front, z for the side.
    pub fn horizontal(&self, p: &Vector3<f64>) -> f64 {
        match self.view {
            View::Front => p.x,
            View::Side => p.z,
        }
    }

    /// Projects a model point into this photo (paper eq. 4 / eq. 10).
    pub fn project(&self, p: &Vector3<f64>) -> PixelPoint {
        PixelPoint::new(
            self.u_sign() * self.scale * self.horizontal(p) + self.tu,
            -self.scale * p.y + self.tv,
        )
    }

    /// The model coordinates a pixel determines: (x or z, y) (paper eq. 5, one view).
    pub fn unproject(&self, px: PixelPoint) -> (f64, f64) {
        (
            (px.x - self.tu) / (self.u_sign() * self.scale),
            -(px.y - self.tv) / self.scale,
        )
    }

    /// Recovers a view's projection from reference points with known model positions, by
    /// linear least squares over all of them.
    ///
    /// # Errors
    /// [`Error::Fit`] with fewer than two points, when the points are degenerate (all at one
    /// place), or when the solution has a non-positive scale (a mirrored photo, or a side
    /// photo whose facing is wrong).
    pub fn recover(
        view: View,
        facing: Facing,
        references: &[(ModelPoint, PixelPoint)],
    ) -> Result<ViewProjection> {
        if references.len() < 2 {
            return Err(Error::Fit(format!(
                "{view} view: projection recovery needs at least 2 reference points, got {}",
                references.len()
            )));
        }
        let probe = ViewProjection {
            view,
            scale: 1.0,
            tu: 0.0,
            tv: 0.0,
            facing,
        };
        // Unknowns (c, tu, tv); rows u = s h c + tu and v = -y c + tv.
        let mut ata = Matrix3::zeros();
        let mut atb = Vector3::zeros();
        for (m, px) in references {
            let h = probe.u_sign() * probe.horizontal(&m.0);
            let rows = [
                (Vector3::new(h, 1.0, 0.0), px.x),
                (Vector3::new(-m.0.y, 0.0, 1.0), px.y),
            ];
            for (a, b) in rows {
                ata += a * a.transpose();
                atb += a * b;
            }
        }
        let solution = ata
            .try_inverse()
            .filter(|inv| inv.iter().all(|v| v.is_finite()))
            .map(|inv| inv * atb)
            .ok_or_else(|| {
                Error::Fit(format!(
                    "{view} view: the reference points coincide; projection is undetermined"
                ))
            })?;
        let projection = ViewProjection {
            view,
            scale: solution[0],
            tu: solution[1],
            tv: solution[2],
            facing,
        };
        if projection.scale <= 0.0 || !projection.scale.is_finite() {
            return Err(Error::Fit(format!(
                "{view} view: recovered scale {:.4} px/mm is not positive (is the photo mirrored, or the side photo's facing wrong?)",
                projection.scale
            )));
        }
        Ok(projection)
    }

    /// Root-mean-square reprojection error of the references, in pixels.
    pub fn rms_residual(&self, references: &[(ModelPoint, PixelPoint)]) -> f64 {
        if references.is_empty() {
            return 0.0;
        }
        let sum: f64 = references
            .iter()
            .map(|(m, px)| {
                let p = self.project(&m.0);
                (p.x - px.x).powi(2) + (p.y - px.y).powi(2)
            })
            .sum();
        (sum / references.len() as f64).sqrt()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn refs(p: &ViewProjection, points: &[ModelPoint]) -> Vec<(ModelPoint, PixelPoint)> {
        points.iter().map(|m| (*m, p.project(&m.0))).collect()
    }

    const POINTS: [ModelPoint; 3] = [
        ModelPoint(Vector3::new(0.0, 30.0, 95.0)),
        ModelPoint(Vector3::new(0.0, -80.0, 85.0)),
        ModelPoint(Vector3::new(68.0, 0.0, 20.0)),
    ];

    #[test]
    fn a_front_projection_is_recovered_exactly_from_two_points() {
        let truth = ViewProjection {
            view: View::Front,
            scale: 4.2,
            tu: 512.0,
            tv: 600.5,
            facing: Facing::Left,
        };
        let got = ViewProjection::recover(View::Front, Facing::Left, &refs(&truth, &POINTS[..2]))
            .unwrap();
        assert!((got.scale - truth.scale).abs() < 1e-9 * truth.scale);
        assert!((got.tu - truth.tu).abs() < 1e-9 * truth.tu);
        assert!((got.tv - truth.tv).abs() < 1e-9 * truth.tv);
    }

    #[test]
    fn a_side_projection_recovers_for_either_facing_and_unprojects_back() {
        for facing in [Facing::Left, Facing::Right] {
            let truth = ViewProjection {
                view: View::Side,
                scale: 3.1,
                tu: 400.0,
                tv: 700.0,
                facing,
            };
            let got = ViewProjection::recover(View::Side, facing, &refs(&truth, &POINTS)).unwrap();
            assert!((got.scale - 3.1).abs() < 1e-9);
            let (z, y) = got.unproject(truth.project(&POINTS[0].0));
            assert!((z - 95.0).abs() < 1e-9 && (y - 30.0).abs() < 1e-9);
        }
    }

    #[test]
    fn a_side_photo_with_the_wrong_facing_leaves_a_large_residual() {
        let truth = ViewProjection {
            view: View::Side,
            scale: 3.0,
            tu: 400.0,
            tv: 700.0,
            facing: Facing::Left,
        };
        let r = refs(&truth, &POINTS);
        let right = ViewProjection::recover(View::Side, Facing::Left, &r).unwrap();
        assert!(right.rms_residual(&r) < 1e-9);
        if let Ok(wrong) = ViewProjection::recover(View::Side, Facing::Right, &r) {
            assert!(wrong.rms_residual(&r) > 10.0, "{}", wrong.rms_residual(&r));
        }
    }

    #[test]
    fn one_reference_point_is_not_enough() {
        let err = ViewProjection::recover(
            View::Front,
            Facing::Left,
            &[(POINTS[0], PixelPoint::new(1.0, 2.0))],
        )
        .unwrap_err()
        .to_string();
        assert!(err.contains("at least 2"), "{err}");
    }
}
