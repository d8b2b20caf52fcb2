//! The review server's routes. Every request passes [`security::check`] first; then the
//! path is matched against a fixed table, so nothing in a URL ever becomes a file path. A
//! photo is found through its landmark file's `image` name, and only when that name is a
//! plain relative path inside the subject's folder.

use super::http::{Request, Response};
use super::live::{height_map, height_map_from_pairs, render_names};
use super::redetect::{prior_positions, redetect, Redetected, Turn};
use super::security::{self, RequestFacts, TOKEN_HEADER};
use super::speech::Spoken;
use super::store::{self, Change, SaveError, Verdict, FACING_FIELDS};
use super::{lock, Shared};
use crate::error::Error;
use crate::geometry::View;
use crate::landmarks::file::{LandmarkFile, Observation};
use crate::landmarks::scheme::LandmarkId;
use serde_json::{json, Value};
use std::path::{Component, Path};

/// The page, its script and its style, compiled in: nothing is fetched at run time.
const INDEX_HTML: &str = include_str!("../../templates/review/index.html");
const REVIEW_JS: &str = include_str!("../../templates/review/review.js");
const REVIEW_CSS: &str = include_str!("../../templates/review/review.css");
const FAVICON_SVG: &str = include_str!("../../templates/review/favicon.svg");

/// Where the page's HTML takes the session token (in its script and style URLs).
const TOKEN_PLACEHOLDER: &str = "__TOKEN__";

/// Headers on every answer: nothing cached (the token is in the URL, the data changes),
/// no MIME sniffing, no framing by other pages, no Referer carrying the token away.
const COMMON_HEADERS: [(&str, &str); 4] = [
    ("Cache-Control", "no-store"),
    ("X-Content-Type-Options", "nosniff"),
    ("X-Frame-Options", "DENY"),
    ("Referrer-Policy", "no-referrer"),
];

/// The page may load its own script, style, photos and renders, and nothing else.
const CONTENT_SECURITY_POLICY: &str = "default-src 'none'; script-src 'self'; style-src 'self'; \
     img-src 'self'; connect-src 'self'; frame-ancestors 'none'; base-uri 'none'; form-action 'none'";

/// One answer.
struct Reply {
    status: u16,
    content_type: &'static str,
    body: Vec<u8>,
    etag: Option<String>,
    /// Further headers, e.g. `Server-Timing`.
    extra: Vec<(&'static str, String)>,
}

impl Reply {
    fn new(status: u16, content_type: &'static str, body: Vec<u8>) -> Reply {
        Reply {
            status,
            content_type,
            body,
            etag: None,
            extra: Vec::new(),
        }
    }

    fn json(status: u16, value: &Value) -> Reply {
        Reply::new(status, "application/json", value.to_string().into_bytes())
    }

    fn error(status: u16, message: impl Into<String>) -> Reply {
        Reply::json(status, &json!({ "error": message.into() }))
    }

