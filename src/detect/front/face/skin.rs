//! The skin colour model learnt per photo from the centre of the face box: a Gaussian in
//! (Y, Cr, Cb) rather than fixed colour ranges, so it follows the person, the light and the
//! camera, and degrades to a luminance model on grey photos.

use super::{FaceBox, FaceConfig};
use crate::detect::plane::{ycrcb, Plane, Window};
use crate::error::Result;
use image::RgbImage;

/// The central part of a face box the skin statistics are learnt from, as box fractions
/// (x0, y0, x1, y1): the cheeks and nose between the eyes and the mouth, which are skin
/// on nearly every face (no hair, brows, eyes or lips, rarely a beard).
pub(super) const SKIN_SAMPLE: (f64, f64, f64, f64) = (0.25, 0.5, 0.75, 0.68);

/// Smallest chroma standard deviation assumed (8-bit units): grey photos and flat
/// renders have almost none, and a zero would make every other pixel infinitely far.
pub(super) const MIN_CHROMA_STD: f64 = 2.0;
/// Smallest luminance standard deviation assumed (8-bit units), for the same reason.
pub(super) const MIN_LUMA_STD: f64 = 6.0;

/// The blur (reduced pixels) the skin mask's reduced copy is left to do: a binary map's
/// edges are of full height, and the ~3% error of enlarging a field blurred by 2 pixels
/// (see [`crate::detect::plane::COARSE_SIGMA`]) is far below the mask changes the detectors
/// measure (`mask_half`, 0.3); at 4 the mask's usual blur would not be reduced at all.
/// Classifying 2 x 2 blocks moves the mask's edges by at most a pixel.
pub(super) const MASK_COARSE_SIGMA: f64 = 2.0;

/// A per-photo skin colour model: a Gaussian in (Y, Cr, Cb) with diagonal covariance.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SkinModel {
    mean: [f64; 3],
    std: [f64; 3],
    limit: f64,
}

impl SkinModel {
    /// Learns the model from the centre of `face`.
    pub fn learn(img: &RgbImage, face: &FaceBox, cfg: &FaceConfig) -> SkinModel {
        let (x0, y0) = face.at(SKIN_SAMPLE.0, SKIN_SAMPLE.1);
        let (x1, y1) = face.at(SKIN_SAMPLE.2, SKIN_SAMPLE.3);
        let mut samples = Vec::new();
        for y in (y0.max(0.0) as u32)..(y1.min(f64::from(img.height())) as u32) {
            for x in (x0.max(0.0) as u32)..(x1.min(f64::from(img.width())) as u32) {
                samples.push(ycrcb(img.get_pixel(x, y).0));
            }
        }
        let n = samples.len().max(1) as f64;
        let mut mean = [0.0; 3];
        for s in &samples {
            for c in 0..3 {
                mean[c] += f64::from(s[c]) / n;
            }
        }
        let mut var = [0.0; 3];
        for s in &samples {
            for c in 0..3 {
                var[c] += (f64::from(s[c]) - mean[c]).powi(2) / n;
            }
        }
        let std = [
            var[0].sqrt().max(MIN_LUMA_STD) * cfg.skin_luma_slack,
            var[1].sqrt().max(MIN_CHROMA_STD),
            var[2].sqrt().max(MIN_CHROMA_STD),
        ];
        SkinModel {
            mean,
            std,
            limit: cfg.skin_distance,
        }
    }

    /// The skin's mean Cr (redness), 8-bit units.
    pub fn mean_cr(&self) -> f64 {
        self.mean[1]
    }

    /// The skin's mean luma.
    pub fn mean_luma(&self) -> f64 {
        self.mean[0]
    }

    /// Normalised distance of a pixel from the skin colour (1 = at the skin limit).
    pub fn distance(&self, p: [u8; 3]) -> f64 {
        let v = ycrcb(p);
        let d2: f64 = (0..3)
            .map(|c| ((f64::from(v[c]) - self.mean[c]) / self.std[c]).powi(2))
            .sum();
        d2.sqrt() / self.limit
    }

    /// A plane of 1 for skin and 0 for not-skin over the part [x0, x1) x [y0, y1) of the
    /// image, smoothed by `sigma` pixels to close small gaps (pores, highlights).
    ///
    /// # Errors
    /// [`Plane::blurred`]'s.
    pub fn mask(&self, img: &RgbImage, sigma: f64, area: (f64, f64, f64, f64)) -> Result<Window> {
        let (w, h) = (img.width() as usize, img.height() as usize);
        // The area clipped to the image, at least one pixel (as `Plane::window` does).
        let x0 = (area.0.floor().max(0.0) as usize).min(w.saturating_sub(1));
        let y0 = (area.1.floor().max(0.0) as usize).min(h.saturating_sub(1));
        let x1 = (area.2.ceil().max(0.0) as usize).clamp(x0 + 1, w.max(1));
        let y1 = (area.3.ceil().max(0.0) as usize).clamp(y0 + 1, h.max(1));
        // The mask's blur is wide for its detail (a binary map): the pixels are classified
        // on a copy reduced by a whole factor ([`MASK_COARSE_SIGMA`]), blurred by
        // what is left there and enlarged back, which costs a k-th squared of the
        // full-size classification and blur. Classifying a block's mean colour differs from
        // averaging its pixels' classes only in blocks the skin's edge crosses, a pixel or
        // two that the blur spreads over ten.
        let k = crate::detect::plane::wide_factor(sigma, MASK_COARSE_SIGMA);
        let (cw, ch) = ((x1 - x0) / k, (y1 - y0) / k);
        if k >= 2 && cw >= 2 && ch >= 2 {
            let part = (x0 as u32, y0 as u32, (cw * k) as u32, (ch * k) as u32);
            let small = crate::detect::plane::shrink_part(img, part, cw as u32, ch as u32);
            let coarse = self.classified(&small, (0, 0, cw, ch));
            return Ok(Window {
                plane: coarse
                    .blurred(crate::detect::plane::coarse_rest(sigma, k))?
                    .enlarged(k),
                off: (x0 as f64, y0 as f64),
            });
        }
        Ok(Window {
            plane: self.classified(img, (x0, y0, x1, y1)).blurred(sigma)?,
            off: (x0 as f64, y0 as f64),
        })
    }

    /// 1 for skin and 0 for not-skin over the pixels [x0, x1) x [y0, y1) of `img` (inside
    /// it).
    pub(super) fn classified(
        &self,
        img: &RgbImage,
        (x0, y0, x1, y1): (usize, usize, usize, usize),
    ) -> Plane {
        let w = img.width() as usize;
        let mut win = Plane::filled(x1 - x0, y1 - y0, 0.0);
        if x1 > x0 && y1 > y0 && x1 <= w && y1 <= img.height() as usize {
            // In f32 with the scales folded in: this runs on every pixel around the face.
            let scale = |c: usize| (1.0 / (self.std[c] * self.limit)) as f32;
            let inv = [scale(0), scale(1), scale(2)];
            let mean = self.mean.map(|m| m as f32);
            let raw = img.as_raw();
            for (yy, row) in win.data.chunks_mut(x1 - x0).enumerate() {
                let start = ((y0 + yy) * w + x0) * 3;
                let src = &raw[start..start + (x1 - x0) * 3];
                for (d, p) in row.iter_mut().zip(src.chunks_exact(3)) {
                    let v = ycrcb([p[0], p[1], p[2]]);
                    let d2: f32 = (0..3).map(|c| ((v[c] - mean[c]) * inv[c]).powi(2)).sum();
                    *d = if d2 <= 1.0 { 1.0 } else { 0.0 };
                }
            }
        }
        win
    }
}
