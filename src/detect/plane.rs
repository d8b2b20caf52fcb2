//! A small single-channel float image ("plane") and the few filters the detectors share:
//! Gaussian blur, bilinear sampling, colour conversions. The detectors read planes in
//! plain Rust so that every step is deterministic, allocation-light and easy to test; the
//! blur and the reductions are OpenCV's vectorised filters, written straight into a
//! plane's buffer, and a blur OpenCV refuses is an error, not a slower substitute.

use crate::error::{Error, Result};
use image::RgbImage;

/// Widest Gaussian kernel half-width, in standard deviations: beyond 3 sigma the weights
/// are below 1% of the centre and do not change an 8-bit result.
const KERNEL_SIGMAS: f64 = 3.0;

/// The blur (pixels) a reduced copy's pixels are left to do in [`Plane::blurred_wide`]:
/// enlarging bilinearly a field blurred by `s` of its pixels errs by about `1/(8 s^2)` of
/// its features' amplitude (the interpolation error of a Gaussian's curvature), so 4
/// pixels keep it under 1%: the blob detectors read differences of Gaussians that are a
/// few percent of the grey range, and 2 pixels (3%) moved nostrils on the synthetic set.
pub const COARSE_SIGMA: f64 = 4.0;

/// The whole factor a blur of `sigma` pixels is done at on a reduced copy whose pixels are
/// left `coarse_sigma` of it to do (1: no reduction).
pub fn wide_factor(sigma: f64, coarse_sigma: f64) -> usize {
    (sigma / coarse_sigma).floor().max(1.0) as usize
}

/// The blur (reduced pixels) left to do on a copy area-reduced by `k` and enlarged back
/// bilinearly for a Gaussian of `sigma` (full pixels): the box and the triangle add
/// variances of about `k^2/12` and `k^2/6`.
pub fn coarse_rest(sigma: f64, k: usize) -> f64 {
    let kf = k as f64;
    (sigma * sigma - kf * kf / 4.0).max(0.0).sqrt() / kf
}

/// A single-channel image of `f32` values, row-major.
#[derive(Clone, Debug, PartialEq)]
pub struct Plane {
    /// Width in pixels.
    pub width: usize,
    /// Height in pixels.
    pub height: usize,
    /// Values, row by row.
    pub data: Vec<f32>,
}

impl Plane {
    /// A plane of `width` x `height` filled with `value`.
    pub fn filled(width: usize, height: usize, value: f32) -> Self {
        Self {
            width,
            height,
            data: vec![value; width * height],
        }
    }

    /// A plane computed pixel by pixel from an RGB image.
    pub fn from_rgb(img: &RgbImage, f: impl Fn([u8; 3]) -> f32) -> Self {
        let (w, h) = (img.width() as usize, img.height() as usize);
        // Whole pixels of the raw buffer: `pixels()` costs several times more per pixel.
        let data = img
            .as_raw()
            .chunks_exact(3)
            .map(|p| f([p[0], p[1], p[2]]))
            .collect();
        Self {
            width: w,
            height: h,
            data,
        }
    }

    /// Luma (Rec. 601), 0..255: [`luma`] of each pixel, `LUMA_BLOCK` pixels at a time
    /// through fixed-size arrays, which the compiler keeps in vector registers (the
    /// per-pixel expression, and so every value, is [`luma`]'s own): 0.93 -> 0.70 ms on
    /// a front's 788 x 801 crop, where the pixel-by-pixel loop was a twentieth of the
    /// front's time.
    pub fn luma(img: &RgbImage) -> Self {
        let raw = img.as_raw();
        let mut data = Vec::with_capacity(raw.len() / 3);
        let mut blocks = raw.chunks_exact(3 * LUMA_BLOCK);
        for b in &mut blocks {
            let mut out = [0f32; LUMA_BLOCK];
            for (i, o) in out.iter_mut().enumerate() {
                *o = luma([b[3 * i], b[3 * i + 1], b[3 * i + 2]]);
            }
            data.extend_from_slice(&out);
        }
        for p in blocks.remainder().chunks_exact(3) {
            data.push(luma([p[0], p[1], p[2]]));
        }
        Self {
            width: img.width() as usize,
            height: img.height() as usize,
            data,
        }
    }