    fn into_response(self) -> Response {
        let mut headers: Vec<(String, String)> = COMMON_HEADERS
            .iter()
            .map(|(k, v)| (k.to_string(), v.to_string()))
            .collect();
        headers.push(("Content-Type".into(), self.content_type.into()));
        if self.content_type.starts_with("text/html") {
            headers.push((
                "Content-Security-Policy".into(),
                CONTENT_SECURITY_POLICY.into(),
            ));
        }
        if let Some(e) = self.etag {
            headers.push(("ETag".into(), format!("\"{e}\"")));
        }
        headers.extend(self.extra.into_iter().map(|(k, v)| (k.to_string(), v)));
        Response {
            status: self.status,
            headers,
            body: self.body,
        }
    }
}

/// The answer in the instant between binding the port and the server being ready.
pub(super) fn not_ready() -> Response {
    let mut r = Reply::error(503, "starting; retry").into_response();
    r.headers.push(("Retry-After".into(), "1".into()));
    r
}

/// Answers one request.
pub(super) fn handle(shared: &Shared, request: &Request) -> Response {
    let (path, query) = request
        .target
        .split_once('?')
        .unwrap_or((request.target.as_str(), ""));
    let facts = RequestFacts {
        host: request.header("Host"),
        origin: request.header("Origin"),
        token_header: request.header(TOKEN_HEADER),
        token_query: query.split('&').find_map(|kv| kv.strip_prefix("token=")),
    };
    let reply = match security::check(&facts, shared.port, &shared.token) {
        Err(refusal) => {
            eprintln!(
                "facefit review: refused {} {path}: {}",
                request.method,
                refusal.message()
            );
            Reply::error(403, refusal.message())
        }
        Ok(()) => route(shared, request, path),
    };
    reply.into_response()
}

fn route(shared: &Shared, request: &Request, path: &str) -> Reply {
    let segments: Vec<&str> = path.split('/').filter(|s| !s.is_empty()).collect();
    if let Some(bad) = segments
        .iter()
        .find(|s| **s == ".." || **s == "." || s.contains('%') || s.contains('\\'))
    {
        return Reply::error(
            400,
            format!("path segment '{bad}' refused: no file paths here"),
        );
    }
    let get = request.method == "GET";
    let post = request.method == "POST";
    match (get, post, segments.as_slice()) {
        (true, _, []) => Reply::new(
            200,
            "text/html; charset=utf-8",
            INDEX_HTML
                .replace(TOKEN_PLACEHOLDER, shared.token.as_str())
                .into_bytes(),
        ),
        (true, _, ["static", "review.js"]) => Reply::new(
            200,
            "text/javascript; charset=utf-8",
            REVIEW_JS.as_bytes().to_vec(),
        ),
        (true, _, ["static", "review.css"]) => Reply::new(
            200,
            "text/css; charset=utf-8",
            REVIEW_CSS.as_bytes().to_vec(),
        ),
        (true, _, ["static", "favicon.svg"]) => {
            Reply::new(200, "image/svg+xml", FAVICON_SVG.as_bytes().to_vec())
        }
        (true, _, ["api", "queue"]) => queue_reply(shared),
        (_, _, ["api", "s", index, rest @ ..]) => {
            let Some(i) = index
                .parse::<usize>()
                .ok()
                .filter(|i| *i < shared.subjects.len())
            else {
                return Reply::error(404, format!("no subject {index} in this queue"));
            };
            match (get, post, rest) {
                (true, _, ["state"]) => state_reply(shared, i),
                (true, _, ["photo", view]) => photo_reply(shared, i, view),
                (true, _, ["render", name]) => render_reply(shared, i, name),
                (true, _, ["speech.gif"]) => speech_reply(shared, i),
                (_, true, ["point"]) => save_reply(shared, request, i, parse_point),
                (_, true, ["points"]) => save_reply(shared, request, i, parse_batch),
                (_, true, ["redetect"]) => redetect_reply(shared, request, i),
                (_, true, ["verdict"]) => save_reply(shared, request, i, parse_verdict),
                _ => Reply::error(404, format!("{path}: no such page")),
            }
        }
        _ => Reply::error(404, format!("{path}: no such page")),
    }
}

fn queue_reply(shared: &Shared) -> Reply {
    let entries: Vec<Value> = shared
        .subjects
        .iter()
        .enumerate()
        .map(|(i, s)| match store::load(&s.path) {
            Ok(l) => json!({
                "index": i,
                "subject": l.file.subject,
                "least_trust": store::least_trust(&l.file),
                "accepted": store::verdict(&l.file) == Verdict::Accepted,
            }),
            Err(e) => json!({ "index": i, "error": e.to_string() }),
        })
        .collect();
    Reply::json(200, &json!({ "subjects": entries }))
}

fn view_of(name: &str) -> Option<View> {
    View::ALL.into_iter().find(|v| v.name() == name)
}

/// Lists of the page: every observation, the seen ones first and the hidden after them
/// (nothing to drag there), each part least trusted first (then front before side, then
/// the scheme's order).
fn points_json(file: &LandmarkFile) -> Vec<Value> {
    let mut rows: Vec<(f64, usize, LandmarkId, View, &Observation)> = View::ALL
        .into_iter()
        .enumerate()
        .flat_map(|(vi, v)| {
            file.observations_in(v)
                .map(move |(id, o)| (store::trust(o), vi, id, v, o))
        })
        .collect();
    let hidden = |o: &Observation| matches!(o, Observation::Hidden { .. });
    rows.sort_by(|a, b| {
        hidden(a.4)
            .cmp(&hidden(b.4))
            .then(a.0.total_cmp(&b.0))
            .then(a.1.cmp(&b.1))
            .then(a.2.index().cmp(&b.2.index()))
    });
    rows.into_iter()
        .map(|(trust, _, id, view, obs)| {
            let (x, y, confidence) = match obs {
                Observation::Seen(s) => (Some(s.position.x), Some(s.position.y), s.confidence),
                Observation::Hidden { .. } => (None, None, None),
            };
            json!({
                "id": id.to_string(),
                "view": view.name(),
                "x": x,
                "y": y,
                "hidden": x.is_none(),
                "source": obs.source().name(),
                "confidence": confidence,
                "trust": trust,
            })
        })
        .collect()
}

/// The height guide between the photos: from the latest fit's projections, or from the
/// points both photos show when there is no fit.
fn guide_json(file: &LandmarkFile, live: Option<&super::LiveResult>) -> Value {
    let from_fit = live.and_then(|r| {
        let f = r.projections.get(&View::Front)?;
        let s = r.projections.get(&View::Side)?;
        Some((height_map(f, s), "fit"))
    });
    let line = from_fit.or_else(|| {
        let pairs: Vec<(f64, f64)> = LandmarkId::all()
            .filter_map(|id| Some((file.seen(id, View::Front)?.y, file.seen(id, View::Side)?.y)))
            .collect();
        height_map_from_pairs(&pairs).map(|l| (l, "points"))
    });
    match line {
        Some(((a, b), basis)) if a.abs() > f64::EPSILON => json!({
            "front_to_side": [a, b],
            "side_to_front": [1.0 / a, -b / a],
            "basis": basis,
        }),
        _ => Value::Null,
    }
}

fn state_reply(shared: &Shared, index: usize) -> Reply {
    let subject = &shared.subjects[index];
    let loaded = match store::load(&subject.path) {
        Ok(l) => l,
        Err(e) => return Reply::error(422, e.to_string()),
    };
    let (live_json, result) = {
        let live = lock(&subject.live);
        let status = if live.done < live.requested {
            "fitting"
        } else if live.error.is_some() {
            "failed"
        } else if live.result.is_some() {
            "ready"
        } else {
            "idle"
        };
        (
            json!({
                "status": status,
                "generation": live.generation,
                "error": live.error,
                "renders": if live.result.is_some() { render_names(&shared.live) } else { Vec::new() },
                "warnings": live.result.as_ref().map(|r| r.warnings.clone()).unwrap_or_default(),
                "elapsed_ms": live.result.as_ref().map(|r| r.elapsed_ms),
                "speech_cached": shared.clips.is_cached(index),
            }),
            live.result.clone(),
        )
    };
    // A subject opened for the first time has never been fitted.
    if live_json["status"] == "idle" {
        shared.request_refit(index);
    }
    let views: serde_json::Map<String, Value> = View::ALL
        .into_iter()
        .filter_map(|v| {
            let info = loaded.file.view(v)?;
            Some((
                v.name().to_owned(),
                json!({
                    "width": info.width,
                    "height": info.height,
                    "image": info.image,
                    "facing": info.facing.map(|f| match f {
                        crate::geometry::Facing::Left => "left",
                        crate::geometry::Facing::Right => "right",
                    }),
                    "facing_confidence": info.facing_confidence,
                    "facing_source": info.facing_source.map(|s| s.name()),
                    // The detector's own threshold for calling the facing uncertain.
                    "facing_doubtful": info.facing_confidence.is_some_and(|c| {
                        c < crate::detect::side::FacingConfig::default().doubt_share
                    }),
                }),
            ))
        })
        .collect();
    let body = json!({
        "index": index,
        "count": shared.subjects.len(),
        "subject": loaded.file.subject,
        "file": subject.path.display().to_string(),
        "etag": loaded.etag,
        "accepted": store::verdict(&loaded.file) == Verdict::Accepted,
        "views": views,
        "points": points_json(&loaded.file),
        "missing": missing_json(&loaded.file, &shared.generic),
        "guide": guide_json(&loaded.file, result.as_deref()),
        "live": live_json,
    });
    let mut r = Reply::json(200, &body);
    r.etag = Some(loaded.etag);
    r
}

/// Whether a landmark file's `image` name stays inside the subject's folder: relative,
/// and made of plain names only (no `..`, no root, no drive).
fn is_inside_name(name: &str) -> bool {
    let p = Path::new(name);
    !name.is_empty() && p.components().all(|c| matches!(c, Component::Normal(_)))
}

fn photo_reply(shared: &Shared, index: usize, view: &str) -> Reply {
    let subject = &shared.subjects[index];
    let Some(view) = view_of(view) else {
        return Reply::error(404, format!("no view '{view}' (front or side)"));
    };
    let file = match store::load(&subject.path) {
        Ok(l) => l.file,
        Err(e) => return Reply::error(422, e.to_string()),
    };
    let Some(info) = file.view(view) else {
        return Reply::error(404, format!("{}: no {view} view", subject.path.display()));
    };
    if !is_inside_name(&info.image) {
        return Reply::error(
            403,
            format!(
                "{}: {view} image '{}' is outside the subject's folder; not served",
                subject.path.display(),
                info.image
            ),
        );
    }
    let content_type = match Path::new(&info.image)
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase)
        .as_deref()
    {
        Some("png") => "image/png",
        Some("jpg" | "jpeg") => "image/jpeg",
        _ => {
            return Reply::error(
                403,
                format!(
                    "{view} image '{}' is not a PNG or JPEG; not served",
                    info.image
                ),
            )
        }
    };
    let dir = subject.path.parent().unwrap_or(Path::new("."));
    match crate::io::read(&dir.join(&info.image), crate::io::ReadKind::Photo) {
        Ok(bytes) => Reply::new(200, content_type, bytes),
        Err(e) => Reply::error(404, e.to_string()),
    }
}

