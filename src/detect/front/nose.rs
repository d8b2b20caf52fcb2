//! The nose in the front photo: the nostrils are the two dark blobs (difference of Gaussians
//! at the nostril's scale) either side of the midline below the nose tip; the subnasale lies
//! between them on the midline, each alare is the nose wing's outer edge (the strongest
//! brightening going outwards from the nostril, where the shadowed wing meets the cheek),
//! then refined by template matching ([`crate::detect::template`]), and the pronasale is placed
//! above the subnasale by the shape prior (a frontal photo shows the tip only as a
//! highlight, too light-dependent to measure).

use super::{Found, FrontCtx};
use crate::detect::scan::{confidence, strongest_fall, Range, Ray};
use crate::error::Result;
use crate::geometry::{PixelPoint, Side};
use crate::landmarks::scheme::{LandmarkId, Lateral, Midline};

/// Nostrils, subnasale, alare and pronasale.
///
/// # Errors
/// [`crate::detect::plane::Plane::blurred`]'s.
pub fn nose(ctx: &FrontCtx<'_>, found: &mut Found) -> Result<()> {
    let cfg = ctx.cfg;
    let sn_id = LandmarkId::Midline(Midline::Subnasale);
    let sn_prior = ctx.expect(sn_id);
    let nostrils = nostrils(ctx, sn_prior)?;
    // Subject's left first, as [`Side::ALL`].
    let (Some(Some((r0, left))), Some(Some((r1, right)))) =
        (nostrils.first().copied(), nostrils.get(1).copied())
    else {
        return Ok(());
    };
    let nostril_conf = confidence(r0.min(r1), cfg.blob_half, 0.0, 0.0);
    let mid = PixelPoint::new((left.x + right.x) / 2.0, (left.y + right.y) / 2.0);
    let below = cfg.nostril_to_subnasale * ctx.iod;
    let sn = ctx.fixed(sn_id).unwrap_or(PixelPoint::new(
        mid.x + below * ctx.down.0,
        mid.y + below * ctx.down.1,
    ));
    let sn_conf =
        nostril_conf * confidence(1.0, 0.0, sn.distance(sn_prior), cfg.tolerance * ctx.iod);
    found.insert(
        sn_id,
        (
            sn,
            if ctx.fixed(sn_id).is_some() {
                1.0
            } else {
                sn_conf
            },
        ),
    );
    let prn = LandmarkId::Midline(Midline::Pronasale);
    let prn_at = ctx
        .fixed(prn)
        .unwrap_or_else(|| ctx.expect_from(prn, sn_id, sn));
    found.insert(
        prn,
        (
            prn_at,
            cfg.prior_confidence.max(sn_conf * cfg.derived_factor),
        ),
    );
    alares(ctx, found, sn, [(Side::Right, right), (Side::Left, left)]);
    crate::detect::template::refine(ctx, found, &[Lateral::Alare])
}

/// Per side (subject's left first, as [`Side::ALL`]), the strongest nostril blob beside
/// `sn_prior` with its pulled response; `None` when the window held none.
fn nostrils(ctx: &FrontCtx<'_>, sn_prior: PixelPoint) -> Result<Vec<Option<(f64, PixelPoint)>>> {
    let cfg = ctx.cfg;
    let sigma = cfg.nostril_sigma * ctx.iod;
    let reach = cfg.nostril_reach * ctx.iod;
    let resp = ctx.gray.dark_blobs(
        sigma,
        cfg.surround_ratio,
        (
            sn_prior.x - reach,
            sn_prior.y - reach,
            sn_prior.x + reach,
            sn_prior.y + reach,
        ),
    )?;
    // The darkest blob in each half-window beside the expected subnasale.
    let mut nostrils = Vec::new();
    for side in Side::ALL {
        let s = side.x_sign();
        let mut best: Option<(f64, PixelPoint)> = None;
        let steps = cfg.grid;
        for i in 0..=steps {
            for j in 0..=steps {
                let u = s * reach * (0.1 + 0.9 * i as f64 / steps as f64);
                let v = reach
                    * (cfg.nostril_vertical.0
                        + (cfg.nostril_vertical.1 - cfg.nostril_vertical.0) * j as f64
                            / steps as f64);
                let p = PixelPoint::new(
                    sn_prior.x + u * ctx.axis.0 + v * ctx.down.0,
                    sn_prior.y + u * ctx.axis.1 + v * ctx.down.1,
                );
                // Pulled towards the prior's row, firmly from below: the mouth's corners
                // and lip line are darker blobs than most nostrils.
                let width = if v < 0.0 {
                    cfg.nostril_pull.above
                } else {
                    cfg.nostril_pull.below
                };
                let pull = (-0.5 * (v / (reach * width)).powi(2)).exp();
                let r = f64::from(resp.sample(p.x, p.y));
                if best.is_none_or(|(b, _)| r * pull > b) {
                    best = Some((r * pull, p));
                }
            }
        }
        nostrils.push(best);
    }
    Ok(nostrils)
}

/// The alares from each side's `nostril`: the wing's outer edge, the strongest brightening
/// going outwards, at the prior's row.
fn alares(
    ctx: &FrontCtx<'_>,
    found: &mut Found,
    sn: PixelPoint,
    nostrils: [(Side, PixelPoint); 2],
) {
    let cfg = ctx.cfg;
    let sn_id = LandmarkId::Midline(Midline::Subnasale);
    for (side, nostril) in nostrils {
        let id = LandmarkId::Lateral(side, Lateral::Alare);
        if let Some(p) = ctx.fixed(id) {
            found.insert(id, (p, 1.0));
            continue;
        }
        let target = ctx.expect_from(id, sn_id, sn);
        let s = side.x_sign();
        let ray = Ray::new(nostril, s * ctx.axis.0, s * ctx.axis.1);
        let t_prior = (target.x - nostril.x).abs().max(1.0);
        let r = Range {
            t_min: 0.0,
            t_max: t_prior * cfg.wing_range,
            t_prior,
            spread: t_prior * cfg.corner_spread,
        };
        let g = |p: PixelPoint| -f64::from(ctx.gray.sample(p.x, p.y));
        match strongest_fall(&ray, &r, cfg.edge_half * ctx.iod, g) {
            Some(h) => {
                let p = PixelPoint::new(h.point.x, target.y);
                let conf = confidence(
                    h.strength,
                    cfg.gray_half,
                    p.distance(target),
                    cfg.tolerance * ctx.iod,
                );
                found.insert(id, (p, conf));
            }
            None => {
                found.insert(id, (target, cfg.prior_confidence));
            }
        }
    }
}
