//! Eyebrows in the front photo: the brow is the dark band above each eye. Each brow point
//! is searched on a short vertical ray at the column the shape prior gives it (moved with
//! the found pupil): the peak is the band's upper edge (the strongest brightening going
//! up, from brow to forehead), the inner and outer ends the band's darkest row. A local
//! search per column tolerates hair over the forehead and glasses' rims better than a
//! whole-region threshold would.

use super::{Found, FrontCtx};
use crate::detect::scan::{hit_or_prior, lowest, strongest_fall, Range, Ray};
use crate::geometry::{PixelPoint, Side};
use crate::landmarks::scheme::{LandmarkId, Lateral};

/// The brow points of both sides, given the pupils in `found`.
pub fn brows(ctx: &FrontCtx<'_>, found: &mut Found) {
    let cfg = ctx.cfg;
    for side in Side::ALL {
        let id = |l| LandmarkId::Lateral(side, l);
        let Some(&(pupil, _)) = found.get(&id(Lateral::Pupil)) else {
            continue;
        };
        for l in [Lateral::BrowInner, Lateral::BrowPeak, Lateral::BrowOuter] {
            if let Some(p) = ctx.fixed(id(l)) {
                found.insert(id(l), (p, 1.0));
                continue;
            }
            let target = ctx.expect_from(id(l), id(Lateral::Pupil), pupil);
            let reach = cfg.brow_reach * ctx.iod;
            // Start below the expected point and look upwards, along the face's vertical.
            let origin =
                PixelPoint::new(target.x + reach * ctx.down.0, target.y + reach * ctx.down.1);
            let ray = Ray::new(origin, -ctx.down.0, -ctx.down.1);
            let r = Range {
                t_min: 0.0,
                t_max: 2.0 * reach,
                t_prior: reach,
                spread: reach * cfg.brow_spread,
            };
            let g = |p: PixelPoint| f64::from(ctx.gray.sample(p.x, p.y));
            let hit = match l {
                // Brightening upwards = the negative of g falls going up.
                Lateral::BrowPeak => strongest_fall(&ray, &r, cfg.edge_half * ctx.iod, |p| -g(p)),
                _ => lowest(&ray, &r, g),
            };
            let placed = hit_or_prior(
                hit,
                target,
                cfg.gray_half,
                cfg.tolerance * ctx.iod,
                cfg.prior_confidence,
            );
            found.insert(id(l), placed);
        }
    }
}
