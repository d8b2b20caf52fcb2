//! Automatic landmarks (`facefit detect`): proposes the 35 front points and the side
//! photo's visible points with a confidence each, for the operator to correct.
//!
//! Classical detectors, as the paper's semi-automatic design asks, chosen for real photos:
//! OpenCV's frontal-face cascades find the face ([`face`]), a skin model learnt from that
//! face segments it, and each feature is then measured locally ([`eyes`], [`brows`],
//! [`nose`], [`mouth`], [`outline`]) around where the generic face's proportions put it
//! ([`prior`]); the side photo's silhouette against its background gives the profile curve,
//! whose ordered bumps and hollows are the midline points ([`side`]); the two views are
//! then cross-checked ([`agree`]). Every photo is processed on a copy whose long side is at
//! most [`DetectConfig::working_long_side`] pixels and reported in full-size pixels, so a
//! 300 px and a 6000 px photo cost about the same and behave the same.
//!
//! Operator points (`manual` in an existing landmark file) are never changed and are used
//! as constraints: they anchor the prior, and a detector whose point the operator placed
//! uses that position for the points that depend on it (eyelids between moved canthi, mouth
//! corners along a moved stomion's line).

pub mod agree;
pub mod brows;
pub mod eyes;
pub mod face;
pub mod front;
pub mod mouth;
pub mod nose;
pub mod outline;
pub mod overlay;
pub mod plane;
pub mod prior;
pub mod roll;
pub mod scan;
pub mod side;
pub mod template;
pub mod template_make;

use crate::error::{Error, Result};
use crate::geometry::{Facing, PixelPoint, View};
use crate::landmarks::file::{
    LandmarkFile, Observation, PointObservations, Source, ViewInfo, Views,
};
use crate::landmarks::scheme::LandmarkId;
use crate::model::FaceModel;
use crate::photo::SubjectPhotos;
use image::RgbImage;
use std::collections::BTreeMap;
use std::path::{Component, Path, PathBuf};

/// One point's outcome in one view.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Finding {
    /// Found at a position with a confidence in [0, 1].
    Seen {
        /// Where (pixels of the image the detection ran on).
        position: PixelPoint,
        /// Confidence in [0, 1].
        confidence: f64,
    },
    /// The point cannot be seen in this view.
    Hidden,
}

/// One view's detections.
#[derive(Clone, Debug, PartialEq)]
pub struct ViewDetection {
    /// Every point the view proposes.
    pub points: BTreeMap<LandmarkId, Finding>,
    /// Where the nose points (side view only).
    pub facing: Option<Facing>,
    /// Things the operator should know (several faces, a weak silhouette, ...).
    pub warnings: Vec<String>,
}

impl ViewDetection {
    /// The seen points with confidences.
    pub fn seen(&self) -> impl Iterator<Item = (LandmarkId, PixelPoint, f64)> + '_ {
        self.points.iter().filter_map(|(id, f)| match f {
            Finding::Seen {
                position,
                confidence,
            } => Some((*id, *position, *confidence)),
            Finding::Hidden => None,
        })
    }

    /// Where `id` was seen; `None` when hidden or not proposed.
    pub fn position(&self, id: LandmarkId) -> Option<PixelPoint> {
        match self.points.get(&id) {
            Some(Finding::Seen { position, .. }) => Some(*position),
            _ => None,
        }
    }

    /// The same reading with every seen point moved by `to` (into another image's pixels).
    pub fn moved(mut self, to: impl Fn(PixelPoint) -> PixelPoint) -> Self {
        for f in self.points.values_mut() {
            if let Finding::Seen { position, .. } = f {
                *position = to(*position);
            }
        }
        self
    }

    fn scaled(self, factor: f64) -> Self {
        self.moved(|p| PixelPoint::new(p.x * factor, p.y * factor))
    }
}

/// Every tunable of detection.
#[derive(Clone, Debug, PartialEq)]
pub struct DetectConfig {
    /// Long side of the working copy, pixels: 800 px keeps a face's eye at ~40 px across
    /// in a portrait (enough for lids and corners) while one view costs milliseconds.
    pub working_long_side: u32,
    /// Long side of the copy the face cascade searches, pixels: the cascade's cost grows
    /// with the area, and at 480 px a face filling a tenth of the frame is still 48 px,
    /// twice the cascade's window.
    pub cascade_long_side: u32,
    /// Long side of the copy the face search is repeated on when no face found on the
    /// [`DetectConfig::cascade_long_side`] copy was confirmed by the eye cascade; the
    /// working copy's size by default. At 480 px the eyes of a face in hard side light can
    /// be too few pixels for the eye cascade, and the unconfirmed box taken then may be a
    /// pattern in the backdrop (hard seed 20261221 s0121: a box in a mottled backdrop,
    /// NME 1.59; found and confirmed at 800 px). Only such photos pay for the second
    /// search. 0 turns it off.
    pub confirm_long_side: u32,
    /// Width the face box is scaled to for measuring the features, pixels: ~4 px per
    /// millimetre of face, so an eye is ~100 px wide.
    pub face_width: f64,
    /// Margin of the crop around the face box, in box sizes: the cascade's box is tighter
    /// than the face's outline and chin.
    pub crop_margin: f64,
    /// Front detectors.
    pub front: front::FrontConfig,
    /// Side detectors.
    pub side: side::ProfileConfig,
    /// Cross-view check.
    pub agree: agree::AgreeConfig,
    /// When a rolled or weak front reading is tried again on turned copies.
    pub roll: roll::RollConfig,
}

