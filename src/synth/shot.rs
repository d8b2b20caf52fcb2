//! The two photos' cameras and the camera's own flaws.
//!
//! The clean preset is the paper's setting: orthographic front and left-profile cameras,
//! only the scale and the framing varying a little. The hard preset adds what real photos
//! do: a few degrees of yaw, pitch and roll, long-lens perspective (a telephoto at one to
//! three metres), larger changes of scale and offset, either facing in the side view, and
//! sensor noise, defocus blur and JPEG compression.

use super::rng::Rng;
use crate::geometry::{Facing, ModelPoint, PixelPoint, View};
use crate::render::camera::{Camera, Orientation, Projection, ViewPreset};
use image::RgbImage;
use serde::Serialize;

/// The ranges cameras are drawn from.
#[derive(Clone, Debug, PartialEq)]
pub struct CameraRanges {
    /// Largest deviation of yaw, pitch and roll from the ideal view, degrees.
    pub max_angles_deg: [f64; 3],
    /// Probability that a view is perspective rather than orthographic.
    pub perspective_probability: f64,
    /// Camera distance range for perspective views, mm.
    pub distance_mm: [f64; 2],
    /// Relative range of the scale around the nominal framing.
    pub scale: [f64; 2],
    /// Largest offset of the head from the image centre, as a fraction of the image size.
    pub max_offset: f64,
    /// Probability that the side view faces right (the mirror case).
    pub right_facing_probability: f64,
}

impl Default for CameraRanges {
    /// The clean preset: the paper's exact orthographic views, facing left, the head's
    /// scale within 5% of nominal and its centre within 2% of the image centre.
    fn default() -> Self {
        Self {
            max_angles_deg: [0.0, 0.0, 0.0],
            perspective_probability: 0.0,
            distance_mm: [1000.0, 3000.0],
            scale: [0.95, 1.05],
            max_offset: 0.02,
            right_facing_probability: 0.0,
        }
    }
}

impl CameraRanges {
    /// The hard preset: up to 5 degrees of yaw and pitch and 4 of roll (what a careful
    /// operator without a head rest gets), half the views through a long lens at 1 to 3 m,
    /// the scale from 80% to 105% and offsets up to 5% of the image (so the whole profile,
    /// nose to back of the head, stays in a portrait frame), either facing.
    pub fn hard() -> Self {
        Self {
            max_angles_deg: [5.0, 5.0, 4.0],
            perspective_probability: 0.5,
            distance_mm: [1000.0, 3000.0],
            scale: [0.8, 1.05],
            max_offset: 0.05,
            right_facing_probability: 0.5,
        }
    }
}

/// Height of head and neck framed at nominal scale, mm: the head's 230 mm (vertex to
/// menton) plus some neck, so the face fills about 60% of a portrait's height as in ID and
/// passport photos.
const FRAMED_HEIGHT_MM: f64 = 340.0;
/// The model point the cameras aim at, mm: midway between the nose tip and the back of the
/// head (so the profile is centred too), at the height of the cheekbones, which puts the
/// head's top about 0.1 of the height below the image's top.
const AIM: [f64; 3] = [0.0, 12.0, -5.0];
/// How far [`AIM`] moves towards the nose in the profile, mm: the "nose room" of a profile
/// portrait, more space in front of the face than behind the head (about 45 px at nominal
/// scale, the back of the head still inside the frame): OpenCV's profile cascade's window
/// reaches about a sixth of its width ahead of the nose.
const SIDE_NOSE_ROOM_MM: f64 = 15.0;

/// What was chosen for one view (the camera itself is recorded in full beside it).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct ViewChoice {
    /// Deviation from the ideal view, degrees (yaw, pitch, roll).
    pub angles_deg: [f64; 3],
    /// Relative scale.
    pub scale: f64,
    /// Offset of the aim point from the image centre, pixels.
    pub offset_px: [f64; 2],
    /// Camera distance when perspective, mm.
    pub distance_mm: Option<f64>,
}

