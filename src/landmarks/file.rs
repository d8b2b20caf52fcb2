//! `landmarks.json`, the user-correctable layer between detection and fitting
//! (`spec/interfaces.md`): which photos the points belong to, and for every landmark id and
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

use super::lenient::{self, NonFinite, Segment};
use super::scheme::LandmarkId;
use crate::error::{Error, Result};
use crate::geometry::{Facing, PixelPoint, View};
use serde::ser::SerializeMap;
use serde::{Deserialize, Serialize, Serializer};
use serde_json::{Map, Value};
use sha2::{Digest, Sha256};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// The value of the `format` field.
pub const FORMAT: &str = "facefit-landmarks";
/// The file-format version this code reads and writes.
pub const VERSION: u64 = 1;
/// The value of the `scheme` field: the 22/35-point scheme of `spec/landmarks.md`.
pub const SCHEME: &str = "facefit-22";

/// Number of hex digits of a sha256 shown in messages: enough to tell two photos apart at a
/// glance (48 bits), short enough to keep the message on one line.
const SHORT_HASH_DIGITS: usize = 12;

/// An unknown key this close (in edits) to a known one is taken for a typo and refused;
/// two edits catch a swapped or doubled letter without flagging unrelated names.
const TYPO_DISTANCE: usize = 2;

/// The top-level keys of version 1.
const TOP_KEYS: [&str; 6] = ["format", "version", "scheme", "subject", "views", "points"];
/// The keys of a view.
const VIEW_KEYS: [&str; 5] = ["image", "width", "height", "sha256", "facing"];
/// The keys of an observation.
const OBSERVATION_KEYS: [&str; 5] = ["x", "y", "source", "confidence", "hidden"];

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

    fn parse(s: &str) -> Option<Source> {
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
            extra: Map::new(),
        }
    }

    /// Describes the image at `path`: its file name (the photo-set layout keeps
    /// `landmarks.json` beside the photos; set [`ViewInfo::image`] otherwise), its pixel size
    /// from the header, and the sha256 of its bytes. `facing` is `Some` for a side view.
    ///
    /// # Errors
    /// [`Error::Io`] when the file cannot be read, [`Error::Image`] when its format or size
    /// cannot be recognised.
    pub fn for_image(path: &Path, facing: Option<Facing>) -> Result<ViewInfo> {
        ViewInfo::for_image_bytes(path, &crate::io::read(path)?, facing)
    }

    /// As [`ViewInfo::for_image`], from the bytes already read from `path` (callers that
    /// also decode the photo read it once).
    ///
    /// # Errors
    /// [`Error::Image`] when the format or size cannot be recognised.
    pub fn for_image_bytes(path: &Path, bytes: &[u8], facing: Option<Facing>) -> Result<ViewInfo> {
        let (width, height) = image_dimensions(path, bytes)?;
        let image = path
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .ok_or_else(|| Error::Image {
                path: path.to_path_buf(),
                message: "not a file name".into(),
            })?;
        Ok(ViewInfo::new(
            image,
            width,
            height,
            Some(sha256_hex(bytes)),
            facing,
        ))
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

/// sha256 of `bytes` as 64 lower-case hex digits.
pub fn sha256_hex(bytes: &[u8]) -> String {
    Sha256::digest(bytes)
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect()
}

fn short_hash(h: &str) -> &str {
    h.get(..SHORT_HASH_DIGITS).unwrap_or(h)
}

fn image_dimensions(path: &Path, bytes: &[u8]) -> Result<(u32, u32)> {
    use image::ImageDecoder;
    let image_error = |message: String| Error::Image {
        path: path.to_path_buf(),
        message,
    };
    let mut decoder = image::ImageReader::new(std::io::Cursor::new(bytes))
        .with_guessed_format()
        .map_err(|e| image_error(format!("cannot read: {e}")))?
        .into_decoder()
        .map_err(|e| image_error(format!("cannot read the image size: {e}")))?;
    let (w, h) = decoder.dimensions();
    // Points are in upright pixels (crate::photo applies the EXIF orientation), so the
    // recorded size is the upright one: a quarter turn swaps width and height.
    use image::metadata::Orientation as O;
    let turned = matches!(
        decoder.orientation().unwrap_or(O::NoTransforms),
        O::Rotate90 | O::Rotate270 | O::Rotate90FlipH | O::Rotate270FlipH
    );
    Ok(if turned { (h, w) } else { (w, h) })
}

/// Levenshtein distance, for "did you mean" suggestions.
fn edit_distance(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut row: Vec<usize> = (0..=b.len()).collect();
    for (i, ca) in a.chars().enumerate() {
        let mut diagonal = row[0];
        row[0] = i + 1;
        for (j, cb) in b.iter().enumerate() {
            let substitution = diagonal + usize::from(ca != *cb);
            diagonal = row[j + 1];
            row[j + 1] = substitution.min(row[j] + 1).min(row[j + 1] + 1);
        }
    }
    row[b.len()]
}

/// The candidate closest to `word`.
fn closest<'a>(word: &str, candidates: impl IntoIterator<Item = &'a str>) -> Option<&'a str> {
    candidates
        .into_iter()
        .min_by_key(|c| edit_distance(word, c))
}

/// The known key `key` is probably a misspelling of, if any.
fn typo_of<'a>(key: &str, known: &[&'a str]) -> Option<&'a str> {
    known
        .iter()
        .copied()
        .find(|k| edit_distance(key, k) <= TYPO_DISTANCE)
}

/// Longest piece of the file's own text quoted in a message; a pasted paragraph in the
/// wrong field should not turn a one-line error into a screenful.
const MAX_QUOTED_CHARS: usize = 40;

/// Text from the file made safe for a one-line message: control characters and newlines
/// escaped, long text cut with an ellipsis.
fn shown(s: &str) -> String {
    let escaped: String = s.escape_debug().collect();
    if escaped.chars().count() <= MAX_QUOTED_CHARS {
        escaped
    } else {
        let cut: String = escaped.chars().take(MAX_QUOTED_CHARS).collect();
        format!("{cut}...")
    }
}

