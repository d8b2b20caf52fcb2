//! Fit accuracy against a truth mesh: per-vertex distance in millimetres between a fitted
//! facemask and the true one (same topology), summarised over the whole facemask and per
//! [`Region`] as RMSE, median and maximum.
//!
//! Two orthographic photos fix the face's shape but not its absolute size, and the fitter
//! keeps the generic model's frame: a fitted face can be the true face up to a uniform
//! scale, a small rotation and an offset. Before measuring, the fitted vertices are mapped
//! onto the truth by the least-squares similarity transform of Umeyama (1991, "Least-squares
//! estimation of transformation parameters between two point patterns"), so the figures are
//! the shape's error, not the frame's; the transform's scale is reported beside them so a
//! size error is not hidden.

use crate::model::Region;
use nalgebra::{Matrix3, Vector3};
use serde::Serialize;
use std::collections::BTreeMap;

/// A similarity transform `p -> scale * rotation * p + translation`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Similarity {
    /// Uniform scale.
    pub scale: f64,
    /// Proper rotation (determinant +1).
    pub rotation: Matrix3<f64>,
    /// Translation, mm.
    pub translation: Vector3<f64>,
}

impl Similarity {
    /// Applies the transform to `p`.
    pub fn apply(&self, p: &Vector3<f64>) -> Vector3<f64> {
        self.scale * (self.rotation * p) + self.translation
    }

    /// The rotation's angle in degrees.
    pub fn rotation_degrees(&self) -> f64 {
        let c = ((self.rotation.trace() - 1.0) / 2.0).clamp(-1.0, 1.0);
        c.acos().to_degrees()
    }
}

/// The least-squares similarity taking `from` onto `to` (Umeyama's closed form); `None` for
/// fewer than three points, unequal lengths, or points all at one place.
pub fn umeyama(from: &[Vector3<f64>], to: &[Vector3<f64>]) -> Option<Similarity> {
    if from.len() != to.len() || from.len() < 3 {
        return None;
    }
    let n = from.len() as f64;
    let mf = from.iter().sum::<Vector3<f64>>() / n;
    let mt = to.iter().sum::<Vector3<f64>>() / n;
    let var_f: f64 = from.iter().map(|p| (p - mf).norm_squared()).sum::<f64>() / n;
    if var_f <= 0.0 {
        return None;
    }
    let mut cov = Matrix3::zeros();
    for (p, q) in from.iter().zip(to) {
        cov += (q - mt) * (p - mf).transpose();
    }
    cov /= n;
    let svd = cov.svd(true, true);
    let (u, v_t) = (svd.u?, svd.v_t?);
    // Reflection guard: force det(R) = +1 by flipping the smallest singular direction.
    let mut d = Matrix3::identity();
    if (u.determinant() * v_t.determinant()) < 0.0 {
        d[(2, 2)] = -1.0;
    }
    let rotation = u * d * v_t;
    let trace_ds = (0..3)
        .map(|i| svd.singular_values[i] * d[(i, i)])
        .sum::<f64>();
    let scale = trace_ds / var_f;
    let translation = mt - scale * (rotation * mf);
    Some(Similarity {
        scale,
        rotation,
        translation,
    })
}

/// Error statistics over a set of vertices, mm.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct ErrorStats {
    /// Vertices measured.
    pub count: usize,
    /// Root mean square distance.
    pub rmse_mm: f64,
    /// Median distance.
    pub median_mm: f64,
    /// Largest distance.
    pub max_mm: f64,
}

impl ErrorStats {
    /// Statistics of `distances`; `None` when empty.
    pub fn of(distances: &[f64]) -> Option<ErrorStats> {
        if distances.is_empty() {
            return None;
        }
        let n = distances.len() as f64;
        let rmse = (distances.iter().map(|d| d * d).sum::<f64>() / n).sqrt();
        Some(ErrorStats {
            count: distances.len(),
            rmse_mm: rmse,
            median_mm: crate::numeric::median(distances)?,
            max_mm: distances.iter().copied().fold(0.0, f64::max),
        })
    }
}

/// How well a fitted facemask matches the truth.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct MeshAccuracy {
    /// Over every facemask vertex.
    pub facemask: ErrorStats,
    /// Per region (regions with no vertex are left out).
    pub regions: BTreeMap<Region, ErrorStats>,
    /// Scale of the aligning similarity (fitted to truth): 1 when the fit got the size.
    pub alignment_scale: f64,
    /// Angle of the aligning rotation, degrees.
    pub alignment_rotation_deg: f64,
    /// Facemask RMSE before alignment, mm (the fitted model in its own frame).
    pub unaligned_rmse_mm: f64,
}

