//! Detection accuracy on real photos with reference points only (`facefit eval
//! --reference`): each photo of the reference ([`super::reference`]) detected alone, in
//! parallel, and scored by [`super::metrics::score_view`], the one NME of the project; then
//! summarised per view over photos and over people.
//!
//! Several photos of one person are not independent (one face, one beard, one pair of
//! glasses), so a set of 99 photos of 53 people says less than 99 people would: the
//! per-person figures weigh each person once, a person's NME being the mean of their
//! photos' (and a person with a refused photo failing, as the photo does). There is no mesh,
//! so nothing is fitted. A photo that cannot be read (missing, undecodable, another size than
//! the reference says) is recorded with its reason and counts as a refusal, so a broken set
//! never looks better than a complete one; the other photos go on.

use super::metrics::{self, nme_or_infinity};
use super::reference::{ReferencePhoto, ReferenceView};
use super::{
    conventions, remove_earlier, summarise_records, EvalConfig, NmeStats, Timings, ViewRecord,
    ViewSummary, DETECTED_FILE,
};
use crate::detect::detect_images;
use crate::error::{Error, Result};
use crate::geometry::{Facing, View};
use crate::landmarks::file::LandmarkFile;
use crate::model::FaceModel;
use crate::photo::{LoadedPhoto, SubjectPhotos};
use rayon::prelude::*;
use serde::Serialize;
use std::collections::BTreeMap;
use std::path::Path;
use std::time::Instant;

/// `eval.json`'s format name for a reference evaluation.
pub const REFERENCE_EVAL_FORMAT: &str = "facefit-eval-reference";
/// Its format version.
pub const REFERENCE_EVAL_VERSION: u32 = 1;

/// What became of one photo.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum PhotoOutcome {
    /// Detected and scored.
    Read,
    /// The detector found no face.
    NoFace,
    /// The photo could not be read or its landmarks written (the reason is recorded).
    Failed,
}

/// One photo's evaluation.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct PhotoEval {
    /// The photo as the reference names it.
    pub id: String,
    /// The person it shows.
    pub person: String,
    /// The detector that read it.
    pub view: View,
    /// The view as the reference names it.
    pub reference_view: ReferenceView,
    /// Read, refused, or failed.
    pub outcome: PhotoOutcome,
    /// Why it failed or was refused.
    pub error: Option<String>,
    /// The side's facing in the reference.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub facing_reference: Option<Facing>,
    /// The side's facing the detector read (absent when it did not read the photo).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub facing_read: Option<Facing>,
    /// The score (refused when not read).
    #[serde(flatten)]
    pub record: ViewRecord,
    /// The detector's warnings.
    pub warnings: Vec<String>,
    /// Wall-clock milliseconds (not part of the deterministic output).
    #[serde(skip)]
    pub elapsed_ms: f64,
}

impl PhotoEval {
    /// The NME with a refusal (or failure) as infinity.
    pub fn badness(&self) -> f64 {
        nme_or_infinity(self.record.score.nme)
    }
}

/// The photos of a detection of one view alone: `loaded` as that view, no other.
pub(super) fn one_view(view: View, loaded: LoadedPhoto) -> SubjectPhotos {
    match view {
        View::Front => SubjectPhotos {
            front: Some(loaded),
            side: None,
        },
        View::Side => SubjectPhotos {
            front: None,
            side: Some(loaded),
        },
    }
}

/// The photo read, checked against the reference's size, and decoded.
///
/// # Errors
/// An unreadable or undecodable photo, or one of another size than the reference's.
pub(crate) fn load_checked(p: &ReferencePhoto) -> Result<LoadedPhoto> {
    let path = p.photo();
    let bytes = crate::io::read(&path, crate::io::ReadKind::Photo)?;
    p.truth.check_image(p.view(), &path, &bytes)?;
    LoadedPhoto::decode(&path, bytes)
}

