//! The photo's background: plain, a linear gradient or value noise between two muted
//! colours, drawn per view and painted at the photo's size.

use super::colour::{muted_colour, to_byte};
use super::noise::CachedNoise;
use crate::synth::rng::Rng;
use image::{Rgb, RgbImage};
use serde::Serialize;

/// The clean preset's backdrops: light, from a mid grey to near white, as a studio's
/// paper, a clinic's wall or the plain light background ID and passport photos ask for.
/// OpenCV's profile cascade finds a profile mostly when the backdrop in front of the face
/// is lighter than the face, as in the photos it was trained on.
pub(super) const CLEAN_BACKDROP_LIGHTNESS: [f64; 2] = [0.6, 0.95];

/// The hard preset's backdrops: any lightness from dark offices to white walls (darker
/// than many faces, so the silhouette's polarity cannot be assumed).
pub(super) const HARD_BACKDROP_LIGHTNESS: [f64; 2] = [0.15, 0.92];

/// What a background looks like.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "lowercase")]
pub enum Backdrop {
    /// One colour.
    Plain {
        /// sRGB.
        colour: [u8; 3],
    },
    /// A linear ramp between two colours.
    Gradient {
        /// sRGB at the start.
        from: [u8; 3],
        /// sRGB at the end.
        to: [u8; 3],
        /// Direction of the ramp in the image, degrees from +x (downwards positive).
        angle_deg: f64,
    },
    /// Smooth value noise between two colours.
    Noise {
        /// sRGB of the low values.
        from: [u8; 3],
        /// sRGB of the high values.
        to: [u8; 3],
        /// Size of the noise's cells, pixels.
        cell_px: f64,
        /// Seed of the lattice.
        seed: u64,
    },
}

impl Backdrop {
    /// The same backdrop for an image `factor` times the size (noise cells scale with it).
    pub fn scaled(&self, factor: f64) -> Backdrop {
        match *self {
            Backdrop::Noise {
                from,
                to,
                cell_px,
                seed,
            } => Backdrop::Noise {
                from,
                to,
                cell_px: cell_px * factor,
                seed,
            },
            other => other,
        }
    }
}

pub(super) fn backdrop(rng: &mut Rng, lightness: [f64; 2]) -> Backdrop {
    let colour = |rng: &mut Rng| muted_colour(rng, lightness);
    match rng.weighted(&[1.0, 1.0, 1.0]) {
        0 => Backdrop::Plain {
            colour: colour(rng),
        },
        1 => Backdrop::Gradient {
            from: colour(rng),
            to: colour(rng),
            angle_deg: rng.uniform(0.0, 360.0),
        },
        _ => Backdrop::Noise {
            from: colour(rng),
            to: colour(rng),
            cell_px: rng.uniform(12.0, 90.0),
            seed: rng.next_u64(),
        },
    }
}

/// The background image of `backdrop` at `width` x `height`.
pub fn backdrop_image(backdrop: &Backdrop, width: u32, height: u32) -> RgbImage {
    backdrop_image_into(backdrop, width, height, Vec::new())
}

/// [`backdrop_image`] painted into the memory of `reuse` (any length; every byte is
/// overwritten), which saves a fresh buffer's page faults when photos are made in a row.
pub fn backdrop_image_into(
    backdrop: &Backdrop,
    width: u32,
    height: u32,
    reuse: Vec<u8>,
) -> RgbImage {
    let mut buf = reuse;
    buf.resize(width as usize * height as usize * 3, 0);
    let row = width as usize * 3;
    let mix = |a: [u8; 3], b: [u8; 3], t: f64| {
        Rgb([0, 1, 2].map(|k| to_byte(f64::from(a[k]) + t * (f64::from(b[k]) - f64::from(a[k])))))
    };
    match *backdrop {
        Backdrop::Plain { colour } => fill_pixels(&mut buf, row, |_, _| Rgb(colour)),
        Backdrop::Gradient {
            from,
            to,
            angle_deg,
        } => {
            let (s, c) = angle_deg.to_radians().sin_cos();
            let (w, h) = (f64::from(width), f64::from(height));
            // Project the corners on the direction to normalise the ramp to [0, 1].
            let corners = [(0.0, 0.0), (w, 0.0), (0.0, h), (w, h)].map(|(x, y)| x * c + y * s);
            let lo = corners.iter().copied().fold(f64::INFINITY, f64::min);
            let hi = corners.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            fill_pixels(&mut buf, row, |x, y| {
                let t = ((f64::from(x) + 0.5) * c + (f64::from(y) + 0.5) * s - lo) / (hi - lo);
                mix(from, to, t)
            });
        }
        Backdrop::Noise {
            from,
            to,
            cell_px,
            seed,
        } => {
            let (mut coarse, mut fine) = (CachedNoise::new(seed), CachedNoise::new(seed ^ 1));
            fill_pixels(&mut buf, row, |x, y| {
                let (u, v) = (f64::from(x) / cell_px, f64::from(y) / cell_px);
                // Two octaves: blotches and a finer grain at a third of their weight.
                let t = 0.75 * coarse.at(u, v) + 0.25 * fine.at(4.0 * u, 4.0 * v);
                mix(from, to, t)
            });
        }
    }
    // `buf` was sized for the image, so this cannot fail; fall back to black.
    RgbImage::from_raw(width, height, buf).unwrap_or_else(|| RgbImage::new(width, height))
}

/// Sets every RGB pixel of `buf` (rows of `row` bytes) to `at(x, y)`, row by row as
/// `RgbImage::from_fn` goes (the noise's cached cell only saves time, in any order).
pub(super) fn fill_pixels(buf: &mut [u8], row: usize, mut at: impl FnMut(u32, u32) -> Rgb<u8>) {
    for (y, pixels) in buf.chunks_exact_mut(row.max(1)).enumerate() {
        for (x, px) in pixels.chunks_exact_mut(3).enumerate() {
            px.copy_from_slice(&at(x as u32, y as u32).0);
        }
    }
}
