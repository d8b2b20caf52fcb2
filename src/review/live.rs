//! The live result: after every change the subject is refitted with the shared pipeline
//! ([`crate::pipeline::fit_subject`], the same code `facefit fit` runs, so the page shows
//! exactly the face a fit would give) and rendered from the front, the side, three-quarter
//! and with an expression. Fitting takes longer than a drag, so it runs on one worker
//! thread: requests that arrive while it is busy are coalesced into one refit of the
//! latest file, and the page polls a generation counter to know when new renders exist.
//! The photos stay decoded between refits ([`super::photos`]). The spoken clip is not
//! rendered here: the refit hands its fitted face to [`super::speech`], which renders the
//! clip only when the page asks for it.

use super::photos::{Missing, PhotoCache};
use super::speech::SpeakingFace;
use crate::anim::expression::ExpressionSet;
use crate::anim::muscle::deform;
use crate::error::Result;
use crate::fit::projection::ViewProjection;
use crate::geometry::{Side, View};
use crate::landmarks::file::LandmarkFile;
use crate::model::FaceModel;
use crate::pipeline::{fit_subject_with_photos, FitOptions};
use crate::render::camera::ViewPreset;
use crate::render::raster::RenderSettings;
use crate::render::{preset_camera, render_face, FaceStyle};
use std::collections::BTreeMap;
use std::path::Path;

/// Settings of the live result.
#[derive(Clone, Debug, PartialEq)]
pub struct LiveConfig {
    /// The fitter's and texture's settings.
    pub fit: FitOptions,
    /// Width and height of each render, pixels.
    pub render_size: (u32, u32),
    /// The expression shown beside the neutral views (a name in the bundled library).
    pub expression: String,
}

/// Texture atlas size of the live refit: 512 texels is plenty for renders a few hundred
/// pixels high, and much faster to build than the fit command's 1024.
pub const LIVE_TEXTURE_SIZE: u32 = 512;

impl Default for LiveConfig {
    /// The fitter's defaults with a [`LIVE_TEXTURE_SIZE`] atlas, 240 x 300 renders (four
    /// fit side by side under the photos on a laptop screen, at the photos' 4:5 portrait
    /// shape), and happiness, the expression that moves the most muscles visibly.
    fn default() -> Self {
        let mut fit = FitOptions::default();
        fit.texture.size = LIVE_TEXTURE_SIZE;
        Self {
            fit,
            render_size: (240, 300),
            expression: "happiness".into(),
        }
    }
}

/// The renders' names, in the order the page shows them.
pub fn render_names(config: &LiveConfig) -> Vec<String> {
    ["front", "side", "three_quarter"]
        .iter()
        .map(|s| s.to_string())
        .chain(std::iter::once(config.expression.clone()))
        .collect()
}

/// One refit's outcome.
#[derive(Clone, Debug)]
pub struct LiveResult {
    /// PNG bytes per render name.
    pub renders: BTreeMap<String, Vec<u8>>,
    /// The projections the fitter recovered, for the page's height guides.
    pub projections: BTreeMap<View, ViewProjection>,
    /// The fit's warnings for the operator.
    pub warnings: Vec<String>,
    /// Milliseconds the fit and renders took.
    pub elapsed_ms: f64,
}

