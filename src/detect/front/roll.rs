//! A head tilted sideways (rolled in the image plane) detected on a copy turned upright.
//!
//! The front detectors search around where an upright generic face puts each feature, and
//! OpenCV's frontal-face cascades were trained on upright faces; both tolerate a few
//! degrees of roll, not fifteen. On copies of the public-domain real photos whose heads
//! were then rolled 15 to 20 degrees in all (Biden's already leans about 11) the points
//! moved by 0.2 to 0.5 eye-corner distances on average (under 0.02 up to about 12
//! degrees), and Biden's turned 12 degrees further had no face at all. A real photo's head
//! can lean that far, so the front photo is detected upright first and, when that reading
//! looks rolled or weak, again on copies turned about the photo's centre:
//! - by the tilt of the pupils' line when it exceeds [`RollConfig::retry_tilt_deg`] (the
//!   pupils are usually still right at that roll, the features below them are not);
//! - by plus and minus [`RollConfig::turn_deg`] when the reading's mean confidence is below
//!   [`RollConfig::retry_confidence`] (at twenty degrees even the pupils can be wrong, and
//!   then so is their tilt), and twice that too when no face was found at all.
//!
//! The reading with the highest mean point confidence is kept, its points turned back into
//! the photo's pixels. Photos whose first reading is level and confident, nearly all of
//! them, cost nothing more.

use crate::detect::ViewDetection;
use crate::error::{Error, Result};
use crate::geometry::{PixelPoint, Side};
use crate::landmarks::scheme::{LandmarkId, Lateral};
use image::RgbImage;
use std::collections::BTreeMap;

/// When a front reading is tried again on turned copies of the photo.
#[derive(Clone, Debug, PartialEq)]
pub struct RollConfig {
    /// Tilt of the pupils' line above which the photo is read again turned level, degrees:
    /// eight, above the synthetic presets' camera roll (at most 5.5 degrees of pupil tilt
    /// on 800 front photos, 600 of them hard, so none of them pays) and below the roll
    /// where the real photos' features began to go wrong (12 to 15 degrees).
    pub retry_tilt_deg: f64,
    /// Mean point confidence below which the photo is read again turned both ways by
    /// [`Self::turn_deg`]: 0.45, the lowest 2% of 800 synthetic front readings (clean and
    /// hard), which held four of their five failures; a real photo at twenty degrees of
    /// roll read 0.39 to 0.42, upright 0.54 to 0.55.
    pub retry_confidence: f64,
    /// The turn tried each way for a weak reading, degrees (doubled too when no face was
    /// found): fifteen, within the frontal cascades' tolerance of either neighbour, so
    /// thirty degrees of roll comes within fifteen of a try.
    pub turn_deg: f64,
}

impl Default for RollConfig {
    fn default() -> Self {
        Self {
            retry_tilt_deg: 8.0,
            retry_confidence: 0.45,
            turn_deg: 15.0,
        }
    }
}

impl RollConfig {
    /// Never tried again: the photo is read upright only.
    pub fn off() -> Self {
        Self {
            retry_tilt_deg: f64::INFINITY,
            retry_confidence: 0.0,
            turn_deg: 0.0,
        }
    }
}

/// A turn of the photo about its centre: `turned = c + R(angle) (photo - c)` in pixel
/// coordinates (y down, so a positive angle turns the picture clockwise).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Turn {
    /// The angle, degrees.
    pub degrees: f64,
    centre: (f64, f64),
}

impl Turn {
    /// The turn by `degrees` about the centre of a `width` x `height` photo.
    pub fn about_centre(width: u32, height: u32, degrees: f64) -> Turn {
        Turn {
            degrees,
            centre: (f64::from(width) / 2.0, f64::from(height) / 2.0),
        }
    }

    fn rotate(&self, p: PixelPoint, sign: f64) -> PixelPoint {
        let (s, c) = (sign * self.degrees.to_radians()).sin_cos();
        let (dx, dy) = (p.x - self.centre.0, p.y - self.centre.1);
        PixelPoint::new(
            self.centre.0 + c * dx - s * dy,
            self.centre.1 + s * dx + c * dy,
        )
    }

    /// Where a photo pixel position lands in the turned copy.
    pub fn forward(&self, p: PixelPoint) -> PixelPoint {
        self.rotate(p, 1.0)
    }

    /// Where a turned copy's pixel position lies in the photo.
    pub fn back(&self, p: PixelPoint) -> PixelPoint {
        self.rotate(p, -1.0)
    }

    /// The photo turned, same size, the corners that come from outside it filled with the
    /// nearest edge pixels (a constant fill would draw an edge across the backdrop).
    ///
    /// # Errors
    /// [`Error::OpenCv`] when OpenCV fails.
    pub fn apply(&self, img: &RgbImage) -> Result<RgbImage> {
        use opencv::core::{Mat, MatTraitConstManual, Scalar, Size, BORDER_REPLICATE, CV_64F};
        use opencv::prelude::*;
        let (w, h) = (img.width(), img.height());
        let src = Mat::new_rows_cols_with_data(h as i32, w as i32 * 3, img.as_raw())?;
        let src = src.reshape(3, h as i32)?;
        // OpenCV's pixel (i, j) is at our (i + 0.5, j + 0.5): the same turn written in its
        // coordinates, `q' = R p' + (c - 0.5) - R (c - 0.5)`.
        let (s, c) = self.degrees.to_radians().sin_cos();
        let (cx, cy) = (self.centre.0 - 0.5, self.centre.1 - 0.5);
        let m = [
            [c, -s, cx - (c * cx - s * cy)],
            [s, c, cy - (s * cx + c * cy)],
        ];
        let mut mat = Mat::new_rows_cols_with_default(2, 3, CV_64F, Scalar::all(0.0))?;
        for (r, row) in m.iter().enumerate() {
            for (k, v) in row.iter().enumerate() {
                *mat.at_2d_mut::<f64>(r as i32, k as i32)? = *v;
            }
        }
        let mut dst = Mat::default();
        opencv::imgproc::warp_affine(
            &src,
            &mut dst,
            &mat,
            Size::new(w as i32, h as i32),
            opencv::imgproc::INTER_LINEAR,
            BORDER_REPLICATE,
            Scalar::all(0.0),
        )?;
        RgbImage::from_raw(w, h, dst.data_bytes()?.to_vec())
            .ok_or_else(|| Error::OpenCv("a turned photo came back the wrong size".into()))
    }
}