/// Draws the camera of `view` for a `width` x `height` photo.
pub fn sample_camera(
    rng: &mut Rng,
    ranges: &CameraRanges,
    view: View,
    facing: Facing,
    width: u32,
    height: u32,
) -> (Camera, ViewChoice) {
    let [my, mp, mr] = ranges.max_angles_deg;
    let angles_deg = [rng.symmetric(my), rng.symmetric(mp), rng.symmetric(mr)];
    let scale = rng.uniform(ranges.scale[0], ranges.scale[1]);
    let (w, h) = (f64::from(width), f64::from(height));
    let offset_px = [
        rng.symmetric(ranges.max_offset) * w,
        rng.symmetric(ranges.max_offset) * h,
    ];
    let distance_mm = rng
        .chance(ranges.perspective_probability)
        .then(|| rng.uniform(ranges.distance_mm[0], ranges.distance_mm[1]));
    let preset = match view {
        View::Front => ViewPreset::Front,
        View::Side => ViewPreset::Side(facing),
    };
    let base = preset.orientation();
    let orientation = Orientation::new(
        base.yaw + angles_deg[0],
        base.pitch + angles_deg[1],
        base.roll + angles_deg[2],
    );
    // Model z points out of the face, so the aim moves forwards and the head backwards.
    let aim = match view {
        View::Front => AIM,
        View::Side => [AIM[0], AIM[1], AIM[2] + SIDE_NOSE_ROOM_MM],
    };
    let px_per_mm = scale * h / FRAMED_HEIGHT_MM;
    let projection = match distance_mm {
        // The focal length that gives the same scale at the aim point.
        Some(distance) => Projection::Perspective {
            focal: px_per_mm * distance,
            distance,
        },
        None => Projection::Orthographic { scale: px_per_mm },
    };
    let camera = Camera::new(
        width,
        height,
        orientation,
        ModelPoint::new(aim[0], aim[1], aim[2]),
        PixelPoint::new(w / 2.0 + offset_px[0], h / 2.0 + offset_px[1]),
        projection,
    );
    let choice = ViewChoice {
        angles_deg,
        scale,
        offset_px,
        distance_mm,
    };
    (camera, choice)
}

/// Which side the profile faces.
pub fn sample_facing(rng: &mut Rng, ranges: &CameraRanges) -> Facing {
    if rng.chance(ranges.right_facing_probability) {
        Facing::Right
    } else {
        Facing::Left
    }
}

/// The ranges of the camera's flaws.
#[derive(Clone, Debug, PartialEq)]
pub struct EffectRanges {
    /// Sensor noise standard deviation range, 8-bit levels.
    pub noise_sd: [f64; 2],
    /// Probability of defocus blur.
    pub blur_probability: f64,
    /// Gaussian blur sigma range, pixels.
    pub blur_sigma: [f64; 2],
    /// Probability of JPEG compression (always applied when writing JPEG).
    pub jpeg_probability: f64,
    /// JPEG quality range.
    pub jpeg_quality: [u8; 2],
}

impl Default for EffectRanges {
    /// The clean preset: no noise, no blur, no compression (PNG output is lossless;
    /// JPEG output is written at quality 95).
    fn default() -> Self {
        Self {
            noise_sd: [0.0, 0.0],
            blur_probability: 0.0,
            blur_sigma: [0.0, 0.0],
            jpeg_probability: 0.0,
            jpeg_quality: [CLEAN_JPEG_QUALITY, CLEAN_JPEG_QUALITY],
        }
    }
}

/// JPEG quality of clean output: high enough that compression is invisible.
pub const CLEAN_JPEG_QUALITY: u8 = 95;

impl EffectRanges {
    /// The hard preset: noise of 1 to 6 levels (a phone in good to dim light), blur of
    /// 0.5 to 1.5 px on 40% of photos, JPEG at quality 40 to 90 on 60%.
    pub fn hard() -> Self {
        Self {
            noise_sd: [1.0, 6.0],
            blur_probability: 0.4,
            blur_sigma: [0.5, 1.5],
            jpeg_probability: 0.6,
            jpeg_quality: [40, 90],
        }
    }
}

/// The flaws applied to one photo.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Effects {
    /// Noise standard deviation, 8-bit levels (0: none).
    pub noise_sd: f64,
    /// Gaussian blur sigma, pixels, if blurred.
    pub blur_sigma: Option<f64>,
    /// JPEG quality, if compressed.
    pub jpeg_quality: Option<u8>,
    /// Seed of the noise.
    pub noise_seed: u64,
}

