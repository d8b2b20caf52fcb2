//! The midline chain on the profile curve: the nasion and glabella walked up from the nose
//! tip (every hollow offered, the brow test first), and the lower chain (subnasale, lips,
//! stomion, pogonion) as the best ordered assignment of the curve's extrema to the generic
//! face's rows, by dynamic programming over a range of lower-face scales. An assignment,
//! not a greedy walk, so one weak or missing lip costs that point and not every one below.

use super::config::ProfileConfig;
use super::curve::{extrema, walk, Candidate, Extremum, RowDepth};
use crate::detect::prior::ShapePrior;
use crate::landmarks::scheme::{LandmarkId, Midline};

/// The hollows a walk up the curve from the nose tip visits, lowest first, each with the
/// brow bump above it: at most [`ProfileConfig::nasion_tries`], each walk going on from
/// the next bump up, however far.
pub(super) fn hollows_above_tip(
    o: &[Option<f64>],
    prn_y: usize,
    hyst: f64,
    long: usize,
    cfg: &ProfileConfig,
) -> Vec<(usize, f64, Option<RowDepth>)> {
    let mut out = Vec::new();
    let mut from = prn_y;
    for _ in 0..cfg.nasion_tries {
        let Some((n_y, d)) = walk(o, from, -1, Extremum::Hollow, hyst, long) else {
            break;
        };
        let reach = ((prn_y - n_y) as f64 * cfg.glabella_reach) as usize;
        let g = walk(o, n_y, -1, Extremum::Bump, hyst, reach.max(1));
        out.push((n_y, d, g));
        match walk(o, n_y, -1, Extremum::Bump, hyst, long) {
            Some((b_y, _)) => from = b_y,
            None => break,
        }
    }
    out
}

/// Of `hollows` (from [`hollows_above_tip`]), the nasion and glabella: the first whose
/// following bump rises by at least [`ProfileConfig::brow_rise`] of the hollow's depth below
/// the tip (a hump on the nasal dorsum makes a shallow hollow and a small rise; the brow
/// rises well above the nasion); the first hollow when none qualifies; `None` without a
/// nose tip on the curve.
pub(super) fn brow_tested(
    hollows: &[(usize, f64, Option<RowDepth>)],
    o: &[Option<f64>],
    prn_y: usize,
    cfg: &ProfileConfig,
) -> Option<(usize, f64, Option<RowDepth>)> {
    let tip = o.get(prn_y).copied().flatten()?;
    let passes = |&&(n_y, _, g): &&(usize, f64, Option<RowDepth>)| {
        let depth = o[n_y].map_or(0.0, |v| tip - v);
        g.is_some_and(|(_, rise)| rise >= cfg.brow_rise * depth)
    };
    hollows
        .iter()
        .find(passes)
        .or_else(|| hollows.first())
        .copied()
}

/// Every nasion the walk up from the nose tip visits ([`hollows_above_tip`]), the one
/// [`brow_tested`] picks first. Each is read through to a whole chain and the chain that
/// best keeps a face's proportions wins: a hump on the dorsum whose next bump rises enough
/// passes the brow test, and a forehead sloping back from a hidden glabella fails it, and
/// either way the nose length, which scales the whole lower chain, is then wrong.
pub(super) fn nasion_options(
    o: &[Option<f64>],
    prn_y: usize,
    hyst: f64,
    long: usize,
    cfg: &ProfileConfig,
) -> Vec<(usize, f64, Option<RowDepth>)> {
    let hollows = hollows_above_tip(o, prn_y, hyst, long, cfg);
    let mut out: Vec<_> = brow_tested(&hollows, o, prn_y, cfg).into_iter().collect();
    for h in hollows {
        if out.iter().all(|(y, ..)| *y != h.0) {
            out.push(h);
        }
    }
    out
}

/// The lower profile's features in their order down the face, with the extremum kind each
/// is; `None` is the labiomental sulcus, the hollow between the lower lip and the chin. It
/// is no landmark, but left out of the chain its hollow (often the deepest of the lower
/// face) is taken for the stomion and every point below slides onto the next feature.
pub(super) const LOWER_CHAIN: [(Option<Midline>, Extremum); 6] = [
    (Some(Midline::Subnasale), Extremum::Hollow),
    (Some(Midline::LabraleSuperius), Extremum::Bump),
    (Some(Midline::Stomion), Extremum::Hollow),
    (Some(Midline::LabraleInferius), Extremum::Bump),
    (None, Extremum::Hollow),
    (Some(Midline::Pogonion), Extremum::Bump),
];
/// Where the labiomental sulcus lies between the lower lip and the pogonion, as a fraction
/// of their distance: about halfway (the generic face has no point there).
pub(super) const SULCUS_AT: f64 = 0.5;

