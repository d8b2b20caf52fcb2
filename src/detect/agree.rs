//! Cross-view agreement. Both photos are orthographic views of the same head (paper eq. 4),
//! so a point's image height in the side photo is an affine function of its height in the
//! front photo: `v2 = (c2 / c1) v1 + (ty2 - c2/c1 ty1)`, whatever the scales and offsets.
//! Fitting that line robustly through every point seen in both views (the midline and the
//! near side's lateral points) recovers the relative scale and offset; a point whose two
//! heights disagree with it is wrong in at least one view, so its confidence is lowered in
//! both by how far off it is, and where the side view is clearly more confident the front
//! takes the height it implies (the refinement; the side's points stay on its silhouette,
//! which a new height alone would take them off). A robust line rather than the fitter's
//! full projection recovery because at this stage no 3D positions are known, only the
//! heights' consistency.

use super::{Finding, ViewDetection};
use crate::landmarks::scheme::LandmarkId;
use crate::model::FaceModel;

/// Tunables of the cross-check.
#[derive(Clone, Debug, PartialEq)]
pub struct AgreeConfig {
    /// Disagreement (fraction of the side view's vertical span of the shared points) at
    /// which confidence is multiplied by exp(-1/2): 3% is ~5 mm on a face, well above
    /// careful clicking and well below a feature mistaken for its neighbour.
    pub tolerance: f64,
    /// Iterations of the robust (Cauchy-weighted) line fit.
    pub iterations: usize,
    /// Smallest factor applied, so a disagreeing point keeps some confidence: the other
    /// view may be the wrong one.
    pub min_factor: f64,
    /// Fewest shared points for a check.
    pub min_points: usize,
    /// A point whose agreement factor is at most this is refined...
    pub refine_below: f64,
    /// ...when one view is more confident than the other by at least this.
    pub refine_margin: f64,
    /// Confidence of a refined point relative to the view it was taken from.
    pub derived_factor: f64,
}

impl Default for AgreeConfig {
    fn default() -> Self {
        Self {
            tolerance: 0.03,
            iterations: 5,
            min_factor: 0.25,
            min_points: 4,
            refine_below: 0.5,
            refine_margin: 0.15,
            derived_factor: 0.6,
        }
    }
}

fn seen(d: &ViewDetection, id: LandmarkId) -> Option<(f64, f64)> {
    match d.points.get(&id)? {
        Finding::Seen {
            position,
            confidence,
        } => Some((position.y, *confidence)),
        Finding::Hidden => None,
    }
}

/// The robust line `v_side = slope v_front + offset` through the points both views see.
#[derive(Clone, Debug, PartialEq)]
pub struct HeightLine {
    /// Side pixels per front pixel (c2 / c1).
    pub slope: f64,
    /// Side-view offset.
    pub offset: f64,
    /// Each shared point's residual, side pixels.
    pub residuals: Vec<(LandmarkId, f64)>,
    /// The tolerance used, side pixels.
    pub tolerance: f64,
}

/// The fitted line through the shared points and each point's residual (side pixels);
/// `None` with too few points.
pub fn height_line(
    front: &ViewDetection,
    side: &ViewDetection,
    cfg: &AgreeConfig,
) -> Option<HeightLine> {
    let shared: Vec<(LandmarkId, f64, f64, f64)> = LandmarkId::all()
        .filter_map(|id| {
            let (f, cf) = seen(front, id)?;
            let (s, cs) = seen(side, id)?;
            Some((id, f, s, cf.min(cs).max(1e-3)))
        })
        .collect();
    if shared.len() < cfg.min_points {
        return None;
    }
    let (lo, hi) = shared
        .iter()
        .fold((f64::MAX, f64::MIN), |(l, h), p| (l.min(p.2), h.max(p.2)));
    let tau = (cfg.tolerance * (hi - lo)).max(1.0);
    let mut robust = vec![1.0; shared.len()];
    let (mut a, mut b) = (1.0, 0.0);
    for _ in 0..cfg.iterations {
        let (mut sw, mut sx, mut sy, mut sxx, mut sxy) = (0.0, 0.0, 0.0, 0.0, 0.0);
        for (k, (_, f, s, w)) in shared.iter().enumerate() {
            let w = w * robust[k];
            sw += w;
            sx += w * f;
            sy += w * s;
            sxx += w * f * f;
            sxy += w * f * s;
        }
        let det = sw * sxx - sx * sx;
        if det.abs() < f64::EPSILON {
            return None;
        }
        a = (sw * sxy - sx * sy) / det;
        b = (sy - a * sx) / sw;
        for (k, (_, f, s, _)) in shared.iter().enumerate() {
            let r = (s - (a * f + b)) / tau;
            robust[k] = 1.0 / (1.0 + r * r);
        }
    }
    let residuals = shared
        .iter()
        .map(|(id, f, s, _)| (*id, s - (a * f + b)))
        .collect();
    Some(HeightLine {
        slope: a,
        offset: b,
        residuals,
        tolerance: tau,
    })
}