/// The photo detected alone into `out_file`: the detected file, or `None` for no face.
///
/// # Errors
/// The photo's refusal ([`load_checked`]), a detection error other than no face, a
/// failed write.
fn detect_photo(
    p: &ReferencePhoto,
    out_file: &Path,
    generic: &FaceModel,
    cfg: &EvalConfig,
) -> Result<(Option<LandmarkFile>, Vec<String>)> {
    if let Some(dir) = out_file.parent() {
        crate::io::create_dir(dir)?;
    }
    remove_earlier(out_file)?;
    let loaded = load_checked(p)?;
    let photos = one_view(p.view(), loaded);
    match detect_images(&photos, out_file, &p.person, generic, &cfg.detect) {
        Ok(o) => {
            o.file.save(out_file)?;
            Ok((Some(o.file), o.warnings))
        }
        Err(Error::NoFace(_)) => Ok((None, Vec::new())),
        Err(e) => Err(e),
    }
}

/// Detects and scores one photo, its landmarks in `out/<photo>/landmarks.json`.
pub fn evaluate_photo(
    p: &ReferencePhoto,
    out: &Path,
    generic: &FaceModel,
    cfg: &EvalConfig,
) -> PhotoEval {
    let start = Instant::now();
    let view = p.view();
    let out_file = out.join(&p.out_key).join(DETECTED_FILE);
    let (detected, warnings, outcome, error) = match detect_photo(p, &out_file, generic, cfg) {
        Ok((Some(d), w)) => (Some(d), w, PhotoOutcome::Read, None),
        Ok((None, w)) => (
            None,
            w,
            PhotoOutcome::NoFace,
            Some(Error::NoFace(p.photo()).to_string()),
        ),
        Err(e) => (None, Vec::new(), PhotoOutcome::Failed, Some(e.to_string())),
    };
    // The reference was checked to normalise its view when it was read.
    let score = metrics::score_view(&p.truth, detected.as_ref(), view).unwrap_or_else(|| {
        metrics::ViewScore {
            norm_px: 0.0,
            nme: None,
            points: Vec::new(),
        }
    });
    let facing = |f: &LandmarkFile| f.view(View::Side).and_then(|i| i.facing);
    PhotoEval {
        id: p.id.clone(),
        person: p.person.clone(),
        view,
        reference_view: p.reference_view,
        outcome,
        error,
        facing_reference: facing(&p.truth),
        facing_read: detected.as_ref().and_then(facing),
        record: ViewRecord {
            refused: score.nme.is_none(),
            score,
        },
        warnings,
        elapsed_ms: start.elapsed().as_secs_f64() * 1e3,
    }
}

/// Every photo evaluated in parallel, in the reference's order.
pub fn evaluate_photos(
    photos: &[ReferencePhoto],
    out: &Path,
    generic: &FaceModel,
    cfg: &EvalConfig,
) -> Vec<PhotoEval> {
    photos
        .par_iter()
        .map(|p| evaluate_photo(p, out, generic, cfg))
        .collect()
}

/// One person in one view.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct PersonEval {
    /// The person.
    pub person: String,
    /// Their photos in this view.
    pub photos: usize,
    /// Of which refused or failed.
    pub refused: usize,
    /// The mean of their photos' NMEs; `None` when any was refused (the person fails).
    pub nme: Option<f64>,
}

/// One view over people.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct PeopleSummary {
    /// People with a photo in the view.
    pub count: usize,
    /// People with a refused or failed photo.
    pub refused: usize,
    /// Their figures, each person weighing once.
    #[serde(flatten)]
    pub stats: NmeStats,
    /// Every person, sorted.
    pub people: Vec<PersonEval>,
}

/// The view's figures per person; `None` when no photo is in the view.
pub fn people_summary(photos: &[PhotoEval], view: View) -> Option<PeopleSummary> {
    let mut by: BTreeMap<&str, Vec<Option<f64>>> = BTreeMap::new();
    for p in photos.iter().filter(|p| p.view == view) {
        by.entry(&p.person).or_default().push(p.record.score.nme);
    }
    if by.is_empty() {
        return None;
    }
    let people: Vec<PersonEval> = by
        .into_iter()
        .map(|(person, nmes)| {
            let answered: Vec<f64> = nmes.iter().flatten().copied().collect();
            PersonEval {
                person: person.to_string(),
                photos: nmes.len(),
                refused: nmes.len() - answered.len(),
                nme: (answered.len() == nmes.len())
                    .then(|| metrics::mean(&answered))
                    .flatten(),
            }
        })
        .collect();
    let errors: Vec<f64> = people.iter().map(|p| nme_or_infinity(p.nme)).collect();
    Some(PeopleSummary {
        count: people.len(),
        refused: people.iter().filter(|p| p.nme.is_none()).count(),
        stats: NmeStats::of(&errors),
        people,
    })
}