/// Compares `fitted` with `truth` vertex by vertex after the similarity alignment;
/// `regions` gives each vertex's region. `None` when the lengths differ or the alignment is
/// undefined.
pub fn mesh_accuracy(
    fitted: &[Vector3<f64>],
    truth: &[Vector3<f64>],
    regions: &[Region],
) -> Option<MeshAccuracy> {
    if fitted.len() != truth.len() || regions.len() != truth.len() {
        return None;
    }
    let sim = umeyama(fitted, truth)?;
    let dist: Vec<f64> = fitted
        .iter()
        .zip(truth)
        .map(|(p, q)| (sim.apply(p) - q).norm())
        .collect();
    let raw: Vec<f64> = fitted
        .iter()
        .zip(truth)
        .map(|(p, q)| (p - q).norm())
        .collect();
    let mut by_region: BTreeMap<Region, Vec<f64>> = BTreeMap::new();
    for (d, r) in dist.iter().zip(regions) {
        by_region.entry(*r).or_default().push(*d);
    }
    Some(MeshAccuracy {
        facemask: ErrorStats::of(&dist)?,
        regions: by_region
            .iter()
            .filter_map(|(r, v)| Some((*r, ErrorStats::of(v)?)))
            .collect(),
        alignment_scale: sim.scale,
        alignment_rotation_deg: sim.rotation_degrees(),
        unaligned_rmse_mm: ErrorStats::of(&raw)?.rmse_mm,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Rotation3;

    fn cloud() -> Vec<Vector3<f64>> {
        (0..20)
            .map(|i| {
                let t = f64::from(i);
                Vector3::new(t.sin() * 40.0, t * 3.0 - 30.0, (t * 0.7).cos() * 20.0)
            })
            .collect()
    }

    #[test]
    fn umeyama_recovers_a_known_similarity_exactly() {
        let from = cloud();
        let rot = Rotation3::from_euler_angles(0.1, -0.2, 0.05).into_inner();
        let t = Vector3::new(3.0, -7.0, 11.0);
        let to: Vec<_> = from.iter().map(|p| 1.07 * (rot * p) + t).collect();
        let s = umeyama(&from, &to).unwrap();
        assert!((s.scale - 1.07).abs() < 1e-10, "{}", s.scale);
        assert!((s.rotation - rot).norm() < 1e-10);
        assert!((s.translation - t).norm() < 1e-9);
        let regions = vec![Region::Nose; from.len()];
        let acc = mesh_accuracy(&from, &to, &regions).unwrap();
        assert!(acc.facemask.max_mm < 1e-9);
        assert!(acc.unaligned_rmse_mm > 1.0);
    }

    #[test]
    fn a_mirror_image_is_not_aligned_by_a_reflection() {
        let from = cloud();
        let to: Vec<_> = from.iter().map(|p| Vector3::new(-p.x, p.y, p.z)).collect();
        let s = umeyama(&from, &to).unwrap();
        assert!((s.rotation.determinant() - 1.0).abs() < 1e-10);
    }

    #[test]
    fn region_figures_are_the_rmse_median_and_max_of_their_own_vertices() {
        // Truth = fitted except two mouth vertices moved 1 mm along z in opposite
        // directions: the alignment barely changes, so the mouth's error is ~1 mm and the
        // rest's ~0.
        let fitted = cloud();
        let mut truth = fitted.clone();
        let mut regions = vec![Region::Other; fitted.len()];
        truth[3].z += 1.0;
        truth[4].z -= 1.0;
        regions[3] = Region::Mouth;
        regions[4] = Region::Mouth;
        let acc = mesh_accuracy(&fitted, &truth, &regions).unwrap();
        let m = acc.regions[&Region::Mouth];
        assert_eq!(m.count, 2);
        assert!((m.rmse_mm - 1.0).abs() < 0.1, "{m:?}");
        assert!(acc.regions[&Region::Other].max_mm < 0.1);
        assert_eq!(acc.facemask.count, fitted.len());
        assert!(ErrorStats::of(&[]).is_none());
        let s = ErrorStats::of(&[3.0, 4.0]).unwrap();
        assert!((s.rmse_mm - 12.5f64.sqrt()).abs() < 1e-12 && s.median_mm == 3.5);
    }
}