/// Fits the subject of `landmarks`, with its photos from `cache`, and renders it; hands
/// back the fitted face too, for the spoken clip ([`super::speech`]), which is rendered
/// only when the page asks for it.
///
/// # Errors
/// Whatever [`fit_subject_with_photos`] refuses (too few points, photos that do not match), or a
/// render or PNG encoding failure.
pub fn refit(
    generic: &FaceModel,
    expressions: &ExpressionSet,
    landmarks: &Path,
    config: &LiveConfig,
    cache: &PhotoCache,
) -> Result<(LiveResult, SpeakingFace)> {
    let start = std::time::Instant::now();
    let named = LandmarkFile::load(landmarks)?;
    let photos = cache.photos(&named, landmarks, Missing::Skip)?;
    let (file, fitted) = fit_subject_with_photos(generic, landmarks, &photos, &config.fit)?;
    let model = &fitted.fitted.model;
    let neutral = model.positions();
    let contractions = expressions.get(&config.expression)?;
    let expressive = deform(model, contractions);
    let style = FaceStyle {
        iris: fitted.iris,
        ..FaceStyle::default()
    };
    let settings = RenderSettings::default();
    let (w, h) = config.render_size;
    let texture = Some(&fitted.texture.atlas);
    let presets = [
        ("front".to_string(), ViewPreset::Front, &neutral),
        (
            "side".to_string(),
            ViewPreset::Side(file.facing()),
            &neutral,
        ),
        (
            "three_quarter".to_string(),
            ViewPreset::ThreeQuarter(Side::Left),
            &neutral,
        ),
        (config.expression.clone(), ViewPreset::Front, &expressive),
    ];
    let mut renders = BTreeMap::new();
    for (name, preset, positions) in presets {
        // Framed on the neutral face so the expression's render lines up with the front one.
        let camera = preset_camera(&neutral, preset, w, h)?;
        let frame = render_face(model, positions, texture, &style, &camera, &settings)?;
        let path = Path::new(&name).with_extension("png");
        let mut bytes = Vec::new();
        image::DynamicImage::ImageRgb8(frame.color)
            .write_to(
                &mut std::io::Cursor::new(&mut bytes),
                image::ImageFormat::Png,
            )
            .map_err(|e| crate::Error::Image {
                path,
                message: format!("cannot encode PNG: {e}"),
            })?;
        renders.insert(name, bytes);
    }
    let mut warnings = fitted.fitted.report.warnings.clone();
    warnings.extend(fitted.warnings.iter().cloned());
    let result = LiveResult {
        renders,
        projections: fitted.fitted.report.projections.clone(),
        warnings,
        elapsed_ms: start.elapsed().as_secs_f64() * 1e3,
    };
    let face = SpeakingFace {
        model: fitted.fitted.model,
        texture: fitted.texture.atlas,
        iris: fitted.iris,
    };
    Ok((result, face))
}

/// The line `v_to = a * v_from + b` on which a point at height `v_from` in one photo lies
/// in the other, from the two photos' projections (both orthographic, sharing the model's
/// y: `v = -scale * y + tv`).
pub fn height_map(from: &ViewProjection, to: &ViewProjection) -> (f64, f64) {
    let a = to.scale / from.scale;
    (a, to.tv - a * from.tv)
}

/// Fewest shared points for a least-squares height line: two fix a line.
const MIN_SHARED_POINTS: usize = 2;

/// The same line when there is no fit yet, by least squares over the heights of points
/// both photos show, `pairs` of (v in `from`, v in `to`).
pub fn height_map_from_pairs(pairs: &[(f64, f64)]) -> Option<(f64, f64)> {
    if pairs.len() < MIN_SHARED_POINTS {
        return None;
    }
    let n = pairs.len() as f64;
    let (sx, sy) = pairs
        .iter()
        .fold((0.0, 0.0), |(a, b), (x, y)| (a + x, b + y));
    let (mx, my) = (sx / n, sy / n);
    let (sxx, sxy) = pairs.iter().fold((0.0, 0.0), |(a, b), (x, y)| {
        (a + (x - mx) * (x - mx), b + (x - mx) * (y - my))
    });
    // All points at one height give no slope; the line is then meaningless.
    if sxx <= f64::EPSILON * n {
        return None;
    }
    let a = sxy / sxx;
    Some((a, my - a * mx))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::Facing;
    use nalgebra::Vector3;

    #[test]
    fn the_height_line_maps_a_model_point_between_the_photos() {
        let f = ViewProjection {
            view: View::Front,
            scale: 4.0,
            tu: 400.0,
            tv: 500.0,
            facing: Facing::Left,
        };
        let s = ViewProjection {
            view: View::Side,
            scale: 3.5,
            tu: 380.0,
            tv: 520.0,
            facing: Facing::Left,
        };
        let p = Vector3::new(10.0, -23.0, 40.0);
        let (a, b) = height_map(&f, &s);
        let (vf, vs) = (f.project(&p).y, s.project(&p).y);
        assert!((a * vf + b - vs).abs() < 1e-9);
    }

    #[test]
    fn the_least_squares_line_recovers_an_exact_one_and_refuses_a_single_point() {
        let pairs: Vec<(f64, f64)> = [100.0, 300.0, 650.0]
            .iter()
            .map(|&x| (x, 0.9 * x + 12.0))
            .collect();
        let (a, b) = height_map_from_pairs(&pairs).unwrap();
        assert!((a - 0.9).abs() < 1e-12 && (b - 12.0).abs() < 1e-9);
        assert_eq!(height_map_from_pairs(&pairs[..1]), None);
        assert_eq!(height_map_from_pairs(&[(5.0, 1.0), (5.0, 2.0)]), None);
    }
}