    /// The value at integer pixel (x, y), clamped to the border.
    pub fn at(&self, x: i64, y: i64) -> f32 {
        let cx = x.clamp(0, self.width as i64 - 1) as usize;
        let cy = y.clamp(0, self.height as i64 - 1) as usize;
        self.data[cy * self.width + cx]
    }

    /// Sets integer pixel (x, y); ignored off the plane.
    pub fn set(&mut self, x: usize, y: usize, v: f32) {
        if x < self.width && y < self.height {
            self.data[y * self.width + x] = v;
        }
    }

    /// Bilinear sample at continuous coordinates (pixel centres at +0.5).
    pub fn sample(&self, x: f64, y: f64) -> f32 {
        let [v] = crate::numeric::bilinear(x, y, |col, row| [self.at(col, row)]);
        v
    }

    /// Separable Gaussian blur with standard deviation `sigma` pixels (no-op below 0.3 px),
    /// borders replicated: OpenCV's vectorised filter, with a kernel of +-3 sigma.
    ///
    /// # Errors
    /// [`Error::Blur`], naming the plane's size and `sigma`, when OpenCV refuses.
    pub fn blurred(&self, sigma: f64) -> Result<Plane> {
        if sigma < 0.3 {
            return Ok(self.clone());
        }
        self.blurred_cv(sigma).map_err(|e| Error::Blur {
            width: self.width,
            height: self.height,
            sigma,
            message: e.to_string(),
        })
    }

    fn blurred_cv(&self, sigma: f64) -> opencv::Result<Plane> {
        use opencv::core::{Mat, Size, BORDER_REPLICATE};
        let src = Mat::new_rows_cols_with_data(self.height as i32, self.width as i32, &self.data)?;
        let r = (sigma * KERNEL_SIGMAS).ceil() as i32;
        let data = written_into((self.width, self.height), |dst| {
            opencv::imgproc::gaussian_blur(
                &src,
                dst,
                Size::new(2 * r + 1, 2 * r + 1),
                sigma,
                sigma,
                BORDER_REPLICATE,
            )
        })?;
        Ok(Plane {
            width: self.width,
            height: self.height,
            data,
        })
    }

    /// A Gaussian blur of standard deviation `sigma` for wide kernels, computed on a copy
    /// reduced by a whole factor: a wide Gaussian passes nothing finer than a few sigma, so
    /// it loses little by working on a copy reduced so that a sigma spans [`COARSE_SIGMA`]
    /// of its pixels, at a cost that no longer grows with the kernel's width. The copy is
    /// the plane area-averaged by `k` (a box of `k`), blurred by the rest of `sigma`, and
    /// brought back to full size bilinearly (a triangle of `k`): the box and the triangle
    /// add variances of about `k^2/12` and `k^2/6`, so the blur at the coarse scale is
    /// taken smaller by those and the whole is a Gaussian of `sigma` to within the
    /// interpolation error.
    /// Below `2 * COARSE_SIGMA` there is nothing to gain, and it is [`Plane::blurred`].
    /// The fallback when OpenCV refuses the reduced copy is the exact blur.
    ///
    /// # Errors
    /// [`Plane::blurred`]'s, when the exact blur is refused too.
    pub fn blurred_wide(&self, sigma: f64) -> Result<Plane> {
        let k = wide_factor(sigma, COARSE_SIGMA);
        if k < 2 || self.width < 2 || self.height < 2 {
            return self.blurred(sigma);
        }
        self.blurred_coarse(sigma, k)
            .or_else(|_| self.blurred(sigma))
    }

