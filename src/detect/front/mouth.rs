//! The mouth in the front photo: the stomion is the darkest row of the lips' meeting line
//! on the midline (the shadow between closed lips is the most reliable mouth feature under
//! any light); the cheilia are where that dark line ends, followed outwards row by row and
//! refined by template matching ([`crate::detect::template`]); the
//! labrale superius and inferius are the vermilion borders above and below, the strongest
//! change from lip to skin in a "lip" measure that combines redness (Cr above the face's
//! own skin) with darkness, so it still works on grey photos.
//!
//! A mouth open over the teeth has two dark lines, the lips' inner edges against the teeth,
//! with a bright, colourless band between them; the lip-line search takes one of them.
//! When such a band lies just beyond the line found ([`open_mouth`]), the stomion is put
//! midway between the two inner edges (the spec's midpoint of the inner lip points) and
//! each labrale is sought outwards from its own lip's inner edge: on Obama's smile the
//! labrale inferius was otherwise found on the teeth (0.2 eye-corner distances high).

use super::{Found, FrontCtx};
use crate::detect::scan::{confidence, lowest, strongest_fall, Range, Ray};
use crate::error::Result;
use crate::geometry::{PixelPoint, Side};
use crate::landmarks::scheme::{LandmarkId, Lateral, Midline};

/// When the band beyond the lip line found is teeth: an open mouth.
#[derive(Clone, Debug, PartialEq)]
pub struct OpenMouthConfig {
    /// How much brighter than the face's mean skin a tooth pixel is, 8-bit levels: 25.
    /// Teeth under the lips are lit like the face and white: on Obama's smile the teeth's
    /// midline reads 190 to 220 levels, his cheeks and chin 130 to 165, his lips 145 to 160.
    pub luma_margin: f64,
    /// How much less red (Cr) than the skin a tooth pixel is, levels: 8 (Obama's teeth
    /// 128 to 135, his skin 152 to 158, his lips 160 to 167). Not asked of a grey photo.
    pub cr_margin: f64,
    /// How far beyond the lip line the band may start, iod: 0.05, the dark line's own
    /// width and the gum's.
    pub start: f64,
    /// Least height of the band, iod: 0.04 (about 2.5 mm of teeth), so a glint on a lip
    /// is not a mouth open.
    pub min_height: f64,
    /// Longest band followed, iod: 0.35, a mouth open wide.
    pub reach: f64,
    /// How far past the band the other lip's inner edge (the darkest row) is sought, iod.
    pub edge_reach: f64,
}

impl Default for OpenMouthConfig {
    fn default() -> Self {
        Self {
            luma_margin: 25.0,
            cr_margin: 8.0,
            start: 0.05,
            min_height: 0.04,
            reach: 0.35,
            edge_reach: 0.05,
        }
    }
}

/// A photo whose skin's mean Cr lies this close to neutral (128) is taken as grey, and
/// teeth are told by brightness alone.
const GREY_CR: f64 = 2.0;
/// Neutral chroma in 8-bit YCrCb.
const NEUTRAL_CR: f64 = 128.0;

/// The other inner lip edge of a mouth open over the teeth, when the band beyond the lip
/// line at `line` (going `sign` = +1 down the face, -1 up) is teeth; `None` for a closed
/// mouth.
pub fn open_mouth(ctx: &FrontCtx<'_>, line: PixelPoint, sign: f64) -> Option<PixelPoint> {
    let cfg = &ctx.cfg.open_mouth;
    let (dx, dy) = (sign * ctx.down.0, sign * ctx.down.1);
    let at = |t: f64| PixelPoint::new(line.x + t * dx, line.y + t * dy);
    let (skin_y, skin_cr) = (ctx.skin.mean_luma(), ctx.skin.mean_cr());
    let grey = (skin_cr - NEUTRAL_CR).abs() < GREY_CR;
    let tooth_pixel = |p: PixelPoint| {
        let (w, h) = (ctx.rgb.width(), ctx.rgb.height());
        if p.x < 0.0 || p.y < 0.0 || p.x >= f64::from(w) || p.y >= f64::from(h) {
            return false;
        }
        let [y, cr, _] = crate::detect::plane::ycrcb(ctx.rgb.get_pixel(p.x as u32, p.y as u32).0);
        f64::from(y) > skin_y + cfg.luma_margin && (grey || f64::from(cr) < skin_cr - cfg.cr_margin)
    };
    // A row of teeth: two of three samples across it (the midline itself often falls in
    // the dark gap between the front teeth).
    let band = ctx.cfg.lip_band * ctx.iod;
    let (ax, ay) = ctx.axis;
    let tooth = |p: PixelPoint| {
        [-1.0, 0.0, 1.0]
            .iter()
            .filter(|k| tooth_pixel(PixelPoint::new(p.x + *k * band * ax, p.y + *k * band * ay)))
            .count()
            >= 2
    };
    // One-pixel steps along the midline: the band's first and last tooth rows.
    let (start, reach) = (cfg.start * ctx.iod, cfg.reach * ctx.iod);
    let mut t = 0.0;
    while t <= start && !tooth(at(t)) {
        t += 1.0;
    }
    if t > start {
        return None;
    }
    let first = t;
    while t <= reach && tooth(at(t)) {
        t += 1.0;
    }
    if t - first < cfg.min_height * ctx.iod || t > reach {
        return None;
    }
    // The other lip's inner edge: the darkest row just past the band.
    let edge = (0..=(cfg.edge_reach * ctx.iod).ceil() as i64)
        .map(|k| at(t + k as f64))
        .min_by(|a, b| {
            ctx.gray
                .sample(a.x, a.y)
                .total_cmp(&ctx.gray.sample(b.x, b.y))
        })?;
    Some(edge)
}

