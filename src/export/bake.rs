//! Morph-target weights that reproduce a deformed face: the least-squares weights `w` of
//! the targets' displacements `T_k` (each target minus the base mesh) that best give a
//! frame's displacement `d`, min |sum_k w_k T_k - d|^2 + ridge |w|^2, solved through the
//! normal equations (a K x K system for K targets; K is a few dozen, the vertices a few
//! thousand).
//!
//! Why: glTF players blend morph targets linearly, but a face posed by Waters' muscles and
//! a rotating jaw is not a linear blend of anything. Sampling the pose at each frame and
//! fitting the weights that come closest lets any pose track (speech, sequences) play in a
//! glTF viewer with a known error, instead of assuming that the weights which made the
//! pose are the weights that reproduce it. The small ridge keeps the system solvable when
//! two targets move the same vertices the same way.

use super::targets::{TargetKind, Targets};
use crate::anim::pose::Pose;
use crate::model::FaceModel;
use nalgebra::{DMatrix, DVector, Vector3};
use rayon::prelude::*;

/// The ridge added to the normal equations' diagonal, relative to their mean diagonal: small
/// enough not to bias well-separated targets (a 1e-6 share of a target's own energy), large
/// enough to make a duplicated target's system regular.
pub const RELATIVE_RIDGE: f64 = 1e-6;

/// The weights of `targets` (each a displacement per vertex, all of the frame's length)
/// that best reproduce the displacement `frame`, and the fit's RMS residual per vertex (in
/// the displacements' unit). No targets give no weights and the frame's own RMS.
pub fn fit_weights(targets: &[Vec<Vector3<f64>>], frame: &[Vector3<f64>]) -> (Vec<f64>, f64) {
    let k = targets.len();
    let n = frame.len();
    if k == 0 || n == 0 {
        return (vec![0.0; k], rms(frame.iter().map(|d| d.norm_squared()), n));
    }
    let dot = |a: &[Vector3<f64>], b: &[Vector3<f64>]| -> f64 {
        a.iter().zip(b).map(|(x, y)| x.dot(y)).sum()
    };
    let mut normal = DMatrix::<f64>::zeros(k, k);
    let mut rhs = DVector::<f64>::zeros(k);
    for i in 0..k {
        rhs[i] = dot(&targets[i], frame);
        for j in i..k {
            let v = dot(&targets[i], &targets[j]);
            normal[(i, j)] = v;
            normal[(j, i)] = v;
        }
    }
    let mean_diag = normal.diagonal().mean();
    let ridge = RELATIVE_RIDGE * mean_diag.max(f64::MIN_POSITIVE);
    for i in 0..k {
        normal[(i, i)] += ridge;
    }
    let weights = normal
        .cholesky()
        .map(|c| c.solve(&rhs))
        .unwrap_or_else(|| DVector::zeros(k));
    let residual = (0..n).map(|v| {
        let fitted: Vector3<f64> = (0..k).map(|i| weights[i] * targets[i][v]).sum();
        (fitted - frame[v]).norm_squared()
    });
    (weights.iter().copied().collect(), rms(residual, n))
}

/// A pose track to play in a glTF viewer: one pose per frame, frame `i` at `i / fps`
/// seconds (a speech track's frames, say).
#[derive(Clone, Debug, PartialEq)]
pub struct PoseTrack {
    /// The animation's name.
    pub name: String,
    /// Frames per second.
    pub fps: f64,
    /// One pose per frame.
    pub poses: Vec<Pose>,
}

/// A pose track as morph-target weights.
#[derive(Clone, Debug, PartialEq)]
pub struct BakedTrack {
    /// Each frame's time, seconds.
    pub times: Vec<f64>,
    /// Per frame, one weight per target of the [`Targets`] it was baked against.
    pub weights: Vec<Vec<f64>>,
    /// Per frame, the RMS distance (mm, per facemask vertex) between the blend of the
    /// weighted targets and the exactly posed face.
    pub residual_mm: Vec<f64>,
}

/// Whether a target is in the bake's basis: the independent controls (each muscle, the
/// jaw, the lips' parting, the blink). Expressions and visemes are combinations of them;
/// leaving them out keeps the weights few and meaningful instead of cancelling.
fn in_basis(kind: TargetKind) -> bool {
    matches!(kind, TargetKind::Muscle | TargetKind::Control)
}

