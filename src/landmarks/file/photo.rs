//! The link between a landmark file and its photos: each view records the photo's upright
//! pixel size and sha256, so points placed on one photo are never applied to another.

use super::{LandmarkFile, ViewInfo};
use crate::error::{Error, Result};
use crate::geometry::{Facing, View};
use sha2::{Digest, Sha256};
use std::path::Path;

/// Number of hex digits of a sha256 shown in messages: enough to tell two photos apart at a
/// glance (48 bits), short enough to keep the message on one line.
pub(super) const SHORT_HASH_DIGITS: usize = 12;

impl ViewInfo {
    /// Describes the image at `path`: its file name (the photo-set layout keeps
    /// `landmarks.json` beside the photos; set [`ViewInfo::image`] otherwise), its pixel size
    /// from the header, and the sha256 of its bytes. `facing` is `Some` for a side view.
    ///
    /// # Errors
    /// [`Error::Io`] when the file cannot be read, [`Error::Image`] when its format or size
    /// cannot be recognised.
    pub fn for_image(path: &Path, facing: Option<Facing>) -> Result<ViewInfo> {
        ViewInfo::for_image_bytes(
            path,
            &crate::io::read(path, crate::io::ReadKind::Photo)?,
            facing,
        )
    }

    /// As [`ViewInfo::for_image`], from the bytes already read from `path` (callers that
    /// also decode the photo read it once).
    ///
    /// # Errors
    /// [`Error::Image`] when the format or size cannot be recognised.
    pub fn for_image_bytes(path: &Path, bytes: &[u8], facing: Option<Facing>) -> Result<ViewInfo> {
        let (width, height) = image_dimensions(path, bytes)?;
        let image = path
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .ok_or_else(|| Error::Image {
                path: path.to_path_buf(),
                message: "not a file name".into(),
            })?;
        Ok(ViewInfo::new(
            image,
            width,
            height,
            Some(sha256_hex(bytes)),
            facing,
        ))
    }
}

/// sha256 of `bytes` as 64 lower-case hex digits.
pub fn sha256_hex(bytes: &[u8]) -> String {
    Sha256::digest(bytes)
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect()
}

pub(super) fn short_hash(h: &str) -> &str {
    h.get(..SHORT_HASH_DIGITS).unwrap_or(h)
}

pub(super) fn image_dimensions(path: &Path, bytes: &[u8]) -> Result<(u32, u32)> {
    use image::ImageDecoder;
    let image_error = |message: String| Error::Image {
        path: path.to_path_buf(),
        message,
    };
    let mut decoder = image::ImageReader::new(std::io::Cursor::new(bytes))
        .with_guessed_format()
        .map_err(|e| image_error(format!("cannot read: {e}")))?
        .into_decoder()
        .map_err(|e| image_error(format!("cannot read the image size: {e}")))?;
    let (w, h) = decoder.dimensions();
    // Points are in upright pixels (crate::photo applies the EXIF orientation), so the
    // recorded size is the upright one: a quarter turn swaps width and height.
    use image::metadata::Orientation as O;
    let turned = matches!(
        decoder.orientation().unwrap_or(O::NoTransforms),
        O::Rotate90 | O::Rotate270 | O::Rotate90FlipH | O::Rotate270FlipH
    );
    Ok(if turned { (h, w) } else { (w, h) })
}

impl LandmarkFile {
    /// Checks that the photos named in `views`, where they exist relative to `dir`, are the
    /// ones the points were placed on: same pixel size and, when the file records one, the
    /// same sha256. A missing photo is not an error (the file may travel without them).
    ///
    /// # Errors
    /// [`Error::Image`] naming the photo, "this landmark file was made for another photo",
    /// with both sizes or both (short) hashes; [`Error::Io`] when a photo cannot be read.
    pub fn check_images(&self, dir: &Path) -> Result<()> {
        for view in View::ALL {
            let Some(info) = self.views.get(view) else {
                continue;
            };
            let path = dir.join(&info.image);
            if path.is_file() {
                self.check_image(
                    view,
                    &path,
                    &crate::io::read(&path, crate::io::ReadKind::Photo)?,
                )?;
            }
        }
        Ok(())
    }

    /// Checks one view's photo, already read from `path`, against the size and hash the
    /// file recorded for it (nothing to check when the file has no such view).
    ///
    /// # Errors
    /// As [`LandmarkFile::check_images`].
    pub fn check_image(&self, view: View, path: &Path, bytes: &[u8]) -> Result<()> {
        let Some(info) = self.views.get(view) else {
            return Ok(());
        };
        let mismatch = |detail: String| Error::Image {
            path: path.to_path_buf(),
            message: format!(
                "this landmark file was made for another photo ({view} view: {detail})"
            ),
        };
        let (width, height) = image_dimensions(path, bytes)?;
        if (width, height) != (info.width, info.height) {
            return Err(mismatch(format!(
                "{}x{} in the landmark file, {width}x{height} in the photo",
                info.width, info.height
            )));
        }
        if let Some(expected) = &info.sha256 {
            let actual = sha256_hex(bytes);
            if !expected.eq_ignore_ascii_case(&actual) {
                return Err(mismatch(format!(
                    "sha256 {} in the landmark file, {} of the photo",
                    short_hash(expected),
                    short_hash(&actual)
                )));
            }
        }
        Ok(())
    }
}