    /// The plane enlarged `k` times bilinearly, pixel centres mapped onto each other (the
    /// inverse of an area reduction by `k`); the exact (slower) sampler when OpenCV
    /// refuses.
    pub fn enlarged(&self, k: usize) -> Plane {
        let cv = || -> opencv::Result<Plane> {
            use opencv::core::{Mat, Size};
            let src =
                Mat::new_rows_cols_with_data(self.height as i32, self.width as i32, &self.data)?;
            let (w, h) = (self.width * k, self.height * k);
            let data = written_into((w, h), |fine| {
                let size = Size::new(w as i32, h as i32);
                opencv::imgproc::resize(&src, fine, size, 0.0, 0.0, opencv::imgproc::INTER_LINEAR)
            })?;
            Ok(Plane {
                width: w,
                height: h,
                data,
            })
        };
        cv().unwrap_or_else(|_| {
            let kf = k as f64;
            let mut out = Plane::filled(self.width * k, self.height * k, 0.0);
            for y in 0..out.height {
                for x in 0..out.width {
                    let v = self.sample((x as f64 + 0.5) / kf, (y as f64 + 0.5) / kf);
                    out.set(x, y, v);
                }
            }
            out
        })
    }

    fn blurred_coarse(&self, sigma: f64, k: usize) -> Result<Plane> {
        use opencv::core::{Mat, Size, BORDER_REPLICATE};
        use opencv::imgproc::{resize, INTER_AREA};
        let (w, h) = (self.width, self.height);
        // Padded (edge pixels repeated) to whole multiples of k, so that the area
        // reduction and the bilinear enlargement map pixel centres exactly onto each other.
        let (cw, ch) = (w.div_ceil(k), h.div_ceil(k));
        let src = Mat::new_rows_cols_with_data(h as i32, w as i32, &self.data)?;
        let mut padded = Mat::default();
        opencv::core::copy_make_border(
            &src,
            &mut padded,
            0,
            (ch * k - h) as i32,
            0,
            (cw * k - w) as i32,
            BORDER_REPLICATE,
            opencv::core::Scalar::all(0.0),
        )?;
        let coarse = Plane {
            width: cw,
            height: ch,
            data: written_into((cw, ch), |coarse| {
                let size = Size::new(cw as i32, ch as i32);
                resize(&padded, coarse, size, 0.0, 0.0, INTER_AREA)
            })?,
        };
        let fine = coarse.blurred(coarse_rest(sigma, k))?.enlarged(k);
        // The plane's own part of the padded result, row by row.
        let mut data = Vec::with_capacity(w * h);
        for row in fine.data.chunks_exact(fine.width).take(h) {
            data.extend_from_slice(&row[..w]);
        }
        Ok(Plane {
            width: w,
            height: h,
            data,
        })
    }

    /// The part [x0, x1) x [y0, y1) (clipped to the plane; at least one pixel) and the
    /// offset of its origin. Filters run on such a window cost in proportion to it, not
    /// to the photo.
    pub fn window(&self, x0: f64, y0: f64, x1: f64, y1: f64) -> (Plane, (f64, f64)) {
        let cx0 = (x0.floor().max(0.0) as usize).min(self.width - 1);
        let cy0 = (y0.floor().max(0.0) as usize).min(self.height - 1);
        let cx1 = (x1.ceil().max(0.0) as usize).clamp(cx0 + 1, self.width);
        let cy1 = (y1.ceil().max(0.0) as usize).clamp(cy0 + 1, self.height);
        let (w, h) = (cx1 - cx0, cy1 - cy0);
        let mut data = Vec::with_capacity(w * h);
        for y in cy0..cy1 {
            data.extend_from_slice(&self.data[y * self.width + cx0..y * self.width + cx1]);
        }
        (
            Plane {
                width: w,
                height: h,
                data,
            },
            (cx0 as f64, cy0 as f64),
        )
    }