/// The chin's front: the most anterior row just above where the outline first recedes by
/// [`ProfileConfig::underside_drop`] within [`ProfileConfig::underside_window`] rows below
/// the subnasale (the first hollow under the nose tip), which is the chin turning under to
/// the throat; `None` when the curve leaves the silhouette or the image first. The lower
/// chain ends there: below it lie the throat and the collar, whose bumps are no lips, and
/// the chin's height tells the lower face's length, which the nose alone mis-predicts on a
/// long or short chin.
pub(super) fn chin_front(
    o: &[Option<f64>],
    prn_y: usize,
    nose: f64,
    hyst: f64,
    cfg: &ProfileConfig,
) -> Option<usize> {
    let w = (cfg.underside_window * nose).round().max(1.0) as usize;
    let drop = cfg.underside_drop * nose;
    let reach = (nose * cfg.chin_reach * cfg.lower_scale.1) as usize;
    let (start, _) = walk(o, prn_y, 1, Extremum::Hollow, hyst, reach)?;
    for y in start..(prn_y + reach).min(o.len()) {
        let v = o[y]?;
        if y + w >= o.len() {
            return None;
        }
        // Rows off the silhouette below the chin (a gap to the collar) count as receded.
        let lowest = o[y..=y + w]
            .iter()
            .map(|u| u.unwrap_or(f64::NEG_INFINITY))
            .fold(f64::INFINITY, f64::min);
        if v - lowest >= drop {
            return (y..=y + w)
                .filter_map(|r| o[r].map(|u| (r, u)))
                .max_by(|a, b| a.1.total_cmp(&b.1).then(b.0.cmp(&a.0)))
                .map(|(r, _)| r);
        }
    }
    None
}

/// One assignment of the lower chain's points to candidate extrema at one lower-face scale:
/// its total log score, the candidate each point took (`None`: left to the prior), each
/// point's own log score and the rows predicted at that scale.
#[derive(Clone, Debug, PartialEq)]
pub(super) struct ChainFit {
    total: f64,
    picks: Vec<Option<usize>>,
    scores: Vec<f64>,
    predicted: Vec<f64>,
}

/// The lower-face scales tried: geometric steps across [`ProfileConfig::lower_scale`].
pub(super) fn lower_scales(cfg: &ProfileConfig) -> Vec<f64> {
    let (lo, hi) = cfg.lower_scale;
    let step = cfg.lower_scale_step.max(1.0 + f64::EPSILON);
    let mut out = vec![1.0];
    let mut f = step;
    while f <= hi {
        out.push(f);
        f *= step;
    }
    let mut f = 1.0 / step;
    while f >= lo {
        out.push(f);
        f /= step;
    }
    out
}

/// The best ordered assignment (dynamic programming) of `cands` to the lower chain given
/// each point's predicted row; `unit` is the nose length at this scale (pixels).
pub(super) fn assign_chain(
    cands: &[Candidate],
    predicted: &[f64],
    prn_y: usize,
    unit: f64,
    hyst: f64,
    miss: f64,
    cfg: &ProfileConfig,
) -> ChainFit {
    let score = |k: usize, c: &Candidate| -> f64 {
        let conf = c.depth / (c.depth + cfg.depth_half * hyst);
        let sigma =
            (cfg.chain_spread * (predicted[k] - prn_y as f64) + cfg.chain_floor * unit).max(hyst);
        let z = (c.row as f64 - predicted[k]) / sigma;
        conf.ln() - 0.5 * z * z
    };
    // best[k][state]: the best score of the first k points with the last assigned
    // candidate `state - 1` (0: none yet), and the choice that led there.
    let n = cands.len() + 1;
    let len = LOWER_CHAIN.len();
    let mut best = vec![vec![f64::NEG_INFINITY; n]; len + 1];
    let mut from = vec![vec![(0usize, None::<usize>); n]; len + 1];
    best[0][0] = 0.0;
    for (k, (_, kind)) in LOWER_CHAIN.iter().enumerate() {
        for st in 0..n {
            let b = best[k][st];
            if b == f64::NEG_INFINITY {
                continue;
            }
            if b + miss > best[k + 1][st] {
                best[k + 1][st] = b + miss;
                from[k + 1][st] = (st, None);
            }
            for (ci, c) in cands.iter().enumerate().skip(st) {
                if c.kind != *kind {
                    continue;
                }
                let v = b + score(k, c);
                if v > best[k + 1][ci + 1] {
                    best[k + 1][ci + 1] = v;
                    from[k + 1][ci + 1] = (st, Some(ci));
                }
            }
        }
    }
    let mut st = (0..n)
        .max_by(|a, b| best[len][*a].total_cmp(&best[len][*b]))
        .unwrap_or(0);
    let total = best[len][st];
    let mut picks = vec![None; len];
    for k in (1..=len).rev() {
        let (prev, pick) = from[k][st];
        picks[k - 1] = pick;
        st = prev;
    }
    let scores = picks
        .iter()
        .enumerate()
        .map(|(k, p)| p.map_or(miss, |ci| score(k, &cands[ci])))
        .collect();
    ChainFit {
        total,
        picks,
        scores,
        predicted: predicted.to_vec(),
    }
}

