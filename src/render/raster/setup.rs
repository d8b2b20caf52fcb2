//! The per-triangle screen-space set-up, made once per render: vertices in sample
//! coordinates, the inverse area, the weights' and depth's steps along a row, and where
//! each edge cuts a row. Both the depth pass and the deferred shading read it, so neither
//! gathers or divides per sample.

use crate::render::raster::Mesh;
use nalgebra::Vector3;

/// A mesh ready to raster: projected vertices (in sample coordinates) and normals.
pub(super) struct Prepared<'a> {
    pub(super) mesh: &'a Mesh<'a>,
    pub(super) normals: Vec<Vector3<f64>>,
    /// Per triangle, what both the depth pass and the shading need, computed once; `None`
    /// for a triangle not drawn (degenerate, culled, not finite or behind the camera).
    pub(super) setups: Vec<Option<Setup>>,
}

/// A triangle's screen-space set-up: its vertices, the inverse of its doubled signed area
/// and of each vertex's w, and which side faces the camera. Made once per render so that
/// neither the depth pass nor the deferred shading gathers or divides per sample.
#[derive(Clone, Copy)]
pub(super) struct Setup {
    pub(super) v: [[f64; 4]; 3],
    pub(super) inv_area: f64,
    pub(super) inv_w: [f64; 3],
    /// All three w are 1 (an orthographic camera): the screen weights are the weights.
    pub(super) affine: bool,
    pub(super) front_facing: bool,
    /// How much each screen weight changes from one sample to the next along a row: the
    /// depth pass steps the weights across a span instead of evaluating three edge
    /// functions per sample.
    pub(super) step: [f64; 3],
    /// How much the depth changes from one sample to the next along a row, for an
    /// orthographic (`affine`) triangle.
    pub(super) depth_step: f64,
    /// Every vertex's w is its depth (a perspective camera's set-up): the depth at screen
    /// weights `b` is then `1 / sum(b_i / w_i)` (the perspective-correct weights' sum of
    /// `l_i w_i`), and that inverse depth is affine along a row.
    pub(super) w_is_depth: bool,
    /// How much the inverse depth `sum(b_i / w_i)` changes from one sample to the next
    /// along a row.
    pub(super) inv_depth_step: f64,
    /// Where each edge cuts a row ([`row_span`]).
    pub(super) bounds: RowBounds,
}

impl Setup {
    /// `None` for a degenerate (zero or non-finite area) triangle.
    #[inline]
    pub(super) fn new(v: [[f64; 4]; 3]) -> Option<Setup> {
        let area = edge(&v[0], &v[1], v[2][0], v[2][1]);
        if area == 0.0 || !area.is_finite() {
            return None;
        }
        let inv_area = 1.0 / area;
        // d edge(a, b, px, py) / d px = -(b.y - a.y), per edge of `barycentrics`.
        let step = [(1, 2), (2, 0), (0, 1)].map(|(a, b)| -(v[b][1] - v[a][1]) * inv_area);
        let inv_w = v.map(|s| 1.0 / s[3]);
        Some(Setup {
            v,
            inv_area,
            inv_w,
            w_is_depth: v.iter().all(|s| s[3] == s[2]),
            inv_depth_step: step[0] * inv_w[0] + step[1] * inv_w[1] + step[2] * inv_w[2],
            affine: v.iter().all(|s| s[3] == 1.0),
            // Counter-clockwise in model terms is clockwise with y down: negative area.
            front_facing: area < 0.0,
            step,
            depth_step: step[0] * v[0][2] + step[1] * v[1][2] + step[2] * v[2][2],
            bounds: RowBounds::new(edge_bounds(&v, inv_area)),
        })
    }

    /// The screen barycentric weights of sample (px, py); all non-negative inside.
    #[inline(always)]
    pub(super) fn barycentrics(&self, px: f64, py: f64) -> [f64; 3] {
        let v = &self.v;
        [
            edge(&v[1], &v[2], px, py) * self.inv_area,
            edge(&v[2], &v[0], px, py) * self.inv_area,
            edge(&v[0], &v[1], px, py) * self.inv_area,
        ]
    }

    /// Perspective-correct weights from screen barycentrics: over w, renormalised (for an
    /// orthographic camera they are the screen weights, no division per sample).
    #[inline(always)]
    pub(super) fn perspective(&self, b: [f64; 3]) -> [f64; 3] {
        if self.affine {
            return b;
        }
        let l = [
            b[0] * self.inv_w[0],
            b[1] * self.inv_w[1],
            b[2] * self.inv_w[2],
        ];
        let r = 1.0 / (l[0] + l[1] + l[2]);
        [l[0] * r, l[1] * r, l[2] * r]
    }

    /// The depth at perspective-correct weights `l`.
    #[inline(always)]
    pub(super) fn depth(&self, l: [f64; 3]) -> f64 {
        l[0] * self.v[0][2] + l[1] * self.v[1][2] + l[2] * self.v[2][2]
    }
}