    /// A difference-of-Gaussians blob response (surround minus centre: positive on dark
    /// blobs) over the window [x0, x1) x [y0, y1), computed on that window grown by the
    /// filter's reach; returned as a plane with its origin offset.
    ///
    /// # Errors
    /// [`Plane::blurred`]'s.
    pub fn dark_blobs(&self, sigma: f64, ratio: f64, area: (f64, f64, f64, f64)) -> Result<Window> {
        let m = sigma * ratio * KERNEL_SIGMAS;
        let (win, off) = self.window(area.0 - m, area.1 - m, area.2 + m, area.3 + m);
        // The surround from the centre: Gaussians compose, G(s) = G(sqrt(s^2 - c^2)) * G(c),
        // and the surround's remaining blur is wide, so it runs on a reduced copy. The
        // centre keeps full resolution: the blobs' maxima are read from it pixel by pixel.
        let centre = win.blurred(sigma)?;
        let rest = sigma * (ratio * ratio - 1.0).max(0.0).sqrt();
        Ok(Window {
            plane: centre.blurred_wide(rest)?.minus(&centre),
            off,
        })
    }

    /// The plane reduced by `factor` (> 1) by averaging, for detectors that need less
    /// resolution.
    ///
    /// # Errors
    /// [`Plane::blurred`]'s.
    pub fn resampled(&self, factor: f64) -> Result<Plane> {
        let w = ((self.width as f64 / factor).round() as usize).max(1);
        let h = ((self.height as f64 / factor).round() as usize).max(1);
        let src = self.blurred(factor / 2.0)?;
        let mut out = Plane::filled(w, h, 0.0);
        for y in 0..h {
            for x in 0..w {
                let v = src.sample((x as f64 + 0.5) * factor, (y as f64 + 0.5) * factor);
                out.set(x, y, v);
            }
        }
        Ok(out)
    }

    /// `self - other`, pixel by pixel (same size).
    pub fn minus(&self, other: &Plane) -> Plane {
        Plane {
            width: self.width,
            height: self.height,
            data: self
                .data
                .iter()
                .zip(&other.data)
                .map(|(a, b)| a - b)
                .collect(),
        }
    }

    /// Mean over the integer rectangle [x0, x1) x [y0, y1), clipped to the plane; `None`
    /// when the clipped rectangle is empty.
    pub fn mean_in(&self, x0: i64, y0: i64, x1: i64, y1: i64) -> Option<f64> {
        let (x0, x1) = (x0.max(0), x1.min(self.width as i64));
        let (y0, y1) = (y0.max(0), y1.min(self.height as i64));
        if x0 >= x1 || y0 >= y1 {
            return None;
        }
        let mut sum = 0.0;
        for y in y0..y1 {
            for x in x0..x1 {
                sum += f64::from(self.data[y as usize * self.width + x as usize]);
            }
        }
        Some(sum / ((x1 - x0) * (y1 - y0)) as f64)
    }
}

/// A plane covering part of a larger one, addressed in the larger one's coordinates.
#[derive(Clone, Debug, PartialEq)]
pub struct Window {
    /// The values.
    pub plane: Plane,
    /// Where its origin lies in the larger plane.
    pub off: (f64, f64),
}

impl Window {
    /// The value at integer pixel (x, y) of the larger plane, clamped to the window.
    pub fn at(&self, x: i64, y: i64) -> f32 {
        self.plane.at(x - self.off.0 as i64, y - self.off.1 as i64)
    }

    /// Bilinear sample at continuous coordinates of the larger plane.
    pub fn sample(&self, x: f64, y: f64) -> f32 {
        self.plane.sample(x - self.off.0, y - self.off.1)
    }
}