impl Effects {
    /// Draws one photo's flaws.
    pub fn sample(rng: &mut Rng, ranges: &EffectRanges) -> Effects {
        let noise_sd = rng.uniform(ranges.noise_sd[0], ranges.noise_sd[1]);
        let blur_sigma = rng
            .chance(ranges.blur_probability)
            .then(|| rng.uniform(ranges.blur_sigma[0], ranges.blur_sigma[1]));
        let [qlo, qhi] = ranges.jpeg_quality;
        let quality = qlo + rng.below(usize::from(qhi.saturating_sub(qlo)) + 1) as u8;
        let jpeg_quality = rng.chance(ranges.jpeg_probability).then_some(quality);
        Effects {
            noise_sd,
            blur_sigma,
            jpeg_quality,
            noise_seed: rng.next_u64(),
        }
    }

    /// Blur then noise (the sensor sees the defocused image, then adds its noise); JPEG is
    /// applied when the photo is encoded. Takes the image so that a clean photo (no blur,
    /// no noise) passes through without a copy.
    pub fn apply(&self, image: RgbImage) -> RgbImage {
        let mut out = match self.blur_sigma {
            Some(sigma) if sigma > 0.0 => gaussian_blur(&image, sigma as f32),
            _ => image,
        };
        if self.noise_sd > 0.0 {
            let key = noise_key(self.noise_seed);
            let sd = self.noise_sd as f32;
            // Each channel value's deviate is a hash of its index, not the next draw of a
            // sequential generator: the loop carries no state from one value to the next,
            // so it vectorises (the sequential generator made noise a tenth of a hard
            // photo's time).
            for (i, c) in out.iter_mut().enumerate() {
                let v = f32::from(*c) + sd * sensor_normal(key, i as u32);
                // Rounded and clamped: `as` saturates (and takes NaN to 0).
                *c = (v + 0.5).max(0.0) as u8;
            }
        }
        out
    }
}

/// The sum of four uniform bytes' mean, 4 x 255 / 2, and the inverse of its standard
/// deviation, sqrt(4 x (256^2 - 1) / 12) (Irwin-Hall with n = 4, discrete).
const NOISE_MEAN: f32 = 510.0;
const NOISE_INV_SD: f32 = 1.0 / 147.801_9;

/// The 32-bit key of a photo's noise field, from its 64-bit seed (both halves count).
fn noise_key(seed: u64) -> [u32; 2] {
    [seed as u32, (seed >> 32) as u32]
}

/// Chris Wellons' `lowbias32` integer hash: a bijection of u32 whose output bits each
/// flip with probability ~1/2 when any input bit flips (bias 0.17 of a perfect mixer's
/// worst case), with two 32-bit multiplications, which vectorise.
#[inline(always)]
fn mix32(mut x: u32) -> u32 {
    x ^= x >> 16;
    x = x.wrapping_mul(0x7feb_352d);
    x ^= x >> 15;
    x = x.wrapping_mul(0x846c_a68b);
    x ^= x >> 16;
    x
}

/// An approximately standard normal deviate for channel value `index` of the photo whose
/// noise key is `key`: the sum of the four bytes of a hash of the index and key, centred
/// and scaled (Irwin-Hall; its tails stop at sqrt(12) = 3.46 sd, which 8-bit pixel noise
/// cannot tell from a Gaussian, and its 1021 steps are 1/148 of a deviate, finer than
/// the 1 to 6 levels of noise need). Box-Muller's logarithm, root and cosine per channel
/// made noise most of a hard photo's time.
#[inline(always)]
fn sensor_normal(key: [u32; 2], index: u32) -> f32 {
    let h = mix32(mix32(index ^ key[0]).wrapping_add(key[1]));
    let sum = (h & 0xff) + ((h >> 8) & 0xff) + ((h >> 16) & 0xff) + (h >> 24);
    (sum as f32 - NOISE_MEAN) * NOISE_INV_SD
}

