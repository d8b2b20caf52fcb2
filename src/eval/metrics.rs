//! Detection accuracy against truth: the normalised mean error (NME) of one view with the
//! normalisation of `docs/landmarks.md`, and the set-level summaries built on it (the
//! cumulative error distribution, its area up to a threshold, the failure rate, and how the
//! detector's confidence tracks its error).
//!
//! This is the project's one implementation of NME: `facefit eval`, the detection
//! measurement test and any later tool call it, so their figures agree by construction.
//!
//! Conventions (documented in docs/landmarks.md and the report):
//! - Only points the truth shows in a view are scored; points hidden in truth are skipped.
//! - A point the truth shows but the detector marks hidden (or leaves out) is a *miss* and
//!   scores an error of one normalising length (NME 1.0 for that point), far beyond any
//!   threshold, so missing a point is never cheaper than placing it badly.
//! - A view the detector refused (no face) has no NME. It counts as a failure and as an
//!   infinite error in the CED, AUC and failure rate (so refusing is never better than a
//!   bad answer), and is excluded from the mean and median NME, which describe the views
//!   that were answered; the refusal count is reported beside them.

use crate::geometry::Side;
use crate::geometry::{PixelPoint, View};
use crate::landmarks::file::{LandmarkFile, Observation};
use crate::landmarks::scheme::{LandmarkId, Lateral};
use crate::numeric::median;
use serde::Serialize;

/// The threshold of the failure rate and of the AUC: an NME above 0.08 (8% of the
/// inter-ocular distance on the front) is the usual "failed" bound of the 300-W and
/// Menpo benchmarks, and the one the issue names.
pub const FAILURE_THRESHOLD: f64 = 0.08;

/// Number of equal steps the CED curve is sampled at between 0 and
/// [`CED_MAX`]: 0.001 apart, finer than any difference worth plotting.
pub const CED_STEPS: usize = 100;

/// Largest error the CED curve is sampled to: 0.1, a little past the failure threshold so
/// the plot shows where the curve goes beyond it.
pub const CED_MAX: f64 = 0.1;

/// Number of equal-width confidence bands in [0, 1] for confidence against error.
pub const CONFIDENCE_BANDS: usize = 5;

/// One scored point of one view.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct PointError {
    /// The landmark.
    pub id: LandmarkId,
    /// Error over the view's normalising length (1.0 for a miss).
    pub error: f64,
    /// Error in pixels of the full-size photo (one normalising length for a miss).
    pub error_px: f64,
    /// The detector's confidence when it placed the point; `None` for a miss.
    pub confidence: Option<f64>,
    /// Whether the detector called a visible point hidden (or left it out).
    pub miss: bool,
}

/// One view's detection scored against the truth.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ViewScore {
    /// The normalising length, pixels.
    pub norm_px: f64,
    /// Mean of the points' normalised errors; `None` when the detector refused the view.
    pub nme: Option<f64>,
    /// Every scored point (empty when refused).
    pub points: Vec<PointError>,
}

/// The view's normalising length from the truth: front, the distance between the two
/// exocanthia; side, sqrt(w h) of the bounding box of the truth's seen points.
///
/// `None` when the truth lacks what it needs (an exocanthion hidden, fewer than two side
/// points, or a box of zero area), so the view cannot be scored.
pub fn normaliser(truth: &LandmarkFile, view: View) -> Option<f64> {
    let len = match view {
        View::Front => {
            let l = truth.seen(
                LandmarkId::Lateral(Side::Left, Lateral::Exocanthion),
                View::Front,
            )?;
            let r = truth.seen(
                LandmarkId::Lateral(Side::Right, Lateral::Exocanthion),
                View::Front,
            )?;
            l.distance(r)
        }
        View::Side => {
            let pts: Vec<PixelPoint> = truth
                .observations_in(View::Side)
                .filter_map(|(_, o)| o.position())
                .collect();
            if pts.len() < 2 {
                return None;
            }
            let (x0, x1) = pts
                .iter()
                .fold((f64::MAX, f64::MIN), |(a, b), p| (a.min(p.x), b.max(p.x)));
            let (y0, y1) = pts
                .iter()
                .fold((f64::MAX, f64::MIN), |(a, b), p| (a.min(p.y), b.max(p.y)));
            ((x1 - x0) * (y1 - y0)).sqrt()
        }
    };
    (len.is_finite() && len > 0.0).then_some(len)
}

