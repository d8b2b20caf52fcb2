//! Saving the operator's edits. Every change is applied to the landmark file on disk at
//! once: the edit goes through the file layer's own validation (the edited document is
//! re-parsed by [`LandmarkFile::from_json_str`], so the page can never write what `load`
//! would refuse), the previous version is kept beside it as `landmarks.json.bak`, and the
//! new one replaces the file atomically.
//!
//! Concurrency is optimistic, HTTP-style: a file's ETag is the sha256 of its bytes on disk,
//! and a save names the ETag it was based on. When the file has changed since (a second
//! tab, a second `facefit review`, a hand edit, a `detect` re-run), the save is refused as
//! [`SaveError::Stale`] rather than silently overwriting the other change. Hashing the
//! bytes, rather than counting saves in memory, catches writers outside this process too.

use crate::error::{Error, Result};
use crate::geometry::View;
use crate::landmarks::file::{sha256_hex, LandmarkFile, Observation, Source};
use crate::landmarks::scheme::LandmarkId;
use serde_json::{json, Map, Value};
use std::path::{Path, PathBuf};

/// Hex digits of the sha256 used as an ETag: 96 bits, collision-free for any edit history.
const ETAG_DIGITS: usize = 24;

/// The top-level field the review page records its verdict in (kept by the file layer as
/// an extra field, so every other reader ignores it).
pub const REVIEW_FIELD: &str = "review";

/// Review-ordering score of an observation an operator placed or that is ground truth:
/// fully trusted.
pub const TRUSTED: f64 = 1.0;
/// Score of an `auto` point without a confidence, and of `inferred` points: nothing vouches
/// for them, so they come first.
pub const UNVOUCHED: f64 = 0.0;

/// A landmark file as read from disk, with its ETag.
#[derive(Clone, Debug)]
pub struct Loaded {
    /// The parsed, validated file.
    pub file: LandmarkFile,
    /// sha256 prefix of the bytes on disk.
    pub etag: String,
    /// The bytes on disk, kept as the backup when a new version is saved over them.
    pub bytes: Vec<u8>,
}

/// The ETag of a file's bytes.
pub fn etag_of(bytes: &[u8]) -> String {
    let mut h = sha256_hex(bytes);
    h.truncate(ETAG_DIGITS);
    h
}

/// The backup kept beside `path`: `landmarks.json` -> `landmarks.json.bak`.
pub fn backup_path(path: &Path) -> PathBuf {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    path.with_file_name(format!("{name}.bak"))
}

/// Reads and validates a landmark file with its ETag.
///
/// # Errors
/// As [`LandmarkFile::load`].
pub fn load(path: &Path) -> Result<Loaded> {
    let bytes = crate::io::read(path, crate::io::ReadKind::Json)?;
    let text = std::str::from_utf8(&bytes)
        .map_err(|e| Error::invalid(path, format!("not UTF-8 text ({e})")))?;
    Ok(Loaded {
        file: LandmarkFile::from_json_str(text, path)?,
        etag: etag_of(&bytes),
        bytes,
    })
}

/// One edit from the page.
#[derive(Clone, Debug, PartialEq)]
pub enum Change {
    /// Set (or, with `None`, remove) the observation of a point in one view. The
    /// observation is in the file's own JSON form; without a `source` it is `manual`, as
    /// every placement by the operator is.
    Point {
        /// The landmark.
        id: LandmarkId,
        /// The photo.
        view: View,
        /// The new observation, or `None` to remove it (undoing an addition).
        observation: Option<Value>,
    },
    /// Several point edits and, optionally, the side view's facing, saved as one version:
    /// how the page undoes (or redoes) a whole re-detection or a turn of the side view.
    Batch {
        /// The point edits, as [`Change::Point`]'s fields.
        points: Vec<(LandmarkId, View, Option<Value>)>,
        /// The side view's facing fields (`facing`, and `facing_source` and
        /// `facing_confidence` when present; absent ones are removed), or `None` to leave
        /// the view as it is.
        facing: Option<Map<String, Value>>,
    },
    /// Record the operator's verdict on the whole subject.
    Verdict(Verdict),
}

/// The side view's fields a [`Change::Batch`] may set.
pub const FACING_FIELDS: [&str; 3] = ["facing", "facing_source", "facing_confidence"];

