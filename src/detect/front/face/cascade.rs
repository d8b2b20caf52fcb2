//! OpenCV's cascade classifiers: loaded once per thread, run on 8-bit histogram-equalised
//! copies of a plane, their detections returned as boxes in the caller's pixels.

use super::{FaceBox, FaceConfig};
use crate::detect::plane::Plane;
use crate::error::{Error, Result};
use opencv::core::{Mat, MatTraitConst, MatTraitManual, Rect, Scalar, Size, Vector, CV_8UC1};
use opencv::objdetect::CascadeClassifier;
use opencv::prelude::{CascadeClassifierTrait, CascadeClassifierTraitConst};
use std::path::{Path, PathBuf};

thread_local! {
    /// Cascades already parsed on this thread: parsing OpenCV's XML costs more than a
    /// detection, and a batch detects many photos.
    static CASCADES: std::cell::RefCell<std::collections::BTreeMap<PathBuf, CascadeClassifier>> =
        const { std::cell::RefCell::new(std::collections::BTreeMap::new()) };
}

/// Runs `f` with the cascade at `path`, loading it on first use.
pub(crate) fn with_cascade<T>(
    path: &Path,
    f: impl FnOnce(&mut CascadeClassifier) -> Result<T>,
) -> Result<T> {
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

pub(super) fn find_cascade(cfg: &FaceConfig, name: &str) -> Option<PathBuf> {
    cfg.cascade_dirs
        .iter()
        .map(|d| d.join(name))
        .find(|p| p.is_file())
}

/// An 8-bit OpenCV matrix of a plane.
pub(crate) fn to_mat8(gray: &Plane) -> Result<Mat> {
    let mut m = Mat::new_rows_cols_with_default(
        gray.height as i32,
        gray.width as i32,
        CV_8UC1,
        Scalar::all(0.0),
    )?;
    let bytes = m.data_bytes_mut()?;
    for (b, v) in bytes.iter_mut().zip(&gray.data) {
        *b = round_to_u8(*v);
    }
    Ok(m)
}

/// `v` rounded half away from zero and clamped to 0..=255, as `v.round().clamp(0.0,
/// 255.0) as u8` (NaN gives 0) without the call to the C library's `roundf` that
/// `round` compiles to on baseline x86-64, most of the conversion's cost.
pub(super) fn round_to_u8(v: f32) -> u8 {
    // The saturating cast truncates towards zero and sends NaN to 0; the fraction left,
    // `v - whole`, is exact for any float in 0..=255.
    let v = v.clamp(0.0, 255.0);
    let whole = v as u8;
    if v - f32::from(whole) >= 0.5 {
        whole + 1
    } else {
        whole
    }
}

/// `m` histogram-equalised so the cascades see the same contrast under dim or bright
/// light.
pub(crate) fn equalised(m: &Mat) -> Result<Mat> {
    let mut eq = Mat::default();
    opencv::imgproc::equalize_hist(m, &mut eq)?;
    Ok(eq)
}

/// `m` reduced by `shrink` (>= 1) with pixel-area averaging; a copy when 1.
pub(super) fn reduced(m: &Mat, shrink: f64) -> Result<Mat> {
    if shrink <= 1.0 {
        return Ok(m.clone());
    }
    let w = ((f64::from(m.cols()) / shrink).round() as i32).max(1);
    let h = ((f64::from(m.rows()) / shrink).round() as i32).max(1);
    let mut out = Mat::default();
    opencv::imgproc::resize(
        m,
        &mut out,
        Size::new(w, h),
        0.0,
        0.0,
        opencv::imgproc::INTER_AREA,
    )?;
    Ok(out)
}

/// The cascade's detections on `mat` between `min` and `max` pixels (0 = no limit), as
/// boxes scaled by `back` into the caller's pixels and shifted by `off`.
pub(super) fn cascade_boxes(
    path: &Path,
    mat: &Mat,
    cfg: &FaceConfig,
    step: f64,
    (min, max): (f64, f64),
    back: f64,
    off: (f64, f64),
) -> Result<Vec<FaceBox>> {
    let mut found = Vector::<Rect>::new();
    let size = |v: f64| v.round().max(0.0) as i32;
    with_cascade(path, |cc| {
        cc.detect_multi_scale(
            mat,
            &mut found,
            step,
            cfg.min_neighbors,
            0,
            Size::new(size(min).max(1), size(min).max(1)),
            Size::new(size(max), size(max)),
        )?;
        Ok(())
    })?;
    Ok(found
        .iter()
        .map(|r| FaceBox {
            x: off.0 + f64::from(r.x) * back,
            y: off.1 + f64::from(r.y) * back,
            w: f64::from(r.width) * back,
            h: f64::from(r.height) * back,
        })
        .collect())
}

/// The cascade's own window width (pixels): the face size it was trained at.
pub(super) fn window_width(path: &Path) -> Result<f64> {
    with_cascade(path, |cc| {
        Ok(f64::from(cc.get_original_window_size()?.width).max(1.0))
    })
}
