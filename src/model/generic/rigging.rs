//! The generic face's rig ([`crate::model::Rig`]): the lip seam split, and the jaw, lip and
//! lid weights, all functions of the generic face's frontal (x, y) so that they are smooth
//! and exactly symmetric.
//!
//! - **Seam.** The lip line's points (from `half_mesh`, with the stomion) are a chain of
//!   mesh edges from one cheilion to the other; each gets a duplicate, appended after every
//!   other vertex so the existing indices keep their meaning, and every triangle below the
//!   line takes the duplicates. The cheilions stay shared: the lips are joined at the
//!   corners, as real ones are.
//! - **Jaw.** With `u` the height below a boundary (the lip line between the corners, then
//!   a line rising gently from each corner towards the ear) over a band that widens into
//!   the cheek, the weight is `smoothstep((u + 1 +- sigma) / 2)`, where `sigma` is 1 in the
//!   middle of the mouth and fades to 0 at the corners: the lower lip's side of the seam
//!   follows the jaw fully, the upper lip's not at all, and beyond the corners the weight is
//!   continuous, so the cheek stretches rather than tears.
//! - **Lips.** 1 on the seam in the middle of the mouth, fading to 0 at the corners and
//!   away from the line (upward to below the nose, downward to the labiomental fold),
//!   signed by side.
//! - **Lids.** 1 on a lid margin, fading to 0 towards the brow and the cheek and beyond the
//!   canthi, signed by lid; the canthi do not move.

use super::anatomy::{self, Lid};
use super::assembly::quantize;
use super::domain::Kind;
use super::half_mesh::HalfMesh;
use crate::geometry::Side;
use crate::landmarks::scheme::{LandmarkId, Midline};
use crate::model::{FaceModel, LidMargins, Rig};
use crate::numeric::smoothstep;
use std::collections::{BTreeMap, BTreeSet};

/// Weights are rounded to 1 / this, so the shipped JSON stays short.
const WEIGHT_STEPS: f64 = 1e6;
/// The jaw's boundary rises this much (mm per mm) beyond each mouth corner, towards the
/// temporomandibular joint: the skin over the masseter follows the jaw less the higher it is.
const JAW_LINE_RISE: f64 = 0.3;
/// Half-height of the jaw weight's transition band at the midline, mm, and how fast it
/// widens (mm per mm) beyond [`JAW_BAND_WIDENS_FROM`] of the mouth's half-width, so the
/// weight fades gently into the cheeks.
const JAW_BAND: (f64, f64) = (5.0, 0.5);
/// Fraction of the mouth's half-width from which the band widens.
const JAW_BAND_WIDENS_FROM: f64 = 0.5;
/// Fraction of the mouth's half-width beyond which the seam's jump in jaw weight starts
/// fading, to nothing at the corner: the mouth opens as a lens, its corners together.
const JAW_CORNER_FADE_FROM: f64 = 0.5;
/// Fraction of the mouth's half-width beyond which the lips' parting fades, to nothing at
/// the corner.
const LIPS_CORNER_FADE_FROM: f64 = 0.4;
/// How far the parting fades away from the lip line, mm: upward across the upper lip
/// towards the subnasale, downward across the lower lip towards the labiomental fold.
const LIPS_FADE: (f64, f64) = (12.0, 14.0);
/// How far a lid's closing fades away from its margin, mm: the upper lid up to its
/// crease, the lower (which moves less skin) to the lid-cheek junction.
const LID_FADE: (f64, f64) = (8.0, 5.0);
/// How far beyond the canthi a lid's closing fades out, mm.
const LID_CANTHUS_FADE: f64 = 4.0;

