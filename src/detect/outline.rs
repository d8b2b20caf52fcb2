//! The face outline in the front photo. At the rows the shape prior gives the zygion,
//! gonion and jaw_mid (moved with the features found above them), a ray from the midline
//! outwards is searched for two kinds of edge: where the smoothed skin mask falls (face to
//! background or hair), and where the photo stops looking like the backdrop seen just
//! beyond the face on that same ray (scanning inwards from outside). The first is right
//! when hair or ears frame the face; the second when one cheek is in shadow, since a
//! shadowed cheek leaves the skin model's colours but is still not the backdrop. Faces are
//! near-symmetric, so the two sides are chosen together: the pair of edges whose distances
//! from the midline agree best, the skin edge preferred on a tie. The zygion takes the
//! widest of the configured rows around its prior (most lateral point), within a band
//! that stops short of the ears. The menton is the strongest fall below the
//! mouth of skin and brightness together (the chin's edge is also the shadow under it,
//! even when the neck is skin-coloured too).

use super::front::{Found, FrontCtx};
use super::plane::ycrcb;
use super::scan::{confidence, strongest_fall, Hit, Range, Ray};
use crate::geometry::{PixelPoint, Side};
use crate::landmarks::scheme::{LandmarkId, Lateral, Midline};

/// Samples of the inward backdrop scan over the search range: ~1 px steps on a face box
/// scaled to 400 px.
const SCAN_SAMPLES: usize = 120;
/// Consecutive scan samples that must all depart from the backdrop: a lone noisy pixel
/// or JPEG block edge is not the face.
const SCAN_RUN: usize = 3;
/// Fewest backdrop samples a model is learnt from; fewer (the face touches the photo's
/// edge) means no backdrop edge on that ray.
const MIN_BACKDROP_SAMPLES: usize = 8;
/// Smallest backdrop standard deviation assumed per channel (8-bit units): a flat studio
/// wall has almost none, and noise alone must not count as the face.
const MIN_BACKDROP_STD: f64 = 4.0;

/// A per-ray backdrop colour model: mean and spread in (Y, Cr, Cb).
struct Backdrop {
    mean: [f64; 3],
    std: [f64; 3],
}

impl Backdrop {
    /// Learns the backdrop from the ray between `t0` and `t1` (inside the photo only).
    fn learn(
        px: &impl Fn(PixelPoint) -> Option<[f32; 3]>,
        ray: &Ray,
        t0: f64,
        t1: f64,
    ) -> Option<Backdrop> {
        let steps = (t1 - t0).max(0.0).ceil() as usize;
        let vals: Vec<[f32; 3]> = (0..steps)
            .filter_map(|i| px(ray.at(t0 + i as f64)))
            .collect();
        if vals.len() < MIN_BACKDROP_SAMPLES {
            return None;
        }
        let n = vals.len() as f64;
        let mut mean = [0.0; 3];
        let mut std = [0.0; 3];
        for c in 0..3 {
            mean[c] = vals.iter().map(|v| f64::from(v[c])).sum::<f64>() / n;
            let var = vals
                .iter()
                .map(|v| (f64::from(v[c]) - mean[c]).powi(2))
                .sum::<f64>()
                / n;
            std[c] = var.sqrt().max(MIN_BACKDROP_STD);
        }
        Some(Backdrop { mean, std })
    }

    /// Root-mean-square distance of a pixel from the backdrop, in its standard deviations.
    fn departure(&self, v: [f32; 3]) -> f64 {
        let d2: f64 = (0..3)
            .map(|c| ((f64::from(v[c]) - self.mean[c]) / self.std[c]).powi(2))
            .sum();
        (d2 / 3.0).sqrt()
    }
}

/// The pixel at `p` of `img` in (Y, Cr, Cb), `None` off the photo.
fn pixel(img: &image::RgbImage, p: PixelPoint) -> Option<[f32; 3]> {
    let (w, h) = img.dimensions();
    if p.x < 0.0 || p.y < 0.0 || p.x >= f64::from(w) || p.y >= f64::from(h) {
        return None;
    }
    Some(ycrcb(img.get_pixel(p.x as u32, p.y as u32).0))
}

