//! One subject from a landmark file to its output folder: validate, fit, texture, export.
//! Every command that produces a model (`fit`, `demo`, and later `batch` and `review`)
//! goes through [`fit_subject`], so they all give the same face for the same points.
//!
//! Everything is computed in memory first and only then written, each file atomically, so a
//! refused input leaves no output files and a crash never leaves a half-written one.

use crate::anim::expression::ExpressionSet;
use crate::anim::speech::visemes::VisemeSet;
use crate::error::{Error, Result};
use crate::export::{self, ExportInput};
use crate::fit::projection::ViewProjection;
use crate::fit::texture::{build_texture, iris_colour, Photo, Texture, TextureConfig};
use crate::fit::{fit, FitConfig, FitInput, FitReport, Fitted, ViewObservations};
use crate::geometry::{Facing, View};
use crate::io::StagedSet;
use crate::landmarks::file::LandmarkFile;
use crate::landmarks::scheme::LandmarkId;
use crate::model::FaceModel;
use crate::photo::SubjectPhotos;
use image::RgbImage;
use serde::Serialize;
use std::borrow::Cow;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Iris colour when no front photo shows the eyes: a mid brown, the commonest worldwide.
pub const DEFAULT_IRIS: [u8; 3] = [96, 62, 38];

/// Settings of one subject's fit.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct FitOptions {
    /// The fitter's tunables.
    pub fit: FitConfig,
    /// The texture atlas's tunables.
    pub texture: TextureConfig,
}

/// The fitter's input from a landmark file: every seen point of each declared view.
pub fn input_from_landmarks(file: &LandmarkFile) -> FitInput {
    let view = |v: View| {
        file.has_view(v).then(|| ViewObservations {
            points: LandmarkId::all()
                .filter_map(|id| file.seen(id, v).map(|p| (id, p)))
                .collect(),
            facing: match v {
                View::Front => Facing::Left,
                View::Side => file.facing(),
            },
        })
    };
    FitInput {
        front: view(View::Front),
        side: view(View::Side),
    }
}

/// What a fit produced, in memory.
#[derive(Clone, Debug)]
pub struct SubjectFit {
    /// The model and the fitter's report.
    pub fitted: Fitted,
    /// The texture atlas.
    pub texture: Texture,
    /// The iris colour used for the eyes.
    pub iris: [u8; 3],
    /// Warnings for the operator, beyond the fitter's own.
    pub warnings: Vec<String>,
    /// Milliseconds per stage.
    pub timings_ms: BTreeMap<String, f64>,
}

/// `fit-report.json`.
#[derive(Clone, Debug, Serialize)]
pub struct FitReportFile<'a> {
    /// Always "facefit-fit-report".
    pub format: &'static str,
    /// Format version.
    pub version: u32,
    /// The subject id from the landmark file.
    pub subject: &'a str,
    /// The landmark file fitted.
    pub landmarks: String,
    /// The fitter's report: projections, residuals, solves.
    pub fit: &'a FitReport,
    /// Per Lab channel (gain, offset) applied to the side photo's colours, if matched.
    pub side_colour_transform: Option<[(f64, f64); 3]>,
    /// The iris colour used.
    pub iris: [u8; 3],
    /// Every warning of the run.
    pub warnings: Vec<String>,
    /// Milliseconds per stage, the fitter's and the pipeline's.
    pub timings_ms: BTreeMap<String, f64>,
}

/// The view's photo: the one the caller decoded (checked against the file), else read from
/// where the file names it.
fn load_view_photo<'a>(
    file: &LandmarkFile,
    dir: &Path,
    view: View,
    given: &'a SubjectPhotos,
    warnings: &mut Vec<String>,
) -> Result<Option<Cow<'a, RgbImage>>> {
    let Some(info) = file.view(view) else {
        return Ok(None);
    };
    if let Some(p) = given.get(view) {
        file.check_image(view, &p.path, &p.bytes)?;
        return Ok(Some(Cow::Borrowed(&p.image)));
    }
    let path = dir.join(&info.image);
    if !path.exists() {
        warnings.push(format!(
            "{view} photo {} not found: the texture falls back to plain skin there",
            path.display()
        ));
        return Ok(None);
    }
    // One read serves both the hash check and the decoding.
    let bytes = crate::io::read(&path, crate::io::ReadKind::Photo)?;
    file.check_image(view, &path, &bytes)?;
    Ok(Some(Cow::Owned(crate::photo::decode_photo(&path, &bytes)?)))
}

