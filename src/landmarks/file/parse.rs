//! Text to [`LandmarkFile`]: the lenient lexical pre-pass, then a field-by-field reading of
//! the JSON value so that every refusal names the point, the view and the problem.

use super::hints::{
    closest, describe_path, describe_value, edit_distance, shown, typo_of, TYPO_DISTANCE,
};
use super::validate::validate;
use super::{
    LandmarkFile, Observation, PointObservations, Seen, Source, ViewInfo, Views, FORMAT, SCHEME,
    TOP_KEYS, VERSION,
};
use crate::error::{Error, Result};
use crate::geometry::{Facing, PixelPoint, View};
use crate::landmarks::lenient::{self, NonFinite};
use crate::landmarks::scheme::LandmarkId;
use serde_json::{Map, Value};
use std::collections::BTreeMap;
use std::path::Path;

/// The keys of a view.
const VIEW_KEYS: [&str; 7] = [
    "image",
    "width",
    "height",
    "sha256",
    "facing",
    "facing_confidence",
    "facing_source",
];
/// The keys of an observation.
const OBSERVATION_KEYS: [&str; 5] = ["x", "y", "source", "confidence", "hidden"];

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
        None => Err(format!(
            "{field} = {} is not a whole number of pixels",
            crate::numeric::Shown(n)
        )),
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
    let (facing, facing_confidence, facing_source) = parse_facing(view, obj, &at)?;
    Ok(ViewInfo {
        image: image.to_owned(),
        width,
        height,
        sha256,
        facing,
        facing_confidence,
        facing_source,
        extra,
    })
}

/// A view's facing, the facing's confidence and who set it; all `None` on the front.
type SideFacing = (Option<Facing>, Option<f64>, Option<Source>);

/// The side view's facing, its confidence and who set it (`at` names the view); none of
/// them on the front.
fn parse_facing(
    view: View,
    obj: &Map<String, Value>,
    at: &str,
) -> std::result::Result<SideFacing, String> {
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
    let facing_confidence = match (facing, obj.get("facing_confidence")) {
        (_, None) => None,
        (None, Some(_)) => {
            return Err(format!(
                "{at}: 'facing_confidence' is only for the side view"
            ))
        }
        (Some(_), Some(c)) => match c.as_f64() {
            Some(c) if (0.0..=1.0).contains(&c) => Some(c),
            _ => {
                return Err(format!(
                    "{at}.facing_confidence is {}, expected a number in [0, 1]",
                    describe_value(c)
                ))
            }
        },
    };
    let facing_source = match (facing, obj.get("facing_source")) {
        (_, None) => None,
        (None, Some(_)) => return Err(format!("{at}: 'facing_source' is only for the side view")),
        (Some(_), Some(s)) => match s.as_str().and_then(Source::parse) {
            Some(src @ (Source::Auto | Source::Manual)) => Some(src),
            _ => {
                return Err(format!(
                    "{at}.facing_source is {}, expected 'auto' or 'manual'",
                    describe_value(s)
                ))
            }
        },
    };
    Ok((facing, facing_confidence, facing_source))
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

/// Builds the file from a parsed JSON value, with messages that omit the file name: header,
/// subject, extra fields, views, points, then the cross-field invariants.
fn from_value(v: &Value) -> std::result::Result<LandmarkFile, String> {
    let top = v
        .as_object()
        .ok_or_else(|| format!("the file holds {}, not an object", describe_value(v)))?;
    check_header(top)?;
    let subject = string_field(required(top, "subject")?, "subject")?.to_owned();
    let extra = extra_fields(top)?;
    let views = parse_views(top)?;
    let points = parse_points(top)?;
    validate(&views, &points)?;
    Ok(LandmarkFile {
        subject,
        views,
        points,
        extra,
    })
}

/// The top-level field `key`, or a message saying it is missing.
fn required<'a>(top: &'a Map<String, Value>, key: &str) -> std::result::Result<&'a Value, String> {
    top.get(key).ok_or_else(|| format!("'{key}' is missing"))
}

/// Checks `format`, `version` and `scheme`, the fields that say this is a file we read.
fn check_header(top: &Map<String, Value>) -> std::result::Result<(), String> {
    let format = string_field(required(top, "format")?, "format")?;
    if format != FORMAT {
        return Err(format!(
            "format is '{}', expected '{FORMAT}' (is this a landmark file?)",
            shown(format)
        ));
    }
    let version = required(top, "version")?;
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
    let scheme = string_field(required(top, "scheme")?, "scheme")?;
    if scheme != SCHEME {
        return Err(format!(
            "scheme is '{}', expected '{SCHEME}'",
            shown(scheme)
        ));
    }
    Ok(())
}

/// The top-level fields beyond version 1's, refusing near misses of its own as typos.
fn extra_fields(top: &Map<String, Value>) -> std::result::Result<Map<String, Value>, String> {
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
    Ok(extra)
}

/// The `views` object.
fn parse_views(top: &Map<String, Value>) -> std::result::Result<Views, String> {
    let views_value = required(top, "views")?;
    let views_obj = views_value
        .as_object()
        .ok_or_else(|| format!("views is {}, not an object", describe_value(views_value)))?;
    let mut views = Views::default();
    for (name, value) in views_obj {
        let view = view_of_name(name).ok_or_else(|| unknown_view("views: ", name))?;
        *views.get_mut(view) = Some(parse_view(view, value)?);
    }
    Ok(views)
}

/// The `points` object, keyed by landmark id.
fn parse_points(
    top: &Map<String, Value>,
) -> std::result::Result<BTreeMap<LandmarkId, PointObservations>, String> {
    let points_value = required(top, "points")?;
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
    Ok(points)
}

impl LandmarkFile {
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
}
