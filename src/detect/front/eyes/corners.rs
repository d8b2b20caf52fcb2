//! The canthi and lid margins: the ends of the eye opening (the non-skin region around the
//! iris) along and across the eye's axis from the pupil, the canthi then refined by
//! template matching. The skin mask's edge is found on any iris colour and in grey photos.

use super::super::{Found, FrontCtx};
use crate::detect::scan::{hit_or_prior, strongest_fall, Range, Ray};
use crate::error::Result;
use crate::geometry::{PixelPoint, Side};
use crate::landmarks::scheme::{LandmarkId, Lateral};

/// Canthi and lid margins of both eyes, given the pupils already in `found`.
///
/// # Errors
/// [`crate::detect::plane::Plane::blurred`]'s, from the canthi's templates.
pub fn eye_corners_and_lids(ctx: &FrontCtx<'_>, found: &mut Found) -> Result<()> {
    for side in Side::ALL {
        let id = |l| LandmarkId::Lateral(side, l);
        let Some(&(pupil, _)) = found.get(&id(Lateral::Pupil)) else {
            continue;
        };
        corners(ctx, found, side, pupil);
        lids(ctx, found, side, pupil);
    }
    crate::detect::template::refine(ctx, found, &[Lateral::Exocanthion, Lateral::Endocanthion])
}

/// 1 where `p` is not skin, 0 on skin, from the context's skin mask.
fn not_skin(ctx: &FrontCtx<'_>, p: PixelPoint) -> f64 {
    1.0 - f64::from(ctx.skin_mask.sample(p.x, p.y))
}

/// The canthi of the eye on `side`: the ends of the eye opening along the eye's axis
/// from `pupil`.
fn corners(ctx: &FrontCtx<'_>, found: &mut Found, side: Side, pupil: PixelPoint) {
    let cfg = ctx.cfg;
    let id = |l| LandmarkId::Lateral(side, l);
    // Outwards (towards the exocanthion) in the image: the subject's left is image +x.
    let out = side.x_sign();
    let (ax, ay) = ctx.axis;
    let (dx, dy) = ctx.down;
    let not_skin = |p: PixelPoint| not_skin(ctx, p);
    let half = cfg.edge_half * ctx.iod;
    for (l, sign) in [(Lateral::Exocanthion, out), (Lateral::Endocanthion, -out)] {
        let target = ctx.expect_from(id(l), id(Lateral::Pupil), pupil);
        if let Some(p) = ctx.fixed(id(l)) {
            found.insert(id(l), (p, 1.0));
            continue;
        }
        let ray = Ray::new(pupil, sign * ax, sign * ay);
        let t_prior = pupil.distance(target);
        let r = Range {
            t_min: t_prior * cfg.corner_range.0,
            t_max: t_prior * cfg.corner_range.1,
            t_prior,
            spread: t_prior * cfg.corner_spread,
        };
        // Mean over a short vertical window so the lashes' gaps do not matter.
        let band = cfg.lid_band * ctx.iod;
        let f = |p: PixelPoint| {
            (not_skin(p)
                + not_skin(PixelPoint::new(p.x + band * dx, p.y + band * dy))
                + not_skin(PixelPoint::new(p.x - band * dx, p.y - band * dy)))
                / 3.0
        };
        let placed = hit_or_prior(
            strongest_fall(&ray, &r, half, f),
            target,
            cfg.mask_half,
            cfg.tolerance * ctx.iod,
            cfg.prior_confidence,
        );
        found.insert(id(l), placed);
    }
}

/// The lid margins of the eye on `side`: the ends of the eye opening across the eye's
/// axis from its centre (between the corners when the operator placed both, else `pupil`).
fn lids(ctx: &FrontCtx<'_>, found: &mut Found, side: Side, pupil: PixelPoint) {
    let cfg = ctx.cfg;
    let id = |l| LandmarkId::Lateral(side, l);
    let (dx, dy) = ctx.down;
    let not_skin = |p: PixelPoint| not_skin(ctx, p);
    let half = cfg.edge_half * ctx.iod;
    for (l, sign) in [
        (Lateral::PalpebraleSuperius, -1.0),
        (Lateral::PalpebraleInferius, 1.0),
    ] {
        if let Some(p) = ctx.fixed(id(l)) {
            found.insert(id(l), (p, 1.0));
            continue;
        }
        // Searched from the eye's centre between the corners, which the operator may
        // have moved: the lid margins follow the corners.
        let centre = match (
            found.get(&id(Lateral::Exocanthion)),
            found.get(&id(Lateral::Endocanthion)),
        ) {
            (Some(a), Some(b))
                if ctx.fixed(id(Lateral::Exocanthion)).is_some()
                    && ctx.fixed(id(Lateral::Endocanthion)).is_some() =>
            {
                PixelPoint::new((a.0.x + b.0.x) / 2.0, (a.0.y + b.0.y) / 2.0)
            }
            _ => pupil,
        };
        let target = ctx.expect_from(id(l), id(Lateral::Pupil), centre);
        let ray = Ray::new(centre, sign * dx, sign * dy);
        let t_prior = centre.distance(target);
        let r = Range {
            t_min: t_prior * cfg.lid_range.0,
            t_max: t_prior * cfg.lid_range.1,
            t_prior,
            spread: t_prior * cfg.corner_spread,
        };
        let placed = hit_or_prior(
            strongest_fall(&ray, &r, half, not_skin),
            target,
            cfg.mask_half,
            cfg.tolerance * ctx.iod,
            cfg.prior_confidence,
        );
        found.insert(id(l), placed);
    }
}
