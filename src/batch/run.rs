//! One subject of a batch, start to finish: decide whether it is up to date, detect (the
//! operator's points kept), fit, texture, export, and record the outcome in the subject's
//! completion marker `OUT/<id>/batch.json`, written last.
//!
//! Why a marker written last: every output is written atomically, so a run killed at any
//! moment leaves each file either complete or absent; the marker is what says "this
//! subject's outputs belong together and to these inputs". A subject is up to date only
//! when its marker says done, records the same input hash and settings, the landmark file
//! it wrote is unchanged, and every output it lists exists.
//!
//! An operator who corrects `OUT/<id>/landmarks.json` (`facefit review OUT`) changes its
//! hash; the next run sees the edit, redoes the subject, and takes that file as the
//! existing one so its manual points are kept. The photo set `IN` is never written.
//!
//! Each input file is read once per run ([`read_inputs`]): those bytes give the input hash,
//! and a subject that is redone decodes its photos from them once, for detection and the
//! texture alike; a skipped subject decodes nothing.

use super::plan::{file_hash, read_inputs, InputBytes, SubjectInputs, LANDMARKS_FILE};
use super::summary::{ReviewPoint, StageTimings, Status, SubjectRecord};
use super::BatchConfig;
use crate::anim::expression::ExpressionSet;
use crate::detect::{detect_images, relative_to};
use crate::error::{Error, Result};
use crate::geometry::View;
use crate::landmarks::file::{LandmarkFile, Observation, Source};
use crate::model::FaceModel;
use crate::photo::{LoadedPhoto, SubjectPhotos};
use crate::pipeline::{fit_subject_with_photos, write_outputs, OUTPUT_FILES};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// The completion marker's name in `OUT/<id>/`.
pub const MARKER_FILE: &str = "batch.json";
/// `format` of the marker.
pub const MARKER_FORMAT: &str = "facefit-batch-subject";
/// Version of the marker format.
pub const MARKER_VERSION: u32 = 1;

/// `OUT/<id>/batch.json`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Marker {
    /// Always [`MARKER_FORMAT`].
    pub format: String,
    /// [`MARKER_VERSION`].
    pub version: u32,
    /// The facefit that wrote it.
    pub facefit_version: String,
    /// Fingerprint of the settings that shape the outputs ([`BatchConfig::fingerprint`]).
    pub settings: String,
    /// [`input_hash`](super::plan::input_hash) of the subject's inputs when it was processed.
    pub input_sha256: String,
    /// sha256 of the `OUT/<id>/landmarks.json` this run wrote (or found), to notice an
    /// operator's later edit.
    pub landmarks_sha256: Option<String>,
    /// The files of `OUT/<id>/` the run wrote.
    pub outputs: Vec<String>,
    /// The outcome (status `done` or `failed`).
    pub record: SubjectRecord,
    /// Whether a failure may pass on its own (an I/O error: a full disk, a network file
    /// system hiccup), so the next run retries it even with the same inputs.
    #[serde(default)]
    pub retry: bool,
}

/// What the run shares between subjects: the models, loaded once.
pub struct Shared<'a> {
    /// The generic face.
    pub generic: &'a FaceModel,
    /// The expression library for the exports.
    pub expressions: &'a ExpressionSet,
    /// The batch's settings.
    pub config: &'a BatchConfig,
}

fn ms(t: Instant) -> f64 {
    t.elapsed().as_secs_f64() * 1e3
}

fn read_marker(path: &Path) -> Option<Marker> {
    let m: Marker = crate::io::read_json(path).ok()?;
    (m.format == MARKER_FORMAT && m.version == MARKER_VERSION).then_some(m)
}

/// Removes temporary files a killed run left in `dir` (`.NAME.PID.tmp`, see
/// [`crate::io::write_atomic`]); only called on folders this process alone writes.
fn remove_stale_temporaries(dir: &Path) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for e in entries.flatten() {
        let name = e.file_name().to_string_lossy().into_owned();
        if name.starts_with('.') && name.ends_with(".tmp") {
            // A leftover that cannot be removed is harmless: it is never read.
            let _ = std::fs::remove_file(e.path());
        }
    }
}