/// Gaussian defocus blur of standard deviation `sigma` pixels: the kernel of
/// `imageproc::filter::gaussian_blur_f32` (radius ceil(2 sigma), normalised), edges
/// clamped, rows then columns, but the horizontal pass kept in f32 (imageproc turns it into
/// bytes between the passes, losing about half a level on average; this is within a
/// level of the exact Gaussian and within two of imageproc's),
/// each pass's inner loop over plain floats so that it vectorises, and rows in parallel.
pub fn gaussian_blur(image: &RgbImage, sigma: f32) -> RgbImage {
    use rayon::prelude::*;
    let (w, h) = (image.width() as usize, image.height() as usize);
    if w == 0 || h == 0 || sigma.is_nan() || sigma <= 0.0 {
        return image.clone();
    }
    let radius = (2.0 * sigma).ceil() as usize;
    let mut kernel: Vec<f32> = (0..=2 * radius)
        .map(|i| {
            let d = i as f32 - radius as f32;
            (-d * d / (2.0 * sigma * sigma)).exp()
        })
        .collect();
    let sum: f32 = kernel.iter().sum();
    kernel.iter_mut().for_each(|k| *k /= sum);
    let row = w * 3;
    let src = image.as_raw();
    // Horizontal: each row padded by `radius` clamped pixels either side, then a plain
    // weighted sum of shifted slices.
    let mut across = vec![0f32; row * h];
    across
        .par_chunks_mut(row)
        .zip(src.par_chunks(row))
        .for_each_init(Vec::new, |padded: &mut Vec<f32>, (out, line)| {
            padded.clear();
            let (first, last) = (&line[..3], &line[row - 3..]);
            for _ in 0..radius {
                padded.extend(first.iter().map(|&c| f32::from(c)));
            }
            padded.extend(line.iter().map(|&c| f32::from(c)));
            for _ in 0..radius {
                padded.extend(last.iter().map(|&c| f32::from(c)));
            }
            out.fill(0.0);
            for (j, &k) in kernel.iter().enumerate() {
                for (o, &p) in out.iter_mut().zip(&padded[j * 3..j * 3 + row]) {
                    *o += k * p;
                }
            }
        });
    // Vertical: each output row the weighted sum of the clamped rows around it.
    let mut out = vec![0u8; row * h];
    out.par_chunks_mut(row)
        .enumerate()
        .for_each_init(Vec::new, |acc: &mut Vec<f32>, (y, line)| {
            acc.clear();
            acc.resize(row, 0.0);
            for (j, &k) in kernel.iter().enumerate() {
                let sy = (y + j).saturating_sub(radius).min(h - 1);
                for (a, &p) in acc.iter_mut().zip(&across[sy * row..(sy + 1) * row]) {
                    *a += k * p;
                }
            }
            for (o, &a) in line.iter_mut().zip(acc.iter()) {
                // Rounded and clamped as imageproc does (`as` saturates).
                *o = (a + 0.5) as u8;
            }
        });
    RgbImage::from_raw(image.width(), image.height(), out).unwrap_or_else(|| image.clone())
}

/// A camera's optical low-pass filter: the [1, 2, 1] / 4 binomial kernel along each axis
/// (edges clamped), in integers so it costs a few milliseconds per photo. One sample per
/// pixel and this blur give the soft, unaliased edges of a photo at a quarter of the cost
/// of 2 x 2 supersampling.
///
/// Done in parallel blocks of `LOW_PASS_BLOCK_ROWS` rows, each job keeping the
/// horizontal pass of its block (and one row either side) in a small buffer it reuses:
/// a whole-image intermediate (5 MB for a photo) cost more in fresh pages than the
/// arithmetic.
pub fn optical_low_pass(image: &RgbImage) -> RgbImage {
    optical_low_pass_into(image, Vec::new())
}

