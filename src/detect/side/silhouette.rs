//! The head's silhouette: the pixels not reached by a flood of backdrop-coloured pixels
//! from the top and side borders, the largest such component kept, and its left and right
//! outlines per row located to a fraction of a pixel where the blurred distance from the
//! backdrop crosses half-way between backdrop and head (so the outline does not move with
//! the threshold), with thin things stuck to it taken off (`despike`).

use super::backdrop::{border_threshold, BackdropBorder, BackgroundModel};
use super::config::ProfileConfig;
use super::despike::despiked;
use crate::detect::plane::Plane;
use crate::error::Result;
use image::RgbImage;
use std::collections::VecDeque;

/// The silhouette's two outlines, per row: the left-most and right-most edge (sub-pixel),
/// `None` on rows without foreground.
#[derive(Clone, Debug, PartialEq)]
pub struct Outline {
    /// Left edge per row.
    pub left: Vec<Option<f64>>,
    /// Right edge per row.
    pub right: Vec<Option<f64>>,
    /// Foreground pixel count.
    pub area: usize,
}

/// The silhouette: pixels not connected to the image's top and side borders through
/// background-coloured pixels, the background being a smooth colour model fitted to those
/// borders (a quadratic in position, refitted without outliers).
///
/// The backdrop is learnt from the part of the border `border` names (the threshold from
/// its spread there too); the flood starts from the whole top and side borders either way.
///
/// # Errors
/// [`Plane::blurred`]'s.
pub fn silhouette(
    img: &RgbImage,
    border: BackdropBorder,
    cfg: &ProfileConfig,
) -> Result<(Outline, Plane, f64)> {
    let (w, h) = (img.width() as usize, img.height() as usize);
    let bg = BackgroundModel::fit(img, border, cfg);
    let dist = Plane {
        width: w,
        height: h,
        data: bg.distances(img),
    };
    // Smoothing grows with the backdrop's grain: none to speak of on a studio wall, a
    // few pixels on a mottled one.
    let sigma = (cfg.texture_sigma + bg.noise / cfg.grain_per_sigma).min(cfg.max_texture_sigma);
    let dist = dist.blurred(sigma)?;
    // The edge's level is read this far either side of it: past the blur's spread.
    let reach = (cfg.edge_reach * sigma).ceil().max(1.0) as usize;
    // The threshold from the backdrop's own spread, not from the whole image's histogram:
    // a head is three populations (backdrop, skin, hair), and Otsu's method then splits
    // skin from hair and floods the face as background. A pixel farther from the backdrop
    // than the border's own pixels by a clear margin is not backdrop.
    let mut border: Vec<f64> = border
        .positions(w, h)
        .into_iter()
        .map(|(x, y)| f64::from(dist.data[y * w + x]))
        .collect();
    let thr = border_threshold(&mut border, cfg);
    let is_bg = flood_backdrop(&dist, thr);
    let outline = despiked(&outline_of(&is_bg, &dist, reach, cfg), h, cfg);
    Ok((outline, dist, thr))
}

/// Which pixels are backdrop: those reached from the top and side borders through pixels
/// nearer the backdrop than `thr`, then every head component but the largest.
fn flood_backdrop(dist: &Plane, thr: f64) -> Vec<bool> {
    let (w, h) = (dist.width, dist.height);
    let mut is_bg = vec![false; w * h];
    let mut queue = VecDeque::new();
    let seed = |x: usize, y: usize, is_bg: &mut Vec<bool>, q: &mut VecDeque<(usize, usize)>| {
        if !is_bg[y * w + x] && f64::from(dist.data[y * w + x]) < thr {
            is_bg[y * w + x] = true;
            q.push_back((x, y));
        }
    };
    for x in 0..w {
        seed(x, 0, &mut is_bg, &mut queue);
    }
    for y in 0..h {
        seed(0, y, &mut is_bg, &mut queue);
        seed(w - 1, y, &mut is_bg, &mut queue);
    }
    while let Some((x, y)) = queue.pop_front() {
        let n = [
            (x.wrapping_sub(1), y),
            (x + 1, y),
            (x, y.wrapping_sub(1)),
            (x, y + 1),
        ];
        for (nx, ny) in n {
            if nx < w && ny < h {
                seed(nx, ny, &mut is_bg, &mut queue);
            }
        }
    }
    keep_largest_foreground(&mut is_bg, w, h);
    is_bg
}

