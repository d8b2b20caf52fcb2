//! The depth pass: each triangle's rows walked over the span its edges allow, the weights
//! and depth (or inverse depth) stepped along the span from exact values at its start, and
//! each sample's nearest (mesh, triangle) kept for the deferred shading.

use super::band::Band;
use super::round::{ceil_fast, ceil_to_int, floor_fast, floor_to_int};
use super::setup::Setup;
use super::setup::{row_span, SPAN_MARGIN_SAMPLES};

/// The (mesh, triangle) a sample shows after the depth test, meaningful only where the
/// sample's depth is finite (something was drawn). Eight bytes a sample: the weights are
/// recomputed from the triangle's [`Setup`] when the sample is shaded, which is cheaper
/// than storing them for every sample overdrawn.
pub(super) type HitId = [u32; 2];

/// `z` if it is nearer than the `held` depth; a NaN depth (degenerate input) never wins.
#[inline(always)]
pub(super) fn nearer(z: f64, held: f64) -> Option<f64> {
    (z < held).then_some(z)
}

/// Where a band's depth pass writes: per sample its depth (`zbuf`) and hit (`ids`), `sw`
/// samples a row and `sh` rows, the first of them sample row `y0` of the frame.
pub(super) struct DepthTarget<'a> {
    pub(super) ids: &'a mut [HitId],
    pub(super) zbuf: &'a mut [f64],
    pub(super) sw: usize,
    pub(super) sh: usize,
    pub(super) y0: usize,
}

/// How the values a span's depth test reads change along it: the screen weights `b` at
/// its first sample, stepped by `step`, and a value affine along the row (`value`,
/// stepped by `value_step`: the depth or its inverse).
struct SpanWalk<'s> {
    b: [f64; 3],
    step: &'s [f64; 3],
    value: f64,
    value_step: f64,
}

/// The depth test of one row span of a triangle: the samples of `zrow` (their hits in
/// `idrow`), walked as `walk` says. `wins(value, weights, held)` is the sample's new depth
/// where it beats the `held` one. Samples outside the triangle (a negative weight) are
/// skipped.
#[inline(always)]
fn depth_span(
    zrow: &mut [f64],
    idrow: &mut [HitId],
    id: HitId,
    walk: SpanWalk,
    wins: impl Fn(f64, [f64; 3], f64) -> Option<f64>,
) {
    let SpanWalk {
        mut b,
        step,
        mut value,
        value_step,
    } = walk;
    for (z_here, hit) in zrow.iter_mut().zip(idrow.iter_mut()) {
        let (here, v) = (b, value);
        b = [b[0] + step[0], b[1] + step[1], b[2] + step[2]];
        value += value_step;
        if here[0] < 0.0 || here[1] < 0.0 || here[2] < 0.0 {
            continue;
        }
        if let Some(z) = wins(v, here, *z_here) {
            *z_here = z;
            *hit = id;
        }
    }
}

/// The sample columns and rows (inclusive, band-relative) whose centres may fall inside
/// triangle `s`: its bounding box clipped to the band, `None` when that is empty on the
/// right or below. Rows at centres c + 0.5 with c in [ceil(min - 0.5), floor(max - 0.5)].
#[inline(always)]
fn sample_box(s: &Setup, sw: usize, sh: usize, y0: usize) -> Option<[usize; 4]> {
    let v = &s.v;
    let xmin = v[0][0].min(v[1][0]).min(v[2][0]);
    let xmax = v[0][0].max(v[1][0]).max(v[2][0]);
    let ymin = v[0][1].min(v[1][1]).min(v[2][1]) - y0 as f64;
    let ymax = v[0][1].max(v[1][1]).max(v[2][1]) - y0 as f64;
    let c0 = ceil_fast(xmin - 0.5).max(0.0) as usize;
    let c1 = floor_fast(xmax - 0.5).min(sw as f64 - 1.0);
    let r0 = ceil_fast(ymin - 0.5).max(0.0) as usize;
    let r1 = floor_fast(ymax - 0.5).min(sh as f64 - 1.0);
    if c1 < 0.0 || r1 < 0.0 {
        return None;
    }
    Some([c0, c1 as usize, r0, r1 as usize])
}