/// The operator's verdict on a subject.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Verdict {
    /// The landmarks are right as they stand.
    Accepted,
    /// Not (or no longer) accepted.
    Open,
}

/// Why a save did not happen.
#[derive(Debug)]
pub enum SaveError {
    /// The file changed since the page loaded it; nothing was written.
    Stale {
        /// The ETag the save was based on.
        expected: String,
        /// The ETag of the file now.
        current: String,
    },
    /// The edit was refused (bad id, off the image, ...) or the disk failed.
    Refused(Error),
}

impl std::fmt::Display for SaveError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            SaveError::Stale { expected, current } => write!(
                f,
                "not saved: the landmark file changed since this page loaded it (version \
                 {expected}, now {current}), perhaps in another tab; reload to see the \
                 latest and redo the change"
            ),
            SaveError::Refused(e) => write!(f, "not saved: {e}"),
        }
    }
}

impl From<Error> for SaveError {
    fn from(e: Error) -> Self {
        SaveError::Refused(e)
    }
}

/// Whether the subject carries an "accepted" verdict.
pub fn verdict(file: &LandmarkFile) -> Verdict {
    let accepted = file
        .extra()
        .get(REVIEW_FIELD)
        .and_then(|r| r.get("accepted"))
        .and_then(Value::as_bool)
        .unwrap_or(false);
    if accepted {
        Verdict::Accepted
    } else {
        Verdict::Open
    }
}

fn set_verdict(doc: &mut Map<String, Value>, v: Verdict) {
    doc.insert(
        REVIEW_FIELD.to_owned(),
        json!({ "accepted": v == Verdict::Accepted }),
    );
}

/// Applies `change` to the file at `path` when its ETag is still `expected`: writes the
/// current bytes to [`backup_path`], then the edited file atomically. A point edit clears
/// an earlier "accepted" verdict, since what was accepted has changed.
///
/// # Errors
/// [`SaveError::Stale`] when the file's ETag is not `expected` (nothing written);
/// [`SaveError::Refused`] with the file layer's message naming the point and problem when
/// the edited file would not load, or [`Error::Io`] when the disk fails.
pub fn apply(path: &Path, expected: &str, change: &Change) -> Result<Loaded, SaveError> {
    let old = load_expected(path, expected)?;
    let mut doc = match serde_json::to_value(&old.file) {
        Ok(Value::Object(m)) => m,
        _ => return Err(Error::invalid(path, "cannot serialise the landmark file").into()),
    };
    match change {
        Change::Point {
            id,
            view,
            observation,
        } => {
            edit_point(&mut doc, *id, *view, observation.clone());
            if verdict(&old.file) == Verdict::Accepted {
                set_verdict(&mut doc, Verdict::Open);
            }
        }
        Change::Batch { points, facing } => {
            for (id, view, observation) in points {
                edit_point(&mut doc, *id, *view, observation.clone());
            }
            if let Some(fields) = facing {
                edit_facing(&mut doc, fields);
            }
            if verdict(&old.file) == Verdict::Accepted {
                set_verdict(&mut doc, Verdict::Open);
            }
        }
        Change::Verdict(v) => set_verdict(&mut doc, *v),
    }
    let text = Value::Object(doc).to_string();
    let file = LandmarkFile::from_json_str(&text, path)?;
    write_version(path, &old, &file)
}

/// The file at `path` when its ETag is still `expected`.
///
/// # Errors
/// [`SaveError::Stale`] when it is not; [`SaveError::Refused`] when it cannot be read or
/// does not load.
pub fn load_expected(path: &Path, expected: &str) -> Result<Loaded, SaveError> {
    let old = load(path)?;
    if old.etag != expected {
        return Err(SaveError::Stale {
            expected: expected.to_owned(),
            current: old.etag,
        });
    }
    Ok(old)
}