impl Default for DetectConfig {
    fn default() -> Self {
        Self {
            working_long_side: 800,
            cascade_long_side: 480,
            confirm_long_side: 800,
            face_width: 400.0,
            crop_margin: 0.5,
            front: front::FrontConfig::default(),
            side: side::ProfileConfig::default(),
            agree: agree::AgreeConfig::default(),
            roll: roll::RollConfig::default(),
        }
    }
}

/// A photo reduced to the working size, and the factor back to full-size pixels.
pub fn working_copy(img: &RgbImage, long_side: u32) -> (RgbImage, f64) {
    let (w, h) = img.dimensions();
    let long = w.max(h);
    if long <= long_side || long_side == 0 {
        return (img.clone(), 1.0);
    }
    let factor = f64::from(long) / f64::from(long_side);
    let nw = ((f64::from(w) / factor).round() as u32).max(1);
    let nh = ((f64::from(h) / factor).round() as u32).max(1);
    let small = plane::shrink(img, nw, nh);
    // The exact per-axis factors differ from `factor` by the rounding; use the mean so a
    // point maps back within a fraction of a full-size pixel.
    let back = 0.5 * (f64::from(w) / f64::from(nw) + f64::from(h) / f64::from(nh));
    (small, back)
}

fn to_working(
    manual: &BTreeMap<LandmarkId, PixelPoint>,
    factor: f64,
) -> BTreeMap<LandmarkId, PixelPoint> {
    manual
        .iter()
        .map(|(id, p)| (*id, PixelPoint::new(p.x / factor, p.y / factor)))
        .collect()
}

/// Whether the first face of `f` was confirmed by the eye cascade.
fn confirmed(f: &face::Faces) -> bool {
    f.eyes.first().is_some_and(|e| !e.is_empty())
}

/// The faces of `img` found on a [`DetectConfig::cascade_long_side`] copy, searched again
/// on a [`DetectConfig::confirm_long_side`] copy when one was found there but none
/// confirmed, and when neither copy confirmed one, the first box moved to where its eyes
/// are ([`face::recentre`]); with the factor from that copy's pixels to `img`'s.
///
/// # Errors
/// OpenCV failures, or no face cascade installed.
fn faces_in(img: &RgbImage, photo: &Path, cfg: &DetectConfig) -> Result<(face::Faces, f64)> {
    let (small, factor) = working_copy(img, cfg.cascade_long_side);
    let faces = face::find_faces(&plane::Plane::luma(&small), photo, &cfg.front.face)?;
    // No box at all: the larger copy would not find one either, since each cascade pass
    // searches a copy reduced to the same size from either (its smallest face is a fixed
    // part of the photo); only its eyes have more pixels, for confirming a box. A photo
    // without a face was searched twice for nothing, in each of its five readings.
    if confirmed(&faces) || faces.boxes.is_empty() {
        return Ok((faces, factor));
    }
    // What is returned counts the searches of both copies.
    let mut searches = faces.searches;
    let mut copies = Vec::new();
    if factor > 1.0 && cfg.confirm_long_side > cfg.cascade_long_side {
        let (larger, larger_factor) = working_copy(img, cfg.confirm_long_side);
        let gray = plane::Plane::luma(&larger);
        let again = face::find_faces(&gray, photo, &cfg.front.face)?;
        searches += again.searches;
        if confirmed(&again) {
            return Ok((face::Faces { searches, ..again }, larger_factor));
        }
        copies.push((gray, again, larger_factor));
    }
    // Still unconfirmed: the eyes may lie just beside a cascade's box. Each copy's first
    // box is tried on that copy, the larger (more detail) first.
    copies.push((plane::Plane::luma(&small), faces.clone(), factor));
    for (gray, found, f) in &copies {
        let Some(first) = found.boxes.first() else {
            continue;
        };
        if let Some((b, eyes)) = face::recentre(gray, first, &cfg.front.face)? {
            let faces = face::Faces {
                boxes: vec![b],
                eyes: vec![eyes],
                cascade: found.cascade.clone(),
                searches,
            };
            return Ok((faces, *f));
        }
    }
    Ok((face::Faces { searches, ..faces }, factor))
}

