//! The backdrop behind a profile, learnt from the photo's border: a smooth colour model
//! of position (a quadratic, refitted without outliers) and, for a mottled backdrop, the
//! segment in colour space its colours span; the head-or-backdrop threshold from the
//! backdrop's own spread along the border. Learnt from the border, any backdrop colour
//! works; thresholded on its own spread, contrast and exposure do not matter.

use super::config::ProfileConfig;
use crate::geometry::Facing;
use crate::numeric::upper_median;
use image::RgbImage;

/// Terms of the background model: 1, x, y, x^2, y^2 (normalised coordinates): enough
/// for a studio backdrop's light fall-off or a painted gradient.
pub(super) const BG_TERMS: usize = 5;
/// Border samples farther than this many median residuals from the first fit are dropped
/// before the second (hair or a shoulder touching the border).
pub(super) const BG_OUTLIER: f64 = 3.0;
/// Quantile of the border residuals at each end of the backdrop's colour segment: 1%,
/// so a few border pixels of hair or shoulder do not widen it.
pub(super) const BG_SPAN_QUANTILE: f64 = 0.01;
/// The border colours' segment is used only when the smooth model's median border residual
/// exceeds the segment's by this factor: twice, a backdrop whose colours vary with position
/// far less than they vary from pixel to pixel (a mottle), not a gradient both explain.
pub(super) const MOTTLE_RATIO: f64 = 2.0;
/// Quantile of the (smoothed) border distances taken as the backdrop's spread: 90%, so
/// the few backdrop pixels of a mottle's or a gradient's far end do not set it.
pub(super) const BORDER_QUANTILE: f64 = 0.9;
/// Border distances beyond this many medians (or floors, see [`backdrop_spread`]) are not
/// backdrop and are left out before the quantile is taken: hair and a neck touching the
/// border lie tens of levels off, the backdrop's own grain within a few medians.
pub(super) const BORDER_INLIER_FACTOR: f64 = 6.0;

/// The backdrop's spread from the border's distances to the backdrop model (sorted in
/// place): the [`BORDER_QUANTILE`] of those within [`BORDER_INLIER_FACTOR`] times the
/// median, or times `floor` when that is larger (a plain backdrop's median is about zero,
/// and a spread below `floor` leaves the threshold at its floor anyway). A head covering
/// over half the border makes the median itself head; that is not helped.
pub(super) fn backdrop_spread(border: &mut [f64], floor: f64) -> f64 {
    border.sort_by(f64::total_cmp);
    let Some(&median) = border.get(border.len() / 2) else {
        return 0.0;
    };
    let cap = BORDER_INLIER_FACTOR * median.max(floor);
    let inliers = &border[..border.partition_point(|d| *d <= cap)];
    inliers
        .get(((inliers.len().saturating_sub(1)) as f64 * BORDER_QUANTILE).round() as usize)
        .copied()
        .unwrap_or(median)
}

/// Which part of the photo's border the backdrop is learnt from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BackdropBorder {
    /// The top row and both side columns (a head reaching the border is left out of the
    /// fit as outliers, as long as it covers well under half of it).
    Whole,
    /// The side column the face looks towards and the half of the top row on that side:
    /// for a large or tightly framed head whose hair covers much of the top and the other
    /// side, dragging the whole border's fit onto the hair. Ahead of a profile there is
    /// backdrop in nearly every portrait; the top row's half keeps the fit's change across
    /// the photo. Hair reaching far into that half of the top row can still pull it off.
    Ahead(Facing),
}

impl BackdropBorder {
    /// The border pixels `(x, y)` of a `w x h` image this part holds, in a fixed order.
    pub(super) fn positions(self, w: usize, h: usize) -> Vec<(usize, usize)> {
        match self {
            BackdropBorder::Whole => (0..w)
                .map(|x| (x, 0))
                .chain((0..h).flat_map(|y| [(0, y), (w - 1, y)]))
                .collect(),
            BackdropBorder::Ahead(facing) => {
                let (top, column) = match facing {
                    Facing::Left => (0..w / 2, 0),
                    Facing::Right => (w / 2..w, w - 1),
                };
                top.map(|x| (x, 0))
                    .chain((0..h).map(|y| (column, y)))
                    .collect()
            }
        }
    }
}

/// One border sample: the model's terms at the pixel and its colour.
type Sample = ([f64; BG_TERMS], [f64; 3]);

