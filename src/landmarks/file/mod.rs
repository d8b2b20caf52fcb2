//! `landmarks.json`, the user-correctable layer between detection and fitting
//! (`docs/formats.md`): which photos the points belong to, and for every landmark id and
//! view either a pixel position with its source (`auto`, `manual`, `inferred`, `truth`) or
//! the statement that the point is hidden.
//!
//! The file is meant to be edited by hand, so loading is a validator rather than a plain
//! deserialiser: the text goes through a lexical pre-pass (`landmarks::lenient`) so that `NaN`,
//! `Infinity` and repeated keys are named instead of drowned in a JSON syntax error, and the
//! parsed value is checked field by field so every refusal is one line naming the file, the
//! point, the view and the problem. Points are keyed by [`LandmarkId`], so a saved file lists
//! them in the scheme's order and saving is deterministic: load, save, load, save gives the
//! same bytes.
//!
//! Unknown fields: at the top level and inside a view they are kept and written back
//! unchanged, so a file from a later, compatible version (or `truth.json`, which adds `mesh`
//! and projections to a landmark file) survives a re-run of `detect`. A key within two edits
//! of a known one (`"widht"`) is refused as a typo rather than kept. Inside a point
//! observation nothing unknown is accepted: an observation's meaning must be fully
//! understood, and a misspelt `"source"` there would silently change the fit.
//!
//! Merging ([`LandmarkFile::merge`]) is how a re-run of the detector respects the operator:
//! `manual` (and `truth`) observations are kept exactly, `auto` and `inferred` ones are
//! replaced by the proposal.

use super::scheme::LandmarkId;
use crate::error::{Error, Result};
use crate::geometry::{Facing, PixelPoint, View};
use serde::ser::SerializeMap;
use serde::{Deserialize, Serialize, Serializer};
use serde_json::{Map, Value};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

mod hints;
mod merge;
mod parse;
mod photo;
mod validate;

pub use photo::sha256_hex;
use validate::validate;

/// The value of the `format` field.
pub const FORMAT: &str = "facefit-landmarks";
/// The file-format version this code reads and writes.
pub const VERSION: u64 = 1;
/// The value of the `scheme` field: the 22/35-point scheme of `docs/landmarks.md`.
pub const SCHEME: &str = "facefit-22";

/// The top-level keys of version 1.
const TOP_KEYS: [&str; 6] = ["format", "version", "scheme", "subject", "views", "points"];

/// Where a point's position came from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Source {
    /// Proposed by the detector; may carry a confidence.
    Auto,
    /// Placed or confirmed by an operator; never overwritten by a re-run.
    Manual,
    /// Not observed; taken from the generic model where the fitter needed it.
    Inferred,
    /// Exact ground truth from `synth`.
    Truth,
}

impl Source {
    /// Every source, in the order the spec lists them.
    pub const ALL: [Source; 4] = [
        Source::Auto,
        Source::Manual,
        Source::Inferred,
        Source::Truth,
    ];

    /// The lower-case name used in files.
    pub fn name(self) -> &'static str {
        match self {
            Source::Auto => "auto",
            Source::Manual => "manual",
            Source::Inferred => "inferred",
            Source::Truth => "truth",
        }
    }

    /// Whether a re-run of the detector may replace an observation from this source:
    /// estimates may be replaced, an operator's placement and ground truth may not.
    pub fn is_replaceable(self) -> bool {
        match self {
            Source::Auto | Source::Inferred => true,
            Source::Manual | Source::Truth => false,
        }
    }

    pub(super) fn parse(s: &str) -> Option<Source> {
        Source::ALL.into_iter().find(|src| src.name() == s)
    }
}

impl std::fmt::Display for Source {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// A point seen in one photo.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Seen {
    /// Its position in the photo's pixels.
    pub position: PixelPoint,
    /// Who put it there.
    pub source: Source,
    /// The detector's confidence in [0, 1]; only for [`Source::Auto`].
    pub confidence: Option<f64>,
}

/// One landmark in one view: seen at a position, or hidden.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Observation {
    /// Visible at a position.
    Seen(Seen),
    /// Not visible in this photo (behind the nose, outside the silhouette, ...). The source
    /// says who decided so; in the file it defaults to `auto` when absent.
    Hidden {
        /// Who decided the point is hidden.
        source: Source,
    },
}