/// How the side photos' facing was read.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct FacingSummary {
    /// Side photos read.
    pub read: usize,
    /// Read facing the reference's way.
    pub right: usize,
    /// Read facing the other way (their points then all miss, the sides being swapped).
    pub wrong: usize,
}

fn facing_summary(photos: &[PhotoEval]) -> Option<FacingSummary> {
    let read: Vec<&PhotoEval> = photos
        .iter()
        .filter(|p| p.view == View::Side && p.outcome == PhotoOutcome::Read)
        .collect();
    if read.is_empty() {
        return None;
    }
    let right = read
        .iter()
        .filter(|p| p.facing_read.is_some() && p.facing_read == p.facing_reference)
        .count();
    Some(FacingSummary {
        read: read.len(),
        right,
        wrong: read.len() - right,
    })
}

/// `eval.json` of a reference evaluation.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ReferenceReport {
    /// Always [`REFERENCE_EVAL_FORMAT`].
    pub format: &'static str,
    /// Always [`REFERENCE_EVAL_VERSION`].
    pub version: u32,
    /// The reference evaluated, as given.
    pub reference: String,
    /// The failure threshold used (and the AUC's limit).
    pub failure_threshold: f64,
    /// How NME, misses, refusals and people are defined.
    pub conventions: BTreeMap<&'static str, &'static str>,
    /// Photos evaluated (within the limit).
    pub photos_evaluated: usize,
    /// Photos that could not be read (counted as refused).
    pub photos_failed: usize,
    /// Distinct people evaluated.
    pub people_evaluated: usize,
    /// Per view, over photos.
    pub detection: BTreeMap<View, ViewSummary>,
    /// Per view, over people.
    pub people: BTreeMap<View, PeopleSummary>,
    /// The side photos' facing.
    pub facing: Option<FacingSummary>,
    /// The worst photos by NME (refusals infinite), worst first.
    pub worst: Vec<String>,
    /// Every photo, in the reference's order.
    pub photos: Vec<PhotoEval>,
    /// The operator loop's effort (`--operator`), when it was played.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub operator: Option<super::operator::OperatorReport>,
    /// Wall-clock figures (the only part that changes between runs).
    pub timings: Timings,
}

/// The conventions of a reference evaluation: the synthetic ones that apply, and people.
fn reference_conventions() -> BTreeMap<&'static str, &'static str> {
    let mut c = conventions();
    c.retain(|k, _| !k.starts_with("fit_"));
    c.insert(
        "nme_front",
        "mean point error / distance between the reference's two exocanthia",
    );
    c.insert(
        "nme_side",
        "mean point error / sqrt(w*h) of the box around the side photo's reference points",
    );
    c.insert("photo", "each photo is detected alone; an oblique photo is read as a side view; a photo that cannot be read counts as refused");
    c.insert("person", "the reference's 'person', else the S-number (S001) in the file name, else the file; a person's NME is the mean of their photos', and a person with a refused photo fails");
    c
}