/// The smooth model's coefficients per channel, least squares over `set`; the mean colour
/// when the normal equations are singular.
fn least_squares(set: &[&Sample]) -> [[f64; BG_TERMS]; 3] {
    let mut coef = [[0.0; BG_TERMS]; 3];
    let mut ata = nalgebra::SMatrix::<f64, BG_TERMS, BG_TERMS>::zeros();
    let mut atb = [nalgebra::SVector::<f64, BG_TERMS>::zeros(); 3];
    for (t, c) in set {
        let a = nalgebra::SVector::<f64, BG_TERMS>::from_row_slice(t);
        ata += a * a.transpose();
        for k in 0..3 {
            atb[k] += a * c[k];
        }
    }
    // A tiny ridge keeps the unobserved mixed directions (x^2 from the sides only)
    // determined.
    ata += nalgebra::SMatrix::<f64, BG_TERMS, BG_TERMS>::identity() * 1e-6;
    if let Some(inv) = ata.try_inverse() {
        for k in 0..3 {
            let sol = inv * atb[k];
            coef[k].copy_from_slice(sol.as_slice());
        }
    } else {
        let n = set.len().max(1) as f64;
        for (k, c) in coef.iter_mut().enumerate() {
            c[0] = set.iter().map(|s| s.1[k]).sum::<f64>() / n;
        }
    }
    coef
}

/// The backdrop's colour as a smooth function of position, fitted by least squares to the
/// image's top and side borders (the bottom is left out: a portrait's shoulders reach it).
pub(super) struct BackgroundModel {
    pub(super) coef: [[f64; BG_TERMS]; 3],
    /// The border colours' mean, principal colour direction (unit) and the range they
    /// span along it: a mottled or two-tone backdrop varies between two colours wherever
    /// they fall, which a smooth function of position cannot follow, but its colours lie
    /// on a segment in colour space. A pixel is as far from the backdrop as the nearer of
    /// the two models puts it.
    pub(super) centre: [f64; 3],
    pub(super) axis: [f64; 3],
    pub(super) span: (f64, f64),
    /// Median colour distance of the border samples from the model: the backdrop's grain.
    pub(super) noise: f64,
}

impl BackgroundModel {
    fn terms(u: f64, v: f64) -> [f64; BG_TERMS] {
        [1.0, u, v, u * u, v * v]
    }

    /// The model fitted to the border part `border` of `img`: the smooth model by least
    /// squares, refitted without the samples farther than [`BG_OUTLIER`] median residuals
    /// from the first fit, then the colour segment where the backdrop is mottled.
    pub(super) fn fit(img: &RgbImage, border: BackdropBorder, cfg: &ProfileConfig) -> Self {
        let samples = Self::border_samples(img, border);
        let all: Vec<_> = samples.iter().collect();
        let first = Self::smooth_only(least_squares(&all));
        let resid: Vec<f64> = samples.iter().map(|(t, c)| first.residual(t, c)).collect();
        let mut sorted = resid.clone();
        let med = upper_median(&mut sorted).max(1.0);
        let kept: Vec<_> = samples
            .iter()
            .zip(&resid)
            .filter(|(_, r)| **r <= BG_OUTLIER * med)
            .map(|(s, _)| s)
            .collect();
        if kept.len() < BG_TERMS * 4 {
            return BackgroundModel {
                noise: med,
                ..first
            };
        }
        let mut second = Self::smooth_only(least_squares(&kept));
        second.fit_segment(&kept, cfg);
        let mut r: Vec<f64> = kept.iter().map(|(t, c)| second.residual(t, c)).collect();
        BackgroundModel {
            noise: upper_median(&mut r),
            ..second
        }
    }

    /// The border pixels of `border` as (model terms at the pixel's centre, colour).
    fn border_samples(img: &RgbImage, border: BackdropBorder) -> Vec<Sample> {
        let (w, h) = (img.width() as usize, img.height() as usize);
        border
            .positions(w, h)
            .into_iter()
            .map(|(x, y)| {
                let p = img.get_pixel(x as u32, y as u32).0;
                let (u, v) = ((x as f64 + 0.5) / w as f64, (y as f64 + 0.5) / h as f64);
                (
                    Self::terms(u, v),
                    [f64::from(p[0]), f64::from(p[1]), f64::from(p[2])],
                )
            })
            .collect()
    }

