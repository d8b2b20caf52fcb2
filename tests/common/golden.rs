//! Golden-image testing, reusable by every module's tests: a picture is compared with
//! `tests/golden/<name>.png` by mean absolute difference and by the share of pixels off by
//! more than a threshold, so that harmless last-bit differences (another CPU's libm, a
//! reordered sum) pass while a real change (a flipped texture, a missing triangle) fails.
//!
//! With `REGENERATE=1` in the environment the picture is written as the new golden instead;
//! a missing golden without it fails with a message saying how to create it.

use crate::error::{Error, Result};
use image::RgbImage;
use std::path::{Path, PathBuf};

/// The environment variable that turns comparisons into (re)writes.
pub const REGENERATE_VAR: &str = "REGENERATE";

/// How close a picture must be to its golden.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GoldenTolerance {
    /// Largest mean absolute difference over all channels of all pixels, in 0..255 levels.
    pub max_mean_abs: f64,
    /// A pixel is "off" when any channel differs by more than this many levels.
    pub pixel_threshold: u8,
    /// Largest share (0..1) of off pixels.
    pub max_off_share: f64,
}

impl Default for GoldenTolerance {
    /// Mean difference at most 1 level, at most 0.5 % of pixels off by more than 16 levels:
    /// loose enough for rounding differences along anti-aliased edges, tight enough that
    /// a shifted or recoloured feature of a few pixels' size fails.
    fn default() -> Self {
        Self {
            max_mean_abs: 1.0,
            pixel_threshold: 16,
            max_off_share: 0.005,
        }
    }
}

/// The measured difference between a picture and its golden.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GoldenDifference {
    /// Mean absolute difference per channel, levels.
    pub mean_abs: f64,
    /// Share of pixels with a channel off by more than the threshold.
    pub off_share: f64,
}

/// The outcome of [`compare_with_golden`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum GoldenOutcome {
    /// Compared; the difference is within the tolerance.
    Matches(GoldenDifference),
    /// Compared; the difference exceeds the tolerance.
    Differs(GoldenDifference),
    /// `REGENERATE=1`: the golden was written.
    Regenerated,
}

/// Where the golden of `name` lives: `tests/golden/<name>.png` in the crate.
pub fn golden_path(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests")
        .join("golden")
        .join(format!("{name}.png"))
}

/// Measures how far `image` is from `golden` (same size required).
///
/// # Errors
/// [`Error::Image`] naming `path` when the sizes differ.
pub fn difference(
    path: &Path,
    image: &RgbImage,
    golden: &RgbImage,
    pixel_threshold: u8,
) -> Result<GoldenDifference> {
    if image.dimensions() != golden.dimensions() {
        return Err(Error::Image {
            path: path.to_path_buf(),
            message: format!(
                "golden is {}x{}, the picture is {}x{}",
                golden.width(),
                golden.height(),
                image.width(),
                image.height()
            ),
        });
    }
    let mut total = 0u64;
    let mut off = 0u64;
    for (a, b) in image.pixels().zip(golden.pixels()) {
        let d = [0, 1, 2].map(|k| a.0[k].abs_diff(b.0[k]));
        total += d.iter().map(|&x| u64::from(x)).sum::<u64>();
        if d.iter().any(|&x| x > pixel_threshold) {
            off += 1;
        }
    }
    let pixels = (image.width() as f64) * (image.height() as f64);
    Ok(GoldenDifference {
        mean_abs: total as f64 / (3.0 * pixels.max(1.0)),
        off_share: off as f64 / pixels.max(1.0),
    })
}