/// Lowers the confidence of points whose heights disagree between the views; returns the
/// adjusted detections and warnings.
pub fn cross_check(
    front: &ViewDetection,
    side: &ViewDetection,
    _generic: &FaceModel,
    cfg: &AgreeConfig,
) -> (ViewDetection, ViewDetection, Vec<String>) {
    let (mut f2, mut s2) = (front.clone(), side.clone());
    let mut warnings = Vec::new();
    let Some(HeightLine {
        slope: a,
        residuals,
        tolerance: tau,
        ..
    }) = height_line(front, side, cfg)
    else {
        return (f2, s2, warnings);
    };
    if a.partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater) {
        warnings.push(
            "front and side photos disagree on which way is up; confidences not cross-checked"
                .into(),
        );
        return (f2, s2, warnings);
    }
    let b = height_line(front, side, cfg).map_or(0.0, |l| l.offset);
    let mut off = Vec::new();
    let mut moved = Vec::new();
    for (id, r) in residuals {
        let factor = (-0.5 * (r / tau).powi(2)).exp().max(cfg.min_factor);
        if factor < 0.5 {
            off.push(id.to_string());
        }
        let (Some((yf, cf)), Some((ys, cs))) = (seen(front, id), seen(side, id)) else {
            continue;
        };
        // Refine: far off the line, the less confident view takes the height the more
        // confident one implies, with a confidence derived from it.
        let refine = factor <= cfg.refine_below && (cf - cs).abs() >= cfg.refine_margin;
        // Only the front is ever moved: a side point lies on the profile's silhouette (the
        // midline) or was placed from it, and a new height alone would take it off the
        // outline.
        for (d, mine, other, new_y, movable) in [
            (&mut f2, cf, cs, (ys - b) / a, true),
            (&mut s2, cs, cf, a * yf + b, false),
        ] {
            if let Some(Finding::Seen {
                position,
                confidence,
            }) = d.points.get_mut(&id)
            {
                if refine && movable && mine < other {
                    position.y = new_y;
                    *confidence = other * cfg.derived_factor;
                    moved.push(id.to_string());
                } else {
                    *confidence *= factor;
                }
            }
        }
    }
    if !off.is_empty() {
        let action = if moved.is_empty() {
            "no point moved".to_string()
        } else {
            format!(
                "moved the front's {} to the side's height",
                moved.join(", ")
            )
        };
        warnings.push(format!(
            "front and side heights disagree for {} (lowered their confidence; {action})",
            off.join(", "),
        ));
    }
    (f2, s2, warnings)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::PixelPoint;
    use std::collections::BTreeMap;

    fn view(ys: &[(LandmarkId, f64)]) -> ViewDetection {
        ViewDetection {
            points: ys
                .iter()
                .map(|(id, y)| {
                    (
                        *id,
                        Finding::Seen {
                            position: PixelPoint::new(0.0, *y),
                            confidence: 0.9,
                        },
                    )
                })
                .collect::<BTreeMap<_, _>>(),
            facing: None,
            facing_confidence: None,
            warnings: vec![],
            ..ViewDetection::default()
        }
    }

    /// Points and their heights in one view.
    type Line = Vec<(LandmarkId, f64)>;

    /// Eight points on a height line: their front heights, and side heights that are an
    /// exact affine map of them (0.9 y + 20).
    fn heights() -> (Vec<LandmarkId>, Line, Line) {
        let ids: Vec<LandmarkId> = LandmarkId::all().take(8).collect();
        let front: Vec<_> = ids
            .iter()
            .enumerate()
            .map(|(k, id)| (*id, 100.0 + 40.0 * k as f64))
            .collect();
        let side = front.iter().map(|(id, y)| (*id, 0.9 * y + 20.0)).collect();
        (ids, front, side)
    }

    #[test]
    fn one_point_off_the_height_line_loses_confidence_and_the_rest_keep_it() {
        let (ids, front, mut side) = heights();
        side[3].1 += 60.0;
        let generic = crate::model::generic::bundled_generic().unwrap();
        let (f2, _, w) = cross_check(
            &view(&front),
            &view(&side),
            &generic,
            &AgreeConfig::default(),
        );
        let conf = |id| match f2.points[&id] {
            Finding::Seen { confidence, .. } => confidence,
            Finding::Hidden => 0.0,
        };
        assert!(conf(ids[3]) < 0.3, "{}", conf(ids[3]));
        assert!(conf(ids[0]) > 0.85 && conf(ids[7]) > 0.85);
        assert_eq!(w.len(), 1);
    }

    #[test]
    fn a_less_confident_side_point_off_the_line_keeps_its_place_and_loses_confidence() {
        let (ids, front, mut side) = heights();
        side[3].1 += 60.0;
        let mut s = view(&side);
        if let Some(Finding::Seen { confidence, .. }) = s.points.get_mut(&ids[3]) {
            *confidence = 0.3;
        }
        let generic = crate::model::generic::bundled_generic().unwrap();
        let (_, s2, w) = cross_check(&view(&front), &s, &generic, &AgreeConfig::default());
        assert!(
            w[0].ends_with("(lowered their confidence; no point moved)"),
            "{w:?}"
        );
        match s2.points[&ids[3]] {
            Finding::Seen {
                position,
                confidence,
            } => {
                assert_eq!(position.y, side[3].1);
                assert!(confidence < 0.3 * 0.5, "{confidence}");
            }
            Finding::Hidden => panic!("the point was hidden"),
        }
    }

    #[test]
    fn a_less_confident_front_point_off_the_line_takes_the_side_height() {
        let (ids, mut front, side) = heights();
        let want = front[3].1;
        front[3].1 += 60.0;
        let mut f = view(&front);
        if let Some(Finding::Seen { confidence, .. }) = f.points.get_mut(&ids[3]) {
            *confidence = 0.3;
        }
        let generic = crate::model::generic::bundled_generic().unwrap();
        let (f2, _, w) = cross_check(&f, &view(&side), &generic, &AgreeConfig::default());
        let moved = format!("moved the front's {} to the side's height)", ids[3]);
        assert!(w[0].ends_with(&moved), "{w:?}");
        match f2.points[&ids[3]] {
            Finding::Seen { position, .. } => {
                assert!((position.y - want).abs() < 2.0, "{} vs {want}", position.y);
            }
            Finding::Hidden => panic!("the point was hidden"),
        }
    }
}