/// A photo with its projection, when both exist.
fn photo<'a>(
    image: Option<&'a RgbImage>,
    projection: Option<&ViewProjection>,
) -> Option<Photo<'a>> {
    Some(Photo {
        image: image?,
        projection: *projection?,
    })
}

/// Fits one subject from its landmark file, in memory.
///
/// # Errors
/// Anything [`LandmarkFile::load`], [`LandmarkFile::check_image`],
/// [`crate::photo::load_photo`] or [`crate::fit::fit`] refuses, naming the file and problem.
pub fn fit_subject(
    generic: &FaceModel,
    landmarks_path: &Path,
    opts: &FitOptions,
) -> Result<(LandmarkFile, SubjectFit)> {
    fit_subject_with_photos(generic, landmarks_path, &SubjectPhotos::default(), opts)
}

/// As [`fit_subject`], with photos the caller has already read and decoded (a batch, the
/// demo: they ran detection on them): a view's photo in `photos` is used instead of reading
/// the one the landmark file names, after the same size and hash check; a view without one
/// is read from the file's name as [`fit_subject`] does.
///
/// # Errors
/// As [`fit_subject`]; a given photo the landmark file was not made for is refused naming it.
pub fn fit_subject_with_photos(
    generic: &FaceModel,
    landmarks_path: &Path,
    photos: &SubjectPhotos,
    opts: &FitOptions,
) -> Result<(LandmarkFile, SubjectFit)> {
    let start = Instant::now();
    let mut timings = BTreeMap::new();
    let file = LandmarkFile::load(landmarks_path)?;
    let dir = landmarks_path.parent().unwrap_or(Path::new("."));
    let mut warnings = Vec::new();
    let front_img = load_view_photo(&file, dir, View::Front, photos, &mut warnings)?;
    let side_img = load_view_photo(&file, dir, View::Side, photos, &mut warnings)?;
    timings.insert("read".to_string(), start.elapsed().as_secs_f64() * 1e3);

    let input = input_from_landmarks(&file);
    let fitted = fit(generic, &input, &opts.fit)?;

    let t = Instant::now();
    let projections = &fitted.report.projections;
    let front = photo(front_img.as_deref(), projections.get(&View::Front));
    let side = photo(side_img.as_deref(), projections.get(&View::Side));
    let texture = build_texture(&fitted.model, front, side, &opts.texture)?;
    let iris = front
        .and_then(|p| iris_colour(&fitted.model, &p))
        .unwrap_or(DEFAULT_IRIS);
    timings.insert("texture".to_string(), t.elapsed().as_secs_f64() * 1e3);
    Ok((
        file,
        SubjectFit {
            fitted,
            texture,
            iris,
            warnings,
            timings_ms: timings,
        },
    ))
}

/// The files a fit writes into its output folder.
pub const OUTPUT_FILES: [&str; 7] = [
    "model.json",
    "face.glb",
    "face.obj",
    "face.mtl",
    "face_texture.png",
    "eye_texture.png",
    "fit-report.json",
];

