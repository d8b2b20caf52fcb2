//! The side photo: the head's silhouette against the background, which way it faces, and
//! the profile curve's ordered bumps and hollows from brow to chin, which are the nine
//! midline points (glabella bump, nasion hollow, nose tip, subnasale hollow, upper lip,
//! stomion, lower lip, the chin's bump, and the menton where the outline turns under the
//! chin). Then the near side's lateral points from the generic face's proportions fitted
//! through those nine (the pupil too: in profile the iris is a sliver, see [`SidePupil`]); the
//! endocanthion, the zygion and the far side's points are recorded hidden.
//!
//! Why a silhouette: profile photos are taken against a plain backdrop far more often than
//! not, and the outline is the one thing a profile shows unambiguously; the background is
//! learnt from the image border (so any backdrop colour works), the threshold from the
//! backdrop's own spread along the border (so contrast and exposure do not matter; Otsu's
//! method split skin from hair instead), and the edge is located to a fraction of a pixel
//! by interpolating where the distance crosses it. A reading that keeps a face's
//! proportions poorly is tried again at a lower threshold, then with the backdrop learnt
//! only from the border ahead of the face ([`BackdropBorder::Ahead`]), for heads whose hair
//! covers much of the border.

use super::plane::Plane;
use super::prior::{Rotation, ShapePrior};
use super::{Finding, ViewDetection};
use crate::error::{Error, Result};
use crate::geometry::{Facing, PixelPoint, Side, View};
use crate::landmarks::scheme::{LandmarkId, Lateral, Midline};
use crate::model::FaceModel;
use image::RgbImage;
use std::collections::{BTreeMap, VecDeque};
use std::path::Path;

/// Tunables of the side detector. Lengths are fractions of the working image's height
/// unless stated.
#[derive(Clone, Debug, PartialEq)]
pub struct ProfileConfig {
    /// Smallest colour distance (0..441 in RGB) that can separate head from background; the
    /// threshold is otherwise [`Self::border_margin`] backdrop spreads. Six: a few grey
    /// levels per channel, an 8-bit photo's quantisation and compression noise, so a
    /// backdrop with no measurable grain (rendered, or heavily denoised) does not take its
    /// last bits for a head. At twelve, a skin tone lying 6-10 levels off a clean mottled
    /// backdrop's colours (that backdrop's own spread is below one) was flooded as backdrop
    /// and the profile taken from the back of the head (seeds 3, 5 and 42, clean).
    pub min_contrast: f64,
    /// Smallest fraction of the image the silhouette must cover to be a head.
    pub min_area: f64,
    /// Least smoothing of the background-distance image, pixels (anti-aliasing only).
    pub texture_sigma: f64,
    /// Backdrop grain (median colour distance from the smooth model, 0..441) per extra
    /// pixel of smoothing: averages a mottled backdrop out before thresholding.
    pub grain_per_sigma: f64,
    /// Most smoothing, pixels: beyond it the lips' relief is blurred away.
    pub max_texture_sigma: f64,
    /// Shortest foreground run (pixels) that counts as the outline, so specks and hairs
    /// off the head do not.
    pub min_run: usize,
    /// Smoothing of the profile curve: ~0.4% of the height, a pixel or two, enough to
    /// remove the staircase of a pixel edge but not the lips.
    pub smooth: f64,
    /// Window above a candidate nose tip over which the curve must fall back (the nose
    /// dorsum to the nasion, ~40 mm of a head filling half the frame).
    pub nose_up: f64,
    /// Window below it (the columella to the subnasale, ~15 mm).
    pub nose_down: f64,
    /// Hysteresis of the bump and hollow walk: ~0.2% of the height, about a millimetre
    /// when the head fills half the frame, below any lip's relief.
    pub hysteresis: f64,
    /// The farthest the glabella is sought above the nasion, in nasion-to-nose-tip heights.
    pub glabella_reach: f64,
    /// The glabella's rise above the nasion, as a fraction of the nasion's depth below the
    /// nose tip, below which the hollow is taken for a dorsal hump (the brow rises ~5-8 mm
    /// over a nasion ~20 mm behind the tip; a hump's rise is ~1-2 mm).
    pub brow_rise: f64,
    /// Hollows tried going up from the nose tip.
    pub nasion_tries: usize,
    /// The farthest the chin features are sought below the nose tip, in nasion-to-nose-tip
    /// heights (the lower face is about 1.3 of them; 2 leaves room).
    pub chin_reach: f64,
    /// Menton, when the chin's lower contour shows no corner (see `menton_corner`): where
    /// the outline's slope under the chin reaches this many pixels across
    /// per pixel down (2, 63 degrees from vertical: past the chin front's rounding, on its
    /// underside).
    pub menton_slope: f64,
    /// Rows below the nose tip, in nasion-to-nose-tip heights, where the chin's front is
    /// sought for the face axis (the pogonion lies ~1.2 below).
    pub chin_window: (f64, f64),
    /// Bump or hollow depth, in hysteresis units, giving confidence 0.5.
    pub depth_half: f64,
    /// Half-width of the window in which a lower-profile extremum must be the most (or
    /// least) anterior, in nasion-to-nose-tip heights: the lips are ~0.15 of it apart, so
    /// 0.06 keeps each lip's bump and the stomion's hollow separate.
    pub extremum_window: f64,
    /// Shallowest extremum (hysteresis units) offered to the lower chain: below half a
    /// hysteresis step it is the outline's pixel staircase.
    pub chain_min_depth: f64,
    /// Spread of a lower point's row about its prior, as a fraction of its prior distance
    /// below the nose tip, plus [`Self::chain_floor`] nasion-to-tip heights: faces'
    /// lower-face to nose proportions vary by ~15%, and the columella's length by a few
    /// millimetres whatever the face's size.
    pub chain_spread: f64,
    /// See [`Self::chain_spread`].
    pub chain_floor: f64,
    /// Range of lower-face scales tried (the lower face's length relative to what the
    /// generic face predicts from the nose): noses differ in length far more than lower
    /// faces, so the nose alone mis-predicts the lips by a third on some faces.
    pub lower_scale: (f64, f64),
    /// Ratio between successive scales tried (5%, well inside [`Self::chain_spread`]).
    pub lower_scale_step: f64,
    /// Spread of the log lower-face scale (log-normal prior): faces' lower-face to nose
    /// proportions vary by a third (a long nose over a short lower face and the reverse).
    pub lower_scale_sigma: f64,
    /// Rows over which the chin's underside is recognised, in nasion-to-nose-tip heights
    /// (see [`Self::underside_drop`]).
    pub underside_window: f64,
    /// How far the outline must recede within [`Self::underside_window`] rows, in
    /// nasion-to-nose-tip heights, to be the chin's underside turning back to the throat:
    /// the chin stands ~30-40 mm ahead of the throat, while no lip stands more than ~10-15
    /// mm ahead of the hollow below it; 0.4 (~20 mm of a ~50 mm nose) lies between.
    pub underside_drop: f64,
    /// Spread of the log lower-face scale about the one the chin's front implies (the
    /// pogonion at the chin's front, within a few millimetres of ~70 below the nose tip).
    pub chin_scale_sigma: f64,
    /// Confidence of a point placed by the prior alone.
    pub prior_confidence: f64,
    /// RMS misfit (model mm) of the midline points against the generic profile at which the
    /// view's confidences are multiplied by exp(-1/2): faces differ from the generic one by
    /// a few millimetres, a wrong chain by centimetres.
    pub shape_tolerance_mm: f64,
    /// Pupil search radius around its prior, in nasion-to-nose-tip heights.
    pub eye_reach: f64,
    /// Pupil blob scale, in nasion-to-nose-tip heights (an iris radius ~6 mm of ~50 mm).
    pub iris_sigma: f64,
    /// Blob response (grey levels) giving confidence 0.5.
    pub blob_half: f64,
    /// How the pupil is placed.
    pub pupil: SidePupil,
    /// Where the outline is placed across the edge's blurred step, from the backdrop's
    /// distance (0) to the head's (1): a half, where a blurred step edge was.
    pub edge_level: f64,
    /// How far either side of the edge its two levels are read, in blur sigmas: two, past
    /// nearly all of a Gaussian blur's spread.
    pub edge_reach: f64,
    /// Rows per column the chin's lower contour falls at most, once past the chin's front,
    /// to be running under the jaw (one: within 45 degrees of level); see
    /// [`Self::neck_slope`].
    pub underside_slope: f64,
    /// Rows per column past which the lower contour, once under the jaw, has turned down
    /// the front of the neck (two, steeper than 63 degrees from level, as
    /// [`Self::menton_slope`]): the menton's chord ends there. Followed down the neck, the
    /// chord ran so steeply that the corner below it was the pogonion's own rounding, the
    /// side menton ~0.09 of the face off (median, seed 1 clean).
    pub neck_slope: f64,
    /// Best reading's score (fit to the generic profile times mean confidence) below which
    /// the photo is segmented again at [`Self::retry_contrast`]: right readings scored 0.32
    /// and up (seeds 7 hard and 42 clean), those of a profile that lost the face's front to
    /// the backdrop 0 to 0.27. 0.35 lies a little above the lowest right reading, since a
    /// needless retry only costs time: the better-scoring reading of the two is kept.
    pub retry_below: f64,
    /// The threshold floor of the retry (see [`Self::min_contrast`]): three, a level or two
    /// per channel, just above 8-bit quantisation.
    pub retry_contrast: f64,
    /// Share of the border that the backdrop learnt ahead of a facing does not explain
    /// above which the photo is also read with that backdrop ([`BackdropBorder::Ahead`]),
    /// however well the whole border's reading scored: a tenth. On 200 clean profiles of
    /// seed 1 the share was 0.008 or less in 95% of them (two at 0.018 and 0.028, eight
    /// from 0.22 to 0.47); cropped through the hair and behind the ear, 0.29 to 0.52,
    /// median 0.50.
    pub head_on_border: f64,
    /// The threshold in backdrop spreads (the 90% quantile of the border's smoothed
    /// distances, head pixels touching the border left out: [`backdrop_spread`]): three, well clear of the backdrop's own variation and still far below a
    /// face's contrast on any backdrop that shows it.
    pub border_margin: f64,
    /// The threshold in backdrop spreads of the retry (see [`Self::retry_below`]): two, for
    /// a noisy backdrop (its spread, not the floor, sets the threshold) whose colours a skin
    /// tone comes within three spreads of.
    pub retry_margin: f64,
    /// How far the backdrop's colour segment is extended past each end of the border
    /// colours' range, as a fraction of that range. The border holds a few thousand of the
    /// backdrop's pixels, the area inside it hundreds of times more, so a mottle's darkest
    /// and lightest patches inside reach past the border's 1%-99% range (by 10-15% of it on
    /// the mottled synthetic backdrops); a colour just past an end, along the backdrop's own
    /// colour axis, is such a patch, and one touching the profile became a bump on it. A
    /// head differs from the backdrop across that axis or far beyond its ends.
    pub span_margin: f64,
}

impl Default for ProfileConfig {
    fn default() -> Self {
        Self {
            min_contrast: 6.0,
            min_area: 0.02,
            min_run: 3,
            texture_sigma: 0.7,
            grain_per_sigma: 4.0,
            max_texture_sigma: 4.0,
            smooth: 0.004,
            nose_up: 0.08,
            nose_down: 0.03,
            hysteresis: 0.002,
            glabella_reach: 0.6,
            brow_rise: 0.15,
            nasion_tries: 3,
            chin_reach: 2.0,
            menton_slope: 2.0,
            chin_window: (0.7, 2.0),
            depth_half: 2.0,
            extremum_window: 0.06,
            chain_min_depth: 0.5,
            chain_spread: 0.15,
            chain_floor: 0.06,
            lower_scale: (0.5, 2.0),
            lower_scale_step: 1.05,
            lower_scale_sigma: 0.35,
            underside_window: 0.4,
            underside_drop: 0.4,
            chin_scale_sigma: 0.15,
            prior_confidence: 0.2,
            shape_tolerance_mm: 6.0,
            eye_reach: 0.25,
            iris_sigma: 0.03,
            blob_half: 8.0,
            pupil: SidePupil::Prior,
            span_margin: 0.1,
            retry_below: 0.35,
            retry_contrast: 3.0,
            head_on_border: 0.1,
            border_margin: 3.0,
            retry_margin: 2.0,
            underside_slope: 1.0,
            neck_slope: 2.0,
            edge_level: 0.5,
            edge_reach: 2.0,
        }
    }
}

