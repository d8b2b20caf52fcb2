//! The worst subjects' contact sheet (`worst.png`): for each, the front and side photos
//! with the detected points drawn as the review overlay draws them (crosses coloured by
//! confidence, labelled) and the truth points as small dots, so the failure's cause is
//! visible at a glance. A view the detector refused is crossed out in red.
//!
//! A reference evaluation's photos are single views, not pairs: their sheet is a grid of
//! single thumbnails ([`reference_sheet`]), each cell as wide as the widest, with a photo
//! that could not be read shown as a grey cell crossed out.

use crate::detect::overlay::draw_overlay;
use crate::error::{Error, Result};
use crate::geometry::{PixelPoint, View};
use crate::landmarks::file::LandmarkFile;
use crate::render::{draw_dot, draw_line};
use crate::synth::{contact_sheet, TRUTH_FILE};
use image::RgbImage;
use std::path::Path;

/// Thumbnail height, pixels: the overlay's labels stay legible at two rows of four.
pub const SHEET_THUMB_HEIGHT: u32 = 360;
/// Truth dots: cyan, apart from the overlay's green-to-red confidence colours and blue.
const TRUTH_DOT: [u8; 3] = [0, 230, 230];
/// The refused view's cross.
const REFUSED: [u8; 3] = [230, 0, 30];
/// Photos per row of a reference sheet: four, as many as a synthetic sheet's subjects.
const REFERENCE_COLUMNS: usize = 4;
/// The cell of a photo that could not be read: mid grey, its aspect a front photo's 4:5.
const UNREAD_GREY: u8 = 96;
const UNREAD_ASPECT: f64 = 0.8;

fn thumbnail(
    dir: &Path,
    truth: &LandmarkFile,
    detected: Option<&LandmarkFile>,
    view: View,
) -> Result<Option<RgbImage>> {
    let Some(info) = truth.view(view) else {
        return Ok(None);
    };
    let photo = crate::photo::load_photo(&dir.join(&info.image))?;
    let mut img = match detected.filter(|d| d.has_view(view)) {
        Some(d) => draw_overlay(&photo, d, view)?,
        None => photo,
    };
    let radius = (f64::from(img.height()) / 300.0).max(1.5);
    for (_, o) in truth.observations_in(view) {
        if let Some(p) = o.position() {
            draw_dot(&mut img, p, radius, TRUTH_DOT);
        }
    }
    let f = f64::from(SHEET_THUMB_HEIGHT) / f64::from(img.height());
    let w = ((f64::from(img.width()) * f).round() as u32).max(1);
    let mut t = image::imageops::resize(
        &img,
        w,
        SHEET_THUMB_HEIGHT,
        image::imageops::FilterType::Triangle,
    );
    if !detected.is_some_and(|d| d.has_view(view)) {
        cross_out(&mut t);
    }
    Ok(Some(t))
}

/// Two red diagonals across `t`: the view was refused.
fn cross_out(t: &mut RgbImage) {
    let (tw, th) = (f64::from(t.width()), f64::from(t.height()));
    let width = 4.0;
    draw_line(
        t,
        PixelPoint::new(0.0, 0.0),
        PixelPoint::new(tw, th),
        width,
        REFUSED,
    );
    draw_line(
        t,
        PixelPoint::new(tw, 0.0),
        PixelPoint::new(0.0, th),
        width,
        REFUSED,
    );
}

/// The contact sheet of reference `photos` (worst first), their detected landmarks in
/// `out/<photo>/landmarks.json`: the detected points over the photo, the reference points
/// as dots. `None` when `photos` is empty.
///
/// # Errors
/// A detected landmark file that cannot be read, naming it.
pub fn reference_sheet(
    out: &Path,
    photos: &[&super::reference::ReferencePhoto],
) -> Result<Option<RgbImage>> {
    let mut thumbs = Vec::new();
    for p in photos {
        let det_path = out.join(&p.out_key).join(super::DETECTED_FILE);
        let detected = if det_path.is_file() {
            Some(LandmarkFile::load(&det_path)?)
        } else {
            None
        };
        // A photo that cannot be read was reported as failed; its cell says so.
        let t = thumbnail(&p.dir, &p.truth, detected.as_ref(), p.view())
            .ok()
            .flatten()
            .unwrap_or_else(|| {
                let w = (f64::from(SHEET_THUMB_HEIGHT) * UNREAD_ASPECT).round() as u32;
                let mut t =
                    RgbImage::from_pixel(w, SHEET_THUMB_HEIGHT, image::Rgb([UNREAD_GREY; 3]));
                cross_out(&mut t);
                t
            });
        thumbs.push(t);
    }
    Ok((!thumbs.is_empty()).then(|| grid(&thumbs, REFERENCE_COLUMNS)))
}

/// Thumbnails of one height in rows of `cols`, each centred in a cell as wide as the
/// widest, on black.
fn grid(thumbs: &[RgbImage], cols: usize) -> RgbImage {
    let cw = thumbs.iter().map(RgbImage::width).max().unwrap_or(1);
    let ch = thumbs.iter().map(RgbImage::height).max().unwrap_or(1);
    let cols = cols.min(thumbs.len()).max(1);
    let rows = thumbs.len().div_ceil(cols).max(1);
    let mut sheet = RgbImage::from_pixel(cols as u32 * cw, rows as u32 * ch, image::Rgb([0, 0, 0]));
    for (i, t) in thumbs.iter().enumerate() {
        let (c, r) = ((i % cols) as i64, (i / cols) as i64);
        let x = c * i64::from(cw) + i64::from((cw - t.width()) / 2);
        image::imageops::overlay(&mut sheet, t, x, r * i64::from(ch));
    }
    sheet
}

/// The contact sheet of `ids` (worst first): `set/<id>/` photos and truth, `out/<id>/`
/// detected landmarks. `None` when `ids` is empty.
///
/// # Errors
/// A photo or landmark file that cannot be read, naming it.
pub fn worst_sheet(set: &Path, out: &Path, ids: &[String]) -> Result<Option<RgbImage>> {
    let mut thumbs = Vec::new();
    for id in ids {
        let dir = set.join(id);
        let truth = LandmarkFile::load(&dir.join(TRUTH_FILE))?;
        let det_path = out.join(id).join(super::DETECTED_FILE);
        let detected = if det_path.is_file() {
            Some(LandmarkFile::load(&det_path)?)
        } else {
            None
        };
        let pair = [View::Front, View::Side].map(|v| thumbnail(&dir, &truth, detected.as_ref(), v));
        let [f, s] = pair;
        match (f?, s?) {
            (Some(f), Some(s)) if f.height() == s.height() => thumbs.push([f, s]),
            _ => {
                return Err(Error::invalid(
                    dir.join(TRUTH_FILE),
                    "the contact sheet needs both a front and a side view",
                ))
            }
        }
    }
    Ok((!thumbs.is_empty()).then(|| contact_sheet(&thumbs)))
}
