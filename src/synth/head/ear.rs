//! The modelled ears: an elliptic disc of Farkas' adult size, tilted and flared from the
//! head, its relief (helix rim, antihelix, concha, tragus) a sum of Gaussian ridges and
//! shaded where its walls face each other.

use super::{orient_outwards, EarSide, HeadPart};
use crate::synth::appearance::smoothstep;
use crate::synth::tint;
use nalgebra::Vector3;

/// Ear length (superaurale to subaurale) and width, mm: Farkas' adult means (~62 and ~34).
pub(super) const EAR_LENGTH_MM: f64 = 62.0;
pub(super) const EAR_WIDTH_MM: f64 = 33.0;
/// The left ear's centre in the generic frame, mm: halfway between brow height (y ~44)
/// and the nose base (subnasale y ~ -18), so the top is near the brows and the lobe near
/// the nose base; z puts the tragus just behind the mask's back edge (the jaw's ramus,
/// z ~ -10) and x just outside the scalp (the occiput's surface is at x ~63 to 66 there),
/// so the concha's hollow stays outside the head (the braincase's rounded union is a few
/// mm fuller there than the occiput alone).
pub(super) const EAR_CENTRE: [f64; 3] = [69.0, 13.0, -30.0];
/// The ear's long axis leans back from the vertical by this much (anthropometric mean
/// ~15 to 20 degrees).
pub(super) const EAR_TILT_DEG: f64 = 18.0;
/// How far the ear stands off the head per mm behind its front edge: the back of the rim
/// ends ~15 mm out (a cephalo-auricular angle of ~25 degrees).
pub(super) const EAR_FLARE: f64 = 0.45;
/// The wall that closes the ear to the scalp ends this far inside the ear's root plane,
/// mm (hidden inside the head).
pub(super) const EAR_ROOT_INSET_MM: f64 = 6.0;
/// The lobe is this much narrower than the ear's top (fraction of the width).
pub(super) const EAR_LOBE_NARROWING: f64 = 0.3;
/// Helix rim: height (mm), radial position and width (fractions of the outline's radius).
pub(super) const HELIX: [f64; 3] = [3.5, 0.88, 0.09];
/// Antihelix ridge: height (mm), radial position and width.
pub(super) const ANTIHELIX: [f64; 3] = [2.2, 0.58, 0.1];
/// Concha: depth (mm), centre (mm behind the front edge, mm above the ear's centre) and
/// radius (mm).
pub(super) const CONCHA: [f64; 4] = [4.0, 12.0, -4.0, 8.0];
/// Tragus: height (mm), centre (behind the front edge, above the centre) and radius (mm).
pub(super) const TRAGUS: [f64; 4] = [3.5, 2.5, -7.0, 3.5];
/// Where the helix runs round the outline: from the front of the top (angle from the
/// top, towards the back, degrees) to just above the lobe.
pub(super) const HELIX_ARC_DEG: [f64; 2] = [-60.0, 150.0];
/// Grid of the ear's height field: rings out from the centre and segments round it.
/// 8 x 28 gives ~500 triangles per ear, enough for the rim's curve at portrait scale.
pub(super) const EAR_RINGS: usize = 8;
pub(super) const EAR_SEGMENTS: usize = 28;
/// Darkening per mm of hollow (the concha and behind the rim get less light than the open
/// surface: a cheap ambient occlusion), and the wall's darkening (it faces the head).
pub(super) const EAR_OCCLUSION_PER_MM: f64 = 0.05;
pub(super) const EAR_WALL_SHADE: f64 = 0.75;

pub(super) fn gauss(d: f64, width: f64) -> f64 {
    (-(d / width).powi(2)).exp()
}

/// The ear's surface height (mm, out from the flared root plane) at outline fraction `rho`
/// and angle `theta` (radians from the top towards the back), with `(u, v)` the point's mm
/// behind the front edge and above the centre.
pub(super) fn ear_height(rho: f64, theta: f64, u: f64, v: f64) -> f64 {
    let deg = theta.to_degrees();
    // The helix fades in and out at the ends of its arc (over 30 degrees).
    let along =
        smoothstep((deg - HELIX_ARC_DEG[0]) / 30.0) * smoothstep((HELIX_ARC_DEG[1] - deg) / 30.0);
    let helix = HELIX[0] * gauss(rho - HELIX[1], HELIX[2]) * along;
    // The antihelix runs over the upper back only (its crura meet under the helix's top).
    let anti = ANTIHELIX[0]
        * gauss(rho - ANTIHELIX[1], ANTIHELIX[2])
        * smoothstep((deg + 10.0) / 30.0)
        * smoothstep((140.0 - deg) / 30.0);
    let concha = -CONCHA[0]
        * gauss(
            ((u - CONCHA[1]).powi(2) + (v - CONCHA[2]).powi(2)).sqrt(),
            CONCHA[3],
        );
    let tragus = TRAGUS[0]
        * gauss(
            ((u - TRAGUS[1]).powi(2) + (v - TRAGUS[2]).powi(2)).sqrt(),
            TRAGUS[3],
        );
    // The rim rolls over at the very edge.
    let roll = -2.0 * smoothstep((rho - 0.94) / 0.06);
    helix + anti + concha + tragus + roll
}

