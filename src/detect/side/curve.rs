//! The profile curve and its shape: how far the outline reaches towards the nose side per
//! row ([`outwardness`]), smoothed, and the bumps and hollows on it (nose-tip candidates,
//! a hysteresis walk to the next extremum, every windowed extremum with its depth). The
//! midline points are extrema of this one curve, so everything downstream reads it.

use super::config::ProfileConfig;
use super::silhouette::Outline;
use crate::geometry::Facing;

/// How far the profile reaches towards the nose side per row (larger = more anterior):
/// minus the left edge when facing left, the right edge when facing right.
pub(super) fn outwardness(o: &Outline, facing: Facing) -> Vec<Option<f64>> {
    match facing {
        Facing::Left => o.left.iter().map(|v| v.map(|x| -x)).collect(),
        Facing::Right => o.right.clone(),
    }
}

/// Gaussian smoothing of a curve with gaps (gaps stay gaps; weights renormalised).
pub(super) fn smooth(c: &[Option<f64>], sigma: f64) -> Vec<Option<f64>> {
    let r = (sigma * 3.0).ceil() as isize;
    (0..c.len() as isize)
        .map(|i| {
            c[i as usize]?;
            let (mut s, mut ws) = (0.0, 0.0);
            for k in -r..=r {
                let j = i + k;
                if j < 0 || j >= c.len() as isize {
                    continue;
                }
                if let Some(v) = c[j as usize] {
                    let w = (-(k * k) as f64 / (2.0 * sigma * sigma).max(1e-9)).exp();
                    s += w * v;
                    ws += w;
                }
            }
            Some(s / ws)
        })
        .collect()
}

/// Nose-tip candidates: rows where "the curve falls back both above and below" and nothing
/// in either window passes them, with their scores (the smaller of the two falls, pixels);
/// the `count` best, at least the lower window apart, best first.
pub(super) fn nose_tips(
    o: &[Option<f64>],
    up: usize,
    down: usize,
    count: usize,
) -> Vec<(usize, f64)> {
    let mut all: Vec<(usize, f64)> = Vec::new();
    for y in 0..o.len() {
        let Some(v) = o[y] else { continue };
        let lo = y.saturating_sub(up);
        let hi = (y + down).min(o.len() - 1);
        // The whole window must be on the silhouette, or the "fall" is the image edge.
        let above: Option<Vec<f64>> = o[lo..y].iter().copied().collect();
        let below: Option<Vec<f64>> = o[y + 1..=hi].iter().copied().collect();
        let (Some(above), Some(below)) = (above, below) else {
            continue;
        };
        if above.is_empty() || below.is_empty() || y < up {
            continue;
        }
        let fa = v - above.iter().copied().fold(f64::MAX, f64::min);
        let fb = v - below.iter().copied().fold(f64::MAX, f64::min);
        // The nose is the most anterior point nearby: nothing in the windows may pass it.
        if above.iter().chain(&below).any(|u| *u > v) {
            continue;
        }
        all.push((y, fa.min(fb)));
    }
    all.sort_by(|a, b| b.1.total_cmp(&a.1));
    let mut out: Vec<(usize, f64)> = Vec::new();
    for c in all {
        if out.len() == count {
            break;
        }
        if out.iter().all(|k| k.0.abs_diff(c.0) > down) {
            out.push(c);
        }
    }
    out
}

/// The curve minus the straight line from the nasion to the chin's front: `front` (the
/// row above where the chin turns under, [`super::chain::chin_front`]) when it lies in the
/// chin window below the nose tip, else the window's most anterior row, which on a receding
/// chin is the upper lip and tilts the axis so far that the lower lip and the chin stop
/// being bumps. The curve unchanged when the window is off the silhouette.
pub(super) fn detrended(
    o: &[Option<f64>],
    n_y: usize,
    prn_y: usize,
    front: Option<usize>,
    cfg: &ProfileConfig,
) -> Vec<Option<f64>> {
    let l = (prn_y - n_y) as f64;
    let lo = prn_y + (cfg.chin_window.0 * l) as usize;
    let hi = (prn_y + (cfg.chin_window.1 * l) as usize).min(o.len().saturating_sub(1));
    let at = |y: usize| o.get(y).copied().flatten().map(|v| (y, v));
    let chin = front
        .filter(|y| (lo..=hi).contains(y))
        .and_then(at)
        .or_else(|| {
            (lo..=hi)
                .filter_map(at)
                .max_by(|a, b| a.1.total_cmp(&b.1).then(b.0.cmp(&a.0)))
        });
    let (Some((cy, cv)), Some(nv)) = (chin, o.get(n_y).copied().flatten()) else {
        return o.to_vec();
    };
    if cy <= n_y {
        return o.to_vec();
    }
    let slope = (cv - nv) / (cy - n_y) as f64;
    o.iter()
        .enumerate()
        .map(|(y, v)| v.map(|v| v - slope * (y as f64 - n_y as f64)))
        .collect()
}

