//! A smooth displacement field through the features, used as the initial guess of every
//! vertex's Levenberg-Marquardt solve (`docs/method.md` step 4 asks for a good start so LM
//! converges to the right minimum).
//!
//! It is a radial basis function interpolant with the 3D biharmonic kernel phi(r) = r plus an
//! affine part: it reproduces any affine deformation exactly, passes through every feature,
//! and among such interpolants bends least, which is what a face's smooth
//! differences from the generic one look like. One small dense solve (features + 4 unknowns
//! per axis) serves every vertex.

use crate::error::{Error, Result};
use nalgebra::{DMatrix, DVector, Vector3};

/// The interpolant: weights per feature and an affine part, per axis.
#[derive(Clone, Debug)]
pub struct DisplacementField {
    centres: Vec<Vector3<f64>>,
    weights: Vec<Vector3<f64>>,
    /// Rows: constant, x, y, z; columns: displacement x, y, z.
    affine: [Vector3<f64>; 4],
}

/// Regularisation added to the kernel diagonal, mm: keeps the system solvable when two
/// features nearly coincide, at a cost far below any landmark's precision.
const RIDGE: f64 = 1e-9;

impl DisplacementField {
    /// Builds the field that moves each `from[i]` to `to[i]`.
    ///
    /// # Errors
    /// [`Error::Fit`] when fewer than 4 features are given or they are coplanar, so the
    /// affine part is undetermined.
    pub fn new(from: &[Vector3<f64>], to: &[Vector3<f64>]) -> Result<DisplacementField> {
        let n = from.len();
        if n < 4 || to.len() != n {
            return Err(Error::Fit(format!(
                "a displacement field needs at least 4 features, got {n}"
            )));
        }
        let size = n + 4;
        let mut a = DMatrix::<f64>::zeros(size, size);
        for i in 0..n {
            for j in 0..n {
                a[(i, j)] = (from[i] - from[j]).norm();
            }
            a[(i, i)] += RIDGE;
            let poly = [1.0, from[i].x, from[i].y, from[i].z];
            for (k, v) in poly.iter().enumerate() {
                a[(i, n + k)] = *v;
                a[(n + k, i)] = *v;
            }
        }
        let lu = a.lu();
        let mut weights = vec![Vector3::zeros(); n];
        let mut affine = [Vector3::zeros(); 4];
        for axis in 0..3 {
            let mut b = DVector::<f64>::zeros(size);
            for i in 0..n {
                b[i] = to[i][axis] - from[i][axis];
            }
            let x = lu
                .solve(&b)
                .filter(|x| x.iter().all(|v| v.is_finite()))
                .ok_or_else(|| {
                    Error::Fit(
                        "the features are coplanar; the displacement field is undetermined".into(),
                    )
                })?;
            for i in 0..n {
                weights[i][axis] = x[i];
            }
            for (k, a) in affine.iter_mut().enumerate() {
                a[axis] = x[n + k];
            }
        }
        Ok(DisplacementField {
            centres: from.to_vec(),
            weights,
            affine,
        })
    }

    /// The displaced position of `p`.
    pub fn apply(&self, p: &Vector3<f64>) -> Vector3<f64> {
        let mut d =
            self.affine[0] + self.affine[1] * p.x + self.affine[2] * p.y + self.affine[3] * p.z;
        for (c, w) in self.centres.iter().zip(&self.weights) {
            d += w * (p - c).norm();
        }
        p + d
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn corners() -> Vec<Vector3<f64>> {
        vec![
            Vector3::new(0.0, 0.0, 0.0),
            Vector3::new(50.0, 0.0, 10.0),
            Vector3::new(0.0, 60.0, 20.0),
            Vector3::new(10.0, 10.0, 80.0),
            Vector3::new(-40.0, -30.0, 40.0),
            Vector3::new(20.0, -50.0, 60.0),
        ]
    }

    #[test]
    fn the_field_passes_through_every_feature() {
        let from = corners();
        let to: Vec<_> = from
            .iter()
            .map(|p| p + Vector3::new((p.y * 0.1).sin() * 3.0, p.x * 0.02, 1.0))
            .collect();
        let f = DisplacementField::new(&from, &to).unwrap();
        for (a, b) in from.iter().zip(&to) {
            assert!((f.apply(a) - b).norm() < 1e-6);
        }
    }

    #[test]
    fn an_affine_deformation_is_reproduced_everywhere() {
        let from = corners();
        let m = |p: &Vector3<f64>| Vector3::new(1.05 * p.x + 0.1 * p.y, 0.95 * p.y, p.z + 2.0);
        let to: Vec<_> = from.iter().map(m).collect();
        let f = DisplacementField::new(&from, &to).unwrap();
        let probe = Vector3::new(7.0, -13.0, 33.0);
        assert!((f.apply(&probe) - m(&probe)).norm() < 1e-6);
    }

    #[test]
    fn three_features_are_refused() {
        let from = &corners()[..3];
        assert!(DisplacementField::new(from, from).is_err());
    }
}