/// Detects the front points of a full-size photo; positions in its pixels. Read upright
/// first, then, when that reading looks rolled or weak, on copies turned about the photo's
/// centre, keeping the most confident reading ([`roll`]); each reading as
/// [`detect_front_upright`].
///
/// # Errors
/// [`Error::NoFace`] naming `photo` when no reading finds a face; OpenCV failures.
pub fn detect_front_photo(
    img: &RgbImage,
    photo: &Path,
    manual: &BTreeMap<LandmarkId, PixelPoint>,
    generic: &FaceModel,
    cfg: &DetectConfig,
) -> Result<ViewDetection> {
    let first = match detect_front_upright(img, photo, manual, generic, cfg) {
        Ok(d) => Some(d),
        Err(Error::NoFace(_)) => None,
        Err(e) => return Err(e),
    };
    let turns = roll::turns_to_try(first.as_ref(), &cfg.roll);
    let mut best: Option<(f64, ViewDetection)> = first.map(|d| (roll::mean_confidence(&d), d));
    for degrees in turns {
        let turn = roll::Turn::about_centre(img.width(), img.height(), degrees);
        let turned = turn.apply(img)?;
        let manual_turned = roll::manual_forward(manual, &turn);
        let d = match detect_front_upright(&turned, photo, &manual_turned, generic, cfg) {
            Ok(d) => d.moved(|p| turn.back(p)),
            Err(Error::NoFace(_)) => continue,
            Err(e) => return Err(e),
        };
        let score = roll::mean_confidence(&d);
        if best.as_ref().is_none_or(|(b, _)| score > *b) {
            let mut d = d;
            d.warnings.push(format!(
                "{}: the upright reading was rolled or weak; points read on a copy turned by {degrees:.0} degrees",
                photo.display()
            ));
            best = Some((score, d));
        }
    }
    best.map(|(_, d)| d)
        .ok_or_else(|| Error::NoFace(photo.to_path_buf()))
}

/// Detects the front points of a full-size photo as it stands; positions in its pixels.
/// The face is found on the working copy, then the features are measured on a crop around it taken from
/// the full-size photo and scaled so the face box is [`DetectConfig::face_width`] pixels
/// wide (never enlarged): a face that fills a tenth of a large photo keeps its detail.
///
/// # Errors
/// [`Error::NoFace`] naming `photo` when there is no face; OpenCV failures.
pub fn detect_front_upright(
    img: &RgbImage,
    photo: &Path,
    manual: &BTreeMap<LandmarkId, PixelPoint>,
    generic: &FaceModel,
    cfg: &DetectConfig,
) -> Result<ViewDetection> {
    // The cascade runs on a smaller copy still: the box only seeds the crop below.
    let (faces, factor) = faces_in(img, photo, cfg)?;
    let Some(b) = faces.boxes.first().copied() else {
        return Err(Error::NoFace(photo.to_path_buf()));
    };
    // The crop, in full-size pixels: the box grown by `crop_margin` box sizes each way.
    let (bx, by, bw, bh) = (b.x * factor, b.y * factor, b.w * factor, b.h * factor);
    let m = cfg.crop_margin;
    let (iw, ih) = (f64::from(img.width()), f64::from(img.height()));
    let x0 = (bx - m * bw).max(0.0).floor();
    let y0 = (by - m * bh).max(0.0).floor();
    let x1 = (bx + (1.0 + m) * bw).min(iw).ceil();
    let y1 = (by + (1.0 + m) * bh).min(ih).ceil();
    let part = (x0 as u32, y0 as u32, (x1 - x0) as u32, (y1 - y0) as u32);
    let shrink = (bw / cfg.face_width).max(1.0);
    let (cw, ch) = (
        ((f64::from(part.2) / shrink).round() as u32).max(1),
        ((f64::from(part.3) / shrink).round() as u32).max(1),
    );
    let work = if shrink > 1.0 {
        plane::shrink_part(img, part, cw, ch)
    } else {
        image::imageops::crop_imm(img, part.0, part.1, part.2, part.3).to_image()
    };
    let sx = (x1 - x0) / f64::from(work.width());
    let sy = (y1 - y0) / f64::from(work.height());
    let face_in_crop = face::FaceBox {
        x: (bx - x0) / sx,
        y: (by - y0) / sy,
        w: bw / sx,
        h: bh / sy,
    };
    let manual_crop = manual
        .iter()
        .map(|(id, p)| (*id, PixelPoint::new((p.x - x0) / sx, (p.y - y0) / sy)))
        .collect();
    let prior = prior::ShapePrior::new(generic, View::Front, Facing::Left);
    // The eye boxes that confirmed the face, in the crop's pixels (none: searched there).
    let to_crop = |e: &face::FaceBox| face::FaceBox {
        x: (e.x * factor - x0) / sx,
        y: (e.y * factor - y0) / sy,
        w: e.w * factor / sx,
        h: e.h * factor / sy,
    };
    let eyes: Vec<face::FaceBox> = faces
        .eyes
        .first()
        .map(|e| e.iter().map(to_crop).collect())
        .unwrap_or_default();
    let found = front::FaceFound {
        face: face_in_crop,
        eyes: &eyes,
    };
    let mut d = front::detect_front(&work, &found, photo, &manual_crop, &prior, &cfg.front)?;
    if faces.boxes.len() > 1 {
        d.warnings.push(format!(
            "{}: {} faces found; using the largest",
            photo.display(),
            faces.boxes.len()
        ));
    }
    Ok(d.moved(|p| PixelPoint::new(x0 + p.x * sx, y0 + p.y * sy)))
}