/// `img` reduced to `w` x `h`: pixel-area averaging by the largest whole factor
/// (OpenCV's `INTER_AREA`, alias-free and fast for whole factors), then bilinear for the
/// remaining factor below 2 (area averaging by a fractional factor costs ten times as
/// much); the image crate's filter when OpenCV refuses.
pub fn shrink(img: &RgbImage, w: u32, h: u32) -> RgbImage {
    shrink_part(img, (0, 0, img.width(), img.height()), w, h)
}

/// The part (x, y, width, height) of `img` reduced to `w` x `h` as [`shrink`] does,
/// without copying the part first.
pub fn shrink_part(img: &RgbImage, part: (u32, u32, u32, u32), w: u32, h: u32) -> RgbImage {
    let cv = || -> opencv::Result<RgbImage> {
        use opencv::core::{Mat, MatTraitConst, MatTraitConstManual, Rect, Size};
        use opencv::imgproc::{resize, INTER_AREA, INTER_LINEAR};
        let src = Mat::new_rows_cols_with_data(
            img.height() as i32,
            img.width() as i32 * 3,
            img.as_raw(),
        )?;
        let src = src.reshape(3, img.height() as i32)?;
        let (px, py, pw, ph) = part;
        let src = Mat::roi(&src, Rect::new(px as i32, py as i32, pw as i32, ph as i32))?;
        let whole = (f64::from(pw) / f64::from(w.max(1)))
            .min(f64::from(ph) / f64::from(h.max(1)))
            .floor()
            .max(1.0) as u32;
        let mut dst = Mat::default();
        let size = Size::new(w as i32, h as i32);
        if whole > 1 {
            let mut mid = Mat::default();
            let mid_size = Size::new((pw / whole).max(1) as i32, (ph / whole).max(1) as i32);
            resize(&src, &mut mid, mid_size, 0.0, 0.0, INTER_AREA)?;
            resize(&mid, &mut dst, size, 0.0, 0.0, INTER_LINEAR)?;
        } else {
            resize(&src, &mut dst, size, 0.0, 0.0, INTER_LINEAR)?;
        }
        let bytes = dst.data_bytes()?.to_vec();
        RgbImage::from_raw(w, h, bytes).ok_or_else(|| opencv::Error::new(0, "size mismatch"))
    };
    cv().unwrap_or_else(|_| {
        let (px, py, pw, ph) = part;
        let crop = image::imageops::crop_imm(img, px, py, pw, ph).to_image();
        image::imageops::resize(&crop, w, h, image::imageops::FilterType::Triangle)
    })
}

