//! Finding the face in a front photo: OpenCV's frontal-face cascades (Viola-Jones Haar and
//! LBP, trained on real photographs and shipped with OpenCV), then a skin model adapted to
//! that face's own colours. Cascades are the classical, dependable way to get a face box on
//! real photos of any skin tone and lighting; the skin model is learnt per photo from the
//! centre of the box (cheeks and nose) rather than fixed colour ranges, so it follows the
//! person, the light and the camera, and it degrades to a luminance model on grey photos.

use super::plane::{ycrcb, Plane, Window};
use crate::error::{Error, Result};
use image::RgbImage;
use opencv::core::{Mat, MatTraitManual, Rect, Scalar, Size, Vector, CV_8UC1};
use opencv::objdetect::CascadeClassifier;
use opencv::prelude::CascadeClassifierTrait;
use std::path::{Path, PathBuf};

/// A face box in working-image pixels (continuous coordinates).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FaceBox {
    /// Left edge.
    pub x: f64,
    /// Top edge.
    pub y: f64,
    /// Width.
    pub w: f64,
    /// Height.
    pub h: f64,
}

impl FaceBox {
    /// The point at fractions (fx, fy) of the box.
    pub fn at(&self, fx: f64, fy: f64) -> (f64, f64) {
        (self.x + fx * self.w, self.y + fy * self.h)
    }

    fn area(&self) -> f64 {
        self.w * self.h
    }

    fn overlaps(&self, o: &FaceBox) -> bool {
        self.x < o.x + o.w && o.x < self.x + self.w && self.y < o.y + o.h && o.y < self.y + self.h
    }
}

/// Tunables of face finding.
#[derive(Clone, Debug, PartialEq)]
pub struct FaceConfig {
    /// The folders searched for OpenCV's cascade files, in order.
    pub cascade_dirs: Vec<PathBuf>,
    /// Cascade files tried in order until one finds a face: Haar `alt2` (the most precise
    /// of OpenCV's frontal cascades), Haar `default` (more tolerant), LBP `improved`.
    pub cascades: Vec<String>,
    /// Scale step of the cascade's image pyramid; OpenCV's documented default 1.1.
    pub scale_factor: f64,
    /// Neighbouring detections needed to accept a face; OpenCV's default 3.
    pub min_neighbors: i32,
    /// Smallest face, as a fraction of the image's shorter side: a portrait's face fills
    /// far more; 10% still accepts a group photo's largest face.
    pub min_face_fraction: f64,
    /// The eye cascade (OpenCV's, trained with and without glasses).
    pub eye_cascade: String,
    /// Smallest eye, as a fraction of the face box width (an eye is ~0.2 of it).
    pub min_eye_fraction: f64,
    /// Face width (pixels) the eye cascade works at: eyes ~40 px wide, twice the
    /// cascade's 20 px window.
    pub eye_face_width: f64,
    /// Skin: the Mahalanobis distance (in the face's own colour statistics) below which a
    /// pixel counts as skin; 3 keeps ~97% of a Gaussian's mass in 3D.
    pub skin_distance: f64,
    /// Skin: how many times its own standard deviation luminance may vary, since light
    /// falls off across a face far more than its chroma changes.
    pub skin_luma_slack: f64,
}

impl Default for FaceConfig {
    fn default() -> Self {
        Self {
            cascade_dirs: vec![
                PathBuf::from("/usr/share/opencv4/haarcascades"),
                PathBuf::from("/usr/share/opencv4/lbpcascades"),
                PathBuf::from("/usr/local/share/opencv4/haarcascades"),
                PathBuf::from("/usr/local/share/opencv4/lbpcascades"),
                PathBuf::from("/usr/share/opencv/haarcascades"),
                PathBuf::from("/usr/share/opencv/lbpcascades"),
            ],
            cascades: vec![
                "haarcascade_frontalface_alt2.xml".into(),
                "haarcascade_frontalface_default.xml".into(),
                "lbpcascade_frontalface_improved.xml".into(),
            ],
            eye_cascade: "haarcascade_eye_tree_eyeglasses.xml".into(),
            min_eye_fraction: 0.1,
            eye_face_width: 200.0,
            scale_factor: 1.1,
            min_neighbors: 3,
            min_face_fraction: 0.1,
            skin_distance: 3.0,
            skin_luma_slack: 2.5,
        }
    }
}

/// The faces a photo shows, largest first.
#[derive(Clone, Debug)]
pub struct Faces {
    /// Distinct (non-overlapping) faces, largest first.
    pub boxes: Vec<FaceBox>,
    /// The cascade that found them.
    pub cascade: String,
}

thread_local! {
    /// Cascades already parsed on this thread: parsing OpenCV's XML costs more than a
    /// detection, and a batch detects many photos.
    static CASCADES: std::cell::RefCell<std::collections::BTreeMap<PathBuf, CascadeClassifier>> =
        const { std::cell::RefCell::new(std::collections::BTreeMap::new()) };
}