/// Stomion, cheilia and labrales.
///
/// Returns whether the mouth was found open over the teeth.
///
/// # Errors
/// [`crate::detect::plane::Plane::blurred`]'s, from the cheilia's templates.
pub fn mouth(ctx: &FrontCtx<'_>, found: &mut Found) -> Result<bool> {
    let st_id = LandmarkId::Midline(Midline::Stomion);
    let st = stomion(ctx, found);
    found.insert(st_id, st);
    let (stp, stc) = st;
    cheilia(ctx, found, st);
    crate::detect::template::refine(ctx, found, &[Lateral::Cheilion])?;
    let (upper_edge, lower_edge) = lip_edges(ctx, stp);
    let stp = PixelPoint::new(
        (upper_edge.x + lower_edge.x) / 2.0,
        (upper_edge.y + lower_edge.y) / 2.0,
    );
    found.insert(st_id, (stp, stc));
    labrales(ctx, found, (upper_edge, lower_edge), stc);
    Ok(upper_edge != lower_edge)
}

/// The stomion with its confidence: the operator's, else the thinnest dark line across
/// the mouth's ray below the nose.
fn stomion(ctx: &FrontCtx<'_>, found: &Found) -> (PixelPoint, f64) {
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
    match ctx.fixed(st_id) {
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
    }
}

/// The cheilia from the stomion `st`: the dark line followed outwards to where it is no
/// darker than the skin.
fn cheilia(ctx: &FrontCtx<'_>, found: &mut Found, (stp, stc): (PixelPoint, f64)) {
    let cfg = ctx.cfg;
    let st_id = LandmarkId::Midline(Midline::Stomion);
    let (ax, ay) = ctx.axis;
    let (dx, dy) = ctx.down;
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
}

/// The lips' inner edges (upper, lower) about the line found at `stp`. A mouth open over
/// the teeth: the line found is one lip's inner edge; the stomion goes midway to the
/// other's, and each labrale is sought from its own lip's edge. An operator's stomion is
/// kept as it is, and the lips are sought from it.
fn lip_edges(ctx: &FrontCtx<'_>, stp: PixelPoint) -> (PixelPoint, PixelPoint) {
    let st_id = LandmarkId::Midline(Midline::Stomion);
    match ctx.fixed(st_id) {
        Some(_) => (stp, stp),
        // Upwards only when no band lies below: the search is a walk of single pixels.
        None => open_mouth(ctx, stp, 1.0)
            .map(|below| (stp, below))
            .or_else(|| open_mouth(ctx, stp, -1.0).map(|above| (above, stp)))
            .unwrap_or((stp, stp)),
    }
}

/// The labrales from the lips' inner `edges` (upper, lower), their confidences scaled by
/// the stomion's `stc`.
fn labrales(
    ctx: &FrontCtx<'_>,
    found: &mut Found,
    (upper_edge, lower_edge): (PixelPoint, PixelPoint),
    stc: f64,
) {
    let cfg = ctx.cfg;
    let st_id = LandmarkId::Midline(Midline::Stomion);
    let (dx, dy) = ctx.down;
    // Vermilion borders: the lip measure falls from lip to skin going away from the stomion.
    let skin_cr = ctx.skin.mean_cr();
    let skin_y = ctx.skin.mean_luma();
    let lip = |p: PixelPoint| {
        let (x, y) = (p.x.max(0.0) as u32, p.y.max(0.0) as u32);
        let (x, y) = (x.min(ctx.rgb.width() - 1), y.min(ctx.rgb.height() - 1));
        let [yy, cr, _] = crate::detect::plane::ycrcb(ctx.rgb.get_pixel(x, y).0);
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
        // From this lip's inner edge, which is the stomion when the mouth is closed.
        let edge = if sign < 0.0 { upper_edge } else { lower_edge };
        let target = ctx.expect_from(id, st_id, edge);
        let t_prior = edge.distance(target).max(1.0);
        let r = Range {
            t_min: t_prior * cfg.lid_range.0,
            t_max: t_prior * cfg.lid_range.1,
            t_prior,
            spread: t_prior * cfg.corner_spread,
        };
        let ray = Ray::new(edge, sign * dx, sign * dy);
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