fn render_reply(shared: &Shared, index: usize, name: &str) -> Reply {
    let Some(stem) = name.strip_suffix(".png") else {
        return Reply::error(404, format!("{name}: renders are .png"));
    };
    let live = lock(&shared.subjects[index].live);
    match live.result.as_ref().and_then(|r| r.renders.get(stem)) {
        Some(bytes) => Reply::new(200, "image/png", bytes.clone()),
        None => Reply::error(404, format!("no render '{stem}' (yet)")),
    }
}

/// The spoken clip of the subject's latest fit ([`super::speech`]): kept, or rendered now
/// while refits go first; 409 with the reason while there is no fitted face to speak.
/// `Server-Timing` says whether it was rendered for this request and how long that took.
fn speech_reply(shared: &Shared, index: usize) -> Reply {
    let (status, error, fitted) = {
        let live = lock(&shared.subjects[index].live);
        let status = if live.done < live.requested {
            "fitting"
        } else if live.result.is_some() || live.error.is_some() {
            "done"
        } else {
            "idle"
        };
        (status, live.error.clone(), live.result.is_some())
    };
    if !fitted {
        let why = match (status, error) {
            ("fitting", _) => "a fit is running; ask again when it is ready".to_owned(),
            (_, Some(e)) => format!("the fit failed: {e}"),
            _ => {
                shared.request_refit(index);
                "fitting it now; ask again when it is ready".to_owned()
            }
        };
        return Reply::error(409, format!("no fitted face to speak yet: {why}"));
    }
    let size = shared.live.render_size;
    match shared.clips.clip(index, size, &|| shared.wait_for_refit()) {
        None => {
            shared.request_refit(index);
            Reply::error(
                409,
                format!(
                    "this subject's fitted face was let go (only the latest {} subjects' are kept); refitting it now, ask again when the fit is ready",
                    super::speech::CLIP_SUBJECTS
                ),
            )
        }
        Some(Err(e)) => Reply::error(500, format!("cannot render the speech clip: {e}")),
        Some(Ok(spoken)) => {
            let clip = spoken.clip();
            let timing = match &spoken {
                Spoken::Cached(_) => "clip;desc=\"cached\"".to_owned(),
                Spoken::Rendered(c) => format!("clip;desc=\"rendered\";dur={:.1}", c.render_ms),
            };
            let mut r = Reply::new(200, "image/gif", clip.gif.clone());
            r.extra.push(("Server-Timing", timing));
            r
        }
    }
}

