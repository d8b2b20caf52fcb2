//! One detection run over a subject's photos: the existing landmark file's manual points
//! as constraints, each view detected, the two views cross-checked, and the proposal
//! merged into the landmark file with the operator's points kept exactly.

use super::{agree, detect_front_photo, detect_side_photo, DetectConfig, Finding, ViewDetection};
use crate::error::{Error, Result};
use crate::geometry::{Facing, PixelPoint, Side, View};
use crate::landmarks::file::{
    LandmarkFile, Observation, PointObservations, Source, ViewInfo, Views,
};
use crate::landmarks::scheme::LandmarkId;
use crate::model::FaceModel;
use crate::photo::SubjectPhotos;
use std::collections::BTreeMap;
use std::path::{Component, Path, PathBuf};

/// The photos a detection run uses.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct Photos {
    /// The front photo.
    pub front: Option<PathBuf>,
    /// The side photo.
    pub side: Option<PathBuf>,
}

impl Photos {
    /// Reads and decodes the photos once, for [`detect_images`] and whatever else the
    /// caller does with them (draw, texture).
    ///
    /// # Errors
    /// As [`crate::photo::load_photo`], naming the photo.
    pub fn load(&self) -> Result<SubjectPhotos> {
        SubjectPhotos::load(self.front.as_deref(), self.side.as_deref())
    }
}

/// The outcome of a run: the merged landmark file and what the operator should know.
#[derive(Clone, Debug)]
pub struct DetectOutcome {
    /// The merged file (existing manual points kept exactly).
    pub file: LandmarkFile,
    /// Per view, the proposal (full-size pixels).
    pub detections: BTreeMap<View, ViewDetection>,
    /// Warnings for the operator.
    pub warnings: Vec<String>,
    /// The photo that showed no face when both were given (its view is left out of the
    /// file, or kept as it was in an existing file); the command then fails after saving.
    pub no_face: Option<PathBuf>,
}

/// `path` relative to `base` (both made absolute first); the landmark file names its photos
/// relative to its own folder.
pub fn relative_to(path: &Path, base: &Path) -> PathBuf {
    let abs = |p: &Path| {
        std::fs::canonicalize(p).unwrap_or_else(|_| {
            std::env::current_dir()
                .map(|d| d.join(p))
                .unwrap_or_else(|_| p.to_path_buf())
        })
    };
    let (p, b) = (abs(path), abs(base));
    let pc: Vec<Component> = p.components().collect();
    let bc: Vec<Component> = b.components().collect();
    let common = pc.iter().zip(&bc).take_while(|(a, b)| a == b).count();
    let mut out = PathBuf::new();
    for _ in common..bc.len() {
        out.push("..");
    }
    for c in &pc[common..] {
        out.push(c.as_os_str());
    }
    out
}