/// Writes every output of a fit into `out` (created if missing) as one staged set: all
/// of [`OUTPUT_FILES`] land, or none does and a previous fit's stay as they were.
///
/// # Errors
/// [`Error::Io`](crate::error::Error::Io) naming the file that could not be written.
pub fn write_outputs(
    out: &Path,
    landmarks_path: &Path,
    file: &LandmarkFile,
    result: &SubjectFit,
    expressions: &ExpressionSet,
) -> Result<Vec<PathBuf>> {
    let t = Instant::now();
    crate::io::create_dir(out)?;
    let model = &result.fitted.model;
    let visemes = VisemeSet::bundled()?;
    let input = ExportInput::new(model, &result.texture.atlas, expressions, result.iris)
        .with_visemes(&visemes);
    // Compute everything that can fail before writing anything; the set lands whole.
    let mut set = StagedSet::new();
    stage_exports(&mut set, out, &input)?;
    let mut timings = result.fitted.report.timings_ms.clone();
    for (k, v) in &result.timings_ms {
        timings.insert(k.clone(), *v);
    }
    timings.insert("export".to_string(), t.elapsed().as_secs_f64() * 1e3);
    let mut warnings = result.fitted.report.warnings.clone();
    warnings.extend(result.warnings.iter().cloned());
    let report = FitReportFile {
        format: "facefit-fit-report",
        version: 1,
        subject: &file.subject,
        landmarks: landmarks_path.display().to_string(),
        fit: &result.fitted.report,
        side_colour_transform: result.texture.side_colour_transform,
        iris: result.iris,
        warnings,
        timings_ms: timings,
    };
    set.write_json(&out.join("fit-report.json"), &report)?;
    set.commit()?;
    Ok(OUTPUT_FILES.iter().map(|f| out.join(f)).collect())
}

/// Stages the model and its exports (all of [`OUTPUT_FILES`] but the report) into `set`.
///
/// # Errors
/// As [`export::glb_bytes`], [`export::obj::obj_bundle_files`] and [`StagedSet::write`].
fn stage_exports(set: &mut StagedSet, out: &Path, input: &ExportInput) -> Result<()> {
    let glb = export::glb_bytes(input)?;
    let obj = export::obj::obj_bundle_files(input, &export::ExportConfig::default())?;
    set.write_json(&out.join("model.json"), input.model)?;
    set.write(&out.join("face.glb"), &glb)?;
    for (name, bytes) in obj {
        set.write(&out.join(name), &bytes)?;
    }
    Ok(())
}

/// Checks that the fit folder `dir` holds every one of [`OUTPUT_FILES`], so a command
/// that reads a fit (`animate`) never works from the remains of a failed or interrupted
/// one.
///
/// # Errors
/// [`Error::Invalid`] naming the first missing file.
pub fn check_fit_set(dir: &Path) -> Result<()> {
    match OUTPUT_FILES.iter().map(|f| dir.join(f)).find(|p| !p.is_file()) {
        None => Ok(()),
        Some(missing) => Err(Error::invalid(
            &missing,
            format!(
                "missing: the fit in {} is incomplete (a failed or interrupted `facefit fit`?); fit again",
                dir.display()
            ),
        )),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::photo::LoadedPhoto;

    #[test]
    fn given_photos_are_used_without_reading_the_files_the_landmark_file_names() {
        let dir = tempfile::tempdir().unwrap();
        let sample = crate::sample::sample_dir();
        // The landmark file alone: the photos it names are not beside it.
        let landmarks = dir.path().join("truth.json");
        std::fs::copy(sample.join(crate::synth::TRUTH_FILE), &landmarks).unwrap();
        let generic = crate::model::generic::bundled_generic().unwrap();
        let mut opts = FitOptions::default();
        opts.texture.size = 256;
        let photos = SubjectPhotos::load(
            Some(&sample.join("front.png")),
            Some(&sample.join("side.png")),
        )
        .unwrap();
        let (_, fit) = fit_subject_with_photos(&generic, &landmarks, &photos, &opts).unwrap();
        assert!(fit.warnings.is_empty(), "{:?}", fit.warnings);
        assert!(fit.texture.side_colour_transform.is_some());
        let (_, plain) = fit_subject(&generic, &landmarks, &opts).unwrap();
        assert_eq!(plain.warnings.len(), 2, "without them both are missing");
    }

    #[test]
    fn a_given_photo_the_landmark_file_was_not_made_for_is_refused_naming_it() {
        let sample = crate::sample::sample_dir();
        let generic = crate::model::generic::bundled_generic().unwrap();
        let photos = SubjectPhotos {
            front: Some(LoadedPhoto::load(&sample.join("side.png")).unwrap()),
            side: None,
        };
        let err = fit_subject_with_photos(
            &generic,
            &sample.join(crate::synth::TRUTH_FILE),
            &photos,
            &FitOptions::default(),
        )
        .unwrap_err()
        .to_string();
        assert!(
            err.contains("side.png") && err.contains("made for another photo"),
            "{err}"
        );
    }
}
