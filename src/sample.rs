//! The bundled sample subject of `facefit demo` (`data/samples/s001/`): a known deformation
//! of the generic model, rendered by facefit's own renderer as an orthographic front and
//! left-profile photo pair, with its landmark file projected exactly from the truth.
//!
//! Until automatic detection exists the demo fits these landmarks; the photos supply the
//! texture. `cargo test` checks that the shipped files are what this module makes;
//! `REGENERATE=1 cargo test sample` rewrites them.

use crate::error::Result;
use crate::fit::projection::ViewProjection;
use crate::geometry::{Facing, PixelPoint, View};
use crate::landmarks::file::{LandmarkFile, Source, ViewInfo, Views};
use crate::landmarks::scheme::LandmarkId;
use crate::model::FaceModel;
use crate::render::camera::Camera;
use crate::render::raster::{Background, RenderSettings};
use crate::render::{render_face, FaceStyle};
use crate::subject::{typical_projections, visible_in, KnownDeformation};
use image::RgbImage;
use std::collections::BTreeMap;
use std::path::Path;

/// The sample's subject id and folder name.
pub const SAMPLE_ID: &str = "s001";
/// Photo size of the sample, pixels: a 0.8-megapixel portrait.
pub const SAMPLE_SIZE: (u32, u32) = (800, 1000);
/// The sample person's skin (sRGB): a medium tone.
const SAMPLE_SKIN: [u8; 3] = [200, 150, 118];
/// The sample person's iris: green-grey, so the iris sampling is visible in the demo.
const SAMPLE_IRIS: [u8; 3] = [88, 110, 84];
/// A light studio backdrop.
const SAMPLE_BACKGROUND: [u8; 3] = [214, 219, 224];

/// The sample person: a face with wider-set eyes, a longer nose, a narrower jaw and a
/// raised left mouth corner than the generic one.
pub fn sample_truth(generic: &FaceModel) -> FaceModel {
    KnownDeformation::default().apply(generic)
}

fn camera_for(p: &ViewProjection) -> Camera {
    let (w, h) = SAMPLE_SIZE;
    let offset = PixelPoint::new(p.tu, p.tv);
    match p.view {
        View::Front => Camera::front(w, h, p.scale, offset),
        View::Side => Camera::side(p.facing, w, h, p.scale, offset),
    }
}

/// The sample's two photos and landmark file (image hashes of the PNG bytes as written).
///
/// # Errors
/// If rendering or PNG encoding fails.
pub fn make_sample(generic: &FaceModel) -> Result<(Vec<u8>, Vec<u8>, LandmarkFile)> {
    let truth = sample_truth(generic);
    let (pf, ps) = typical_projections(Facing::Left);
    let style = FaceStyle {
        skin: SAMPLE_SKIN,
        iris: SAMPLE_IRIS,
        ..FaceStyle::default()
    };
    let settings = RenderSettings {
        background: Background::Colour(SAMPLE_BACKGROUND),
        ..RenderSettings::default()
    };
    let positions = truth.positions();
    let png = |img: RgbImage| -> Result<Vec<u8>> {
        let mut bytes = Vec::new();
        image::DynamicImage::ImageRgb8(img)
            .write_to(
                &mut std::io::Cursor::new(&mut bytes),
                image::ImageFormat::Png,
            )
            .map_err(|e| crate::Error::Image {
                path: "sample".into(),
                message: e.to_string(),
            })?;
        Ok(bytes)
    };
    let front = png(render_face(
        &truth,
        &positions,
        None,
        &style,
        &camera_for(&pf),
        &settings,
    )?
    .color)?;
    let side = png(render_face(
        &truth,
        &positions,
        None,
        &style,
        &camera_for(&ps),
        &settings,
    )?
    .color)?;
    let (w, h) = SAMPLE_SIZE;
    let hash = crate::landmarks::file::sha256_hex;
    let views = Views::new(
        Some(ViewInfo::new("front.png", w, h, Some(hash(&front)), None)),
        Some(ViewInfo::new(
            "side.png",
            w,
            h,
            Some(hash(&side)),
            Some(Facing::Left),
        )),
    );
    let positions: BTreeMap<LandmarkId, [Option<PixelPoint>; 2]> = LandmarkId::all()
        .map(|id| {
            let at = |p: &ViewProjection| {
                visible_in(p.view, p.facing, id).then(|| p.project(&truth.landmark_position(id).0))
            };
            (id, [at(&pf), at(&ps)])
        })
        .collect();
    let file = LandmarkFile::from_positions(SAMPLE_ID, views, Source::Manual, &positions)?;
    Ok((front, side, file))
}

/// The sample's folder in the source tree.
pub fn sample_dir() -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("data/samples")
        .join(SAMPLE_ID)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::generic::bundled_generic;

    #[test]
    fn the_bundled_sample_is_what_the_generator_makes() {
        let generic = bundled_generic().unwrap();
        let (front, side, file) = make_sample(&generic).unwrap();
        let dir = sample_dir();
        if std::env::var_os("REGENERATE").is_some() {
            crate::io::create_dir(&dir).unwrap();
            crate::io::write_atomic(&dir.join("front.png"), &front).unwrap();
            crate::io::write_atomic(&dir.join("side.png"), &side).unwrap();
            file.save(&dir.join("landmarks.json")).unwrap();
        }
        let shipped = LandmarkFile::load(&dir.join("landmarks.json")).unwrap();
        shipped.check_images(&dir).unwrap();
        assert_eq!(
            shipped, file,
            "REGENERATE=1 cargo test sample rewrites the sample"
        );
    }
}
