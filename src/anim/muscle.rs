//! Waters' linear muscle as SimpleFace 2.0 codes it (`docs/method.md`; the paper's eq. 2 is
//! garbled). A muscle pulls the skin inside a cone around its tail-to-head axis towards its
//! tail: p' = p + A R d with d = p - T, an angular factor A that is zero on the cone's edge
//! and most negative on its axis, and a radial factor R that is 1 up to `fs` and falls off
//! as a quarter cosine to 0 at `fe`.
//!
//! We use SimpleFace's R = 1 inside `fs` rather than the 1987 paper's
//! `cos((1 - D/fs) pi/2)`: it is what the original code does, and the expression values we
//! start from were tuned with it.

use crate::model::{FaceModel, Muscle};
use nalgebra::Vector3;
use std::collections::BTreeMap;

/// Contraction values by muscle name; a muscle missing from the map is relaxed (k = 0).
pub type Contractions = BTreeMap<String, f64>;

/// The displacement factor `A R` of Waters' muscle for a vertex at `p`, or `None` when the
/// vertex is outside the muscle's zone of influence. `p' = p + factor * (p - tail)`.
pub fn influence(muscle: &Muscle, contraction: f64, p: &Vector3<f64>) -> Option<f64> {
    let tail = muscle.tail.0;
    let axis = muscle.head.0 - tail;
    let d = p - tail;
    let dist = d.norm();
    let axis_len = axis.norm();
    if dist <= 0.0 || axis_len <= 0.0 || dist > muscle.fe {
        return None;
    }
    let cos_a = axis.dot(&d) / (axis_len * dist);
    let cos_zone = muscle.zone.to_radians().cos();
    if cos_a < cos_zone {
        return None;
    }
    let angular = contraction * (1.0 - cos_a / cos_zone);
    let radial = if dist < muscle.fs {
        1.0
    } else {
        (std::f64::consts::FRAC_PI_2 * (dist - muscle.fs) / (muscle.fe - muscle.fs)).cos()
    };
    Some(angular * radial)
}

/// Applies one muscle at `contraction` to every position, in place.
pub fn apply_muscle(muscle: &Muscle, contraction: f64, positions: &mut [Vector3<f64>]) {
    if contraction == 0.0 {
        return;
    }
    let tail = muscle.tail.0;
    for p in positions.iter_mut() {
        if let Some(f) = influence(muscle, contraction, p) {
            *p += f * (*p - tail);
        }
    }
}

/// The face under `contractions`: starting from the model's neutral vertices, the muscles
/// are applied one after another in the model's fixed order, each on the positions the
/// previous ones produced.
pub fn deform(model: &FaceModel, contractions: &Contractions) -> Vec<Vector3<f64>> {
    let mut positions = model.positions();
    for m in &model.muscles {
        let k = contractions.get(&m.name).copied().unwrap_or(0.0);
        apply_muscle(m, k, &mut positions);
    }
    positions
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::ModelPoint;

    fn straight_muscle() -> Muscle {
        Muscle {
            name: "left.test".into(),
            head: ModelPoint::new(0.0, 0.0, 40.0),
            tail: ModelPoint::new(0.0, 0.0, 0.0),
            fs: 10.0,
            fe: 50.0,
            zone: 45.0,
        }
    }

    #[test]
    fn a_contracting_muscle_pulls_a_vertex_on_its_axis_towards_the_tail() {
        let m = straight_muscle();
        let mut p = [Vector3::new(0.0, 0.0, 30.0)];
        apply_muscle(&m, 1.0, &mut p);
        // On the axis A = k (1 - 1/cos 45deg); R = cos(pi/2 * 20/40).
        let expected_factor =
            (1.0 - 1.0 / 45f64.to_radians().cos()) * (std::f64::consts::FRAC_PI_4).cos();
        assert!((p[0].z - 30.0 * (1.0 + expected_factor)).abs() < 1e-12);
        assert!(p[0].z < 30.0);
    }

    #[test]
    fn vertices_outside_the_cone_or_beyond_fe_do_not_move() {
        let m = straight_muscle();
        let outside = [
            Vector3::new(30.0, 0.0, 10.0), // 71.6 degrees off the axis
            Vector3::new(0.0, 0.0, 60.0),  // beyond fe
            Vector3::new(0.0, 0.0, 0.0),   // on the tail
        ];
        let mut moved = outside;
        apply_muscle(&m, 2.0, &mut moved);
        assert_eq!(moved, outside);
    }

    #[test]
    fn the_angular_factor_vanishes_on_the_edge_of_the_cone() {
        let m = straight_muscle();
        // A hair inside the 45-degree edge (exactly on it, rounding may put it outside).
        let edge = Vector3::new(20.0, 0.0, 20.0 + 1e-7);
        let f = influence(&m, 1.0, &edge).unwrap();
        assert!(f.abs() < 1e-8, "{f}");
        let axis = influence(&m, 1.0, &Vector3::new(0.0, 0.0, 28.28)).unwrap();
        assert!(axis < -0.1, "{axis}");
    }

    #[test]
    fn inside_fs_the_radial_factor_is_one() {
        let m = straight_muscle();
        let near = Vector3::new(0.0, 0.0, 5.0);
        let f = influence(&m, 1.0, &near).unwrap();
        assert!((f - (1.0 - 1.0 / 45f64.to_radians().cos())).abs() < 1e-12);
    }
}
