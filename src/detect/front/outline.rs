//! The face outline in the front photo. At the rows the shape prior gives the zygion,
//! gonion and jaw_mid (moved with the features found above them), a ray from the midline
//! outwards is searched for two kinds of edge: where the smoothed skin mask falls (face to
//! background or hair), and where the photo stops looking like the backdrop seen just
//! beyond the face on that same ray (scanning inwards from outside). The first is right
//! when hair or ears frame the face; the second when one cheek is in shadow, since a
//! shadowed cheek leaves the skin model's colours but is still not the backdrop. Faces are
//! near-symmetric, so the two sides are chosen together: the pair of edges whose distances
//! from the midline agree best and lie nearest the prior, the skin edge preferred on a tie
//! (without the prior's term, the shading of both jaw sides turning away from the light was
//! a symmetric pair well inside the face). The jaw's lower border (jaw_mid) is seen against
//! the neck, so a sharp luminance fall is a third candidate there. The zygion takes the
//! widest of the configured rows around its prior (most lateral point), within a band
//! that stops short of the ears. The menton is the sharpest fall of brightness below the
//! mouth (the chin's edge is also the shadow under it, even when the neck is skin-coloured
//! too), measured at a ~1 mm step so that the occluding contour wins over the gradual
//! shading of the chin's front.

use super::{Found, FrontCtx};
use crate::detect::plane::ycrcb;
use crate::detect::scan::{hit_or_prior, strongest_fall, Hit, Range, Ray};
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
/// Smallest half-step of a contour measurement, working pixels: below one pixel the two
/// samples fall inside the same blurred edge.
const MIN_HALF_STEP: f64 = 1.0;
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
    /// A sharp fall of luminance: the jaw's lower border against the neck, which is skin
    /// too and often as far from the backdrop.
    Luma,
}

/// One side's candidate edge on one row, with the strength normalised to confidence
/// units (0.5 at the measure's half value).
#[derive(Clone, Copy, Debug)]
struct Candidate {
    hit: Hit,
    kind: EdgeKind,
    score: f64,
}

/// Whether an outline row also looks for a sharp luminance fall ([`EdgeKind::Luma`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum LumaEdges {
    /// Skin and backdrop edges only.
    Off,
    /// Skin, backdrop and luminance edges.
    On,
}

/// The sharpest fall of luminance (relative to the skin's mean) along `ray` within `r`,
/// measured over `contour_edge_half` iod either side: an occluding contour (the jaw's
/// border, the chin's underside) is as sharp as the focus, while the shading of a surface
/// turning away from the light falls over millimetres, and a wider step would rate that
/// gradual fall the stronger.
fn contour_fall(ctx: &FrontCtx<'_>, ray: &Ray, r: &Range) -> Option<Hit> {
    let lum_scale = ctx.skin.mean_luma().max(1.0);
    let half = (ctx.cfg.contour_edge_half * ctx.iod).max(MIN_HALF_STEP);
    strongest_fall(ray, r, half, |p| {
        f64::from(ctx.gray.sample(p.x, p.y)) / lum_scale
    })
}

/// Both sides' edges on one outline row, subject's left first; `None` for a side without
/// any edge.
fn row_edges(
    ctx: &FrontCtx<'_>,
    targets: [PixelPoint; 2],
    range: (f64, f64),
    luma: LumaEdges,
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
        if luma == LumaEdges::On {
            if let Some(hit) = contour_fall(ctx, &ray, &r) {
                per_side[k].push(Candidate {
                    hit,
                    kind: EdgeKind::Luma,
                    score: hit.strength / (hit.strength + cfg.mask_half),
                });
            }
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
        t_priors,
        cfg.backdrop_cost,
        cfg.outline_prior_cost,
    )
}