/// [`optical_low_pass`] into the memory of `reuse` (any length; every byte is
/// overwritten), which saves a fresh buffer's page faults when photos are made in a row.
pub fn optical_low_pass_into(image: &RgbImage, reuse: Vec<u8>) -> RgbImage {
    use rayon::prelude::*;
    let (w, h) = (image.width() as usize, image.height() as usize);
    if w == 0 || h == 0 {
        return image.clone();
    }
    let raw = image.as_raw();
    let stride = w * 3;
    let mut out = reuse;
    if out.len() != stride * h {
        out = vec![0u8; stride * h];
    }
    out.par_chunks_mut(stride * LOW_PASS_BLOCK_ROWS)
        .enumerate()
        .for_each_init(Vec::new, |across: &mut Vec<u16>, (block, rows_out)| {
            let first = block * LOW_PASS_BLOCK_ROWS;
            let rows = rows_out.len() / stride;
            // Horizontal pass of rows first - 1 ..= first + rows, clamped to the image.
            across.clear();
            across.resize(stride * (rows + 2), 0);
            for (j, dst) in across.chunks_exact_mut(stride).enumerate() {
                let y = (first + j).saturating_sub(1).min(h - 1);
                binomial_row(&raw[y * stride..(y + 1) * stride], dst);
            }
            // Vertical pass: at most 16 x 255, then / 16 rounded.
            for (r, row) in rows_out.chunks_exact_mut(stride).enumerate() {
                let (a, b, c) = (
                    &across[r * stride..(r + 1) * stride],
                    &across[(r + 1) * stride..(r + 2) * stride],
                    &across[(r + 2) * stride..(r + 3) * stride],
                );
                for (o, (a, (b, c))) in row.iter_mut().zip(a.iter().zip(b.iter().zip(c))) {
                    // At most 16 x 255 + 8: fits u16.
                    *o = ((a + 2 * b + c + BINOMIAL_HALF) / BINOMIAL_SUM) as u8;
                }
            }
        });
    // `out` has exactly the input's size, so this cannot fail; fall back to the input.
    RgbImage::from_raw(image.width(), image.height(), out).unwrap_or_else(|| image.clone())
}

/// Rows per parallel block of [`optical_low_pass`]: 32 rows of an 800-pixel photo keep the
/// job's buffer at 160 kB (in cache) and give about 30 blocks to balance.
const LOW_PASS_BLOCK_ROWS: usize = 32;

/// One RGB row's horizontal [1, 2, 1] pass (weights summing to 4, so each value is at most
/// 4 x 255), the ends clamped. The interior is a plain loop over byte offsets (a
/// neighbour is 3 bytes away) that the compiler vectorises; only the first and last pixel
/// clamp.
fn binomial_row(row: &[u8], out: &mut [u16]) {
    let stride = row.len();
    let at = |i: usize| u16::from(row[i]);
    for k in 0..3 {
        let last = stride - 3 + k;
        let (right, left) = ((k + 3).min(last), last.saturating_sub(3).max(k));
        out[k] = 3 * at(k) + at(right);
        out[last] = at(left) + 3 * at(last);
    }
    if stride > 6 {
        for ((o, l), (c, r)) in out[3..stride - 3]
            .iter_mut()
            .zip(&row[..stride - 6])
            .zip(row[3..stride - 3].iter().zip(&row[6..]))
        {
            *o = u16::from(*l) + 2 * u16::from(*c) + u16::from(*r);
        }
    }
}

