//! SimpleFace's 18 linear muscles, moved onto facefit's generic face.
//!
//! The head and tail of each of SimpleFace's 9 muscle types (`docs/method.md`, in the table's
//! order) are mapped into the model by a per-axis affine map in the frontal plane, fixed by
//! correspondences between SimpleFace's data and our face:
//! - x: SimpleFace's facemask half-width (4.36) is our bizygomatic half-width, the midline
//!   stays the midline (this puts the zygomatic major's head at the mouth corner and the
//!   frontalis major's head above the brow peak);
//! - y: the zygomatic major's head (y = -2.221) is at the mouth corner's modiolus, at our
//!   cheilion's height, and the frontalis major's head (y = 3.830) lies in the brow,
//!   `BROW_HEAD_LIFT` above our brow peak. The two scales come out nearly equal (about
//!   15.5 mm per SimpleFace unit), which confirms SimpleFace's unit is roughly a centimetre.
//!
//! SimpleFace's "Left" muscles lie at x < 0 in its data. facefit reads them as the
//! **subject's** left, which is +x in our model space, so the map mirrors x
//! (`x_ours = -a x_sf + b`); the right muscles are the x-mirrors of the left ones.
//! In depth, each head lies `HEAD_DEPTH` under our skin (along -z from the surface above
//! the mapped (x, y)): heads are insertions, just under the skin. The tail keeps
//! SimpleFace's head-to-tail depth difference (scaled like x and y), which keeps each
//! muscle's angle into the face and so how strongly it pulls the skin on its axis; but a
//! tail is never less than `TAIL_MIN_DEPTH` under our skin, since tails are bony origins. The falloff radii fs and fe are scaled by the mean of the two
//! frontal scale factors; the zone angles are kept.

use super::anatomy::{Anatomy, BROW_PEAK, Y_CHEILION, Y_GONION, ZY_ZY};
use crate::geometry::ModelPoint;
use crate::model::Muscle;

/// One SimpleFace muscle type: name, head, tail (x, y, z in SimpleFace units), fs, fe, zone.
struct SimpleFaceMuscle {
    name: &'static str,
    head: [f64; 3],
    tail: [f64; 3],
    fs: f64,
    fe: f64,
    zone: f64,
}

/// SimpleFace 2.0's muscle table (`docs/method.md`), its "Left" muscles, in its order.
const SIMPLEFACE: [SimpleFaceMuscle; 9] = [
    SimpleFaceMuscle {
        name: "zygomatic_major",
        head: [-1.570, -2.221, 7.820],
        tail: [-3.805, 0.868, 6.600],
        fs: 0.1,
        fe: 4.8,
        zone: 45.0,
    },
    SimpleFaceMuscle {
        name: "angular_depressor",
        head: [-1.570, -2.221, 8.025],
        tail: [-2.559, -4.277, 5.351],
        fs: 0.3,
        fe: 4.5,
        zone: 65.0,
    },
    SimpleFaceMuscle {
        name: "frontalis_inner",
        head: [-0.487, 3.639, 8.101],
        tail: [-0.354, 6.247, 7.229],
        fs: 0.1,
        fe: 3.6,
        zone: 35.0,
    },
    SimpleFaceMuscle {
        name: "frontalis_major",
        head: [-2.381, 3.830, 8.000],
        tail: [-2.244, 6.363, 6.969],
        fs: 0.1,
        fe: 3.7,
        zone: 65.0,
    },
    SimpleFaceMuscle {
        name: "frontalis_outer",
        head: [-3.095, 3.970, 7.895],
        tail: [-3.639, 5.648, 5.945],
        fs: 0.1,
        fe: 3.5,
        zone: 45.0,
    },
    SimpleFaceMuscle {
        name: "labii_nasi",
        head: [-1.776, -0.834, 8.239],
        tail: [-1.560, 1.887, 7.332],
        fs: 0.1,
        fe: 5.2,
        zone: 35.0,
    },
    SimpleFaceMuscle {
        name: "inner_labii_nasi",
        head: [-1.002, 0.217, 8.462],
        tail: [-0.638, 2.084, 7.661],
        fs: 0.1,
        fe: 4.5,
        zone: 35.0,
    },
    SimpleFaceMuscle {
        name: "lateral_corrugator",
        head: [-1.170, 4.658, 7.356],
        tail: [0.000, 3.262, 8.208],
        fs: 0.5,
        fe: 3.0,
        zone: 45.0,
    },
    SimpleFaceMuscle {
        name: "secondary_frontalis",
        head: [-0.584, 3.052, 8.055],
        tail: [-0.991, 4.862, 8.093],
        fs: 0.1,
        fe: 4.8,
        zone: 45.0,
    },
];