/// Processes one subject into `out/<id>/` and returns its summary record; never fails:
/// every error becomes a failed record with the error's one line as its reason.
pub fn process(subject: &SubjectInputs, out: &Path, shared: &Shared<'_>) -> SubjectRecord {
    let start = Instant::now();
    let dir = out.join(&subject.id);
    let marker_path = dir.join(MARKER_FILE);
    let previous = read_marker(&marker_path);
    let mut timings = StageTimings::default();
    let outcome = skip_or_run(subject, &dir, previous.as_ref(), shared, &mut timings);
    let (record, marker) = match outcome {
        Ok(Processed::UpToDate(record)) => return record,
        Ok(Processed::Ran {
            result,
            inputs,
            settings,
            written_landmarks,
        }) => {
            timings.total = ms(start);
            let ran = Ran {
                subject,
                dir: &dir,
                previous: previous.as_ref(),
                inputs,
                settings,
                written_landmarks,
            };
            let (record, marker) = ran.record(result, timings);
            (record, Some(marker))
        }
        Err(e) => {
            timings.total = ms(start);
            (
                SubjectRecord::failed(&subject.id, e.to_string(), timings),
                None,
            )
        }
    };
    if let Some(marker) = marker {
        if let Err(e) = crate::io::write_json_atomic(&marker_path, &marker) {
            // The outputs are there but unrecorded: the subject is redone next time.
            let mut failed = SubjectRecord::failed(&subject.id, e.to_string(), timings);
            failed.warnings = record.warnings;
            return failed;
        }
    }
    record
}

/// Skips the subject when its marker says it is up to date, else runs it.
///
/// # Errors
/// Errors of the output folder and of reading the inputs; the run's own errors are in
/// [`Processed::Ran`].
fn skip_or_run(
    subject: &SubjectInputs,
    dir: &Path,
    previous: Option<&Marker>,
    shared: &Shared<'_>,
    timings: &mut StageTimings,
) -> Result<Processed> {
    crate::io::create_dir(dir)?;
    remove_stale_temporaries(dir);
    // One read of each input serves the hash and, when the subject is redone, the
    // decoding for detection and the texture.
    let bytes = read_inputs(subject)?;
    let inputs = bytes.hash();
    let landmarks_now = file_hash(&dir.join(LANDMARKS_FILE));
    let settings = shared.config.fingerprint();
    if let Some(m) = previous {
        // A failure is final for the same inputs (the same photo gives the same
        // refusal) unless it was an I/O error.
        let up_to_date = shared.config.redo == super::Redo::Changed
            && !(m.record.status == Status::Failed && m.retry)
            && m.input_sha256 == inputs
            && m.settings == settings
            && m.landmarks_sha256 == landmarks_now
            && m.outputs.iter().all(|f| dir.join(f).is_file());
        if up_to_date {
            let mut record = m.record.clone();
            if record.status == Status::Done {
                record.status = Status::Skipped;
            }
            return Ok(Processed::UpToDate(record));
        }
    }
    // The operator edited the landmark file this batch wrote: it is the existing file.
    let edited = previous
        .and_then(|m| m.landmarks_sha256.as_ref())
        .is_some_and(|h| landmarks_now.as_ref().is_some_and(|now| now != h));
    let mut written_landmarks = None;
    let result = fit_one(
        subject,
        bytes,
        dir,
        edited,
        shared,
        timings,
        &mut written_landmarks,
    );
    Ok(Processed::Ran {
        result,
        inputs,
        settings,
        written_landmarks,
    })
}

/// A subject that was run, for its record and marker.
struct Ran<'a> {
    subject: &'a SubjectInputs,
    dir: &'a Path,
    previous: Option<&'a Marker>,
    inputs: String,
    settings: String,
    written_landmarks: Option<PathBuf>,
}

impl Ran<'_> {
    /// The summary record of the run's `result` and the marker that records it.
    fn record(
        self,
        result: Result<(SubjectRecord, Vec<String>)>,
        timings: StageTimings,
    ) -> (SubjectRecord, Marker) {
        let landmarks_sha256 = match &self.written_landmarks {
            Some(_) => file_hash(&self.dir.join(LANDMARKS_FILE)),
            // Nothing written: keep what the last marker knew, so an operator's edit
            // of a failed subject's file is still recognised as one next time.
            None => self.previous.and_then(|m| m.landmarks_sha256.clone()),
        };
        let (record, outputs, retry) = match result {
            Ok((mut record, outputs)) => {
                record.timings_ms = timings;
                (record, outputs, false)
            }
            Err(e) => (
                SubjectRecord::failed(&self.subject.id, e.to_string(), timings),
                self.written_landmarks
                    .iter()
                    .map(|_| LANDMARKS_FILE.to_owned())
                    .collect(),
                matches!(e, Error::Io { .. }),
            ),
        };
        let marker = Marker {
            format: MARKER_FORMAT.into(),
            version: MARKER_VERSION,
            facefit_version: env!("CARGO_PKG_VERSION").into(),
            settings: self.settings,
            input_sha256: self.inputs,
            landmarks_sha256,
            outputs,
            record: record.clone(),
            retry,
        };
        (record, marker)
    }
}