/// The outermost point of the range, scanning inwards, where the photo (`px`: a pixel in
/// Y, Cr, Cb, `None` off the photo) departs by more than `departure` from the backdrop seen
/// on the ray between the range's end and `reach` prior distances beyond it; strength is
/// the run's smallest departure.
fn backdrop_edge(
    px: impl Fn(PixelPoint) -> Option<[f32; 3]>,
    ray: &Ray,
    r: &Range,
    reach: f64,
    departure: f64,
) -> Option<Hit> {
    let bg = Backdrop::learn(&px, ray, r.t_max, r.t_max + reach * r.t_prior)?;
    let mut run: Vec<(f64, f64)> = Vec::new();
    for i in 0..SCAN_SAMPLES {
        let t = r.t_max - (r.t_max - r.t_min) * i as f64 / (SCAN_SAMPLES - 1) as f64;
        let d = px(ray.at(t)).map_or(0.0, |v| bg.departure(v));
        if d > departure {
            run.push((t, d));
            if run.len() == SCAN_RUN {
                let t = run[0].0;
                let strength = run.iter().map(|x| x.1).fold(f64::INFINITY, f64::min);
                return Some(Hit {
                    t,
                    point: ray.at(t),
                    strength,
                });
            }
        } else {
            run.clear();
        }
    }
    None
}

/// Which kind of edge a candidate is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum EdgeKind {
    /// The skin mask's fall.
    Skin,
    /// The departure from the backdrop.
    Backdrop,
}

/// One side's candidate edge on one row, with the strength normalised to confidence
/// units (0.5 at the measure's half value).
#[derive(Clone, Copy, Debug)]
struct Candidate {
    hit: Hit,
    kind: EdgeKind,
    score: f64,
}

/// Both sides' edges on one outline row, subject's left first; `None` for a side without
/// any edge.
fn row_edges(
    ctx: &FrontCtx<'_>,
    targets: [PixelPoint; 2],
    range: (f64, f64),
) -> [Option<Candidate>; 2] {
    let cfg = ctx.cfg;
    let half = cfg.edge_half * ctx.iod;
    let mask = |p: PixelPoint| f64::from(ctx.skin_mask.sample(p.x, p.y));
    let mut per_side: [Vec<Candidate>; 2] = [Vec::new(), Vec::new()];
    let mut t_priors = [0.0; 2];
    for (k, side) in Side::ALL.into_iter().enumerate() {
        let s = side.x_sign();
        let origin = ctx.midline_at(targets[k]);
        let ray = Ray::new(origin, s * ctx.axis.0, s * ctx.axis.1);
        let t_prior = origin.distance(targets[k]).max(1.0);
        t_priors[k] = t_prior;
        let r = Range {
            t_min: t_prior * range.0,
            t_max: t_prior * range.1,
            t_prior,
            spread: t_prior * cfg.outline_spread,
        };
        if let Some(hit) = strongest_fall(&ray, &r, half, mask) {
            per_side[k].push(Candidate {
                hit,
                kind: EdgeKind::Skin,
                score: hit.strength / (hit.strength + cfg.mask_half),
            });
        }
        let px = |p: PixelPoint| pixel(ctx.rgb, p);
        if let Some(hit) = backdrop_edge(px, &ray, &r, cfg.backdrop_reach, cfg.backdrop_departure) {
            per_side[k].push(Candidate {
                hit,
                kind: EdgeKind::Backdrop,
                score: hit.strength / (hit.strength + cfg.backdrop_departure),
            });
        }
    }
    pair(
        &per_side,
        0.5 * (t_priors[0] + t_priors[1]),
        cfg.backdrop_cost,
    )
}

/// The left and right candidates (subject's left first) whose distances from the midline
/// agree best, in units of the prior half-width `width`, each backdrop edge costing
/// `backdrop_cost`; a side without candidates leaves the other its first one.
fn pair(per_side: &[Vec<Candidate>; 2], width: f64, backdrop_cost: f64) -> [Option<Candidate>; 2] {
    let mut best: Option<(f64, Candidate, Candidate)> = None;
    for l in &per_side[0] {
        for r in &per_side[1] {
            let asym = (l.hit.t - r.hit.t).abs() / width.max(f64::EPSILON);
            let extra = [l, r]
                .iter()
                .filter(|c| c.kind == EdgeKind::Backdrop)
                .count() as f64;
            let cost = asym + backdrop_cost * extra;
            if best.is_none_or(|(b, _, _)| cost < b) {
                best = Some((cost, *l, *r));
            }
        }
    }
    match best {
        Some((_, l, r)) => [Some(l), Some(r)],
        None => [per_side[0].first().copied(), per_side[1].first().copied()],
    }
}