/// The tilt of the line from the subject's right pupil to the left, degrees (positive: the
/// left pupil, on the image's right, lower); `None` without both pupils.
pub fn pupil_tilt_deg(d: &ViewDetection) -> Option<f64> {
    let at = |side| d.position(LandmarkId::Lateral(side, Lateral::Pupil));
    let (r, l) = (at(Side::Right)?, at(Side::Left)?);
    Some((l.y - r.y).atan2(l.x - r.x).to_degrees())
}

/// The mean confidence of a reading's seen points (0 with none).
pub fn mean_confidence(d: &ViewDetection) -> f64 {
    let c: Vec<f64> = d.seen().map(|(_, _, c)| c).collect();
    c.iter().sum::<f64>() / c.len().max(1) as f64
}

/// The turns to try after a first, upright reading (`None`: no face was found).
pub fn turns_to_try(first: Option<&ViewDetection>, cfg: &RollConfig) -> Vec<f64> {
    let t = cfg.turn_deg;
    match first {
        None if t > 0.0 => vec![t, -t, 2.0 * t, -2.0 * t],
        None => Vec::new(),
        Some(d) => {
            let mut turns = Vec::new();
            // Turning by minus the tilt levels the pupils.
            if let Some(tilt) = pupil_tilt_deg(d).filter(|a| a.abs() > cfg.retry_tilt_deg) {
                turns.push(-tilt);
            }
            if mean_confidence(d) < cfg.retry_confidence && t > 0.0 {
                turns.extend([t, -t]);
            }
            turns
        }
    }
}

/// `manual` points of the photo, in the turned copy's pixels.
pub fn manual_forward(
    manual: &BTreeMap<LandmarkId, PixelPoint>,
    turn: &Turn,
) -> BTreeMap<LandmarkId, PixelPoint> {
    manual
        .iter()
        .map(|(id, p)| (*id, turn.forward(*p)))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::detect::Finding;

    #[test]
    fn a_point_turned_and_back_is_where_it_was() {
        let t = Turn::about_centre(640, 480, 17.0);
        let p = PixelPoint::new(100.25, 400.5);
        let q = t.back(t.forward(p));
        assert!(q.distance(p) < 1e-9, "{q:?}");
        // A positive turn is clockwise in the picture: a point right of the centre moves
        // down.
        let r = t.forward(PixelPoint::new(420.0, 240.0));
        assert!(r.y > 240.0 && r.x < 420.0, "{r:?}");
    }

    #[test]
    fn the_turned_photo_moves_a_bright_dot_where_forward_says() {
        let mut img = RgbImage::from_pixel(200, 150, image::Rgb([0, 0, 0]));
        // A 2 x 2 dot whose centre is at (150, 50) in continuous pixels.
        for (x, y) in [(149, 49), (150, 49), (149, 50), (150, 50)] {
            img.put_pixel(x, y, image::Rgb([255, 255, 255]));
        }
        let turn = Turn::about_centre(200, 150, 30.0);
        let out = turn.apply(&img).unwrap();
        let (mut sx, mut sy, mut sw) = (0.0, 0.0, 0.0);
        for (x, y, p) in out.enumerate_pixels() {
            let v = f64::from(p[0]);
            sx += v * (f64::from(x) + 0.5);
            sy += v * (f64::from(y) + 0.5);
            sw += v;
        }
        let found = PixelPoint::new(sx / sw, sy / sw);
        let want = turn.forward(PixelPoint::new(150.0, 50.0));
        assert!(found.distance(want) < 0.05, "{found:?} {want:?}");
    }

    #[test]
    fn a_level_confident_reading_is_not_tried_again() {
        let mut points = BTreeMap::new();
        for (side, x, y) in [(Side::Right, 100.0, 100.0), (Side::Left, 200.0, 104.0)] {
            points.insert(
                LandmarkId::Lateral(side, Lateral::Pupil),
                Finding::Seen {
                    position: PixelPoint::new(x, y),
                    confidence: 0.8,
                },
            );
        }
        let level = ViewDetection {
            points,
            facing: None,
            facing_confidence: None,
            warnings: Vec::new(),
            ..ViewDetection::default()
        };
        let cfg = RollConfig::default();
        assert!(turns_to_try(Some(&level), &cfg).is_empty());
        // Tilted by 20 degrees: turned back by 20.
        let mut tilted = level.clone();
        let turn = Turn::about_centre(300, 300, 20.0);
        tilted = tilted.moved(|p| turn.back(p));
        let turns = turns_to_try(Some(&tilted), &cfg);
        let expected = -(-20.0 + 4f64.atan2(100.0).to_degrees());
        assert_eq!(turns.len(), 1, "{turns:?}");
        assert!((turns[0] - expected).abs() < 1e-9, "{turns:?} {expected}");
        // No face: both ways, once and twice the turn.
        assert_eq!(turns_to_try(None, &cfg), vec![15.0, -15.0, 30.0, -30.0]);
    }
}