/// A row found on the profile and its depth (how far the curve turned back), pixels.
pub(super) type RowDepth = (usize, f64);

/// The least anterior row strictly between rows `a` and `b` of the curve and its depth
/// below the lower of the two (pixels); `None` when no row between is below both or the
/// curve has a gap there.
pub(super) fn deepest_between(o: &[Option<f64>], a: usize, b: usize) -> Option<RowDepth> {
    extreme_between(o, a, b, Extremum::Hollow)
}

/// The most anterior row strictly between rows `a` and `b` of the curve and its height
/// above the higher of the two (pixels); `None` when no row between is above both or the
/// curve has a gap there.
pub(super) fn foremost_between(o: &[Option<f64>], a: usize, b: usize) -> Option<RowDepth> {
    extreme_between(o, a, b, Extremum::Bump)
}

/// [`deepest_between`] for a hollow, [`foremost_between`] for a bump.
fn extreme_between(o: &[Option<f64>], a: usize, b: usize, kind: Extremum) -> Option<RowDepth> {
    let sign = match kind {
        Extremum::Bump => -1.0,
        Extremum::Hollow => 1.0,
    };
    let at = |y: usize| o.get(y).copied().flatten().map(|v| sign * v);
    let (va, vb) = (at(a)?, at(b)?);
    let mut best: Option<(usize, f64)> = None;
    for y in a + 1..b {
        let v = at(y)?;
        if best.is_none_or(|(_, bv)| v < bv) {
            best = Some((y, v));
        }
    }
    let (y, v) = best?;
    let depth = va.min(vb) - v;
    (depth > 0.0).then_some((y, depth))
}

/// Which extremum a walk looks for.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum Extremum {
    /// A bump (most anterior).
    Bump,
    /// A hollow (least anterior).
    Hollow,
}

/// Walks the curve from `start` in steps of `dir` (+1 down, -1 up) and returns the next
/// extremum of `kind` (confirmed when the curve turns back by `hyst`) and its depth below
/// or above the walk's start; `None` when the curve ends or `limit` rows pass first.
pub(super) fn walk(
    o: &[Option<f64>],
    start: usize,
    dir: isize,
    kind: Extremum,
    hyst: f64,
    limit: usize,
) -> Option<(usize, f64)> {
    let sign = match kind {
        Extremum::Bump => 1.0,
        Extremum::Hollow => -1.0,
    };
    let v0 = o.get(start).copied().flatten()?;
    let (mut best_y, mut best_v) = (start, sign * v0);
    let mut y = start as isize;
    for _ in 0..limit {
        y += dir;
        if y < 0 || y as usize >= o.len() {
            return None;
        }
        let v = sign * o[y as usize]?;
        if v > best_v {
            best_v = v;
            best_y = y as usize;
        } else if best_v - v >= hyst && best_y != start {
            return Some((best_y, (best_v - sign * v0).abs()));
        }
    }
    None
}

/// One candidate extremum of the lower profile: its row, kind and depth (pixels).
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct Candidate {
    pub(super) row: usize,
    pub(super) kind: Extremum,
    pub(super) depth: f64,
}

/// Every strict local extremum of the curve in `from..=to`: a row that is the most (bump)
/// or least (hollow) anterior within `window` rows each way, with its depth, the smaller of
/// the curve's falls (rises) within the window on either side.
pub(super) fn extrema(o: &[Option<f64>], from: usize, to: usize, window: usize) -> Vec<Candidate> {
    let mut out = Vec::new();
    let to = to.min(o.len().saturating_sub(1));
    for y in from..=to {
        let Some(v) = o[y] else { continue };
        let lo = y.saturating_sub(window);
        let hi = (y + window).min(o.len() - 1);
        for kind in [Extremum::Bump, Extremum::Hollow] {
            let sign = match kind {
                Extremum::Bump => 1.0,
                Extremum::Hollow => -1.0,
            };
            let sv = sign * v;
            let (mut ok, mut fall_a, mut fall_b) = (true, 0.0f64, 0.0f64);
            for (j, u) in o.iter().enumerate().take(hi + 1).skip(lo) {
                let Some(u) = u else {
                    ok = false;
                    break;
                };
                let su = sign * u;
                // Ties go to the first row, so a flat top yields one candidate.
                if su > sv || (su == sv && j < y) {
                    ok = false;
                    break;
                }
                if j < y {
                    fall_a = fall_a.max(sv - su);
                } else if j > y {
                    fall_b = fall_b.max(sv - su);
                }
            }
            let depth = fall_a.min(fall_b);
            if ok && depth > 0.0 {
                out.push(Candidate {
                    row: y,
                    kind,
                    depth,
                });
            }
        }
    }
    out
}