/// Signed doubled area of (a, b, p) in sample coordinates (y down).
#[inline(always)]
pub(super) fn edge(a: &[f64; 4], b: &[f64; 4], px: f64, py: f64) -> f64 {
    (b[0] - a[0]) * (py - a[1]) - (b[1] - a[1]) * (px - a[0])
}

/// Samples tested beyond each end of a row's computed span: the span comes from the
/// edges' slopes, the exact test from the edge functions, and they may round apart.
pub(super) const SPAN_MARGIN: f64 = 1.0;

/// [`SPAN_MARGIN`] in whole samples.
pub(super) const SPAN_MARGIN_SAMPLES: i64 = SPAN_MARGIN as i64;

/// Height of an edge (samples) below which its crossing with a row is not used to cut
/// the row's span.
pub(super) const NEAR_HORIZONTAL: f64 = 1e-6;

/// Which end of a row's span an edge bounds, and where it crosses row `py`:
/// `x = x0 + slope * (py - y0)`. Made once per triangle so that finding a row's span is
/// three multiply-adds, not three divisions.
#[derive(Clone, Copy)]
pub(super) enum EdgeBound {
    /// Nearly horizontal: its crossing is ill-conditioned, left to the exact test rather
    /// than risk cutting the span short.
    None,
    /// The weight grows to the right: the span starts at the crossing.
    Left { x0: f64, y0: f64, slope: f64 },
    /// The weight falls to the right: the span ends at the crossing.
    Right { x0: f64, y0: f64, slope: f64 },
}

/// The three edges' bounds of triangle `v` (the edges of [`Setup::barycentrics`]).
pub(super) fn edge_bounds(v: &[[f64; 4]; 3], inv_area: f64) -> [EdgeBound; 3] {
    [(1, 2), (2, 0), (0, 1)].map(|(i, j)| {
        let (a, b) = (&v[i], &v[j]);
        let dy = b[1] - a[1];
        if dy.abs() < NEAR_HORIZONTAL {
            return EdgeBound::None;
        }
        // The weight along a row is alpha + beta * px with beta = -dy * inv_area; it is
        // zero where the row meets the edge's line.
        let (x0, y0, slope) = (a[0], a[1], (b[0] - a[0]) / dy);
        if -dy * inv_area > 0.0 {
            EdgeBound::Left { x0, y0, slope }
        } else {
            EdgeBound::Right { x0, y0, slope }
        }
    })
}

/// A triangle's [`EdgeBound`]s as the lines `x = x0 + slope * (py - y0)` that start a
/// row's span and those that end it, each set padded to three with a line at minus
/// (start) or plus (end) infinity: finding a row's span is then the same six multiply-adds
/// and four comparisons for every triangle, with no branch on the kind of each edge. The
/// span is the per-edge one exactly: a padding line's crossing is the infinity the per-edge loop
/// starts from, and the maximum and minimum of finite crossings do not depend on order.
#[derive(Clone, Copy)]
pub(super) struct RowBounds {
    /// Per end (start, end) and edge: x0, y0, slope.
    pub(super) lines: [[[f64; 3]; 3]; 2],
}

impl RowBounds {
    pub(super) fn new(bounds: [EdgeBound; 3]) -> RowBounds {
        let pad = |x0: f64| [x0, 0.0, 0.0];
        let mut lines = [[pad(f64::NEG_INFINITY); 3], [pad(f64::INFINITY); 3]];
        for (k, bound) in bounds.into_iter().enumerate() {
            match bound {
                EdgeBound::None => {}
                EdgeBound::Left { x0, y0, slope } => lines[0][k] = [x0, y0, slope],
                EdgeBound::Right { x0, y0, slope } => lines[1][k] = [x0, y0, slope],
            }
        }
        RowBounds { lines }
    }
}

/// The x range (sample coordinates) of row `py` where all three barycentric weights of a
/// triangle with edge bounds `bounds` are non-negative, or `None` when the row misses it.
#[inline(always)]
pub(super) fn row_span(bounds: &RowBounds, py: f64) -> Option<(f64, f64)> {
    let cross = |[x0, y0, slope]: [f64; 3]| x0 + slope * (py - y0);
    // Plain comparisons rather than `f64::max` and `min`, whose NaN handling costs
    // instructions: a crossing is never NaN (a set-up's vertices are finite, a bound's
    // slope is finite, a padding line's crossing is an infinity).
    let larger = |a: f64, b: f64| if a > b { a } else { b };
    let smaller = |a: f64, b: f64| if a < b { a } else { b };
    let [starts, ends] = bounds.lines;
    let lo = larger(larger(cross(starts[0]), cross(starts[1])), cross(starts[2]));
    let hi = smaller(smaller(cross(ends[0]), cross(ends[1])), cross(ends[2]));
    (lo <= hi + 2.0 * SPAN_MARGIN).then_some((lo, hi))
}