    /// The smooth model `coef` alone: no colour segment, no grain yet.
    fn smooth_only(coef: [[f64; BG_TERMS]; 3]) -> Self {
        BackgroundModel {
            coef,
            centre: [0.0; 3],
            axis: [0.0; 3],
            span: (f64::INFINITY, f64::INFINITY),
            noise: 0.0,
        }
    }

    /// Sets the border colours' segment from the `kept` samples: their principal colour
    /// direction and robust range along it, widened by [`ProfileConfig::span_margin`]; and
    /// unsets it again unless the backdrop is mottled ([`MOTTLE_RATIO`]).
    fn fit_segment(&mut self, kept: &[&Sample], cfg: &ProfileConfig) {
        // The principal direction of the residuals and their range along it (robust
        // percentiles, so a strand of hair on the border does not stretch it).
        let n = kept.len() as f64;
        let centre = [0, 1, 2].map(|k| kept.iter().map(|(_, c)| c[k]).sum::<f64>() / n);
        let resid: Vec<[f64; 3]> = kept
            .iter()
            .map(|(_, c)| [c[0] - centre[0], c[1] - centre[1], c[2] - centre[2]])
            .collect();
        let mut cov = nalgebra::Matrix3::<f64>::zeros();
        for r in &resid {
            let v = nalgebra::Vector3::from_row_slice(r);
            cov += v * v.transpose();
        }
        let eig = nalgebra::SymmetricEigen::new(cov / resid.len() as f64);
        let k = eig.eigenvalues.imax();
        let axis = [
            eig.eigenvectors[(0, k)],
            eig.eigenvectors[(1, k)],
            eig.eigenvectors[(2, k)],
        ];
        let mut along: Vec<f64> = resid
            .iter()
            .map(|r| r[0] * axis[0] + r[1] * axis[1] + r[2] * axis[2])
            .collect();
        along.sort_by(f64::total_cmp);
        let pick = |q: f64| along[((along.len() - 1) as f64 * q).round() as usize];
        self.centre = centre;
        self.axis = axis;
        let (lo, hi) = (pick(BG_SPAN_QUANTILE), pick(1.0 - BG_SPAN_QUANTILE));
        let margin = cfg.span_margin * (hi - lo);
        self.span = (lo - margin, hi + margin);
        // The segment only where the backdrop is mottled, i.e. where it explains the border
        // clearly better than position does. On a smooth gradient both explain it, and the
        // segment between its two end colours then takes in any skin tone lying between
        // them (a pink-to-brown backdrop behind a pink face), so that the face's front is
        // flooded as backdrop and the profile loses its nose.
        let mut by_position: Vec<f64> = kept
            .iter()
            .map(|(t, c)| {
                let m = self.eval(t);
                (0..3).map(|k| (c[k] - m[k]).powi(2)).sum::<f64>().sqrt()
            })
            .collect();
        let mut by_segment: Vec<f64> = kept.iter().map(|(_, c)| self.segment_distance(c)).collect();
        if upper_median(&mut by_position) <= MOTTLE_RATIO * upper_median(&mut by_segment) {
            self.span = (f64::INFINITY, f64::INFINITY);
        }
    }

    fn eval(&self, t: &[f64; BG_TERMS]) -> [f64; 3] {
        self.coef.map(|c| c.iter().zip(t).map(|(a, b)| a * b).sum())
    }

    fn residual(&self, t: &[f64; BG_TERMS], c: &[f64; 3]) -> f64 {
        let m = self.eval(t);
        self.distance(&m, c)
    }

    /// Colour distance of `c` from the backdrop: from the smooth model's colour `m` there,
    /// or from the border colours' segment, whichever is nearer.
    fn distance(&self, m: &[f64; 3], c: &[f64; 3]) -> f64 {
        let smooth = (0..3).map(|k| (c[k] - m[k]).powi(2)).sum::<f64>().sqrt();
        if !self.span.0.is_finite() {
            return smooth;
        }
        smooth.min(self.segment_distance(c))
    }

