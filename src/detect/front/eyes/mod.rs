//! Eyes in the front photo: pupils as the two strongest dark blobs (a difference of
//! Gaussians at the iris's scale: dark iris and lashes inside, bright sclera and lid skin
//! around) in the upper half of the face box, chosen as a pair at similar heights whose
//! surroundings are mirror images of each other (a face is nearly symmetric; an iris and
//! the other eye's corner, or a socket shadow, are not); then the
//! canthi and lid margins as the ends of the eye opening (the non-skin region around the
//! iris) along and across the eye's axis, the canthi then refined by template matching
//! ([`super::template`]). Blob-plus-edges needs no training data, works on
//! any iris colour (the iris is darker than its surround in every natural photo) and on grey
//! photos.

use super::face::FaceBox;
use super::front::{Found, FrontConfig, FrontCtx};
use super::plane::{Plane, Window};
use super::scan::{confidence, strongest_fall, Range, Ray};
use crate::geometry::{PixelPoint, Side};
use crate::landmarks::scheme::{LandmarkId, Lateral};

/// A candidate pupil.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Blob {
    at: PixelPoint,
    response: f64,
}

/// How elongated the response's peak at `at` is: tr(H)^2 / det(H) of the response's
/// Hessian from differences `h` pixels apart, Lowe's edge test (SIFT): 4 for a round blob,
/// (r + 1)^2 / r for one r times longer than wide, without bound for a bar; infinite where
/// the peak is no maximum in every direction. An iris (round, even under a lid and lashes)
/// measured 4 to 7 on the two real photos; a glasses frame's rim or bar, a brow, a lid
/// crease 11 to 250.
fn elongation(resp: &Window, at: PixelPoint, h: f64) -> f64 {
    let r = |dx: f64, dy: f64| f64::from(resp.sample(at.x + dx * h, at.y + dy * h));
    let c = r(0.0, 0.0);
    let dxx = r(1.0, 0.0) + r(-1.0, 0.0) - 2.0 * c;
    let dyy = r(0.0, 1.0) + r(0.0, -1.0) - 2.0 * c;
    let dxy = (r(1.0, 1.0) - r(1.0, -1.0) - r(-1.0, 1.0) + r(-1.0, -1.0)) / 4.0;
    let det = dxx * dyy - dxy * dxy;
    if det <= 0.0 || dxx + dyy >= 0.0 {
        return f64::INFINITY;
    }
    (dxx + dyy).powi(2) / det
}

/// Whether the dark blob at `at` (scale `sigma`) is where bars of a glasses frame meet:
/// dark straight up or down and to one side, near and far ([`JUNCTION_REACH`]), as a lens
/// rim's upright side and the temple or the bridge leaving it, or a rim's corner. An iris
/// has bright sclera to both sides, so its dark lid and brow above do not make it one.
/// "Dark" is below `dark_fraction` of the way from the blob's centre to the median of the
/// eight patches around it at the near reach. Directions are the image's: the test
/// tolerates the few degrees of roll a reading is left with ([`JUNCTION_ACROSS`] at the
/// far reach).
fn frame_junction(gray: &Plane, at: PixelPoint, sigma: f64, dark_fraction: f64) -> bool {
    let r = (sigma * JUNCTION_PATCH).max(1.0);
    let p = |dx: f64, dy: f64| {
        let (x, y) = (at.x + dx * sigma, at.y + dy * sigma);
        gray.mean_in(
            (x - r).floor() as i64,
            (y - r).floor() as i64,
            (x + r).ceil() as i64,
            (y + r).ceil() as i64,
        )
        .unwrap_or(f64::NAN)
    };
    let c = p(0.0, 0.0);
    let (near, far) = JUNCTION_REACH;
    let mut ring: Vec<f64> = (0..8)
        .map(|k| {
            let a = f64::from(k) * std::f64::consts::FRAC_PI_4;
            p(near * a.cos(), near * a.sin())
        })
        .collect();
    ring.sort_by(f64::total_cmp);
    let reference = (ring[3] + ring[4]) / 2.0;
    let contrast = reference - c;
    // The darkest of three patches across the arm: the blob's peak lies a pixel or two
    // off a thin rim's centre line, towards the mass of the bars that meet there.
    let darkest = |dx: f64, dy: f64, reach: f64| {
        [-JUNCTION_ACROSS, 0.0, JUNCTION_ACROSS]
            .iter()
            .map(|o| p(dx * reach - dy * o, dy * reach + dx * o))
            .fold(f64::INFINITY, f64::min)
    };
    let dark = |dx: f64, dy: f64| {
        darkest(dx, dy, near) < c + dark_fraction * contrast
            && darkest(dx, dy, far) < c + dark_fraction * contrast
    };
    contrast > JUNCTION_MIN_CONTRAST
        && (dark(0.0, 1.0) || dark(0.0, -1.0))
        && (dark(-1.0, 0.0) || dark(1.0, 0.0))
}