enum Processed {
    UpToDate(SubjectRecord),
    Ran {
        result: Result<(SubjectRecord, Vec<String>)>,
        inputs: String,
        settings: String,
        written_landmarks: Option<PathBuf>,
    },
}

/// A photo's name as seen from `dir`, with forward slashes so the file travels.
fn name_from(dir: &Path, photo: &Path) -> String {
    relative_to(photo, dir).to_string_lossy().replace('\\', "/")
}

/// Puts the photo `src` at `dest` atomically: a hard link where the file system allows
/// (no second copy of every photo; the bytes in IN are not touched), else a copy.
///
/// # Errors
/// [`Error::Io`] naming `dest` when neither works.
fn place_photo(src: &Path, dest: &Path) -> Result<()> {
    let name = dest
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let tmp = dest.with_file_name(format!(".{name}.{}.tmp", std::process::id()));
    let _ = std::fs::remove_file(&tmp);
    if std::fs::hard_link(src, &tmp).is_err() {
        std::fs::copy(src, &tmp).map_err(|e| Error::io(dest, e))?;
    }
    let renamed = std::fs::rename(&tmp, dest);
    // Renaming a link over another link to the same file does nothing and leaves the
    // temporary name behind (POSIX): remove it either way.
    let _ = std::fs::remove_file(&tmp);
    renamed.map_err(|e| Error::io(dest, e))
}

/// Detects, fits, textures and exports one subject into `dir`, recording each stage's time
/// and the landmark file once written; its record (timings not yet filled) and outputs.
///
/// # Errors
/// The subject's problem, and errors of any stage.
fn fit_one(
    subject: &SubjectInputs,
    mut bytes: InputBytes,
    dir: &Path,
    edited: bool,
    shared: &Shared<'_>,
    timings: &mut StageTimings,
    written_landmarks: &mut Option<PathBuf>,
) -> Result<(SubjectRecord, Vec<String>)> {
    if let Some(problem) = &subject.problem {
        return Err(Error::invalid(&subject.dir, problem.clone()));
    }
    let cfg = shared.config;
    let out_landmarks = dir.join(LANDMARKS_FILE);
    let existing = existing_landmarks(subject, dir, edited);
    let t = Instant::now();
    // Decoded once, for detection and then the texture (the detect stage's time includes
    // the decoding, as it did when detection read the photos itself).
    let mut decode = |role: &str| {
        bytes
            .take(role)
            .map(|(path, b)| LoadedPhoto::decode(&path, b))
            .transpose()
    };
    let photos = SubjectPhotos {
        front: decode("front")?,
        side: decode("side")?,
    };
    let outcome = detect_images(&photos, &existing, &subject.id, shared.generic, &cfg.detect)?;
    let mut file = outcome.file;
    let placed = place_photos(&mut file, subject, dir, &existing)?;
    file.save(&out_landmarks)?;
    *written_landmarks = Some(out_landmarks.clone());
    timings.detect = ms(t);
    // One of two photos shows no face: the other view's points are kept in the subject's
    // landmark file for the operator, but the subject fails, as `facefit detect` does, rather
    // than be fitted from one view without saying so.
    if let Some(photo) = outcome.no_face {
        return Err(Error::NoFaceInOne {
            photo,
            written: out_landmarks,
        });
    }

    let t = Instant::now();
    let (file, fitted) =
        fit_subject_with_photos(shared.generic, &out_landmarks, &photos, &cfg.fit)?;
    let total_fit = ms(t);
    timings.texture = fitted.timings_ms.get("texture").copied().unwrap_or(0.0);
    timings.fit = (total_fit - timings.texture).max(0.0);

    let t = Instant::now();
    write_outputs(dir, &out_landmarks, &file, &fitted, shared.expressions)?;
    timings.export = ms(t);

    let mut warnings = outcome.warnings;
    warnings.extend(fitted.fitted.report.warnings.iter().cloned());
    warnings.extend(fitted.warnings.iter().cloned());
    if let Some(missing) = missing_photo_warning(subject) {
        warnings.insert(0, missing.into());
    }
    let mut outputs = placed;
    outputs.push(LANDMARKS_FILE.to_owned());
    outputs.extend(OUTPUT_FILES.iter().map(|f| (*f).to_owned()));
    Ok((
        done_record(subject, &file, warnings, cfg.review_below),
        outputs,
    ))
}