impl Observation {
    /// A point seen at `position`, without a confidence.
    pub fn seen(position: PixelPoint, source: Source) -> Self {
        Observation::Seen(Seen {
            position,
            source,
            confidence: None,
        })
    }

    /// A detector's proposal with its confidence in [0, 1].
    pub fn auto(position: PixelPoint, confidence: f64) -> Self {
        Observation::Seen(Seen {
            position,
            source: Source::Auto,
            confidence: Some(confidence),
        })
    }

    /// A point an operator placed.
    pub fn manual(position: PixelPoint) -> Self {
        Observation::seen(position, Source::Manual)
    }

    /// A point that is not visible, as decided by `source`.
    pub fn hidden(source: Source) -> Self {
        Observation::Hidden { source }
    }

    /// Who made this observation.
    pub fn source(&self) -> Source {
        match self {
            Observation::Seen(s) => s.source,
            Observation::Hidden { source } => *source,
        }
    }

    /// The position when seen.
    pub fn position(&self) -> Option<PixelPoint> {
        match self {
            Observation::Seen(s) => Some(s.position),
            Observation::Hidden { .. } => None,
        }
    }
}

impl Serialize for Observation {
    fn serialize<S: Serializer>(&self, s: S) -> std::result::Result<S::Ok, S::Error> {
        match self {
            Observation::Seen(seen) => {
                let len = if seen.confidence.is_some() { 4 } else { 3 };
                let mut m = s.serialize_map(Some(len))?;
                m.serialize_entry("x", &seen.position.x)?;
                m.serialize_entry("y", &seen.position.y)?;
                m.serialize_entry("source", &seen.source)?;
                if let Some(c) = seen.confidence {
                    m.serialize_entry("confidence", &c)?;
                }
                m.end()
            }
            // `auto` is the default when reading, so it is left out, as in the spec's
            // example; any other source is written so that re-reading gives it back.
            Observation::Hidden { source } => {
                let explicit = *source != Source::Auto;
                let mut m = s.serialize_map(Some(if explicit { 2 } else { 1 }))?;
                m.serialize_entry("hidden", &true)?;
                if explicit {
                    m.serialize_entry("source", source)?;
                }
                m.end()
            }
        }
    }
}

/// A landmark's observations in the two views; a view it is not given in is `None`.
#[derive(Clone, Copy, Debug, PartialEq, Default, Serialize)]
pub struct PointObservations {
    /// In the front photo.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub front: Option<Observation>,
    /// In the side photo.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub side: Option<Observation>,
}

impl PointObservations {
    /// Observations from the two views.
    pub fn new(front: Option<Observation>, side: Option<Observation>) -> Self {
        Self { front, side }
    }

    /// The observation in `view`.
    pub fn get(&self, view: View) -> Option<&Observation> {
        match view {
            View::Front => self.front.as_ref(),
            View::Side => self.side.as_ref(),
        }
    }

    /// Sets (or with `None` removes) the observation in `view`.
    pub fn set(&mut self, view: View, observation: Option<Observation>) {
        match view {
            View::Front => self.front = observation,
            View::Side => self.side = observation,
        }
    }

    /// True when neither view has an observation.
    pub fn is_empty(&self) -> bool {
        self.front.is_none() && self.side.is_none()
    }
}

/// The photo a view's points belong to.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ViewInfo {
    /// The image file, relative to the directory of the landmark file.
    pub image: String,
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// sha256 of the image file's bytes, lower-case hex; `None` skips the check.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub sha256: Option<String>,
    /// Where the nose points: required for the side view, absent for the front.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub facing: Option<Facing>,
    /// How sure the detector was of the facing (side view only, optional): the chosen
    /// facing's share of the two facings' evidence, 0.5 (a coin toss) to 1; the review page
    /// flags a doubtful one.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub facing_confidence: Option<f64>,
    /// Who chose the facing (side view only, optional): `manual` when an operator set it,
    /// and a re-detection then reads the profile that way round only; absent (or `auto`)
    /// when the detector chose it.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub facing_source: Option<Source>,
    /// Fields this version does not know, kept for writing back.
    #[serde(flatten)]
    extra: Map<String, Value>,
}

impl ViewInfo {
    /// A view of an image of known size and hash. `facing` is `Some` for the side view.
    pub fn new(
        image: impl Into<String>,
        width: u32,
        height: u32,
        sha256: Option<String>,
        facing: Option<Facing>,
    ) -> Self {
        Self {
            image: image.into(),
            width,
            height,
            sha256,
            facing,
            facing_confidence: None,
            facing_source: None,
            extra: Map::new(),
        }
    }