pub(super) fn image_name(photo: &Path, landmarks: &Path) -> String {
    let dir = landmarks
        .parent()
        .filter(|d| !d.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    // Forward slashes on every platform, so a file travels between systems.
    relative_to(photo, dir).to_string_lossy().replace('\\', "/")
}

/// Refuses a detection with no photo at all (`given` false) as a usage error.
///
/// # Errors
/// [`Error::Setting`] when `given` is false.
pub(crate) fn require_a_photo(given: bool) -> Result<()> {
    if given {
        Ok(())
    } else {
        Err(Error::Setting("give --front, --side or both".into()))
    }
}

/// Runs detection on the given photos for the landmark file at `landmarks`: loads the
/// existing file there if any (its manual points constrain the search and are kept exactly),
/// detects, cross-checks the views, and returns the merged file (not yet saved).
///
/// # Errors
/// [`Error::Setting`] when no photo is given; the photo loader's errors; [`Error::NoFace`]
/// when the only photo, or both, show no face (one of two without a face is reported in
/// [`DetectOutcome::no_face`] instead);
/// an existing landmark file's refusal; [`LandmarkFile::merge`]'s refusal when the existing
/// file was made for other photos.
pub fn detect_files(
    photos: &Photos,
    landmarks: &Path,
    subject: &str,
    generic: &FaceModel,
    cfg: &DetectConfig,
) -> Result<DetectOutcome> {
    require_a_photo(photos.front.is_some() || photos.side.is_some())?;
    detect_images(&photos.load()?, landmarks, subject, generic, cfg)
}

/// As [`detect_files`], on photos the caller has already read and decoded (once, for every
/// stage that needs them: a batch's hash and fit, the overlays, an evaluation's truth check).
///
/// # Errors
/// As [`detect_files`], except the photo loader's.
pub fn detect_images(
    photos: &SubjectPhotos,
    landmarks: &Path,
    subject: &str,
    generic: &FaceModel,
    cfg: &DetectConfig,
) -> Result<DetectOutcome> {
    let existing = existing_landmarks(landmarks)?;
    detect_images_with(photos, existing, landmarks, subject, generic, cfg)
}

/// The landmark file at `landmarks` when there is one, checked.
///
/// # Errors
/// [`LandmarkFile::load`]'s refusal (unreadable, wrong JSON, NaN coordinates, ...).
pub fn existing_landmarks(landmarks: &Path) -> Result<Option<LandmarkFile>> {
    if landmarks.is_file() {
        LandmarkFile::load(landmarks).map(Some)
    } else {
        Ok(None)
    }
}

/// As [`detect_images`], with the existing landmark file already loaded (`None`: there is
/// none), so a caller can check it before decoding the photos.
///
/// # Errors
/// As [`detect_images`], except the landmark file's loading.
pub fn detect_images_with(
    photos: &SubjectPhotos,
    existing: Option<LandmarkFile>,
    landmarks: &Path,
    subject: &str,
    generic: &FaceModel,
    cfg: &DetectConfig,
) -> Result<DetectOutcome> {
    require_a_photo(photos.front.is_some() || photos.side.is_some())?;
    let (mut detections, mut infos, no_face) =
        detect_views(photos, existing.as_ref(), landmarks, generic, cfg)?;
    let mut warnings: Vec<String> = detections
        .values()
        .flat_map(|d| d.warnings.clone())
        .collect();
    if let (Some(f), Some(s)) = (detections.get(&View::Front), detections.get(&View::Side)) {
        let (f2, s2, w) = agree::cross_check(f, s, generic, &cfg.agree);
        warnings.extend(w);
        detections.insert(View::Front, f2);
        detections.insert(View::Side, s2);
    }
    let points = observations(&detections, &infos);
    let views = Views::new(infos.remove(&View::Front), infos.remove(&View::Side));
    let proposal = LandmarkFile::new(subject, views, points)?;
    let file = match &existing {
        Some(e) => e.merge(&proposal)?,
        None => proposal,
    };
    Ok(DetectOutcome {
        file,
        detections,
        warnings,
        no_face,
    })
}

/// The operator's points of `view` in the existing file: the constraints its detectors
/// keep and build on.
fn manual_in(existing: Option<&LandmarkFile>, view: View) -> BTreeMap<LandmarkId, PixelPoint> {
    existing
        .iter()
        .flat_map(|f| f.manual_points())
        .filter(|(_, v, _)| *v == view)
        .filter_map(|(id, _, o)| o.position().map(|p| (id, p)))
        .collect()
}

/// The side's facing an operator fixed in the existing file: the one they set
/// (`facing_source` manual), else the side a lateral point they placed in the side photo
/// belongs to (a photo shows only its near side's lateral points). `None`: the detector
/// chooses.
fn operator_facing(existing: Option<&LandmarkFile>) -> Option<Facing> {
    let file = existing?;
    let side = file.view(View::Side)?;
    if side.facing_source == Some(Source::Manual) {
        return side.facing;
    }
    file.manual_points()
        .into_iter()
        .find_map(|(id, view, o)| match (id, view, o.position()) {
            (LandmarkId::Lateral(Side::Left, _), View::Side, Some(_)) => Some(Facing::Left),
            (LandmarkId::Lateral(Side::Right, _), View::Side, Some(_)) => Some(Facing::Right),
            _ => None,
        })
}

/// What each view's detections found, per view; each view's record for the file; and the
/// photo without a face when both were given.
type ViewReadings = (
    BTreeMap<View, ViewDetection>,
    BTreeMap<View, ViewInfo>,
    Option<PathBuf>,
);

/// Each given photo detected with its view's manual points as constraints.
///
/// # Errors
/// As [`detect_images_with`].
fn detect_views(
    photos: &SubjectPhotos,
    existing: Option<&LandmarkFile>,
    landmarks: &Path,
    generic: &FaceModel,
    cfg: &DetectConfig,
) -> Result<ViewReadings> {
    let mut detections = BTreeMap::new();
    let mut infos: BTreeMap<View, ViewInfo> = BTreeMap::new();
    let mut no_face: Option<PathBuf> = None;
    for view in View::ALL {
        let Some(photo) = photos.get(view) else {
            continue;
        };
        let (path, img) = (photo.path.as_path(), &photo.image);
        let manual = manual_in(existing, view);
        let fixed = operator_facing(existing);
        let d = match view {
            View::Front => detect_front_photo(img, path, &manual, generic, cfg),
            View::Side => detect_side_photo(img, path, &manual, fixed, generic, cfg),
        };
        // With both photos given, one without a face does not lose the other's points:
        // the run goes on and the caller reports the missing one.
        let both = photos.front.is_some() && photos.side.is_some();
        let d = match d {
            Err(Error::NoFace(p)) if both && no_face.is_none() => {
                no_face = Some(p);
                continue;
            }
            other => other?,
        };
        let mut info = ViewInfo::for_image_bytes(path, &photo.bytes, d.facing)?;
        info.facing_confidence = d.facing_confidence;
        if view == View::Side && fixed.is_some() {
            // The operator's facing, not the detector's guess: no confidence to record.
            info.facing_confidence = None;
            info.facing_source = Some(Source::Manual);
        }
        // The loader turned the photo upright by its EXIF orientation; the points are in
        // those upright pixels, so the view records the upright size.
        info.width = img.width();
        info.height = img.height();
        info.image = image_name(path, landmarks);
        infos.insert(view, info);
        detections.insert(view, d);
    }
    Ok((detections, infos, no_face))
}

/// The detections as the landmark file's observations, clamped onto their images.
fn observations(
    detections: &BTreeMap<View, ViewDetection>,
    infos: &BTreeMap<View, ViewInfo>,
) -> BTreeMap<LandmarkId, PointObservations> {
    let mut points: BTreeMap<LandmarkId, PointObservations> = BTreeMap::new();
    for (view, d) in detections {
        let info = &infos[view];
        for (id, f) in &d.points {
            let obs = match f {
                Finding::Seen {
                    position,
                    confidence,
                } => {
                    // The file refuses points off the image; a prior-placed point just past
                    // the border is clamped onto it.
                    let x = position.x.clamp(0.0, f64::from(info.width));
                    let y = position.y.clamp(0.0, f64::from(info.height));
                    Observation::auto(PixelPoint::new(x, y), confidence.clamp(0.0, 1.0))
                }
                Finding::Hidden => Observation::hidden(Source::Auto),
            };
            points.entry(*id).or_default().set(*view, Some(obs));
        }
    }
    points
}
