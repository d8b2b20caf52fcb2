//! facefit's generic face: a facemask in the spirit of Waters' SimpleFace (forehead to chin,
//! back to in front of the ears, no back of the head), built here from anthropometric
//! proportions rather than copied, with two eye openings, eyeball spheres, 35 landmark
//! vertices and SimpleFace's 18 muscles placed on the same anatomy.
//!
//! Construction, deterministic from the constants in [`anatomy`]:
//! 1. A parameter domain `(s, y)`, `s` the arc length round a mid-face cross-section at
//!    the angle `phi` of [`anatomy::Anatomy::point`], covering the subject's left half (s >= 0): the outline is
//!    the hairline on top, the mask's back edge in front of the ear, and the jaw line below.
//! 2. Points in it: the midline, the outline, the lid margins (with two rings around each
//!    eye), the vermilion borders and the lip line, the alar crease, the landmarks, and a
//!    jittered hexagonal grid, finer over eyes, nose and mouth.
//! 3. A Delaunay triangulation ([`delaunay`]) of those points together with their mirror
//!    images and a ring of ghost points outside the outline. Kept points stay clear of the
//!    midline, the outline and the lid margins by more than half the spacing along them, so
//!    those lines come out as chains of mesh edges; triangles that touch a mirror or ghost
//!    point, or lie inside the eye opening, are dropped.
//! 4. Every point is lifted to 3D by the analytic surface; the half is mirrored to the
//!    right (midline vertices shared), so the model is exactly symmetric.
//!
//! The pupils are not on the mask: each `*.pupil` landmark is an isolated vertex (in no
//! triangle) at its eyeball's front pole, where the pupil projects with the eyes looking
//! straight ahead. The fitter moves it like any other feature vertex, and the eyeball's
//! centre follows it.
//!
//! The shipped `data/generic_model.json` is exactly this generator's output (a test checks
//! it byte for byte; `REGENERATE=1 cargo test --lib model::generic` rewrites it).

pub mod anatomy;
pub mod delaunay;
pub mod muscles;

use crate::error::{Error, Result};
use crate::geometry::{ModelPoint, Side};
use crate::landmarks::scheme::{LandmarkId, Lateral, Midline};
use crate::model::{Eye, FaceModel, LandmarkVertex, Region, MODEL_FORMAT, MODEL_VERSION};
use anatomy::{Anatomy, Lid};
use std::collections::BTreeMap;
use std::f64::consts::FRAC_PI_2;
use std::path::Path;

/// The shipped generic model, compiled in.
pub const BUNDLED_GENERIC_JSON: &str = include_str!("../../data/generic_model.json");
/// The name under which errors about the bundled model are reported.
pub const BUNDLED_GENERIC_PATH: &str = "data/generic_model.json";

/// The height whose cross-section's arc length is the domain's s coordinate: mid-face,
/// so that triangles well shaped in the domain stay well shaped on the surface there (and
/// nearly so above and below), from the front round to the back edge.
const ARC_REFERENCE_Y: f64 = anatomy::Y_SUBNASALE;
/// Number of steps of the arc-length table over [0, PHI_MAX] (0.01 degree each).
const ARC_STEPS: usize = 9500;

/// The domain's arc coordinate s as a function of the angle phi: the arc length of the
/// reference cross-section, tabulated (trapezoid rule) and interpolated linearly both ways.
struct ArcMap {
    step: f64,
    s: Vec<f64>,
}

impl ArcMap {
    fn new(anatomy: &Anatomy) -> ArcMap {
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
    fn s(&self, phi: f64) -> f64 {
        let t = (phi / self.step).clamp(0.0, ARC_STEPS as f64);
        let i = (t.floor() as usize).min(ARC_STEPS - 1);
        let f = t - i as f64;
        self.s[i] + f * (self.s[i + 1] - self.s[i])
    }

    /// The angle phi at arc coordinate s in [0, s(PHI_MAX)].
    fn phi(&self, s: f64) -> f64 {
        let s = s.clamp(0.0, self.s[ARC_STEPS]);
        let i = self.s.partition_point(|&v| v <= s).clamp(1, ARC_STEPS) - 1;
        let f = (s - self.s[i]) / (self.s[i + 1] - self.s[i]);
        (i as f64 + f) * self.step
    }

    /// The largest s: the mask's back edge.
    fn s_max(&self) -> f64 {
        self.s[ARC_STEPS]
    }
}
/// Coordinates are rounded to 1 / this (0.1 um) so the shipped JSON is short and parses
/// back exactly (short decimals are exact in serde_json's fast path); the rounding is
/// symmetric, so mirror images stay exact mirrors.
const COORDINATE_STEPS_PER_MM: f64 = 1e4;
/// Texture coordinates are rounded to 1 / this.
const UV_STEPS: f64 = 1e6;
/// Margin left free at the texture atlas's borders, as a fraction of its size.
const UV_MARGIN: f64 = 0.03;
/// Relative size of the deterministic jitter that breaks the grid's cocircular ties.
const GRID_JITTER: f64 = 0.02;
/// Outline points are spaced at this fraction of the coarse grid spacing.
const OUTLINE_SPACING: f64 = 0.75;
/// Grid points keep this fraction of the coarse spacing away from the outline: more than
/// half the outline's spacing, so each outline edge has an empty diametral circle and is
/// therefore a Delaunay edge.
const OUTLINE_CLEARANCE: f64 = 0.5;
/// Ghost points sit this fraction of the coarse spacing outside the outline (again more
/// than half the outline's spacing).
const GHOST_OFFSET: f64 = 0.6;
/// Non-midline points keep this fraction of the largest midline gap away from the midline
/// (more than half: the same diametral-circle argument, across the mirror plane).
const MIDLINE_CLEARANCE: f64 = 0.55;
/// Midline samples closer than this fraction of their spacing to a midline landmark are
/// dropped in its favour.
const MIDLINE_MERGE: f64 = 0.45;
/// Grid points closer than this fraction of their spacing to a feature point are dropped.
const GRID_CROWDING: f64 = 0.6;
/// Grid points keep at least this far from the lid margin, mm (capped at 0.6 spacing).
const LID_CLEARANCE: f64 = 1.5;
/// Rings of points around each lid margin, (offset from the margin, spacing along it), mm:
/// the lid margin's thickness, then the lid crease above and the lid-cheek junction below.
const EYE_RINGS: [(f64, f64); 2] = [(2.4, 2.6), (6.0, 3.6)];
/// The rings are pushed this much further vertically than horizontally, so they follow the
/// lids rather than crowd the canthi.
const EYE_RING_VERTICAL: f64 = 1.3;
/// A ring of points around the lips (half-width beyond the cheilion, half-height, height
/// of its centre above the stomion, spacing), mm, so the vermilion's edge is sharp.
const LIP_RING: [f64; 4] = [4.0, 14.0, 1.0, 3.0];
/// Points on the alar crease.
const CREASE_POINTS: usize = 12;
/// The finer grid's zone around the eye: half-width, half-height and lift of its centre
/// above the pupil, mm (covers lids, brow and the upper cheek).
const FINE_EYE_ZONE: [f64; 3] = [26.0, 19.0, 3.0];
/// The finer grid's central zone: half-width (covers nose, mouth and chin to beyond the
/// cheilion), bottom above the menton and top above the nasion, mm.
const FINE_CENTRE_ZONE: [f64; 3] = [34.0, 5.0, 4.0];

/// The mesh generator's tunables.
#[derive(Clone, Debug, PartialEq)]
pub struct GenericConfig {
    /// Grid spacing over forehead, cheeks, jaw and sides, mm (default 9.0: with the finer
    /// areas this gives about 740 vertices per half face).
    pub coarse_spacing: f64,
    /// Grid spacing over the eyes, nose, mouth and chin, mm (default 3.8: several rows
    /// across each lip and across the nose's side wall).
    pub fine_spacing: f64,
    /// Spacing of the points along the midline, mm (default 3.0; all other points keep more
    /// than half of the largest midline gap away from it).
    pub midline_spacing: f64,
    /// Spacing of the points along the lid margins, mm (default 1.8: 18 per lid).
    pub lid_spacing: f64,
    /// Spacing of the points along the lip curves, mm (default 2.4).
    pub lip_spacing: f64,
}

impl Default for GenericConfig {
    fn default() -> Self {
        GenericConfig {
            coarse_spacing: 9.0,
            fine_spacing: 3.8,
            midline_spacing: 3.0,
            lid_spacing: 1.8,
            lip_spacing: 2.4,
        }
    }
}

/// What a point of the half-face point set is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Kind {
    /// On the midline, s = 0: its own mirror.
    Midline,
    /// On the outline (not the midline).
    Outline,
    /// On a lid margin: the eye opening's edge.
    LidMargin,
    /// A feature curve or landmark point that grid points keep clear of.
    Feature,
    /// A grid point.
    Grid,
}