/// Scores `detected` (or a refusal, `None`) against `truth` in `view`.
///
/// `None` when the truth cannot normalise the view (see [`normaliser`]) or shows no point
/// in it.
pub fn score_view(
    truth: &LandmarkFile,
    detected: Option<&LandmarkFile>,
    view: View,
) -> Option<ViewScore> {
    let norm = normaliser(truth, view)?;
    let scored: Vec<(LandmarkId, PixelPoint)> = truth
        .observations_in(view)
        .filter_map(|(id, o)| o.position().map(|p| (id, p)))
        .collect();
    if scored.is_empty() {
        return None;
    }
    let Some(det) = detected.filter(|d| d.has_view(view)) else {
        return Some(ViewScore {
            norm_px: norm,
            nme: None,
            points: Vec::new(),
        });
    };
    let points: Vec<PointError> = scored
        .iter()
        .map(|(id, t)| match det.observation(*id, view) {
            Some(Observation::Seen(s)) => {
                let px = s.position.distance(*t);
                PointError {
                    id: *id,
                    error: px / norm,
                    error_px: px,
                    confidence: s.confidence,
                    miss: false,
                }
            }
            _ => PointError {
                id: *id,
                error: 1.0,
                error_px: norm,
                confidence: None,
                miss: true,
            },
        })
        .collect();
    let nme = points.iter().map(|p| p.error).sum::<f64>() / points.len() as f64;
    Some(ViewScore {
        norm_px: norm,
        nme: Some(nme),
        points,
    })
}

/// An NME with a refusal as infinity, the convention of the CED, AUC and failure rate.
pub fn nme_or_infinity(nme: Option<f64>) -> f64 {
    nme.unwrap_or(f64::INFINITY)
}

/// The fraction of `errors` at or below `t` (the CED at `t`); 0 for no errors.
pub fn ced_at(errors: &[f64], t: f64) -> f64 {
    if errors.is_empty() {
        return 0.0;
    }
    errors.iter().filter(|e| **e <= t).count() as f64 / errors.len() as f64
}

/// The CED sampled at `steps + 1` equal steps from 0 to `max`: `(threshold, fraction)`.
pub fn ced_curve(errors: &[f64], max: f64, steps: usize) -> Vec<(f64, f64)> {
    (0..=steps)
        .map(|k| {
            let t = max * k as f64 / steps.max(1) as f64;
            (t, ced_at(errors, t))
        })
        .collect()
}

/// The area under the CED from 0 to `limit`, divided by `limit` (1 when every error is 0).
///
/// Computed exactly, not from samples: the CED is a step function rising by 1/n at each
/// error, so its integral up to `limit` is the sum over the errors below `limit` of
/// `(limit - e) / n`.
pub fn auc(errors: &[f64], limit: f64) -> f64 {
    if errors.is_empty() || limit <= 0.0 {
        return 0.0;
    }
    let area: f64 = errors.iter().map(|e| (limit - e).max(0.0)).sum();
    area / (errors.len() as f64 * limit)
}

/// The fraction of `errors` above `threshold` (a refusal, infinity, is above).
pub fn failure_rate(errors: &[f64], threshold: f64) -> f64 {
    if errors.is_empty() {
        return 0.0;
    }
    errors.iter().filter(|e| **e > threshold).count() as f64 / errors.len() as f64
}

/// Mean of finite values; `None` when there are none.
pub fn mean(values: &[f64]) -> Option<f64> {
    let v: Vec<f64> = values.iter().copied().filter(|x| x.is_finite()).collect();
    (!v.is_empty()).then(|| v.iter().sum::<f64>() / v.len() as f64)
}

/// Ranks 1..=n with ties given their mean rank, as Spearman's coefficient needs.
fn ranks(values: &[f64]) -> Vec<f64> {
    let mut order: Vec<usize> = (0..values.len()).collect();
    order.sort_by(|a, b| values[*a].total_cmp(&values[*b]));
    let mut out = vec![0.0; values.len()];
    let mut i = 0;
    while i < order.len() {
        let mut j = i;
        while j + 1 < order.len() && values[order[j + 1]] == values[order[i]] {
            j += 1;
        }
        let rank = 0.5 * ((i + 1) as f64 + (j + 1) as f64);
        for k in &order[i..=j] {
            out[*k] = rank;
        }
        i = j + 1;
    }
    out
}

/// Spearman's rank correlation of `pairs` (the Pearson correlation of their ranks); `None`
/// for fewer than two pairs or when either side is constant.
pub fn spearman(pairs: &[(f64, f64)]) -> Option<f64> {
    if pairs.len() < 2 {
        return None;
    }
    let a = ranks(&pairs.iter().map(|p| p.0).collect::<Vec<_>>());
    let b = ranks(&pairs.iter().map(|p| p.1).collect::<Vec<_>>());
    let n = a.len() as f64;
    let (ma, mb) = (a.iter().sum::<f64>() / n, b.iter().sum::<f64>() / n);
    let cov: f64 = a.iter().zip(&b).map(|(x, y)| (x - ma) * (y - mb)).sum();
    let va: f64 = a.iter().map(|x| (x - ma).powi(2)).sum();
    let vb: f64 = b.iter().map(|y| (y - mb).powi(2)).sum();
    (va > 0.0 && vb > 0.0).then(|| cov / (va * vb).sqrt())
}

