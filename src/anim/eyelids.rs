//! Blinks: the facemask's own lid vertices slide over the eyeball and close the fissure.
//!
//! Each lid vertex turns about the horizontal axis (the face's lateral) through its
//! eyeball's centre, so the lids stay on their shell just in front of the sphere as they
//! move, as real lids ride on the cornea. How far a margin vertex turns is read off the
//! fitted eye itself: seen from the eye's centre, each margin vertex has an elevation, and
//! at a full blink the two margins meet at [`LID_MEETING`] of the way from the lower
//! margin's elevation to the upper's at the same lateral position (the upper lid does most
//! of a blink's travel), each overshooting by [`LID_OVERLAP_DEGREES`] so no sliver of
//! eyeball shows between them. A lid vertex off the margin turns by its lid weight times
//! the angle of its margin at the same lateral position, fading towards the brow and the
//! cheek. A narrow or a wide eye therefore closes exactly, whatever the fit made of it.

use crate::anim::frame::FaceFrame;
use crate::geometry::Side;
use crate::model::FaceModel;
use nalgebra::{Rotation3, Unit, Vector3};

/// Where the closed lids meet, as a fraction of the fissure from the lower margin.
pub const LID_MEETING: f64 = 0.3;
/// How far each margin turns past the meeting line at a full blink, degrees: the two
/// overlap by twice this (about 0.7 mm on the generic eye), hiding the eyeball's last
/// sliver whatever the rounding of the margins' polylines.
pub const LID_OVERLAP_DEGREES: f64 = 1.0;

/// A margin as (lateral position, closing angle in radians) pairs sorted by position.
type Profile = Vec<(f64, f64)>;

/// The value of `profile` at lateral position `u`, held at its ends.
fn interpolate(profile: &[(f64, f64)], u: f64) -> f64 {
    let Some(&(u0, v0)) = profile.first() else {
        return 0.0;
    };
    if u <= u0 {
        return v0;
    }
    for w in profile.windows(2) {
        let ((a, va), (b, vb)) = (w[0], w[1]);
        if u <= b {
            let t = if b > a { (u - a) / (b - a) } else { 1.0 };
            return va + t * (vb - va);
        }
    }
    profile[profile.len() - 1].1
}

/// One eye's geometry as the blink needs it.
struct EyeLids {
    centre: Vector3<f64>,
    upper: Profile,
    lower: Profile,
}

/// Lateral position and elevation (radians, up positive) of `p` seen from `centre`.
fn sight(frame: &FaceFrame, centre: &Vector3<f64>, p: &Vector3<f64>) -> (f64, f64) {
    let l = frame.local(&(p - centre));
    (l.x, l.y.atan2(l.z))
}

/// The closing angles of one eye's margins at `positions`.
fn eye_lids(
    model: &FaceModel,
    frame: &FaceFrame,
    side: Side,
    positions: &[Vector3<f64>],
) -> Option<EyeLids> {
    let margins = model.rig.lid_margins.get(&side)?;
    let centre = model.eyes.get(&side)?.centre.0;
    let elevations = |chain: &[u32]| -> Profile {
        let mut v: Profile = chain
            .iter()
            .filter_map(|&i| positions.get(i as usize))
            .map(|p| sight(frame, &centre, p))
            .collect();
        v.sort_by(|a, b| a.0.total_cmp(&b.0));
        v
    };
    let (up, low) = (elevations(&margins.upper), elevations(&margins.lower));
    let overlap = LID_OVERLAP_DEGREES.to_radians();
    let upper = up
        .iter()
        .map(|&(u, e)| {
            (
                u,
                (1.0 - LID_MEETING) * (e - interpolate(&low, u)) + overlap,
            )
        })
        .collect();
    let lower = low
        .iter()
        .map(|&(u, e)| (u, LID_MEETING * (interpolate(&up, u) - e) + overlap))
        .collect();
    Some(EyeLids {
        centre,
        upper,
        lower,
    })
}

/// Closes both eyes by `blink` (0 open .. 1 closed), in place.
pub fn close_lids(
    model: &FaceModel,
    frame: &FaceFrame,
    blink: f64,
    positions: &mut [Vector3<f64>],
) {
    if blink == 0.0 || model.rig.lids.is_empty() {
        return;
    }
    let eyes: Vec<EyeLids> = Side::ALL
        .iter()
        .filter_map(|&s| eye_lids(model, frame, s, positions))
        .collect();
    let axis = Unit::new_normalize(frame.lateral);
    for (p, &w) in positions.iter_mut().zip(&model.rig.lids) {
        if w == 0.0 {
            continue;
        }
        let Some(eye) = eyes
            .iter()
            .min_by(|a, b| (a.centre - *p).norm().total_cmp(&(b.centre - *p).norm()))
        else {
            continue;
        };
        let (u, _) = sight(frame, &eye.centre, p);
        let (profile, sign) = if w > 0.0 {
            (&eye.upper, 1.0)
        } else {
            (&eye.lower, -1.0)
        };
        let angle = sign * w.abs() * blink * interpolate(profile, u);
        *p = eye.centre + Rotation3::from_axis_angle(&axis, angle) * (*p - eye.centre);
    }
}
