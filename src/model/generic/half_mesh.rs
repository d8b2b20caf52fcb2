//! The half face (s >= 0) in the domain: its points (midline, outline, lid margins and eye
//! rings, lips, alar crease, landmarks, the jittered hexagonal grid) and their Delaunay
//! triangulation with mirror images and ghost points, so that the midline, the outline and
//! the lid margins come out as chains of mesh edges.

use super::anatomy::{self, Anatomy, Lid};
use super::delaunay;
use super::domain::{
    curve_params, distance_to, extreme, inside, jitter, outline_loop, s_of, ArcMap, DomainPoint,
    Kind, PointSet,
};
use super::GenericConfig;
use crate::geometry::Side;
use crate::landmarks::scheme::{LandmarkId, Lateral, Midline};
use std::collections::BTreeMap;
use std::f64::consts::FRAC_PI_2;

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

/// The half-face mesh in the domain: points, triangles (counter-clockwise) and landmarks.
pub(super) struct HalfMesh {
    pub(super) points: Vec<DomainPoint>,
    pub(super) triangles: Vec<[usize; 3]>,
    pub(super) landmarks: BTreeMap<LandmarkId, usize>,
}

/// Builds the half face's point set and triangulates it. The steps run in this order
/// because later points keep clear of earlier ones.
pub(super) fn half_mesh(anatomy: &Anatomy, arc: &ArcMap, cfg: &GenericConfig) -> HalfMesh {
    let mut ps = PointSet {
        points: Vec::new(),
        landmarks: BTreeMap::new(),
    };
    let midline = place_midline(&mut ps, anatomy, cfg);
    let outline = place_outline(&mut ps, anatomy, arc, cfg);
    let eye_poly = place_lid_margins(&mut ps, anatomy, arc, cfg);
    place_eye_rings(&mut ps, anatomy, arc);
    place_lips(&mut ps, anatomy, arc, cfg);
    place_alar_crease(&mut ps, anatomy, arc);
    place_brows_and_zygion(&mut ps, anatomy, arc);
    let keep = clear_of_midline(&ps, midline.s_min);
    let features: Vec<DomainPoint> = ps.points.clone();
    let grid = grid_candidates(anatomy, arc, cfg, midline.top);
    let bounds = Bounds {
        outline: &outline,
        eye_poly: &eye_poly,
        s_min: midline.s_min,
    };
    place_grid(&mut ps, cfg, grid, &features, &bounds);
    let (points, landmarks) = compact(&ps, &keep);
    let triangles = triangulate(&points, &bounds, cfg, midline.top);
    HalfMesh {
        points,
        triangles,
        landmarks,
    }
}

/// The subject's left-side landmark `l`.
fn left(l: Lateral) -> LandmarkId {
    LandmarkId::Lateral(Side::Left, l)
}

/// What the midline step leaves for the later ones.
struct MidlineExtent {
    /// The midline's top (the hairline's midline point), y.
    top: f64,
    /// How far every non-midline point keeps from the midline, in s.
    s_min: f64,
}

/// Where grid points may go: inside the outline, outside the eye, clear of the midline.
struct Bounds<'a> {
    outline: &'a [[f64; 2]],
    eye_poly: &'a [[f64; 2]],
    s_min: f64,
}

/// The midline, with its landmarks at the profile's extremes and given heights. The
/// search windows sit a few mm around the intended heights: wide enough to hold the
/// extreme, narrow enough to exclude the neighbouring feature's.
fn place_midline(ps: &mut PointSet, anatomy: &Anatomy, cfg: &GenericConfig) -> MidlineExtent {
    let mid = LandmarkId::Midline;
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
    MidlineExtent { top, s_min }
}

/// The outline, with the gonion and jaw_mid landmarks on it; returns the whole loop.
fn place_outline(
    ps: &mut PointSet,
    anatomy: &Anatomy,
    arc: &ArcMap,
    cfg: &GenericConfig,
) -> Vec<[f64; 2]> {
    // The outline (its first point, the menton, is already on the midline; its last,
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
    outline
}

/// The eye opening's edge: the lid margins from the endocanthion over the upper lid to the
/// exocanthion and back under the lower lid; returns that closed loop.
fn place_lid_margins(
    ps: &mut PointSet,
    anatomy: &Anatomy,
    arc: &ArcMap,
    cfg: &GenericConfig,
) -> Vec<[f64; 2]> {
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
    eye_poly
}

/// Two rings of points around the lid margins: the lid's thickness, then the lid crease
/// above and the lid-cheek junction below.
fn place_eye_rings(ps: &mut PointSet, anatomy: &Anatomy, arc: &ArcMap) {
    let to_dom = |p: [f64; 2]| [s_of(anatomy, arc, p[0], p[1]), p[1]];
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
}

