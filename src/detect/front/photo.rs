//! A whole front photo read: the face found on a small copy (searched again larger, or its
//! box moved onto its eyes, when no eye confirms it), the features measured on a crop
//! around it at a fixed face width, and the reading retried on turned copies when it
//! looks rolled or weak. Working on a crop keeps a small face's detail in a large photo.

use super::regress::{self, Regression};
use super::{face, roll, FaceFound};
use crate::detect::{plane, prior, working_copy, DetectConfig, ViewDetection};
use crate::error::{Error, Result};
use crate::geometry::{Facing, PixelPoint, View};
use crate::landmarks::scheme::LandmarkId;
use crate::model::FaceModel;
use image::RgbImage;
use std::collections::BTreeMap;
use std::path::Path;

/// Whether the first face of `f` was confirmed by the eye cascade.
pub(crate) fn confirmed(f: &face::Faces) -> bool {
    f.eyes.first().is_some_and(|e| !e.is_empty())
}

/// The faces of `img` found on a [`DetectConfig::cascade_long_side`] copy, searched again
/// on a [`DetectConfig::confirm_long_side`] copy when one was found there but none
/// confirmed, and when neither copy confirmed one, the first box moved to where its eyes
/// are ([`face::recentre`]); with the factor from that copy's pixels to `img`'s.
///
/// # Errors
/// OpenCV failures, or no face cascade installed.
pub(crate) fn faces_in(
    img: &RgbImage,
    photo: &Path,
    cfg: &DetectConfig,
) -> Result<(face::Faces, f64)> {
    let (small, factor) = working_copy(img, cfg.cascade_long_side);
    let faces = face::find_faces(&plane::Plane::luma(&small), photo, &cfg.front.face)?;
    // No box at all: the larger copy would not find one either, since each cascade pass
    // searches a copy reduced to the same size from either (its smallest face is a fixed
    // part of the photo); only its eyes have more pixels, for confirming a box. A photo
    // without a face was searched twice for nothing, in each of its five readings.
    if confirmed(&faces) || faces.boxes.is_empty() {
        return Ok((faces, factor));
    }
    // What is returned counts the searches of both copies.
    let mut searches = faces.searches;
    let mut copies = Vec::new();
    if factor > 1.0 && cfg.confirm_long_side > cfg.cascade_long_side {
        let (larger, larger_factor) = working_copy(img, cfg.confirm_long_side);
        let gray = plane::Plane::luma(&larger);
        let again = face::find_faces(&gray, photo, &cfg.front.face)?;
        searches += again.searches;
        if confirmed(&again) {
            return Ok((face::Faces { searches, ..again }, larger_factor));
        }
        copies.push((gray, again, larger_factor));
    }
    // Still unconfirmed: the eyes may lie just beside a cascade's box. Each copy's first
    // box is tried on that copy, the larger (more detail) first.
    copies.push((plane::Plane::luma(&small), faces.clone(), factor));
    for (gray, found, f) in &copies {
        let Some(first) = found.boxes.first() else {
            continue;
        };
        if let Some((b, eyes)) = face::recentre(gray, first, &cfg.front.face)? {
            let faces = face::Faces {
                boxes: vec![b],
                eyes: vec![eyes],
                cascade: found.cascade.clone(),
                searches,
            };
            return Ok((faces, *f));
        }
    }
    Ok((face::Faces { searches, ..faces }, factor))
}

/// Detects the front points of a full-size photo; positions in its pixels. Read upright
/// first, then, when that reading looks rolled or weak, on copies turned about the photo's
/// centre, keeping the most confident reading ([`roll`]); each reading as
/// [`detect_front_upright`].
///
/// # Errors
/// [`Error::NoFace`] naming `photo` when no reading finds a face; OpenCV failures.
pub fn detect_front_photo(
    img: &RgbImage,
    photo: &Path,
    manual: &BTreeMap<LandmarkId, PixelPoint>,
    generic: &FaceModel,
    cfg: &DetectConfig,
) -> Result<ViewDetection> {
    let first = match detect_front_upright(img, photo, manual, generic, cfg) {
        Ok(d) => Some(d),
        Err(Error::NoFace(_)) => None,
        Err(e) => return Err(e),
    };
    let turns = roll::turns_to_try(first.as_ref(), &cfg.roll);
    let mut best: Option<(f64, ViewDetection)> = first.map(|d| (roll::mean_confidence(&d), d));
    for degrees in turns {
        let turn = roll::Turn::about_centre(img.width(), img.height(), degrees);
        let turned = turn.apply(img)?;
        let manual_turned = roll::manual_forward(manual, &turn);
        let d = match detect_front_upright(&turned, photo, &manual_turned, generic, cfg) {
            Ok(d) => d.moved(|p| turn.back(p)),
            Err(Error::NoFace(_)) => continue,
            Err(e) => return Err(e),
        };
        let score = roll::mean_confidence(&d);
        if best.as_ref().is_none_or(|(b, _)| score > *b) {
            let mut d = d;
            d.warnings.push(format!(
                "{}: the upright reading was rolled or weak; points read on a copy turned by {degrees:.0} degrees",
                photo.display()
            ));
            best = Some((score, d));
        }
    }
    let (_, mut d) = best.ok_or_else(|| Error::NoFace(photo.to_path_buf()))?;
    if cfg.front.regression == Regression::Bundled {
        regress::refine(img, &mut d, manual, regress::Regressor::bundled()?)?;
    }
    Ok(d)
}