/// How the side view's pupil is placed.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SidePupil {
    /// Where the generic face fitted through the midline points puts it. In profile the
    /// iris is a sliver behind the cornea, and the darkest blob near the prior is most
    /// often the upper lid's lash line ~5 mm above: on seed 1 (100 clean subjects) the
    /// blob put the pupil 0.054 of the face off (median), the prior 0.014.
    Prior,
    /// The darkest blob near the prior (difference of Gaussians).
    DarkBlob,
}

/// Surround-to-centre ratio of the pupil's difference of Gaussians (the classical 3:1).
const SURROUND_RATIO: f64 = 3.0;
/// Nose-tip candidates read through per facing: the true tip is nearly always among the
/// three most prominent bumps (the others being the brow, the lips, the chin or hair).
const NOSE_CANDIDATES: usize = 3;
/// A reading of the other facing scoring above this fraction of the best one is reported
/// as a doubtful facing.
const FACING_DOUBT: f64 = 0.7;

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

fn median(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    v.get(v.len() / 2).copied().unwrap_or(0.0)
}

/// Terms of the background model: 1, x, y, x^2, y^2 (normalised coordinates): enough
/// for a studio backdrop's light fall-off or a painted gradient.
const BG_TERMS: usize = 5;
/// Border samples farther than this many median residuals from the first fit are dropped
/// before the second (hair or a shoulder touching the border).
const BG_OUTLIER: f64 = 3.0;
/// Quantile of the border residuals at each end of the backdrop's colour segment: 1%,
/// so a few border pixels of hair or shoulder do not widen it.
const BG_SPAN_QUANTILE: f64 = 0.01;
/// The border colours' segment is used only when the smooth model's median border residual
/// exceeds the segment's by this factor: twice, a backdrop whose colours vary with position
/// far less than they vary from pixel to pixel (a mottle), not a gradient both explain.
const MOTTLE_RATIO: f64 = 2.0;
/// Quantile of the (smoothed) border distances taken as the backdrop's spread: 90%, so
/// the few backdrop pixels of a mottle's or a gradient's far end do not set it.
const BORDER_QUANTILE: f64 = 0.9;
/// Border distances beyond this many medians (or floors, see [`backdrop_spread`]) are not
/// backdrop and are left out before the quantile is taken: hair and a neck touching the
/// border lie tens of levels off, the backdrop's own grain close to the median (on the
/// 400 sides of synth seed 20261226, clean and hard, the 95% quantile of a border without
/// head was at most 3.3 medians, the median floored as below). Without it a head filling a
/// seventh of the border raised the spread tenfold and the face was flooded as backdrop
/// (synth hard 20261227 s0025: median 2.7, 85% quantile 4.5, 90% quantile 28.8).
const BORDER_INLIER_FACTOR: f64 = 6.0;

/// The backdrop's spread from the border's distances to the backdrop model (sorted in
/// place): the [`BORDER_QUANTILE`] of those within [`BORDER_INLIER_FACTOR`] times the
/// median, or times `floor` when that is larger (a plain backdrop's median is about zero,
/// and a spread below `floor` leaves the threshold at its floor anyway). A head covering
/// over half the border makes the median itself head; that is not helped.
fn backdrop_spread(border: &mut [f64], floor: f64) -> f64 {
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
    /// for a large or tightly framed head whose hair and back cover much of the top and
    /// the other side (over two fifths of the border of hard 20261231 s0070), which drags
    /// the whole border's fit onto the hair so that the face is taken for backdrop. Ahead
    /// of a profile there is backdrop in nearly every portrait. The top row's half keeps
    /// the fit's change across the photo: from the column alone the backdrop is constant
    /// across, and on the tuning sets six right readings were then replaced by wrong ones.
    /// Hair reaching far into that half of the top row can still pull the fit off (on a
    /// drawn head whose hair ran off the top from a quarter of the width it did; on
    /// s0070's, from a fifth, it did not).
    Ahead(Facing),
}