/// What the lower face's rows are predicted from: a nasion-to-nose-tip height (`unit`,
/// pixels; the generic face's lower features lie at fixed multiples of it) and the log
/// spread of the lower face's true scale about it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct LowerScale {
    pub(super) unit: f64,
    pub(super) sigma: f64,
}

impl LowerScale {
    /// From the face's own nose, `nose` rows from nasion to tip: lower faces vary against
    /// the nose by [`ProfileConfig::lower_scale_sigma`].
    pub(super) fn of_nose(nose: f64, cfg: &ProfileConfig) -> Self {
        Self {
            unit: nose,
            sigma: cfg.lower_scale_sigma,
        }
    }

    /// Combined with the profile cascade's box, `box_h` pixels high around this face: the
    /// box implies the nose-tip-to-menton height ([`FacingConfig::box_per_lower_face`]),
    /// with a log spread of [`FacingConfig::box_scale_sigma`]; the two estimates are
    /// weighed by their inverse variances (in log scale). A nasion misread on a lens of
    /// glasses or a dorsal hump then no longer sets the lips' rows alone. `self` unchanged
    /// when the generic face's nose or lower face has no height.
    ///
    /// [`FacingConfig::box_per_lower_face`]: super::FacingConfig::box_per_lower_face
    /// [`FacingConfig::box_scale_sigma`]: super::FacingConfig::box_scale_sigma
    pub(super) fn with_box(self, box_h: f64, prior: &ShapePrior, cfg: &ProfileConfig) -> Self {
        let Some(by_box) = nose_of_box(box_h, prior, cfg).filter(|_| self.unit > 0.0) else {
            return self;
        };
        let (wn, wb) = (self.sigma.powi(-2), cfg.facing.box_scale_sigma.powi(-2));
        let log_unit = (wn * self.unit.ln() + wb * by_box.ln()) / (wn + wb);
        Self {
            unit: log_unit.exp(),
            sigma: (wn + wb).powf(-0.5),
        }
    }
}

/// The nasion-to-nose-tip height (pixels) that a profile box `box_h` pixels high implies,
/// through the generic face's proportions and [`FacingConfig::box_per_lower_face`];
/// `None` when the generic face's nose or lower face has no height.
///
/// [`FacingConfig::box_per_lower_face`]: super::FacingConfig::box_per_lower_face
pub(super) fn nose_of_box(box_h: f64, prior: &ShapePrior, cfg: &ProfileConfig) -> Option<f64> {
    let my = |m| prior.get(LandmarkId::Midline(m)).1;
    let nose = my(Midline::Pronasale) - my(Midline::Nasion);
    let lower = my(Midline::Menton) - my(Midline::Pronasale);
    (nose > 0.0 && lower > 0.0 && box_h > 0.0)
        .then(|| box_h / cfg.facing.box_per_lower_face * nose / lower)
}

