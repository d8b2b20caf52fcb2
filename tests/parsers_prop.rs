//! Property tests of the parsers of user files (landmarks.json, sequences, model.json and
//! the four speech track formats): a valid file with one value anywhere replaced by an arbitrary one (any
//! number, huge or tiny, a string, null, an empty container) or cut short at any byte is
//! either refused with one line naming the file or accepted within the promises the
//! format makes. A fixed number of cases from a fixed seed, so a run is repeatable.

use facefit::anim::expression::{ExpressionSet, Sequence, CONTRACTION_RANGE, WEIGHT_RANGE};
use facefit::anim::speech::timeline::{CoarticulationConfig, SpeechTimeline};
use facefit::anim::speech::visemes::VisemeSet;
use facefit::anim::speech::{phones, rhubarb_json, rhubarb_tsv, textgrid, RawTrack, SpeechTrack};
use facefit::landmarks::file::LandmarkFile;
use facefit::model::FaceModel;
use proptest::prelude::*;
use proptest::test_runner::{Config, RngSeed};
use serde_json::Value;
use std::path::Path;

fn config(cases: u32) -> Config {
    Config {
        cases,
        rng_seed: RngSeed::Fixed(27),
        failure_persistence: None,
        ..Config::default()
    }
}

fn data(path: &str) -> String {
    std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join(path)).unwrap()
}

/// JSON pointers to every value in `v`, containers included.
fn pointers(v: &Value, at: String, out: &mut Vec<String>) {
    match v {
        Value::Object(m) => {
            for (k, x) in m {
                pointers(
                    x,
                    format!("{at}/{}", k.replace('~', "~0").replace('/', "~1")),
                    out,
                );
            }
        }
        Value::Array(a) => {
            for (i, x) in a.iter().enumerate() {
                pointers(x, format!("{at}/{i}"), out);
            }
        }
        _ => {}
    }
    out.push(at);
}

/// Any value a hostile file might hold in place of a good one.
fn hostile_value() -> impl Strategy<Value = Value> {
    prop_oneof![
        any::<f64>().prop_filter_map("JSON has no NaN or infinity", |f| {
            serde_json::Number::from_f64(f).map(Value::Number)
        }),
        prop_oneof![
            Just(1e308),
            Just(-1e308),
            Just(1e-308),
            Just(0.0),
            Just(-1.0),
            Just(1e300)
        ]
        .prop_map(|f: f64| serde_json::json!(f)),
        any::<i64>().prop_map(|i| serde_json::json!(i)),
        any::<u64>().prop_map(|i| serde_json::json!(i)),
        ".{0,12}".prop_map(Value::String),
        Just(Value::Null),
        any::<bool>().prop_map(Value::Bool),
        Just(serde_json::json!({})),
        Just(serde_json::json!([])),
    ]
}

/// `text` with the value at one pointer replaced, or cut at one byte.
fn mutated(
    text: &str,
    which: prop::sample::Index,
    value: Value,
    cut: Option<prop::sample::Index>,
) -> String {
    if let Some(c) = cut {
        let mut end = c.index(text.len());
        while !text.is_char_boundary(end) {
            end -= 1;
        }
        return text[..end].to_owned();
    }
    let mut v: Value = serde_json::from_str(text).unwrap();
    let mut ps = Vec::new();
    pointers(&v, String::new(), &mut ps);
    let p = &ps[which.index(ps.len())];
    if p.is_empty() {
        v = value;
    } else if let Some(slot) = v.pointer_mut(p) {
        *slot = value;
    }
    serde_json::to_string(&v).unwrap()
}

fn assert_one_line_naming(err: &str, name: &str) {
    assert!(!err.contains('\n'), "one line: {err}");
    assert!(err.contains(name), "names {name}: {err}");
}

fn cut() -> impl Strategy<Value = Option<prop::sample::Index>> {
    prop::option::weighted(0.2, any::<prop::sample::Index>())
}