impl BackdropBorder {
    /// The border pixels `(x, y)` of a `w x h` image this part holds, in a fixed order.
    fn positions(self, w: usize, h: usize) -> Vec<(usize, usize)> {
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

/// The backdrop's colour as a smooth function of position, fitted by least squares to the
/// image's top and side borders (the bottom is left out: a portrait's shoulders reach it).
struct BackgroundModel {
    coef: [[f64; BG_TERMS]; 3],
    /// The border colours' mean, principal colour direction (unit) and the range they
    /// span along it: a mottled or two-tone backdrop varies between two colours wherever
    /// they fall, which a smooth function of position cannot follow, but its colours lie
    /// on a segment in colour space. A pixel is as far from the backdrop as the nearer of
    /// the two models puts it.
    centre: [f64; 3],
    axis: [f64; 3],
    span: (f64, f64),
    /// Median colour distance of the border samples from the model: the backdrop's grain.
    noise: f64,
}

impl BackgroundModel {
    fn terms(u: f64, v: f64) -> [f64; BG_TERMS] {
        [1.0, u, v, u * u, v * v]
    }

    fn fit(img: &RgbImage, border: BackdropBorder, cfg: &ProfileConfig) -> Self {
        let (w, h) = (img.width() as usize, img.height() as usize);
        let samples: Vec<([f64; BG_TERMS], [f64; 3])> = border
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
            .collect();
        let solve = |set: &[&([f64; BG_TERMS], [f64; 3])]| -> [[f64; BG_TERMS]; 3] {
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
        };
        let all: Vec<_> = samples.iter().collect();
        let first = BackgroundModel {
            coef: solve(&all),
            centre: [0.0; 3],
            axis: [0.0; 3],
            span: (f64::INFINITY, f64::INFINITY),
            noise: 0.0,
        };
        let resid: Vec<f64> = samples.iter().map(|(t, c)| first.residual(t, c)).collect();
        let mut sorted = resid.clone();
        let med = median(&mut sorted).max(1.0);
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
        let mut second = BackgroundModel {
            coef: solve(&kept),
            centre: [0.0; 3],
            axis: [0.0; 3],
            span: (f64::INFINITY, f64::INFINITY),
            noise: 0.0,
        };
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
        second.centre = centre;
        second.axis = axis;
        let (lo, hi) = (pick(BG_SPAN_QUANTILE), pick(1.0 - BG_SPAN_QUANTILE));
        let margin = cfg.span_margin * (hi - lo);
        second.span = (lo - margin, hi + margin);
        // The segment only where the backdrop is mottled, i.e. where it explains the border
        // clearly better than position does. On a smooth gradient both explain it, and the
        // segment between its two end colours then takes in any skin tone lying between
        // them (a pink-to-brown backdrop behind a pink face), so that the face's front is
        // flooded as backdrop and the profile loses its nose.
        let mut by_position: Vec<f64> = kept
            .iter()
            .map(|(t, c)| {
                let m = second.eval(t);
                (0..3).map(|k| (c[k] - m[k]).powi(2)).sum::<f64>().sqrt()
            })
            .collect();
        let mut by_segment: Vec<f64> = kept
            .iter()
            .map(|(_, c)| second.segment_distance(c))
            .collect();
        if median(&mut by_position) <= MOTTLE_RATIO * median(&mut by_segment) {
            second.span = (f64::INFINITY, f64::INFINITY);
        }
        let mut r: Vec<f64> = kept.iter().map(|(t, c)| second.residual(t, c)).collect();
        BackgroundModel {
            noise: median(&mut r),
            ..second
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
    fn pixel_distance(&self, img: &RgbImage, x: usize, y: usize) -> f64 {
        let (w, h) = (img.width() as usize, img.height() as usize);
        let p = img.get_pixel(x as u32, y as u32).0;
        let m = self.at(x as f64 + 0.5, y as f64 + 0.5, w, h);
        self.distance(&m, &[f64::from(p[0]), f64::from(p[1]), f64::from(p[2])])
    }

    /// Every pixel's [`BackgroundModel::pixel_distance`], row by row, bit for bit, made
    /// without evaluating the whole model at every pixel: its colour is a sum of terms of
    /// the column alone (1 and u, u^2) and of the row alone (v, v^2), added in
    /// [`BackgroundModel::eval`]'s order, so each term is made once per column or row and
    /// a pixel costs three additions a channel. Per pixel, the model was two fifths of a
    /// side photo's detection time.
    fn distances(&self, img: &RgbImage) -> Vec<f32> {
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
fn border_threshold(border: &mut [f64], cfg: &ProfileConfig) -> f64 {
    let spread = backdrop_spread(border, cfg.min_contrast / cfg.border_margin);
    (cfg.border_margin * spread).max(cfg.min_contrast)
}

/// The share of the whole border (top row and both side columns) that the backdrop learnt
/// from `Ahead(facing)` alone does not explain: farther from it than that part's own
/// threshold (as [`silhouette`] sets it, on unsmoothed pixels). A head running off the top
/// or the back shows as a large share; a head clear of the border, as next to none.
fn head_on_border(img: &RgbImage, facing: Facing, cfg: &ProfileConfig) -> f64 {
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

/// The silhouette: pixels not connected to the image's top and side borders through
/// background-coloured pixels, the background being a smooth colour model fitted to those
/// borders (a quadratic in position, refitted without outliers).
///
/// The backdrop is learnt from the part of the border `border` names (the threshold from
/// its spread there too); the flood starts from the whole top and side borders either way.
pub fn silhouette(
    img: &RgbImage,
    border: BackdropBorder,
    cfg: &ProfileConfig,
) -> (Outline, Plane, f64) {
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
    let dist = dist.blurred(sigma);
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
    // Flood the background from the top and side borders.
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
    (Outline { left, right, area }, dist, thr)
}

/// Where the outline crosses between the backdrop pixel `xb` and the neighbouring head pixel
/// `xf` of one row of the (blurred) background distance, to a fraction of a pixel: where the
/// distance passes `level` of the way from the backdrop's value to the head's, each read
/// `reach` pixels out on its side (the lowest backdrop and highest head value there). A
/// blurred step passes half its contrast where the step was, wherever the threshold that
/// found it lies, so the outline does not move with the threshold.
fn edge_at(row: &[f32], xb: usize, xf: usize, reach: usize, level: f64) -> f64 {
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
const EDGE_PASSES: usize = 2;

/// Marks every foreground component but the largest as background: specks of a mottled
/// backdrop that pass the threshold are not the head, and the outline must be the head's.
fn keep_largest_foreground(is_bg: &mut [bool], w: usize, h: usize) {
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

/// How far the profile reaches towards the nose side per row (larger = more anterior):
/// minus the left edge when facing left, the right edge when facing right.
fn outwardness(o: &Outline, facing: Facing) -> Vec<Option<f64>> {
    match facing {
        Facing::Left => o.left.iter().map(|v| v.map(|x| -x)).collect(),
        Facing::Right => o.right.clone(),
    }
}

/// Gaussian smoothing of a curve with gaps (gaps stay gaps; weights renormalised).
fn smooth(c: &[Option<f64>], sigma: f64) -> Vec<Option<f64>> {
    let r = (sigma * 3.0).ceil() as isize;
    (0..c.len() as isize)
        .map(|i| {
            c[i as usize]?;
            let (mut s, mut ws) = (0.0, 0.0);
            for k in -r..=r {
                let j = i + k;
                if j < 0 || j >= c.len() as isize {
                    continue;
                }
                if let Some(v) = c[j as usize] {
                    let w = (-(k * k) as f64 / (2.0 * sigma * sigma).max(1e-9)).exp();
                    s += w * v;
                    ws += w;
                }
            }
            Some(s / ws)
        })
        .collect()
}

/// Nose-tip candidates: rows where "the curve falls back both above and below" and nothing
/// in either window passes them, with their scores (the smaller of the two falls, pixels);
/// the `count` best, at least the lower window apart, best first.
fn nose_tips(o: &[Option<f64>], up: usize, down: usize, count: usize) -> Vec<(usize, f64)> {
    let mut all: Vec<(usize, f64)> = Vec::new();
    for y in 0..o.len() {
        let Some(v) = o[y] else { continue };
        let lo = y.saturating_sub(up);
        let hi = (y + down).min(o.len() - 1);
        // The whole window must be on the silhouette, or the "fall" is the image edge.
        let above: Option<Vec<f64>> = o[lo..y].iter().copied().collect();
        let below: Option<Vec<f64>> = o[y + 1..=hi].iter().copied().collect();
        let (Some(above), Some(below)) = (above, below) else {
            continue;
        };
        if above.is_empty() || below.is_empty() || y < up {
            continue;
        }
        let fa = v - above.iter().copied().fold(f64::MAX, f64::min);
        let fb = v - below.iter().copied().fold(f64::MAX, f64::min);
        // The nose is the most anterior point nearby: nothing in the windows may pass it.
        if above.iter().chain(&below).any(|u| *u > v) {
            continue;
        }
        all.push((y, fa.min(fb)));
    }
    all.sort_by(|a, b| b.1.total_cmp(&a.1));
    let mut out: Vec<(usize, f64)> = Vec::new();
    for c in all {
        if out.len() == count {
            break;
        }
        if out.iter().all(|k| k.0.abs_diff(c.0) > down) {
            out.push(c);
        }
    }
    out
}

/// The curve minus the straight line from the nasion to the chin's most anterior point
/// (the most anterior row in the chin window below the nose tip); the curve unchanged
/// when the window is off the silhouette.
fn detrended(o: &[Option<f64>], n_y: usize, prn_y: usize, cfg: &ProfileConfig) -> Vec<Option<f64>> {
    let l = (prn_y - n_y) as f64;
    let lo = prn_y + (cfg.chin_window.0 * l) as usize;
    let hi = (prn_y + (cfg.chin_window.1 * l) as usize).min(o.len().saturating_sub(1));
    let chin = (lo..=hi)
        .filter_map(|y| o.get(y).copied().flatten().map(|v| (y, v)))
        .max_by(|a, b| a.1.total_cmp(&b.1).then(b.0.cmp(&a.0)));
    let (Some((cy, cv)), Some(nv)) = (chin, o.get(n_y).copied().flatten()) else {
        return o.to_vec();
    };
    if cy <= n_y {
        return o.to_vec();
    }
    let slope = (cv - nv) / (cy - n_y) as f64;
    o.iter()
        .enumerate()
        .map(|(y, v)| v.map(|v| v - slope * (y as f64 - n_y as f64)))
        .collect()
}

/// A row found on the profile and its depth (how far the curve turned back), pixels.
type RowDepth = (usize, f64);

/// The hollows a walk up the curve from the nose tip visits, lowest first, each with the
/// brow bump above it: at most [`ProfileConfig::nasion_tries`], each walk going on from
/// the next bump up, however far.
fn hollows_above_tip(
    o: &[Option<f64>],
    prn_y: usize,
    hyst: f64,
    long: usize,
    cfg: &ProfileConfig,
) -> Vec<(usize, f64, Option<RowDepth>)> {
    let mut out = Vec::new();
    let mut from = prn_y;
    for _ in 0..cfg.nasion_tries {
        let Some((n_y, d)) = walk(o, from, -1, Extremum::Hollow, hyst, long) else {
            break;
        };
        let reach = ((prn_y - n_y) as f64 * cfg.glabella_reach) as usize;
        let g = walk(o, n_y, -1, Extremum::Bump, hyst, reach.max(1));
        out.push((n_y, d, g));
        match walk(o, n_y, -1, Extremum::Bump, hyst, long) {
            Some((b_y, _)) => from = b_y,
            None => break,
        }
    }
    out
}

/// Of `hollows` (from [`hollows_above_tip`]), the nasion and glabella: the first whose
/// following bump rises by at least [`ProfileConfig::brow_rise`] of the hollow's depth below
/// the tip (a hump on the nasal dorsum makes a shallow hollow and a small rise; the brow
/// rises well above the nasion); the first hollow when none qualifies; `None` without a
/// nose tip on the curve.
fn brow_tested(
    hollows: &[(usize, f64, Option<RowDepth>)],
    o: &[Option<f64>],
    prn_y: usize,
    cfg: &ProfileConfig,
) -> Option<(usize, f64, Option<RowDepth>)> {
    let tip = o.get(prn_y).copied().flatten()?;
    let passes = |&&(n_y, _, g): &&(usize, f64, Option<RowDepth>)| {
        let depth = o[n_y].map_or(0.0, |v| tip - v);
        g.is_some_and(|(_, rise)| rise >= cfg.brow_rise * depth)
    };
    hollows
        .iter()
        .find(passes)
        .or_else(|| hollows.first())
        .copied()
}

/// Every nasion the walk up from the nose tip visits ([`hollows_above_tip`]), the one
/// [`brow_tested`] picks first. Each is read through to a whole chain and the chain that
/// best keeps a face's proportions wins: a hump on the dorsum whose next bump rises enough
/// passes the brow test, and a forehead sloping back from a hidden glabella fails it, and
/// either way the nose length, which scales the whole lower chain, is then wrong.
fn nasion_options(
    o: &[Option<f64>],
    prn_y: usize,
    hyst: f64,
    long: usize,
    cfg: &ProfileConfig,
) -> Vec<(usize, f64, Option<RowDepth>)> {
    let hollows = hollows_above_tip(o, prn_y, hyst, long, cfg);
    let mut out: Vec<_> = brow_tested(&hollows, o, prn_y, cfg).into_iter().collect();
    for h in hollows {
        if out.iter().all(|(y, ..)| *y != h.0) {
            out.push(h);
        }
    }
    out
}

/// The least anterior row strictly between rows `a` and `b` of the curve and its depth
/// below the lower of the two (pixels); `None` when no row between is below both or the
/// curve has a gap there.
fn deepest_between(o: &[Option<f64>], a: usize, b: usize) -> Option<RowDepth> {
    let (va, vb) = (o.get(a).copied()??, o.get(b).copied()??);
    let mut best: Option<(usize, f64)> = None;
    for y in a + 1..b {
        let v = o.get(y).copied()??;
        if best.is_none_or(|(_, bv)| v < bv) {
            best = Some((y, v));
        }
    }
    let (y, v) = best?;
    let depth = va.min(vb) - v;
    (depth > 0.0).then_some((y, depth))
}

/// Which extremum a walk looks for.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Extremum {
    /// A bump (most anterior).
    Bump,
    /// A hollow (least anterior).
    Hollow,
}

/// Walks the curve from `start` in steps of `dir` (+1 down, -1 up) and returns the next
/// extremum of `kind` (confirmed when the curve turns back by `hyst`) and its depth below
/// or above the walk's start; `None` when the curve ends or `limit` rows pass first.
fn walk(
    o: &[Option<f64>],
    start: usize,
    dir: isize,
    kind: Extremum,
    hyst: f64,
    limit: usize,
) -> Option<(usize, f64)> {
    let sign = match kind {
        Extremum::Bump => 1.0,
        Extremum::Hollow => -1.0,
    };
    let v0 = o.get(start).copied().flatten()?;
    let (mut best_y, mut best_v) = (start, sign * v0);
    let mut y = start as isize;
    for _ in 0..limit {
        y += dir;
        if y < 0 || y as usize >= o.len() {
            return None;
        }
        let v = sign * o[y as usize]?;
        if v > best_v {
            best_v = v;
            best_y = y as usize;
        } else if best_v - v >= hyst && best_y != start {
            return Some((best_y, (best_v - sign * v0).abs()));
        }
    }
    None
}

/// One candidate extremum of the lower profile: its row, kind and depth (pixels).
#[derive(Clone, Copy, Debug, PartialEq)]
struct Candidate {
    row: usize,
    kind: Extremum,
    depth: f64,
}

/// Every strict local extremum of the curve in `from..=to`: a row that is the most (bump)
/// or least (hollow) anterior within `window` rows each way, with its depth, the smaller of
/// the curve's falls (rises) within the window on either side.
fn extrema(o: &[Option<f64>], from: usize, to: usize, window: usize) -> Vec<Candidate> {
    let mut out = Vec::new();
    let to = to.min(o.len().saturating_sub(1));
    for y in from..=to {
        let Some(v) = o[y] else { continue };
        let lo = y.saturating_sub(window);
        let hi = (y + window).min(o.len() - 1);
        for kind in [Extremum::Bump, Extremum::Hollow] {
            let sign = match kind {
                Extremum::Bump => 1.0,
                Extremum::Hollow => -1.0,
            };
            let sv = sign * v;
            let (mut ok, mut fall_a, mut fall_b) = (true, 0.0f64, 0.0f64);
            for (j, u) in o.iter().enumerate().take(hi + 1).skip(lo) {
                let Some(u) = u else {
                    ok = false;
                    break;
                };
                let su = sign * u;
                // Ties go to the first row, so a flat top yields one candidate.
                if su > sv || (su == sv && j < y) {
                    ok = false;
                    break;
                }
                if j < y {
                    fall_a = fall_a.max(sv - su);
                } else if j > y {
                    fall_b = fall_b.max(sv - su);
                }
            }
            let depth = fall_a.min(fall_b);
            if ok && depth > 0.0 {
                out.push(Candidate {
                    row: y,
                    kind,
                    depth,
                });
            }
        }
    }
    out
}

/// The lower profile's features in their order down the face, with the extremum kind each
/// is; `None` is the labiomental sulcus, the hollow between the lower lip and the chin. It
/// is no landmark, but left out of the chain its hollow (often the deepest of the lower
/// face) is taken for the stomion and every point below slides onto the next feature.
const LOWER_CHAIN: [(Option<Midline>, Extremum); 6] = [
    (Some(Midline::Subnasale), Extremum::Hollow),
    (Some(Midline::LabraleSuperius), Extremum::Bump),
    (Some(Midline::Stomion), Extremum::Hollow),
    (Some(Midline::LabraleInferius), Extremum::Bump),
    (None, Extremum::Hollow),
    (Some(Midline::Pogonion), Extremum::Bump),
];
/// Where the labiomental sulcus lies between the lower lip and the pogonion, as a fraction
/// of their distance: about halfway (the generic face has no point there).
const SULCUS_AT: f64 = 0.5;

/// The chin's front: the most anterior row just above where the outline first recedes by
/// [`ProfileConfig::underside_drop`] within [`ProfileConfig::underside_window`] rows below
/// the subnasale (the first hollow under the nose tip), which is the chin turning under to
/// the throat; `None` when the curve leaves the silhouette or the image first. The lower
/// chain ends there: below it lie the throat and the collar, whose bumps are no lips, and
/// the chin's height tells the lower face's length, which the nose alone mis-predicts on a
/// long or short chin.
fn chin_front(
    o: &[Option<f64>],
    prn_y: usize,
    nose: f64,
    hyst: f64,
    cfg: &ProfileConfig,
) -> Option<usize> {
    let w = (cfg.underside_window * nose).round().max(1.0) as usize;
    let drop = cfg.underside_drop * nose;
    let reach = (nose * cfg.chin_reach * cfg.lower_scale.1) as usize;
    let (start, _) = walk(o, prn_y, 1, Extremum::Hollow, hyst, reach)?;
    for y in start..(prn_y + reach).min(o.len()) {
        let v = o[y]?;
        if y + w >= o.len() {
            return None;
        }
        // Rows off the silhouette below the chin (a gap to the collar) count as receded.
        let lowest = o[y..=y + w]
            .iter()
            .map(|u| u.unwrap_or(f64::NEG_INFINITY))
            .fold(f64::INFINITY, f64::min);
        if v - lowest >= drop {
            return (y..=y + w)
                .filter_map(|r| o[r].map(|u| (r, u)))
                .max_by(|a, b| a.1.total_cmp(&b.1).then(b.0.cmp(&a.0)))
                .map(|(r, _)| r);
        }
    }
    None
}

/// One assignment of the lower chain's points to candidate extrema at one lower-face scale:
/// its total log score, the candidate each point took (`None`: left to the prior), each
/// point's own log score and the rows predicted at that scale.
#[derive(Clone, Debug, PartialEq)]
struct ChainFit {
    total: f64,
    picks: Vec<Option<usize>>,
    scores: Vec<f64>,
    predicted: Vec<f64>,
}

/// The lower-face scales tried: geometric steps across [`ProfileConfig::lower_scale`].
fn lower_scales(cfg: &ProfileConfig) -> Vec<f64> {
    let (lo, hi) = cfg.lower_scale;
    let step = cfg.lower_scale_step.max(1.0 + f64::EPSILON);
    let mut out = vec![1.0];
    let mut f = step;
    while f <= hi {
        out.push(f);
        f *= step;
    }
    let mut f = 1.0 / step;
    while f >= lo {
        out.push(f);
        f /= step;
    }
    out
}

/// The best ordered assignment (dynamic programming) of `cands` to the lower chain given
/// each point's predicted row; `unit` is the nose length at this scale (pixels).
fn assign_chain(
    cands: &[Candidate],
    predicted: &[f64],
    prn_y: usize,
    unit: f64,
    hyst: f64,
    miss: f64,
    cfg: &ProfileConfig,
) -> ChainFit {
    let score = |k: usize, c: &Candidate| -> f64 {
        let conf = c.depth / (c.depth + cfg.depth_half * hyst);
        let sigma =
            (cfg.chain_spread * (predicted[k] - prn_y as f64) + cfg.chain_floor * unit).max(hyst);
        let z = (c.row as f64 - predicted[k]) / sigma;
        conf.ln() - 0.5 * z * z
    };
    // best[k][state]: the best score of the first k points with the last assigned
    // candidate `state - 1` (0: none yet), and the choice that led there.
    let n = cands.len() + 1;
    let len = LOWER_CHAIN.len();
    let mut best = vec![vec![f64::NEG_INFINITY; n]; len + 1];
    let mut from = vec![vec![(0usize, None::<usize>); n]; len + 1];
    best[0][0] = 0.0;
    for (k, (_, kind)) in LOWER_CHAIN.iter().enumerate() {
        for st in 0..n {
            let b = best[k][st];
            if b == f64::NEG_INFINITY {
                continue;
            }
            if b + miss > best[k + 1][st] {
                best[k + 1][st] = b + miss;
                from[k + 1][st] = (st, None);
            }
            for (ci, c) in cands.iter().enumerate().skip(st) {
                if c.kind != *kind {
                    continue;
                }
                let v = b + score(k, c);
                if v > best[k + 1][ci + 1] {
                    best[k + 1][ci + 1] = v;
                    from[k + 1][ci + 1] = (st, Some(ci));
                }
            }
        }
    }
    let mut st = (0..n)
        .max_by(|a, b| best[len][*a].total_cmp(&best[len][*b]))
        .unwrap_or(0);
    let total = best[len][st];
    let mut picks = vec![None; len];
    for k in (1..=len).rev() {
        let (prev, pick) = from[k][st];
        picks[k - 1] = pick;
        st = prev;
    }
    let scores = picks
        .iter()
        .enumerate()
        .map(|(k, p)| p.map_or(miss, |ci| score(k, &cands[ci])))
        .collect();
    ChainFit {
        total,
        picks,
        scores,
        predicted: predicted.to_vec(),
    }
}

/// The subnasale, lips, stomion and pogonion as the best ordered assignment of the lower
/// profile's extrema to them (dynamic programming): each point scores the log of its
/// extremum's depth confidence plus a Gaussian log-prior on its row, the generic face's
/// height below the nose tip scaled by this face's nasion-to-tip height with a spread of
/// [`ProfileConfig::chain_spread`] of that height below the tip; a point may also be left
/// unassigned at the log of [`ProfileConfig::prior_confidence`], placed at its prior row
/// between its neighbours. One weak or missing lip then costs that point, not the chain:
/// the old greedy walk took the first extremum of each kind and, when one was missed, every
/// point below slid onto the next feature. The assignment is made at each lower-face scale
/// of [`ProfileConfig::lower_scale`] (log-normal prior) and the best kept. Returns (point,
/// row, confidence, ambiguity), the last the best assignment's posterior against the
/// runner-up for the points on which they differ (1 elsewhere).
fn lower_chain(
    o: &[Option<f64>],
    prn_y: usize,
    nose: f64,
    hyst: f64,
    prior: &ShapePrior,
    cfg: &ProfileConfig,
) -> Vec<(Midline, usize, f64, f64)> {
    let my = |m| prior.get(LandmarkId::Midline(m)).1;
    let model_nose = my(Midline::Pronasale) - my(Midline::Nasion);
    if model_nose <= 0.0 || nose <= 0.0 {
        return Vec::new();
    }
    let s = nose / model_nose;
    let below = |m| s * (my(m) - my(Midline::Pronasale));
    let offsets: Vec<f64> = LOWER_CHAIN
        .iter()
        .map(|(m, _)| match m {
            Some(m) => below(*m),
            None => {
                let (li, pg) = (below(Midline::LabraleInferius), below(Midline::Pogonion));
                li + SULCUS_AT * (pg - li)
            }
        })
        .collect();
    let reach = (nose * cfg.chin_reach * cfg.lower_scale.1) as usize;
    let window = ((cfg.extremum_window * nose).round() as usize).max(2);
    let front = chin_front(o, prn_y, nose, hyst, cfg);
    let last = front.map_or(prn_y + reach, |f| f + window);
    let cands: Vec<Candidate> = extrema(o, prn_y + 1, last, window)
        .into_iter()
        .filter(|c| c.depth >= cfg.chain_min_depth * hyst)
        .collect();
    // The lower-face scale the chin's front implies, taking it for the pogonion.
    let chin_scale = front
        .zip(offsets.last())
        .and_then(|(f, pog)| (*pog > 0.0 && f > prn_y).then(|| (f - prn_y) as f64 / pog));
    let miss = cfg.prior_confidence.ln();
    // The lower face's length relative to the nose varies from face to face by far more
    // than the spacing of its features relative to each other: the chain is assigned at
    // each of a range of lower-face scales and the best assignment, with a log-normal
    // prior on the scale, wins.
    let fits: Vec<ChainFit> = lower_scales(cfg)
        .into_iter()
        .map(|f| {
            let predicted: Vec<f64> = offsets.iter().map(|d| prn_y as f64 + f * d).collect();
            let fit = assign_chain(&cands, &predicted, prn_y, nose * f, hyst, miss, cfg);
            let mut total = fit.total - 0.5 * (f.ln() / cfg.lower_scale_sigma).powi(2);
            if let Some(c) = chin_scale {
                total -= 0.5 * ((f / c).ln() / cfg.chin_scale_sigma).powi(2);
            }
            ChainFit { total, ..fit }
        })
        .collect();
    let Some(ChainFit {
        picks,
        predicted,
        scores,
        total,
    }) = fits
        .iter()
        .max_by(|a, b| a.total.total_cmp(&b.total))
        .cloned()
    else {
        return Vec::new();
    };
    // The confidence of a point the runner-up assignment (the best one that differs) puts
    // elsewhere is scaled by the best's posterior against it, 1 / (1 + e^-margin): an
    // assignment barely ahead of another is a coin toss for the points they disagree on.
    let runner = fits
        .iter()
        .filter(|f| f.picks != picks)
        .max_by(|a, b| a.total.total_cmp(&b.total));
    let ambiguity = |k: usize| -> f64 {
        match runner {
            Some(r) if r.picks[k] != picks[k] => 1.0 / (1.0 + (r.total - total).exp()),
            _ => 1.0,
        }
    };
    let mut out = Vec::new();
    for (k, (m, _)) in LOWER_CHAIN.iter().enumerate() {
        let Some(m) = m else { continue };
        match picks[k] {
            Some(ci) => {
                out.push((*m, cands[ci].row, scores[k].exp(), ambiguity(k)));
            }
            None => {
                // Between the neighbours that were found.
                let lo = picks[..k]
                    .iter()
                    .rev()
                    .flatten()
                    .next()
                    .map_or(prn_y, |ci| cands[*ci].row);
                let hi = picks[k + 1..]
                    .iter()
                    .flatten()
                    .next()
                    .map_or(usize::MAX, |ci| cands[*ci].row);
                let row = (predicted[k].round().max(0.0) as usize)
                    .clamp(lo + 1, hi.saturating_sub(1).max(lo + 1));
                out.push((*m, row, cfg.prior_confidence, ambiguity(k)));
            }
        }
    }
    out
}

/// The background-distance image and the threshold above which a pixel is not backdrop.
struct Foreground {
    dist: Plane,
    thr: f64,
}

impl Foreground {
    fn is_fg(&self, x: i64, y: i64) -> bool {
        x >= 0
            && y >= 0
            && (x as usize) < self.dist.width
            && (y as usize) < self.dist.height
            && f64::from(self.dist.at(x, y)) >= self.thr
    }
}

/// The menton as the corner of the chin's lower contour: column by column back from the
/// pogonion, the chin's underside is the first backdrop pixel below it (sub-pixel, where the
/// distance crosses the threshold), until a column reaches the neck (no backdrop within
/// `reach` rows) or, once a column has fallen by at most `slopes.0` rows (the contour running
/// under the jaw), one falls by more than `slopes.1` (down the neck's front); the menton is
/// the contour point farthest below the chord from the pogonion to that last column, where
/// the chin's front turns into its underside whatever the head's pitch. Returns the point
/// and its depth below the chord (pixels); `None` when the contour is too short to have a
/// corner.
fn menton_corner(
    fg: &Foreground,
    pog: PixelPoint,
    facing: Facing,
    reach: usize,
    slopes: (f64, f64),
) -> Option<(PixelPoint, f64)> {
    // Columns step away from the nose side.
    let back: i64 = match facing {
        Facing::Left => 1,
        Facing::Right => -1,
    };
    let (x0, y0) = (pog.x.floor() as i64, pog.y.floor() as i64);
    let mut contour = vec![pog];
    let reach = reach as i64;
    let mut prev: Option<i64> = None;
    let mut level = false;
    for k in 1..=reach {
        let x = x0 + back * k;
        if !fg.is_fg(x, y0) {
            // In front of the chin (a column or two at the pogonion's own row), or, once
            // the contour has begun, where it rises above the pogonion: not the chin.
            if prev.is_some() {
                break;
            }
            continue;
        }
        let Some(y) = (y0 + 1..=y0 + reach).find(|&y| !fg.is_fg(x, y)) else {
            break;
        };
        // A jump of half the reach between neighbouring columns leaves the chin's contour
        // (a gap between chin and collar, a strand of hair).
        if prev.is_some_and(|p| (y - p).abs() > reach / 2) {
            break;
        }
        // Past the chin's front the contour runs nearly level under the jaw; where it then
        // falls steeply again it has turned down the front of the neck, which is no chin:
        // a chord to a column far down the neck runs so steeply that the corner below it
        // is the pogonion's own rounding.
        if let Some(p) = prev {
            let fall = (y - p) as f64;
            if fall <= slopes.0 {
                level = true;
            } else if level && fall > slopes.1 {
                break;
            }
        }
        prev = Some(y);
        let (df, db) = (f64::from(fg.dist.at(x, y - 1)), f64::from(fg.dist.at(x, y)));
        let t = if (df - db).abs() > f64::EPSILON {
            ((df - fg.thr) / (df - db)).clamp(0.0, 1.0)
        } else {
            0.5
        };
        contour.push(PixelPoint::new(x as f64 + 0.5, y as f64 - 0.5 + t));
    }
    let last = *contour.last()?;
    let (cx, cy) = (last.x - pog.x, last.y - pog.y);
    let len = cx.hypot(cy);
    if contour.len() < MENTON_MIN_COLUMNS || len <= f64::EPSILON {
        return None;
    }
    // Below the chord is the side away from the face: the cross product's sign depends on
    // which way the chord runs.
    let sign = back as f64;
    let box_side = MENTON_BOX * reach as f64;
    contour
        .iter()
        .map(|p| {
            let d = sign * (cx * (p.y - pog.y) - cy * (p.x - pog.x)) / len;
            (*p, d)
        })
        .max_by(|a, b| a.1.total_cmp(&b.1))
        .filter(|(p, d)| *d > 0.0 && (p.x - pog.x).abs() <= box_side && p.y - pog.y <= box_side)
}

/// The menton lies within this fraction of the search reach (0.4 of two nose lengths)
/// behind and below the pogonion: the chin is about as deep and as tall as the nose is
/// long. A corner found farther off is not the chin's and the slope rule is kept.
const MENTON_BOX: f64 = 0.4;

/// Fewest contour columns for a menton corner: three, the least that has a corner.
const MENTON_MIN_COLUMNS: usize = 3;

/// One reading of the side photo: a facing and a nose tip, and the midline chain, the
/// generic profile's fit and the plausibility that follow from them.
struct Hypothesis {
    facing: Facing,
    prn_y: usize,
    found: BTreeMap<LandmarkId, (f64, f64)>,
    points: BTreeMap<LandmarkId, (PixelPoint, f64)>,
    prior: ShapePrior,
    sim: super::prior::Similarity,
    plausibility: f64,
    /// Per lower-chain point, the factor its reported confidence takes for the chain's
    /// ambiguity (not used as a weight: the fit and the hypotheses' scores keep the
    /// evidence of each point alone).
    ambiguity: BTreeMap<LandmarkId, f64>,
}

impl Hypothesis {
    /// How much the reading is believed: its fit to a face's proportions times the mean
    /// confidence of the midline points it found.
    fn score(&self) -> f64 {
        let c: Vec<f64> = self.found.values().map(|(_, c)| *c).collect();
        self.plausibility * c.iter().sum::<f64>() / c.len().max(1) as f64
    }
}

/// The midline chain for the nose tip at `prn_y` and the `nasion` (row, depth, glabella;
/// `None`: no nasion, the nose tip alone) on the curve `o` of `facing`; `None`
/// when the generic profile cannot be placed through it.
#[allow(clippy::too_many_arguments)]
fn hypothesis(
    outline: &Outline,
    fg: &Foreground,
    o: &[Option<f64>],
    facing: Facing,
    prn_y: usize,
    nose_score: f64,
    nasion: Option<(usize, f64, Option<RowDepth>)>,
    hyst: f64,
    manual: &BTreeMap<LandmarkId, PixelPoint>,
    generic: &FaceModel,
    cfg: &ProfileConfig,
) -> Option<Hypothesis> {
    let depth_conf = |d: f64| d / (d + cfg.depth_half * hyst);
    let prior = ShapePrior::new(generic, View::Side, facing);
    let mut found: BTreeMap<LandmarkId, (f64, f64)> = BTreeMap::new(); // row, confidence
    let mut ambiguity: BTreeMap<LandmarkId, f64> = BTreeMap::new();
    let mid = |m| LandmarkId::Midline(m);
    found.insert(
        mid(Midline::Pronasale),
        (prn_y as f64, depth_conf(nose_score)),
    );
    if let Some((n_y, d, glabella)) = nasion {
        found.insert(mid(Midline::Nasion), (n_y as f64, depth_conf(d)));
        if let Some((g_y, d)) = glabella {
            found.insert(mid(Midline::Glabella), (g_y as f64, depth_conf(d)));
        }
        let chin = ((prn_y - n_y) as f64 * cfg.chin_reach) as usize;
        // The lower face's bumps are measured against the face's own axis (nasion to the
        // chin's front) rather than the image vertical, so a head tipped forwards or back
        // keeps its lips as bumps and hollows.
        let o = detrended(o, n_y, prn_y, cfg);
        let nose = (prn_y - n_y) as f64;
        let chain = lower_chain(&o, prn_y, nose, hyst, &prior, cfg);
        for (m, row, c, a) in &chain {
            found.insert(mid(*m), (*row as f64, *c));
            ambiguity.insert(mid(*m), *a);
        }
        // A hollow the chain left to the prior, between two bumps it found: the deepest
        // point between them, where the hollow is whatever its row. The prior's row falls
        // on the columella's underside when the subnasale lies lower than the generic
        // face's, and the outline there runs far ahead of the hollow.
        let row_of = |found: &BTreeMap<LandmarkId, (f64, f64)>, m| {
            found
                .get(&mid(m))
                .filter(|(_, c)| *c > cfg.prior_confidence)
                .map(|(r, _)| *r as usize)
        };
        for (hollow, above, below) in [
            (
                Midline::Subnasale,
                Midline::Pronasale,
                Midline::LabraleSuperius,
            ),
            (
                Midline::Stomion,
                Midline::LabraleSuperius,
                Midline::LabraleInferius,
            ),
        ] {
            let left = found
                .get(&mid(hollow))
                .is_some_and(|(_, c)| *c <= cfg.prior_confidence);
            if let (true, Some(a), Some(b)) = (left, row_of(&found, above), row_of(&found, below)) {
                if let Some((row, depth)) = deepest_between(&o, a, b) {
                    found.insert(mid(hollow), (row as f64, depth_conf(depth)));
                }
            }
        }
        if let Some((_, py, pc, _)) = chain
            .iter()
            .find(|(m, _, c, _)| *m == Midline::Pogonion && *c > cfg.prior_confidence)
        {
            // Menton: where the outline turns under the chin.
            let py = *py;
            let mut yy = py;
            let mut menton = None;
            while yy + 1 < o.len() && yy < py + chin {
                match (o[yy], o[yy + 1]) {
                    (Some(a), Some(b)) if a - b >= cfg.menton_slope => {
                        menton = Some(yy);
                        break;
                    }
                    (Some(_), Some(_)) => yy += 1,
                    _ => {
                        menton = Some(yy);
                        break;
                    }
                }
            }
            if let Some(my) = menton {
                found.insert(mid(Midline::Menton), (my as f64 + 0.5, *pc));
            }
        }
    }
    let raw = outwardness(outline, facing);
    let x_at = |row: f64| -> Option<f64> {
        let r = (row as usize).min(raw.len() - 1);
        let v = raw[r]?;
        Some(match facing {
            Facing::Left => -v,
            Facing::Right => v,
        })
    };
    let mut points: BTreeMap<LandmarkId, (PixelPoint, f64)> = BTreeMap::new();
    for (id, (row, c)) in &found {
        if let Some(x) = x_at(*row) {
            points.insert(
                *id,
                (
                    PixelPoint::new(x, row + if *row == row.floor() { 0.5 } else { 0.0 }),
                    *c,
                ),
            );
        }
    }
    // The menton at the corner of the chin's lower contour, when the pogonion was found:
    // the row-wise outline cannot follow the chin's underside, which runs nearly level.
    let (pog_id, men_id) = (mid(Midline::Pogonion), mid(Midline::Menton));
    if let (Some((pog, _)), Some((_, mc))) = (points.get(&pog_id).copied(), found.get(&men_id)) {
        let nose = found
            .get(&mid(Midline::Nasion))
            .map_or(0.0, |(n, _)| prn_y as f64 - n);
        let reach = (nose * cfg.chin_reach).round() as usize;
        if let Some((p, depth)) = menton_corner(
            fg,
            pog,
            facing,
            reach,
            (cfg.underside_slope, cfg.neck_slope),
        ) {
            points.insert(men_id, (p, mc * depth_conf(depth)));
        }
    }
    for (id, p) in manual {
        points.insert(*id, (*p, 1.0));
    }
    let anchors: Vec<_> = points.iter().map(|(id, (p, c))| (*id, *p, *c)).collect();
    let sim = prior.align(&anchors, Rotation::Fitted)?;
    // How well the found midline points keep a face's proportions: the RMS distance, in
    // model millimetres, between them and the generic profile fitted through them. A chain
    // of bumps taken from hair, a collar or the wrong side fits badly, and every point of
    // the view loses confidence with it.
    let rms_mm = {
        let (mut sum, mut n) = (0.0, 0.0);
        for (id, p, c) in &anchors {
            let q = sim.apply(prior.get(*id));
            sum += c * (q.x - p.x).powi(2) + c * (q.y - p.y).powi(2);
            n += c;
        }
        if n > 0.0 {
            (sum / n).sqrt() / sim.scale()
        } else {
            0.0
        }
    };
    // A profile photo shows the whole face: a reading that puts part of the generic
    // profile outside the photo (a "nose" on the shoulder, the chin below the frame) is
    // believed only as far as its face lies inside.
    let (w, h) = (fg.dist.width as f64, fg.dist.height as f64);
    let inside = Midline::ALL
        .iter()
        .filter(|m| {
            let q = sim.apply(prior.get(LandmarkId::Midline(**m)));
            q.x >= 0.0 && q.y >= 0.0 && q.x < w && q.y < h
        })
        .count() as f64
        / Midline::ALL.len() as f64;
    let plausibility = (-0.5 * (rms_mm / cfg.shape_tolerance_mm).powi(2)).exp() * inside;
    Some(Hypothesis {
        facing,
        prn_y,
        found,
        points,
        prior,
        sim,
        plausibility,
        ambiguity,
    })
}

/// The silhouette's outline and every reading of it (facing, nose tip, nasion), best first;
/// `None` when the silhouette is too small to be a head.
fn readings(
    img: &RgbImage,
    border: BackdropBorder,
    manual: &BTreeMap<LandmarkId, PixelPoint>,
    generic: &FaceModel,
    cfg: &ProfileConfig,
) -> Option<(Outline, Vec<Hypothesis>)> {
    let h = img.height() as f64;
    let (outline, dist, thr) = silhouette(img, border, cfg);
    let fg = Foreground { dist, thr };
    if (outline.area as f64) < cfg.min_area * h * f64::from(img.width()) {
        return None;
    }
    let sigma = (cfg.smooth * h).max(1.0);
    let up = (cfg.nose_up * h).round() as usize;
    let down = (cfg.nose_down * h).round().max(1.0) as usize;
    let mut candidates = Vec::new();
    // A backdrop learnt ahead of one facing is read only that way round.
    let facings = match border {
        BackdropBorder::Whole => vec![Facing::Left, Facing::Right],
        BackdropBorder::Ahead(facing) => vec![facing],
    };
    for facing in facings {
        let o = smooth(&outwardness(&outline, facing), sigma);
        for (y, s) in nose_tips(&o, up, down, NOSE_CANDIDATES) {
            candidates.push((s, facing, y, o.clone()));
        }
    }
    let hyst = (cfg.hysteresis * h).max(0.75);
    // Every facing and each of its few best nose-tip candidates is read through; the
    // reading whose chain best keeps a face's proportions wins. A bun of hair or the back
    // of the head can make a bigger bump than the nose, but not a profile.
    let mut hyps: Vec<Hypothesis> = candidates
        .iter()
        .filter(|(s, ..)| *s >= 2.0 * hyst)
        .flat_map(|(s, facing, y, o)| {
            let mut nasia: Vec<Option<_>> = nasion_options(o, *y, hyst, o.len(), cfg)
                .into_iter()
                .map(Some)
                .collect();
            if nasia.is_empty() {
                nasia.push(None);
            }
            nasia
                .into_iter()
                .filter_map(|n| {
                    hypothesis(
                        &outline, &fg, o, *facing, *y, *s, n, hyst, manual, generic, cfg,
                    )
                })
                .collect::<Vec<_>>()
        })
        .collect();
    hyps.sort_by(|a, b| b.score().total_cmp(&a.score()));
    Some((outline, hyps))
}

/// Detects the side view's points on a working-size photo.
///
/// # Errors
/// [`Error::NoFace`] naming `photo` when there is no silhouette with a nose.
pub fn detect_side(
    img: &RgbImage,
    photo: &Path,
    manual: &BTreeMap<LandmarkId, PixelPoint>,
    generic: &FaceModel,
    cfg: &ProfileConfig,
) -> Result<ViewDetection> {
    let h = img.height() as f64;
    let no_face = || Error::NoFace(photo.to_path_buf());
    let down = (cfg.nose_down * h).round().max(1.0) as usize;
    let best_score = |r: &Option<(Outline, Vec<Hypothesis>)>| {
        r.as_ref()
            .and_then(|(_, hy)| hy.first().map(Hypothesis::score))
            .unwrap_or(0.0)
    };
    let mut reading = readings(img, BackdropBorder::Whole, manual, generic, cfg);
    // A silhouette whose best reading keeps a face's proportions this poorly may have lost
    // the face's front to the backdrop (a skin tone a few levels off the backdrop's colours):
    // segmented again at the lower floor, the better of the two readings is kept.
    if best_score(&reading) < cfg.retry_below {
        let low = ProfileConfig {
            min_contrast: cfg.retry_contrast,
            border_margin: cfg.retry_margin,
            ..cfg.clone()
        };
        let again = readings(img, BackdropBorder::Whole, manual, generic, &low);
        if best_score(&again) > best_score(&reading) {
            reading = again;
        }
    }
    // Still weak, or the head covers much of the border (hair across the top, the back of
    // the head cut off by the far side): the whole border's backdrop may have taken in the
    // head, so the backdrop is learnt again from the side each facing looks towards alone.
    // A tightly framed head can be read wrongly with a good score (its hairline taken for
    // a profile facing the back), so the border's share of head, not only a weak score,
    // calls for it. Such a reading is taken only when it scores as right readings do (at
    // least `retry_below`), not merely better than a weak one: from half the border, a
    // mottled backdrop's patches pass for relief more easily (on hard seed 7 s0199 a
    // one-sided reading scored 0.264 against 0.259 and put the nose tip on the lip; the
    // three heads it mended scored 0.43 to 0.47).
    let weak = best_score(&reading) < cfg.retry_below;
    for facing in [Facing::Left, Facing::Right] {
        if !weak && head_on_border(img, facing, cfg) <= cfg.head_on_border {
            continue;
        }
        let again = readings(img, BackdropBorder::Ahead(facing), manual, generic, cfg);
        let score = best_score(&again);
        if score >= cfg.retry_below && score > best_score(&reading) {
            reading = again;
        }
    }
    let Some((outline, hyps)) = reading else {
        return Err(no_face());
    };
    let mut warnings = Vec::new();
    // A runner-up reading that puts the nose elsewhere and scores nearly as well makes the
    // whole view a coin toss: every point's confidence takes the best reading's share of
    // the two scores, 1 when the runner-up is far behind, 1/2 when level.
    let rival = match hyps.first() {
        Some(b) => hyps
            .iter()
            .skip(1)
            .find(|o| o.facing != b.facing || o.prn_y.abs_diff(b.prn_y) > down)
            .map_or(1.0, |o| {
                let (sb, so) = (b.score(), o.score().max(0.0));
                if sb > 0.0 {
                    sb / (sb + so)
                } else {
                    1.0
                }
            }),
        None => 1.0,
    };
    let mut hyps = hyps.into_iter();
    let Some(best) = hyps.next() else {
        return Err(no_face());
    };
    if let Some(other) = hyps.find(|o| o.facing != best.facing) {
        if other.score() > FACING_DOUBT * best.score() {
            warnings.push(format!(
                "{}: facing uncertain (profile bumps on both sides); took {}",
                photo.display(),
                match best.facing {
                    Facing::Left => "left",
                    Facing::Right => "right",
                }
            ));
        }
    }
    let Hypothesis {
        facing,
        prn_y,
        found,
        mut points,
        prior,
        sim,
        plausibility,
        ambiguity,
    } = best;
    let mid = |m| LandmarkId::Midline(m);
    let raw = outwardness(&outline, facing);
    let near = match facing {
        Facing::Left => Side::Left,
        Facing::Right => Side::Right,
    };
    // The pupil: the darkest blob near its prior.
    let nose_len = found
        .get(&mid(Midline::Nasion))
        .map_or(cfg.nose_up * h, |(n, _)| prn_y as f64 - n)
        .max(1.0);
    let pupil_id = LandmarkId::Lateral(near, Lateral::Pupil);
    let pupil_prior = sim.apply(prior.get(pupil_id));
    let gray = Plane::luma(img);
    let s = (cfg.iris_sigma * nose_len).max(0.7);
    let reach = cfg.eye_reach * nose_len;
    let resp = gray.dark_blobs(
        s,
        SURROUND_RATIO,
        (
            pupil_prior.x - reach,
            pupil_prior.y - reach,
            pupil_prior.x + reach,
            pupil_prior.y + reach,
        ),
    );
    let mut best: Option<(f64, PixelPoint)> = None;
    let steps = 24;
    for i in 0..=steps {
        for j in 0..=steps {
            let p = PixelPoint::new(
                pupil_prior.x + reach * (2.0 * i as f64 / steps as f64 - 1.0),
                pupil_prior.y + reach * (2.0 * j as f64 / steps as f64 - 1.0),
            );
            // Only inside the head, clear of its outline (where the background's contrast
            // makes a stronger "blob" than any eye), pulled towards the prior.
            let row = (p.y.max(0.0) as usize).min(raw.len() - 1);
            let inside = match (raw[row], facing) {
                (Some(o), Facing::Left) => p.x > -o + 3.0 * s,
                (Some(o), Facing::Right) => p.x < o - 3.0 * s,
                (None, _) => false,
            };
            if !inside {
                continue;
            }
            let d = p.distance(pupil_prior) / reach;
            let r = f64::from(resp.sample(p.x, p.y)) * (-0.5 * d * d).exp();
            if best.is_none_or(|(b, _)| r > b) {
                best = Some((r, p));
            }
        }
    }
    let (pupil_at, pupil_conf) = match manual.get(&pupil_id) {
        Some(p) => (*p, 1.0),
        None => match (cfg.pupil, best) {
            (SidePupil::DarkBlob, Some((r, p))) if r > 0.0 => (p, r / (r + cfg.blob_half)),
            _ => (pupil_prior, cfg.prior_confidence),
        },
    };
    points.insert(pupil_id, (pupil_at, pupil_conf));
    let eye_parts = [
        Lateral::Exocanthion,
        Lateral::PalpebraleSuperius,
        Lateral::PalpebraleInferius,
    ];
    let mut out = BTreeMap::new();
    for id in LandmarkId::all() {
        let visible = match id {
            LandmarkId::Midline(_) => true,
            LandmarkId::Lateral(side, l) => {
                side == near && !matches!(l, Lateral::Endocanthion | Lateral::Zygion)
            }
        };
        if !visible {
            out.insert(id, Finding::Hidden);
            continue;
        }
        let (position, confidence) = if let Some(p) = manual.get(&id) {
            (*p, 1.0)
        } else if let Some(pc) = points.get(&id) {
            *pc
        } else if let LandmarkId::Lateral(_, l) = id {
            if eye_parts.contains(&l) {
                let (a, b) = (sim.apply(prior.get(id)), pupil_prior);
                (
                    PixelPoint::new(a.x - b.x + pupil_at.x, a.y - b.y + pupil_at.y),
                    pupil_conf * 0.8,
                )
            } else {
                (sim.apply(prior.get(id)), cfg.prior_confidence)
            }
        } else {
            (sim.apply(prior.get(id)), cfg.prior_confidence)
        };
        out.insert(
            id,
            Finding::Seen {
                position,
                confidence: confidence
                    * plausibility
                    * rival
                    * ambiguity.get(&id).copied().unwrap_or(1.0),
            },
        );
    }
    Ok(ViewDetection {
        points: out,
        facing: Some(facing),
        warnings,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A head-like disc on a backdrop mottled between two colours (as a textured
    /// studio backdrop is), in the disc's own third colour.
    fn disc_on_mottled_backdrop() -> RgbImage {
        RgbImage::from_fn(200, 240, |x, y| {
            let (dx, dy) = (x as f64 - 100.0, y as f64 - 150.0);
            if dx.hypot(dy) < 60.0 {
                return image::Rgb([200, 150, 120]);
            }
            // A deterministic mottle in 8-pixel cells between dark green and light grey.
            let cell = ((x / 8) * 7 + (y / 8) * 13) % 11;
            let t = cell as f64 / 10.0;
            let mix = |a: f64, b: f64| (a + t * (b - a)) as u8;
            image::Rgb([mix(60.0, 190.0), mix(90.0, 195.0), mix(60.0, 185.0)])
        })
    }

    #[test]
    fn the_backdrop_distances_made_by_rows_and_columns_are_the_pixels_own_bit_for_bit() {
        // The sample's profile and the mottled disc, each with the backdrop's segment
        // model on and off: every pixel as `pixel_distance` gives it alone.
        let side = crate::photo::load_photo(&crate::sample::sample_dir().join("side.png")).unwrap();
        let cfg = ProfileConfig::default();
        for img in [side, disc_on_mottled_backdrop()] {
            let fitted = BackgroundModel::fit(&img, BackdropBorder::Whole, &cfg);
            let segment = BackgroundModel {
                span: (-40.0, 55.0),
                axis: [0.6, 0.0, 0.8],
                ..fitted
            };
            let smooth = BackgroundModel {
                span: (f64::INFINITY, f64::INFINITY),
                ..fitted
            };
            for bg in [segment, smooth] {
                let all = bg.distances(&img);
                let (w, h) = (img.width() as usize, img.height() as usize);
                assert_eq!(all.len(), w * h);
                for y in 0..h {
                    for x in 0..w {
                        let one = bg.pixel_distance(&img, x, y) as f32;
                        assert_eq!(all[y * w + x].to_bits(), one.to_bits(), "({x}, {y})");
                    }
                }
            }
        }
    }

    #[test]
    fn a_disc_on_a_mottled_two_colour_backdrop_is_segmented_whole() {
        let img = disc_on_mottled_backdrop();
        let (o, _, _) = silhouette(&img, BackdropBorder::Whole, &ProfileConfig::default());
        // Row 150 crosses the disc's centre: its edges are at 40 and 160.
        let (l, r) = (o.left[150].unwrap(), o.right[150].unwrap());
        assert!((l - 40.0).abs() < 2.0 && (r - 160.0).abs() < 2.0, "{l} {r}");
        // Above the disc only backdrop: no outline at all, the mottle is not a head.
        assert!(o.left[50].is_none(), "{:?}", o.left[50]);
        let disc = std::f64::consts::PI * 60.0 * 60.0;
        assert!((o.area as f64 - disc).abs() < 0.05 * disc, "{}", o.area);
    }

    /// A large head facing left on a lilac backdrop that grows greyer upwards: dark hair
    /// runs off the top behind its middle and off the back edge (over two fifths of the
    /// border), the light face below it reaches to column 45 on row 150.
    fn head_running_off_the_top_and_back() -> RgbImage {
        RgbImage::from_fn(200, 240, |x, y| {
            let (fx, fy) = (f64::from(x), f64::from(y));
            let hair = ((fx - 185.0) / 95.0).powi(2) + ((fy - 60.0) / 140.0).powi(2) < 1.0;
            let face = ((fx - 105.0) / 60.0).powi(2) + ((fy - 150.0) / 70.0).powi(2) < 1.0;
            let t = fy / 239.0;
            let mix = |a: f64, b: f64| a + t * (b - a);
            let colour = if face {
                [205.0, 170.0, 150.0]
            } else if hair {
                [70.0, 50.0, 40.0]
            } else {
                [mix(150.0, 150.0), mix(155.0, 125.0), mix(165.0, 175.0)]
            };
            // A camera's few grey levels of noise (deterministic).
            let mut k = 0u32;
            image::Rgb(colour.map(|v| {
                k += 1;
                let n = (x * 7919 + y * 104_729 + k * 15_485_863) % 5;
                (v + f64::from(n) - 2.0) as u8
            }))
        })
    }

    #[test]
    fn a_head_covering_much_of_the_border_is_segmented_from_the_backdrop_ahead_of_it() {
        let img = head_running_off_the_top_and_back();
        let cfg = ProfileConfig::default();
        let (o, _, _) = silhouette(&img, BackdropBorder::Ahead(Facing::Left), &cfg);
        // Row 150: the face's front; row 60: the hair's.
        let (face, hair) = (o.left[150].unwrap(), o.left[60].unwrap());
        assert!((face - 45.0).abs() < 2.0, "{face}");
        assert!((hair - 90.0).abs() < 2.0, "{hair}");
        // From the whole border, over two fifths of it hair, the hair is taken for
        // backdrop: nothing of the head's outline is left at the hair's edge.
        let (whole, _, _) = silhouette(&img, BackdropBorder::Whole, &cfg);
        assert!(
            whole.left[60].is_none_or(|x| (x - 90.0).abs() > 10.0),
            "{:?}",
            whole.left[60]
        );
    }

    #[test]
    fn a_head_running_off_the_border_shows_as_a_large_share_of_it_and_a_clear_one_does_not() {
        let cfg = ProfileConfig::default();
        // Hair on over two fifths of the border: the backdrop ahead of the face explains
        // none of it.
        let on = head_on_border(&head_running_off_the_top_and_back(), Facing::Left, &cfg);
        assert!(on > 0.3 && on < 0.6, "{on}");
        // A disc clear of the border on a mottled backdrop: the backdrop explains it all.
        let clear = head_on_border(&disc_on_mottled_backdrop(), Facing::Left, &cfg);
        assert!(clear < 0.02, "{clear}");
        assert!(on > cfg.head_on_border && clear < cfg.head_on_border);
    }

    #[test]
    fn a_face_coloured_like_the_middle_of_a_gradient_backdrop_is_not_taken_for_backdrop() {
        // The backdrop runs from a light pink on the left to a dark brown on the right;
        // the disc on the left has the brown-pink of the backdrop's right half, so it lies
        // on the segment between the border's colours but far from the backdrop beside it.
        // A camera's few grey levels of noise on each channel (deterministic): without it
        // the rounding of a noise-free gradient falls along the colour axis and looks like
        // a mottle the segment explains.
        let colour = |x: f64| {
            let t = x / 199.0;
            [230.0 - 110.0 * t, 200.0 - 120.0 * t, 190.0 - 130.0 * t]
        };
        let noisy = |c: [f64; 3], x: u32, y: u32| {
            let mut k = 0u32;
            c.map(|v| {
                k += 1;
                let n = (x * 7919 + y * 104_729 + k * 15_485_863) % 5;
                (v + f64::from(n) - 2.0) as u8
            })
        };
        let disc = colour(170.0);
        let img = RgbImage::from_fn(200, 240, |x, y| {
            let (dx, dy) = (x as f64 - 70.0, y as f64 - 150.0);
            if dx.hypot(dy) < 45.0 {
                image::Rgb(noisy(disc, x, y))
            } else {
                image::Rgb(noisy(colour(x as f64), x, y))
            }
        });
        let (o, _, _) = silhouette(&img, BackdropBorder::Whole, &ProfileConfig::default());
        let (l, r) = (o.left[150].unwrap(), o.right[150].unwrap());
        assert!((l - 25.0).abs() < 2.0 && (r - 115.0).abs() < 2.0, "{l} {r}");
        // Within 10%: the noise widens the smoothing, and the blur a pixel-wide ring.
        let area = std::f64::consts::PI * 45.0 * 45.0;
        assert!((o.area as f64 - area).abs() < 0.1 * area, "{}", o.area);
    }

    /// The generic face's side prior, facing left.
    fn side_prior() -> ShapePrior {
        let generic = crate::model::generic::bundled_generic().unwrap();
        ShapePrior::new(&generic, View::Side, Facing::Left)
    }

    /// The row of each midline point for a nose of `nose` rows ending at row `prn`, the
    /// face below the nose tip `ratio` times as tall as that nose predicts.
    fn prior_rows(
        prior: &ShapePrior,
        prn: usize,
        nose: f64,
        ratio: f64,
    ) -> impl Fn(Midline) -> usize + '_ {
        let my = |m| prior.get(LandmarkId::Midline(m)).1;
        let s = ratio * nose / (my(Midline::Pronasale) - my(Midline::Nasion));
        move |m| (prn as f64 + s * (my(m) - my(Midline::Pronasale))).round() as usize
    }

    /// A profile of `len` rows: Gaussian bumps (row, amplitude; negative is a hollow) of
    /// width `sigma` rows.
    fn bumps(feats: &[(usize, f64)], sigma: f64, len: usize) -> Vec<Option<f64>> {
        (0..len)
            .map(|y| {
                let v: f64 = feats
                    .iter()
                    .map(|(r, a)| a * (-0.5 * ((y as f64 - *r as f64) / sigma).powi(2)).exp())
                    .sum();
                Some(v)
            })
            .collect()
    }

    #[test]
    fn a_long_chin_is_the_pogonion_and_a_bump_on_the_throat_below_it_is_not() {
        let prior = side_prior();
        let (prn, nose) = (100usize, 100.0);
        // The lower face is 1.4 of what the nose predicts; below the chin the outline
        // recedes by 0.6 of the nose to the throat, which has a bump of its own.
        let row = prior_rows(&prior, prn, nose, 1.4);
        let pog = row(Midline::Pogonion);
        let sulcus = (row(Midline::LabraleInferius) + pog) / 2;
        let feats = [
            (row(Midline::Subnasale), -4.0),
            (row(Midline::LabraleSuperius), 4.0),
            (row(Midline::Stomion), -4.0),
            (row(Midline::LabraleInferius), 4.0),
            (sulcus, -6.0),
            (pog, 8.0),
            (pog + 70, 6.0),
        ];
        let o: Vec<Option<f64>> = bumps(&feats, 5.0, 500)
            .into_iter()
            .enumerate()
            .map(|(y, v)| {
                // The chin's underside: a smooth step back over ~20 rows below the chin.
                let t = ((y as f64 - pog as f64 - 8.0) / 20.0).clamp(0.0, 1.0);
                v.map(|v| v - 60.0 * t * t * (3.0 - 2.0 * t))
            })
            .collect();
        let cfg = ProfileConfig::default();
        assert!(chin_front(&o, prn, nose, 1.0, &cfg).is_some_and(|f| f.abs_diff(pog) <= 3));
        let chain = lower_chain(&o, prn, nose, 1.0, &prior, &cfg);
        for (m, r, c, _) in &chain {
            assert!(r.abs_diff(row(*m)) <= 2, "{m:?}: {r} vs {}", row(*m));
            assert!(*c > cfg.prior_confidence, "{m:?}: {c}");
        }
        assert_eq!(chain.len(), 5);
    }

    #[test]
    fn the_lower_chain_keeps_its_order_when_a_lip_is_too_weak_to_show() {
        let prior = side_prior();
        let (prn, nose) = (100usize, 100.0);
        let row = prior_rows(&prior, prn, nose, 1.0);
        // A profile with a hollow at the subnasale and the stomion and a bump at the
        // upper lip and the chin, but no lower-lip bump; a curve falling away elsewhere.
        let feats = [
            (row(Midline::Subnasale), -6.0),
            (row(Midline::LabraleSuperius), 6.0),
            (row(Midline::Stomion), -6.0),
            (row(Midline::Pogonion), 8.0),
        ];
        let o = bumps(&feats, 6.0, 400);
        let cfg = ProfileConfig::default();
        let chain = lower_chain(&o, prn, nose, 1.0, &prior, &cfg);
        let got: BTreeMap<Midline, (usize, f64)> =
            chain.iter().map(|(m, r, c, _)| (*m, (*r, *c))).collect();
        for m in [
            Midline::Subnasale,
            Midline::LabraleSuperius,
            Midline::Stomion,
            Midline::Pogonion,
        ] {
            let (r, c) = got[&m];
            assert!(r.abs_diff(row(m)) <= 1, "{m:?}: {r} vs {}", row(m));
            assert!(c > cfg.prior_confidence, "{m:?}: {c}");
        }
        // The missing lower lip sits between the stomion and the chin at prior confidence.
        let (r, c) = got[&Midline::LabraleInferius];
        assert!(
            r > got[&Midline::Stomion].0 && r < got[&Midline::Pogonion].0,
            "{r}"
        );
        assert_eq!(c, cfg.prior_confidence);
    }

    #[test]
    fn a_short_lower_face_under_a_long_nose_keeps_its_chain_in_place() {
        let prior = side_prior();
        let (prn, nose) = (100usize, 100.0);
        // The lower face is 0.6 of what the nose predicts, and the labiomental sulcus is
        // the deepest hollow: unscaled, the lips' priors fall on the sulcus and the chin.
        let row = prior_rows(&prior, prn, nose, 0.6);
        let sulcus = (row(Midline::LabraleInferius) + row(Midline::Pogonion)) / 2;
        let feats = [
            (row(Midline::Subnasale), -4.0),
            (row(Midline::LabraleSuperius), 5.0),
            (row(Midline::Stomion), -4.0),
            (row(Midline::LabraleInferius), 5.0),
            (sulcus, -10.0),
            (row(Midline::Pogonion), 8.0),
        ];
        let o = bumps(&feats, 4.0, 400);
        let cfg = ProfileConfig::default();
        let chain = lower_chain(&o, prn, nose, 1.0, &prior, &cfg);
        for (m, r, c, _) in &chain {
            assert!(r.abs_diff(row(*m)) <= 1, "{m:?}: {r} vs {}", row(*m));
            assert!(*c > cfg.prior_confidence, "{m:?}: {c}");
        }
        assert_eq!(chain.len(), 5);
    }

    #[test]
    fn a_walk_finds_the_next_hollow() {
        let o: Vec<Option<f64>> = (0..50).map(|y| Some(((y as f64) - 20.0).abs())).collect();
        // From row 0 going down, the curve falls to 0 at row 20, then rises.
        let (y, d) = walk(&o, 0, 1, Extremum::Hollow, 1.0, 50).unwrap();
        assert_eq!(y, 20);
        assert!((d - 20.0).abs() < 1e-9);
    }

    #[test]
    fn a_plain_image_has_no_profile() {
        let img = RgbImage::from_pixel(300, 400, image::Rgb([120, 130, 140]));
        let generic = crate::model::generic::bundled_generic().unwrap();
        let err = detect_side(
            &img,
            Path::new("wall.png"),
            &BTreeMap::new(),
            &generic,
            &ProfileConfig::default(),
        )
        .unwrap_err()
        .to_string();
        assert_eq!(err, "no face found in wall.png");
    }

    /// A foreground plane of a chin: a face filling x >= 50 above row 100, its lower
    /// contour a quarter circle from the chin's front (50, 60) round to (90, 100), the
    /// underside level from there back to a neck at x >= 140 reaching the bottom.
    fn chin_plane() -> Foreground {
        chin_plane_with_neck(0.0)
    }

    /// [`chin_plane`] with the neck's front receding `lean` columns per row below the jaw
    /// (0: upright), so that walking back under the chin runs down the neck's front.
    fn chin_plane_with_neck(lean: f64) -> Foreground {
        let mut dist = Plane::filled(200, 200, 0.0);
        for y in 0..200usize {
            for x in 0..200usize {
                let (fx, fy) = (x as f64 + 0.5, y as f64 + 0.5);
                let face = fx >= 50.0
                    && (fy < 60.0
                        || (fx >= 90.0 && fy < 100.0)
                        || (fx - 90.0).hypot(fy - 60.0) < 40.0);
                let neck = fx >= 140.0 + lean * (fy - 100.0).max(0.0);
                if face || neck {
                    dist.set(x, y, 100.0);
                }
            }
        }
        Foreground { dist, thr: 50.0 }
    }

    /// [`menton_corner`] from a pogonion at (`x`, 60), reaching 100 rows, with a flat
    /// underside (1 row per column) and the neck's front beyond `neck_slope` rows.
    fn corner(fg: &Foreground, x: f64, facing: Facing, neck_slope: f64) -> (PixelPoint, f64) {
        menton_corner(fg, PixelPoint::new(x, 60.0), facing, 100, (1.0, neck_slope)).unwrap()
    }

    #[test]
    fn the_menton_is_the_corner_where_the_chin_turns_under() {
        let fg = chin_plane();
        let (p, depth) = corner(&fg, 50.0, Facing::Left, 2.0);
        // Farthest below the chord from the chin's front to the last column before the
        // neck (139.5, 100): on the arc, where its normal is perpendicular to the chord.
        let (cx, cy) = (89.5f64, 40.0f64);
        let len = cx.hypot(cy);
        let (ex, ey) = (90.0 - 40.0 * cy / len, 60.0 + 40.0 * cx / len);
        assert!(
            (p.x - ex).abs() < 3.0 && (p.y - ey).abs() < 3.0,
            "{p:?} vs ({ex:.1}, {ey:.1})"
        );
        assert!(depth > 5.0, "{depth}");
    }

    #[test]
    fn the_menton_chord_stops_where_the_contour_turns_down_a_receding_neck() {
        // The neck's front recedes a quarter column per row: past the underside each
        // column meets it four rows lower, a contour that would lead the chord down the
        // neck and the corner up onto the chin's front.
        let fg = chin_plane_with_neck(0.25);
        let (p, _) = corner(&fg, 50.0, Facing::Left, 2.0);
        let (q, _) = corner(&chin_plane(), 50.0, Facing::Left, 2.0);
        assert!(p.distance(q) < 2.0, "{p:?} vs upright neck {q:?}");
        // With no limit on the fall the chord follows the neck and the corner moves.
        let (r, _) = corner(&fg, 50.0, Facing::Left, f64::INFINITY);
        assert!(r.distance(q) > 5.0, "{r:?} vs {q:?}");
    }

    #[test]
    fn a_chin_mirrored_for_the_other_facing_gives_the_mirrored_menton() {
        let fg = chin_plane();
        let mut mirrored = Plane::filled(200, 200, 0.0);
        for y in 0..200 {
            for x in 0..200 {
                mirrored.set(199 - x, y, fg.dist.at(x as i64, y as i64));
            }
        }
        let fg2 = Foreground {
            dist: mirrored,
            thr: fg.thr,
        };
        let (a, _) = corner(&fg, 50.0, Facing::Left, 2.0);
        // Column 149 of the mirror is column 50 of the original.
        let (b, _) = corner(&fg2, 149.99, Facing::Right, 2.0);
        assert!(
            (a.x - (200.0 - b.x)).abs() < 1.5 && (a.y - b.y).abs() < 1.5,
            "{a:?} {b:?}"
        );
    }
    /// A mottle between two colours as in [`disc_on_mottled_backdrop`], its shade at
    /// `t` (0..1) of the way between them.
    fn mottle_colour(t: f64) -> [f64; 3] {
        let mix = |a: f64, b: f64| a + t * (b - a);
        [mix(60.0, 190.0), mix(90.0, 195.0), mix(60.0, 185.0)]
    }

    #[test]
    fn a_patch_of_the_mottle_a_little_darker_than_the_border_shows_does_not_join_the_head() {
        // The border's cells span shades 0.1 to 0.9; a patch touching the disc's left side
        // is shade 0.0, a tenth of the range darker than any border pixel.
        let img = RgbImage::from_fn(200, 240, |x, y| {
            let (dx, dy) = (x as f64 - 100.0, y as f64 - 150.0);
            if dx.hypot(dy) < 60.0 {
                return image::Rgb([200, 150, 120]);
            }
            let t = if (20..45).contains(&x) && (140..160).contains(&y) {
                0.0
            } else {
                0.1 + 0.8 * f64::from(((x / 8) * 7 + (y / 8) * 13) % 11) / 10.0
            };
            image::Rgb(mottle_colour(t).map(|v| v as u8))
        });
        let cfg = ProfileConfig::default();
        let (o, _, _) = silhouette(&img, BackdropBorder::Whole, &cfg);
        let l = o.left[150].unwrap();
        assert!((l - 40.0).abs() < 2.0, "{l}");
        // Without the margin the patch is the head's and the outline juts out to it.
        let tight = ProfileConfig {
            span_margin: 0.0,
            ..cfg
        };
        let (o, _, _) = silhouette(&img, BackdropBorder::Whole, &tight);
        let l = o.left[150].unwrap();
        assert!(l < 25.0, "{l}");
    }

    #[test]
    fn a_disc_a_few_levels_off_a_clean_mottles_colours_is_still_segmented() {
        // The mottle's mid shade moved 8 levels across its colour axis (towards red, away
        // from green): as close as some skin tones come to a mottled backdrop.
        let mid = mottle_colour(0.5);
        let disc = [mid[0] + 6.0, mid[1] - 5.0, mid[2]].map(|v| v as u8);
        let img = RgbImage::from_fn(200, 240, |x, y| {
            let (dx, dy) = (x as f64 - 100.0, y as f64 - 150.0);
            if dx.hypot(dy) < 60.0 {
                return image::Rgb(disc);
            }
            let t = f64::from(((x / 8) * 7 + (y / 8) * 13) % 11) / 10.0;
            image::Rgb(mottle_colour(t).map(|v| v as u8))
        });
        let (o, _, _) = silhouette(&img, BackdropBorder::Whole, &ProfileConfig::default());
        let (l, r) = (o.left[150].unwrap(), o.right[150].unwrap());
        assert!((l - 40.0).abs() < 2.0 && (r - 160.0).abs() < 2.0, "{l} {r}");
    }

    /// One row of a step from 0 to `contrast` at x = `at`, blurred by a Gaussian of
    /// `sigma` (the logistic approximation of its integral).
    fn blurred_step(n: usize, at: f64, sigma: f64, contrast: f32) -> Vec<f32> {
        (0..n)
            .map(|i| {
                let z = (i as f64 + 0.5 - at) / sigma;
                contrast / (1.0 + (-1.702 * z).exp()) as f32
            })
            .collect()
    }

    #[test]
    fn the_outline_sits_where_the_blurred_step_was_whatever_the_threshold() {
        let row = blurred_step(100, 50.3, 1.5, 80.0);
        for thr in [6.0f32, 12.0, 30.0] {
            let xf = row.iter().position(|v| *v >= thr).unwrap();
            let x = edge_at(&row, xf - 1, xf, 4, 0.5);
            assert!((x - 50.3).abs() < 0.1, "threshold {thr}: {x}");
        }
        // The same edge met from the other side (a right-hand outline).
        let mirrored: Vec<f32> = row.iter().rev().copied().collect();
        let xf = mirrored.iter().rposition(|v| *v >= 6.0).unwrap();
        let x = edge_at(&mirrored, xf + 1, xf, 4, 0.5);
        assert!((x - (100.0 - 50.3)).abs() < 0.1, "{x}");
    }
    #[test]
    fn every_hollow_up_the_dorsum_is_offered_as_a_nasion_the_brow_tests_first() {
        // Nose tip at row 200; a dorsal hump makes a hollow at 170 with a bump at 160 that
        // rises enough to pass the brow test; the true nasion at 100 has the brow at 70.
        let knots = [
            (0.0, 40.0),
            (70.0, 75.0),
            (100.0, 60.0),
            (160.0, 84.0),
            (170.0, 80.0),
            (200.0, 100.0),
            (240.0, 60.0),
        ];
        let o: Vec<Option<f64>> = (0..240)
            .map(|y| {
                let y = f64::from(y);
                let k = knots.windows(2).find(|w| y >= w[0].0 && y <= w[1].0)?;
                let t = (y - k[0].0) / (k[1].0 - k[0].0);
                Some(k[0].1 + t * (k[1].1 - k[0].1))
            })
            .collect();
        let cfg = ProfileConfig::default();
        let hollows = hollows_above_tip(&o, 200, 1.0, o.len(), &cfg);
        let first = brow_tested(&hollows, &o, 200, &cfg).unwrap();
        assert_eq!(first.0, 170);
        let rows: Vec<usize> = nasion_options(&o, 200, 1.0, o.len(), &cfg)
            .iter()
            .map(|n| n.0)
            .collect();
        assert_eq!(rows[0], 170);
        assert!(rows.contains(&100), "{rows:?}");
    }
    #[test]
    fn the_deepest_point_between_two_bumps_is_the_hollow_whatever_its_row() {
        // A nose tip at row 10 (value 30) falling steeply along the columella to a hollow at
        // row 24 (value 2), then the upper lip rising slowly to its bump at row 40 (value 12).
        let o: Vec<Option<f64>> = (0..50)
            .map(|y| {
                let y = f64::from(y);
                Some(if y <= 24.0 {
                    30.0 - 2.0 * (y - 10.0).max(0.0)
                } else {
                    2.0 + 10.0 * ((y - 24.0) / 16.0).min(1.0)
                })
            })
            .collect();
        assert_eq!(deepest_between(&o, 10, 40), Some((24, 10.0)));
        // No row between lies below both ends: no hollow.
        let rising: Vec<Option<f64>> = (0..50).map(|y| Some(f64::from(y))).collect();
        assert_eq!(deepest_between(&rising, 10, 40), None);
    }

    #[test]
    fn hair_on_a_seventh_of_the_border_does_not_raise_the_backdrops_spread() {
        // 860 backdrop pixels spread evenly over 0..5 levels, 140 of hair 100 levels off:
        // the plain 90% quantile is hair.
        let mut border: Vec<f64> = (0..860).map(|i| f64::from(i) * 5.0 / 860.0).collect();
        border.extend(std::iter::repeat_n(100.0, 140));
        let spread = backdrop_spread(&mut border, 2.0);
        assert!((spread - 4.5).abs() < 0.1, "{spread}");
    }

    #[test]
    fn a_flat_backdrops_spread_stays_zero_with_a_head_on_its_border() {
        let mut border = vec![0.0; 900];
        border.extend(std::iter::repeat_n(80.0, 100));
        assert_eq!(backdrop_spread(&mut border, 2.0), 0.0);
    }

    #[test]
    fn a_grainy_backdrop_keeps_its_whole_spread() {
        // Every pixel backdrop (0..12 levels, median 6): nothing is left out, so the
        // spread is the plain 90% quantile.
        let mut border: Vec<f64> = (0..1000).map(|i| f64::from(i) * 12.0 / 1000.0).collect();
        let spread = backdrop_spread(&mut border, 2.0);
        assert!((spread - 10.8).abs() < 0.05, "{spread}");
    }

    #[test]
    fn a_photo_whose_first_segmentation_loses_the_face_is_read_again_at_the_retry_floor() {
        // The bundled sample's side photo at working size (800 px long side), segmented
        // first with a floor no colour distance reaches, so that no head is found.
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("data/samples/s001/side.png");
        let img = crate::photo::load_photo(&path).unwrap();
        let (small, factor) = super::super::working_copy(&img, 800);
        let generic = crate::model::generic::bundled_generic().unwrap();
        let cfg = ProfileConfig {
            min_contrast: 450.0,
            retry_contrast: 6.0,
            ..ProfileConfig::default()
        };
        let d = detect_side(&small, &path, &BTreeMap::new(), &generic, &cfg).unwrap();
        let Some(Finding::Seen { position, .. }) =
            d.points.get(&LandmarkId::Midline(Midline::Pronasale))
        else {
            panic!("no pronasale");
        };
        // The truth's nose tip, at working size.
        let truth: serde_json::Value = serde_json::from_str(
            &std::fs::read_to_string(path.with_file_name("truth.json")).unwrap(),
        )
        .unwrap();
        let tip = &truth["points"]["pronasale"]["side"];
        let (tx, ty) = (
            tip["x"].as_f64().unwrap() / factor,
            tip["y"].as_f64().unwrap() / factor,
        );
        assert!(
            (position.x - tx).hypot(position.y - ty) < 4.0,
            "{position:?} vs ({tx:.1}, {ty:.1})"
        );
        // Without the retry there is no head at all.
        let no_retry = ProfileConfig {
            retry_below: 0.0,
            ..cfg
        };
        assert!(detect_side(&small, &path, &BTreeMap::new(), &generic, &no_retry).is_err());
    }
}