/// Zygia, gonia, jaw_mid points and the menton.
pub fn outline(ctx: &FrontCtx<'_>, found: &mut Found) {
    let cfg = ctx.cfg;
    let mask = |p: PixelPoint| f64::from(ctx.skin_mask.sample(p.x, p.y));
    let half = cfg.edge_half * ctx.iod;
    let mid_x = |p: PixelPoint| ctx.midline_at(p);
    // The jaw is expected relative to the mouth found above it.
    let st_id = LandmarkId::Midline(Midline::Stomion);
    let st = found.get(&st_id).map(|f| f.0);
    for l in [Lateral::Zygion, Lateral::Gonion, Lateral::JawMid] {
        let ids = Side::ALL.map(|side| LandmarkId::Lateral(side, l));
        let targets = ids.map(|id| match (l, st) {
            (Lateral::Zygion, _) | (_, None) => ctx.expect(id),
            (_, Some(p)) => ctx.expect_from(id, st_id, p),
        });
        let (rows, range): (&[f64], _) = if l == Lateral::Zygion {
            (&cfg.zygion_rows, cfg.zygion_range)
        } else {
            (&[0.0], cfg.outline_range)
        };
        // Per side, the widest row's edge (zygion) or the one row's.
        let mut best: [Option<(Candidate, PixelPoint)>; 2] = [None, None];
        for dv in rows {
            let off = dv * ctx.iod;
            let moved =
                targets.map(|t| PixelPoint::new(t.x + off * ctx.down.0, t.y + off * ctx.down.1));
            let edges = row_edges(ctx, moved, range);
            for k in 0..2 {
                if let Some(c) = edges[k] {
                    if best[k].is_none_or(|(b, _)| c.hit.t > b.hit.t) {
                        best[k] = Some((c, moved[k]));
                    }
                }
            }
        }
        for k in 0..2 {
            let id = ids[k];
            if let Some(p) = ctx.fixed(id) {
                found.insert(id, (p, 1.0));
                continue;
            }
            match best[k] {
                Some((c, target)) => {
                    let p = c.hit.point;
                    let near =
                        (-0.5 * (p.distance(target) / (cfg.tolerance * ctx.iod)).powi(2)).exp();
                    found.insert(id, (p, (c.score * near).clamp(0.0, 1.0)));
                }
                None => {
                    found.insert(id, (targets[k], cfg.prior_confidence));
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

#[cfg(test)]
mod tests {
    use super::*;

    fn candidate(t: f64, kind: EdgeKind) -> Candidate {
        Candidate {
            hit: Hit {
                t,
                point: PixelPoint::new(t, 0.0),
                strength: 1.0,
            },
            kind,
            score: 0.5,
        }
    }

    /// A row: lit skin, then shadowed skin from x = 100, then a grey backdrop from 150.
    fn row(p: PixelPoint) -> Option<[f32; 3]> {
        if p.x < 0.0 || p.x >= 300.0 {
            return None;
        }
        let rgb = if p.x < 100.0 {
            [200, 150, 120]
        } else if p.x < 150.0 {
            [90, 62, 50]
        } else {
            [150, 152, 155]
        };
        Some(ycrcb(rgb))
    }

    #[test]
    fn a_shadowed_cheek_is_still_not_the_backdrop() {
        let ray = Ray::new(PixelPoint::new(0.0, 0.0), 1.0, 0.0);
        let r = Range {
            t_min: 60.0,
            t_max: 180.0,
            t_prior: 130.0,
            spread: 30.0,
        };
        let h = backdrop_edge(row, &ray, &r, 0.3, 3.0).unwrap();
        assert!((h.t - 150.0).abs() < 2.0, "{h:?}");
    }

    #[test]
    fn a_ray_leaving_the_photo_at_once_has_no_backdrop_edge() {
        let ray = Ray::new(PixelPoint::new(0.0, 0.0), 1.0, 0.0);
        let r = Range {
            t_min: 200.0,
            t_max: 298.0,
            t_prior: 250.0,
            spread: 30.0,
        };
        assert!(backdrop_edge(row, &ray, &r, 0.3, 3.0).is_none());
    }

    #[test]
    fn the_backdrop_edge_is_taken_where_it_makes_the_face_symmetric() {
        let sides = [
            vec![
                candidate(60.0, EdgeKind::Skin),
                candidate(98.0, EdgeKind::Backdrop),
            ],
            vec![
                candidate(100.0, EdgeKind::Skin),
                candidate(101.0, EdgeKind::Backdrop),
            ],
        ];
        let [l, r] = pair(&sides, 100.0, 0.05);
        assert_eq!(l.unwrap().kind, EdgeKind::Backdrop);
        assert_eq!(r.unwrap().kind, EdgeKind::Skin);
    }

    #[test]
    fn symmetric_skin_edges_are_kept_over_symmetric_backdrop_edges() {
        let sides = [
            vec![
                candidate(100.0, EdgeKind::Skin),
                candidate(125.0, EdgeKind::Backdrop),
            ],
            vec![
                candidate(101.0, EdgeKind::Skin),
                candidate(125.0, EdgeKind::Backdrop),
            ],
        ];
        let [l, r] = pair(&sides, 100.0, 0.05);
        assert_eq!(l.unwrap().kind, EdgeKind::Skin);
        assert_eq!(r.unwrap().kind, EdgeKind::Skin);
    }
}
