//! Reading photos: any JPEG or PNG, upright by its EXIF orientation, refused with one clear
//! line when it is corrupt, truncated or unreasonably large.
//!
//! A command that needs a photo's bytes (for a hash) and its pixels reads and decodes it
//! once into a [`LoadedPhoto`] and hands that to every stage ([`SubjectPhotos`] holds a
//! subject's two): a 1-megapixel PNG costs milliseconds to decode, and a batch of thousands
//! of subjects should pay that once per photo, not once per stage.

use crate::error::{Error, Result};
use crate::geometry::View;
use image::{ImageDecoder, ImageFormat, ImageReader, RgbImage};
use std::path::{Path, PathBuf};

/// Largest photo accepted, in pixels: 100 megapixels, above any camera's output in common
/// use (a 6000 x 8000 frame is 48 MP), and small enough that decoding it cannot exhaust
/// memory (3 bytes a pixel: 300 MB).
pub const MAX_PIXELS: u64 = 100_000_000;

/// Reads a photo as 8-bit RGB, rotated upright by its EXIF orientation.
///
/// # Errors
/// [`Error::Io`] when the file cannot be read; otherwise those of [`decode_photo`].
pub fn load_photo(path: &Path) -> Result<RgbImage> {
    decode_photo(path, &crate::io::read(path, crate::io::ReadKind::Photo)?)
}

/// Decodes a photo's bytes, already read from `path`, as 8-bit RGB rotated upright by its
/// EXIF orientation. Callers that also hash the file read it once and pass the bytes here.
///
/// # Errors
/// [`Error::Image`] naming `path` when the bytes are not a decodable image (corrupt,
/// truncated, an unknown format) or exceed [`MAX_PIXELS`].
pub fn decode_photo(path: &Path, bytes: &[u8]) -> Result<RgbImage> {
    #[cfg(test)]
    crate::io::counted::DECODES.note(path);
    let bad = |message: String| Error::Image {
        path: path.to_path_buf(),
        message,
    };
    let mut reader = ImageReader::new(std::io::Cursor::new(bytes))
        .with_guessed_format()
        .map_err(|e| Error::io(path, e))?;
    if reader.format().is_none() {
        // Unrecognised content: go by the extension, so a .png that is not one is reported
        // as an unreadable image rather than as an unknown format.
        if let Ok(f) = ImageFormat::from_path(path) {
            reader.set_format(f);
        }
    }
    if reader.format().is_none() {
        return Err(bad("not a JPEG or PNG image".into()));
    }
    // The JPEG decoder fills a cut-off file's missing rows with grey and reports success;
    // a photo half grey would be fitted as if it were whole, so refuse it here.
    if reader.format() == Some(ImageFormat::Jpeg) && !jpeg_is_complete(bytes) {
        return Err(bad(
            "not a readable image (corrupt or truncated?): the JPEG data ends before its end marker".into(),
        ));
    }
    let mut decoder = reader
        .into_decoder()
        .map_err(|e| bad(format!("not a readable image (corrupt or truncated?): {e}")))?;
    let (w, h) = decoder.dimensions();
    if u64::from(w) * u64::from(h) > MAX_PIXELS {
        return Err(bad(format!(
            "image is {w} x {h} pixels, above the limit of {} megapixels",
            MAX_PIXELS / 1_000_000
        )));
    }
    if w == 0 || h == 0 {
        return Err(bad(format!("image is {w} x {h} pixels")));
    }
    let orientation = decoder
        .orientation()
        .unwrap_or(image::metadata::Orientation::NoTransforms);
    let mut img = image::DynamicImage::from_decoder(decoder).map_err(|e| {
        bad(format!(
            "cannot decode the image (corrupt or truncated?): {e}"
        ))
    })?;
    img.apply_orientation(orientation);
    Ok(img.to_rgb8())
}