/// The left and right candidates (subject's left first) whose distances from the midline
/// agree best, in units of the mean prior half-width of `t_priors` (each side's prior
/// distance), each edge other than the skin mask's costing `backdrop_cost` and each side's
/// distance off its prior `prior_cost` per prior distance; a side without candidates leaves
/// the other its first one.
fn pair(
    per_side: &[Vec<Candidate>; 2],
    t_priors: [f64; 2],
    backdrop_cost: f64,
    prior_cost: f64,
) -> [Option<Candidate>; 2] {
    let width = (0.5 * (t_priors[0] + t_priors[1])).max(f64::EPSILON);
    let off =
        |c: &Candidate, k: usize| (c.hit.t - t_priors[k]).abs() / t_priors[k].max(f64::EPSILON);
    let mut best: Option<(f64, Candidate, Candidate)> = None;
    for l in &per_side[0] {
        for r in &per_side[1] {
            let asym = (l.hit.t - r.hit.t).abs() / width;
            let extra = [l, r].iter().filter(|c| c.kind != EdgeKind::Skin).count() as f64;
            let cost = asym + backdrop_cost * extra + prior_cost * (off(l, 0) + off(r, 1));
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
            // The jaw's lower border between its angle and the chin is seen against the
            // neck: a luminance edge only. The zygion and gonion have the backdrop, hair
            // or ears beside them, and a luminance fall there is the cheek's shading.
            let luma = if l == Lateral::JawMid {
                LumaEdges::On
            } else {
                LumaEdges::Off
            };
            let edges = row_edges(ctx, moved, range, luma);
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
    menton(ctx, found, st);
}

/// The menton: the chin's contour down the midline from the stomion `st` (the prior's
/// when the mouth was not found).
fn menton(ctx: &FrontCtx<'_>, found: &mut Found, st: Option<PixelPoint>) {
    let cfg = ctx.cfg;
    let mid_x = |p: PixelPoint| ctx.midline_at(p);
    let st_id = LandmarkId::Midline(Midline::Stomion);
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
    let placed = hit_or_prior(
        contour_fall(ctx, &ray, &r),
        target,
        cfg.mask_half,
        cfg.tolerance * ctx.iod,
        cfg.prior_confidence,
    );
    found.insert(me, placed);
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
        let [l, r] = pair(&sides, [100.0; 2], 0.05, 0.0);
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
        let [l, r] = pair(&sides, [100.0; 2], 0.05, 0.0);
        assert_eq!(l.unwrap().kind, EdgeKind::Skin);
        assert_eq!(r.unwrap().kind, EdgeKind::Skin);
    }

    #[test]
    fn a_symmetric_pair_of_shading_edges_deep_inside_loses_to_the_outline_near_the_prior() {
        // Both jaw sides in shade: skin edges at 0.78 of the prior on both sides, the
        // backdrop's at the prior itself.
        let sides = [
            vec![
                candidate(78.0, EdgeKind::Skin),
                candidate(100.0, EdgeKind::Backdrop),
            ],
            vec![
                candidate(78.0, EdgeKind::Skin),
                candidate(101.0, EdgeKind::Backdrop),
            ],
        ];
        let [l, r] = pair(&sides, [100.0; 2], 0.05, 0.0);
        assert_eq!(l.unwrap().kind, EdgeKind::Skin, "without the prior's term");
        let cfg = super::super::FrontConfig::default();
        let [l, r2] = pair(
            &sides,
            [100.0; 2],
            cfg.backdrop_cost,
            cfg.outline_prior_cost,
        );
        assert_eq!(l.unwrap().kind, EdgeKind::Backdrop);
        assert_eq!(r2.unwrap().kind, EdgeKind::Backdrop);
        assert_eq!(r.unwrap().kind, EdgeKind::Skin);
    }

    /// A chin seen down the midline: lit skin (160) shading off over 24 px to 64, then a
    /// sharp step at 60 into the shadow under the chin (24).
    fn chin(p: PixelPoint) -> f64 {
        match p.y {
            y if y < 10.0 => 160.0,
            y if y < 34.0 => 160.0 - 4.0 * (y - 10.0),
            y if y < 60.0 => 64.0,
            _ => 24.0,
        }
    }

    #[test]
    fn a_fine_step_finds_the_sharp_contour_and_a_coarse_one_the_gradual_shading() {
        let ray = Ray::new(PixelPoint::new(0.0, 0.0), 0.0, 1.0);
        let r = Range {
            t_min: 0.0,
            t_max: 80.0,
            t_prior: 45.0,
            spread: 0.0,
        };
        let fine = strongest_fall(&ray, &r, 2.0, chin).unwrap();
        assert!((fine.t - 60.0).abs() < 2.5, "{fine:?}");
        let coarse = strongest_fall(&ray, &r, 8.0, chin).unwrap();
        assert!(coarse.t > 10.0 && coarse.t < 34.0, "{coarse:?}");
    }
}
