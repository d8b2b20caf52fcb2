//! The worst subjects' contact sheet (`worst.png`): for each, the front and side photos
//! with the detected points drawn as the review overlay draws them (crosses coloured by
//! confidence, labelled) and the truth points as small dots, so the failure's cause is
//! visible at a glance. A view the detector refused is crossed out in red.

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
        let (tw, th) = (f64::from(t.width()), f64::from(t.height()));
        let width = 4.0;
        draw_line(
            &mut t,
            PixelPoint::new(0.0, 0.0),
            PixelPoint::new(tw, th),
            width,
            REFUSED,
        );
        draw_line(
            &mut t,
            PixelPoint::new(tw, 0.0),
            PixelPoint::new(0.0, th),
            width,
            REFUSED,
        );
    }
    Ok(Some(t))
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