/// The zygomatic major's SimpleFace head in the frontal plane (the modiolus).
const SF_MODIOLUS: [f64; 2] = [-1.570, -2.221];
/// The frontalis major's SimpleFace head in the frontal plane (mid-brow).
const SF_BROW: [f64; 2] = [-2.381, 3.830];
/// SimpleFace's facemask half-width (its x spans [-4.36, 0]), matched to our zygion.
const SF_HALF_WIDTH: f64 = 4.36;
/// The frontalis major's insertion: design value, 3 mm above the brow's peak.
const BROW_HEAD_LIFT: f64 = 3.0;
/// Depth of a muscle head under the skin, mm: just under it, in the subcutaneous layer.
const HEAD_DEPTH: f64 = 2.0;
/// Least depth of a muscle tail under the skin, mm: about the soft tissue's thinnest over
/// the facial bones.
const TAIL_MIN_DEPTH: f64 = 4.0;

/// The affine frontal map from SimpleFace's "Left" half to our subject's left (+x).
struct FrontalMap {
    ax: f64,
    ay: f64,
    by: f64,
}

impl FrontalMap {
    fn new() -> FrontalMap {
        // x: SimpleFace's half-width to our bizygomatic half-width, through the midline;
        // SimpleFace's -x is our +x.
        let ax = ZY_ZY / 2.0 / SF_HALF_WIDTH;
        // y: the modiolus at our mouth corner's height, the brow head above our brow peak.
        let (ours_mod, ours_brow) = (Y_CHEILION, BROW_PEAK[1] + BROW_HEAD_LIFT);
        let ay = (ours_brow - ours_mod) / (SF_BROW[1] - SF_MODIOLUS[1]);
        let by = ours_mod - ay * SF_MODIOLUS[1];
        FrontalMap { ax, ay, by }
    }

    fn apply(&self, p: [f64; 3]) -> [f64; 2] {
        [self.ax * -p[0], self.ay * p[1] + self.by]
    }

    /// SimpleFace units to mm for radii: the mean of the two frontal scales.
    fn radius_scale(&self) -> f64 {
        (self.ax + self.ay) / 2.0
    }
}

/// Bisection steps that lift a point below the jaw line onto it (to well under 1 um).
const JAW_LIFT_STEPS: usize = 50;

/// The point `depth` under the skin below the frontal position `xy`. x is clamped to the
/// midline and the silhouette, and a position below the jaw line (SimpleFace's jaw is wider
/// than ours, so its angular depressor's tail falls there) is lifted straight up onto it,
/// so every end lies under the mask's own skin rather than on the analytic surface's
/// continuation.
fn under_skin(anatomy: &Anatomy, xy: [f64; 2], depth: f64) -> ModelPoint {
    let x_at = |y: f64| xy[0].max(0.0).min(anatomy.half_width(y));
    // How far above the jaw line (x, y) is; it grows with y, since the jaw widens upwards.
    let above_jaw = |y: f64| y - Anatomy::bottom_y(anatomy.phi_of(x_at(y), y));
    let mut y = xy[1];
    if above_jaw(y) < 0.0 {
        let (mut lo, mut hi) = (y, Y_GONION);
        for _ in 0..JAW_LIFT_STEPS {
            let mid = 0.5 * (lo + hi);
            if above_jaw(mid) < 0.0 {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        y = hi;
    }
    let x = x_at(y);
    let p = anatomy.point_xy(x, y);
    ModelPoint::new(x, y, p.z() - depth)
}

/// The 18 muscles: for each SimpleFace type in order, `left.<type>` then `right.<type>`.
pub fn muscles(anatomy: &Anatomy) -> Vec<Muscle> {
    let map = FrontalMap::new();
    let k = map.radius_scale();
    let mut out = Vec::with_capacity(SIMPLEFACE.len() * 2);
    for m in &SIMPLEFACE {
        let head = under_skin(anatomy, map.apply(m.head), HEAD_DEPTH);
        let skin_above_tail = under_skin(anatomy, map.apply(m.tail), TAIL_MIN_DEPTH);
        let kept_depth = head.z() + (m.tail[2] - m.head[2]) * map.ay;
        let tail = ModelPoint::new(
            skin_above_tail.x(),
            skin_above_tail.y(),
            kept_depth.min(skin_above_tail.z()),
        );
        let left = Muscle {
            name: format!("left.{}", m.name),
            head,
            tail,
            fs: m.fs * k,
            fe: m.fe * k,
            zone: m.zone,
        };
        let right = Muscle {
            name: format!("right.{}", m.name),
            head: head.mirrored(),
            tail: tail.mirrored(),
            ..left.clone()
        };
        out.push(left);
        out.push(right);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_frontal_map_sends_the_two_anchors_to_their_places() {
        let map = FrontalMap::new();
        let m = map.apply([SF_MODIOLUS[0], SF_MODIOLUS[1], 0.0]);
        assert!((m[1] - Y_CHEILION).abs() < 1e-9);
        // The x and y scales agree to within 5 %: SimpleFace's face is not stretched.
        assert!(
            (map.ax / map.ay - 1.0).abs() < 0.05,
            "{} {}",
            map.ax,
            map.ay
        );
        let b = map.apply([SF_BROW[0], SF_BROW[1], 0.0]);
        assert!((b[1] - BROW_PEAK[1] - BROW_HEAD_LIFT).abs() < 1e-9);
        // SimpleFace's left (x < 0) lands on the subject's left (+x).
        assert!(m[0] > 0.0 && b[0] > 0.0);
    }
}