/// Splits the generic model's lips and fills in its [`Rig`].
pub(super) fn rig_model(model: &mut FaceModel, half: &HalfMesh) {
    let seam = seam_chain(model, half);
    let lower = split_seam(model, &seam);
    let n = model.vertices.len();
    let mut jaw = Vec::with_capacity(n);
    let mut lips = Vec::with_capacity(n);
    let mut lids = Vec::with_capacity(n);
    for (i, v) in model.vertices.iter().enumerate() {
        let (x, y) = (v.x(), v.y());
        jaw.push(quantize(jaw_weight(x, y, lower[i]), WEIGHT_STEPS));
        lips.push(quantize(lip_weight(x, y, lower[i]), WEIGHT_STEPS));
        lids.push(quantize(lid_weight(x, y), WEIGHT_STEPS));
    }
    let lid_margins = lid_margins(model, half);
    for m in lid_margins.values() {
        let (first, last) = (m.upper[0], m.upper[m.upper.len() - 1]);
        for &i in m.upper.iter().chain(&m.lower) {
            lids[i as usize] = if i == first || i == last {
                0.0
            } else if m.upper.contains(&i) {
                1.0
            } else {
                -1.0
            };
        }
    }
    let pairs = seam
        .iter()
        .enumerate()
        .map(|(k, &v)| [v as u32, (n - seam.len() + k) as u32])
        .collect();
    model.rig = Rig {
        lip_seam: pairs,
        jaw,
        lips,
        lids,
        lid_margins,
    };
}

/// The seam's vertices (the stomion and both halves' lip-line points), by increasing x.
fn seam_chain(model: &FaceModel, half: &HalfMesh) -> Vec<usize> {
    let left: Vec<usize> = half
        .points
        .iter()
        .enumerate()
        .filter(|(_, p)| p.kind == Kind::LipLine)
        .map(|(i, _)| i)
        .collect();
    let mut seam: Vec<usize> = left.iter().map(|&i| model.mirror[i] as usize).collect();
    seam.extend(&left);
    seam.push(model.landmark_vertex(LandmarkId::Midline(Midline::Stomion)));
    seam.sort_by(|&a, &b| model.vertices[a].x().total_cmp(&model.vertices[b].x()));
    seam
}

/// Appends a duplicate of each seam vertex (in `seam`'s order) and gives them to the
/// triangles below the lip line; returns, per vertex, whether it is on the lower lip's
/// side (the duplicates and every vertex below the line between the corners).
fn split_seam(model: &mut FaceModel, seam: &[usize]) -> Vec<bool> {
    let n = model.vertices.len();
    let xc = anatomy::CH_CH / 2.0;
    let below = |x: f64, y: f64| x.abs() < xc && y < anatomy::lip_line_y(x);
    let dup: BTreeMap<u32, u32> = seam
        .iter()
        .enumerate()
        .map(|(k, &v)| (v as u32, (n + k) as u32))
        .collect();
    for t in model.triangles.iter_mut() {
        if !t.iter().any(|i| dup.contains_key(i)) {
            continue;
        }
        let c = t
            .iter()
            .map(|&i| model.vertices[i as usize].0)
            .sum::<nalgebra::Vector3<f64>>()
            / 3.0;
        if below(c.x, c.y) {
            *t = t.map(|i| dup.get(&i).copied().unwrap_or(i));
        }
    }
    for &v in seam {
        model.vertices.push(model.vertices[v]);
        model.uvs.push(model.uvs[v]);
        model.regions.push(model.regions[v]);
        model.mirror.push(dup[&model.mirror[v]]);
    }
    let seam_set: BTreeSet<usize> = seam.iter().copied().collect();
    (0..model.vertices.len())
        .map(|i| {
            let v = model.vertices[i];
            i >= n || (!seam_set.contains(&i) && below(v.x(), v.y()))
        })
        .collect()
}

/// 0 below -1, 1 above 1, smooth in between.
fn ramp(u: f64) -> f64 {
    smoothstep((u + 1.0) / 2.0)
}