/// Half-size of the patches [`frame_junction`] averages, in blob sigmas.
const JUNCTION_PATCH: f64 = 0.25;
/// How far across an arm [`frame_junction`] looks for it, in blob sigmas: a 4-pixel rim
/// at a sigma of 6 pixels, or one turned by 8 degrees at the far reach.
const JUNCTION_ACROSS: f64 = 0.6;
/// The two distances [`frame_junction`] looks along each direction, in blob sigmas: both
/// beyond an iris (radius ~1.4) and its sclera's first half.
const JUNCTION_REACH: (f64, f64) = (2.5, 4.0);
/// Least contrast (grey levels) between the blob and its ring for the test to apply.
const JUNCTION_MIN_CONTRAST: f64 = 10.0;

/// Local maxima of `resp` inside the box fractions, strongest first.
fn blobs(resp: &Window, face: &FaceBox, fx: (f64, f64), fy: (f64, f64), keep: usize) -> Vec<Blob> {
    let (x0, y0) = face.at(fx.0, fy.0);
    let (x1, y1) = face.at(fx.1, fy.1);
    let (x0, x1) = (x0.max(1.0) as i64, x1 as i64);
    let (y0, y1) = (y0.max(1.0) as i64, y1 as i64);
    let mut out = Vec::new();
    for y in y0..=y1 {
        for x in x0..=x1 {
            let v = resp.at(x, y);
            if v <= 0.0 {
                continue;
            }
            let is_max = (-1..=1).all(|dy| {
                (-1..=1).all(|dx| {
                    (dx == 0 && dy == 0)
                        || resp.at(x + dx, y + dy) < v
                        || (resp.at(x + dx, y + dy) == v && (dy, dx) > (0, 0))
                })
            });
            if is_max {
                out.push(Blob {
                    at: PixelPoint::new(x as f64 + 0.5, y as f64 + 0.5),
                    response: f64::from(v),
                });
            }
        }
    }
    out.sort_by(|a, b| {
        b.response
            .total_cmp(&a.response)
            .then(a.at.y.total_cmp(&b.at.y))
            .then(a.at.x.total_cmp(&b.at.x))
    });
    out.truncate(keep);
    out
}

/// Half the side of the square patches the sclera is sampled in, box widths (~1.5 mm either
/// side of the sample point): wide enough to average out noise and lashes, narrow enough to
/// fit the white beside a small iris.
const SCLERA_PATCH: f64 = 0.01;
/// Distances sampled on each side, from the first to the last of `sclera_reach`.
const SCLERA_STEPS: usize = 5;

/// How bright the whites of an eye centred on `at` would be: on each side of it along the
/// row, the brightest patch between `cfg.sclera_reach` box widths away; then the dimmer of
/// the two sides. An iris looking straight ahead has sclera on both sides; an eye corner,
/// a brow or a nostril has skin on at least one.
fn sclera_brightness(gray: &Plane, face: &FaceBox, at: PixelPoint, cfg: &FrontConfig) -> f64 {
    let r = (SCLERA_PATCH * face.w).max(1.0);
    let (near, far) = cfg.sclera_reach;
    let side = |s: f64| {
        (0..SCLERA_STEPS)
            .filter_map(|i| {
                let d = near + (far - near) * i as f64 / (SCLERA_STEPS - 1) as f64;
                let x = at.x + s * d * face.w;
                gray.mean_in(
                    (x - r).floor() as i64,
                    (at.y - r).floor() as i64,
                    (x + r).ceil() as i64,
                    (at.y + r).ceil() as i64,
                )
            })
            .fold(f64::NEG_INFINITY, f64::max)
    };
    side(-1.0).min(side(1.0))
}

/// Sample columns and rows of the patches compared by [`mirror_similarity`]: about one
/// sample per 1.5 mm, finer than an iris radius (~6 mm) and a lid margin's blur (~3 mm).
const MIRROR_SAMPLES: (usize, usize) = (13, 7);

/// Reach of a Gaussian blur, in its sigmas: the window [`shading_free`] filters is grown by
/// this much so its borders do not bias the local mean inside the area asked for.
const BLUR_REACH: f64 = 3.0;

/// `gray` over `area` (x0, y0, x1, y1) smoothed at the scale of `sigma` and divided by its
/// local mean at `shading` pixels: the pattern of the face's features without the light's
/// gradients. Values are exact inside `area` grown by `reads` pixels (and one more for a
/// bilinear read); beyond that the window ends after the fine blur's reach.
///
/// The fine blur runs only on `area` grown by its own reach, not on the local mean's
/// wider window: inside `area` each value is then made from the same pixels with the same
/// taps in the same order, so it is the wider blur's bit for bit, at a third of its cost
/// (on the sample's 1 MP front the wider window was 657 x 477 pixels, a twentieth of the
/// front's time).
fn shading_free(
    gray: &Plane,
    area: (f64, f64, f64, f64),
    reads: f64,
    sigma: f64,
    shading: f64,
) -> Window {
    let grown = |m: f64| gray.window(area.0 - m, area.1 - m, area.2 + m, area.3 + m);
    let (wide_win, wide_off) = grown(BLUR_REACH * shading);
    let wide = wide_win.blurred_wide(shading);
    // The kernel's reach, whole pixels, and one more for a bilinear read at the edge.
    let (win, off) = grown(reads + (BLUR_REACH * sigma).ceil() + 1.0);
    let fine = win.blurred(sigma);
    // Both windows are cut at whole pixels, so the fine one starts a whole number of
    // pixels into the wide one (none where both were clipped at the photo's edge).
    let (dx, dy) = ((off.0 - wide_off.0) as i64, (off.1 - wide_off.1) as i64);
    let mut data = Vec::with_capacity(fine.data.len());
    for y in 0..fine.height {
        for x in 0..fine.width {
            let w = wide.at(x as i64 + dx, y as i64 + dy);
            data.push(fine.data[y * fine.width + x] / w.max(1.0));
        }
    }
    let plane = Plane {
        width: fine.width,
        height: fine.height,
        data,
    };
    Window { plane, off }
}