    /// Unknown fields read from the file, written back on save.
    pub fn extra(&self) -> &Map<String, Value> {
        &self.extra
    }
}

/// The views a file declares; either may be absent (a front-only or side-only set).
#[derive(Clone, Debug, PartialEq, Default, Serialize)]
pub struct Views {
    /// The front photo.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub front: Option<ViewInfo>,
    /// The side photo.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub side: Option<ViewInfo>,
}

impl Views {
    /// The two views.
    pub fn new(front: Option<ViewInfo>, side: Option<ViewInfo>) -> Self {
        Self { front, side }
    }

    /// The view's photo, if declared.
    pub fn get(&self, view: View) -> Option<&ViewInfo> {
        match view {
            View::Front => self.front.as_ref(),
            View::Side => self.side.as_ref(),
        }
    }

    fn get_mut(&mut self, view: View) -> &mut Option<ViewInfo> {
        match view {
            View::Front => &mut self.front,
            View::Side => &mut self.side,
        }
    }
}

/// A whole `landmarks.json`: the photos and every observed point. The header fields
/// (`format`, `version`, `scheme`) are the constants [`FORMAT`], [`VERSION`] and [`SCHEME`]:
/// a file with other values is refused, so they are not stored.
#[derive(Clone, Debug, PartialEq)]
pub struct LandmarkFile {
    /// The subject's id (the photo-set folder name).
    pub subject: String,
    /// The photos.
    pub views: Views,
    /// The observations, in the scheme's order.
    pub points: BTreeMap<LandmarkId, PointObservations>,
    /// Unknown top-level fields, written back on save.
    extra: Map<String, Value>,
}

impl Serialize for LandmarkFile {
    fn serialize<S: Serializer>(&self, s: S) -> std::result::Result<S::Ok, S::Error> {
        let mut m = s.serialize_map(Some(TOP_KEYS.len() + self.extra.len()))?;
        m.serialize_entry("format", FORMAT)?;
        m.serialize_entry("version", &VERSION)?;
        m.serialize_entry("scheme", SCHEME)?;
        m.serialize_entry("subject", &self.subject)?;
        m.serialize_entry("views", &self.views)?;
        m.serialize_entry("points", &self.points)?;
        for (k, v) in &self.extra {
            m.serialize_entry(k, v)?;
        }
        m.end()
    }
}

/// The pseudo-path used in errors about a file built in memory rather than read.
fn in_memory_origin(subject: &str) -> PathBuf {
    PathBuf::from(format!("landmarks of '{subject}'"))
}

impl LandmarkFile {
    /// A file from its parts, validated like a loaded one.
    ///
    /// # Errors
    /// [`Error::Invalid`] (named "landmarks of 'SUBJECT'") for anything [`LandmarkFile::load`]
    /// would refuse: no view, a side view without `facing`, a point off its image or in an
    /// undeclared view, a confidence outside [0, 1] or on a non-auto point, NaN.
    pub fn new(
        subject: impl Into<String>,
        views: Views,
        points: BTreeMap<LandmarkId, PointObservations>,
    ) -> Result<LandmarkFile> {
        let subject = subject.into();
        validate(&views, &points).map_err(|m| Error::invalid(in_memory_origin(&subject), m))?;
        Ok(LandmarkFile {
            subject,
            views,
            points,
            extra: Map::new(),
        })
    }

    /// A file from per-view positions (index 0 front, 1 side, as [`View::ALL`]), all with
    /// the same `source`: the shape synthetic data and tests produce.
    ///
    /// # Errors
    /// As [`LandmarkFile::new`].
    pub fn from_positions(
        subject: impl Into<String>,
        views: Views,
        source: Source,
        positions: &BTreeMap<LandmarkId, [Option<PixelPoint>; 2]>,
    ) -> Result<LandmarkFile> {
        let points = positions
            .iter()
            .map(|(id, [front, side])| {
                let obs = |p: &Option<PixelPoint>| p.map(|p| Observation::seen(p, source));
                (*id, PointObservations::new(obs(front), obs(side)))
            })
            .filter(|(_, o)| !o.is_empty())
            .collect();
        LandmarkFile::new(subject, views, points)
    }