/// The columns `c0..=c1` of the sample row at centre `py` that go through the exact test:
/// the row's span inside triangle `s` and a margin either side for rounding, `None` when
/// the row misses it. Walking the whole bounding box was most of a frame's time; the
/// exact test keeps every pixel as it was.
#[inline(always)]
fn span_columns(s: &Setup, py: f64, c0: usize, c1: usize) -> Option<(usize, usize)> {
    let (lo, hi) = row_span(&s.bounds, py)?;
    // In whole samples (an unbounded end, +-infinity, saturates and is then clipped): the
    // same columns as rounding and clipping in floating point, at a fraction of the
    // instructions.
    let lo = ceil_to_int(lo - 0.5)
        .saturating_sub(SPAN_MARGIN_SAMPLES)
        .max(c0 as i64);
    let hi = floor_to_int(hi - 0.5)
        .saturating_add(SPAN_MARGIN_SAMPLES)
        .min(c1 as i64);
    // Both within 0..sw when not empty (c0 >= 0, c1 < sw).
    (lo <= hi).then_some((lo as usize, hi as usize))
}

/// The depth test of triangle `s` (hit `id`) over the samples `zrow`, `idrow` of one
/// span, whose first sample is at column `lo` of the row at centre `py`.
///
/// The weights at the span's first sample are exact, then stepped along the row: three
/// additions a sample instead of three edge functions. Over a span of at most a few
/// thousand samples the steps drift by ~1e-12 of a weight, far below the 1e-6 px at which
/// a sample's side of an edge is ever tested.
#[inline(always)]
fn depth_test_span(
    s: &Setup,
    id: HitId,
    zrow: &mut [f64],
    idrow: &mut [HitId],
    lo: usize,
    py: f64,
) {
    let b = s.barycentrics(lo as f64 + 0.5, py);
    if s.affine {
        // An orthographic triangle's depth is affine in x too: stepped along with the
        // weights (one addition a sample instead of three multiply-adds), from the exact
        // value at the span's start.
        let walk = SpanWalk {
            b,
            step: &s.step,
            value: s.depth(b),
            value_step: s.depth_step,
        };
        depth_span(zrow, idrow, id, walk, |z, _, held| nearer(z, held));
    } else if s.w_is_depth {
        // A perspective triangle's inverse depth is affine in x: stepped too, and tested
        // against the held depth by a multiplication (1 / q < z exactly when q z > 1, both
        // positive in front of the camera), so that the one division a sample is only made
        // where the sample wins.
        let q = b[0] * s.inv_w[0] + b[1] * s.inv_w[1] + b[2] * s.inv_w[2];
        let walk = SpanWalk {
            b,
            step: &s.step,
            value: q,
            value_step: s.inv_depth_step,
        };
        depth_span(zrow, idrow, id, walk, |q, _, held| {
            (q * held > 1.0).then(|| 1.0 / q)
        });
    } else {
        let walk = SpanWalk {
            b,
            step: &s.step,
            value: 0.0,
            value_step: 0.0,
        };
        depth_span(zrow, idrow, id, walk, |_, b, held| {
            nearer(s.depth(s.perspective(b)), held)
        });
    }
}

impl Band<'_> {
    /// The depth pass of triangle `ti` of mesh `mi` over the band's samples in `target`.
    #[inline]
    pub(super) fn raster_triangle(&self, mi: u32, ti: u32, target: &mut DepthTarget) {
        let p = &self.prepared[mi as usize];
        let Some(Some(s)) = p.setups.get(ti as usize) else {
            return;
        };
        let sw = target.sw;
        let Some([c0, c1, r0, r1]) = sample_box(s, sw, target.sh, target.y0) else {
            return;
        };
        for row in r0..=r1 {
            let py = (target.y0 + row) as f64 + 0.5;
            let Some((lo, hi)) = span_columns(s, py, c0, c1) else {
                continue;
            };
            let zrow = &mut target.zbuf[row * sw + lo..=row * sw + hi];
            let idrow = &mut target.ids[row * sw + lo..=row * sw + hi];
            depth_test_span(s, [mi, ti], zrow, idrow, lo, py);
        }
    }
}