/// Detects the front points of a full-size photo as it stands; positions in its pixels.
/// The face is found on the working copy, then the features are measured on a crop around it taken from
/// the full-size photo and scaled so the face box is [`DetectConfig::face_width`] pixels
/// wide (never enlarged): a face that fills a tenth of a large photo keeps its detail.
///
/// # Errors
/// [`Error::NoFace`] naming `photo` when there is no face; OpenCV failures.
pub fn detect_front_upright(
    img: &RgbImage,
    photo: &Path,
    manual: &BTreeMap<LandmarkId, PixelPoint>,
    generic: &FaceModel,
    cfg: &DetectConfig,
) -> Result<ViewDetection> {
    // The cascade runs on a smaller copy still: the box only seeds the crop below.
    let (faces, factor) = faces_in(img, photo, cfg)?;
    let Some(b) = faces.boxes.first().copied() else {
        return Err(Error::NoFace(photo.to_path_buf()));
    };
    // The crop, in full-size pixels: the box grown by `crop_margin` box sizes each way.
    let (bx, by, bw, bh) = (b.x * factor, b.y * factor, b.w * factor, b.h * factor);
    let m = cfg.crop_margin;
    let (iw, ih) = (f64::from(img.width()), f64::from(img.height()));
    let x0 = (bx - m * bw).max(0.0).floor();
    let y0 = (by - m * bh).max(0.0).floor();
    let x1 = (bx + (1.0 + m) * bw).min(iw).ceil();
    let y1 = (by + (1.0 + m) * bh).min(ih).ceil();
    let part = (x0 as u32, y0 as u32, (x1 - x0) as u32, (y1 - y0) as u32);
    let shrink = (bw / cfg.face_width).max(1.0);
    let (cw, ch) = (
        ((f64::from(part.2) / shrink).round() as u32).max(1),
        ((f64::from(part.3) / shrink).round() as u32).max(1),
    );
    let work = if shrink > 1.0 {
        plane::shrink_part(img, part, cw, ch)
    } else {
        image::imageops::crop_imm(img, part.0, part.1, part.2, part.3).to_image()
    };
    let sx = (x1 - x0) / f64::from(work.width());
    let sy = (y1 - y0) / f64::from(work.height());
    let face_in_crop = face::FaceBox {
        x: (bx - x0) / sx,
        y: (by - y0) / sy,
        w: bw / sx,
        h: bh / sy,
    };
    let manual_crop = manual
        .iter()
        .map(|(id, p)| (*id, PixelPoint::new((p.x - x0) / sx, (p.y - y0) / sy)))
        .collect();
    let prior = prior::ShapePrior::new(generic, View::Front, Facing::Left);
    // The eye boxes that confirmed the face, in the crop's pixels (none: searched there).
    let to_crop = |e: &face::FaceBox| face::FaceBox {
        x: (e.x * factor - x0) / sx,
        y: (e.y * factor - y0) / sy,
        w: e.w * factor / sx,
        h: e.h * factor / sy,
    };
    let eyes: Vec<face::FaceBox> = faces
        .eyes
        .first()
        .map(|e| e.iter().map(to_crop).collect())
        .unwrap_or_default();
    let found = FaceFound {
        face: face_in_crop,
        eyes: &eyes,
    };
    let mut d = super::detect_front(&work, &found, photo, &manual_crop, &prior, &cfg.front)?;
    if faces.boxes.len() > 1 {
        d.warnings.push(format!(
            "{}: {} faces found; using the largest",
            photo.display(),
            faces.boxes.len()
        ));
    }
    Ok(d.moved(|p| PixelPoint::new(x0 + p.x * sx, y0 + p.y * sy)))
}