/// The file whose manual points are kept: the operator's edit of our output, else the
/// operator's file in the photo set, else none (a name that does not exist).
fn existing_landmarks(subject: &SubjectInputs, dir: &Path, edited: bool) -> PathBuf {
    if edited {
        dir.join(LANDMARKS_FILE)
    } else if let Some(l) = &subject.landmarks {
        l.clone()
    } else {
        dir.join(".no-existing-landmarks.json")
    }
}

/// Puts the subject's photos beside the output landmark file and names them in `file`;
/// the names placed.
///
/// OUT/<id>/ is then self-contained (the review page serves only photos inside a
/// subject's folder) and the file names them plainly. A view the `existing` file declares
/// without a photo keeps a path to where that file said it was.
///
/// # Errors
/// [`Error::Invalid`] for a photo path without a file name; [`Error::Io`] from placing.
fn place_photos(
    file: &mut LandmarkFile,
    subject: &SubjectInputs,
    dir: &Path,
    existing: &Path,
) -> Result<Vec<String>> {
    let source_dir = existing.parent().unwrap_or(Path::new("."));
    let mut placed = Vec::new();
    for (view, photo) in [(View::Front, &subject.front), (View::Side, &subject.side)] {
        let info = match view {
            View::Front => file.views.front.as_mut(),
            View::Side => file.views.side.as_mut(),
        };
        let Some(info) = info else { continue };
        info.image = match photo {
            Some(p) => {
                let name = p
                    .file_name()
                    .map(|n| n.to_string_lossy().into_owned())
                    .ok_or_else(|| Error::invalid(p, "not a file name"))?;
                place_photo(p, &dir.join(&name))?;
                placed.push(name.clone());
                name
            }
            None => name_from(dir, &source_dir.join(&info.image)),
        };
    }
    Ok(placed)
}

/// The warning that leads a one-photo subject's record, if it is one.
fn missing_photo_warning(subject: &SubjectInputs) -> Option<&'static str> {
    if subject.side.is_none() {
        Some("side photo missing: fitted from the front alone, depth from the generic model")
    } else if subject.front.is_none() {
        Some("front photo missing: fitted from the side alone, width from the generic model")
    } else {
        None
    }
}

/// A done subject's record: its views, warnings and confidences (timings filled later).
fn done_record(
    subject: &SubjectInputs,
    file: &LandmarkFile,
    warnings: Vec<String>,
    review_below: f64,
) -> SubjectRecord {
    let views = match (file.has_view(View::Front), file.has_view(View::Side)) {
        (true, true) => "front+side",
        (true, false) => "front",
        (false, _) => "side",
    };
    let (mean, min, review) = confidences(file, review_below);
    SubjectRecord {
        subject: subject.id.clone(),
        status: Status::Done,
        reason: None,
        views: Some(views.to_owned()),
        warnings,
        timings_ms: StageTimings::default(),
        confidence_mean: mean,
        confidence_min: min,
        review,
    }
}