proptest! {
    #![proptest_config(config(300))]
    #[test]
    fn a_landmark_file_with_any_value_changed_is_refused_in_a_line_or_keeps_its_promises(
        which in any::<prop::sample::Index>(), value in hostile_value(), cut in cut(),
    ) {
        let text = mutated(&data("data/samples/s001/truth.json"), which, value, cut);
        match LandmarkFile::from_json_str(&text, Path::new("case.json")) {
            Err(e) => assert_one_line_naming(&e.to_string(), "case.json"),
            Ok(file) => {
                for view in [facefit::geometry::View::Front, facefit::geometry::View::Side] {
                    let Some(info) = file.view(view) else { continue };
                    for (id, _) in file.observations_in(view) {
                        if let Some(p) = file.seen(id, view) {
                            prop_assert!(p.x.is_finite() && p.y.is_finite());
                            prop_assert!((0.0..=f64::from(info.width)).contains(&p.x));
                            prop_assert!((0.0..=f64::from(info.height)).contains(&p.y));
                        }
                    }
                }
            }
        }
    }
}

proptest! {
    #![proptest_config(config(300))]
    #[test]
    fn a_sequence_with_any_value_changed_is_refused_in_a_line_or_stays_in_range(
        which in any::<prop::sample::Index>(), value in hostile_value(), cut in cut(),
    ) {
        let set = ExpressionSet::bundled().unwrap();
        let generic = facefit::model::generic::bundled_generic().unwrap();
        let names: Vec<String> = generic.muscles.iter().map(|m| m.name.clone()).collect();
        let text = mutated(&data("data/sequences/greeting.json"), which, value, cut);
        let path = Path::new("seq.json");
        let parsed = serde_json::from_str::<Sequence>(&text)
            .map_err(|e| format!("seq.json: {e}"))
            .and_then(|s| s.validate(path, &set, &names).map(|()| s).map_err(|e| e.to_string()));
        match parsed {
            Err(e) => assert_one_line_naming(&e, "seq.json"),
            Ok(seq) => {
                // Library contractions are within CONTRACTION_RANGE, scaled by at most the
                // largest weight, plus a keyframe's own.
                let bound = CONTRACTION_RANGE.end() * (WEIGHT_RANGE.end() + 1.0);
                let frames = seq.frame_count().min(400);
                for i in 0..frames {
                    let t = i as f64 / seq.fps;
                    for (m, k) in seq.contractions_at(t, &set) {
                        prop_assert!(k.is_finite() && k.abs() <= bound, "{m} = {k} at {t}");
                    }
                }
            }
        }
    }
}

proptest! {
    #![proptest_config(config(60))]
    #[test]
    fn a_model_with_any_value_changed_is_refused_in_a_line_or_loads(
        which in any::<prop::sample::Index>(), value in hostile_value(), cut in cut(),
    ) {
        let text = mutated(&data("data/generic_model.json"), which, value, cut);
        let path = Path::new("model.json");
        let loaded = serde_json::from_str::<FaceModel>(&text)
            .map_err(|e| format!("model.json: {e}"))
            .and_then(|m| m.validate(path).map_err(|e| e.to_string()));
        if let Err(e) = loaded {
            assert_one_line_naming(&e, "model.json");
        }
    }
}

/// `text` with one run of non-blank characters replaced by `value`, or cut at one byte.
fn mutated_text(
    text: &str,
    which: prop::sample::Index,
    value: &str,
    cut: Option<prop::sample::Index>,
) -> String {
    if let Some(c) = cut {
        let mut end = c.index(text.len());
        while !text.is_char_boundary(end) {
            end -= 1;
        }
        return text[..end].to_owned();
    }
    let mut runs = Vec::new();
    let mut start = None;
    for (i, ch) in text.char_indices() {
        match (ch.is_whitespace(), start) {
            (false, None) => start = Some(i),
            (true, Some(s)) => {
                runs.push(s..i);
                start = None;
            }
            _ => {}
        }
    }
    if let Some(s) = start {
        runs.push(s..text.len());
    }
    let r = runs[which.index(runs.len())].clone();
    format!("{}{value}{}", &text[..r.start], &text[r.end..])
}

/// What a hostile track might hold in place of a time or a label.
fn hostile_word() -> impl Strategy<Value = String> {
    prop_oneof![
        Just("NaN".to_string()),
        Just("inf".to_string()),
        Just("-1".to_string()),
        Just("1e300".to_string()),
        Just("0".to_string()),
        Just("600.5".to_string()),
        Just("\"".to_string()),
        Just("<exists>".to_string()),
        Just(String::new()),
        any::<f64>().prop_map(|f| f.to_string()),
        ".{0,8}",
    ]
}