/// How alike two candidate eyes look when one is mirrored: the normalised correlation
/// (-1..1) of `plane` sampled on a grid `cfg.mirror_patch` box widths around each, the
/// left one's grid mirrored across the perpendicular bisector of the line joining them
/// (so a rolled head still matches). A face is nearly mirror-symmetric, so two irises
/// match, while an iris paired with the other eye's corner, with a socket shadow or with a
/// brow end does not. 0 when either patch is flat.
fn mirror_similarity(
    plane: &Window,
    face: &FaceBox,
    r: PixelPoint,
    l: PixelPoint,
    cfg: &FrontConfig,
) -> f64 {
    let (dx, dy) = (l.x - r.x, l.y - r.y);
    let len = dx.hypot(dy).max(f64::MIN_POSITIVE);
    let (ax, ay) = (dx / len, dy / len);
    let (nx, ny) = (-ay, ax);
    let (hw, hh) = (cfg.mirror_patch.0 * face.w, cfg.mirror_patch.1 * face.w);
    let (cols, rows) = MIRROR_SAMPLES;
    let step = |i: usize, n: usize| 2.0 * i as f64 / (n - 1) as f64 - 1.0;
    let (mut a, mut b) = (Vec::new(), Vec::new());
    for j in 0..rows {
        let v = hh * step(j, rows);
        for i in 0..cols {
            let u = hw * step(i, cols);
            a.push(f64::from(
                plane.sample(r.x + u * ax + v * nx, r.y + u * ay + v * ny),
            ));
            b.push(f64::from(
                plane.sample(l.x - u * ax + v * nx, l.y - u * ay + v * ny),
            ));
        }
    }
    let n = a.len() as f64;
    let (ma, mb) = (a.iter().sum::<f64>() / n, b.iter().sum::<f64>() / n);
    let (mut ab, mut aa, mut bb) = (0.0, 0.0, 0.0);
    for (x, y) in a.iter().zip(&b) {
        ab += (x - ma) * (y - mb);
        aa += (x - ma) * (x - ma);
        bb += (y - mb) * (y - mb);
    }
    if aa <= 0.0 || bb <= 0.0 {
        return 0.0;
    }
    ab / (aa * bb).sqrt()
}

/// Re-weights candidates: one with another strong candidate just below it is probably a
/// brow above its eye (brows are as dark as eyes, and always above them); one inside a box
/// of the eye cascade is probably an eye; one with whites brighter than the face's skin on
/// both sides of it is probably an iris (a light iris in a dark face is no darker than the
/// skin, and the eye's corners or lashes then made stronger blobs).
fn rank(
    c: &[Blob],
    face: &FaceBox,
    eye_boxes: &[FaceBox],
    cfg: &FrontConfig,
    (gray, resp): (&Plane, &Window),
    skin_luma: f64,
) -> Vec<Blob> {
    // A bar (a glasses rim, a brow, a crease) is neither a pupil nor an eye that makes
    // the candidate above it a brow. The Hessian is taken at half the blob's sigma: fine
    // enough to see a bar's length, coarse enough to ignore pixel noise.
    let step = cfg.iris_sigma * face.w / 2.0;
    let bar: Vec<bool> = c
        .iter()
        .map(|b| {
            elongation(resp, b.at, step) > cfg.bar_elongation
                || (cfg.junction_dark > 0.0
                    && frame_junction(gray, b.at, cfg.iris_sigma * face.w, cfg.junction_dark))
        })
        .collect();
    c.iter()
        .zip(&bar)
        .map(|(b, is_bar)| {
            let below = c.iter().zip(&bar).any(|(o, o_bar)| {
                let dy = (o.at.y - b.at.y) / face.w;
                let dx = (o.at.x - b.at.x).abs() / face.w;
                !o_bar
                    && o.response >= cfg.stack_ratio * b.response
                    && dx < cfg.stack_dx
                    && dy > cfg.stack_dy.0
                    && dy < cfg.stack_dy.1
            });
            let in_eye = eye_boxes
                .iter()
                .any(|e| b.at.x > e.x && b.at.x < e.x + e.w && b.at.y > e.y && b.at.y < e.y + e.h);
            let sclera = sclera_brightness(gray, face, b.at, cfg) - skin_luma;
            let mut response = b.response;
            if sclera > 0.0 {
                response *= 1.0 + cfg.sclera_bonus * sclera / (sclera + cfg.gray_half);
            }
            if below {
                response *= cfg.brow_penalty;
            }
            if *is_bar {
                response *= cfg.bar_penalty;
            }
            if in_eye {
                response *= cfg.eye_box_bonus;
            }
            Blob { at: b.at, response }
        })
        .collect()
}