/// Mean and minimum confidence of the detector's (`auto`) points, and those below
/// `review_below`, least confident first (ties in the scheme's order).
pub fn confidences(
    file: &LandmarkFile,
    review_below: f64,
) -> (Option<f64>, Option<f64>, Vec<ReviewPoint>) {
    let mut all = Vec::new();
    for view in View::ALL {
        for (id, obs) in file.observations_in(view) {
            if let Observation::Seen(s) = obs {
                if let (Source::Auto, Some(c)) = (s.source, s.confidence) {
                    all.push((id, view, c));
                }
            }
        }
    }
    if all.is_empty() {
        return (None, None, Vec::new());
    }
    let mean = all.iter().map(|(_, _, c)| c).sum::<f64>() / all.len() as f64;
    let min = all.iter().map(|(_, _, c)| *c).fold(f64::INFINITY, f64::min);
    let mut low: Vec<_> = all
        .into_iter()
        .filter(|(_, _, c)| *c < review_below)
        .collect();
    low.sort_by(|a, b| a.2.total_cmp(&b.2));
    let review = low
        .into_iter()
        .map(|(id, view, c)| ReviewPoint {
            point: id.to_string(),
            view: view.to_string(),
            confidence: c,
        })
        .collect();
    (Some(mean), Some(min), review)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::PixelPoint;
    use crate::landmarks::file::{ViewInfo, Views};
    use crate::landmarks::scheme::{LandmarkId, Midline};

    #[test]
    fn confidences_average_the_detector_points_and_list_the_weak_ones_weakest_first() {
        let views = Views::new(Some(ViewInfo::new("front.png", 100, 100, None, None)), None);
        let mut file = LandmarkFile::new("s", views, Default::default()).unwrap();
        let p = PixelPoint::new(10.0, 10.0);
        file.set(
            LandmarkId::Midline(Midline::Nasion),
            View::Front,
            Observation::auto(p, 0.9),
        );
        file.set(
            LandmarkId::Midline(Midline::Stomion),
            View::Front,
            Observation::auto(p, 0.3),
        );
        file.set(
            LandmarkId::Midline(Midline::Menton),
            View::Front,
            Observation::auto(p, 0.1),
        );
        // An operator's point has no confidence and is not counted.
        file.set(
            LandmarkId::Midline(Midline::Pronasale),
            View::Front,
            Observation::manual(p),
        );
        let (mean, min, review) = confidences(&file, 0.4);
        assert!((mean.unwrap() - 1.3 / 3.0).abs() < 1e-12);
        assert_eq!(min, Some(0.1));
        let ids: Vec<&str> = review.iter().map(|r| r.point.as_str()).collect();
        assert_eq!(ids, ["menton", "stomion"]);
        assert_eq!(review[0].view, "front");
    }

    #[test]
    fn a_photo_is_placed_twice_without_leaving_a_temporary() {
        let dir = tempfile::tempdir().unwrap();
        let src = dir.path().join("src.png");
        std::fs::write(&src, b"photo").unwrap();
        let dest = dir.path().join("front.png");
        place_photo(&src, &dest).unwrap();
        place_photo(&src, &dest).unwrap();
        assert_eq!(std::fs::read(&dest).unwrap(), b"photo");
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 2);
    }

    #[test]
    fn a_subject_reads_and_decodes_each_photo_once_and_a_rerun_decodes_none() {
        use crate::io::counted::{DECODES, READS};
        let dir = tempfile::tempdir().unwrap();
        let input = dir.path().join("in");
        std::fs::create_dir_all(input.join("s1")).unwrap();
        for f in ["front.png", "side.png"] {
            std::fs::copy(
                crate::sample::sample_dir().join(f),
                input.join("s1").join(f),
            )
            .unwrap();
        }
        let subject = super::super::plan::discover(&input).unwrap().remove(0);
        let generic = crate::model::generic::bundled_generic().unwrap();
        let expressions = ExpressionSet::bundled().unwrap();
        let mut config = BatchConfig {
            jobs: 1,
            progress: super::super::Progress::Hidden,
            ..BatchConfig::default()
        };
        // A small atlas keeps the test quick; reads and decodes do not depend on it.
        config.fit.texture.size = 256;
        let shared = Shared {
            generic: &generic,
            expressions: &expressions,
            config: &config,
        };
        let out = dir.path().join("out");
        let first = process(&subject, &out, &shared);
        assert_eq!(first.status, Status::Done, "{:?}", first.reason);
        let photos = [input.join("s1/front.png"), input.join("s1/side.png")];
        for p in &photos {
            assert_eq!(
                READS.of(p),
                1,
                "{} read once for hash, detection and fit",
                p.display()
            );
            assert_eq!(DECODES.of(p), 1, "{} decoded once", p.display());
        }
        // The fit textured from the decoded photos, not from the copies placed in OUT.
        for p in ["front.png", "side.png"] {
            let placed = out.join("s1").join(p);
            assert!(placed.is_file());
            assert_eq!((READS.of(&placed), DECODES.of(&placed)), (0, 0), "{p}");
        }
        let second = process(&subject, &out, &shared);
        assert_eq!(second.status, Status::Skipped);
        for p in &photos {
            assert_eq!(
                READS.of(p),
                2,
                "the rerun reads each photo once, for its hash"
            );
            assert_eq!(DECODES.of(p), 1, "the rerun decodes nothing");
        }
    }

    #[test]
    fn stale_temporaries_are_removed_and_finished_files_kept() {
        let dir = tempfile::tempdir().unwrap();
        std::fs::write(dir.path().join(".model.json.123.tmp"), b"half").unwrap();
        std::fs::write(dir.path().join("model.json"), b"{}").unwrap();
        remove_stale_temporaries(dir.path());
        let names: Vec<String> = std::fs::read_dir(dir.path())
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        assert_eq!(names, ["model.json"]);
    }
}