/// Runs `f` with the cascade at `path`, loading it on first use.
fn with_cascade<T>(path: &Path, f: impl FnOnce(&mut CascadeClassifier) -> Result<T>) -> Result<T> {
    CASCADES.with(|c| {
        let mut map = c.borrow_mut();
        if !map.contains_key(path) {
            let cc = CascadeClassifier::new(path.to_string_lossy().as_ref())?;
            map.insert(path.to_path_buf(), cc);
        }
        match map.get_mut(path) {
            Some(cc) => f(cc),
            None => Err(Error::OpenCv(format!(
                "cascade {} did not load",
                path.display()
            ))),
        }
    })
}

fn find_cascade(cfg: &FaceConfig, name: &str) -> Option<PathBuf> {
    cfg.cascade_dirs
        .iter()
        .map(|d| d.join(name))
        .find(|p| p.is_file())
}

/// An 8-bit OpenCV matrix of a plane, histogram-equalised so the cascades see the same
/// contrast under dim or bright light.
fn to_mat(gray: &Plane) -> Result<Mat> {
    let mut m = Mat::new_rows_cols_with_default(
        gray.height as i32,
        gray.width as i32,
        CV_8UC1,
        Scalar::all(0.0),
    )?;
    let bytes = m.data_bytes_mut()?;
    for (b, v) in bytes.iter_mut().zip(&gray.data) {
        *b = v.round().clamp(0.0, 255.0) as u8;
    }
    let mut eq = Mat::default();
    opencv::imgproc::equalize_hist(&m, &mut eq)?;
    Ok(eq)
}

/// Finds the faces of a front photo's working copy with the first cascade that finds a
/// face the eye cascade confirms (at least one eye in its upper part): a harshly lit or
/// turned face can be missed by one cascade while it fires on a patch of backdrop or
/// clothing, and the next cascade may find the real one. When no cascade's box is
/// confirmed (the eye cascade is not installed, or misses small or grey faces), the first
/// cascade's boxes are returned as before.
///
/// # Errors
/// [`Error::Invalid`] naming `photo` when no cascade file is installed; [`Error::OpenCv`]
/// when OpenCV fails. Finding no face is not an error here: `boxes` is empty.
pub fn find_faces(gray: &Plane, photo: &Path, cfg: &FaceConfig) -> Result<Faces> {
    let mat = to_mat(gray)?;
    let short = gray.width.min(gray.height) as f64;
    let min = (short * cfg.min_face_fraction).round().max(1.0) as i32;
    let mut any_cascade = false;
    let mut fallback: Option<Faces> = None;
    for name in &cfg.cascades {
        let Some(path) = find_cascade(cfg, name) else {
            continue;
        };
        any_cascade = true;
        let mut found = Vector::<Rect>::new();
        with_cascade(&path, |cc| {
            cc.detect_multi_scale(
                &mat,
                &mut found,
                cfg.scale_factor,
                cfg.min_neighbors,
                0,
                Size::new(min, min),
                Size::default(),
            )?;
            Ok(())
        })?;
        let mut boxes: Vec<FaceBox> = found
            .iter()
            .map(|r| FaceBox {
                x: f64::from(r.x),
                y: f64::from(r.y),
                w: f64::from(r.width),
                h: f64::from(r.height),
            })
            .collect();
        // Largest first; ties (equal areas) by position so the order is deterministic.
        boxes.sort_by(|a, b| {
            b.area()
                .total_cmp(&a.area())
                .then(a.y.total_cmp(&b.y))
                .then(a.x.total_cmp(&b.x))
        });
        let mut distinct: Vec<FaceBox> = Vec::new();
        for b in boxes {
            if !distinct.iter().any(|d| d.overlaps(&b)) {
                distinct.push(b);
            }
        }
        if distinct.is_empty() {
            continue;
        }
        let mut confirmed = Vec::new();
        for b in &distinct {
            if !find_eyes(gray, b, cfg)?.is_empty() {
                confirmed.push(*b);
            }
        }
        if !confirmed.is_empty() {
            return Ok(Faces {
                boxes: confirmed,
                cascade: name.clone(),
            });
        }
        if fallback.is_none() {
            fallback = Some(Faces {
                boxes: distinct,
                cascade: name.clone(),
            });
        }
    }
    if let Some(f) = fallback {
        return Ok(f);
    }
    if !any_cascade {
        return Err(Error::invalid(
            photo,
            format!(
                "no OpenCV face cascade found (looked for {} in {}); install opencv-data",
                cfg.cascades.join(", "),
                cfg.cascade_dirs
                    .iter()
                    .map(|d| d.display().to_string())
                    .collect::<Vec<_>>()
                    .join(", ")
            ),
        ));
    }
    Ok(Faces {
        boxes: Vec::new(),
        cascade: String::new(),
    })
}