/// A checked track's promises: cues from 0, contiguous, each longer than nothing, known
/// shapes, within 600 s; and its coarticulated poses finite and in range.
fn assert_track_keeps_its_promises(track: &SpeechTrack, set: &VisemeSet) {
    let mut at = 0.0;
    for c in &track.cues {
        assert!(
            c.start.is_finite() && c.end.is_finite() && c.end > c.start,
            "{c:?}"
        );
        assert!((c.start - at).abs() < 1e-3, "{c:?} after {at}");
        assert!(set.shape(&c.shape).is_some(), "{c:?}");
        at = c.end;
    }
    assert!(track.duration() <= facefit::anim::expression::MAX_DURATION_S);
    let line = SpeechTimeline::new(track, set, &CoarticulationConfig::default()).unwrap();
    for i in 0..=40 {
        let p = line.pose_at(track.duration() * f64::from(i) / 40.0);
        assert!(
            (0.0..=facefit::anim::pose::JAW_MAX_DEGREES).contains(&p.jaw),
            "{p:?}"
        );
        assert!((0.0..=1.0).contains(&p.lips), "{p:?}");
        assert!(p.contractions.values().all(|k| k.is_finite()), "{p:?}");
    }
}

/// One of the speech readers.
type TrackParser = fn(&Path, &str) -> facefit::Result<RawTrack>;

/// Parses and checks a track's text with `parse`, `name` in errors.
fn speech_outcome(
    parse: TrackParser,
    name: &str,
    text: &str,
    set: &VisemeSet,
) -> Result<SpeechTrack, String> {
    let path = Path::new(name);
    parse(path, text)
        .and_then(|raw| SpeechTrack::resolve(path, &raw, set))
        .map_err(|e| e.to_string())
}

const PHONES: &str = "0.0\t0.2\tsil\n0.2\t0.35\tM\n0.35\t0.6\tAA1\n0.6\t0.7\tP\n0.7\t0.9\t\n";
const RHUBARB_JSON: &str = r#"{"metadata": {"soundFile": "a.wav", "duration": 0.9},
 "mouthCues": [{"start": 0.0, "end": 0.2, "value": "X"}, {"start": 0.2, "end": 0.35, "value": "A"},
   {"start": 0.35, "end": 0.6, "value": "D"}, {"start": 0.6, "end": 0.9, "value": "X"}]}"#;
const TEXTGRID: &str = "File type = \"ooTextFile\"\nObject class = \"TextGrid\"\n\nxmin = 0\nxmax = 0.6\ntiers? <exists>\nsize = 1\nitem []:\n    item [1]:\n        class = \"IntervalTier\"\n        name = \"phones\"\n        xmin = 0\n        xmax = 0.6\n        intervals: size = 3\n        intervals [1]:\n            xmin = 0\n            xmax = 0.2\n            text = \"M\"\n        intervals [2]:\n            xmin = 0.2\n            xmax = 0.4\n            text = \"AA1\"\n        intervals [3]:\n            xmin = 0.4\n            xmax = 0.6\n            text = \"P\"\n";

proptest! {
    #![proptest_config(config(300))]
    #[test]
    fn a_text_speech_track_with_any_word_changed_is_refused_in_a_line_or_keeps_its_promises(
        format in 0..3usize, which in any::<prop::sample::Index>(), value in hostile_word(), cut in cut(),
    ) {
        let set = VisemeSet::bundled().unwrap();
        let hello = data("data/speech/hello.tsv");
        let (parse, name, text): (TrackParser, &str, &str) = match format {
            0 => (rhubarb_tsv::parse, "t.tsv", hello.as_str()),
            1 => (phones::parse, "p.phones", PHONES),
            _ => (textgrid::parse, "g.TextGrid", TEXTGRID),
        };
        match speech_outcome(parse, name, &mutated_text(text, which, &value, cut), &set) {
            Err(e) => assert_one_line_naming(&e, name),
            Ok(track) => assert_track_keeps_its_promises(&track, &set),
        }
    }
}

proptest! {
    #![proptest_config(config(300))]
    #[test]
    fn a_rhubarb_json_track_with_any_value_changed_is_refused_in_a_line_or_keeps_its_promises(
        which in any::<prop::sample::Index>(), value in hostile_value(), cut in cut(),
    ) {
        let set = VisemeSet::bundled().unwrap();
        let text = mutated(RHUBARB_JSON, which, value, cut);
        match speech_outcome(rhubarb_json::parse, "r.json", &text, &set) {
            Err(e) => assert_one_line_naming(&e, "r.json"),
            Ok(track) => assert_track_keeps_its_promises(&track, &set),
        }
    }
}