/// One ear in the generic frame, coloured from `ear_colour`.
pub fn ear(side: EarSide, ear_colour: [u8; 3]) -> HeadPart {
    let tilt = EAR_TILT_DEG.to_radians();
    // In-plane axes (the ear's plane is the head's side, x = const): up leans back.
    let up = Vector3::new(0.0, tilt.cos(), -tilt.sin());
    let back = Vector3::new(0.0, -tilt.sin(), -tilt.cos());
    let centre = Vector3::from(EAR_CENTRE);
    let (half_w, half_l) = (EAR_WIDTH_MM / 2.0, EAR_LENGTH_MM / 2.0);
    let place = |u: f64, v: f64, out: f64| {
        // u is measured from the front edge; the centre is half a width behind it.
        centre + back * (u - half_w) + up * v + Vector3::new(out, 0.0, 0.0)
    };
    let mut part = HeadPart::default();
    let mut push = |p: Vector3<f64>, c: [u8; 3]| {
        part.positions.push(p);
        part.colours.push(c);
    };
    let shade = |h: f64| 1.0 + EAR_OCCLUSION_PER_MM * h.min(0.0);
    // Centre vertex, then rings, then the wall's root ring.
    let h0 = ear_height(0.0, 0.0, half_w, 0.0);
    push(
        place(half_w, 0.0, EAR_FLARE * half_w + h0),
        tint(ear_colour, [shade(h0); 3]),
    );
    let mut outline = Vec::with_capacity(EAR_SEGMENTS);
    for r in 1..=EAR_RINGS {
        let rho = r as f64 / EAR_RINGS as f64;
        for s in 0..EAR_SEGMENTS {
            let theta = std::f64::consts::TAU * s as f64 / EAR_SEGMENTS as f64;
            let lower = (-theta.cos()).max(0.0);
            let width = half_w * (1.0 - EAR_LOBE_NARROWING * lower * lower);
            let (x, v) = (rho * width * theta.sin(), rho * half_l * theta.cos());
            let u = half_w + x;
            // Angles past 180 degrees are the front half: map to (-180, 0].
            let signed = if theta > std::f64::consts::PI {
                theta - std::f64::consts::TAU
            } else {
                theta
            };
            let h = ear_height(rho, signed, u, v);
            push(
                place(u, v, EAR_FLARE * u + h),
                tint(ear_colour, [shade(h); 3]),
            );
            if r == EAR_RINGS {
                outline.push((u, v));
            }
        }
    }
    for &(u, v) in &outline {
        push(
            place(u, v, -EAR_ROOT_INSET_MM),
            tint(ear_colour, [EAR_WALL_SHADE; 3]),
        );
    }
    part.triangles = ear_triangles();
    orient_outwards(&mut part, Vector3::new(1.0, 0.0, 0.0));
    if side == EarSide::Right {
        mirror(&mut part);
    }
    part
}

/// The ear's triangles over its vertices (the centre, [`EAR_RINGS`] rings of
/// [`EAR_SEGMENTS`], then the wall's root ring), wound so that the outer face's normal
/// points away from the head for the left ear.
pub(super) fn ear_triangles() -> Vec<[u32; 3]> {
    let ring = |r: usize, s: usize| (1 + (r - 1) * EAR_SEGMENTS + s % EAR_SEGMENTS) as u32;
    let mut tris = Vec::new();
    for s in 0..EAR_SEGMENTS {
        // Wound so that the outer face's normal points away from the head (+x, left ear).
        tris.push([0, ring(1, s), ring(1, s + 1)]);
        for r in 1..EAR_RINGS {
            let (a, b, c, d) = (
                ring(r, s),
                ring(r, s + 1),
                ring(r + 1, s),
                ring(r + 1, s + 1),
            );
            tris.push([a, c, b]);
            tris.push([b, c, d]);
        }
        let (a, b) = (ring(EAR_RINGS, s), ring(EAR_RINGS, s + 1));
        let (c, d) = (ring(EAR_RINGS + 1, s), ring(EAR_RINGS + 1, s + 1));
        tris.push([a, c, b]);
        tris.push([b, c, d]);
    }
    tris
}

/// The left ear mirrored to the right (x negated), its winding turned back.
pub(super) fn mirror(part: &mut HeadPart) {
    for p in &mut part.positions {
        p.x = -p.x;
    }
    // The mirror turns the winding inside out: turn it back.
    for t in &mut part.triangles {
        t.swap(1, 2);
    }
}