/// Lips: the upper vermilion border, the lip line and the lower border, meeting at the
/// cheilion, and a ring just outside them.
fn place_lips(ps: &mut PointSet, anatomy: &Anatomy, arc: &ArcMap, cfg: &GenericConfig) {
    let to_dom = |p: [f64; 2]| [s_of(anatomy, arc, p[0], p[1]), p[1]];
    let xc = anatomy::CH_CH / 2.0;
    let ch = to_dom([xc, anatomy::Y_CHEILION]);
    ps.landmark(left(Lateral::Cheilion), ch[0], ch[1], Kind::Feature);
    for (curve, kind) in [
        (anatomy::upper_border_y as fn(f64) -> f64, Kind::Feature),
        (anatomy::lip_line_y, Kind::LipLine),
        (anatomy::lower_border_y, Kind::Feature),
    ] {
        for t in curve_params(cfg.lip_spacing, |t| [t * xc, curve(t * xc)]) {
            let d = to_dom([t * xc, curve(t * xc)]);
            ps.push(d[0], d[1], kind);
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
}

/// Nose: the alar crease around the ala, alare its most lateral point.
fn place_alar_crease(ps: &mut PointSet, anatomy: &Anatomy, arc: &ArcMap) {
    let to_dom = |p: [f64; 2]| [s_of(anatomy, arc, p[0], p[1]), p[1]];
    let (rx, ry) = anatomy::ALA_RADII;
    let (acx, acy) = (anatomy::AL_AL / 2.0 - rx, anatomy::Y_ALARE);
    let al = to_dom([anatomy::AL_AL / 2.0, acy]);
    ps.landmark(left(Lateral::Alare), al[0], al[1], Kind::Feature);
    for k in 1..CREASE_POINTS {
        let a = std::f64::consts::TAU * k as f64 / CREASE_POINTS as f64;
        let d = to_dom([acx + rx * a.cos(), acy + ry * a.sin()]);
        ps.push(d[0], d[1], Kind::Feature);
    }
}

/// Brow landmarks and the zygion (the cheekbone, at the side of the head).
fn place_brows_and_zygion(ps: &mut PointSet, anatomy: &Anatomy, arc: &ArcMap) {
    let to_dom = |p: [f64; 2]| [s_of(anatomy, arc, p[0], p[1]), p[1]];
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
}

/// Which points so far to keep: feature points too close to the midline would break its
/// edge chain (they are all near-midline lip samples, never landmarks).
fn clear_of_midline(ps: &PointSet, s_min: f64) -> Vec<bool> {
    let landmark_set: Vec<usize> = ps.landmarks.values().copied().collect();
    ps.points
        .iter()
        .enumerate()
        .map(|(i, p)| p.kind == Kind::Midline || p.s >= s_min || landmark_set.contains(&i))
        .collect()
}

/// The grid's candidate points (s, y, spacing): hexagonal rows, finer over eyes, nose and
/// mouth, each point jittered deterministically.
fn grid_candidates(
    anatomy: &Anatomy,
    arc: &ArcMap,
    cfg: &GenericConfig,
    top: f64,
) -> Vec<(f64, f64, f64)> {
    let pupil = anatomy::pupil_xy();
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
    grid
}

/// Adds the grid candidates that lie inside the outline and clear of it, of the midline,
/// of the eye and of every feature point.
fn place_grid(
    ps: &mut PointSet,
    cfg: &GenericConfig,
    grid: Vec<(f64, f64, f64)>,
    features: &[DomainPoint],
    bounds: &Bounds,
) {
    let clear_outline = |s: f64, y: f64| distance_to(bounds.outline, false, s, y);
    for (s, y, h) in grid {
        if s < bounds.s_min.max(0.5 * h) || !inside(bounds.outline, s, y) {
            continue;
        }
        if clear_outline(s, y) < OUTLINE_CLEARANCE * cfg.coarse_spacing {
            continue;
        }
        if inside(bounds.eye_poly, s, y)
            || distance_to(bounds.eye_poly, true, s, y) < LID_CLEARANCE.min(GRID_CROWDING * h)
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
}

/// The points without the dropped feature points, and the landmarks remapped to them.
fn compact(ps: &PointSet, keep: &[bool]) -> (Vec<DomainPoint>, BTreeMap<LandmarkId, usize>) {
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
    (points, landmarks)
}

/// Delaunay triangles of the kept points, their mirror images and ghosts outside the
/// outline, keeping those of kept points only that lie outside the eye opening.
fn triangulate(
    points: &[DomainPoint],
    bounds: &Bounds,
    cfg: &GenericConfig,
    top: f64,
) -> Vec<[usize; 3]> {
    let n = points.len();
    let mut all: Vec<[f64; 2]> = points.iter().map(|p| [p.s, p.y]).collect();
    for p in points {
        if p.kind != Kind::Midline {
            all.push([-p.s, p.y]);
        }
    }
    let ghost_offset = GHOST_OFFSET * cfg.coarse_spacing;
    let outline = bounds.outline;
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
    delaunay::triangulate(&all)
        .into_iter()
        .filter(|t| t.iter().all(|&v| v < n))
        .filter(|t| {
            let cs = (all[t[0]][0] + all[t[1]][0] + all[t[2]][0]) / 3.0;
            let cy = (all[t[0]][1] + all[t[1]][1] + all[t[2]][1]) / 3.0;
            !inside(bounds.eye_poly, cs, cy)
        })
        .collect()
}
