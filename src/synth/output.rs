//! A subject and a set written out: the photos, `truth.json` with every landmark's exact
//! pixel position and visibility, the thumbnails and the contact sheet.

use super::*;

/// Whether landmark `id` at `p` shows in `photo` (rendered from `meshes`): allowed by
/// the views' rules ([`crate::landmarks::scheme::visible_in`]) and not covered
/// ([`visibility::verdict`]).
pub fn truth_visible(
    photo: &SynthPhoto,
    meshes: &[Mesh],
    facing: Facing,
    id: LandmarkId,
    p: &Vector3<f64>,
) -> bool {
    crate::landmarks::scheme::visible_in(photo.view, facing, id)
        && visibility::verdict(&photo.frame, &photo.camera, meshes, p).visible()
}

pub(super) fn truth_file(
    id: &str,
    posed: &FaceModel,
    photos: &[SynthPhoto],
    meshes: &[Mesh],
    facing: Facing,
    under_hair: &dyn Fn(LandmarkId) -> bool,
) -> Result<LandmarkFile> {
    let info = |p: &SynthPhoto| {
        ViewInfo::new(
            p.file_name.clone(),
            p.camera.width,
            p.camera.height,
            Some(sha256_hex(&p.bytes)),
            (p.view == View::Side).then_some(facing),
        )
    };
    let views = Views::new(Some(info(&photos[0])), Some(info(&photos[1])));
    let points = LandmarkId::all()
        .map(|lid| {
            let p = posed.landmark_position(lid).0;
            // A point under the fringe is painted over in both views.
            let covered = under_hair(lid);
            let obs = |photo: &SynthPhoto| {
                if !covered && truth_visible(photo, meshes, facing, lid, &p) {
                    Observation::seen(photo.camera.project(&p).pixel, Source::Truth)
                } else {
                    Observation::hidden(Source::Truth)
                }
            };
            (
                lid,
                PointObservations::new(Some(obs(&photos[0])), Some(obs(&photos[1]))),
            )
        })
        .collect();
    LandmarkFile::new(id, views, points)
}

/// Encodes `image`; a PNG goes into `reuse`'s memory (its old bytes are dropped; a
/// recycled buffer has room for a photo, so the file does not grow by reallocation and
/// copying).
pub(super) fn encode(
    image: &RgbImage,
    format: PhotoFormat,
    jpeg: Option<u8>,
    id: &str,
    reuse: Vec<u8>,
) -> Result<Vec<u8>> {
    let fail = |e: image::ImageError| Error::Image {
        path: PathBuf::from(id),
        message: format!("cannot encode the photo: {e}"),
    };
    let jpeg_bytes = |q: u8| -> Result<Vec<u8>> {
        let mut bytes = Vec::new();
        image::codecs::jpeg::JpegEncoder::new_with_quality(&mut bytes, q)
            .encode_image(image)
            .map_err(fail)?;
        Ok(bytes)
    };
    match format {
        PhotoFormat::Jpg => jpeg_bytes(jpeg.unwrap_or(shot::CLEAN_JPEG_QUALITY)),
        PhotoFormat::Png => {
            let decoded;
            let pixels = match jpeg {
                // JPEG artefacts in a lossless file: compress, decode, store.
                Some(q) => {
                    decoded = image::load_from_memory_with_format(
                        &jpeg_bytes(q)?,
                        image::ImageFormat::Jpeg,
                    )
                    .map_err(fail)?
                    .to_rgb8();
                    &decoded
                }
                None => image,
            };
            let mut bytes = reuse;
            bytes.clear();
            let encoder = image::codecs::png::PngEncoder::new_with_quality(
                &mut bytes,
                image::codecs::png::CompressionType::Fast,
                // Paeth on every row: on these photos it was both faster than Adaptive
                // (8 vs 13 ms per 800 x 1000 photo) and smaller (260 vs 330 kB for Up).
                image::codecs::png::FilterType::Paeth,
            );
            image::ImageEncoder::write_image(
                encoder,
                pixels.as_raw(),
                pixels.width(),
                pixels.height(),
                image::ExtendedColorType::Rgb8,
            )
            .map_err(fail)?;
            Ok(bytes)
        }
    }
}

/// Writes `subject` as `dir/<id>/front.*`, `side.*` and `truth.json` (photos first, the
/// truth last, each atomically, so a truth file always has its photos).
///
/// # Errors
/// [`Error::Io`] naming the file that could not be written.
pub fn write_subject(dir: &Path, subject: &SynthSubject) -> Result<PathBuf> {
    let folder = dir.join(&subject.id);
    crate::io::create_dir(&folder)?;
    for p in &subject.photos {
        crate::io::write_atomic(&folder.join(&p.file_name), &p.bytes)?;
    }
    subject.truth.save(&folder.join(TRUTH_FILE))?;
    Ok(folder)
}