/// The `w` x `h` single-channel float matrix `op` writes into `dst`, as a buffer. The
/// matrix handed to `op` is a view of a new buffer, and OpenCV writes into an output of
/// the right size and type in place, so the result needs no copy out of OpenCV's memory
/// (such copies were a fifteenth of a front's time). Should OpenCV have made a matrix of
/// its own all the same, its values are copied.
///
/// # Errors
/// What `op` returns; OpenCV's refusal of the buffer or of a result of another size.
fn written_into(
    (w, h): (usize, usize),
    op: impl FnOnce(&mut opencv::boxed_ref::BoxedRefMut<'_, opencv::core::Mat>) -> opencv::Result<()>,
) -> opencv::Result<Vec<f32>> {
    use opencv::core::{Mat, MatTraitConst, MatTraitConstManual};
    let mut data = vec![0.0f32; w * h];
    let ours = data.as_ptr().cast::<u8>();
    let mut dst = Mat::new_rows_cols_with_data_mut(h as i32, w as i32, &mut data)?;
    op(&mut dst)?;
    if dst.data() != ours {
        let theirs = dst.data_typed::<f32>()?;
        if theirs.len() != w * h {
            return Err(opencv::Error::new(
                opencv::core::StsUnmatchedSizes,
                format!("expected a {w}x{h} result, got {} values", theirs.len()),
            ));
        }
        return Ok(theirs.to_vec());
    }
    drop(dst);
    Ok(data)
}

/// Pixels converted together by [`Plane::luma`]: eight single-precision lanes, one
/// AVX register (two SSE ones).
const LUMA_BLOCK: usize = 8;

/// Rec. 601 luma of an sRGB pixel, 0..255.
pub fn luma(p: [u8; 3]) -> f32 {
    0.299 * f32::from(p[0]) + 0.587 * f32::from(p[1]) + 0.114 * f32::from(p[2])
}

/// Full-range YCrCb (JPEG / OpenCV convention) of an sRGB pixel: (Y, Cr, Cb), each 0..255.
pub fn ycrcb(p: [u8; 3]) -> [f32; 3] {
    let y = luma(p);
    let cr = (f32::from(p[0]) - y) * 0.713 + 128.0;
    let cb = (f32::from(p[2]) - y) * 0.564 + 128.0;
    [y, cr, cb]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_blur_written_into_the_planes_buffer_equals_one_opencv_allocates_itself() {
        use opencv::core::{Mat, MatTraitConstManual, Size, BORDER_REPLICATE};
        let p = Plane {
            width: 173,
            height: 91,
            data: (0..173 * 91).map(|i| ((i * 37) % 251) as f32).collect(),
        };
        let src = Mat::new_rows_cols_with_data(91, 173, &p.data).unwrap();
        let mut own = Mat::default();
        opencv::imgproc::gaussian_blur(
            &src,
            &mut own,
            Size::new(25, 25),
            4.0,
            4.0,
            BORDER_REPLICATE,
        )
        .unwrap();
        let theirs: Vec<u32> = own
            .data_typed::<f32>()
            .unwrap()
            .iter()
            .map(|v| v.to_bits())
            .collect();
        let ours: Vec<u32> = p
            .blurred(4.0)
            .unwrap()
            .data
            .iter()
            .map(|v| v.to_bits())
            .collect();
        assert_eq!(ours, theirs);
    }

    #[test]
    fn the_blocked_luma_is_each_pixels_own_bit_for_bit() {
        // 37 x 11 pixels: not a whole number of blocks, so the remainder is covered too.
        let img = RgbImage::from_fn(37, 11, |x, y| {
            image::Rgb([
                (x * 7 % 256) as u8,
                (y * 23 % 256) as u8,
                ((x * y + 5) % 256) as u8,
            ])
        });
        let blocked = Plane::luma(&img);
        let single = Plane::from_rgb(&img, luma);
        assert_eq!((blocked.width, blocked.height), (37, 11));
        let bits = |p: &Plane| p.data.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&blocked), bits(&single));
    }

    #[test]
    fn a_result_of_another_size_than_asked_is_refused_not_cut() {
        use opencv::core::{Mat, Size};
        let data = vec![1.0f32; 40 * 30];
        let src = Mat::new_rows_cols_with_data(30, 40, &data).unwrap();
        let err = written_into((40, 30), |dst| {
            opencv::imgproc::resize(
                &src,
                dst,
                Size::new(20, 15),
                0.0,
                0.0,
                opencv::imgproc::INTER_AREA,
            )
        })
        .unwrap_err();
        assert!(
            err.message
                .contains("expected a 40x30 result, got 300 values"),
            "{err}"
        );
    }

    #[test]
    fn shrinking_a_part_matches_shrinking_a_copy_of_it() {
        let img = RgbImage::from_fn(300, 200, |x, y| {
            image::Rgb([(x % 256) as u8, (y % 256) as u8, ((x * y) % 251) as u8])
        });
        let part = (40, 30, 210, 150);
        let copy = image::imageops::crop_imm(&img, part.0, part.1, part.2, part.3).to_image();
        let a = shrink_part(&img, part, 70, 50);
        let b = shrink(&copy, 70, 50);
        assert_eq!(a.dimensions(), (70, 50));
        assert_eq!(a, b);
        // A whole factor (3) then none: the plain area average of each 3x3 block.
        let flat = shrink(
            &RgbImage::from_pixel(90, 60, image::Rgb([10, 200, 90])),
            30,
            20,
        );
        assert!(flat.pixels().all(|p| p.0 == [10, 200, 90]));
    }

    #[test]
    fn blurring_a_constant_plane_keeps_it_constant() {
        let p = Plane::filled(20, 10, 7.0);
        let b = p.blurred(2.0).unwrap();
        assert!(b.data.iter().all(|v| (v - 7.0).abs() < 1e-4));
    }

    #[test]
    fn bilinear_sampling_at_a_pixel_centre_gives_that_pixel() {
        let mut p = Plane::filled(4, 4, 0.0);
        p.set(2, 1, 10.0);
        assert!((p.sample(2.5, 1.5) - 10.0).abs() < 1e-6);
        assert!((p.sample(3.0, 1.5) - 5.0).abs() < 1e-6);
    }

    #[test]
    fn a_blurred_impulse_is_the_gaussian_of_sigma_cut_at_three_sigmas() {
        // One lit pixel far from the borders: the blur spreads it into the kernel itself,
        // the product of two normalised 1-D Gaussians of +-ceil(3 sigma) taps.
        let sigma = 2.5;
        let r = (sigma * KERNEL_SIGMAS).ceil() as i64;
        let mut p = Plane::filled(41, 31, 0.0);
        p.set(20, 15, 1.0);
        let g = |i: i64| (-(i * i) as f64 / (2.0 * sigma * sigma)).exp();
        let sum: f64 = (-r..=r).map(g).sum();
        let b = p.blurred(sigma).unwrap();
        for y in 0..31i64 {
            for x in 0..41i64 {
                let (dx, dy) = (x - 20, y - 15);
                let want = if dx.abs() <= r && dy.abs() <= r {
                    g(dx) * g(dy) / (sum * sum)
                } else {
                    0.0
                };
                let got = f64::from(b.at(x, y));
                assert!((got - want).abs() < 1e-6, "({x}, {y}): {got} vs {want}");
            }
        }
    }

    #[test]
    fn a_refused_blur_names_the_plane_and_the_sigma() {
        // An empty plane is no matrix OpenCV will blur.
        let err = Plane::filled(0, 0, 0.0).blurred(2.0).unwrap_err();
        let msg = err.to_string();
        assert!(msg.contains("0x0 plane by sigma 2"), "{msg}");
    }

    /// Largest absolute difference between two planes of one size.
    fn worst_abs(a: &Plane, b: &Plane) -> f32 {
        a.data
            .iter()
            .zip(&b.data)
            .map(|(x, y)| (x - y).abs())
            .fold(0.0, f32::max)
    }

    /// Largest difference between two planes, over the range of the first.
    fn worst_relative(a: &Plane, b: &Plane) -> f32 {
        let (lo, hi) = a
            .data
            .iter()
            .fold((f32::MAX, f32::MIN), |(l, h), v| (l.min(*v), h.max(*v)));
        let worst = worst_abs(a, b);
        worst / (hi - lo).max(f32::EPSILON)
    }

    #[test]
    fn the_wide_blur_matches_the_exact_one_on_a_disc_and_an_edge() {
        // A dark disc (a pupil) beside a vertical edge (a face's outline), sizes not
        // multiples of the reduction so the padding is exercised.
        let mut p = Plane::filled(203, 151, 200.0);
        for y in 0..151 {
            for x in 0..203 {
                if (x as f64 - 60.0).hypot(y as f64 - 70.0) < 12.0 {
                    p.set(x, y, 20.0);
                }
                if x > 140 {
                    p.set(x, y, 90.0);
                }
            }
        }
        for sigma in [9.0, 17.0, 22.6] {
            let (fast, exact) = (p.blurred_wide(sigma).unwrap(), p.blurred(sigma).unwrap());
            assert_eq!((fast.width, fast.height), (exact.width, exact.height));
            let worst = worst_relative(&exact, &fast);
            assert!(worst < 0.02, "sigma {sigma}: {worst}");
        }
        // Narrow blurs are the exact one.
        assert_eq!(p.blurred_wide(7.0).unwrap(), p.blurred(7.0).unwrap());
    }

    #[test]
    fn the_dark_blob_response_matches_the_exact_difference_of_gaussians() {
        // Two dark blobs of different contrast on a shaded background: what the pupil and
        // nostril searches compare is the response's height between candidates, so the
        // error must be small against the response, not only against the grey range.
        let mut p = Plane::filled(260, 200, 0.0);
        for y in 0..200 {
            for x in 0..260 {
                let mut v = 150.0 + 0.3 * x as f32;
                if (x as f64 - 90.0).hypot(y as f64 - 100.0) < 9.0 {
                    v -= 60.0;
                }
                if (x as f64 - 170.0).hypot(y as f64 - 96.0) < 7.0 {
                    v -= 40.0;
                }
                p.set(x, y, v);
            }
        }
        for sigma in [6.0, 8.0] {
            let area = (60.0, 70.0, 200.0, 130.0);
            let fast = p.dark_blobs(sigma, 3.0, area).unwrap();
            let m = sigma * 3.0 * KERNEL_SIGMAS;
            let (win, off) = p.window(area.0 - m, area.1 - m, area.2 + m, area.3 + m);
            let exact = win
                .blurred(sigma * 3.0)
                .unwrap()
                .minus(&win.blurred(sigma).unwrap());
            // Compared over the area asked for, which is what the detectors read: the
            // margin around it is the filter's reach, where the two borders differ.
            let inside = |pl: &Plane| {
                let (x0, y0) = ((area.0 - off.0) as usize, (area.1 - off.1) as usize);
                let (x1, y1) = ((area.2 - off.0) as usize, (area.3 - off.1) as usize);
                let mut out = Plane::filled(x1 - x0, y1 - y0, 0.0);
                for y in y0..y1 {
                    for x in x0..x1 {
                        out.set(x - x0, y - y0, pl.at(x as i64, y as i64));
                    }
                }
                out
            };
            let worst = worst_relative(&inside(&exact), &inside(&fast.plane));
            assert!(worst < 0.02, "sigma {sigma}: {worst}");
        }
    }

    #[test]
    fn the_dark_blob_response_peaks_on_a_dark_disc() {
        let mut p = Plane::filled(160, 120, 200.0);
        for y in 0..120 {
            for x in 0..160 {
                if (x as f64 + 0.5 - 81.5).hypot(y as f64 + 0.5 - 57.5) < 8.0 {
                    p.set(x, y, 30.0);
                }
            }
        }
        let r = p.dark_blobs(4.0, 3.0, (40.0, 30.0, 120.0, 90.0)).unwrap();
        let mut best = (f32::MIN, 0, 0);
        for y in 30..90 {
            for x in 40..120 {
                if r.at(x, y) > best.0 {
                    best = (r.at(x, y), x, y);
                }
            }
        }
        assert_eq!((best.1, best.2), (81, 57), "{best:?}");
        assert!(best.0 > 50.0, "{best:?}");
    }

    #[test]
    fn shrinking_a_uniform_image_keeps_its_colour() {
        let img = RgbImage::from_pixel(90, 60, image::Rgb([10, 200, 90]));
        let s = shrink(&img, 30, 20);
        assert_eq!(s.dimensions(), (30, 20));
        assert_eq!(s.get_pixel(7, 9).0, [10, 200, 90]);
    }

    #[test]
    fn grey_pixels_have_neutral_chroma() {
        let [y, cr, cb] = ycrcb([90, 90, 90]);
        assert!((y - 90.0).abs() < 0.01 && (cr - 128.0).abs() < 0.01 && (cb - 128.0).abs() < 0.01);
    }
}