/// The 3 x 3 binomial kernel's total weight (4 x 4) and half of it, for rounding.
const BINOMIAL_SUM: u16 = 16;
const BINOMIAL_HALF: u16 = BINOMIAL_SUM / 2;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_low_pass_keeps_flat_areas_and_softens_a_step_edge_symmetrically() {
        let img = RgbImage::from_fn(9, 5, |x, _| {
            if x < 4 {
                image::Rgb([0, 0, 0])
            } else {
                image::Rgb([200, 100, 40])
            }
        });
        let out = optical_low_pass(&img);
        // Far from the edge: unchanged; at the edge's two pixels: 1/4 and 3/4 of the step.
        assert_eq!(out.get_pixel(0, 2).0, [0, 0, 0]);
        assert_eq!(out.get_pixel(8, 2).0, [200, 100, 40]);
        assert_eq!(out.get_pixel(3, 2).0, [50, 25, 10]);
        assert_eq!(out.get_pixel(4, 2).0, [150, 75, 30]);
        // The borders are clamped, not darkened.
        assert_eq!(out.get_pixel(8, 0).0, [200, 100, 40]);
    }

    #[test]
    fn the_blocked_low_pass_equals_the_kernel_applied_pixel_by_pixel() {
        // Rows spanning several blocks and a partial last block; odd, small width.
        let (w, h) = (7u32, 2 * LOW_PASS_BLOCK_ROWS as u32 + 5);
        let img = RgbImage::from_fn(w, h, |x, y| {
            image::Rgb([
                (x * 37 + y * 11) as u8,
                (x * y * 7) as u8,
                ((x ^ y) * 29) as u8,
            ])
        });
        let out = optical_low_pass(&img);
        let reused = optical_low_pass_into(&img, vec![7; img.as_raw().len()]);
        assert_eq!(reused, out, "a used buffer gives the same picture");
        let at = |x: i64, y: i64, k: usize| {
            let (x, y) = (x.clamp(0, i64::from(w) - 1), y.clamp(0, i64::from(h) - 1));
            u32::from(img.get_pixel(x as u32, y as u32).0[k])
        };
        for (x, y, p) in out.enumerate_pixels() {
            let (x, y) = (i64::from(x), i64::from(y));
            for k in 0..3 {
                let mut sum = 0;
                for (dy, wy) in [(-1, 1), (0, 2), (1, 1)] {
                    for (dx, wx) in [(-1, 1), (0, 2), (1, 1)] {
                        sum += wy * wx * at(x + dx, y + dy, k);
                    }
                }
                assert_eq!(u32::from(p.0[k]), (sum + 8) / 16, "{x} {y} {k}");
            }
        }
    }

    #[test]
    fn clean_cameras_are_the_papers_orthographic_views() {
        let mut rng = Rng::from_seed(1);
        let r = CameraRanges::default();
        let (front, _) = sample_camera(&mut rng, &r, View::Front, Facing::Left, 800, 1000);
        let (side, _) = sample_camera(&mut rng, &r, View::Side, Facing::Left, 800, 1000);
        assert_eq!(front.rotation, Orientation::default().rotation());
        assert_eq!(side.rotation, Orientation::new(90.0, 0.0, 0.0).rotation());
        assert!(!front.is_perspective() && !side.is_perspective());
        // The nose points to the image's left in the left profile.
        let nose = side.project(&nalgebra::Vector3::new(0.0, 0.0, 100.0)).pixel;
        let back = side.project(&nalgebra::Vector3::new(0.0, 0.0, -50.0)).pixel;
        assert!(nose.x < back.x);
    }

    #[test]
    fn the_profile_leaves_more_room_ahead_of_the_nose_than_behind_the_head() {
        let mut rng = Rng::from_seed(1);
        let (side, _) = sample_camera(
            &mut rng,
            &CameraRanges::default(),
            View::Side,
            Facing::Left,
            800,
            1000,
        );
        // Two points equally far ahead of and behind the front's aim.
        let reach = 100.0;
        let nose = side.project(&nalgebra::Vector3::new(0.0, AIM[1], AIM[2] + reach));
        let back = side.project(&nalgebra::Vector3::new(0.0, AIM[1], AIM[2] - reach));
        let room_ahead = nose.pixel.x;
        let room_behind = 800.0 - back.pixel.x;
        let px_per_mm = (back.pixel.x - nose.pixel.x) / (2.0 * reach);
        let expected = 2.0 * SIDE_NOSE_ROOM_MM * px_per_mm;
        assert!(
            (room_ahead - room_behind - expected).abs() < 0.05 * 800.0,
            "{room_ahead} ahead, {room_behind} behind, {expected} expected"
        );
        assert!(room_ahead > room_behind);
    }

    #[test]
    fn hard_cameras_stay_within_their_ranges() {
        let mut rng = Rng::from_seed(2);
        let r = CameraRanges::hard();
        let mut perspective = 0;
        for _ in 0..200 {
            let (cam, c) = sample_camera(&mut rng, &r, View::Front, Facing::Left, 800, 1000);
            assert!(c
                .angles_deg
                .iter()
                .zip(r.max_angles_deg)
                .all(|(a, m)| a.abs() <= m));
            assert!(c.scale >= 0.8 && c.scale <= 1.05);
            assert!(cam.validate().is_ok());
            perspective += usize::from(cam.is_perspective());
        }
        assert!((60..140).contains(&perspective), "{perspective}");
    }

    #[test]
    fn sensor_noise_deviates_have_zero_mean_unit_variance_and_bounded_tails() {
        let key = noise_key(9);
        let n = 100_000;
        let draws: Vec<f64> = (0..n).map(|i| f64::from(sensor_normal(key, i))).collect();
        let mean = draws.iter().sum::<f64>() / f64::from(n);
        let var = draws.iter().map(|d| (d - mean).powi(2)).sum::<f64>() / f64::from(n);
        assert!(mean.abs() < 0.02, "{mean}");
        assert!((var - 1.0).abs() < 0.02, "{var}");
        // A Gaussian puts 4.6% beyond 2 sd; Irwin-Hall with four terms about 4.2%.
        let beyond = draws.iter().filter(|d| d.abs() > 2.0).count() as f64 / f64::from(n);
        assert!((0.02..0.06).contains(&beyond), "{beyond}");
        assert!(
            draws.iter().all(|d| d.abs() <= 3.47),
            "tails stop at sqrt(12)"
        );
    }

    #[test]
    fn the_blur_is_the_exact_gaussian_to_a_level_and_near_imageprocs() {
        // A busy image (edges, a ramp, texture) and the hard preset's range of sigmas.
        let img = RgbImage::from_fn(61, 47, |x, y| {
            image::Rgb([
                ((x * 37 + y * 11) % 256) as u8,
                if (x / 7 + y / 5) % 2 == 0 { 20 } else { 230 },
                (x * 4) as u8,
            ])
        });
        let (w, h) = (61i64, 47i64);
        for sigma in [0.5f32, 0.8, 1.0, 1.5] {
            let ours = gaussian_blur(&img, sigma);
            // The same kernel in f64, pixel by pixel over the clamped neighbourhood.
            let r = (2.0 * sigma).ceil() as i64;
            let k: Vec<f64> = (-r..=r)
                .map(|d| (-(d * d) as f64 / (2.0 * f64::from(sigma).powi(2))).exp())
                .collect();
            let total: f64 = k.iter().sum();
            for (x, y, p) in ours.enumerate_pixels() {
                for c in 0..3 {
                    let mut v = 0.0;
                    for (j, kj) in k.iter().enumerate() {
                        for (i, ki) in k.iter().enumerate() {
                            let sx = (i64::from(x) + i as i64 - r).clamp(0, w - 1) as u32;
                            let sy = (i64::from(y) + j as i64 - r).clamp(0, h - 1) as u32;
                            v += ki * kj * f64::from(img.get_pixel(sx, sy).0[c]);
                        }
                    }
                    let exact = v / (total * total);
                    assert!(
                        (f64::from(p.0[c]) - exact).abs() <= 1.0,
                        "sigma {sigma} at ({x}, {y}): {} vs {exact}",
                        p.0[c]
                    );
                }
            }
            // imageproc's blur, which this replaced, rounds its horizontal pass to bytes
            // (losing about half a level on average at the larger sigmas).
            let theirs = imageproc::filter::gaussian_blur_f32(&img, sigma);
            let diffs: Vec<u8> = ours
                .as_raw()
                .iter()
                .zip(theirs.as_raw())
                .map(|(a, b)| a.abs_diff(*b))
                .collect();
            let mean = diffs.iter().map(|&d| f64::from(d)).sum::<f64>() / diffs.len() as f64;
            assert!(diffs.iter().all(|&d| d <= 2), "sigma {sigma}");
            assert!(mean < 1.0, "sigma {sigma}: mean {mean}");
        }
    }

    #[test]
    fn noise_changes_pixels_and_zero_noise_changes_nothing() {
        let img = RgbImage::from_pixel(32, 32, image::Rgb([100, 100, 100]));
        let none = Effects {
            noise_sd: 0.0,
            blur_sigma: None,
            jpeg_quality: None,
            noise_seed: 1,
        };
        assert_eq!(none.apply(img.clone()), img);
        let noisy = Effects {
            noise_sd: 4.0,
            ..none
        };
        let out = noisy.apply(img.clone());
        assert_ne!(out, img);
        assert_eq!(out, noisy.apply(img.clone()), "seeded");
        let mean: f64 = out.pixels().map(|p| f64::from(p.0[0])).sum::<f64>() / 1024.0;
        assert!((mean - 100.0).abs() < 0.6, "{mean}");
    }
}