    /// Reads and validates a landmark file.
    ///
    /// # Errors
    /// [`Error::Io`] when unreadable; [`Error::Json`] for malformed JSON, with line, column
    /// and the enclosing point; [`Error::Invalid`] naming the point, view and problem for
    /// everything the module docs list (unknown id with a suggestion, NaN, off-image
    /// coordinates, bad confidence, undeclared view, wrong header, missing `facing`, zero
    /// size, a key given twice).
    pub fn load(path: &Path) -> Result<LandmarkFile> {
        let bytes = crate::io::read(path, crate::io::ReadKind::Json)?;
        let text = std::str::from_utf8(&bytes)
            .map_err(|e| Error::invalid(path, format!("not UTF-8 text ({e})")))?;
        LandmarkFile::from_json_str(text, path)
    }

    /// Writes the file atomically as pretty JSON; the output is a function of the content
    /// alone, so load, save, load, save gives identical bytes.
    ///
    /// # Errors
    /// [`Error::Invalid`] naming `path` when the content would not load again (edited into
    /// an invalid state), else as [`crate::io::write_json_atomic`].
    pub fn save(&self, path: &Path) -> Result<()> {
        let mut set = crate::io::StagedSet::new();
        self.stage(&mut set, path)?;
        set.commit().map(|_| ())
    }

    /// As [`LandmarkFile::save`], staged into `set` to land with the rest of an output set.
    ///
    /// # Errors
    /// As [`LandmarkFile::save`].
    pub fn stage(&self, set: &mut crate::io::StagedSet, path: &Path) -> Result<()> {
        validate(&self.views, &self.points)
            .map_err(|m| Error::invalid(path, format!("refusing to write: {m}")))?;
        set.write_json(path, self)
    }

    /// The observation of `id` in `view`.
    pub fn observation(&self, id: LandmarkId, view: View) -> Option<&Observation> {
        self.points.get(&id)?.get(view)
    }

    /// The position of `id` in `view` when it is seen there.
    pub fn seen(&self, id: LandmarkId, view: View) -> Option<PixelPoint> {
        self.observation(id, view)?.position()
    }

    /// Every observation in `view`, in the scheme's order.
    pub fn observations_in(
        &self,
        view: View,
    ) -> impl Iterator<Item = (LandmarkId, &Observation)> + '_ {
        self.points
            .iter()
            .filter_map(move |(id, obs)| obs.get(view).map(|o| (*id, o)))
    }

    /// Sets the observation of `id` in `view` (the caller keeps the file valid; `save`
    /// checks).
    pub fn set(&mut self, id: LandmarkId, view: View, observation: Observation) {
        self.points
            .entry(id)
            .or_default()
            .set(view, Some(observation));
    }

    /// Where the nose points in the side photo; [`Facing::Left`] (the paper's case) when the
    /// file has no side view.
    pub fn facing(&self) -> Facing {
        self.views
            .side
            .as_ref()
            .and_then(|s| s.facing)
            .unwrap_or_default()
    }

    /// Whether the file declares `view`.
    pub fn has_view(&self, view: View) -> bool {
        self.views.get(view).is_some()
    }

    /// The photo of `view`, if declared.
    pub fn view(&self, view: View) -> Option<&ViewInfo> {
        self.views.get(view)
    }

    /// Unknown top-level fields (e.g. `mesh` in `truth.json`), written back on save.
    pub fn extra(&self) -> &Map<String, Value> {
        &self.extra
    }

    /// Adds or replaces a top-level field beyond version 1's (as `synth` adds `mesh`).
    ///
    /// # Errors
    /// [`Error::Setting`] when `key` is one of the file's own fields.
    pub fn set_extra(&mut self, key: &str, value: Value) -> Result<()> {
        if TOP_KEYS.contains(&key) {
            return Err(Error::Setting(format!(
                "'{key}' is a landmark-file field, not an extra one"
            )));
        }
        self.extra.insert(key.to_owned(), value);
        Ok(())
    }

    /// Every observation an operator made (`manual`, seen or hidden), in the scheme's order,
    /// front before side: what a re-run of the detector must respect and may use to
    /// constrain its search.
    pub fn manual_points(&self) -> Vec<(LandmarkId, View, Observation)> {
        self.points
            .iter()
            .flat_map(|(id, obs)| {
                View::ALL
                    .into_iter()
                    .filter_map(move |v| obs.get(v).map(|o| (*id, v, *o)))
            })
            .filter(|(_, _, o)| o.source() == Source::Manual)
            .collect()
    }
}

#[cfg(test)]
mod tests;