/// The points a view shows that the file lacks, where the generic face puts them.
fn missing_json(file: &LandmarkFile, generic: &crate::model::FaceModel) -> Vec<Value> {
    prior_positions(file, generic)
        .into_iter()
        .map(|(id, view, p)| json!({ "id": id.to_string(), "view": view.name(), "x": p.x, "y": p.y }))
        .collect()
}

type Parser = fn(&Value) -> Result<Change, String>;

fn parse_point(body: &Value) -> Result<Change, String> {
    let id_text = body["id"].as_str().ok_or("the edit names no point id")?;
    let id = LandmarkId::parse(id_text).ok_or_else(|| format!("unknown point id '{id_text}'"))?;
    let view_text = body["view"].as_str().ok_or("the edit names no view")?;
    let view = view_of(view_text).ok_or_else(|| format!("unknown view '{view_text}'"))?;
    let observation = match &body["observation"] {
        Value::Null => None,
        o @ Value::Object(_) => Some(o.clone()),
        _ => {
            return Err(format!(
                "{id} {view}: observation must be an object or null"
            ))
        }
    };
    Ok(Change::Point {
        id,
        view,
        observation,
    })
}

/// Most point edits in one batch: every landmark in both views.
const MAX_BATCH: usize = 2 * crate::landmarks::scheme::LANDMARK_COUNT;