    /// Colour distance of `c` from the border colours' segment (infinite when unset).
    fn segment_distance(&self, c: &[f64; 3]) -> f64 {
        if !self.span.0.is_finite() {
            return f64::INFINITY;
        }
        let r = [0, 1, 2].map(|k| c[k] - self.centre[k]);
        let along = (r[0] * self.axis[0] + r[1] * self.axis[1] + r[2] * self.axis[2])
            .clamp(self.span.0, self.span.1);
        (0..3)
            .map(|k| (r[k] - along * self.axis[k]).powi(2))
            .sum::<f64>()
            .sqrt()
    }

    fn at(&self, x: f64, y: f64, w: usize, h: usize) -> [f64; 3] {
        self.eval(&Self::terms(x / w as f64, y / h as f64))
    }

    /// Colour distance of pixel `(x, y)` of `img` from the backdrop at its centre.
    pub(super) fn pixel_distance(&self, img: &RgbImage, x: usize, y: usize) -> f64 {
        let (w, h) = (img.width() as usize, img.height() as usize);
        let p = img.get_pixel(x as u32, y as u32).0;
        let m = self.at(x as f64 + 0.5, y as f64 + 0.5, w, h);
        self.distance(&m, &[f64::from(p[0]), f64::from(p[1]), f64::from(p[2])])
    }

    /// Every pixel's [`BackgroundModel::pixel_distance`], row by row, bit for bit, made
    /// without evaluating the whole model at every pixel: its colour is a sum of terms of
    /// the column alone (1 and u, u^2) and of the row alone (v, v^2), added in
    /// [`BackgroundModel::eval`]'s order, so each term is made once per column or row and
    /// a pixel costs three additions a channel.
    pub(super) fn distances(&self, img: &RgbImage) -> Vec<f32> {
        let (w, h) = (img.width() as usize, img.height() as usize);
        let centre = |i: usize, n: usize| (i as f64 + 0.5) / n as f64;
        // Per channel: the running sum through the column's first two terms, and its
        // square term; per row, its two terms (`terms` order: 1, u, v, u^2, v^2).
        let columns: Vec<[[f64; 2]; 3]> = (0..w)
            .map(|x| {
                let t = Self::terms(centre(x, w), 0.0);
                self.coef
                    .map(|c| [[c[0] * t[0], c[1] * t[1]].iter().sum(), c[3] * t[3]])
            })
            .collect();
        let mut out = Vec::with_capacity(w * h);
        let rgb = img.as_raw();
        for y in 0..h {
            let t = Self::terms(0.0, centre(y, h));
            let row = self.coef.map(|c| [c[2] * t[2], c[4] * t[4]]);
            for (x, col) in columns.iter().enumerate() {
                let m = [0, 1, 2].map(|k| ((col[k][0] + row[k][0]) + col[k][1]) + row[k][1]);
                let p = &rgb[(y * w + x) * 3..][..3];
                let c = [f64::from(p[0]), f64::from(p[1]), f64::from(p[2])];
                out.push(self.distance(&m, &c) as f32);
            }
        }
        out
    }
}

/// The head-or-backdrop threshold from the distances of the border pixels the backdrop
/// was learnt from (sorted in place): [`ProfileConfig::border_margin`] backdrop spreads,
/// and never below [`ProfileConfig::min_contrast`].
pub(super) fn border_threshold(border: &mut [f64], cfg: &ProfileConfig) -> f64 {
    let spread = backdrop_spread(border, cfg.min_contrast / cfg.border_margin);
    (cfg.border_margin * spread).max(cfg.min_contrast)
}

/// The share of the whole border (top row and both side columns) that the backdrop learnt
/// from `Ahead(facing)` alone does not explain: farther from it than that part's own
/// threshold (as [`silhouette`](super::silhouette()) sets it, on unsmoothed pixels). A head
/// running off the top or the back shows as a large share; one clear of it, next to none.
pub(super) fn head_on_border(img: &RgbImage, facing: Facing, cfg: &ProfileConfig) -> f64 {
    let (w, h) = (img.width() as usize, img.height() as usize);
    let part = BackdropBorder::Ahead(facing);
    let bg = BackgroundModel::fit(img, part, cfg);
    let distance = |(x, y): (usize, usize)| bg.pixel_distance(img, x, y);
    let mut own: Vec<f64> = part.positions(w, h).into_iter().map(distance).collect();
    let thr = border_threshold(&mut own, cfg);
    let whole = BackdropBorder::Whole.positions(w, h);
    let far = whole.iter().filter(|&&p| distance(p) >= thr).count();
    far as f64 / whole.len().max(1) as f64
}