/// The truth file's name in a subject folder.
pub const TRUTH_FILE: &str = "truth.json";

/// Thumbnail height of the contact sheet, pixels.
pub const THUMB_HEIGHT: u32 = 250;
/// Subjects per contact-sheet row (each shows front and side).
pub const SHEET_COLUMNS: usize = 4;
/// Colour of seen truth points on the contact sheet: green, visible on skin and hair.
pub(super) const SHEET_POINT: [u8; 3] = [40, 230, 60];

/// Front and side of one subject, scaled to [`THUMB_HEIGHT`], truth points dotted.
///
/// # Errors
/// [`Error::Image`] naming the photo when its encoded bytes cannot be decoded.
pub fn thumbnails(subject: &SynthSubject) -> Result<[RgbImage; 2]> {
    let make = |p: &SynthPhoto| -> Result<RgbImage> {
        let img = image::load_from_memory(&p.bytes)
            .map_err(|e| Error::Image {
                path: PathBuf::from(&subject.id).join(&p.file_name),
                message: e.to_string(),
            })?
            .to_rgb8();
        let f = f64::from(THUMB_HEIGHT) / f64::from(img.height());
        let w = ((f64::from(img.width()) * f).round() as u32).max(1);
        let mut t =
            image::imageops::resize(&img, w, THUMB_HEIGHT, image::imageops::FilterType::Triangle);
        for (_, obs) in subject.truth.observations_in(p.view) {
            if let Some(q) = obs.position() {
                crate::render::draw_dot(
                    &mut t,
                    PixelPoint::new(q.x * f, q.y * f),
                    1.2,
                    SHEET_POINT,
                );
            }
        }
        Ok(t)
    };
    Ok([make(&subject.photos[0])?, make(&subject.photos[1])?])
}

/// A grid of subjects' thumbnails, [`SHEET_COLUMNS`] subjects (front, side) per row.
pub fn contact_sheet(thumbs: &[[RgbImage; 2]]) -> RgbImage {
    let (tw, th) = thumbs
        .first()
        .map_or((1, 1), |t| (t[0].width(), t[0].height()));
    let cols = SHEET_COLUMNS.min(thumbs.len().max(1));
    let rows = thumbs.len().div_ceil(cols).max(1);
    let mut sheet = RgbImage::from_pixel(
        (cols as u32) * 2 * tw,
        (rows as u32) * th,
        image::Rgb([0, 0, 0]),
    );
    for (i, pair) in thumbs.iter().enumerate() {
        let (c, r) = ((i % cols) as i64, (i / cols) as i64);
        for (k, t) in pair.iter().enumerate() {
            let x = (2 * c + k as i64) * i64::from(tw);
            image::imageops::overlay(&mut sheet, t, x, r * i64::from(th));
        }
    }
    sheet
}

/// The file name of the contact sheet written beside the subject folders.
pub const CONTACT_SHEET_FILE: &str = "contact-sheet.png";

/// Makes and writes subjects `0..count` of the set `seed` into `out`, in parallel;
/// returns the subject folders and, when asked, the contact sheet.
///
/// # Errors
/// The first subject's failure (by index), naming the file.
pub fn write_set(
    config: &SynthConfig,
    seed: u64,
    count: u64,
    out: &Path,
    with_sheet: bool,
) -> Result<(Vec<PathBuf>, Option<RgbImage>)> {
    let generic = crate::model::generic::bundled_generic()?;
    let library = ExpressionSet::bundled()?;
    let maker = Synthesiser::new(&generic, &library, config)?;
    crate::io::create_dir(out)?;
    let results: Vec<Result<(PathBuf, Option<[RgbImage; 2]>)>> = (0..count)
        .into_par_iter()
        .map(|i| {
            let subject = maker.subject(seed, i)?;
            let folder = write_subject(out, &subject)?;
            let thumbs = if with_sheet {
                Some(thumbnails(&subject)?)
            } else {
                None
            };
            maker.recycle(subject);
            Ok((folder, thumbs))
        })
        .collect();
    let mut folders = Vec::new();
    let mut thumbs = Vec::new();
    for r in results {
        let (f, t) = r?;
        folders.push(f);
        thumbs.extend(t);
    }
    let sheet = with_sheet.then(|| contact_sheet(&thumbs));
    Ok((folders, sheet))
}