/// Compares `image` with the golden `name`, or writes it when `REGENERATE=1`.
///
/// # Errors
/// [`Error::Image`] when the golden is missing (saying how to create it), unreadable or
/// of another size; [`Error::Io`] when regenerating cannot write.
pub fn compare_with_golden(
    name: &str,
    image: &RgbImage,
    tolerance: GoldenTolerance,
) -> Result<GoldenOutcome> {
    let path = golden_path(name);
    if std::env::var(REGENERATE_VAR).is_ok_and(|v| v == "1") {
        if let Some(dir) = path.parent() {
            crate::io::create_dir(dir)?;
        }
        crate::io::write_png_atomic(&path, &image::DynamicImage::ImageRgb8(image.clone()))?;
        return Ok(GoldenOutcome::Regenerated);
    }
    if !path.exists() {
        return Err(Error::Image {
            path: path.clone(),
            message: format!(
                "golden image missing; create it with `{REGENERATE_VAR}=1 cargo test` and \
                 commit it after looking at it"
            ),
        });
    }
    let golden = image::open(&path)
        .map_err(|e| Error::Image {
            path: path.clone(),
            message: format!("cannot read golden: {e}"),
        })?
        .to_rgb8();
    let d = difference(&path, image, &golden, tolerance.pixel_threshold)?;
    if d.mean_abs <= tolerance.max_mean_abs && d.off_share <= tolerance.max_off_share {
        Ok(GoldenOutcome::Matches(d))
    } else {
        Ok(GoldenOutcome::Differs(d))
    }
}

/// Asserts that `image` matches `tests/golden/<name>.png` within `tolerance`; with
/// `REGENERATE=1` writes the golden instead. On failure the picture is saved beside the
/// golden as `<name>.actual.png` for inspection.
///
/// # Panics
/// When the golden is missing, unreadable, of another size, or differs beyond the
/// tolerance: this is a test assertion.
pub fn assert_matches_golden(name: &str, image: &RgbImage, tolerance: GoldenTolerance) {
    match compare_with_golden(name, image, tolerance) {
        Ok(GoldenOutcome::Matches(_)) | Ok(GoldenOutcome::Regenerated) => {}
        Ok(GoldenOutcome::Differs(d)) => {
            let actual = golden_path(&format!("{name}.actual"));
            let saved = crate::io::write_png_atomic(
                &actual,
                &image::DynamicImage::ImageRgb8(image.clone()),
            )
            .is_ok();
            panic!(
                "{}: differs from the golden: mean abs {:.3} (max {}), {:.3} % of pixels off by \
                 more than {} (max {:.3} %){}; if the change is intended, rerun with {}=1",
                golden_path(name).display(),
                d.mean_abs,
                tolerance.max_mean_abs,
                100.0 * d.off_share,
                tolerance.pixel_threshold,
                100.0 * tolerance.max_off_share,
                if saved {
                    format!(", picture saved as {}", actual.display())
                } else {
                    String::new()
                },
                REGENERATE_VAR
            );
        }
        Err(e) => panic!("{e}"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use image::Rgb;

    #[test]
    fn a_missing_golden_fails_with_how_to_create_it() {
        if std::env::var(REGENERATE_VAR).is_ok() {
            return;
        }
        let img = RgbImage::new(4, 4);
        let err = compare_with_golden("no-such-golden-exists", &img, GoldenTolerance::default())
            .unwrap_err()
            .to_string();
        assert!(err.contains("REGENERATE=1"), "{err}");
        assert!(err.contains("no-such-golden-exists.png"), "{err}");
    }

    #[test]
    fn the_difference_counts_mean_levels_and_pixels_beyond_the_threshold() {
        let a = RgbImage::from_pixel(10, 10, Rgb([100, 100, 100]));
        let mut b = a.clone();
        b.put_pixel(0, 0, Rgb([130, 100, 100]));
        b.put_pixel(1, 0, Rgb([105, 100, 100]));
        let d = difference(Path::new("x.png"), &a, &b, 16).unwrap();
        assert!((d.mean_abs - 35.0 / 300.0).abs() < 1e-12);
        assert!((d.off_share - 0.01).abs() < 1e-12);
    }

    #[test]
    fn images_of_different_sizes_never_match() {
        let a = RgbImage::new(10, 10);
        let b = RgbImage::new(10, 11);
        let err = difference(Path::new("g.png"), &a, &b, 16)
            .unwrap_err()
            .to_string();
        assert!(err.contains("g.png") && err.contains("10x11"), "{err}");
    }
}