/// The centres and widths of the eye-cascade boxes whose centre lies on `side` of the
/// face (the subject's right is the image's left half of the box).
fn eye_centres(eye_boxes: &[FaceBox], face: &FaceBox, side: Side) -> Vec<(PixelPoint, f64)> {
    let mid = face.x + face.w / 2.0;
    eye_boxes
        .iter()
        .map(|e| (PixelPoint::new(e.x + e.w / 2.0, e.y + e.h / 2.0), e.w))
        .filter(|(c, _)| (c.x < mid) == (side == Side::Right))
        .collect()
}

/// What a pupil at `p` loses for its distance from the nearest of its side's eye boxes
/// (`centres` from [`eye_centres`]): [`FrontConfig::eye_box_cost`] per box width beyond
/// [`FrontConfig::eye_box_free`], counted up to [`FrontConfig::eye_box_cap`]; nothing when
/// the cascade found no eye on that side.
fn eye_box_cost(p: PixelPoint, centres: &[(PixelPoint, f64)], cfg: &FrontConfig) -> f64 {
    centres
        .iter()
        .map(|(c, w)| p.distance(*c) / w.max(f64::MIN_POSITIVE) - cfg.eye_box_free)
        .reduce(f64::min)
        .map_or(0.0, |d| d.clamp(0.0, cfg.eye_box_cap) * cfg.eye_box_cost)
}

/// The pupils, subject's right (image left) first, with confidences; `None` when the face
/// box holds no pair of dark blobs.
pub fn pupils(
    gray: &Plane,
    face: &FaceBox,
    cfg: &FrontConfig,
    fixed: [Option<PixelPoint>; 2],
    eye_boxes: &[FaceBox],
    skin_luma: f64,
) -> Option<[(PixelPoint, f64); 2]> {
    let sigma = cfg.iris_sigma * face.w;
    let (ax, ay) = face.at(cfg.eye_cols.0, cfg.eye_rows.0);
    let (bx, by) = face.at(cfg.eye_cols.1, cfg.eye_rows.1);
    let resp = gray.dark_blobs(sigma, cfg.surround_ratio, (ax, ay, bx, by));
    let fy = cfg.eye_rows;
    let right = blobs(&resp, face, (cfg.eye_cols.0, 0.5), fy, cfg.candidates);
    let left = blobs(&resp, face, (0.5, cfg.eye_cols.1), fy, cfg.candidates);
    let pick = |fixed: Option<PixelPoint>, c: &[Blob]| -> Vec<Blob> {
        match fixed {
            Some(p) => vec![Blob {
                at: p,
                response: f64::from(resp.sample(p.x, p.y)).max(cfg.blob_half),
            }],
            None => c.to_vec(),
        }
    };
    let (right, left) = (pick(fixed[0], &right), pick(fixed[1], &left));
    let (right, left) = (
        rank(&right, face, eye_boxes, cfg, (gray, &resp), skin_luma),
        rank(&left, face, eye_boxes, cfg, (gray, &resp), skin_luma),
    );
    // The shading-free pattern the mirror cost compares; not made when that cost is off.
    let reach = cfg.mirror_patch.0.max(cfg.mirror_patch.1) * face.w;
    // A patch turned with the pair's axis reaches its corners' distance from its centre.
    let corners = cfg.mirror_patch.0.hypot(cfg.mirror_patch.1) * face.w;
    let pattern = (cfg.mirror_cost > 0.0).then(|| {
        shading_free(
            gray,
            (ax - reach, ay - reach, bx + reach, by + reach),
            corners - reach,
            sigma / 2.0,
            cfg.mirror_shading * face.w,
        )
    });
    let (right_boxes, left_boxes) = (
        eye_centres(eye_boxes, face, Side::Right),
        eye_centres(eye_boxes, face, Side::Left),
    );
    let mut best: Option<(f64, Blob, Blob)> = None;
    for r in &right {
        for l in &left {
            let dx = l.at.x - r.at.x;
            let dy = (l.at.y - r.at.y).abs();
            if dx < cfg.min_pupil_gap * face.w {
                continue;
            }
            let centre = ((l.at.x + r.at.x) / 2.0 - (face.x + face.w / 2.0)).abs();
            // Eyes sit level and either side of the box centre: both deviations cost,
            // measured in box widths.
            // The pupils' distance is a stable fraction of the cascade's box (the box is
            // drawn from the eyes' own Haar features): a pair much closer or wider than
            // that is an eye and a shadow beside the nose, or an eye and a brow end.
            let gap = (dx / face.w - cfg.pupil_gap).abs();
            // A face is nearly mirror-symmetric: a pair whose surroundings are not mirror
            // images (an iris and the other eye's corner) costs.
            let mirror = pattern.as_ref().map_or(0.0, |p| {
                cfg.mirror_cost * (1.0 - mirror_similarity(p, face, r.at, l.at, cfg)) / 2.0
            });
            let penalty = (cfg.tilt_cost * dy + cfg.centre_cost * centre) / face.w
                + cfg.gap_cost * gap
                + mirror
                + eye_box_cost(r.at, &right_boxes, cfg)
                + eye_box_cost(l.at, &left_boxes, cfg);
            let score = (r.response + l.response) * (1.0 - penalty).max(0.0);
            if best.is_none_or(|(b, _, _)| score > b) {
                best = Some((score, *r, *l));
            }
        }
    }
    let (_, r, l) = best?;
    let c = |b: &Blob| confidence(b.response, cfg.blob_half, 0.0, 0.0);
    Some([(r.at, c(&r)), (l.at, c(&l))])
}

