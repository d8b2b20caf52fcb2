//! The parameter domain `(s, y)` of the half face and its curve geometry: the arc-length
//! map from the angle round the head to `s`, the point set under construction, the outline
//! loop, and point-in-polygon and distance tests.

use super::anatomy::{self, Anatomy};
use crate::landmarks::scheme::LandmarkId;
use std::collections::BTreeMap;
use std::f64::consts::FRAC_PI_2;

/// The height whose cross-section's arc length is the domain's s coordinate: mid-face,
/// so that triangles well shaped in the domain stay well shaped on the surface there (and
/// nearly so above and below), from the front round to the back edge.
const ARC_REFERENCE_Y: f64 = anatomy::Y_SUBNASALE;
/// Number of steps of the arc-length table over [0, PHI_MAX] (0.01 degree each).
const ARC_STEPS: usize = 9500;

/// The domain's arc coordinate s as a function of the angle phi: the arc length of the
/// reference cross-section, tabulated (trapezoid rule) and interpolated linearly both ways.
pub(super) struct ArcMap {
    step: f64,
    s: Vec<f64>,
}

impl ArcMap {
    pub(super) fn new(anatomy: &Anatomy) -> ArcMap {
        let step = anatomy::PHI_MAX / ARC_STEPS as f64;
        let mut s = vec![0.0; ARC_STEPS + 1];
        for i in 1..=ARC_STEPS {
            let (a, b) = ((i - 1) as f64 * step, i as f64 * step);
            let speed =
                anatomy.base_speed(a, ARC_REFERENCE_Y) + anatomy.base_speed(b, ARC_REFERENCE_Y);
            s[i] = s[i - 1] + 0.5 * step * speed;
        }
        ArcMap { step, s }
    }

    /// s at angle phi in [0, PHI_MAX].
    pub(super) fn s(&self, phi: f64) -> f64 {
        let t = (phi / self.step).clamp(0.0, ARC_STEPS as f64);
        let i = (t.floor() as usize).min(ARC_STEPS - 1);
        let f = t - i as f64;
        self.s[i] + f * (self.s[i + 1] - self.s[i])
    }

    /// The angle phi at arc coordinate s in [0, s(PHI_MAX)].
    pub(super) fn phi(&self, s: f64) -> f64 {
        let s = s.clamp(0.0, self.s[ARC_STEPS]);
        let i = self.s.partition_point(|&v| v <= s).clamp(1, ARC_STEPS) - 1;
        let f = (s - self.s[i]) / (self.s[i + 1] - self.s[i]);
        (i as f64 + f) * self.step
    }

    /// The largest s: the mask's back edge.
    pub(super) fn s_max(&self) -> f64 {
        self.s[ARC_STEPS]
    }
}

/// What a point of the half-face point set is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum Kind {
    /// On the midline, s = 0: its own mirror.
    Midline,
    /// On the outline (not the midline).
    Outline,
    /// On a lid margin: the eye opening's edge.
    LidMargin,
    /// A feature curve or landmark point that grid points keep clear of.
    Feature,
    /// A point of the lip line between the stomion and the cheilion (a feature point too):
    /// the seam along which the lips part.
    LipLine,
    /// A grid point.
    Grid,
}

/// A point of the half face in the parameter domain.
#[derive(Clone, Copy, Debug)]
pub(super) struct DomainPoint {
    pub(super) s: f64,
    pub(super) y: f64,
    pub(super) kind: Kind,
}

/// The half-face point set under construction, with the landmark indices.
pub(super) struct PointSet {
    pub(super) points: Vec<DomainPoint>,
    pub(super) landmarks: BTreeMap<LandmarkId, usize>,
}

impl PointSet {
    pub(super) fn push(&mut self, s: f64, y: f64, kind: Kind) -> usize {
        self.points.push(DomainPoint { s, y, kind });
        self.points.len() - 1
    }

    pub(super) fn landmark(&mut self, id: LandmarkId, s: f64, y: f64, kind: Kind) {
        let i = self.push(s, y, kind);
        self.landmarks.insert(id, i);
    }
}

/// Frontal (x, y) to the domain's s.
pub(super) fn s_of(anatomy: &Anatomy, arc: &ArcMap, x: f64, y: f64) -> f64 {
    arc.s(anatomy.phi_of(x, y))
}

/// A deterministic pseudo-random number in [-1, 1] from two integers (a hash, no state).
pub(super) fn jitter(i: i64, j: i64) -> f64 {
    let mut h = (i as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15)
        ^ (j as u64).wrapping_mul(0xC2B2_AE3D_27D4_EB4F);
    h ^= h >> 31;
    h = h.wrapping_mul(0xBF58_476D_1CE4_E5B9);
    h ^= h >> 29;
    (h % 2_000_001) as f64 / 1_000_000.0 - 1.0
}

/// The extreme point of a 1D function on [lo, hi] by fine sampling: `sign` +1 for the
/// maximum, -1 for the minimum.
pub(super) fn extreme(lo: f64, hi: f64, sign: f64, f: impl Fn(f64) -> f64) -> f64 {
    const STEPS: usize = 4000;
    let mut best = lo;
    for i in 0..=STEPS {
        let t = lo + (hi - lo) * i as f64 / STEPS as f64;
        if sign * f(t) > sign * f(best) {
            best = t;
        }
    }
    best
}