/// A photo read and decoded once: where it came from, its bytes (for the hashes a landmark
/// file and a batch record) and its upright pixels (for detection, the texture and the
/// review pictures).
#[derive(Clone, Debug)]
pub struct LoadedPhoto {
    /// The file it was read from (named in errors).
    pub path: PathBuf,
    /// The file's bytes.
    pub bytes: Vec<u8>,
    /// The decoded photo, upright by its EXIF orientation.
    pub image: RgbImage,
}

impl LoadedPhoto {
    /// Reads and decodes the photo at `path`.
    ///
    /// # Errors
    /// As [`load_photo`].
    pub fn load(path: &Path) -> Result<LoadedPhoto> {
        LoadedPhoto::decode(path, crate::io::read(path, crate::io::ReadKind::Photo)?)
    }

    /// Decodes `bytes`, already read from `path`, keeping them.
    ///
    /// # Errors
    /// As [`decode_photo`].
    pub fn decode(path: &Path, bytes: Vec<u8>) -> Result<LoadedPhoto> {
        let image = decode_photo(path, &bytes)?;
        Ok(LoadedPhoto {
            path: path.to_path_buf(),
            bytes,
            image,
        })
    }
}

/// A subject's photos, each read and decoded once.
#[derive(Clone, Debug, Default)]
pub struct SubjectPhotos {
    /// The front photo.
    pub front: Option<LoadedPhoto>,
    /// The side photo.
    pub side: Option<LoadedPhoto>,
}

impl SubjectPhotos {
    /// Reads and decodes the given photos, front first.
    ///
    /// # Errors
    /// As [`load_photo`], for the first photo that cannot be read or decoded.
    pub fn load(front: Option<&Path>, side: Option<&Path>) -> Result<SubjectPhotos> {
        Ok(SubjectPhotos {
            front: front.map(LoadedPhoto::load).transpose()?,
            side: side.map(LoadedPhoto::load).transpose()?,
        })
    }

    /// The photo of `view`, if given.
    pub fn get(&self, view: View) -> Option<&LoadedPhoto> {
        match view {
            View::Front => self.front.as_ref(),
            View::Side => self.side.as_ref(),
        }
    }
}