/// Canthi and lid margins of both eyes, given the pupils already in `found`.
pub fn eye_corners_and_lids(ctx: &FrontCtx<'_>, found: &mut Found) {
    let cfg = ctx.cfg;
    for side in Side::ALL {
        let id = |l| LandmarkId::Lateral(side, l);
        let Some(&(pupil, _)) = found.get(&id(Lateral::Pupil)) else {
            continue;
        };
        // Outwards (towards the exocanthion) in the image: the subject's left is image +x.
        let out = side.x_sign();
        let (ax, ay) = ctx.axis;
        let (dx, dy) = ctx.down;
        let not_skin = |p: PixelPoint| 1.0 - f64::from(ctx.skin_mask.sample(p.x, p.y));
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
            match strongest_fall(&ray, &r, half, f) {
                Some(h) => {
                    let conf = confidence(
                        h.strength,
                        cfg.mask_half,
                        h.point.distance(target),
                        cfg.tolerance * ctx.iod,
                    );
                    found.insert(id(l), (h.point, conf));
                }
                None => {
                    found.insert(id(l), (target, cfg.prior_confidence));
                }
            }
        }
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
            match strongest_fall(&ray, &r, half, not_skin) {
                Some(h) => {
                    let conf = confidence(
                        h.strength,
                        cfg.mask_half,
                        h.point.distance(target),
                        cfg.tolerance * ctx.iod,
                    );
                    found.insert(id(l), (h.point, conf));
                }
                None => {
                    found.insert(id(l), (target, cfg.prior_confidence));
                }
            }
        }
    }
    super::template::refine(ctx, found, &[Lateral::Exocanthion, Lateral::Endocanthion]);
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A light plane with dark discs of radius 6 px at (x, y) of the given grey values.
    fn discs(w: usize, h: usize, centres: &[(f64, f64, f32)]) -> Plane {
        let mut gray = Plane::filled(w, h, 200.0);
        for &(cx, cy, v) in centres {
            for y in 0..h {
                for x in 0..w {
                    if (x as f64 + 0.5 - cx).hypot(y as f64 + 0.5 - cy) < 6.0 {
                        gray.set(x, y, v);
                    }
                }
            }
        }
        gray
    }

    /// The skin's mean luma in the synthetic planes: the planes' light background.
    const SKIN: f64 = 200.0;

    /// The pupils with the default settings, no manual points and no eye boxes.
    fn default_pupils(gray: &Plane, face: &FaceBox) -> [(PixelPoint, f64); 2] {
        pupils(gray, face, &FrontConfig::default(), [None, None], &[], SKIN).unwrap()
    }

    fn test_face() -> FaceBox {
        FaceBox {
            x: 20.0,
            y: 20.0,
            w: 160.0,
            h: 160.0,
        }
    }

    #[test]
    fn two_dark_discs_are_found_as_the_pupils_in_image_order() {
        let (w, h) = (200usize, 200usize);
        let gray = discs(w, h, &[(70.0, 80.0, 30.0), (130.0, 82.0, 30.0)]);
        let face = test_face();
        let [r, l] = default_pupils(&gray, &face);
        assert!(r.0.distance(PixelPoint::new(70.0, 80.0)) < 2.0, "{r:?}");
        assert!(l.0.distance(PixelPoint::new(130.0, 82.0)) < 2.0, "{l:?}");
        assert!(r.1 > 0.5 && l.1 > 0.5);
    }

    #[test]
    fn a_dark_shadow_beside_the_nose_loses_to_a_faint_eye_at_the_right_distance() {
        // A pale (blue) right iris at the expected distance, a black shadow between it and
        // the nose: the shadow is the stronger blob but makes an implausibly narrow pair.
        // Bare discs without whites or lids are no face, so the mirror cost is off: this
        // checks the spacing cost alone.
        let (w, h) = (200usize, 200usize);
        let gray = discs(
            w,
            h,
            &[(66.0, 80.0, 110.0), (82.0, 80.0, 0.0), (134.0, 80.0, 30.0)],
        );
        let face = test_face();
        let cfg = FrontConfig {
            mirror_cost: 0.0,
            ..FrontConfig::default()
        };
        let [r, l] = pupils(&gray, &face, &cfg, [None, None], &[], SKIN).unwrap();
        assert!(r.0.distance(PixelPoint::new(66.0, 80.0)) < 2.0, "{r:?}");
        assert!(l.0.distance(PixelPoint::new(134.0, 80.0)) < 2.0, "{l:?}");
    }

    #[test]
    fn a_stronger_blob_beyond_the_eye_box_loses_to_the_faint_iris_at_its_centre() {
        // A faint left iris (a shaded eye) and a black shadow just beyond its eye box:
        // without the box's distance cost the shadow wins even though the iris is in the
        // box (and gets its bonus); with it, the iris at the box's centre wins. The pair's
        // other costs are off, so only the eye boxes tell the two apart.
        let (w, h) = (200usize, 200usize);
        let (right, left, shadow) = ((66.0, 80.0), (134.0, 80.0), (155.0, 80.0));
        let gray = discs(
            w,
            h,
            &[
                (right.0, right.1, 30.0),
                (left.0, left.1, 180.0),
                (shadow.0, shadow.1, 0.0),
            ],
        );
        let face = test_face();
        let eye_box = |(x, y): (f64, f64)| FaceBox {
            x: x - 18.0,
            y: y - 18.0,
            w: 36.0,
            h: 36.0,
        };
        let boxes = [eye_box(right), eye_box(left)];
        let cfg = FrontConfig {
            mirror_cost: 0.0,
            gap_cost: 0.0,
            centre_cost: 0.0,
            ..FrontConfig::default()
        };
        let no_cost = FrontConfig {
            eye_box_cost: 0.0,
            ..cfg.clone()
        };
        let at = |c: &FrontConfig| pupils(&gray, &face, c, [None, None], &boxes, SKIN).unwrap();
        let [_, l] = at(&no_cost);
        assert!(
            l.0.distance(PixelPoint::new(shadow.0, shadow.1)) < 2.0,
            "{l:?}"
        );
        let [r, l] = at(&cfg);
        assert!(
            r.0.distance(PixelPoint::new(right.0, right.1)) < 2.0,
            "{r:?}"
        );
        assert!(l.0.distance(PixelPoint::new(left.0, left.1)) < 2.0, "{l:?}");
    }

    #[test]
    fn a_side_without_an_eye_box_costs_nothing_and_the_nearest_box_counts() {
        let cfg = FrontConfig::default();
        let p = PixelPoint::new(100.0, 50.0);
        assert_eq!(eye_box_cost(p, &[], &cfg), 0.0);
        let near = (PixelPoint::new(100.0, 52.0), 40.0);
        let far = (PixelPoint::new(160.0, 50.0), 40.0);
        assert_eq!(eye_box_cost(p, &[far, near], &cfg), 0.0);
        // 1.5 box widths away, counted only up to the cap.
        let capped = eye_box_cost(p, &[far], &cfg);
        assert!(
            (capped - cfg.eye_box_cap * cfg.eye_box_cost).abs() < 1e-12,
            "{capped}"
        );
        let face = test_face();
        let boxes = [
            FaceBox {
                x: 40.0,
                y: 60.0,
                w: 40.0,
                h: 40.0,
            },
            FaceBox {
                x: 120.0,
                y: 60.0,
                w: 40.0,
                h: 40.0,
            },
        ];
        let right = eye_centres(&boxes, &face, Side::Right);
        let left = eye_centres(&boxes, &face, Side::Left);
        assert_eq!(right, vec![(PixelPoint::new(60.0, 80.0), 40.0)]);
        assert_eq!(left, vec![(PixelPoint::new(140.0, 80.0), 40.0)]);
    }

    /// A grey plane with an eye at each of `irises`: a white opening 2 x 20 by 2 x 8 px
    /// around a dark iris of radius 6 px, and a darker lid line above it.
    fn eyes_plane(irises: &[(f64, f64)]) -> Plane {
        let (w, h) = (200usize, 200usize);
        let mut gray = Plane::filled(w, h, 140.0);
        for y in 0..h {
            for x in 0..w {
                let (px, py) = (x as f64 + 0.5, y as f64 + 0.5);
                for &(cx, cy) in irises {
                    let (dx, dy) = (px - cx, py - cy);
                    if (dx / 20.0).powi(2) + (dy / 8.0).powi(2) < 1.0 {
                        gray.set(x, y, if dx.hypot(dy) < 6.0 { 40.0 } else { 230.0 });
                    } else if dy > -11.0 && dy < -8.0 && dx.abs() < 20.0 {
                        gray.set(x, y, 70.0);
                    }
                }
            }
        }
        gray
    }

    /// The whole plane as a window.
    fn whole(plane: Plane) -> Window {
        Window {
            plane,
            off: (0.0, 0.0),
        }
    }

    #[test]
    fn two_irises_are_mirror_images_and_an_iris_with_the_other_eyes_corner_is_not() {
        let gray = eyes_plane(&[(70.0, 80.0), (130.0, 80.0)]);
        let (face, cfg) = (test_face(), FrontConfig::default());
        let plane = whole(gray.blurred(1.0));
        let (r, l) = (PixelPoint::new(70.0, 80.0), PixelPoint::new(130.0, 80.0));
        let pair = mirror_similarity(&plane, &face, r, l, &cfg);
        assert!(pair > 0.95, "{pair}");
        // The right iris with the left eye's outer corner, 20 px beyond its iris.
        let corner = PixelPoint::new(150.0, 80.0);
        let wrong = mirror_similarity(&plane, &face, r, corner, &cfg);
        assert!(wrong < 0.5, "{wrong}");
    }

    #[test]
    fn a_pair_shifted_onto_an_inner_and_an_outer_corner_loses_to_the_mirror_image_irises() {
        // Pale irises, and dark blobs (shadows) just beyond the right eye's inner corner and the
        // left eye's outer corner: that pair has the irises' spacing and height, stronger
        // blobs, and a face box centred between the two pairs; only its looks differ.
        let mut gray = eyes_plane(&[(64.0, 80.0), (136.0, 80.0)]);
        for y in 0..gray.height {
            for x in 0..gray.width {
                let (px, py) = (x as f64 + 0.5, y as f64 + 0.5);
                if (px - 64.0).hypot(py - 80.0) < 6.0 || (px - 136.0).hypot(py - 80.0) < 6.0 {
                    gray.set(x, y, 110.0);
                }
                if (px - 90.0).hypot(py - 80.0) < 6.0 || (px - 162.0).hypot(py - 80.0) < 6.0 {
                    gray.set(x, y, 100.0);
                }
            }
        }
        let face = FaceBox {
            x: 33.0,
            y: 20.0,
            w: 160.0,
            h: 160.0,
        };
        // The whites' bonus off, so only the symmetry tells the pairs apart; the brow test
        // too, as the plane has no brows (the skin below each white would count as an eye
        // below a brow).
        let cfg = FrontConfig {
            sclera_bonus: 0.0,
            brow_penalty: 1.0,
            ..FrontConfig::default()
        };
        let [r, l] = pupils(&gray, &face, &cfg, [None, None], &[], SKIN).unwrap();
        assert!(r.0.distance(PixelPoint::new(64.0, 80.0)) < 2.0, "{r:?}");
        assert!(l.0.distance(PixelPoint::new(136.0, 80.0)) < 2.0, "{l:?}");
        let blind = FrontConfig {
            mirror_cost: 0.0,
            ..cfg
        };
        let [r, _] = pupils(&gray, &face, &blind, [None, None], &[], SKIN).unwrap();
        assert!(r.0.distance(PixelPoint::new(90.0, 80.0)) < 2.0, "{r:?}");
    }

    #[test]
    fn the_shading_free_pattern_is_the_whole_windows_bit_for_bit_where_it_is_read() {
        // The sample's front: the pattern blurred on the local mean's whole window (as
        // before the fine blur was confined) against the confined one, inside the area
        // and the reads' margin; the area reaches the photo's top edge on purpose.
        let img = crate::photo::load_photo(&crate::sample::sample_dir().join("front.png")).unwrap();
        let gray = Plane::luma(&img);
        let (area, reads, sigma, shading) = ((150.0, -10.0, 420.0, 260.5), 6.3, 4.0, 40.0);
        let m = BLUR_REACH * shading;
        let (win, off) = gray.window(area.0 - m, area.1 - m, area.2 + m, area.3 + m);
        let (fine, wide) = (win.blurred(sigma), win.blurred_wide(shading));
        let confined = shading_free(&gray, area, reads, sigma, shading);
        assert!(confined.plane.data.len() < fine.data.len() / 2);
        let (mut compared, reach) = (0, reads + 1.0);
        for y in (area.1 - reach).floor().max(0.0) as i64..(area.3 + reach).ceil() as i64 {
            for x in (area.0 - reach).floor() as i64..(area.2 + reach).ceil() as i64 {
                let (wx, wy) = (x - off.0 as i64, y - off.1 as i64);
                let whole = fine.at(wx, wy) / wide.at(wx, wy).max(1.0);
                assert_eq!(confined.at(x, y).to_bits(), whole.to_bits(), "({x}, {y})");
                compared += 1;
            }
        }
        assert!(compared > 50_000, "{compared}");
    }

    #[test]
    fn a_shading_gradient_across_the_face_does_not_break_the_mirror_match() {
        // Light from the image's left: brightness falls from 1.3x to 0.4x across the face.
        let mut gray = eyes_plane(&[(70.0, 80.0), (130.0, 80.0)]);
        for y in 0..gray.height {
            for x in 0..gray.width {
                let gain = 1.3 - 0.9 * x as f64 / gray.width as f64;
                let v = f64::from(gray.at(x as i64, y as i64)) * gain;
                gray.set(x, y, v as f32);
            }
        }
        let (face, cfg) = (test_face(), FrontConfig::default());
        let (r, l) = (PixelPoint::new(70.0, 80.0), PixelPoint::new(130.0, 80.0));
        let area = (0.0, 0.0, 200.0, 200.0);
        let flat = shading_free(&gray, area, 0.0, 1.0, cfg.mirror_shading * face.w);
        let pair = mirror_similarity(&flat, &face, r, l, &cfg);
        assert!(pair > 0.9, "{pair}");
    }

    #[test]
    fn a_blob_with_whites_on_both_sides_is_ranked_above_an_eye_corner_of_equal_response() {
        // A dark face (skin 90) with one eye: white sclera (220) either side of a grey iris
        // (110) at x = 100; its outer corner at x = 120 has white on one side only.
        let (w, h) = (200usize, 200usize);
        let mut gray = Plane::filled(w, h, 90.0);
        for y in 90..110 {
            for x in 80..120 {
                let v = if (94..106).contains(&x) { 110.0 } else { 220.0 };
                gray.set(x, y, v);
            }
        }
        let face = test_face();
        let iris = Blob {
            at: PixelPoint::new(100.0, 100.0),
            response: 10.0,
        };
        let corner = Blob {
            at: PixelPoint::new(120.0, 100.0),
            response: 10.0,
        };
        // Both blobs equally round, so only the whites tell them apart.
        let cfg = FrontConfig {
            bar_penalty: 1.0,
            ..FrontConfig::default()
        };
        let resp = Window {
            plane: gray.clone(),
            off: (0.0, 0.0),
        };
        let ranked = rank(&[iris, corner], &face, &[], &cfg, (&gray, &resp), 90.0);
        assert!(ranked[0].response > 2.0 * ranked[1].response, "{ranked:?}");
        assert!((ranked[1].response - 10.0).abs() < 1e-9, "{ranked:?}");
        let plain = FrontConfig {
            sclera_bonus: 0.0,
            ..cfg
        };
        let same = rank(&[iris, corner], &face, &[], &plain, (&gray, &resp), 90.0);
        assert_eq!(same[0].response, same[1].response);
    }

    /// A dark disc (an iris) and a dark bar as thick (a glasses rim) on skin, and the
    /// blob response of the pupil search at the disc's scale.
    fn disc_and_bar() -> (Window, PixelPoint, PixelPoint, f64) {
        let mut gray = Plane::filled(200, 200, 150.0);
        for y in 0..200 {
            for x in 0..200 {
                let (dx, dy) = (x as f64 - 60.0, y as f64 - 100.0);
                if dx.hypot(dy) < 8.0 || ((130..146).contains(&x) && (40..160).contains(&y)) {
                    gray.set(x, y, 40.0);
                }
            }
        }
        let sigma = 5.0;
        let resp = gray.dark_blobs(sigma, 3.0, (0.0, 0.0, 200.0, 200.0));
        (
            resp,
            PixelPoint::new(60.5, 100.5),
            PixelPoint::new(138.5, 100.5),
            sigma,
        )
    }

    #[test]
    fn an_iris_is_round_and_a_glasses_rim_is_a_bar() {
        let (resp, disc, bar, sigma) = disc_and_bar();
        let round = elongation(&resp, disc, sigma / 2.0);
        let long = elongation(&resp, bar, sigma / 2.0);
        assert!((round - 4.0).abs() < 0.5, "{round}");
        assert!(long > 3.0 * FrontConfig::default().bar_elongation, "{long}");
    }

    #[test]
    fn a_bar_is_ranked_below_a_disc_of_equal_response_and_makes_no_brow_of_it() {
        let (resp, disc, bar, _) = disc_and_bar();
        let gray = Plane::filled(200, 200, 150.0);
        let face = test_face();
        let cfg = FrontConfig::default();
        let ranked = rank(
            &[
                Blob {
                    at: disc,
                    response: 10.0,
                },
                Blob {
                    at: bar,
                    response: 10.0,
                },
            ],
            &face,
            &[],
            &cfg,
            (&gray, &resp),
            150.0,
        );
        assert!((ranked[0].response - 10.0).abs() < 1e-9, "{ranked:?}");
        assert!(
            (ranked[1].response - 10.0 * cfg.bar_penalty).abs() < 1e-9,
            "{ranked:?}"
        );
        // A strong bar just below a blob (a rim's lower edge under an eye) does not make
        // that blob a brow. On a flat response every candidate counts as a bar, so the
        // upper one loses the bar's share only, not the brow's as well.
        let below = PixelPoint::new(disc.x, disc.y + 0.1 * face.w);
        let stacked = rank(
            &[
                Blob {
                    at: disc,
                    response: 10.0,
                },
                Blob {
                    at: below,
                    response: 10.0,
                },
            ],
            &face,
            &[],
            &cfg,
            (
                &gray,
                &Window {
                    plane: Plane::filled(200, 200, 0.0),
                    off: (0.0, 0.0),
                },
            ),
            150.0,
        );
        assert!(
            (stacked[0].response - 10.0 * cfg.bar_penalty).abs() < 1e-9,
            "{stacked:?}"
        );
    }
}