/// Describes a JSON value's type for "is not a number" messages.
fn describe_value(v: &Value) -> String {
    match v {
        Value::Null => "null".into(),
        Value::Bool(b) => b.to_string(),
        Value::Number(n) => n.to_string(),
        Value::String(s) => format!("the string \"{}\"", shown(s)),
        Value::Array(_) => "a list".into(),
        Value::Object(_) => "an object".into(),
    }
}

/// Names a key path the way messages do: "point 'pronasale' front: x", "views.side.facing".
fn describe_path(path: &[Segment]) -> String {
    let names: Vec<String> = path
        .iter()
        .map(|s| match s {
            Segment::Key(k) => shown(k),
            Segment::Index(i) => i.to_string(),
        })
        .collect();
    match names.as_slice() {
        [points, id, rest @ ..] if points == "points" => match rest {
            [] => format!("point '{id}'"),
            [view] => format!("point '{id}' {view}"),
            [view, field, ..] => format!("point '{id}' {view}: {field}"),
        },
        _ => names.join("."),
    }
}

/// A finite number, or a message saying what `field` holds instead.
fn finite_number(v: &Value, field: &str) -> std::result::Result<f64, String> {
    match v {
        Value::Number(n) => n
            .as_f64()
            .ok_or_else(|| format!("{field} = {n} is not a usable number")),
        Value::String(s) => match NonFinite::from_sentinel(s) {
            Some(nf) => Err(format!("{field} is {}", nf.describe())),
            None => Err(format!("{field} is {}, not a number", describe_value(v))),
        },
        other => Err(format!(
            "{field} is {}, not a number",
            describe_value(other)
        )),
    }
}

fn whole_pixels(v: &Value, field: &str) -> std::result::Result<u32, String> {
    let n = finite_number(v, field)?;
    // Writers such as Python's json module may give a size as 1024.0; a whole-valued float
    // is still a whole number of pixels.
    let whole_valued = n.fract() == 0.0 && (0.0..=f64::from(u32::MAX)).contains(&n);
    let whole = v
        .as_u64()
        .and_then(|n| u32::try_from(n).ok())
        // Truncation cannot happen: the value was just checked to be a whole u32.
        .or_else(|| whole_valued.then_some(n as u32));
    match whole {
        Some(0) => Err(format!("{field} is 0; an image has at least one pixel")),
        Some(w) => Ok(w),
        None => Err(format!("{field} = {n} is not a whole number of pixels")),
    }
}

fn string_field<'a>(v: &'a Value, field: &str) -> std::result::Result<&'a str, String> {
    v.as_str()
        .filter(|s| NonFinite::from_sentinel(s).is_none())
        .ok_or_else(|| format!("{field} is {}, not a string", describe_value(v)))
}

fn view_of_name(name: &str) -> Option<View> {
    View::ALL.into_iter().find(|v| v.name() == name)
}

fn unknown_view(context: &str, name: &str) -> String {
    format!(
        "{context}unknown view '{}' (expected 'front' or 'side')",
        shown(name)
    )
}

/// Parses one view's description.
fn parse_view(view: View, v: &Value) -> std::result::Result<ViewInfo, String> {
    let at = format!("views.{view}");
    let obj = v
        .as_object()
        .ok_or_else(|| format!("{at} is {}, not an object", describe_value(v)))?;
    let mut extra = Map::new();
    for (k, value) in obj {
        if VIEW_KEYS.contains(&k.as_str()) {
            continue;
        }
        if let Some(known) = typo_of(k, &VIEW_KEYS) {
            return Err(format!(
                "{at}: unknown field '{}' (did you mean '{known}'?)",
                shown(k)
            ));
        }
        extra.insert(k.clone(), value.clone());
    }
    let required = |key: &str| {
        obj.get(key)
            .ok_or_else(|| format!("{at}: '{key}' is missing"))
    };
    let image = string_field(required("image")?, &format!("{at}.image"))?;
    if image.is_empty() {
        return Err(format!("{at}.image is empty"));
    }
    let width = whole_pixels(required("width")?, &format!("{at}.width"))?;
    let height = whole_pixels(required("height")?, &format!("{at}.height"))?;
    let sha256 = obj
        .get("sha256")
        .map(|h| string_field(h, &format!("{at}.sha256")).map(str::to_owned))
        .transpose()?;
    let facing = match (view, obj.get("facing")) {
        (View::Front, None) => None,
        (View::Front, Some(_)) => {
            return Err(format!(
                "{at}: 'facing' is only for the side view (where the nose points)"
            ))
        }
        (View::Side, None) => {
            return Err(format!(
                "{at}: 'facing' is missing (where the nose points in the side photo: 'left' or 'right')"
            ))
        }
        (View::Side, Some(f)) => match f.as_str() {
            Some("left") => Some(Facing::Left),
            Some("right") => Some(Facing::Right),
            _ => {
                return Err(format!(
                    "{at}.facing is {}, expected 'left' or 'right'",
                    describe_value(f)
                ))
            }
        },
    };
    Ok(ViewInfo {
        image: image.to_owned(),
        width,
        height,
        sha256,
        facing,
        extra,
    })
}

/// Parses one observation; `at` is "point 'id' view".
fn parse_observation(at: &str, v: &Value) -> std::result::Result<Observation, String> {
    let obj = v
        .as_object()
        .ok_or_else(|| format!("{at} is {}, not an object", describe_value(v)))?;
    if let Some(k) = obj.keys().find(|k| !OBSERVATION_KEYS.contains(&k.as_str())) {
        let hint = closest(k, OBSERVATION_KEYS)
            .filter(|c| edit_distance(k, c) <= TYPO_DISTANCE)
            .map(|c| format!(" (did you mean '{c}'?)"))
            .unwrap_or_else(|| format!(" (allowed: {})", OBSERVATION_KEYS.join(", ")));
        return Err(format!("{at}: unknown field '{}'{hint}", shown(k)));
    }
    let source = obj
        .get("source")
        .map(|s| {
            s.as_str().and_then(Source::parse).ok_or_else(|| {
                format!(
                    "{at}: source is {}, expected one of auto, manual, inferred, truth",
                    describe_value(s)
                )
            })
        })
        .transpose()?;
    let hidden = match obj.get("hidden") {
        None => false,
        Some(Value::Bool(b)) => *b,
        Some(other) => {
            return Err(format!(
                "{at}: hidden is {}, expected true or false",
                describe_value(other)
            ))
        }
    };
    if hidden {
        if let Some(k) = ["x", "y", "confidence"]
            .iter()
            .find(|k| obj.contains_key(**k))
        {
            return Err(format!("{at}: a hidden point has no '{k}'"));
        }
        return Ok(Observation::Hidden {
            source: source.unwrap_or(Source::Auto),
        });
    }
    let coordinate = |axis: &str| {
        obj.get(axis)
            .ok_or_else(|| format!("{at}: '{axis}' is missing (or write \"hidden\": true)"))
            .and_then(|c| finite_number(c, axis).map_err(|m| format!("{at}: {m}")))
    };
    let x = coordinate("x")?;
    let y = coordinate("y")?;
    let source = source.ok_or_else(|| {
        format!("{at}: 'source' is missing (auto, manual, inferred or truth; manual for a point you placed)")
    })?;
    let confidence = obj
        .get("confidence")
        .map(|c| finite_number(c, "confidence").map_err(|m| format!("{at}: {m}")))
        .transpose()?;
    Ok(Observation::Seen(Seen {
        position: PixelPoint::new(x, y),
        source,
        confidence,
    }))
}