/// A point of the half face in the parameter domain.
#[derive(Clone, Copy, Debug)]
struct DomainPoint {
    s: f64,
    y: f64,
    kind: Kind,
}

/// The half-face point set under construction, with the landmark indices.
struct PointSet {
    points: Vec<DomainPoint>,
    landmarks: BTreeMap<LandmarkId, usize>,
}

impl PointSet {
    fn push(&mut self, s: f64, y: f64, kind: Kind) -> usize {
        self.points.push(DomainPoint { s, y, kind });
        self.points.len() - 1
    }

    fn landmark(&mut self, id: LandmarkId, s: f64, y: f64, kind: Kind) {
        let i = self.push(s, y, kind);
        self.landmarks.insert(id, i);
    }
}

/// Frontal (x, y) to the domain's s.
fn s_of(anatomy: &Anatomy, arc: &ArcMap, x: f64, y: f64) -> f64 {
    arc.s(anatomy.phi_of(x, y))
}

/// A deterministic pseudo-random number in [-1, 1] from two integers (a hash, no state).
fn jitter(i: i64, j: i64) -> f64 {
    let mut h = (i as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15)
        ^ (j as u64).wrapping_mul(0xC2B2_AE3D_27D4_EB4F);
    h ^= h >> 31;
    h = h.wrapping_mul(0xBF58_476D_1CE4_E5B9);
    h ^= h >> 29;
    (h % 2_000_001) as f64 / 1_000_000.0 - 1.0
}

