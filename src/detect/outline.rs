//! The face outline in the front photo, from the skin region: at the rows the shape prior
//! gives the zygion, gonion and jaw_mid (moved with the found features), a ray from the
//! midline outwards finds the strongest fall of the smoothed skin mask (face to background
//! or hair); the zygion takes the widest of a few rows around its prior, as the definition
//! asks (most lateral point). The menton is the strongest fall below the mouth of skin and
//! brightness together (the chin's edge is also the shadow under it, even when the neck is
//! skin-coloured too).

use super::front::{Found, FrontCtx};
use super::scan::{confidence, strongest_fall, Range, Ray};
use crate::geometry::{PixelPoint, Side};
use crate::landmarks::scheme::{LandmarkId, Lateral, Midline};

/// Zygia, gonia, jaw_mid points and the menton.
pub fn outline(ctx: &FrontCtx<'_>, found: &mut Found) {
    let cfg = ctx.cfg;
    let mask = |p: PixelPoint| f64::from(ctx.skin_mask.sample(p.x, p.y));
    let half = cfg.edge_half * ctx.iod;
    let mid_x = |p: PixelPoint| ctx.midline_at(p);
    // The jaw is expected relative to the mouth found above it.
    let st_id = LandmarkId::Midline(Midline::Stomion);
    let st = found.get(&st_id).map(|f| f.0);
    for side in Side::ALL {
        let s = side.x_sign();
        for l in [Lateral::Zygion, Lateral::Gonion, Lateral::JawMid] {
            let id = LandmarkId::Lateral(side, l);
            if let Some(p) = ctx.fixed(id) {
                found.insert(id, (p, 1.0));
                continue;
            }
            let target = match (l, st) {
                (Lateral::Zygion, _) | (_, None) => ctx.expect(id),
                (_, Some(p)) => ctx.expect_from(id, st_id, p),
            };
            let rows: &[f64] = if l == Lateral::Zygion {
                &cfg.zygion_rows
            } else {
                &[0.0]
            };
            let mut best: Option<(f64, PixelPoint, f64)> = None;
            for dv in rows {
                let off = dv * ctx.iod;
                let row_point =
                    PixelPoint::new(target.x + off * ctx.down.0, target.y + off * ctx.down.1);
                let origin = mid_x(row_point);
                let ray = Ray::new(origin, s * ctx.axis.0, s * ctx.axis.1);
                let t_prior = origin.distance(row_point).max(1.0);
                let r = Range {
                    t_min: t_prior * cfg.outline_range.0,
                    t_max: t_prior * cfg.outline_range.1,
                    t_prior,
                    spread: t_prior * cfg.outline_spread,
                };
                if let Some(h) = strongest_fall(&ray, &r, half, mask) {
                    if best.is_none_or(|(t, _, _)| h.t > t) {
                        best = Some((h.t, h.point, h.strength));
                    }
                }
            }
            match best {
                Some((_, p, strength)) => {
                    let conf = confidence(
                        strength,
                        cfg.mask_half,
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
    let me = LandmarkId::Midline(Midline::Menton);
    if let Some(p) = ctx.fixed(me) {
        found.insert(me, (p, 1.0));
        return;
    }
    let st = st.unwrap_or_else(|| ctx.expect(st_id));
    let target = ctx.expect_from(me, st_id, st);
    let origin = mid_x(st);
    let ray = Ray::new(origin, ctx.down.0, ctx.down.1);
    let t_prior = origin.distance(target).max(1.0);
    let r = Range {
        t_min: t_prior * cfg.outline_range.0,
        t_max: t_prior * cfg.outline_range.1,
        t_prior,
        spread: t_prior * cfg.outline_spread,
    };
    let lum_scale = ctx.skin.mean_luma().max(1.0);
    let f = |p: PixelPoint| mask(p) + f64::from(ctx.gray.sample(p.x, p.y)) / lum_scale;
    match strongest_fall(&ray, &r, half, f) {
        Some(h) => {
            let conf = confidence(
                h.strength,
                cfg.mask_half,
                h.point.distance(target),
                cfg.tolerance * ctx.iod,
            );
            found.insert(me, (h.point, conf));
        }
        None => {
            found.insert(me, (target, cfg.prior_confidence));
        }
    }
}