/// Saves `file` (a re-detection's merge) over `old`, the version just read with
/// [`load_expected`]: reopens an "accepted" verdict when the points changed, keeps the
/// previous bytes as [`backup_path`] and writes atomically, as [`apply`] does.
///
/// # Errors
/// [`SaveError::Stale`] when the file changed on disk since `old` was read;
/// [`SaveError::Refused`] when `file` would not load again or the disk fails.
pub fn replace(path: &Path, old: &Loaded, mut file: LandmarkFile) -> Result<Loaded, SaveError> {
    let changed = file.points != old.file.points || file.views != old.file.views;
    if verdict(&old.file) == Verdict::Accepted && changed {
        file.set_extra(REVIEW_FIELD, json!({ "accepted": false }))?;
    }
    let text = serde_json::to_string(&file)
        .map_err(|e| Error::invalid(path, format!("cannot serialise the landmark file: {e}")))?;
    let file = LandmarkFile::from_json_str(&text, path)?;
    load_expected(path, &old.etag)?;
    write_version(path, old, &file)
}

/// Keeps the bytes `old` was read from as the backup, then writes `file` atomically.
fn write_version(path: &Path, old: &Loaded, file: &LandmarkFile) -> Result<Loaded, SaveError> {
    crate::io::write_atomic(&backup_path(path), &old.bytes)?;
    file.save(path)?;
    Ok(load(path)?)
}

/// The side view's facing fields ([`FACING_FIELDS`] present in the file), as a
/// [`Change::Batch`] sets them; `None` without a side view.
pub fn facing_fields(file: &LandmarkFile) -> Option<Map<String, Value>> {
    let side = serde_json::to_value(file.view(View::Side)?).ok()?;
    Some(
        FACING_FIELDS
            .iter()
            .filter_map(|k| side.get(*k).map(|v| ((*k).to_owned(), v.clone())))
            .collect(),
    )
}

/// An observation in the file's JSON form with its source always written (the file leaves
/// `auto` out of hidden points, and an edit without a source is taken as `manual`).
pub fn observation_json(o: &Observation) -> Value {
    let mut v = serde_json::to_value(o).unwrap_or(Value::Null);
    if let Some(m) = v.as_object_mut() {
        m.insert("source".into(), Value::from(o.source().name()));
    }
    v
}

fn edit_facing(doc: &mut Map<String, Value>, fields: &Map<String, Value>) {
    let Some(side) = doc
        .get_mut("views")
        .and_then(|v| v.get_mut("side"))
        .and_then(Value::as_object_mut)
    else {
        return;
    };
    for key in FACING_FIELDS {
        match fields.get(key) {
            Some(v) if !v.is_null() => {
                side.insert(key.to_owned(), v.clone());
            }
            _ => {
                side.remove(key);
            }
        }
    }
}

fn edit_point(doc: &mut Map<String, Value>, id: LandmarkId, view: View, obs: Option<Value>) {
    let points = doc
        .entry("points")
        .or_insert_with(|| Value::Object(Map::new()));
    let Some(points) = points.as_object_mut() else {
        return;
    };
    let entry = points
        .entry(id.to_string())
        .or_insert_with(|| Value::Object(Map::new()));
    if let Some(point) = entry.as_object_mut() {
        match obs {
            Some(mut o) => {
                if let Some(m) = o.as_object_mut() {
                    m.entry("source")
                        .or_insert_with(|| Value::from(Source::Manual.name()));
                }
                point.insert(view.name().to_owned(), o);
            }
            None => {
                point.remove(view.name());
            }
        }
        if point.is_empty() {
            points.remove(&id.to_string());
        }
    }
}

/// How much the review trusts an observation, in [0, 1]: the detector's confidence for
/// `auto`, [`TRUSTED`] for `manual` and `truth`, [`UNVOUCHED`] for `inferred` and for
/// `auto` without a confidence. Lists sort by it, least trusted first.
pub fn trust(obs: &Observation) -> f64 {
    match obs {
        Observation::Seen(s) => match s.source {
            Source::Auto => s.confidence.unwrap_or(UNVOUCHED),
            Source::Inferred => UNVOUCHED,
            Source::Manual | Source::Truth => TRUSTED,
        },
        Observation::Hidden { source } => match source {
            Source::Auto | Source::Inferred => UNVOUCHED,
            Source::Manual | Source::Truth => TRUSTED,
        },
    }
}

