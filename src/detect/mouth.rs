//! The mouth in the front photo: the stomion is the darkest row of the lips' meeting line
//! on the midline (the shadow between closed lips is the most reliable mouth feature under
//! any light); the cheilia are where that dark line ends, followed outwards row by row and
//! refined by template matching ([`super::template`]); the
//! labrale superius and inferius are the vermilion borders above and below, the strongest
//! change from lip to skin in a "lip" measure that combines redness (Cr above the face's
//! own skin) with darkness, so it still works on grey photos.

use super::front::{Found, FrontCtx};
use super::scan::{confidence, lowest, strongest_fall, Range, Ray};
use crate::geometry::{PixelPoint, Side};
use crate::landmarks::scheme::{LandmarkId, Lateral, Midline};

/// Stomion, cheilia and labrales.
pub fn mouth(ctx: &FrontCtx<'_>, found: &mut Found) {
    let cfg = ctx.cfg;
    let st_id = LandmarkId::Midline(Midline::Stomion);
    // The lower face's proportions vary more than the eyes': the mouth is expected
    // relative to the nose found above it, not to the pupils.
    let sn_id = LandmarkId::Midline(Midline::Subnasale);
    let st_prior = match found.get(&sn_id) {
        Some(&(sn, _)) => ctx.expect_from(st_id, sn_id, sn),
        None => ctx.expect(st_id),
    };
    let (ax, ay) = ctx.axis;
    let (dx, dy) = ctx.down;
    let band = cfg.lip_band * ctx.iod;
    // The line's darkness averaged over a short horizontal band either side of the ray.
    let g = |p: PixelPoint| {
        (f64::from(ctx.gray.sample(p.x, p.y))
            + f64::from(ctx.gray.sample(p.x + band * ax, p.y + band * ay))
            + f64::from(ctx.gray.sample(p.x - band * ax, p.y - band * ay)))
            / 3.0
    };
    let reach = cfg.mouth_reach * ctx.iod;
    let st = match ctx.fixed(st_id) {
        Some(p) => (p, 1.0),
        None => {
            let origin = PixelPoint::new(st_prior.x - reach * dx, st_prior.y - reach * dy);
            let r = Range {
                t_min: 0.0,
                t_max: 2.0 * reach,
                t_prior: reach,
                spread: reach * cfg.brow_spread,
            };
            // A thin dark line, not a broad shadow: darkness relative to the rows a few
            // millimetres above and below (the lips themselves), so the shade under the
            // lower lip, dark but wide, loses to the line between the lips.
            let k = cfg.lip_line_half * ctx.iod;
            let ridge = |p: PixelPoint| {
                g(p) - 0.5
                    * (g(PixelPoint::new(p.x - k * dx, p.y - k * dy))
                        + g(PixelPoint::new(p.x + k * dx, p.y + k * dy)))
            };
            match lowest(&Ray::new(origin, dx, dy), &r, ridge) {
                Some(h) => (
                    h.point,
                    confidence(
                        h.strength,
                        cfg.gray_half,
                        h.point.distance(st_prior),
                        cfg.tolerance * ctx.iod,
                    ),
                ),
                None => (st_prior, cfg.prior_confidence),
            }
        }
    };
    found.insert(st_id, st);
    let (stp, stc) = st;
    // Cheilia: follow the dark line outwards, re-centring on the darkest pixel of a short
    // vertical window at every step; the corner is where it is no darker than the skin.
    for side in Side::ALL {
        let id = LandmarkId::Lateral(side, Lateral::Cheilion);
        if let Some(p) = ctx.fixed(id) {
            found.insert(id, (p, 1.0));
            continue;
        }
        let target = ctx.expect_from(id, st_id, stp);
        let s = side.x_sign();
        let t_prior = stp.distance(target).max(1.0);
        let step = t_prior / f64::from(cfg.mouth_steps);
        let window = cfg.lip_window * ctx.iod;
        let centre_dark = ctx.skin.mean_luma() - f64::from(ctx.gray.sample(stp.x, stp.y));
        let mut at = stp;
        let mut corner = None;
        let mut t = 0.0;
        while t < t_prior * cfg.corner_range.1 {
            t += step;
            let base = PixelPoint::new(at.x + s * step * ax, at.y + s * step * ay);
            let mut best = (f64::MAX, base);
            let n = cfg.lip_window_samples;
            for k in 0..=n {
                let off = window * (2.0 * f64::from(k) / f64::from(n) - 1.0);
                let p = PixelPoint::new(base.x + off * dx, base.y + off * dy);
                let v = f64::from(ctx.gray.sample(p.x, p.y));
                if v < best.0 {
                    best = (v, p);
                }
            }
            at = best.1;
            let dark = ctx.skin.mean_luma() - best.0;
            // Not before the nearest plausible corner: an open mouth's teeth are bright,
            // and the line "ends" right beside the stomion.
            if t >= t_prior * cfg.corner_range.0
                && dark < cfg.corner_darkness * centre_dark.max(0.0)
            {
                corner = Some((at, dark));
                break;
            }
        }
        match corner {
            Some((p, _)) => {
                let conf = stc
                    * confidence(
                        centre_dark.max(0.0),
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
    super::template::refine(ctx, found, &[Lateral::Cheilion]);
    // Vermilion borders: the lip measure falls from lip to skin going away from the stomion.
    let skin_cr = ctx.skin.mean_cr();
    let skin_y = ctx.skin.mean_luma();
    let lip = |p: PixelPoint| {
        let (x, y) = (p.x.max(0.0) as u32, p.y.max(0.0) as u32);
        let (x, y) = (x.min(ctx.rgb.width() - 1), y.min(ctx.rgb.height() - 1));
        let [yy, cr, _] = super::plane::ycrcb(ctx.rgb.get_pixel(x, y).0);
        (f64::from(cr) - skin_cr) + cfg.lip_darkness_weight * (skin_y - f64::from(yy))
    };
    for (m, sign) in [
        (Midline::LabraleSuperius, -1.0),
        (Midline::LabraleInferius, 1.0),
    ] {
        let id = LandmarkId::Midline(m);
        if let Some(p) = ctx.fixed(id) {
            found.insert(id, (p, 1.0));
            continue;
        }
        let target = ctx.expect_from(id, st_id, stp);
        let t_prior = stp.distance(target).max(1.0);
        let r = Range {
            t_min: t_prior * cfg.lid_range.0,
            t_max: t_prior * cfg.lid_range.1,
            t_prior,
            spread: t_prior * cfg.corner_spread,
        };
        let ray = Ray::new(stp, sign * dx, sign * dy);
        match strongest_fall(&ray, &r, cfg.edge_half * ctx.iod, lip) {
            Some(h) => {
                let conf = stc
                    * confidence(
                        h.strength,
                        cfg.lip_half,
                        h.point.distance(target),
                        cfg.tolerance * ctx.iod,
                    );
                found.insert(id, (h.point, conf));
            }
            None => {
                found.insert(id, (target, cfg.prior_confidence));
            }
        }
    }
}