/// The jaw's boundary height at x: the lip line between the corners, rising beyond them.
fn jaw_boundary(x: f64) -> f64 {
    let xc = anatomy::CH_CH / 2.0;
    if x.abs() <= xc {
        anatomy::lip_line_y(x)
    } else {
        anatomy::Y_CHEILION + JAW_LINE_RISE * (x.abs() - xc)
    }
}

/// The jaw weight at frontal (x, y) on the given side of the seam.
fn jaw_weight(x: f64, y: f64, lower: bool) -> f64 {
    let xc = anatomy::CH_CH / 2.0;
    let band = JAW_BAND.0 + JAW_BAND.1 * (x.abs() - JAW_BAND_WIDENS_FROM * xc).max(0.0);
    let u = (jaw_boundary(x) - y) / band;
    let sigma =
        1.0 - smoothstep((x.abs() / xc - JAW_CORNER_FADE_FROM) / (1.0 - JAW_CORNER_FADE_FROM));
    ramp(if lower { u + sigma } else { u - sigma })
}

/// The signed lip weight at frontal (x, y) on the given side of the seam.
fn lip_weight(x: f64, y: f64, lower: bool) -> f64 {
    let xc = anatomy::CH_CH / 2.0;
    let across =
        1.0 - smoothstep((x.abs() / xc - LIPS_CORNER_FADE_FROM) / (1.0 - LIPS_CORNER_FADE_FROM));
    let d = y - jaw_boundary(x);
    if lower {
        -across * (1.0 - smoothstep(-d / LIPS_FADE.1))
    } else {
        across * (1.0 - smoothstep(d / LIPS_FADE.0))
    }
}

/// The signed lid weight at frontal (x, y), either eye (the margins themselves are set
/// exactly afterwards).
fn lid_weight(x: f64, y: f64) -> f64 {
    let (en, ex) = (anatomy::EN_EN / 2.0, anatomy::EX_EX / 2.0);
    let x = x.abs();
    let t = ((x - en) / (ex - en)).clamp(0.0, 1.0);
    let outside = (en - x).max(x - ex).max(0.0);
    let across = 1.0 - smoothstep(outside / LID_CANTHUS_FADE);
    let (up, low) = (
        anatomy::lid_margin(Lid::Upper, t)[1],
        anatomy::lid_margin(Lid::Lower, t)[1],
    );
    if y >= up {
        across * (1.0 - smoothstep((y - up) / LID_FADE.0))
    } else if y <= low {
        -across * (1.0 - smoothstep((low - y) / LID_FADE.1))
    } else {
        0.0
    }
}

/// Each eye's margins from the half mesh's lid-margin points (endocanthion, the upper lid
/// to the exocanthion, the lower lid back), the right eye's by the mirror table.
fn lid_margins(model: &FaceModel, half: &HalfMesh) -> BTreeMap<Side, LidMargins> {
    let ring: Vec<u32> = half
        .points
        .iter()
        .enumerate()
        .filter(|(_, p)| p.kind == Kind::LidMargin)
        .map(|(i, _)| i as u32)
        .collect();
    let ex = ring
        .iter()
        .position(|&i| {
            Some(&(i as usize))
                == half.landmarks.get(&LandmarkId::Lateral(
                    Side::Left,
                    crate::landmarks::scheme::Lateral::Exocanthion,
                ))
        })
        .unwrap_or(ring.len() - 1);
    let upper: Vec<u32> = ring[..=ex].to_vec();
    let mut lower: Vec<u32> = vec![ring[0]];
    lower.extend(ring[ex + 1..].iter().rev());
    lower.push(ring[ex]);
    let left = LidMargins { upper, lower };
    let mirrored = |chain: &[u32]| chain.iter().map(|&i| model.mirror[i as usize]).collect();
    let right = LidMargins {
        upper: mirrored(&left.upper),
        lower: mirrored(&left.lower),
    };
    [(Side::Left, left), (Side::Right, right)]
        .into_iter()
        .collect()
}