/// The weights of `targets` that reproduce each frame of `track` on `model` (posed
/// exactly, as the targets are: [`Targets::displacement_at`]), fitted by [`fit_weights`]
/// over the independent controls; the other targets get 0. Frames are baked in parallel.
pub fn bake_track(model: &FaceModel, targets: &Targets, track: &PoseTrack) -> BakedTrack {
    let basis: Vec<usize> = (0..targets.targets.len())
        .filter(|&i| in_basis(targets.targets[i].kind))
        .collect();
    let fields: Vec<Vec<Vector3<f64>>> = basis
        .iter()
        .map(|&i| targets.targets[i].face.clone())
        .collect();
    let frames: Vec<(Vec<f64>, f64)> = track
        .poses
        .par_iter()
        .map(|pose| {
            let (frame, _) = targets.displacement_at(model, pose);
            let (w, residual) = fit_weights(&fields, &frame);
            let mut all = vec![0.0; targets.targets.len()];
            for (&i, w) in basis.iter().zip(w) {
                all[i] = w;
            }
            (all, residual)
        })
        .collect();
    let (weights, residual_mm) = frames.into_iter().unzip();
    BakedTrack {
        times: (0..track.poses.len())
            .map(|i| i as f64 / track.fps)
            .collect(),
        weights,
        residual_mm,
    }
}

/// The root of the mean of `squares` over `n` items (0 for none).
fn rms(squares: impl Iterator<Item = f64>, n: usize) -> f64 {
    if n == 0 {
        0.0
    } else {
        (squares.sum::<f64>() / n as f64).sqrt()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Three displacement fields over 50 vertices, different enough to be independent.
    fn targets() -> Vec<Vec<Vector3<f64>>> {
        (0..3)
            .map(|t| {
                (0..50)
                    .map(|v| {
                        let x = v as f64 * 0.1 + t as f64;
                        Vector3::new(x.sin(), (1.7 * x).cos() * (t as f64 + 1.0), 0.3 * x)
                    })
                    .collect()
            })
            .collect()
    }

    fn combine(targets: &[Vec<Vector3<f64>>], w: &[f64]) -> Vec<Vector3<f64>> {
        (0..targets[0].len())
            .map(|v| targets.iter().zip(w).map(|(t, w)| *w * t[v]).sum())
            .collect()
    }

    #[test]
    fn a_frame_that_is_a_blend_of_the_targets_gives_back_its_weights() {
        let t = targets();
        let (w, residual) = fit_weights(&t, &combine(&t, &[0.25, -0.5, 1.2]));
        for (got, want) in w.iter().zip([0.25, -0.5, 1.2]) {
            assert!((got - want).abs() < 1e-4, "{w:?}");
        }
        assert!(residual < 1e-4, "{residual}");
    }

    #[test]
    fn a_frame_outside_the_targets_reports_what_they_cannot_reach() {
        let t = targets();
        let off: Vec<Vector3<f64>> = (0..50).map(|_| Vector3::new(0.0, 0.0, 1.0)).collect();
        let mut frame = combine(&t, &[1.0, 0.0, 0.0]);
        for (f, o) in frame.iter_mut().zip(&off) {
            *f += o;
        }
        let (_, residual) = fit_weights(&t, &frame);
        // Part of the constant push lies along the targets; the rest stays as residual.
        assert!(residual > 0.05 && residual <= 1.0, "{residual}");
    }

    #[test]
    fn a_duplicated_target_shares_the_weight_instead_of_failing() {
        let mut t = targets();
        t.push(t[0].clone());
        let (w, residual) = fit_weights(&t, &combine(&t[..1], &[1.0]));
        assert!(w.iter().all(|x| x.is_finite()));
        assert!((w[0] + w[3] - 1.0).abs() < 1e-3, "{w:?}");
        assert!(residual < 1e-3, "{residual}");
    }

    #[test]
    fn no_targets_leave_the_whole_frame_as_residual() {
        let frame = vec![Vector3::new(3.0, 4.0, 0.0); 4];
        let (w, residual) = fit_weights(&[], &frame);
        assert!(w.is_empty());
        assert!((residual - 5.0).abs() < 1e-12);
    }
}