/// Detects the side points of a full-size photo; positions in its pixels.
///
/// # Errors
/// [`Error::NoFace`] naming `photo` when no head silhouette is found.
pub fn detect_side_photo(
    img: &RgbImage,
    photo: &Path,
    manual: &BTreeMap<LandmarkId, PixelPoint>,
    generic: &FaceModel,
    cfg: &DetectConfig,
) -> Result<ViewDetection> {
    let (small, factor) = working_copy(img, cfg.working_long_side);
    let d = side::detect_side(
        &small,
        photo,
        &to_working(manual, factor),
        generic,
        &cfg.side,
    )?;
    Ok(d.scaled(factor))
}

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

fn image_name(photo: &Path, landmarks: &Path) -> String {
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
    let manual_in = |view: View| -> BTreeMap<LandmarkId, PixelPoint> {
        existing
            .iter()
            .flat_map(|f| f.manual_points())
            .filter(|(_, v, _)| *v == view)
            .filter_map(|(id, _, o)| o.position().map(|p| (id, p)))
            .collect()
    };
    let mut detections = BTreeMap::new();
    let mut infos: BTreeMap<View, ViewInfo> = BTreeMap::new();
    let mut no_face: Option<PathBuf> = None;
    for view in View::ALL {
        let Some(photo) = photos.get(view) else {
            continue;
        };
        let (path, img) = (photo.path.as_path(), &photo.image);
        let manual = manual_in(view);
        let d = match view {
            View::Front => detect_front_photo(img, path, &manual, generic, cfg),
            View::Side => detect_side_photo(img, path, &manual, generic, cfg),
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
        // The loader turned the photo upright by its EXIF orientation; the points are in
        // those upright pixels, so the view records the upright size.
        info.width = img.width();
        info.height = img.height();
        info.image = image_name(path, landmarks);
        infos.insert(view, info);
        detections.insert(view, d);
    }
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
    let mut points: BTreeMap<LandmarkId, PointObservations> = BTreeMap::new();
    for (view, d) in &detections {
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_large_photo_is_reduced_to_the_working_size_and_maps_back() {
        let img = RgbImage::new(3000, 2000);
        let (small, f) = working_copy(&img, 800);
        assert_eq!(small.dimensions(), (800, 533));
        assert!((f * 800.0 - 3000.0).abs() < 3.0);
        let (same, one) = working_copy(&RgbImage::new(300, 400), 800);
        assert_eq!((same.dimensions(), one), ((300, 400), 1.0));
    }

    #[test]
    fn a_photo_in_a_sibling_folder_is_named_relative_to_the_landmark_file() {
        let dir = tempfile::tempdir().unwrap();
        std::fs::create_dir_all(dir.path().join("photos")).unwrap();
        std::fs::create_dir_all(dir.path().join("out")).unwrap();
        let photo = dir.path().join("photos/front.jpg");
        std::fs::write(&photo, b"x").unwrap();
        let name = image_name(&photo, &dir.path().join("out/landmarks.json"));
        assert_eq!(name, "../photos/front.jpg");
    }

    #[test]
    fn a_profile_reading_whose_face_leaves_the_photo_loses_to_the_whole_face() {
        // Synth hard seed 20261223, subject 119: a profile against a grey-to-dark-red
        // gradient. The reading facing the wrong way took the shoulder for the nose and put
        // the chin below the frame (side NME 1.23); counting only the part of the face that
        // is inside the photo, the true reading wins.
        let e = side_tip_error(crate::synth::Preset::Hard, 20261223, 119);
        assert!(e < TIP_TOLERANCE_PX, "{e}");
    }

    #[test]
    fn a_head_touching_the_photos_edge_does_not_flood_the_face_as_backdrop() {
        // Synth hard seed 20261227, subject 25: the hair and the neck touch the photo's
        // back edge over a seventh of its border, which raised the backdrop's spread tenfold
        // (threshold 86 levels); the face was flooded as backdrop and the profile read
        // from the back of the head (side NME 1.04).
        let e = side_tip_error(crate::synth::Preset::Hard, 20261227, 25);
        assert!(e < TIP_TOLERANCE_PX, "{e}");
    }

    #[test]
    fn a_head_whose_hair_runs_off_the_top_and_back_is_read_from_the_backdrop_ahead_of_it() {
        // Synth hard seed 20261231, subject 70: a large head, its hair running off the top
        // and the back edge (over two fifths of the border). Fitted to the whole border the
        // backdrop took in the hair, its spread rose to 73 levels, and the face was flooded
        // as backdrop (side NME 1.20); learnt ahead of the face, the profile is whole.
        // Clean seed 20261231, subject 192, is the same (side NME 1.27 before).
        for (preset, seed, index) in [
            (crate::synth::Preset::Hard, 20261231, 70),
            (crate::synth::Preset::Clean, 20261231, 192),
        ] {
            let e = side_tip_error(preset, seed, index);
            assert!(e < TIP_TOLERANCE_PX, "{seed} {index}: {e}");
        }
    }

    #[test]
    fn a_profile_cropped_through_the_hair_and_behind_the_ear_is_read_facing_its_nose() {
        // Clean seed 1, subject 41, its side photo cut 0.8 face heights (nasion to menton)
        // above the nasion and 1.5 behind the nose tip: hair runs off the top and the back
        // of the head off the far edge. The whole border's reading took the hairline for a
        // profile facing the back (score 0.42, NME 0.74); the backdrop learnt ahead of the
        // face, tried because half the border is head, reads the face.
        let (generic, subject, img) = synth_photo(crate::synth::Preset::Clean, 1, 41, View::Side);
        let truth = |m| match subject.truth.points[&LandmarkId::Midline(m)].get(View::Side) {
            Some(crate::landmarks::file::Observation::Seen(s)) => s.position,
            other => panic!("{other:?}"),
        };
        use crate::landmarks::scheme::Midline;
        let (n, me, tip) = (
            truth(Midline::Nasion),
            truth(Midline::Menton),
            truth(Midline::Pronasale),
        );
        let face = me.y - n.y;
        let (top, right) = ((n.y - 0.8 * face) as u32, (tip.x + 1.5 * face) as u32);
        let cropped = image::imageops::crop_imm(&img, 0, top, right, img.height() - top).to_image();
        let read = |cfg: &DetectConfig| {
            let d = detect_side_photo(
                &cropped,
                Path::new("side.png"),
                &BTreeMap::new(),
                &generic,
                cfg,
            )
            .unwrap();
            let at = d.position(LandmarkId::Midline(Midline::Pronasale)).unwrap();
            at.distance(PixelPoint::new(tip.x, tip.y - f64::from(top)))
        };
        let e = read(&DetectConfig::default());
        assert!(e < TIP_TOLERANCE_PX, "{e}");
        // Tried only on a weak reading, as before, the hairline wins.
        let mut weak_only = DetectConfig::default();
        weak_only.side.head_on_border = 1.0;
        let off = read(&weak_only);
        assert!(off > 10.0 * TIP_TOLERANCE_PX, "{off}");
    }

    /// Synthesises `seed`'s subject `index` of `preset` and detects its side photo alone;
    /// returns the nose tip's error, full-size pixels.
    fn side_tip_error(preset: crate::synth::Preset, seed: u64, index: u64) -> f64 {
        let (generic, subject, img) = synth_photo(preset, seed, index, View::Side);
        let d = detect_side_photo(
            &img,
            Path::new("side.png"),
            &BTreeMap::new(),
            &generic,
            &DetectConfig::default(),
        )
        .unwrap();
        let id = LandmarkId::Midline(crate::landmarks::scheme::Midline::Pronasale);
        let truth = match subject.truth.points[&id].get(View::Side) {
            Some(crate::landmarks::file::Observation::Seen(s)) => s.position,
            other => panic!("{other:?}"),
        };
        match d.points[&id] {
            Finding::Seen { position, .. } => position.distance(truth),
            ref other => panic!("{other:?}"),
        }
    }

    #[test]
    fn a_face_rolled_thirty_degrees_is_read_on_a_turned_copy() {
        // The sample's front turned 30 degrees anticlockwise: upright, no cascade finds the
        // face; turned back by 15 degrees it is read, and its points are the upright
        // photo's turned with it.
        let photo = crate::sample::sample_dir().join("front.png");
        let img = crate::photo::load_photo(&photo).unwrap();
        let generic = crate::model::generic::bundled_generic().unwrap();
        let none = BTreeMap::new();
        let cfg = DetectConfig::default();
        let upright = detect_front_photo(&img, &photo, &none, &generic, &cfg).unwrap();
        let turn = roll::Turn::about_centre(img.width(), img.height(), -30.0);
        let rolled = turn.apply(&img).unwrap();
        let plain = DetectConfig {
            roll: roll::RollConfig::off(),
            ..DetectConfig::default()
        };
        assert!(matches!(
            detect_front_photo(&rolled, &photo, &none, &generic, &plain),
            Err(Error::NoFace(_))
        ));
        let d = detect_front_photo(&rolled, &photo, &none, &generic, &cfg).unwrap();
        let seen = |d: &ViewDetection, id| d.position(id).unwrap();
        let exo = |side| LandmarkId::Lateral(side, crate::landmarks::scheme::Lateral::Exocanthion);
        let iod = seen(&upright, exo(crate::geometry::Side::Left))
            .distance(seen(&upright, exo(crate::geometry::Side::Right)));
        let errors: Vec<f64> = upright
            .seen()
            .map(|(id, p, _)| turn.forward(p).distance(seen(&d, id)) / iod)
            .collect();
        let mean = errors.iter().sum::<f64>() / errors.len() as f64;
        assert!(mean < ROLLED_MEAN_TOLERANCE, "{mean} {errors:?}");
        assert!(
            d.warnings
                .iter()
                .any(|w| w.contains("turned by 15 degrees")),
            "{:?}",
            d.warnings
        );
    }

    /// How near the upright reading's points a rolled copy's must be on average (iod): the
    /// two are different resamplings of the photo (0.003 measured).
    const ROLLED_MEAN_TOLERANCE: f64 = 0.02;

    #[test]
    fn a_mouth_open_over_the_teeth_has_its_stomion_between_the_lips() {
        // The sample's closed mouth opened by a tenth of its eye-corner distance: between
        // the mouth corners everything below the lip line moved down, the gap filled with
        // teeth whose lower edge is in the lower lip's shadow.
        use crate::landmarks::scheme::Midline;
        let photo = crate::sample::sample_dir().join("front.png");
        let (mut img, truth) = sample_front();
        let at = |name: &str| truth[name];
        let iod = at("left.exocanthion").distance(at("right.exocanthion"));
        let (st, li) = (at("stomion"), at("labrale_inferius"));
        let gap = (0.1 * iod).round() as u32;
        let (x0, x1) = (
            at("right.cheilion").x as u32 + 10,
            at("left.cheilion").x as u32 - 10,
        );
        let top = st.y as u32 + 2;
        for x in x0..x1 {
            for y in (top + gap..img.height()).rev() {
                let p = *img.get_pixel(x, y - gap);
                img.put_pixel(x, y, p);
            }
            for y in top..top + gap {
                let shade = if y + 3 >= top + gap {
                    [70, 45, 45]
                } else {
                    [232, 228, 220]
                };
                img.put_pixel(x, y, image::Rgb(shade));
            }
        }
        let generic = crate::model::generic::bundled_generic().unwrap();
        let d = detect_front_photo(
            &img,
            &photo,
            &BTreeMap::new(),
            &generic,
            &DetectConfig::default(),
        )
        .unwrap();
        let seen = |m| d.position(LandmarkId::Midline(m)).unwrap();
        let open_st = PixelPoint::new(st.x, f64::from(top) + f64::from(gap) / 2.0);
        let open_li = PixelPoint::new(li.x, li.y + f64::from(gap));
        let e_st = seen(Midline::Stomion).distance(open_st) / iod;
        let e_li = seen(Midline::LabraleInferius).distance(open_li) / iod;
        assert!(e_st < OPEN_MOUTH_TOLERANCE, "stomion {e_st}");
        assert!(e_li < OPEN_MOUTH_TOLERANCE, "labrale inferius {e_li}");
    }

    /// The bundled sample's front photo and its truth's seen front points by name.
    fn sample_front() -> (RgbImage, BTreeMap<String, PixelPoint>) {
        let dir = crate::sample::sample_dir();
        let img = crate::photo::load_photo(&dir.join("front.png")).unwrap();
        let truth: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(dir.join("truth.json")).unwrap())
                .unwrap();
        let points = truth["points"]
            .as_object()
            .unwrap()
            .iter()
            .filter_map(|(name, p)| {
                let f = &p["front"];
                Some((
                    name.clone(),
                    PixelPoint::new(f["x"].as_f64()?, f["y"].as_f64()?),
                ))
            })
            .collect();
        (img, points)
    }

    /// What of a glasses frame [`in_glasses`] paints.
    #[derive(Clone, Copy, PartialEq)]
    enum Frame {
        /// The two lens rims and a bridge along their tops.
        Rims,
        /// Rims, a bridge and temples leaving the rims' sides a third of the way down
        /// (where a frame's bars meet, a round dark blob).
        RimsAndTemples,
    }

    /// The sample's front photo in glasses, as [`in_glasses`].
    fn sample_in_glasses(frame: Frame) -> (RgbImage, [PixelPoint; 2], f64) {
        let (img, truth) = sample_front();
        in_glasses(img, &truth, frame)
    }

    /// `seed`'s synthetic subject `index` of `preset` in glasses, as [`in_glasses`].
    fn synth_in_glasses(
        preset: crate::synth::Preset,
        seed: u64,
        index: u64,
        frame: Frame,
    ) -> (RgbImage, [PixelPoint; 2], f64) {
        use crate::landmarks::file::Observation;
        let (_, subject, img) = synth_photo(preset, seed, index, View::Front);
        let truth = subject
            .truth
            .points
            .iter()
            .filter_map(|(id, o)| match o.get(View::Front) {
                Some(Observation::Seen(s)) => Some((id.to_string(), s.position)),
                _ => None,
            })
            .collect();
        in_glasses(img, &truth, frame)
    }

    /// A front photo with thick dark glasses painted on from its `truth` points (rims
    /// 0.045 of the eye-corner distance thick, about 4 mm: acetate frames), the truth's
    /// pupils and iod.
    fn in_glasses(
        mut img: RgbImage,
        truth: &BTreeMap<String, PixelPoint>,
        frame: Frame,
    ) -> (RgbImage, [PixelPoint; 2], f64) {
        let at = |name: &str| truth[name];
        let iod = at("left.exocanthion").distance(at("right.exocanthion"));
        let rim = (0.045 * iod).round() as i64;
        let mut paint = |x0: f64, y0: f64, x1: f64, y1: f64| {
            for y in y0.round() as i64..y1.round() as i64 {
                for x in x0.round() as i64..x1.round() as i64 {
                    if x >= 0 && y >= 0 && x < i64::from(img.width()) && y < i64::from(img.height())
                    {
                        img.put_pixel(x as u32, y as u32, image::Rgb([20, 15, 10]));
                    }
                }
            }
        };
        let mut lenses = Vec::new();
        for side in ["left", "right"] {
            let (ex, en) = (
                at(&format!("{side}.exocanthion")),
                at(&format!("{side}.endocanthion")),
            );
            let (cx, cy) = ((ex.x + en.x) / 2.0, (ex.y + en.y) / 2.0);
            let w = (ex.x - en.x).abs() * 1.7;
            let h = 0.75 * w;
            let (x0, y0, x1, y1) = (cx - w / 2.0, cy - 0.45 * h, cx + w / 2.0, cy + 0.55 * h);
            let t = rim as f64;
            paint(x0, y0, x1, y0 + t);
            paint(x0, y1 - t, x1, y1);
            paint(x0, y0, x0 + t, y1);
            paint(x1 - t, y0, x1, y1);
            lenses.push((x0, y0, x1));
        }
        lenses.sort_by(|a, b| a.0.total_cmp(&b.0));
        let (l, r) = (lenses[0], lenses[1]);
        let t = rim as f64;
        match frame {
            Frame::Rims => paint(l.2, l.1 + t, r.0, l.1 + 2.0 * t),
            Frame::RimsAndTemples => {
                // A third of the way down the lens, as the real photos' painted frames.
                let y = l.1 + 0.3 * (0.75 * (l.2 - l.0));
                paint(l.2, y, r.0, y + t);
                paint(l.0 - 0.25 * iod, y, l.0, y + t);
                paint(r.2, y, r.2 + 0.25 * iod, y + t);
            }
        }
        (img, [at("right.pupil"), at("left.pupil")], iod)
    }

    /// The larger of the two pupils' errors (iod) when `img` is read with `cfg`.
    fn worst_pupil(img: &RgbImage, truth: [PixelPoint; 2], iod: f64, cfg: &DetectConfig) -> f64 {
        let photo = crate::sample::sample_dir().join("front.png");
        let generic = crate::model::generic::bundled_generic().unwrap();
        let d = detect_front_photo(img, &photo, &BTreeMap::new(), &generic, cfg).unwrap();
        [crate::geometry::Side::Right, crate::geometry::Side::Left]
            .into_iter()
            .zip(truth)
            .map(|(side, t)| {
                let id = LandmarkId::Lateral(side, crate::landmarks::scheme::Lateral::Pupil);
                d.position(id).unwrap().distance(t) / iod
            })
            .fold(0.0, f64::max)
    }

    #[test]
    fn the_rims_of_thick_glasses_are_not_taken_for_pupils() {
        let (img, truth, iod) = sample_in_glasses(Frame::Rims);
        let with = worst_pupil(&img, truth, iod, &DetectConfig::default());
        assert!(with < GLASSES_TOLERANCE, "pupil {with}");
        // Both tests off: a junction also counts as a bar.
        let mut without = DetectConfig::default();
        without.front.bar_penalty = 1.0;
        without.front.junction_dark = 0.0;
        let off = worst_pupil(&img, truth, iod, &without);
        assert!(
            off > GLASSES_TOLERANCE,
            "without the bar test the rims win, {off}"
        );
    }

    #[test]
    fn where_the_temples_meet_the_rims_is_not_taken_for_a_pupil() {
        // Hard seed 1 subject 19 with temples painted as on the real photos: without the
        // test a pupil is put on the frame, where bars meet.
        let (img, truth, iod) =
            synth_in_glasses(crate::synth::Preset::Hard, 1, 19, Frame::RimsAndTemples);
        let with = worst_pupil(&img, truth, iod, &DetectConfig::default());
        assert!(with < GLASSES_TOLERANCE, "pupil {with}");
        let mut without = DetectConfig::default();
        without.front.junction_dark = 0.0;
        let off = worst_pupil(&img, truth, iod, &without);
        assert!(
            off > GLASSES_TOLERANCE,
            "without the junction test a junction wins, {off}"
        );
    }

    /// How near the pupils behind painted glasses must be found (iod): the bare sample's
    /// are within 0.01; a rim is at least 0.15 from them.
    const GLASSES_TOLERANCE: f64 = 0.05;

    /// How near the opened mouth's stomion and lower lip must be found (iod): the closed
    /// sample's are within 0.02; the lip line alone is half the opening, 0.05, off.
    const OPEN_MOUTH_TOLERANCE: f64 = 0.03;

    /// The bundled generic model, `seed`'s subject `index` of `preset` rendered in memory,
    /// and its photo of `view`.
    fn synth_photo(
        preset: crate::synth::Preset,
        seed: u64,
        index: u64,
        view: View,
    ) -> (FaceModel, crate::synth::SynthSubject, RgbImage) {
        use crate::synth::{SynthConfig, Synthesiser};
        let generic = crate::model::generic::bundled_generic().unwrap();
        let library = crate::expression::ExpressionSet::bundled().unwrap();
        let maker = Synthesiser::new(&generic, &library, &SynthConfig::preset(preset)).unwrap();
        let subject = maker.subject(seed, index).unwrap();
        let k = match view {
            View::Front => 0,
            View::Side => 1,
        };
        let img = image::load_from_memory(&subject.photos[k].bytes)
            .unwrap()
            .to_rgb8();
        (generic, subject, img)
    }

    /// Synthesises `seed`'s subject `index` of `preset` and detects its front photo alone;
    /// returns the error of `id` in units of the truth's exocanthion distance.
    fn front_error(preset: crate::synth::Preset, seed: u64, index: u64, id: LandmarkId) -> f64 {
        use crate::geometry::Side;
        use crate::landmarks::file::Observation;
        use crate::landmarks::scheme::Lateral;
        let (generic, subject, img) = synth_photo(preset, seed, index, View::Front);
        let d = detect_front_photo(
            &img,
            Path::new("front.png"),
            &BTreeMap::new(),
            &generic,
            &DetectConfig::default(),
        )
        .unwrap();
        let truth = |id: LandmarkId| match subject.truth.points[&id].get(View::Front) {
            Some(Observation::Seen(s)) => s.position,
            other => panic!("{other:?}"),
        };
        let exo = |side| truth(LandmarkId::Lateral(side, Lateral::Exocanthion));
        let iod = exo(Side::Left).distance(exo(Side::Right));
        match d.points[&id] {
            Finding::Seen { position, .. } => position.distance(truth(id)) / iod,
            ref other => panic!("{other:?}"),
        }
    }

    #[test]
    fn a_face_box_beside_its_eyes_is_moved_onto_them() {
        // Synth hard seed 20261220, subject 192 (dark skin, side light): only the LBP
        // cascade found the face, its box off the face, and no eye confirmed
        // it; the pupils were sought in that box and the whole face followed them (front
        // NME 0.22). A box shifted onto the face holds an eye in each half.
        use crate::landmarks::scheme::Lateral;
        for side in [crate::geometry::Side::Left, crate::geometry::Side::Right] {
            let id = LandmarkId::Lateral(side, Lateral::Pupil);
            let e = front_error(crate::synth::Preset::Hard, 20261220, 192, id);
            assert!(e < PUPIL_TOLERANCE, "{side:?} {e}");
        }
    }

    /// How near the truth a pupil must be found above (iod): its usual error is 0.01.
    const PUPIL_TOLERANCE: f64 = 0.05;

    /// How near the truth the nose tip must be found above, full-size pixels: the profile's
    /// usual error is a few pixels, the wrong reading's was hundreds.
    const TIP_TOLERANCE_PX: f64 = 15.0;

    #[test]
    fn a_photo_without_a_face_is_searched_once_not_again_on_the_larger_copy() {
        // Grey noise: no cascade finds a face, at either copy's size.
        let mut state = 7u32;
        let img = RgbImage::from_fn(900, 1120, |_, _| {
            state = state.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
            let v = 100 + (state >> 28) as u8;
            image::Rgb([v, v, v])
        });
        let (faces, factor) =
            faces_in(&img, Path::new("noise.png"), &DetectConfig::default()).unwrap();
        assert!(faces.boxes.is_empty(), "{faces:?}");
        // The 480 px copy's factor (its sides are rounded to whole pixels).
        assert!((factor - 1120.0 / 480.0).abs() < 0.01, "{factor}");
        // Every pass of one copy, three passes of each cascade and the seeded search: the
        // 800 px copy was not searched (it counts its own searches too).
        assert_eq!(
            faces.searches,
            3 * face::FaceConfig::default().cascades.len() + 1
        );
    }

    #[test]
    fn a_face_the_small_copy_cannot_confirm_is_searched_again_at_the_working_size() {
        // At 100 px the sample's eyes are a few pixels, too few for the eye cascade, so
        // the face found there is not confirmed; at 800 px it is.
        let photo = crate::sample::sample_dir().join("front.png");
        let img = crate::photo::load_photo(&photo).unwrap();
        let cfg = |confirm| DetectConfig {
            cascade_long_side: 100,
            confirm_long_side: confirm,
            ..DetectConfig::default()
        };
        let (once, small) = faces_in(&img, &photo, &cfg(0)).unwrap();
        assert!(!once.boxes.is_empty() && !confirmed(&once));
        let (again, factor) = faces_in(&img, &photo, &cfg(800)).unwrap();
        assert!(confirmed(&again));
        assert!(factor < small, "{factor} {small}");
    }
}