/// The extreme point of a 1D function on [lo, hi] by fine sampling: `sign` +1 for the
/// maximum, -1 for the minimum.
fn extreme(lo: f64, hi: f64, sign: f64, f: impl Fn(f64) -> f64) -> f64 {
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
fn curve_params(spacing: f64, f: impl Fn(f64) -> [f64; 2]) -> Vec<f64> {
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
fn outline_loop(anatomy: &Anatomy, arc: &ArcMap, spacing: f64) -> (Vec<[f64; 2]>, usize, usize) {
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
fn inside(poly: &[[f64; 2]], s: f64, y: f64) -> bool {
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
fn distance_to(poly: &[[f64; 2]], closed: bool, s: f64, y: f64) -> f64 {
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

/// The half-face mesh in the domain: points, triangles (counter-clockwise) and landmarks.
struct HalfMesh {
    points: Vec<DomainPoint>,
    triangles: Vec<[usize; 3]>,
    landmarks: BTreeMap<LandmarkId, usize>,
}

/// Builds the half face's point set and triangulates it.
fn half_mesh(anatomy: &Anatomy, arc: &ArcMap, cfg: &GenericConfig) -> HalfMesh {
    let mut ps = PointSet {
        points: Vec::new(),
        landmarks: BTreeMap::new(),
    };
    let left = |l: Lateral| LandmarkId::Lateral(Side::Left, l);
    let mid = LandmarkId::Midline;

    // --- The midline, with its landmarks at the profile's extremes and given heights. The
    // search windows sit a few mm around the intended heights: wide enough to hold the
    // extreme, narrow enough to exclude the neighbouring feature's.
    let profile = |y: f64| anatomy.point(0.0, y).z();
    let y_glabella = extreme(
        anatomy::Y_NASION + 4.0,
        anatomy::Y_GLABELLA + 8.0,
        1.0,
        profile,
    );
    let y_nasion = extreme(anatomy::Y_NASION - 6.0, y_glabella - 2.0, -1.0, profile);
    let y_pronasale = extreme(anatomy::Y_SUBNASALE, anatomy::Y_NASION - 10.0, 1.0, profile);
    let y_pogonion = extreme(
        anatomy::Y_MENTON + 4.0,
        anatomy::Y_LABRALE_INFERIUS - 10.0,
        1.0,
        profile,
    );
    let midline_marks = [
        (Midline::Glabella, y_glabella),
        (Midline::Nasion, y_nasion),
        (Midline::Pronasale, y_pronasale),
        (Midline::Subnasale, anatomy::Y_SUBNASALE),
        (Midline::LabraleSuperius, anatomy::Y_LABRALE_SUPERIUS),
        (Midline::Stomion, anatomy::Y_STOMION),
        (Midline::LabraleInferius, anatomy::Y_LABRALE_INFERIUS),
        (Midline::Pogonion, y_pogonion),
        (Midline::Menton, anatomy::Y_MENTON),
    ];
    for (m, y) in midline_marks {
        ps.landmark(mid(m), 0.0, y, Kind::Midline);
    }
    let top = Anatomy::top_y(0.0);
    let n_mid = ((top - anatomy::Y_MENTON) / cfg.midline_spacing).ceil() as usize;
    for k in 1..=n_mid {
        let y = anatomy::Y_MENTON + (top - anatomy::Y_MENTON) * k as f64 / n_mid as f64;
        let near_mark = midline_marks
            .iter()
            .any(|&(_, ym)| (ym - y).abs() < MIDLINE_MERGE * cfg.midline_spacing);
        if !near_mark {
            ps.push(0.0, y, Kind::Midline);
        }
    }
    let mut mid_ys: Vec<f64> = ps.points.iter().map(|p| p.y).collect();
    mid_ys.sort_by(f64::total_cmp);
    let max_gap = mid_ys.windows(2).map(|w| w[1] - w[0]).fold(0.0, f64::max);
    // Other points must stay further than half the largest gap from the midline.
    let s_min = MIDLINE_CLEARANCE * max_gap;

    // --- The outline (its first point, the menton, is already on the midline; its last,
    // the hairline's midline point, is the top midline sample).
    let (outline, gonion_k, jaw_mid_k) =
        outline_loop(anatomy, arc, OUTLINE_SPACING * cfg.coarse_spacing);
    for (k, p) in outline.iter().enumerate().take(outline.len() - 1).skip(1) {
        let i = ps.push(p[0], p[1], Kind::Outline);
        if k == gonion_k {
            ps.landmarks.insert(left(Lateral::Gonion), i);
        } else if k == jaw_mid_k {
            ps.landmarks.insert(left(Lateral::JawMid), i);
        }
    }

    // --- The eye: lid margins (the opening's edge), then two rings around it.
    let t_ps = anatomy::lid_extreme(Lid::Upper);
    let t_pi = anatomy::lid_extreme(Lid::Lower);
    let to_dom = |p: [f64; 2]| [s_of(anatomy, arc, p[0], p[1]), p[1]];
    let en = anatomy::lid_margin(Lid::Upper, 0.0);
    let ex = anatomy::lid_margin(Lid::Upper, 1.0);
    let mut eye_poly: Vec<[f64; 2]> = Vec::new();
    let d_en = to_dom(en);
    ps.landmark(
        left(Lateral::Endocanthion),
        d_en[0],
        d_en[1],
        Kind::LidMargin,
    );
    eye_poly.push(d_en);
    for (lid, t_extreme, id) in [
        (Lid::Upper, t_ps, Lateral::PalpebraleSuperius),
        (Lid::Lower, t_pi, Lateral::PalpebraleInferius),
    ] {
        let mut ts = curve_params(cfg.lid_spacing, |t| anatomy::lid_margin(lid, t));
        // Make room for the extreme point: drop samples within 40 % of a spacing of it.
        ts.retain(|&t| (t - t_extreme).abs() > 0.4 * cfg.lid_spacing / (ex[0] - en[0]));
        ts.push(t_extreme);
        ts.sort_by(f64::total_cmp);
        if lid == Lid::Lower {
            ts.reverse();
        }
        for t in ts {
            let d = to_dom(anatomy::lid_margin(lid, t));
            let i = ps.push(d[0], d[1], Kind::LidMargin);
            if t == t_extreme {
                ps.landmarks.insert(left(id), i);
            }
            eye_poly.push(d);
        }
        if lid == Lid::Upper {
            let d_ex = to_dom(ex);
            ps.landmark(
                left(Lateral::Exocanthion),
                d_ex[0],
                d_ex[1],
                Kind::LidMargin,
            );
            eye_poly.push(d_ex);
        }
    }
    // Upper-lid points went en -> ex, lower-lid points ex -> en: a closed loop.
    let pupil = anatomy::pupil_xy();
    for (offset, spacing) in EYE_RINGS {
        for lid in [Lid::Upper, Lid::Lower] {
            let ring = |t: f64| {
                let p = anatomy::lid_margin(lid, t);
                let (dx, dy) = (p[0] - pupil[0], p[1] - pupil[1]);
                let r = dx.hypot(dy);
                [
                    p[0] + offset * dx / r,
                    p[1] + EYE_RING_VERTICAL * offset * dy / r,
                ]
            };
            let mut ts = curve_params(spacing, ring);
            if lid == Lid::Upper {
                ts.insert(0, 0.0);
                ts.push(1.0);
            }
            for t in ts {
                let d = to_dom(ring(t));
                ps.push(d[0], d[1], Kind::Feature);
            }
        }
    }

    // --- Lips: the upper vermilion border, the lip line and the lower border, meeting at
    // the cheilion.
    let xc = anatomy::CH_CH / 2.0;
    let ch = to_dom([xc, anatomy::Y_CHEILION]);
    ps.landmark(left(Lateral::Cheilion), ch[0], ch[1], Kind::Feature);
    for curve in [
        anatomy::upper_border_y as fn(f64) -> f64,
        anatomy::lip_line_y,
        anatomy::lower_border_y,
    ] {
        for t in curve_params(cfg.lip_spacing, |t| [t * xc, curve(t * xc)]) {
            let d = to_dom([t * xc, curve(t * xc)]);
            ps.push(d[0], d[1], Kind::Feature);
        }
    }
    // A ring just outside the lips, so the vermilion's edge is sharp.
    let [ring_dx, ring_half_h, ring_lift, ring_spacing] = LIP_RING;
    let lip_ring = |t: f64| {
        let a = std::f64::consts::PI * (t - 0.5);
        [
            (xc + ring_dx) * a.cos(),
            anatomy::Y_STOMION + ring_lift + ring_half_h * a.sin(),
        ]
    };
    for t in curve_params(ring_spacing, lip_ring) {
        let d = to_dom(lip_ring(t));
        ps.push(d[0], d[1], Kind::Feature);
    }

    // --- Nose: the alar crease around the ala, alare its most lateral point.
    let (rx, ry) = anatomy::ALA_RADII;
    let (acx, acy) = (anatomy::AL_AL / 2.0 - rx, anatomy::Y_ALARE);
    let al = to_dom([anatomy::AL_AL / 2.0, acy]);
    ps.landmark(left(Lateral::Alare), al[0], al[1], Kind::Feature);
    for k in 1..CREASE_POINTS {
        let a = std::f64::consts::TAU * k as f64 / CREASE_POINTS as f64;
        let d = to_dom([acx + rx * a.cos(), acy + ry * a.sin()]);
        ps.push(d[0], d[1], Kind::Feature);
    }

    // --- Brows and cheekbone.
    for (id, p) in [
        (Lateral::BrowInner, anatomy::BROW_INNER),
        (Lateral::BrowPeak, anatomy::BROW_PEAK),
        (Lateral::BrowOuter, anatomy::BROW_OUTER),
    ] {
        let d = to_dom(p);
        ps.landmark(left(id), d[0], d[1], Kind::Feature);
    }
    ps.landmark(
        left(Lateral::Zygion),
        arc.s(FRAC_PI_2),
        anatomy::Y_ZYGION,
        Kind::Feature,
    );

    // Feature points too close to the midline would break its edge chain: drop them
    // (they are all near-midline lip samples, never landmarks).
    let landmark_set: Vec<usize> = ps.landmarks.values().copied().collect();
    let keep: Vec<bool> = ps
        .points
        .iter()
        .enumerate()
        .map(|(i, p)| p.kind == Kind::Midline || p.s >= s_min || landmark_set.contains(&i))
        .collect();
    let features: Vec<DomainPoint> = ps.points.clone();

    // --- The grid: hexagonal rows, finer over eyes, nose and mouth.
    let fine_at = |s: f64, y: f64| {
        let x = anatomy.half_width(y) * arc.phi(s).min(FRAC_PI_2).sin();
        let [ew, eh, elift] = FINE_EYE_ZONE;
        let eye = ((x - pupil[0]) / ew).powi(2) + ((y - pupil[1] - elift) / eh).powi(2) < 1.0;
        let [cw, cbottom, ctop] = FINE_CENTRE_ZONE;
        let centre = x < cw && y > anatomy::Y_MENTON + cbottom && y < anatomy::Y_NASION + ctop;
        eye || centre
    };
    let mut grid = Vec::new();
    let s_max = arc.s_max();
    for (h, want_fine) in [(cfg.coarse_spacing, false), (cfg.fine_spacing, true)] {
        let row_h = h * 3f64.sqrt() / 2.0;
        let rows = ((top - anatomy::Y_MENTON) / row_h).ceil() as i64 + 1;
        let cols = (s_max / h).ceil() as i64 + 1;
        for j in 0..rows {
            for i in 0..=cols {
                let s0 = (i as f64 + 0.5 * (j % 2) as f64) * h;
                let y0 = anatomy::Y_MENTON + j as f64 * row_h;
                let tag = if want_fine { 1 } else { 0 };
                let s = s0 + GRID_JITTER * h * jitter(i * 2 + tag, j);
                let y = y0 + GRID_JITTER * h * jitter(j * 2 + tag, i + 1_000);
                if fine_at(s, y) == want_fine {
                    grid.push((s, y, h));
                }
            }
        }
    }
    let clear_outline = |s: f64, y: f64| distance_to(&outline, false, s, y);
    for (s, y, h) in grid {
        if s < s_min.max(0.5 * h) || !inside(&outline, s, y) {
            continue;
        }
        if clear_outline(s, y) < OUTLINE_CLEARANCE * cfg.coarse_spacing {
            continue;
        }
        if inside(&eye_poly, s, y)
            || distance_to(&eye_poly, true, s, y) < LID_CLEARANCE.min(GRID_CROWDING * h)
        {
            continue;
        }
        let crowded = features
            .iter()
            .any(|f| (f.s - s).hypot(f.y - y) < GRID_CROWDING * h);
        if !crowded {
            ps.push(s, y, Kind::Grid);
        }
    }

    // Compact away the dropped feature points, remapping the landmarks.
    let mut new_index = vec![usize::MAX; ps.points.len()];
    let mut points = Vec::with_capacity(ps.points.len());
    for (i, p) in ps.points.iter().enumerate() {
        if i >= keep.len() || keep[i] {
            new_index[i] = points.len();
            points.push(*p);
        }
    }
    let landmarks: BTreeMap<LandmarkId, usize> = ps
        .landmarks
        .iter()
        .map(|(&id, &i)| (id, new_index[i]))
        .collect();

    // --- Triangulate with mirror images and ghosts outside the outline.
    let n = points.len();
    let mut all: Vec<[f64; 2]> = points.iter().map(|p| [p.s, p.y]).collect();
    for p in &points {
        if p.kind != Kind::Midline {
            all.push([-p.s, p.y]);
        }
    }
    let ghost_offset = GHOST_OFFSET * cfg.coarse_spacing;
    let m = outline.len();
    for k in 0..m {
        let (prev, next) = (outline[k.saturating_sub(1)], outline[(k + 1).min(m - 1)]);
        let (tx, ty) = (next[0] - prev[0], next[1] - prev[1]);
        let len = tx.hypot(ty);
        let g = [
            outline[k][0] + ghost_offset * ty / len,
            outline[k][1] - ghost_offset * tx / len,
        ];
        all.push(g);
        all.push([-g[0], g[1]]);
    }
    // The outline's two midline ends need ghosts straight above and below.
    all.push([0.0, anatomy::Y_MENTON - ghost_offset]);
    all.push([0.0, top + ghost_offset]);
    let triangles: Vec<[usize; 3]> = delaunay::triangulate(&all)
        .into_iter()
        .filter(|t| t.iter().all(|&v| v < n))
        .filter(|t| {
            let cs = (all[t[0]][0] + all[t[1]][0] + all[t[2]][0]) / 3.0;
            let cy = (all[t[0]][1] + all[t[1]][1] + all[t[2]][1]) / 3.0;
            !inside(&eye_poly, cs, cy)
        })
        .collect();
    HalfMesh {
        points,
        triangles,
        landmarks,
    }
}

/// Rounds to a multiple of `1 / steps`, symmetrically about zero (dividing by the integer
/// count gives the double nearest the short decimal).
fn quantize(v: f64, steps: f64) -> f64 {
    let q = (v * steps).round() / steps;
    if q == 0.0 {
        0.0
    } else {
        q
    }
}

fn quantized_point(p: ModelPoint) -> ModelPoint {
    ModelPoint::new(
        quantize(p.x(), COORDINATE_STEPS_PER_MM),
        quantize(p.y(), COORDINATE_STEPS_PER_MM),
        quantize(p.z(), COORDINATE_STEPS_PER_MM),
    )
}

/// The eye region around the pupil: half-width, half-height and lift of its centre, mm
/// (lids, socket and brow).
const EYE_REGION: [f64; 3] = [24.0, 17.0, 5.0];
/// The mouth region: half-width beyond the cheilion and half-height around the stomion, mm.
const MOUTH_REGION: [f64; 2] = [5.0, 11.0];
/// The nose region: margin beyond the alare, below the subnasale and above the alae, and
/// the bridge's half-width up to the nasion, mm.
const NOSE_REGION: [f64; 4] = [3.0, 1.5, 8.0, 11.0];
/// Vertices beyond this angle round the head, or this close above the jaw line (mm), are
/// the face's outline.
const OUTLINE_REGION: (f64, f64) = (65.0, 8.0);

/// The region of a half-face vertex at frontal (x, y) and angle phi.
fn region_of(x: f64, y: f64, phi: f64) -> Region {
    let pupil = anatomy::pupil_xy();
    let [ew, eh, elift] = EYE_REGION;
    let eye = ((x - pupil[0]) / ew).powi(2) + ((y - pupil[1] - elift) / eh).powi(2) <= 1.0;
    let [side, below, above, bridge] = NOSE_REGION;
    let nose = (x <= anatomy::AL_AL / 2.0 + side
        && (anatomy::Y_SUBNASALE - below..=anatomy::Y_ALARE + above).contains(&y))
        || (x <= bridge && y > anatomy::Y_ALARE && y <= anatomy::Y_NASION);
    let [mw, mh] = MOUTH_REGION;
    let mouth =
        (x / (anatomy::CH_CH / 2.0 + mw)).powi(2) + ((y - anatomy::Y_STOMION) / mh).powi(2) <= 1.0;
    let outline =
        phi > OUTLINE_REGION.0.to_radians() || y < Anatomy::bottom_y(phi) + OUTLINE_REGION.1;
    if nose {
        Region::Nose
    } else if mouth {
        Region::Mouth
    } else if eye {
        Region::Eyes
    } else if outline {
        Region::Outline
    } else {
        Region::Other
    }
}

/// facefit's generic face with the default [`GenericConfig`].
pub fn generic_model() -> FaceModel {
    generic_model_with(&GenericConfig::default())
}

/// The generic face built with the given tunables (deterministic: the same config gives
/// the same model, bit for bit).
pub fn generic_model_with(cfg: &GenericConfig) -> FaceModel {
    let anatomy = Anatomy::new();
    let arc = ArcMap::new(&anatomy);
    let half = half_mesh(&anatomy, &arc, cfg);

    // Half-face vertices, then the pupil (isolated), then the mirrored non-midline ones.
    let mut vertices = Vec::new();
    let mut uv_domain = Vec::new();
    let mut regions = Vec::new();
    for p in &half.points {
        let phi = arc.phi(p.s);
        let mut v = anatomy.point(phi, p.y);
        if p.kind == Kind::Midline {
            v = ModelPoint::new(0.0, v.y(), v.z());
        }
        regions.push(region_of(v.x(), v.y(), phi));
        vertices.push(quantized_point(v));
        uv_domain.push([p.s, p.y]);
    }
    let eye_c = anatomy.eye_centre;
    let pole = ModelPoint::new(eye_c.x(), eye_c.y(), eye_c.z() + anatomy::EYE_RADIUS);
    let pupil_index = vertices.len();
    vertices.push(quantized_point(pole));
    uv_domain.push([s_of(&anatomy, &arc, pole.x(), pole.y()), pole.y()]);
    regions.push(Region::Eyes);
    let mut is_midline: Vec<bool> = half
        .points
        .iter()
        .map(|p| p.kind == Kind::Midline)
        .collect();
    is_midline.push(false);

    let n_half = vertices.len();
    let mut twin: Vec<usize> = (0..n_half).collect();
    for i in 0..n_half {
        if !is_midline[i] {
            twin[i] = vertices.len();
            vertices.push(vertices[i].mirrored());
            uv_domain.push([-uv_domain[i][0], uv_domain[i][1]]);
            regions.push(regions[i]);
        }
    }
    let mut mirror: Vec<u32> = vec![0; vertices.len()];
    for (i, &j) in twin.iter().enumerate() {
        mirror[i] = j as u32;
        mirror[j] = i as u32;
    }

    let mut triangles: Vec<[u32; 3]> = half
        .triangles
        .iter()
        .map(|t| [t[0] as u32, t[1] as u32, t[2] as u32])
        .collect();
    let mirrored: Vec<[u32; 3]> = triangles
        .iter()
        .map(|t| {
            [
                mirror[t[0] as usize],
                mirror[t[2] as usize],
                mirror[t[1] as usize],
            ]
        })
        .collect();
    triangles.extend(mirrored);

    // Texture atlas: the domain, scaled uniformly into [margin, 1 - margin], v down.
    let s_extent = arc.s_max();
    let (y_lo, y_hi) = (anatomy::Y_MENTON, Anatomy::top_y(0.0));
    let scale = (1.0 - 2.0 * UV_MARGIN) / (2.0 * s_extent).max(y_hi - y_lo);
    let y_mid = (y_lo + y_hi) / 2.0;
    let uvs: Vec<[f64; 2]> = uv_domain
        .iter()
        .map(|&[s, y]| {
            [
                quantize(0.5 + s * scale, UV_STEPS),
                quantize(0.5 - (y - y_mid) * scale, UV_STEPS),
            ]
        })
        .collect();

    let mut landmarks = BTreeMap::new();
    let mut half_landmarks = half.landmarks.clone();
    half_landmarks.insert(LandmarkId::Lateral(Side::Left, Lateral::Pupil), pupil_index);
    for (&id, &i) in &half_landmarks {
        landmarks.insert(
            id,
            LandmarkVertex {
                vertex: i,
                position: vertices[i],
            },
        );
        if let LandmarkId::Lateral(Side::Left, l) = id {
            let j = mirror[i] as usize;
            landmarks.insert(
                LandmarkId::Lateral(Side::Right, l),
                LandmarkVertex {
                    vertex: j,
                    position: vertices[j],
                },
            );
        }
    }

    let left_eye = Eye {
        centre: quantized_point(eye_c),
        radius: anatomy::EYE_RADIUS,
    };
    let mut eyes = BTreeMap::new();
    eyes.insert(Side::Left, left_eye);
    eyes.insert(
        Side::Right,
        Eye {
            centre: left_eye.centre.mirrored(),
            radius: left_eye.radius,
        },
    );

    let muscles = muscles::muscles(&anatomy)
        .into_iter()
        .map(|mut m| {
            m.head = quantized_point(m.head);
            m.tail = quantized_point(m.tail);
            m.fs = quantize(m.fs, COORDINATE_STEPS_PER_MM);
            m.fe = quantize(m.fe, COORDINATE_STEPS_PER_MM);
            m
        })
        .collect();

    FaceModel {
        format: MODEL_FORMAT.to_string(),
        version: MODEL_VERSION,
        vertices,
        triangles,
        uvs,
        mirror,
        regions,
        muscles,
        eyes,
        landmarks,
    }
}

/// The generic model as `model.json` text: pretty JSON with a trailing newline, exactly
/// the bytes of the shipped `data/generic_model.json`.
///
/// # Errors
/// [`Error::Invalid`] if serialisation fails (it cannot for a finite model).
pub fn generic_model_json(model: &FaceModel) -> Result<String> {
    let mut s = serde_json::to_string_pretty(model)
        .map_err(|e| Error::invalid(BUNDLED_GENERIC_PATH, format!("cannot serialise: {e}")))?;
    s.push('\n');
    Ok(s)
}

/// The shipped generic model, parsed from the compiled-in `data/generic_model.json` and
/// validated.
///
/// # Errors
/// [`Error::Json`] if the bundled text does not parse, [`Error::Invalid`] if it fails
/// [`FaceModel::validate`]; both name `data/generic_model.json`.
pub fn bundled_generic() -> Result<FaceModel> {
    let path = Path::new(BUNDLED_GENERIC_PATH);
    let model: FaceModel = serde_json::from_str(BUNDLED_GENERIC_JSON).map_err(|e| Error::Json {
        path: path.to_path_buf(),
        message: e.to_string(),
    })?;
    model.validate(path)?;
    Ok(model)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::muscle::apply_muscle;
    use nalgebra::Vector3;
    use std::collections::{BTreeSet, HashMap};

    fn model() -> FaceModel {
        generic_model()
    }

    fn id(s: &str) -> LandmarkId {
        LandmarkId::parse(s).unwrap()
    }

    fn pos(m: &FaceModel, s: &str) -> ModelPoint {
        m.landmark_position(id(s))
    }

    fn normal(m: &FaceModel, t: &[u32; 3]) -> Vector3<f64> {
        let [a, b, c] = t.map(|i| m.vertices[i as usize].0);
        (b - a).cross(&(c - a))
    }

    /// Boundary edges (directed as in their one triangle) and the loops they form.
    fn boundary_loops(m: &FaceModel) -> Vec<Vec<u32>> {
        let mut count: HashMap<(u32, u32), usize> = HashMap::new();
        for t in &m.triangles {
            for k in 0..3 {
                let (a, b) = (t[k], t[(k + 1) % 3]);
                *count.entry((a.min(b), a.max(b))).or_default() += 1;
            }
        }
        let mut next: HashMap<u32, u32> = HashMap::new();
        for t in &m.triangles {
            for k in 0..3 {
                let (a, b) = (t[k], t[(k + 1) % 3]);
                if count[&(a.min(b), a.max(b))] == 1 {
                    assert!(next.insert(a, b).is_none(), "vertex {a} is pinched");
                }
            }
        }
        let mut seen = BTreeSet::new();
        let mut loops = Vec::new();
        let mut starts: Vec<u32> = next.keys().copied().collect();
        starts.sort();
        for s in starts {
            if seen.contains(&s) {
                continue;
            }
            let mut l = vec![s];
            seen.insert(s);
            let mut v = next[&s];
            while v != s {
                assert!(seen.insert(v), "boundary revisits vertex {v}");
                l.push(v);
                v = next[&v];
            }
            loops.push(l);
        }
        loops
    }

    fn uv_area(m: &FaceModel, a: u32, b: u32, c: u32) -> f64 {
        // Signed area with v flipped up, so a counter-clockwise-from-outside triangle is
        // positive.
        let p = |i: u32| [m.uvs[i as usize][0], 1.0 - m.uvs[i as usize][1]];
        let (a, b, c) = (p(a), p(b), p(c));
        ((b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])) / 2.0
    }

    #[test]
    fn the_generated_model_passes_validation() {
        model().validate(Path::new("generated")).unwrap();
    }

    #[test]
    fn the_model_is_exactly_symmetric_about_x_zero() {
        let m = model();
        for (i, &j) in m.mirror.iter().enumerate() {
            let (p, q) = (m.vertices[i], m.vertices[j as usize]);
            assert_eq!(m.mirror[j as usize] as usize, i);
            assert!((p.x() + q.x()).abs() < 1e-12 && (p.y() - q.y()).abs() < 1e-12);
            assert!((p.z() - q.z()).abs() < 1e-12, "vertex {i}");
            if j as usize == i {
                assert_eq!(p.x(), 0.0, "midline vertex {i}");
            }
            assert_eq!(m.regions[i], m.regions[j as usize]);
        }
        let tris: BTreeSet<[u32; 3]> = m.triangles.iter().map(|t| canonical(*t)).collect();
        for t in &m.triangles {
            let mt = [
                m.mirror[t[0] as usize],
                m.mirror[t[2] as usize],
                m.mirror[t[1] as usize],
            ];
            assert!(tris.contains(&canonical(mt)), "mirror of {t:?}");
        }
    }

    fn canonical(t: [u32; 3]) -> [u32; 3] {
        let k = (0..3).min_by_key(|&k| t[k]).unwrap();
        [t[k], t[(k + 1) % 3], t[(k + 2) % 3]]
    }

    #[test]
    fn each_half_has_between_256_and_1000_vertices() {
        let m = model();
        let half = m.vertices.iter().filter(|v| v.x() >= 0.0).count();
        assert!((256..=1000).contains(&half), "{half}");
        assert!(m.triangles.len() > 2 * half, "{}", m.triangles.len());
    }

    #[test]
    fn every_landmark_has_a_vertex_and_the_right_side() {
        let m = model();
        for lid in LandmarkId::all() {
            let p = m.landmark_position(lid);
            match lid.side() {
                None => assert_eq!(p.x(), 0.0, "{lid}"),
                Some(side) => assert!(p.x() * side.x_sign() > 0.0, "{lid}"),
            }
            assert_eq!(m.landmarks[&lid].position, p);
        }
    }

    #[test]
    fn midline_landmarks_run_from_glabella_down_to_menton() {
        let m = model();
        let ys: Vec<f64> = Midline::ALL
            .iter()
            .map(|&l| m.landmark_position(LandmarkId::Midline(l)).y())
            .collect();
        assert!(ys.windows(2).all(|w| w[0] > w[1]), "{ys:?}");
        let midline: Vec<&ModelPoint> = m
            .vertices
            .iter()
            .enumerate()
            .filter(|(i, _)| m.mirror[*i] as usize == *i)
            .map(|(_, v)| v)
            .collect();
        let prn = pos(&m, "pronasale");
        assert!(midline.iter().all(|v| v.z() <= prn.z()));
        let me = pos(&m, "menton");
        assert!(midline.iter().all(|v| v.y() >= me.y()));
        // Pronasale is the most anterior vertex of the whole face.
        assert!(m.vertices.iter().all(|v| v.z() <= prn.z()));
    }

    #[test]
    fn the_profile_alternates_convexities_and_concavities_from_brow_to_chin() {
        let m = model();
        let z = |s: &str| pos(&m, s).z();
        assert!(z("glabella") > z("nasion") + 2.0);
        assert!(z("pronasale") > z("nasion") + 15.0);
        assert!(z("pronasale") > z("subnasale") + 12.0);
        assert!(z("labrale_superius") > z("subnasale"));
        assert!(z("labrale_superius") > z("stomion"));
        assert!(z("labrale_inferius") > z("stomion"));
        let a = Anatomy::new();
        let sublabiale = a.point(0.0, anatomy::Y_LABRALE_INFERIUS - 8.0).z();
        assert!(z("labrale_inferius") > sublabiale + 3.0 && z("pogonion") > sublabiale + 1.0);
    }

    #[test]
    fn eye_and_face_widths_equal_the_anthropometric_constants() {
        let m = model();
        let d = |a: &str, b: &str| pos(&m, a).distance(pos(&m, b));
        assert!((d("left.endocanthion", "right.endocanthion") - anatomy::EN_EN).abs() < 1e-3);
        assert!((d("left.exocanthion", "right.exocanthion") - anatomy::EX_EX).abs() < 1e-3);
        assert!((d("left.alare", "right.alare") - anatomy::AL_AL).abs() < 1e-3);
        assert!((d("left.cheilion", "right.cheilion") - anatomy::CH_CH).abs() < 1e-3);
        assert!((d("left.zygion", "right.zygion") - anatomy::ZY_ZY).abs() < 1e-3);
        assert!((d("left.gonion", "right.gonion") - anatomy::GO_GO).abs() < 1e-3);
        // Heights are met along y; the 3D distances differ by the points' depth offsets.
        let dy = |a: &str, b: &str| pos(&m, a).y() - pos(&m, b).y();
        assert!((dy("nasion", "menton") - anatomy::N_GN).abs() < 2.0);
        assert!((dy("nasion", "subnasale") - anatomy::N_SN).abs() < 2.0);
        assert!((dy("nasion", "stomion") - anatomy::N_STO).abs() < 2.0);
        assert!((d("subnasale", "pronasale") - anatomy::SN_PRN).abs() < 2.0);
    }

    #[test]
    fn zygion_is_the_most_lateral_vertex_and_gonion_lies_on_the_outline() {
        let m = model();
        let zy = pos(&m, "left.zygion");
        assert!(m.vertices.iter().all(|v| v.x() <= zy.x() + 1e-9));
        let outer = boundary_loops(&m)
            .into_iter()
            .max_by_key(|l| l.len())
            .unwrap();
        for s in ["left.gonion", "left.jaw_mid", "right.gonion", "menton"] {
            assert!(outer.contains(&(m.landmark_vertex(id(s)) as u32)), "{s}");
        }
    }

    #[test]
    fn the_mesh_is_a_sheet_with_one_outline_and_two_eye_openings() {
        let m = model();
        let loops = boundary_loops(&m);
        assert_eq!(loops.len(), 3);
        for side in ["left", "right"] {
            let en = m.landmark_vertex(id(&format!("{side}.endocanthion"))) as u32;
            let ex = m.landmark_vertex(id(&format!("{side}.exocanthion"))) as u32;
            let ps = m.landmark_vertex(id(&format!("{side}.palpebrale_superius"))) as u32;
            let pi = m.landmark_vertex(id(&format!("{side}.palpebrale_inferius"))) as u32;
            let eye = loops.iter().find(|l| l.contains(&en)).unwrap();
            assert!(eye.contains(&ex) && eye.contains(&ps) && eye.contains(&pi));
            // The lid extremes are the opening's highest and lowest vertices.
            let ys: Vec<f64> = eye.iter().map(|&v| m.vertices[v as usize].y()).collect();
            let top = ys.iter().cloned().fold(f64::MIN, f64::max);
            let bottom = ys.iter().cloned().fold(f64::MAX, f64::min);
            assert_eq!(m.vertices[ps as usize].y(), top);
            assert_eq!(m.vertices[pi as usize].y(), bottom);
        }
    }

    #[test]
    fn pupils_are_isolated_vertices_at_the_eyeballs_front_poles() {
        let m = model();
        let used: BTreeSet<u32> = m.triangles.iter().flatten().copied().collect();
        for side in Side::ALL {
            let v = m.landmark_vertex(LandmarkId::Lateral(side, Lateral::Pupil));
            assert!(!used.contains(&(v as u32)));
            let eye = m.eyes[&side];
            let p = m.vertices[v].0 - eye.centre.0;
            assert!(
                (p - Vector3::new(0.0, 0.0, eye.radius)).norm() < 1e-3,
                "{p:?}"
            );
        }
        let isolated = (0..m.vertices.len() as u32)
            .filter(|v| !used.contains(v))
            .count();
        assert_eq!(isolated, 2);
    }

    #[test]
    fn the_eyeballs_fill_the_openings_just_behind_the_lid_margins() {
        let m = model();
        let loops = boundary_loops(&m);
        for side in Side::ALL {
            let eye = m.eyes[&side];
            let en = m.landmark_vertex(LandmarkId::Lateral(side, Lateral::Endocanthion)) as u32;
            let rim = loops.iter().find(|l| l.contains(&en)).unwrap();
            for &v in rim {
                let p = m.vertices[v as usize].0 - eye.centre.0;
                let r_xy = p.x.hypot(p.y);
                // Inside the sphere's frontal silhouette, so the sphere covers the hole ...
                assert!(r_xy < eye.radius, "rim vertex {v} at {r_xy}");
                // ... and in front of it, by at most a few millimetres.
                let gap = p.z - (eye.radius * eye.radius - r_xy * r_xy).sqrt();
                assert!(gap > 0.5 && gap < 4.0, "rim vertex {v}: gap {gap}");
            }
        }
    }

    #[test]
    fn triangles_are_counter_clockwise_from_outside_and_not_degenerate() {
        let m = model();
        let mut min_angle = f64::MAX;
        for t in &m.triangles {
            let n = normal(&m, t);
            assert!(n.norm() / 2.0 > 0.01, "degenerate {t:?}");
            let [a, b, c] = t.map(|i| m.vertices[i as usize]);
            if [a, b, c].iter().all(|v| v.x().abs() < 45.0) {
                assert!(n.z > 0.0, "{t:?} faces {n:?}");
            }
            // The outward side: away from the head's vertical axis behind the face.
            let centroid = (a.0 + b.0 + c.0) / 3.0;
            let radial = Vector3::new(centroid.x, 0.0, centroid.z);
            assert!(n.dot(&radial) > 0.0, "{t:?} faces inwards");
            for k in 0..3 {
                let p = [a.0, b.0, c.0];
                let (u, w) = (p[(k + 1) % 3] - p[k], p[(k + 2) % 3] - p[k]);
                min_angle = min_angle.min(u.angle(&w).to_degrees());
            }
        }
        assert!(min_angle > 5.0, "smallest angle {min_angle} degrees");
    }

    #[test]
    fn the_sides_turn_back_so_a_profile_camera_sees_cheek_and_jaw() {
        let m = model();
        // Triangles on the subject's left whose normal points mostly along +x (towards the
        // side camera), at cheek and at jaw height.
        let facing_side = |lo: f64, hi: f64| {
            m.triangles
                .iter()
                .filter(|t| {
                    let n = normal(&m, t).normalize();
                    let y = m.vertices[t[0] as usize].y();
                    n.x > 0.9 && (lo..hi).contains(&y)
                })
                .count()
        };
        assert!(facing_side(anatomy::Y_ALARE, anatomy::Y_ZYGION) > 10);
        assert!(facing_side(anatomy::Y_GONION, anatomy::Y_STOMION) > 5);
        // And the mask reaches well behind the eyes, towards the ears.
        let back = m.vertices.iter().map(|v| v.z()).fold(f64::MAX, f64::min);
        assert!(pos(&m, "left.exocanthion").z() - back > 70.0);
    }

    #[test]
    fn texture_coordinates_stay_inside_the_atlas_and_do_not_overlap() {
        let m = model();
        for uv in &m.uvs {
            assert!(uv
                .iter()
                .all(|&c| (UV_MARGIN - 1e-6..=1.0 - UV_MARGIN + 1e-6).contains(&c)));
        }
        let mut total = 0.0;
        for t in &m.triangles {
            let a = uv_area(&m, t[0], t[1], t[2]);
            assert!(a > 0.0, "{t:?} folds over in uv");
            total += a;
        }
        // No overlaps: the triangles' areas add up to the area their boundary encloses.
        let enclosed: f64 = boundary_loops(&m)
            .iter()
            .map(|l| {
                (0..l.len())
                    .map(|k| {
                        let (p, q) = (m.uvs[l[k] as usize], m.uvs[l[(k + 1) % l.len()] as usize]);
                        (p[0] * (1.0 - q[1]) - q[0] * (1.0 - p[1])) / 2.0
                    })
                    .sum::<f64>()
            })
            .sum();
        assert!((total - enclosed).abs() < 1e-9, "{total} vs {enclosed}");
    }

    #[test]
    fn every_region_is_used_and_key_landmarks_fall_in_theirs() {
        let m = model();
        let used: BTreeSet<Region> = m.regions.iter().copied().collect();
        assert_eq!(used.len(), 5);
        for (s, r) in [
            ("pronasale", Region::Nose),
            ("left.alare", Region::Nose),
            ("left.cheilion", Region::Mouth),
            ("stomion", Region::Mouth),
            ("left.exocanthion", Region::Eyes),
            ("left.gonion", Region::Outline),
            ("left.zygion", Region::Outline),
        ] {
            assert_eq!(m.regions[m.landmark_vertex(id(s))], r, "{s}");
        }
    }

    #[test]
    fn the_18_muscles_come_in_simpleface_order_left_then_right() {
        let m = model();
        let names: Vec<&str> = m.muscles.iter().map(|mu| mu.name.as_str()).collect();
        assert_eq!(names.len(), 18);
        assert_eq!(names[0], "left.zygomatic_major");
        assert_eq!(names[1], "right.zygomatic_major");
        assert_eq!(names[17], "right.secondary_frontalis");
        for pair in m.muscles.chunks(2) {
            assert_eq!(pair[0].name.replace("left.", "right."), pair[1].name);
            assert!(pair[0].head.x() >= 0.0 && pair[0].tail.x() >= 0.0);
        }
    }

    #[test]
    fn every_muscle_moves_some_skin_by_a_sane_amount_and_pairs_mirror_each_other() {
        let m = model();
        let base = m.positions();
        for pair in m.muscles.chunks(2) {
            let moves: Vec<Vec<f64>> = pair
                .iter()
                .map(|mu| {
                    let mut p = base.clone();
                    apply_muscle(mu, 1.0, &mut p);
                    p.iter().zip(&base).map(|(a, b)| (a - b).norm()).collect()
                })
                .collect();
            let max = moves[0].iter().cloned().fold(0.0, f64::max);
            // Waters' on-axis factor is 1 - 1/cos(zone): -0.41 at 45 degrees but -1.37 at
            // SimpleFace's 65 degrees (angular depressor, frontalis major), whose skin then
            // moves up to about half of fe at unit contraction, as in the original; the
            // 15 mm sanity bound applies to the others.
            assert!(max >= 0.5, "{} moves at most {max} mm", pair[0].name);
            if pair[0].zone <= 45.0 {
                assert!(max <= 15.0, "{} moves up to {max} mm", pair[0].name);
            }
            for (i, &j) in m.mirror.iter().enumerate() {
                assert!(
                    (moves[0][i] - moves[1][j as usize]).abs() < 1e-9,
                    "{}",
                    pair[0].name
                );
            }
        }
    }

    #[test]
    fn muscle_heads_lie_just_under_the_skin_and_tails_deeper() {
        let m = model();
        let a = Anatomy::new();
        for mu in m.muscles.iter().filter(|mu| mu.name.starts_with("left.")) {
            let skin = |p: ModelPoint| a.point_xy(p.x(), p.y()).z() - p.z();
            let (head, tail) = (skin(mu.head), skin(mu.tail));
            assert!(
                (1.0..=3.0).contains(&head),
                "{} head {head} mm deep",
                mu.name
            );
            assert!(
                tail >= 3.9 && tail > head,
                "{} tail {tail} mm deep",
                mu.name
            );
        }
    }

    #[test]
    fn the_shipped_generic_model_is_exactly_the_generators_output() {
        let text = generic_model_json(&model()).unwrap();
        if std::env::var_os("REGENERATE").is_some() {
            let path = Path::new(env!("CARGO_MANIFEST_DIR")).join(BUNDLED_GENERIC_PATH);
            crate::io::write_atomic(&path, text.as_bytes()).unwrap();
            return;
        }
        assert!(
            text == BUNDLED_GENERIC_JSON,
            "run REGENERATE=1 cargo test --lib model::generic"
        );
        assert_eq!(bundled_generic().unwrap(), model());
    }

    #[test]
    fn the_generator_is_deterministic() {
        assert_eq!(model(), model());
    }
}