/// The left-most and right-most head run of at least [`ProfileConfig::min_run`] pixels per
/// row, each edge placed by [`edge_at`] on the row of `dist`, and the head's area.
fn outline_of(is_bg: &[bool], dist: &Plane, reach: usize, cfg: &ProfileConfig) -> Outline {
    let (w, h) = (dist.width, dist.height);
    let mut left = vec![None; h];
    let mut right = vec![None; h];
    let mut area = 0;
    for y in 0..h {
        let row = &is_bg[y * w..(y + 1) * w];
        area += row.iter().filter(|b| !**b).count();
        let run_ok = |start: usize, step: isize| -> bool {
            (0..cfg.min_run).all(|k| {
                let x = start as isize + step * k as isize;
                x >= 0 && (x as usize) < w && !row[x as usize]
            })
        };
        // Sub-pixel: the threshold crossing between the last background and first
        // foreground pixel centres.
        let drow = &dist.data[y * w..(y + 1) * w];
        let cross = |xb: usize, xf: usize| -> f64 { edge_at(drow, xb, xf, reach, cfg.edge_level) };
        if let Some(x) = (0..w).find(|&x| !row[x] && run_ok(x, 1)) {
            left[y] = Some(if x > 0 { cross(x - 1, x) } else { 0.0 });
        }
        if let Some(x) = (0..w).rev().find(|&x| !row[x] && run_ok(x, -1)) {
            right[y] = Some(if x + 1 < w { cross(x + 1, x) } else { w as f64 });
        }
    }
    Outline { left, right, area }
}

/// Where the outline crosses between the backdrop pixel `xb` and the neighbouring head pixel
/// `xf` of one row of the (blurred) background distance, to a fraction of a pixel: where the
/// distance passes `level` of the way from the backdrop's value to the head's, each read
/// `reach` pixels out on its side (the lowest backdrop and highest head value there). A
/// blurred step passes half its contrast where the step was, wherever the threshold that
/// found it lies, so the outline does not move with the threshold.
pub(super) fn edge_at(row: &[f32], xb: usize, xf: usize, reach: usize, level: f64) -> f64 {
    let n = row.len() as isize;
    let step: isize = if xf > xb { 1 } else { -1 };
    let at = |i: isize| f64::from(row[i.clamp(0, n - 1) as usize]);
    let r = reach as isize;
    // The boundary pair's backdrop pixel; the levels are read about it, then once more
    // about the first estimate, since a threshold low on the step puts the pair on its
    // foot, too near the backdrop for the head's level to be read `reach` from it.
    let mut b0 = xb as isize;
    let mut x = xb as f64 + 0.5 + 0.5 * step as f64;
    for _ in 0..EDGE_PASSES {
        let back = (0..=r)
            .map(|k| at(b0 - step * k))
            .fold(f64::INFINITY, f64::min);
        let head = (1..=r + 1)
            .map(|k| at(b0 + step * k))
            .fold(f64::NEG_INFINITY, f64::max);
        let cut = back + level * (head - back);
        // The bracketing pair nearest the boundary pair, inwards first (the usual case:
        // the threshold lies below the half-contrast point), then outwards.
        let pairs = (0..=r)
            .map(|k| b0 + step * k)
            .chain((1..=r).map(|k| b0 - step * k));
        let Some((a, t)) = pairs
            .map(|a| (a, at(a), at(a + step)))
            .find(|(_, va, vb)| *va < cut && *vb >= cut)
            .map(|(a, va, vb)| (a, ((cut - va) / (vb - va)).clamp(0.0, 1.0)))
        else {
            // No clean crossing (a flat or noisy edge): keep the last estimate.
            break;
        };
        x = a as f64 + 0.5 + t * step as f64;
        b0 = a;
    }
    x
}

/// Passes of [`edge_at`]: the second reads the levels about the first's estimate.
pub(super) const EDGE_PASSES: usize = 2;

/// Marks every foreground component but the largest as background: specks of a mottled
/// backdrop that pass the threshold are not the head, and the outline must be the head's.
pub(super) fn keep_largest_foreground(is_bg: &mut [bool], w: usize, h: usize) {
    let mut label = vec![0u32; w * h];
    let mut sizes = vec![0usize];
    let mut queue = VecDeque::new();
    for start in 0..w * h {
        if is_bg[start] || label[start] != 0 {
            continue;
        }
        let id = sizes.len() as u32;
        let mut size = 0;
        label[start] = id;
        queue.push_back(start);
        while let Some(i) = queue.pop_front() {
            size += 1;
            let (x, y) = (i % w, i / w);
            let n = [
                (x > 0).then(|| i - 1),
                (x + 1 < w).then(|| i + 1),
                (y > 0).then(|| i - w),
                (y + 1 < h).then(|| i + w),
            ];
            for j in n.into_iter().flatten() {
                if !is_bg[j] && label[j] == 0 {
                    label[j] = id;
                    queue.push_back(j);
                }
            }
        }
        sizes.push(size);
    }
    let Some(best) = (1..sizes.len()).max_by_key(|&k| sizes[k]) else {
        return;
    };
    for (b, l) in is_bg.iter_mut().zip(&label) {
        if *l != best as u32 {
            *b = true;
        }
    }
}

/// The background-distance image and the threshold above which a pixel is not backdrop.
pub(super) struct Foreground {
    pub(super) dist: Plane,
    pub(super) thr: f64,
}

impl Foreground {
    pub(super) fn is_fg(&self, x: i64, y: i64) -> bool {
        x >= 0
            && y >= 0
            && (x as usize) < self.dist.width
            && (y as usize) < self.dist.height
            && f64::from(self.dist.at(x, y)) >= self.thr
    }
}