/// Eye boxes inside the upper part of `face` found by OpenCV's eye cascade (the variant
/// trained to work with and without glasses); empty when the cascade is not installed.
///
/// # Errors
/// [`Error::OpenCv`] when OpenCV fails.
pub fn find_eyes(gray: &Plane, face: &FaceBox, cfg: &FaceConfig) -> Result<Vec<FaceBox>> {
    let Some(path) = find_cascade(cfg, &cfg.eye_cascade) else {
        return Ok(Vec::new());
    };
    // Only the upper part of the face, scaled so the face is `eye_face_width` wide: the
    // cascade's cost grows with the area and the number of scales searched.
    let (win, off) = gray.window(face.x, face.y, face.x + face.w, face.y + face.h * EYE_ROWS);
    let shrink = (face.w / cfg.eye_face_width).max(1.0);
    let small = if shrink > 1.0 {
        win.resampled(shrink)
    } else {
        win
    };
    let mat = to_mat(&small)?;
    let mut found = Vector::<Rect>::new();
    let min = (face.w / shrink * cfg.min_eye_fraction).round().max(1.0) as i32;
    with_cascade(&path, |cc| {
        cc.detect_multi_scale(
            &mat,
            &mut found,
            cfg.scale_factor,
            cfg.min_neighbors,
            0,
            Size::new(min, min),
            Size::default(),
        )?;
        Ok(())
    })?;
    Ok(found
        .iter()
        .map(|r| FaceBox {
            x: off.0 + f64::from(r.x) * shrink,
            y: off.1 + f64::from(r.y) * shrink,
            w: f64::from(r.width) * shrink,
            h: f64::from(r.height) * shrink,
        })
        .collect())
}

/// The part of the face box, from its top, the eye cascade searches: the eyes lie at ~40%
/// of its height, 60% leaves room for a tilted head.
const EYE_ROWS: f64 = 0.6;

/// The central part of a face box the skin statistics are learnt from, as box fractions
/// (x0, y0, x1, y1): the cheeks and nose between the eyes and the mouth, which are skin
/// on nearly every face (no hair, brows, eyes or lips, rarely a beard).
const SKIN_SAMPLE: (f64, f64, f64, f64) = (0.25, 0.5, 0.75, 0.68);

/// Smallest chroma standard deviation assumed (8-bit units): grey photos and flat
/// renders have almost none, and a zero would make every other pixel infinitely far.
const MIN_CHROMA_STD: f64 = 2.0;
/// Smallest luminance standard deviation assumed (8-bit units), for the same reason.
const MIN_LUMA_STD: f64 = 6.0;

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
    pub fn mask(&self, img: &RgbImage, sigma: f64, area: (f64, f64, f64, f64)) -> Window {
        let full = Plane::filled(img.width() as usize, img.height() as usize, 0.0);
        let (mut win, off) = full.window(area.0, area.1, area.2, area.3);
        for y in 0..win.height {
            for x in 0..win.width {
                let p = img
                    .get_pixel((x as f64 + off.0) as u32, (y as f64 + off.1) as u32)
                    .0;
                win.set(x, y, if self.distance(p) <= 1.0 { 1.0 } else { 0.0 });
            }
        }
        Window {
            plane: win.blurred(sigma),
            off,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_plain_wall_has_no_face() {
        let gray = Plane::filled(400, 300, 128.0);
        let faces = find_faces(&gray, Path::new("wall.png"), &FaceConfig::default()).unwrap();
        assert!(faces.boxes.is_empty());
    }

    #[test]
    fn the_skin_model_accepts_the_face_colour_and_rejects_the_background() {
        let img = RgbImage::from_fn(100, 100, |x, _| {
            if (20..80).contains(&x) {
                image::Rgb([200, 150, 118])
            } else {
                image::Rgb([214, 219, 224])
            }
        });
        let face = FaceBox {
            x: 20.0,
            y: 10.0,
            w: 60.0,
            h: 80.0,
        };
        let skin = SkinModel::learn(&img, &face, &FaceConfig::default());
        assert!(skin.distance([200, 150, 118]) < 0.1);
        assert!(skin.distance([214, 219, 224]) > 1.0);
    }

    #[test]
    fn a_missing_cascade_folder_is_named_in_the_error() {
        let cfg = FaceConfig {
            cascade_dirs: vec![PathBuf::from("/nonexistent/cascades")],
            ..FaceConfig::default()
        };
        let err = find_faces(&Plane::filled(50, 50, 0.0), Path::new("f.png"), &cfg)
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("/nonexistent/cascades") && err.starts_with("f.png"),
            "{err}"
        );
    }
}
