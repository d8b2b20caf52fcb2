//! The pupils: the two strongest dark blobs of the face box's upper half, re-weighted
//! (brows above eyes, bars, whites beside an iris, the eye cascade's boxes) and chosen as a
//! level, centred, mirror-alike pair.

use super::super::FrontConfig;
use super::glasses::{elongation, frame_junction};
use super::mirror::{mirror_similarity, shading_free};
use super::{Blob, FaceBox};
use crate::detect::plane::{Plane, Window};
use crate::detect::scan::confidence;
use crate::error::Result;
use crate::geometry::{PixelPoint, Side};

/// Local maxima of `resp` inside the box fractions, strongest first.
pub(super) fn blobs(
    resp: &Window,
    face: &FaceBox,
    fx: (f64, f64),
    fy: (f64, f64),
    keep: usize,
) -> Vec<Blob> {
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
pub(super) const SCLERA_PATCH: f64 = 0.01;
/// Distances sampled on each side, from the first to the last of `sclera_reach`.
pub(super) const SCLERA_STEPS: usize = 5;

/// How bright the whites of an eye centred on `at` would be: on each side of it along the
/// row, the brightest patch between `cfg.sclera_reach` box widths away; then the dimmer of
/// the two sides. An iris looking straight ahead has sclera on both sides; an eye corner,
/// a brow or a nostril has skin on at least one.
pub(super) fn sclera_brightness(
    gray: &Plane,
    face: &FaceBox,
    at: PixelPoint,
    cfg: &FrontConfig,
) -> f64 {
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

/// Re-weights candidates: one with another strong candidate just below it is probably a
/// brow above its eye (brows are as dark as eyes, and always above them); one inside a box
/// of the eye cascade is probably an eye; one with whites brighter than the face's skin on
/// both sides of it is probably an iris (a light iris in a dark face is no darker than the
/// skin, and the eye's corners or lashes then made stronger blobs).
pub(super) fn rank(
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
pub(super) fn eye_centres(
    eye_boxes: &[FaceBox],
    face: &FaceBox,
    side: Side,
) -> Vec<(PixelPoint, f64)> {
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
pub(super) fn eye_box_cost(p: PixelPoint, centres: &[(PixelPoint, f64)], cfg: &FrontConfig) -> f64 {
    centres
        .iter()
        .map(|(c, w)| p.distance(*c) / w.max(f64::MIN_POSITIVE) - cfg.eye_box_free)
        .reduce(f64::min)
        .map_or(0.0, |d| d.clamp(0.0, cfg.eye_box_cap) * cfg.eye_box_cost)
}

/// The pupils, subject's right (image left) first, with confidences; `None` when the face
/// box holds no pair of dark blobs.
///
/// # Errors
/// [`Plane::blurred`]'s.
pub fn pupils(
    gray: &Plane,
    face: &FaceBox,
    cfg: &FrontConfig,
    fixed: [Option<PixelPoint>; 2],
    eye_boxes: &[FaceBox],
    skin_luma: f64,
) -> Result<Option<[(PixelPoint, f64); 2]>> {
    let sigma = cfg.iris_sigma * face.w;
    let (ax, ay) = face.at(cfg.eye_cols.0, cfg.eye_rows.0);
    let (bx, by) = face.at(cfg.eye_cols.1, cfg.eye_rows.1);
    let resp = gray.dark_blobs(sigma, cfg.surround_ratio, (ax, ay, bx, by))?;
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
    let pattern = (cfg.mirror_cost > 0.0)
        .then(|| {
            shading_free(
                gray,
                (ax - reach, ay - reach, bx + reach, by + reach),
                corners - reach,
                sigma / 2.0,
                cfg.mirror_shading * face.w,
            )
        })
        .transpose()?;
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
    let Some((_, r, l)) = best else {
        return Ok(None);
    };
    let c = |b: &Blob| confidence(b.response, cfg.blob_half, 0.0, 0.0);
    Ok(Some([(r.at, c(&r)), (l.at, c(&l))]))
}