/// One confidence band's points.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ConfidenceBand {
    /// Lower edge of the band (inclusive).
    pub from: f64,
    /// Upper edge (exclusive, except the last band's 1.0).
    pub to: f64,
    /// Points in the band.
    pub count: usize,
    /// Their mean normalised error; `None` when empty.
    pub mean_error: Option<f64>,
    /// Their median normalised error; `None` when empty.
    pub median_error: Option<f64>,
}

/// Points by confidence in [`CONFIDENCE_BANDS`] equal bands, from `(confidence, error)`
/// pairs; a confidence of exactly 1 falls in the last band.
pub fn confidence_bands(pairs: &[(f64, f64)]) -> Vec<ConfidenceBand> {
    let width = 1.0 / CONFIDENCE_BANDS as f64;
    (0..CONFIDENCE_BANDS)
        .map(|b| {
            let errs: Vec<f64> = pairs
                .iter()
                .filter(|(c, _)| band_of(*c) == b)
                .map(|(_, e)| *e)
                .collect();
            ConfidenceBand {
                from: b as f64 * width,
                to: (b + 1) as f64 * width,
                count: errs.len(),
                mean_error: mean(&errs),
                median_error: median(&errs),
            }
        })
        .collect()
}

fn band_of(confidence: f64) -> usize {
    ((confidence.clamp(0.0, 1.0) * CONFIDENCE_BANDS as f64) as usize).min(CONFIDENCE_BANDS - 1)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::Facing;
    use crate::landmarks::file::{PointObservations, Source, ViewInfo, Views};
    use crate::landmarks::scheme::Midline;
    use std::collections::BTreeMap;

    const EX_L: LandmarkId = LandmarkId::Lateral(Side::Left, Lateral::Exocanthion);
    const EX_R: LandmarkId = LandmarkId::Lateral(Side::Right, Lateral::Exocanthion);
    const PRN: LandmarkId = LandmarkId::Midline(Midline::Pronasale);
    const STO: LandmarkId = LandmarkId::Midline(Midline::Stomion);

    fn file(
        front: &[(LandmarkId, Option<(f64, f64)>)],
        side: &[(LandmarkId, Option<(f64, f64)>)],
    ) -> LandmarkFile {
        let mut points: BTreeMap<LandmarkId, PointObservations> = BTreeMap::new();
        for (view, list) in [(View::Front, front), (View::Side, side)] {
            for (id, p) in list {
                let obs = match p {
                    Some((x, y)) => Observation::auto(PixelPoint::new(*x, *y), 0.5),
                    None => Observation::hidden(Source::Auto),
                };
                points.entry(*id).or_default().set(view, Some(obs));
            }
        }
        let info = |facing| ViewInfo::new("x.png", 1000, 1000, None, facing);
        let views = Views::new(
            (!front.is_empty()).then(|| info(None)),
            (!side.is_empty()).then(|| info(Some(Facing::Left))),
        );
        LandmarkFile::new("t", views, points).unwrap()
    }

    #[test]
    fn front_nme_is_the_mean_error_over_the_outer_eye_corner_distance() {
        // Exocanthia 100 px apart; the detector is 10 px off on one, 0 on the other, and
        // 3-4-5 = 5 px off on the nose tip: errors 0.1, 0, 0.05, mean 0.05.
        let truth = file(
            &[
                (EX_L, Some((600.0, 400.0))),
                (EX_R, Some((500.0, 400.0))),
                (PRN, Some((550.0, 500.0))),
            ],
            &[],
        );
        let got = file(
            &[
                (EX_L, Some((610.0, 400.0))),
                (EX_R, Some((500.0, 400.0))),
                (PRN, Some((553.0, 504.0))),
            ],
            &[],
        );
        let s = score_view(&truth, Some(&got), View::Front).unwrap();
        assert_eq!(s.norm_px, 100.0);
        assert!((s.nme.unwrap() - 0.05).abs() < 1e-12, "{:?}", s.nme);
        let prn = s.points.iter().find(|p| p.id == PRN).unwrap();
        assert!((prn.error_px - 5.0).abs() < 1e-12);
    }

    #[test]
    fn side_nme_uses_the_square_root_of_the_truth_boxs_area() {
        // Truth box 100 x 400 px: sqrt = 200. One point 20 px off: (0.1 + 0) / 2 = 0.05.
        let truth = file(
            &[],
            &[(PRN, Some((100.0, 100.0))), (STO, Some((200.0, 500.0)))],
        );
        let got = file(
            &[],
            &[(PRN, Some((100.0, 120.0))), (STO, Some((200.0, 500.0)))],
        );
        let s = score_view(&truth, Some(&got), View::Side).unwrap();
        assert_eq!(s.norm_px, 200.0);
        assert!((s.nme.unwrap() - 0.05).abs() < 1e-12);
    }

    #[test]
    fn a_visible_point_called_hidden_costs_one_normalising_length_and_truth_hidden_ones_are_skipped(
    ) {
        let truth = file(
            &[
                (EX_L, Some((600.0, 400.0))),
                (EX_R, Some((500.0, 400.0))),
                (PRN, Some((550.0, 500.0))),
                (STO, None),
            ],
            &[],
        );
        let got = file(
            &[
                (EX_L, Some((600.0, 400.0))),
                (EX_R, Some((500.0, 400.0))),
                (PRN, None),
                (STO, Some((0.0, 0.0))),
            ],
            &[],
        );
        let s = score_view(&truth, Some(&got), View::Front).unwrap();
        assert_eq!(s.points.len(), 3, "the truth-hidden stomion is not scored");
        assert!((s.nme.unwrap() - 1.0 / 3.0).abs() < 1e-12);
        let prn = s.points.iter().find(|p| p.id == PRN).unwrap();
        assert!(prn.miss && prn.error_px == 100.0);
    }

    #[test]
    fn a_refused_view_has_no_nme_and_counts_as_infinite_error() {
        let truth = file(
            &[(EX_L, Some((600.0, 400.0))), (EX_R, Some((500.0, 400.0)))],
            &[],
        );
        let s = score_view(&truth, None, View::Front).unwrap();
        assert_eq!(s.nme, None);
        assert_eq!(nme_or_infinity(s.nme), f64::INFINITY);
        assert!(
            score_view(&truth, None, View::Side).is_none(),
            "no side truth"
        );
    }

    #[test]
    fn ced_auc_and_failure_rate_match_hand_computed_values() {
        // Errors 0, 0.04, 0.1 and a refusal (infinity), limit 0.08:
        // area = (0.08 + 0.04 + 0 + 0) / 4 = 0.03; AUC = 0.03 / 0.08 = 0.375.
        let e = [0.0, 0.04, 0.1, f64::INFINITY];
        assert!((auc(&e, 0.08) - 0.375).abs() < 1e-12);
        assert_eq!(failure_rate(&e, 0.08), 0.5);
        assert_eq!(ced_at(&e, 0.04), 0.5);
        assert_eq!(ced_at(&e, 0.039), 0.25);
        let curve = ced_curve(&e, 0.1, 10);
        assert_eq!(curve.len(), 11);
        assert_eq!(curve[0], (0.0, 0.25));
        assert_eq!(curve[10].1, 0.75);
        assert_eq!(mean(&e), Some(0.14 / 3.0));
        assert_eq!(median(&e), Some(0.04));
        assert_eq!(median(&[0.0, 0.04, 0.1, 0.2]), Some(0.07));
        assert_eq!(auc(&[0.0], 0.08), 1.0);
    }

    #[test]
    fn spearman_is_one_for_a_monotone_relation_and_handles_ties() {
        let up: Vec<(f64, f64)> = (0..5).map(|i| (i as f64, (i as f64).exp())).collect();
        assert!((spearman(&up).unwrap() - 1.0).abs() < 1e-12);
        let down: Vec<(f64, f64)> = up.iter().map(|(a, b)| (*a, -b)).collect();
        assert!((spearman(&down).unwrap() + 1.0).abs() < 1e-12);
        // Ranks with ties: [1.5, 1.5, 3] against [1, 2, 3]: r = 0.866...
        let tied = [(0.0, 1.0), (0.0, 2.0), (1.0, 3.0)];
        assert!((spearman(&tied).unwrap() - 3f64.sqrt() / 2.0).abs() < 1e-12);
        assert_eq!(spearman(&[(1.0, 1.0), (1.0, 2.0)]), None);
    }

    #[test]
    fn confidence_bands_split_zero_to_one_in_fifths() {
        let b = confidence_bands(&[(0.0, 0.3), (0.19, 0.1), (0.5, 0.05), (1.0, 0.01)]);
        assert_eq!(b.len(), CONFIDENCE_BANDS);
        assert_eq!(b[0].count, 2);
        assert!((b[0].mean_error.unwrap() - 0.2).abs() < 1e-12);
        assert_eq!(b[2].count, 1);
        assert_eq!(b[4].count, 1);
        assert_eq!(b[1].mean_error, None);
    }
}