/// The least trust of any observation in the file ([`TRUSTED`] for an empty file): how
/// urgently the subject needs review.
pub fn least_trust(file: &LandmarkFile) -> f64 {
    View::ALL
        .into_iter()
        .flat_map(|v| file.observations_in(v).map(|(_, o)| trust(o)))
        .fold(TRUSTED, f64::min)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::{Facing, PixelPoint};
    use crate::landmarks::file::{PointObservations, ViewInfo, Views};
    use crate::landmarks::scheme::Midline;
    use std::collections::BTreeMap;

    fn write_file(dir: &Path) -> PathBuf {
        let views = Views::new(
            Some(ViewInfo::new("front.png", 100, 100, None, None)),
            Some(ViewInfo::new(
                "side.png",
                100,
                100,
                None,
                Some(Facing::Left),
            )),
        );
        let mut points = BTreeMap::new();
        points.insert(
            LandmarkId::Midline(Midline::Pronasale),
            PointObservations::new(
                Some(Observation::auto(PixelPoint::new(50.0, 60.0), 0.4)),
                Some(Observation::manual(PixelPoint::new(20.0, 61.0))),
            ),
        );
        let file = LandmarkFile::new("t1", views, points).unwrap();
        let path = dir.join("landmarks.json");
        file.save(&path).unwrap();
        path
    }

    fn nose() -> LandmarkId {
        LandmarkId::Midline(Midline::Pronasale)
    }

    #[test]
    fn a_point_edit_is_saved_as_manual_with_the_old_file_as_backup() {
        let dir = tempfile::tempdir().unwrap();
        let path = write_file(dir.path());
        let before = std::fs::read(&path).unwrap();
        let l = load(&path).unwrap();
        let change = Change::Point {
            id: nose(),
            view: View::Front,
            observation: Some(json!({"x": 55.5, "y": 62.25})),
        };
        let after = apply(&path, &l.etag, &change).unwrap();
        assert_eq!(
            after.file.observation(nose(), View::Front),
            Some(&Observation::manual(PixelPoint::new(55.5, 62.25)))
        );
        assert_eq!(std::fs::read(backup_path(&path)).unwrap(), before);
        assert_ne!(after.etag, l.etag);
        assert_eq!(load(&path).unwrap().etag, after.etag);
    }

    #[test]
    fn a_save_based_on_an_old_version_is_refused_and_writes_nothing() {
        let dir = tempfile::tempdir().unwrap();
        let path = write_file(dir.path());
        let l = load(&path).unwrap();
        let hide = Change::Point {
            id: nose(),
            view: View::Side,
            observation: Some(json!({"hidden": true})),
        };
        apply(&path, &l.etag, &hide).unwrap();
        let now = std::fs::read(&path).unwrap();
        let err = apply(&path, &l.etag, &hide).unwrap_err();
        assert!(matches!(err, SaveError::Stale { .. }));
        assert!(err.to_string().contains("another tab"), "{err}");
        assert_eq!(std::fs::read(&path).unwrap(), now);
    }

    #[test]
    fn an_edit_off_the_image_is_refused_naming_the_point() {
        let dir = tempfile::tempdir().unwrap();
        let path = write_file(dir.path());
        let l = load(&path).unwrap();
        let change = Change::Point {
            id: nose(),
            view: View::Front,
            observation: Some(json!({"x": 500.0, "y": 10.0})),
        };
        let err = apply(&path, &l.etag, &change).unwrap_err().to_string();
        assert!(err.contains("pronasale"), "{err}");
        assert!(!backup_path(&path).exists());
    }

    #[test]
    fn accepting_records_the_verdict_and_a_later_edit_reopens_it() {
        let dir = tempfile::tempdir().unwrap();
        let path = write_file(dir.path());
        let l = load(&path).unwrap();
        let l = apply(&path, &l.etag, &Change::Verdict(Verdict::Accepted)).unwrap();
        assert_eq!(verdict(&l.file), Verdict::Accepted);
        let change = Change::Point {
            id: nose(),
            view: View::Front,
            observation: None,
        };
        let l = apply(&path, &l.etag, &change).unwrap();
        assert_eq!(verdict(&l.file), Verdict::Open);
        assert_eq!(l.file.observation(nose(), View::Front), None);
        assert!(l.file.observation(nose(), View::Side).is_some());
    }

    #[test]
    fn the_least_trusted_observation_rates_the_file() {
        let dir = tempfile::tempdir().unwrap();
        let l = load(&write_file(dir.path())).unwrap();
        assert!((least_trust(&l.file) - 0.4).abs() < 1e-12);
        assert_eq!(trust(&Observation::hidden(Source::Manual)), TRUSTED);
    }
}