/// Checks the invariants a parsed or constructed file must hold, returning a message
/// without the file name.
fn validate(
    views: &Views,
    points: &BTreeMap<LandmarkId, PointObservations>,
) -> std::result::Result<(), String> {
    if views.front.is_none() && views.side.is_none() {
        return Err("views: declares neither a front nor a side view".into());
    }
    for view in View::ALL {
        let Some(info) = views.get(view) else {
            continue;
        };
        if info.width == 0 || info.height == 0 {
            return Err(format!(
                "views.{view}: the image is {}x{} pixels; width and height must be positive",
                info.width, info.height
            ));
        }
        match (view, info.facing) {
            (View::Side, None) => {
                return Err(
                    "views.side: 'facing' is missing (where the nose points: 'left' or 'right')"
                        .into(),
                )
            }
            (View::Front, Some(_)) => {
                return Err("views.front: 'facing' is only for the side view".into())
            }
            _ => {}
        }
    }
    for (id, obs) in points {
        if obs.is_empty() {
            return Err(format!(
                "point '{id}' has no observation; give front and/or side, or remove it"
            ));
        }
        for view in View::ALL {
            let Some(o) = obs.get(view) else {
                continue;
            };
            let at = format!("point '{id}' {view}");
            let Some(info) = views.get(view) else {
                return Err(format!("{at}: the file declares no {view} view in 'views'"));
            };
            match o {
                Observation::Hidden { .. } => {}
                Observation::Seen(s) => {
                    let p = s.position;
                    for (axis, value, limit) in [("x", p.x, info.width), ("y", p.y, info.height)] {
                        if let Some(nf) = non_finite(value) {
                            return Err(format!("{at}: {axis} is {}", nf.describe()));
                        }
                        if !(0.0..=f64::from(limit)).contains(&value) {
                            return Err(format!(
                                "{at}: {axis} = {value} is off the image (0 to {limit} for {} {}x{})",
                                info.image, info.width, info.height
                            ));
                        }
                    }
                    if let Some(c) = s.confidence {
                        if s.source != Source::Auto {
                            return Err(format!(
                                "{at}: confidence is only for auto points, this one is {}",
                                s.source
                            ));
                        }
                        if let Some(nf) = non_finite(c) {
                            return Err(format!("{at}: confidence is {}", nf.describe()));
                        }
                        if !(0.0..=1.0).contains(&c) {
                            return Err(format!("{at}: confidence = {c} is outside [0, 1]"));
                        }
                    }
                }
            }
        }
    }
    Ok(())
}

fn non_finite(v: f64) -> Option<NonFinite> {
    if v.is_nan() {
        Some(NonFinite::NaN)
    } else if v == f64::INFINITY {
        Some(NonFinite::PositiveInfinity)
    } else if v == f64::NEG_INFINITY {
        Some(NonFinite::NegativeInfinity)
    } else {
        None
    }
}