fn parse_batch(body: &Value) -> Result<Change, String> {
    let list = body["points"]
        .as_array()
        .ok_or("the batch needs \"points\": a list of edits")?;
    if list.len() > MAX_BATCH {
        return Err(format!(
            "a batch holds at most {MAX_BATCH} point edits, this one {}",
            list.len()
        ));
    }
    let mut points = Vec::with_capacity(list.len());
    for edit in list {
        match parse_point(edit)? {
            Change::Point {
                id,
                view,
                observation,
            } => points.push((id, view, observation)),
            _ => return Err("a batch holds point edits only".into()),
        }
    }
    let facing = match &body["facing"] {
        Value::Null => None,
        Value::Object(m) => {
            if let Some(k) = m.keys().find(|k| !FACING_FIELDS.contains(&k.as_str())) {
                return Err(format!(
                    "the batch's facing sets {}, not '{k}'",
                    FACING_FIELDS.join(", ")
                ));
            }
            Some(m.clone())
        }
        _ => return Err("the batch's facing must be an object or null".into()),
    };
    Ok(Change::Batch { points, facing })
}

fn parse_verdict(body: &Value) -> Result<Change, String> {
    match body["accepted"].as_bool() {
        Some(true) => Ok(Change::Verdict(Verdict::Accepted)),
        Some(false) => Ok(Change::Verdict(Verdict::Open)),
        None => Err("the verdict needs \"accepted\": true or false".into()),
    }
}

fn save_reply(shared: &Shared, request: &Request, index: usize, parse: Parser) -> Reply {
    let (expected, body) = match edit_preamble(request) {
        Ok(x) => x,
        Err(r) => return r,
    };
    let change = match parse(&body) {
        Ok(c) => c,
        Err(m) => return Reply::error(400, m),
    };
    let subject = &shared.subjects[index];
    if body["then"].as_str() == Some("redetect") && matches!(change, Change::Point { .. }) {
        return point_then_redetect(shared, index, &expected, &change);
    }
    let saved = {
        let _one_at_a_time = lock(&shared.saving);
        store::apply(&subject.path, &expected, &change)
    };
    match saved {
        Ok(_) => {
            if matches!(change, Change::Point { .. } | Change::Batch { .. }) {
                shared.request_refit(index);
            }
            state_reply(shared, index)
        }
        Err(e) => save_error(e),
    }
}

/// The answer to a save that did not happen.
fn save_error(e: SaveError) -> Reply {
    match e {
        SaveError::Stale { ref current, .. } => {
            let current = current.clone();
            Reply::json(409, &json!({ "error": e.to_string(), "etag": current }))
        }
        SaveError::Refused(Error::Io { path, source }) => {
            Reply::error(500, format!("not saved: {}: {source}", path.display()))
        }
        SaveError::Refused(Error::NoFace(photo)) => Reply::error(
            422,
            format!(
                "re-detection found no face in {}; every point is kept as it was",
                photo.display()
            ),
        ),
        e => Reply::error(400, e.to_string()),
    }
}

/// The checks every edit passes before its body is read: JSON, and the version it was
/// made on.
fn edit_preamble(request: &Request) -> Result<(String, Value), Reply> {
    let is_json = request
        .header("Content-Type")
        .is_some_and(|c| c.to_ascii_lowercase().starts_with("application/json"));
    if !is_json {
        return Err(Reply::error(415, "edits are sent as application/json"));
    }
    let Some(expected) = request
        .header("If-Match")
        .map(|e| e.trim_start_matches("W/").trim_matches('"').to_owned())
    else {
        return Err(Reply::error(
            428,
            "an edit must name the version it was made on (If-Match)",
        ));
    };
    let body = serde_json::from_slice::<Value>(&request.body)
        .map_err(|e| Reply::error(400, format!("the edit is not JSON: {e}")))?;
    Ok((expected, body))
}