/// Samples a curve given on [0, 1] at about `spacing` arc length (measured in the frontal
/// plane), returning the interior parameters (ends excluded).
pub(super) fn curve_params(spacing: f64, f: impl Fn(f64) -> [f64; 2]) -> Vec<f64> {
    const FINE: usize = 2000;
    let pts: Vec<[f64; 2]> = (0..=FINE).map(|i| f(i as f64 / FINE as f64)).collect();
    let mut arc = vec![0.0; FINE + 1];
    for i in 1..=FINE {
        arc[i] = arc[i - 1] + (pts[i][0] - pts[i - 1][0]).hypot(pts[i][1] - pts[i - 1][1]);
    }
    let total = arc[FINE];
    let n = (total / spacing).ceil().max(1.0) as usize;
    (1..n)
        .map(|k| {
            let target = total * k as f64 / n as f64;
            let i = arc.partition_point(|&a| a < target).min(FINE);
            i as f64 / FINE as f64
        })
        .collect()
}

/// The outline loop in the domain, counter-clockwise from the menton along the jaw, up the
/// back edge and along the hairline to the midline's top, sampled at about `spacing`. Also
/// returns the indices (into the loop) of the gonion and jaw_mid points.
pub(super) fn outline_loop(
    anatomy: &Anatomy,
    arc: &ArcMap,
    spacing: f64,
) -> (Vec<[f64; 2]>, usize, usize) {
    // jaw_mid: halfway along the frontal outline from menton to gonion.
    let jaw = |phi: f64| {
        let y = Anatomy::bottom_y(phi);
        [anatomy.half_width(y) * phi.sin(), y]
    };
    let phis: Vec<f64> = (0..=2000).map(|i| FRAC_PI_2 * i as f64 / 2000.0).collect();
    let mut jaw_arc = vec![0.0];
    for w in phis.windows(2) {
        let (a, b) = (jaw(w[0]), jaw(w[1]));
        jaw_arc.push(jaw_arc[jaw_arc.len() - 1] + (a[0] - b[0]).hypot(a[1] - b[1]));
    }
    let half = jaw_arc[jaw_arc.len() - 1] / 2.0;
    let phi_jm = phis[jaw_arc.partition_point(|&a| a < half)];

    let dom = |phi: f64, y: f64| [arc.s(phi), y];
    let mut loop_pts = Vec::new();
    let segment = |loop_pts: &mut Vec<[f64; 2]>, f: &dyn Fn(f64) -> [f64; 2]| {
        let n_fine = 400;
        let fine: Vec<[f64; 2]> = (0..=n_fine).map(|i| f(i as f64 / n_fine as f64)).collect();
        let len: f64 = fine
            .windows(2)
            .map(|w| (w[0][0] - w[1][0]).hypot(w[0][1] - w[1][1]))
            .sum();
        let n = (len / spacing).ceil().max(1.0) as usize;
        for k in 0..n {
            loop_pts.push(f(k as f64 / n as f64));
        }
    };
    let pm = anatomy::PHI_MAX;
    let bottom = |a: f64, b: f64| {
        move |t: f64| {
            let phi = a + t * (b - a);
            dom(phi, Anatomy::bottom_y(phi))
        }
    };
    segment(&mut loop_pts, &bottom(0.0, phi_jm));
    let jaw_mid = loop_pts.len();
    segment(&mut loop_pts, &bottom(phi_jm, FRAC_PI_2));
    let gonion = loop_pts.len();
    segment(&mut loop_pts, &bottom(FRAC_PI_2, pm));
    let (y0, y1) = (Anatomy::bottom_y(pm), Anatomy::top_y(pm));
    segment(&mut loop_pts, &|t: f64| dom(pm, y0 + t * (y1 - y0)));
    segment(&mut loop_pts, &|t: f64| {
        let phi = pm * (1.0 - t);
        dom(phi, Anatomy::top_y(phi))
    });
    loop_pts.push(dom(0.0, Anatomy::top_y(0.0)));
    (loop_pts, gonion, jaw_mid)
}

/// True when (s, y) lies inside the closed polygon `poly` (even-odd rule).
pub(super) fn inside(poly: &[[f64; 2]], s: f64, y: f64) -> bool {
    let mut c = false;
    let n = poly.len();
    for i in 0..n {
        let (a, b) = (poly[i], poly[(i + 1) % n]);
        if (a[1] > y) != (b[1] > y) && s < a[0] + (y - a[1]) / (b[1] - a[1]) * (b[0] - a[0]) {
            c = !c;
        }
    }
    c
}

/// Distance from (s, y) to the polyline `poly` (closed when `closed`).
pub(super) fn distance_to(poly: &[[f64; 2]], closed: bool, s: f64, y: f64) -> f64 {
    let n = poly.len();
    let segs = if closed { n } else { n - 1 };
    let mut best = f64::MAX;
    for i in 0..segs {
        let (a, b) = (poly[i], poly[(i + 1) % n]);
        let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
        let len2 = dx * dx + dy * dy;
        let t = if len2 > 0.0 {
            (((s - a[0]) * dx + (y - a[1]) * dy) / len2).clamp(0.0, 1.0)
        } else {
            0.0
        };
        best = best.min((s - a[0] - t * dx).hypot(y - a[1] - t * dy));
    }
    best
}