/// Builds the file from a parsed JSON value, with messages that omit the file name.
fn from_value(v: &Value) -> std::result::Result<LandmarkFile, String> {
    let top = v
        .as_object()
        .ok_or_else(|| format!("the file holds {}, not an object", describe_value(v)))?;
    let required = |key: &str| top.get(key).ok_or_else(|| format!("'{key}' is missing"));
    let format = string_field(required("format")?, "format")?;
    if format != FORMAT {
        return Err(format!(
            "format is '{}', expected '{FORMAT}' (is this a landmark file?)",
            shown(format)
        ));
    }
    let version = required("version")?;
    match version.as_u64() {
        Some(VERSION) => {}
        Some(n) if n > VERSION => {
            return Err(format!(
                "version {n} is newer than this facefit reads (version {VERSION})"
            ))
        }
        _ => {
            return Err(format!(
                "version is {}, expected {VERSION}",
                describe_value(version)
            ))
        }
    }
    let scheme = string_field(required("scheme")?, "scheme")?;
    if scheme != SCHEME {
        return Err(format!(
            "scheme is '{}', expected '{SCHEME}'",
            shown(scheme)
        ));
    }
    let subject = string_field(required("subject")?, "subject")?.to_owned();
    let mut extra = Map::new();
    for (k, value) in top {
        if TOP_KEYS.contains(&k.as_str()) {
            continue;
        }
        if let Some(known) = typo_of(k, &TOP_KEYS) {
            return Err(format!(
                "unknown field '{}' (did you mean '{known}'?)",
                shown(k)
            ));
        }
        extra.insert(k.clone(), value.clone());
    }

    let views_value = required("views")?;
    let views_obj = views_value
        .as_object()
        .ok_or_else(|| format!("views is {}, not an object", describe_value(views_value)))?;
    let mut views = Views::default();
    for (name, value) in views_obj {
        let view = view_of_name(name).ok_or_else(|| unknown_view("views: ", name))?;
        *views.get_mut(view) = Some(parse_view(view, value)?);
    }

    let points_value = required("points")?;
    let points_obj = points_value
        .as_object()
        .ok_or_else(|| format!("points is {}, not an object", describe_value(points_value)))?;
    let mut points = BTreeMap::new();
    for (name, value) in points_obj {
        let id = LandmarkId::parse(name).ok_or_else(|| {
            let names: Vec<String> = LandmarkId::all().map(|id| id.to_string()).collect();
            let suggestion = closest(name, names.iter().map(String::as_str))
                .map(|c| format!(" (did you mean '{c}'?)"))
                .unwrap_or_default();
            format!("unknown point id '{}'{suggestion}", shown(name))
        })?;
        let per_view = value
            .as_object()
            .ok_or_else(|| format!("point '{name}' is {}, not an object", describe_value(value)))?;
        let mut obs = PointObservations::default();
        for (view_name, o) in per_view {
            let view = view_of_name(view_name)
                .ok_or_else(|| unknown_view(&format!("point '{name}': "), view_name))?;
            obs.set(
                view,
                Some(parse_observation(&format!("point '{name}' {view}"), o)?),
            );
        }
        points.insert(id, obs);
    }
    validate(&views, &points)?;
    Ok(LandmarkFile {
        subject,
        views,
        points,
        extra,
    })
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
        let bytes = crate::io::read(path)?;
        let text = std::str::from_utf8(&bytes)
            .map_err(|e| Error::invalid(path, format!("not UTF-8 text ({e})")))?;
        LandmarkFile::from_json_str(text, path)
    }

    /// Parses and validates landmark-file text; `origin` names it in errors.
    ///
    /// # Errors
    /// As [`LandmarkFile::load`], except [`Error::Io`].
    pub fn from_json_str(text: &str, origin: &Path) -> Result<LandmarkFile> {
        // Editors on Windows may start a UTF-8 file with a byte-order mark; JSON forbids it.
        let text = text.strip_prefix('\u{feff}').unwrap_or(text);
        let prepared = lenient::prepare(text);
        let value: Value = serde_json::from_str(&prepared.text).map_err(|e| {
            let rewritten = lenient::offset_of(&prepared.text, e.line(), e.column());
            let original = prepared.original_offset(rewritten);
            let (line, column) = lenient::line_column(text, original);
            let full = e.to_string();
            let what = full
                .rsplit_once(" at line ")
                .map_or(full.as_str(), |(m, _)| m);
            let path = lenient::path_at(text, original);
            let within = if path.is_empty() {
                String::new()
            } else {
                format!(", in {}", describe_path(&path))
            };
            Error::Json {
                path: origin.to_path_buf(),
                message: format!("{what} at line {line} column {column}{within}"),
            }
        })?;
        if let Some(d) = &prepared.duplicate {
            return Err(Error::invalid(
                origin,
                format!(
                    "{} is given twice (again at line {}); keep one",
                    describe_path(&d.path),
                    d.line
                ),
            ));
        }
        from_value(&value).map_err(|m| Error::invalid(origin, m))
    }

    /// Writes the file atomically as pretty JSON; the output is a function of the content
    /// alone, so load, save, load, save gives identical bytes.
    ///
    /// # Errors
    /// [`Error::Invalid`] naming `path` when the content would not load again (edited into
    /// an invalid state), else as [`crate::io::write_json_atomic`].
    pub fn save(&self, path: &Path) -> Result<()> {
        validate(&self.views, &self.points)
            .map_err(|m| Error::invalid(path, format!("refusing to write: {m}")))?;
        crate::io::write_json_atomic(path, self)
    }

    /// Checks that the photos named in `views`, where they exist relative to `dir`, are the
    /// ones the points were placed on: same pixel size and, when the file records one, the
    /// same sha256. A missing photo is not an error (the file may travel without them).
    ///
    /// # Errors
    /// [`Error::Image`] naming the photo, "this landmark file was made for another photo",
    /// with both sizes or both (short) hashes; [`Error::Io`] when a photo cannot be read.
    pub fn check_images(&self, dir: &Path) -> Result<()> {
        for view in View::ALL {
            let Some(info) = self.views.get(view) else {
                continue;
            };
            let path = dir.join(&info.image);
            if path.is_file() {
                self.check_image(view, &path, &crate::io::read(&path)?)?;
            }
        }
        Ok(())
    }

    /// Checks one view's photo, already read from `path`, against the size and hash the
    /// file recorded for it (nothing to check when the file has no such view).
    ///
    /// # Errors
    /// As [`LandmarkFile::check_images`].
    pub fn check_image(&self, view: View, path: &Path, bytes: &[u8]) -> Result<()> {
        let Some(info) = self.views.get(view) else {
            return Ok(());
        };
        let mismatch = |detail: String| Error::Image {
            path: path.to_path_buf(),
            message: format!(
                "this landmark file was made for another photo ({view} view: {detail})"
            ),
        };
        let (width, height) = image_dimensions(path, bytes)?;
        if (width, height) != (info.width, info.height) {
            return Err(mismatch(format!(
                "{}x{} in the landmark file, {width}x{height} in the photo",
                info.width, info.height
            )));
        }
        if let Some(expected) = &info.sha256 {
            let actual = sha256_hex(bytes);
            if !expected.eq_ignore_ascii_case(&actual) {
                return Err(mismatch(format!(
                    "sha256 {} in the landmark file, {} of the photo",
                    short_hash(expected),
                    short_hash(&actual)
                )));
            }
        }
        Ok(())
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

    /// Merges a new proposal (a detector re-run) into this file. Per point and view: an
    /// observation here that is `manual` or `truth` is kept exactly; an `auto` or `inferred`
    /// one is replaced by the proposal's when it has one; one the proposal lacks is kept;
    /// one only the proposal has is added. Views and the subject are taken from this file,
    /// views only the proposal declares are added, and a missing hash is filled in.
    ///
    /// # Errors
    /// [`Error::Image`] naming the photo when a view is declared in both with different
    /// sizes or hashes: the points here were placed on another photo.
    pub fn merge(&self, proposed: &LandmarkFile) -> Result<LandmarkFile> {
        let mut merged = self.clone();
        for view in View::ALL {
            let (mine, theirs) = (merged.views.get_mut(view), proposed.views.get(view));
            match (mine.as_mut(), theirs) {
                (_, None) => {}
                (None, Some(t)) => *mine = Some(t.clone()),
                (Some(m), Some(t)) => {
                    let mismatch = |detail: String| {
                        Error::Image {
                        path: PathBuf::from(&m.image),
                        message: format!(
                            "the existing landmarks were made for another photo ({view} view: {detail})"
                        ),
                    }
                    };
                    if (m.width, m.height) != (t.width, t.height) {
                        return Err(mismatch(format!(
                            "{}x{} in the existing file, {}x{} in the proposal",
                            m.width, m.height, t.width, t.height
                        )));
                    }
                    match (&m.sha256, &t.sha256) {
                        (Some(a), Some(b)) if !a.eq_ignore_ascii_case(b) => {
                            return Err(mismatch(format!(
                                "sha256 {} in the existing file, {} in the proposal",
                                short_hash(a),
                                short_hash(b)
                            )))
                        }
                        (None, Some(b)) => m.sha256 = Some(b.clone()),
                        _ => {}
                    }
                }
            }
        }
        for (id, theirs) in &proposed.points {
            let mine = merged.points.entry(*id).or_default();
            for view in View::ALL {
                let Some(t) = theirs.get(view) else {
                    continue;
                };
                let replace = mine.get(view).is_none_or(|m| m.source().is_replaceable());
                if replace {
                    mine.set(view, Some(*t));
                }
            }
        }
        for (k, v) in &proposed.extra {
            merged.extra.entry(k.clone()).or_insert_with(|| v.clone());
        }
        Ok(merged)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::Side;
    use crate::landmarks::scheme::{Lateral, Midline};

    /// The example of `spec/interfaces.md`, verbatim.
    const SPEC_EXAMPLE: &str = include_str!("../../tests/data/landmarks/spec-example.json");

    const PRONASALE: LandmarkId = LandmarkId::Midline(Midline::Pronasale);
    const LEFT_EXOCANTHION: LandmarkId = LandmarkId::Lateral(Side::Left, Lateral::Exocanthion);

    fn parse(text: &str) -> Result<LandmarkFile> {
        LandmarkFile::from_json_str(text, Path::new("s001/landmarks.json"))
    }

    /// The refusal message for the spec example with `from` replaced by `to`.
    fn refusal(from: &str, to: &str) -> String {
        assert!(SPEC_EXAMPLE.contains(from), "{from}");
        let text = SPEC_EXAMPLE.replacen(from, to, 1);
        let err = parse(&text).expect_err(&text).to_string();
        assert!(err.starts_with("s001/landmarks.json: "), "{err}");
        assert!(!err.contains('\n'), "one line: {err}");
        err
    }

    fn assert_contains(haystack: &str, needles: &[&str]) {
        for n in needles {
            assert!(haystack.contains(n), "'{n}' not in: {haystack}");
        }
    }

    fn views(width: u32, height: u32) -> Views {
        Views::new(
            Some(ViewInfo::new("front.png", width, height, None, None)),
            Some(ViewInfo::new(
                "side.png",
                width,
                height,
                None,
                Some(Facing::Left),
            )),
        )
    }

    #[test]
    fn the_spec_example_loads_with_every_field_in_place() {
        let f = parse(SPEC_EXAMPLE).unwrap();
        assert_eq!(f.subject, "s001");
        assert!(f.has_view(View::Front) && f.has_view(View::Side));
        assert_eq!(f.facing(), Facing::Left);
        assert_eq!(f.view(View::Front).unwrap().width, 1024);
        assert_eq!(
            f.seen(PRONASALE, View::Front),
            Some(PixelPoint::new(512.4, 700.1))
        );
        match f.observation(PRONASALE, View::Front) {
            Some(Observation::Seen(s)) => {
                assert_eq!(s.source, Source::Auto);
                assert_eq!(s.confidence, Some(0.93));
            }
            other => panic!("{other:?}"),
        }
        assert_eq!(
            f.observation(PRONASALE, View::Side)
                .map(Observation::source),
            Some(Source::Manual)
        );
        assert_eq!(
            f.observation(LEFT_EXOCANTHION, View::Side),
            Some(&Observation::hidden(Source::Auto))
        );
        assert_eq!(f.seen(LEFT_EXOCANTHION, View::Side), None);
        assert_eq!(
            f.observation(LandmarkId::Midline(Midline::Menton), View::Front),
            None
        );
    }

    #[test]
    fn load_save_load_save_is_byte_identical() {
        let dir = tempfile::tempdir().unwrap();
        let (a, b) = (dir.path().join("a.json"), dir.path().join("b.json"));
        std::fs::write(&a, SPEC_EXAMPLE).unwrap();
        let first = LandmarkFile::load(&a).unwrap();
        first.save(&b).unwrap();
        let second = LandmarkFile::load(&b).unwrap();
        assert_eq!(first, second);
        second.save(&a).unwrap();
        assert_eq!(std::fs::read(&a).unwrap(), std::fs::read(&b).unwrap());
    }

    #[test]
    fn saved_points_follow_the_scheme_order_not_the_file_order() {
        let text = SPEC_EXAMPLE.replace("\"pronasale\"", "\"nasion\"");
        let f = parse(&text).unwrap();
        let out = serde_json::to_string_pretty(&f).unwrap();
        let nasion = out.find("\"nasion\"").unwrap();
        let exo = out.find("\"left.exocanthion\"").unwrap();
        assert!(nasion < exo, "midline before left: {out}");
    }

    #[test]
    fn coordinates_keep_full_precision_through_a_round_trip() {
        // Values whose shortest decimal has 17 digits need a correctly rounded parser.
        let mut state: u64 = 0x9e37_79b9_7f4a_7c15;
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("l.json");
        let mut f = parse(SPEC_EXAMPLE).unwrap();
        let mut written = Vec::new();
        for id in LandmarkId::all() {
            // A 64-bit LCG (Knuth's MMIX constants): deterministic coordinates.
            state = state
                .wrapping_mul(6_364_136_223_846_793_005)
                .wrapping_add(1_442_695_040_888_963_407);
            let x = (state >> 11) as f64 / (1u64 << 53) as f64 * 1024.0;
            let y = (state & 0xffff_ffff) as f64 / f64::from(u32::MAX) * 1280.0;
            f.set(id, View::Front, Observation::manual(PixelPoint::new(x, y)));
            written.push((id, x, y));
        }
        f.save(&path).unwrap();
        let back = LandmarkFile::load(&path).unwrap();
        for (id, x, y) in written {
            let p = back.seen(id, View::Front).unwrap();
            assert_eq!(
                (p.x.to_bits(), p.y.to_bits()),
                (x.to_bits(), y.to_bits()),
                "{id}"
            );
        }
    }

    #[test]
    fn save_leaves_only_the_finished_file_in_the_directory() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("landmarks.json");
        parse(SPEC_EXAMPLE).unwrap().save(&path).unwrap();
        let names: Vec<_> = std::fs::read_dir(dir.path())
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        assert_eq!(names, vec![std::ffi::OsString::from("landmarks.json")]);
    }

    #[test]
    fn an_unknown_id_is_refused_with_the_closest_known_id() {
        let err = refusal("\"pronasale\"", "\"pronasal\"");
        assert_contains(
            &err,
            &["unknown point id 'pronasal'", "did you mean 'pronasale'"],
        );
        let err = refusal("\"left.exocanthion\"", "\"left_exocanthion\"");
        assert_contains(&err, &["did you mean 'left.exocanthion'"]);
    }

    #[test]
    fn a_literal_nan_is_named_with_its_point_view_and_axis() {
        let err = refusal("\"x\": 512.4", "\"x\": NaN");
        assert_contains(&err, &["point 'pronasale' front: x is NaN"]);
    }

    #[test]
    fn infinite_and_overflowing_coordinates_are_named() {
        let err = refusal("\"y\": 702.5", "\"y\": -Infinity");
        assert_contains(&err, &["point 'pronasale' side: y is negative infinite"]);
        let err = refusal("\"x\": 590.2", "\"x\": 1e400");
        assert_contains(&err, &["point 'left.exocanthion' front: x is infinite"]);
    }

    #[test]
    fn a_coordinate_that_is_not_a_number_is_named() {
        let err = refusal("\"x\": 512.4", "\"x\": \"512.4\"");
        assert_contains(
            &err,
            &["point 'pronasale' front: x is the string \"512.4\""],
        );
        let err = refusal("\"x\": 512.4", "\"x\": null");
        assert_contains(&err, &["point 'pronasale' front: x is null"]);
    }

    #[test]
    fn a_syntax_error_gives_line_column_and_the_enclosing_point() {
        let err = refusal("\"y\": 702.5,", "\"y\": 702.5");
        assert_contains(
            &err,
            &["not valid JSON", "line 11", "point 'pronasale' side"],
        );
    }

    #[test]
    fn a_syntax_error_after_a_nan_still_gives_the_original_column() {
        let text = "{\"a\": NaN, \"b\" 1}";
        let err = parse(text).unwrap_err().to_string();
        let column = text.find("1}").unwrap() + 1;
        assert_contains(&err, &[&format!("line 1 column {column}")]);
    }

    #[test]
    fn coordinates_off_the_image_are_refused() {
        let err = refusal("\"x\": 512.4", "\"x\": 1024.5");
        assert_contains(
            &err,
            &["point 'pronasale' front: x = 1024.5 is off the image"],
        );
        let err = refusal("\"y\": 560.8", "\"y\": -0.5");
        assert_contains(
            &err,
            &["point 'left.exocanthion' front: y = -0.5 is off the image"],
        );
    }

    #[test]
    fn coordinates_on_the_image_border_are_accepted() {
        let text = SPEC_EXAMPLE
            .replacen("\"x\": 512.4", "\"x\": 1024", 1)
            .replacen("\"y\": 700.1", "\"y\": 0", 1);
        assert_eq!(
            parse(&text).unwrap().seen(PRONASALE, View::Front),
            Some(PixelPoint::new(1024.0, 0.0))
        );
    }

    #[test]
    fn a_confidence_outside_the_unit_interval_is_refused() {
        let err = refusal("0.93", "1.5");
        assert_contains(
            &err,
            &["point 'pronasale' front: confidence = 1.5 is outside [0, 1]"],
        );
    }

    #[test]
    fn a_confidence_on_a_manual_point_is_refused() {
        let err = refusal(
            "\"source\": \"manual\"",
            "\"source\": \"manual\", \"confidence\": 0.5",
        );
        assert_contains(
            &err,
            &["point 'pronasale' side: confidence is only for auto points"],
        );
    }

    #[test]
    fn a_point_in_an_undeclared_view_is_refused() {
        let text = SPEC_EXAMPLE.replacen(
            r#""side":  {"image": "side.jpg",  "width": 1024, "height": 1280, "sha256": "...",
              "facing": "left"}"#,
            r#""sideways": 1"#,
            1,
        );
        let err = parse(&text).unwrap_err().to_string();
        assert_contains(&err, &["unknown view 'sideways'"]);
        let text = SPEC_EXAMPLE.replacen(
            r#",
    "side":  {"image": "side.jpg",  "width": 1024, "height": 1280, "sha256": "...",
              "facing": "left"}"#,
            "",
            1,
        );
        let err = parse(&text).unwrap_err().to_string();
        assert_contains(
            &err,
            &["point 'pronasale' side: the file declares no side view"],
        );
    }

    #[test]
    fn a_wrong_format_version_or_scheme_is_refused() {
        let err = refusal("\"facefit-landmarks\"", "\"facefit-model\"");
        assert_contains(
            &err,
            &["format is 'facefit-model', expected 'facefit-landmarks'"],
        );
        let err = refusal("\"version\": 1", "\"version\": 2");
        assert_contains(&err, &["version 2 is newer"]);
        let err = refusal("\"version\": 1", "\"version\": \"1\"");
        assert_contains(&err, &["version is the string \"1\", expected 1"]);
        let err = refusal("\"facefit-22\"", "\"ibug-68\"");
        assert_contains(&err, &["scheme is 'ibug-68', expected 'facefit-22'"]);
    }

    #[test]
    fn a_side_view_without_facing_is_refused() {
        let err = refusal(",\n              \"facing\": \"left\"", "");
        assert_contains(&err, &["views.side: 'facing' is missing"]);
        let err = refusal("\"facing\": \"left\"", "\"facing\": \"up\"");
        assert_contains(&err, &["views.side.facing is the string \"up\""]);
    }

    #[test]
    fn a_zero_width_or_height_is_refused() {
        let err = refusal("\"width\": 1024", "\"width\": 0");
        assert_contains(&err, &["views.front.width is 0"]);
        let err = refusal("\"height\": 1280", "\"height\": 12.5");
        assert_contains(&err, &["views.front.height = 12.5 is not a whole number"]);
    }

    #[test]
    fn a_whole_valued_float_size_is_read_as_whole_pixels() {
        let text = SPEC_EXAMPLE.replacen("\"width\": 1024", "\"width\": 1024.0", 1);
        assert_eq!(parse(&text).unwrap().view(View::Front).unwrap().width, 1024);
    }

    #[test]
    fn a_hidden_point_keeps_its_source_and_auto_stays_implicit_as_in_the_spec() {
        let mut f = parse(SPEC_EXAMPLE).unwrap();
        f.set(PRONASALE, View::Side, Observation::hidden(Source::Manual));
        let out = serde_json::to_string(&f).unwrap();
        assert!(
            out.contains(r#""side":{"hidden":true,"source":"manual"}"#),
            "{out}"
        );
        assert!(out.contains(r#""side":{"hidden":true}}"#), "{out}");
        let back = parse(&out).unwrap();
        assert_eq!(
            back.observation(PRONASALE, View::Side),
            Some(&Observation::hidden(Source::Manual))
        );
        assert_eq!(back, f);
    }

    #[test]
    fn text_quoted_from_the_file_keeps_the_message_on_one_line() {
        let err = refusal("\"x\": 512.4", "\"x\": \"line one\\nline two\"");
        assert_contains(&err, &["x is the string \"line one\\nline two\""]);
        let long = "a".repeat(500);
        let err = refusal("\"pronasale\"", &format!("\"{long}\""));
        assert!(err.len() < 200, "{err}");
    }

    #[test]
    fn a_point_given_twice_is_refused_rather_than_silently_dropped() {
        let err = refusal(
            "\"left.exocanthion\": {\"front\"",
            "\"pronasale\": {\"front\"",
        );
        assert_contains(&err, &["point 'pronasale' is given twice", "line 12"]);
    }

    #[test]
    fn a_misspelt_field_in_a_point_is_refused_with_a_suggestion() {
        let err = refusal("\"source\": \"manual\"", "\"sorce\": \"manual\"");
        assert_contains(
            &err,
            &["point 'pronasale' side: unknown field 'sorce'", "'source'"],
        );
    }

    #[test]
    fn a_hidden_point_with_coordinates_is_refused() {
        let err = refusal("{\"hidden\": true}", "{\"hidden\": true, \"x\": 3}");
        assert_contains(
            &err,
            &["point 'left.exocanthion' side: a hidden point has no 'x'"],
        );
    }

    #[test]
    fn unknown_top_level_and_view_fields_are_kept_through_a_save() {
        let text = SPEC_EXAMPLE
            .replacen(
                "\"subject\": \"s001\",",
                "\"subject\": \"s001\", \"mesh\": {\"vertices\": [[1, 2, 3]]},",
                1,
            )
            .replacen(
                "\"facing\": \"left\"",
                "\"facing\": \"left\", \"camera\": \"phone\"",
                1,
            );
        let f = parse(&text).unwrap();
        assert_eq!(f.extra()["mesh"]["vertices"][0][2], 3);
        let out = serde_json::to_string(&f).unwrap();
        let again = parse(&out).unwrap();
        assert_eq!(again.view(View::Side).unwrap().extra()["camera"], "phone");
        assert_eq!(again, f);
    }

    #[test]
    fn an_unknown_top_level_field_close_to_a_known_one_is_taken_for_a_typo() {
        let err = refusal(
            "\"subject\": \"s001\",",
            "\"subject\": \"s001\", \"point\": {},",
        );
        assert_contains(&err, &["unknown field 'point' (did you mean 'points'?)"]);
    }

    #[test]
    fn a_file_built_in_memory_is_validated_like_a_loaded_one() {
        let mut positions = BTreeMap::new();
        positions.insert(PRONASALE, [Some(PixelPoint::new(10.0, 20.0)), None]);
        let ok = LandmarkFile::from_positions("syn", views(64, 64), Source::Truth, &positions);
        assert_eq!(
            ok.unwrap().seen(PRONASALE, View::Front),
            Some(PixelPoint::new(10.0, 20.0))
        );
        positions.insert(
            LEFT_EXOCANTHION,
            [None, Some(PixelPoint::new(f64::NAN, 1.0))],
        );
        let err = LandmarkFile::from_positions("syn", views(64, 64), Source::Truth, &positions)
            .unwrap_err()
            .to_string();
        assert_contains(
            &err,
            &[
                "landmarks of 'syn'",
                "point 'left.exocanthion' side: x is NaN",
            ],
        );
    }

    #[test]
    fn save_refuses_a_file_edited_into_an_invalid_state() {
        let mut f = parse(SPEC_EXAMPLE).unwrap();
        f.set(
            PRONASALE,
            View::Front,
            Observation::auto(PixelPoint::new(1.0, 1.0), 2.0),
        );
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("l.json");
        let err = f.save(&path).unwrap_err().to_string();
        assert_contains(&err, &["refusing to write", "confidence = 2 is outside"]);
        assert!(!path.exists());
    }

    #[test]
    fn merge_keeps_manual_points_byte_identical_and_replaces_auto_ones() {
        let existing = parse(SPEC_EXAMPLE).unwrap();
        let mut proposed = existing.clone();
        proposed.points.clear();
        let moved = PixelPoint::new(100.25, 200.75);
        for view in View::ALL {
            proposed.set(PRONASALE, view, Observation::auto(moved, 0.5));
            proposed.set(LEFT_EXOCANTHION, view, Observation::auto(moved, 0.4));
        }
        let menton = LandmarkId::Midline(Midline::Menton);
        proposed.set(menton, View::Front, Observation::auto(moved, 0.3));
        let merged = existing.merge(&proposed).unwrap();

        let as_json = |f: &LandmarkFile, id, view| {
            serde_json::to_string(f.observation(id, view).unwrap()).unwrap()
        };
        assert_eq!(
            as_json(&merged, PRONASALE, View::Side),
            as_json(&existing, PRONASALE, View::Side),
            "the operator's point"
        );
        assert_eq!(
            as_json(&merged, PRONASALE, View::Side),
            r#"{"x":231.0,"y":702.5,"source":"manual"}"#
        );
        assert_eq!(merged.seen(PRONASALE, View::Front), Some(moved));
        assert_eq!(
            merged.seen(LEFT_EXOCANTHION, View::Side),
            Some(moved),
            "auto hidden replaced"
        );
        assert_eq!(
            merged.seen(menton, View::Front),
            Some(moved),
            "new point added"
        );
        assert_eq!(merged.manual_points().len(), 1);
    }

    #[test]
    fn merge_keeps_points_the_proposal_lacks_and_operator_hidden_points() {
        let mut existing = parse(SPEC_EXAMPLE).unwrap();
        existing.set(
            LEFT_EXOCANTHION,
            View::Side,
            Observation::hidden(Source::Manual),
        );
        let mut proposed = existing.clone();
        proposed.points.clear();
        proposed.set(
            LEFT_EXOCANTHION,
            View::Side,
            Observation::auto(PixelPoint::new(5.0, 5.0), 0.9),
        );
        let merged = existing.merge(&proposed).unwrap();
        assert_eq!(
            merged.observation(LEFT_EXOCANTHION, View::Side),
            Some(&Observation::hidden(Source::Manual))
        );
        assert_eq!(
            merged.seen(PRONASALE, View::Front),
            Some(PixelPoint::new(512.4, 700.1))
        );
    }

    #[test]
    fn merge_refuses_a_proposal_made_on_another_photo() {
        let existing = parse(SPEC_EXAMPLE).unwrap();
        let mut proposed = existing.clone();
        if let Some(front) = proposed.views.front.as_mut() {
            front.sha256 = Some("ab".repeat(32));
        }
        let err = existing.merge(&proposed).unwrap_err().to_string();
        assert_contains(
            &err,
            &["front.jpg", "made for another photo", "abababababab"],
        );
    }

    #[test]
    fn observations_in_a_view_come_in_scheme_order() {
        let f = parse(SPEC_EXAMPLE).unwrap();
        let side: Vec<_> = f
            .observations_in(View::Side)
            .map(|(id, o)| (id, o.source()))
            .collect();
        assert_eq!(
            side,
            vec![
                (PRONASALE, Source::Manual),
                (LEFT_EXOCANTHION, Source::Auto)
            ]
        );
    }

    #[test]
    fn manual_points_lists_only_operator_observations_in_scheme_order() {
        let mut f = parse(SPEC_EXAMPLE).unwrap();
        f.set(
            LEFT_EXOCANTHION,
            View::Front,
            Observation::manual(PixelPoint::new(1.0, 2.0)),
        );
        let listed: Vec<_> = f
            .manual_points()
            .into_iter()
            .map(|(id, v, _)| (id, v))
            .collect();
        assert_eq!(
            listed,
            vec![(PRONASALE, View::Side), (LEFT_EXOCANTHION, View::Front)]
        );
    }

    fn write_png(path: &Path, width: u32, height: u32, shade: u8) {
        let img = image::RgbImage::from_pixel(width, height, image::Rgb([shade, 0, 0]));
        img.save(path).unwrap();
    }

    #[test]
    fn view_info_for_an_image_reads_its_size_and_hash() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("front.png");
        write_png(&path, 12, 7, 3);
        let info = ViewInfo::for_image(&path, None).unwrap();
        assert_eq!(
            (info.image.as_str(), info.width, info.height),
            ("front.png", 12, 7)
        );
        assert_eq!(
            info.sha256,
            Some(sha256_hex(&std::fs::read(&path).unwrap()))
        );
    }

    #[test]
    fn sha256_hex_matches_the_published_test_vector() {
        // FIPS 180-2 example "abc".
        assert_eq!(
            sha256_hex(b"abc"),
            "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad"
        );
    }

    #[test]
    fn check_images_accepts_the_photos_the_file_was_made_for() {
        let dir = tempfile::tempdir().unwrap();
        write_png(&dir.path().join("front.png"), 16, 16, 1);
        write_png(&dir.path().join("side.png"), 16, 16, 2);
        let v = Views::new(
            Some(ViewInfo::for_image(&dir.path().join("front.png"), None).unwrap()),
            Some(ViewInfo::for_image(&dir.path().join("side.png"), Some(Facing::Right)).unwrap()),
        );
        let f = LandmarkFile::new("s", v, BTreeMap::new()).unwrap();
        f.check_images(dir.path()).unwrap();
        assert_eq!(f.facing(), Facing::Right);
        // Photos that are not there are not checked.
        f.check_images(&dir.path().join("elsewhere")).unwrap();
    }

    #[test]
    fn check_images_refuses_a_photo_with_another_hash_naming_both_hashes() {
        let dir = tempfile::tempdir().unwrap();
        let front = dir.path().join("front.png");
        write_png(&front, 16, 16, 1);
        let info = ViewInfo::for_image(&front, None).unwrap();
        let recorded = info.sha256.clone().unwrap();
        let f = LandmarkFile::new("s", Views::new(Some(info), None), BTreeMap::new()).unwrap();
        write_png(&front, 16, 16, 200);
        let actual = sha256_hex(&std::fs::read(&front).unwrap());
        let err = f.check_images(dir.path()).unwrap_err().to_string();
        assert_contains(
            &err,
            &[
                "front.png",
                "this landmark file was made for another photo",
                &recorded[..SHORT_HASH_DIGITS],
                &actual[..SHORT_HASH_DIGITS],
            ],
        );
    }

    #[test]
    fn check_images_refuses_a_photo_of_another_size() {
        let dir = tempfile::tempdir().unwrap();
        write_png(&dir.path().join("front.png"), 20, 10, 1);
        let f = LandmarkFile::new("s", views(16, 16), BTreeMap::new()).unwrap();
        let err = f.check_images(dir.path()).unwrap_err().to_string();
        assert_contains(
            &err,
            &[
                "made for another photo",
                "16x16 in the landmark file, 20x10",
            ],
        );
    }
}