/// Whether a JPEG's marker structure runs to its end-of-image marker: segments are skipped
/// by their lengths and entropy-coded data (where a 0xFF byte is always followed by 0x00 or
/// a restart marker) is scanned to the next marker, so an embedded thumbnail's end marker
/// is not mistaken for the photo's. Bytes after the end marker (some phones append data)
/// are allowed.
fn jpeg_is_complete(bytes: &[u8]) -> bool {
    const MARKER: u8 = 0xFF;
    const END_OF_IMAGE: u8 = 0xD9;
    const START_OF_SCAN: u8 = 0xDA;
    const STUFFED_ZERO: u8 = 0x00;
    const RESTARTS: std::ops::RangeInclusive<u8> = 0xD0..=0xD7;
    // After the start-of-image marker FF D8.
    let mut i = 2;
    while i + 1 < bytes.len() {
        if bytes[i] != MARKER {
            return false;
        }
        let kind = bytes[i + 1];
        i += 2;
        match kind {
            // Fill bytes before a marker.
            MARKER => i -= 1,
            END_OF_IMAGE => return true,
            k if RESTARTS.contains(&k) => {}
            _ => {
                let Some(len) = bytes.get(i..i + 2) else {
                    return false;
                };
                i += usize::from(u16::from_be_bytes([len[0], len[1]]));
                if kind == START_OF_SCAN {
                    // Entropy-coded data up to the next marker that is not a stuffed zero
                    // or a restart.
                    loop {
                        let Some(b) = bytes.get(i..i + 2) else {
                            return false;
                        };
                        if b[0] == MARKER && b[1] != STUFFED_ZERO && !RESTARTS.contains(&b[1]) {
                            break;
                        }
                        i += 1;
                    }
                }
            }
        }
    }
    false
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `img` encoded as a JPEG.
    fn jpeg(img: RgbImage) -> Vec<u8> {
        let mut bytes = Vec::new();
        image::DynamicImage::ImageRgb8(img)
            .write_to(
                &mut std::io::Cursor::new(&mut bytes),
                image::ImageFormat::Jpeg,
            )
            .unwrap();
        bytes
    }

    #[test]
    fn a_truncated_jpeg_is_refused_naming_the_file() {
        let dir = tempfile::tempdir().unwrap();
        let img = RgbImage::from_fn(64, 48, |x, y| image::Rgb([x as u8 * 4, y as u8 * 5, 90]));
        let bytes = jpeg(img);
        let path = dir.path().join("front.jpg");
        std::fs::write(&path, &bytes[..bytes.len() / 2]).unwrap();
        let err = load_photo(&path).unwrap_err().to_string();
        assert!(
            err.contains("front.jpg") && err.contains("truncated"),
            "{err}"
        );
    }

    #[test]
    fn a_photo_sized_jpeg_cut_anywhere_is_refused_and_a_whole_one_loads() {
        let dir = tempfile::tempdir().unwrap();
        let img = RgbImage::from_fn(400, 300, |x, y| {
            image::Rgb([(x % 251) as u8, (y % 241) as u8, ((x * y) % 239) as u8])
        });
        let bytes = jpeg(img);
        let path = dir.path().join("side.jpg");
        std::fs::write(&path, &bytes).unwrap();
        assert_eq!(load_photo(&path).unwrap().dimensions(), (400, 300));
        let mut trailing = bytes.clone();
        trailing.extend_from_slice(b"appended by a phone");
        std::fs::write(&path, &trailing).unwrap();
        assert!(load_photo(&path).is_ok(), "bytes after the end marker");
        for keep in [bytes.len() / 2, bytes.len() - 2, bytes.len() * 9 / 10] {
            std::fs::write(&path, &bytes[..keep]).unwrap();
            let err = load_photo(&path).unwrap_err().to_string();
            assert!(
                err.contains("side.jpg") && err.contains("truncated"),
                "{keep}: {err}"
            );
        }
    }

    #[test]
    fn a_text_file_is_not_an_image() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("side.png");
        std::fs::write(&path, "hello").unwrap();
        let err = load_photo(&path).unwrap_err().to_string();
        assert!(
            err.contains("side.png") && err.contains("not a readable image"),
            "{err}"
        );
    }

    /// A 40 x 20 JPEG whose EXIF says "rotate 90 degrees clockwise to view" (orientation 6).
    fn jpeg_turned_a_quarter() -> Vec<u8> {
        let img = RgbImage::from_fn(40, 20, |x, _| image::Rgb([x as u8 * 6, 80, 80]));
        let bytes = jpeg(img);
        // APP1: "Exif\0\0", little-endian TIFF header, one IFD entry 0x0112 = 6.
        let mut app1 = vec![0xFF, 0xE1, 0x00, 0x22];
        app1.extend_from_slice(b"Exif\0\0II\x2a\0\x08\0\0\0\x01\0");
        app1.extend_from_slice(&[
            0x12, 0x01, 0x03, 0x00, 0x01, 0, 0, 0, 0x06, 0, 0, 0, 0, 0, 0, 0,
        ]);
        let mut out = bytes[..2].to_vec();
        out.extend_from_slice(&app1);
        out.extend_from_slice(&bytes[2..]);
        out
    }

    #[test]
    fn a_photo_is_turned_upright_by_its_exif_orientation() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("turned.jpg");
        std::fs::write(&path, jpeg_turned_a_quarter()).unwrap();
        assert_eq!(load_photo(&path).unwrap().dimensions(), (20, 40));
        let info = crate::landmarks::file::ViewInfo::for_image(&path, None).unwrap();
        assert_eq!(
            (info.width, info.height),
            (20, 40),
            "the landmark file records the upright size"
        );
    }

    #[test]
    fn a_good_png_loads_with_its_size() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("ok.png");
        RgbImage::new(30, 20).save(&path).unwrap();
        assert_eq!(load_photo(&path).unwrap().dimensions(), (30, 20));
    }
}
