//! Reading photos: any JPEG or PNG, upright by its EXIF orientation, refused with one clear
//! line when it is corrupt, truncated or unreasonably large.

use crate::error::{Error, Result};
use image::{ImageDecoder, ImageFormat, ImageReader, RgbImage};
use std::path::Path;

/// Largest photo accepted, in pixels: 100 megapixels, above any camera's output in common
/// use (a 6000 x 8000 frame is 48 MP), and small enough that decoding it cannot exhaust
/// memory (3 bytes a pixel: 300 MB).
pub const MAX_PIXELS: u64 = 100_000_000;

/// Reads a photo as 8-bit RGB, rotated upright by its EXIF orientation.
///
/// # Errors
/// [`Error::Io`] when the file cannot be read; otherwise those of [`decode_photo`].
pub fn load_photo(path: &Path) -> Result<RgbImage> {
    decode_photo(path, &crate::io::read(path)?)
}

/// Decodes a photo's bytes, already read from `path`, as 8-bit RGB rotated upright by its
/// EXIF orientation. Callers that also hash the file read it once and pass the bytes here.
///
/// # Errors
/// [`Error::Image`] naming `path` when the bytes are not a decodable image (corrupt,
/// truncated, an unknown format) or exceed [`MAX_PIXELS`].
pub fn decode_photo(path: &Path, bytes: &[u8]) -> Result<RgbImage> {
    let bad = |message: String| Error::Image {
        path: path.to_path_buf(),
        message,
    };
    let mut reader = ImageReader::new(std::io::Cursor::new(bytes));
    // As ImageReader::open does: the extension names the format when the content does not,
    // so a damaged file is reported by the decoder of the format it claims to be.
    if let Ok(format) = ImageFormat::from_path(path) {
        reader.set_format(format);
    }
    let reader = reader
        .with_guessed_format()
        .map_err(|e| Error::io(path, e))?;
    if reader.format().is_none() {
        return Err(bad("not a JPEG or PNG image".into()));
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_truncated_jpeg_is_refused_naming_the_file() {
        let dir = tempfile::tempdir().unwrap();
        let img = RgbImage::from_fn(64, 48, |x, y| image::Rgb([x as u8 * 4, y as u8 * 5, 90]));
        let mut bytes = Vec::new();
        image::DynamicImage::ImageRgb8(img)
            .write_to(
                &mut std::io::Cursor::new(&mut bytes),
                image::ImageFormat::Jpeg,
            )
            .unwrap();
        let path = dir.path().join("front.jpg");
        std::fs::write(&path, &bytes[..bytes.len() / 2]).unwrap();
        let err = load_photo(&path).unwrap_err().to_string();
        assert!(
            err.contains("front.jpg") && err.contains("truncated"),
            "{err}"
        );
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
        let mut bytes = Vec::new();
        image::DynamicImage::ImageRgb8(img)
            .write_to(
                &mut std::io::Cursor::new(&mut bytes),
                image::ImageFormat::Jpeg,
            )
            .unwrap();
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