/// Summarises the evaluated photos into `eval.json`'s content.
pub fn summarise_photos(
    reference: &Path,
    photos: Vec<PhotoEval>,
    worst: usize,
    timings: Timings,
) -> ReferenceReport {
    let detection = View::ALL
        .iter()
        .filter_map(|v| {
            let records: Vec<&ViewRecord> = photos
                .iter()
                .filter(|p| p.view == *v)
                .map(|p| &p.record)
                .collect();
            Some((*v, summarise_records(&records)?))
        })
        .collect();
    let people = View::ALL
        .iter()
        .filter_map(|v| Some((*v, people_summary(&photos, *v)?)))
        .collect();
    let mut ranked: Vec<&PhotoEval> = photos.iter().collect();
    ranked.sort_by(|a, b| b.badness().total_cmp(&a.badness()).then(a.id.cmp(&b.id)));
    let distinct: std::collections::BTreeSet<&str> =
        photos.iter().map(|p| p.person.as_str()).collect();
    ReferenceReport {
        format: REFERENCE_EVAL_FORMAT,
        version: REFERENCE_EVAL_VERSION,
        reference: reference.display().to_string(),
        failure_threshold: metrics::FAILURE_THRESHOLD,
        conventions: reference_conventions(),
        photos_evaluated: photos.len(),
        photos_failed: photos
            .iter()
            .filter(|p| p.outcome == PhotoOutcome::Failed)
            .count(),
        people_evaluated: distinct.len(),
        detection,
        people,
        facing: facing_summary(&photos),
        worst: ranked.iter().take(worst).map(|p| p.id.clone()).collect(),
        photos,
        operator: None,
        timings,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::eval::metrics::ViewScore;

    fn photo(id: &str, person: &str, view: View, nme: Option<f64>) -> PhotoEval {
        PhotoEval {
            id: id.into(),
            person: person.into(),
            view,
            reference_view: ReferenceView::Front,
            outcome: if nme.is_some() {
                PhotoOutcome::Read
            } else {
                PhotoOutcome::NoFace
            },
            error: None,
            facing_reference: None,
            facing_read: None,
            record: ViewRecord {
                refused: nme.is_none(),
                score: ViewScore {
                    norm_px: 100.0,
                    nme,
                    points: Vec::new(),
                },
            },
            warnings: Vec::new(),
            elapsed_ms: 0.0,
        }
    }

    #[test]
    fn a_persons_nme_is_the_mean_of_their_photos_and_a_refused_photo_fails_them() {
        let photos = [
            photo("a1", "A", View::Front, Some(0.02)),
            photo("a2", "A", View::Front, Some(0.10)),
            photo("b1", "B", View::Front, Some(0.04)),
            photo("c1", "C", View::Front, Some(0.03)),
            photo("c2", "C", View::Front, None),
            photo("a3", "A", View::Side, Some(0.5)),
        ];
        let p = people_summary(&photos, View::Front).unwrap();
        assert_eq!((p.count, p.refused), (3, 1));
        let a = &p.people[0];
        assert_eq!((a.person.as_str(), a.photos, a.refused), ("A", 2, 0));
        assert!((a.nme.unwrap() - 0.06).abs() < 1e-12);
        assert_eq!(p.people[2].nme, None, "C has a refused photo");
        // Answered people 0.06 and 0.04: mean 0.05; C fails, A and B do not.
        assert!((p.stats.nme_mean.unwrap() - 0.05).abs() < 1e-12);
        assert!((p.stats.failure_rate - 1.0 / 3.0).abs() < 1e-12);
        assert_eq!(people_summary(&photos, View::Side).unwrap().count, 1);
    }

    #[test]
    fn photos_are_summarised_per_view_with_refusals_in_the_failure_rate_and_ranked_worst_first() {
        let photos = vec![
            photo("a1", "A", View::Front, Some(0.02)),
            photo("a2", "A", View::Front, Some(0.10)),
            photo("b1", "B", View::Front, None),
            photo("s1", "A", View::Side, Some(0.5)),
        ];
        let timings = Timings {
            total_s: 0.0,
            jobs: 1,
            subject_ms: BTreeMap::new(),
        };
        let r = summarise_photos(Path::new("ref.json"), photos, 2, timings);
        let f = &r.detection[&View::Front];
        assert_eq!((f.count, f.refused), (3, 1));
        assert!(
            (f.nme_mean.unwrap() - 0.06).abs() < 1e-12,
            "refusals left out"
        );
        assert!(
            (f.failure_rate - 2.0 / 3.0).abs() < 1e-12,
            "0.10 and the refusal"
        );
        assert_eq!(r.worst, ["b1", "s1"]);
        assert_eq!((r.photos_evaluated, r.people_evaluated), (4, 2));
        assert!(!r.conventions.contains_key("fit_alignment"));
    }
}