/// A dropped point saved and the subject re-detected around it in one request
/// (`{"then": "redetect"}` on a point edit), under one hold of the save lock: the page
/// shows the moved points one round trip after the drop, and one refit follows both
/// instead of a refit of the drop competing with the re-detection for the cores. Each save
/// keeps its own backup; a re-detection that fails leaves the dropped point saved.
fn point_then_redetect(shared: &Shared, index: usize, expected: &str, change: &Change) -> Reply {
    let subject = &shared.subjects[index];
    let done = {
        let _one_at_a_time = lock(&shared.saving);
        match store::apply(&subject.path, expected, change) {
            Ok(saved) => Ok(redetect(
                &subject.path,
                &saved.etag,
                Turn::Keep,
                &shared.generic,
                &shared.detect,
                &shared.photos,
            )),
            Err(e) => Err(e),
        }
    };
    match done {
        Err(e) => save_error(e),
        Ok(detected) => {
            // The dropped point changed the file whatever the re-detection did.
            shared.request_refit(index);
            match detected {
                Ok(r) => redetect_answer(shared, index, &r),
                Err(e) => {
                    let mut reply = state_reply(shared, index);
                    // The refusal's own words, as the re-detect request would give them.
                    let refused = serde_json::from_slice::<Value>(&save_error(e).body)
                        .map(|v| v["error"].clone())
                        .unwrap_or(Value::Null);
                    with_field(&mut reply, "redetect_error", refused);
                    reply
                }
            }
        }
    }
}

/// Re-detects the subject (`{"turn": "flip"}` turns the side view round first), saves, asks
/// for a refit, and answers with the state and every observation that changed.
fn redetect_reply(shared: &Shared, request: &Request, index: usize) -> Reply {
    let (expected, body) = match edit_preamble(request) {
        Ok(x) => x,
        Err(r) => return r,
    };
    let turn = match body["turn"].as_str() {
        None | Some("keep") => Turn::Keep,
        Some("flip") => Turn::Flip,
        Some(other) => {
            return Reply::error(400, format!("turn is 'keep' or 'flip', not '{other}'"))
        }
    };
    let subject = &shared.subjects[index];
    let done = {
        let _one_at_a_time = lock(&shared.saving);
        redetect(
            &subject.path,
            &expected,
            turn,
            &shared.generic,
            &shared.detect,
            &shared.photos,
        )
    };
    let r = match done {
        Ok(r) => r,
        Err(e) => return save_error(e),
    };
    if !r.moved.is_empty() || turn == Turn::Flip {
        shared.request_refit(index);
    }
    redetect_answer(shared, index, &r)
}

/// The state with the re-detection's moved observations, facings, warnings and time.
fn redetect_answer(shared: &Shared, index: usize, r: &Redetected) -> Reply {
    let mut reply = state_reply(shared, index);
    let moved: Vec<Value> = r
        .moved
        .iter()
        .map(|m| {
            json!({
                "id": m.id.to_string(),
                "view": m.view.name(),
                "before": m.before.as_ref().map(store::observation_json),
                "after": m.after.as_ref().map(store::observation_json),
            })
        })
        .collect();
    let detected = json!({
        "moved": moved,
        "facing_before": r.facing_before,
        "facing_after": store::facing_fields(&r.loaded.file),
        "warnings": r.warnings,
        "elapsed_ms": r.elapsed_ms,
    });
    with_field(&mut reply, "redetect", detected);
    reply
}

/// Adds `name: value` to a JSON reply's object.
fn with_field(reply: &mut Reply, name: &str, value: Value) {
    if let Ok(mut state) = serde_json::from_slice::<Value>(&reply.body) {
        state[name] = value;
        reply.body = state.to_string().into_bytes();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn image_names_that_leave_the_subject_folder_are_not_inside() {
        assert!(is_inside_name("front.png"));
        assert!(is_inside_name("photos/front.png"));
        for bad in [
            "../front.png",
            "/etc/passwd",
            "a/../../b.png",
            "",
            "./x.png",
        ] {
            assert!(!is_inside_name(bad), "{bad}");
        }
    }

    #[test]
    fn an_edit_body_is_parsed_into_a_change_or_refused_by_name() {
        let c = parse_point(
            &json!({"id": "pronasale", "view": "side", "observation": {"hidden": true}}),
        )
        .unwrap();
        assert!(matches!(
            c,
            Change::Point {
                view: View::Side,
                ..
            }
        ));
        let e = parse_point(&json!({"id": "pronasal", "view": "side", "observation": null}))
            .unwrap_err();
        assert!(e.contains("pronasal"), "{e}");
        assert!(parse_verdict(&json!({})).is_err());
    }
}