/// The subnasale, lips, stomion and pogonion as the best ordered assignment of the lower
/// profile's extrema to them (dynamic programming): each point scores the log of its
/// extremum's depth confidence plus a Gaussian log-prior on its row, the generic face's
/// height below the nose tip scaled by `scale`'s unit with a spread of
/// [`ProfileConfig::chain_spread`] of that height below the tip; a point may also be left
/// unassigned at the log of [`ProfileConfig::prior_confidence`], placed at its prior row
/// between its neighbours. One weak or missing lip then costs that point, not the chain
/// (a greedy walk, missing one, slides every point below onto the next feature). The
/// assignment is made at each lower-face scale of [`ProfileConfig::lower_scale`]
/// (log-normal prior of `scale`'s spread) and the best kept. Returns (point,
/// row, confidence, ambiguity), the last the best assignment's posterior against the
/// runner-up for the points on which they differ (1 elsewhere).
pub(super) fn lower_chain(
    o: &[Option<f64>],
    prn_y: usize,
    scale: LowerScale,
    hyst: f64,
    prior: &ShapePrior,
    cfg: &ProfileConfig,
) -> Vec<(Midline, usize, f64, f64)> {
    let nose = scale.unit;
    let Some(offsets) = chain_offsets(prior, nose) else {
        return Vec::new();
    };
    let reach = (nose * cfg.chin_reach * cfg.lower_scale.1) as usize;
    let window = ((cfg.extremum_window * nose).round() as usize).max(2);
    let front = chin_front(o, prn_y, nose, hyst, cfg);
    let last = front.map_or(prn_y + reach, |f| f + window);
    let cands: Vec<Candidate> = extrema(o, prn_y + 1, last, window)
        .into_iter()
        .filter(|c| c.depth >= cfg.chain_min_depth * hyst)
        .collect();
    // The lower-face scale the chin's front implies, taking it for the pogonion.
    let chin_scale = front
        .zip(offsets.last())
        .and_then(|(f, pog)| (*pog > 0.0 && f > prn_y).then(|| (f - prn_y) as f64 / pog));
    let miss = cfg.prior_confidence.ln();
    // The lower face's length relative to the nose varies from face to face by far more
    // than the spacing of its features relative to each other: the chain is assigned at
    // each of a range of lower-face scales and the best assignment, with a log-normal
    // prior on the scale, wins.
    let fits: Vec<ChainFit> = lower_scales(cfg)
        .into_iter()
        .map(|f| {
            let predicted: Vec<f64> = offsets.iter().map(|d| prn_y as f64 + f * d).collect();
            let fit = assign_chain(&cands, &predicted, prn_y, nose * f, hyst, miss, cfg);
            let mut total = fit.total - 0.5 * (f.ln() / scale.sigma).powi(2);
            if let Some(c) = chin_scale {
                total -= 0.5 * ((f / c).ln() / cfg.chin_scale_sigma).powi(2);
            }
            ChainFit { total, ..fit }
        })
        .collect();
    chain_points(&fits, &cands, prn_y, cfg)
}

/// Each lower-chain feature's height below the nose tip (pixels) on the generic face
/// scaled to a nose of `nose` rows, the sulcus [`SULCUS_AT`] of the way from the lower
/// lip to the pogonion; `None` when either nose length is not positive.
fn chain_offsets(prior: &ShapePrior, nose: f64) -> Option<Vec<f64>> {
    let my = |m| prior.get(LandmarkId::Midline(m)).1;
    let model_nose = my(Midline::Pronasale) - my(Midline::Nasion);
    if model_nose <= 0.0 || nose <= 0.0 {
        return None;
    }
    let s = nose / model_nose;
    let below = |m| s * (my(m) - my(Midline::Pronasale));
    Some(
        LOWER_CHAIN
            .iter()
            .map(|(m, _)| match m {
                Some(m) => below(*m),
                None => {
                    let (li, pg) = (below(Midline::LabraleInferius), below(Midline::Pogonion));
                    li + SULCUS_AT * (pg - li)
                }
            })
            .collect(),
    )
}

/// The points of the best of `fits` as (point, row, confidence, ambiguity): a point left
/// to the prior at its predicted row between the neighbours that were found.
fn chain_points(
    fits: &[ChainFit],
    cands: &[Candidate],
    prn_y: usize,
    cfg: &ProfileConfig,
) -> Vec<(Midline, usize, f64, f64)> {
    let Some(ChainFit {
        picks,
        predicted,
        scores,
        total,
    }) = fits
        .iter()
        .max_by(|a, b| a.total.total_cmp(&b.total))
        .cloned()
    else {
        return Vec::new();
    };
    // The confidence of a point the runner-up assignment (the best one that differs) puts
    // elsewhere is scaled by the best's posterior against it, 1 / (1 + e^-margin): an
    // assignment barely ahead of another is a coin toss for the points they disagree on.
    let runner = fits
        .iter()
        .filter(|f| f.picks != picks)
        .max_by(|a, b| a.total.total_cmp(&b.total));
    let ambiguity = |k: usize| -> f64 {
        match runner {
            Some(r) if r.picks[k] != picks[k] => 1.0 / (1.0 + (r.total - total).exp()),
            _ => 1.0,
        }
    };
    let mut out = Vec::new();
    for (k, (m, _)) in LOWER_CHAIN.iter().enumerate() {
        let Some(m) = m else { continue };
        match picks[k] {
            Some(ci) => {
                out.push((*m, cands[ci].row, scores[k].exp(), ambiguity(k)));
            }
            None => {
                // Between the neighbours that were found.
                let lo = picks[..k]
                    .iter()
                    .rev()
                    .flatten()
                    .next()
                    .map_or(prn_y, |ci| cands[*ci].row);
                let hi = picks[k + 1..]
                    .iter()
                    .flatten()
                    .next()
                    .map_or(usize::MAX, |ci| cands[*ci].row);
                let row = (predicted[k].round().max(0.0) as usize)
                    .clamp(lo + 1, hi.saturating_sub(1).max(lo + 1));
                out.push((*m, row, cfg.prior_confidence, ambiguity(k)));
            }
        }
    }
    out
}
