//! Expressions and animation sequences.
//!
//! An expression is a set of muscle contractions (`data/expressions.json`); because the
//! customized model keeps the generic model's muscles, the same contractions give the same
//! expression on every face. A sequence is a list of keyframes, each an expression (optionally
//! weighted) or explicit contractions, at a time in seconds; between keyframes the
//! contractions are blended with smoothstep (3t^2 - 2t^3), which is C1 and comes to rest at
//! every keyframe, so motion starts and stops without jerks.

use crate::anim::muscle::Contractions;
use crate::error::{Error, Result};
use crate::numeric::Shown;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::Path;

/// The tag in `expressions.json`'s `format` field.
pub const EXPRESSIONS_FORMAT: &str = "facefit-expressions";
/// The tag in a sequence file's `format` field.
pub const SEQUENCE_FORMAT: &str = "facefit-sequence";
/// The version of both formats written by this facefit.
pub const FORMAT_VERSION: u32 = 1;

/// The expression library: name to contractions. `neutral` is always present (all zero).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ExpressionSet {
    /// Always [`EXPRESSIONS_FORMAT`].
    pub format: String,
    /// Always [`FORMAT_VERSION`].
    pub version: u32,
    /// Which convention maps SimpleFace's Left/Right onto the subject's sides; prose for
    /// readers of the file.
    #[serde(default, skip_serializing_if = "String::is_empty")]
    pub note: String,
    /// Expressions by name.
    pub expressions: BTreeMap<String, Contractions>,
}

/// The bundled expression library, `data/expressions.json`, compiled in.
pub const BUNDLED_EXPRESSIONS: &str = include_str!("../../data/expressions.json");

/// The six expressions of SimpleFace, in the order reports and exports list them.
pub const SIX_EXPRESSIONS: [&str; 6] = [
    "happiness",
    "anger",
    "surprise",
    "sadness",
    "fear",
    "disgust",
];

impl ExpressionSet {
    /// The bundled library.
    ///
    /// # Errors
    /// Only if the bundled file is broken, which a test rules out.
    pub fn bundled() -> Result<ExpressionSet> {
        let path = Path::new("data/expressions.json");
        let set: ExpressionSet =
            serde_json::from_str(BUNDLED_EXPRESSIONS).map_err(|e| Error::Json {
                path: path.into(),
                message: e.to_string(),
            })?;
        set.validate(path, None)?;
        Ok(set)
    }

    /// Reads and validates an expression library.
    ///
    /// # Errors
    /// [`Error::Io`], [`Error::Json`] or [`Error::Invalid`] naming `path`.
    pub fn load(path: &Path, muscle_names: Option<&[String]>) -> Result<ExpressionSet> {
        let set: ExpressionSet = crate::io::read_json(path)?;
        set.validate(path, muscle_names)?;
        Ok(set)
    }

    /// Checks format, version, finite values and (when given) that every muscle exists.
    ///
    /// # Errors
    /// [`Error::Invalid`] naming the expression and muscle at fault.
    pub fn validate(&self, path: &Path, muscle_names: Option<&[String]>) -> Result<()> {
        if self.format != EXPRESSIONS_FORMAT || self.version != FORMAT_VERSION {
            return Err(Error::invalid(
                path,
                format!(
                    "format '{}' version {} is not '{EXPRESSIONS_FORMAT}' version {FORMAT_VERSION}",
                    self.format, self.version
                ),
            ));
        }
        for (name, c) in &self.expressions {
            check_contractions(path, name, c, muscle_names)?;
        }
        Ok(())
    }

    /// The contractions of a named expression.
    ///
    /// # Errors
    /// [`Error::Setting`] listing the known names when `name` is unknown.
    pub fn get(&self, name: &str) -> Result<&Contractions> {
        self.expressions.get(name).ok_or_else(|| {
            let known: Vec<&str> = self.expressions.keys().map(String::as_str).collect();
            Error::Setting(format!(
                "unknown expression '{name}' (known: {})",
                known.join(", ")
            ))
        })
    }
}

fn check_contractions(
    path: &Path,
    what: &str,
    c: &Contractions,
    muscle_names: Option<&[String]>,
) -> Result<()> {
    for (muscle, k) in c {
        if !k.is_finite() {
            return Err(Error::invalid(
                path,
                format!("{what}: contraction of '{muscle}' is not a finite number"),
            ));
        }
        if !CONTRACTION_RANGE.contains(k) {
            return Err(Error::invalid(
                path,
                format!(
                    "{what}: contraction of '{muscle}' = {} is not in {}..={}",
                    Shown(*k),
                    CONTRACTION_RANGE.start(),
                    CONTRACTION_RANGE.end()
                ),
            ));
        }
        if let Some(names) = muscle_names {
            if !names.iter().any(|n| n == muscle) {
                return Err(Error::invalid(
                    path,
                    format!("{what}: unknown muscle '{muscle}'"),
                ));
            }
        }
    }
    Ok(())
}

/// One keyframe of a sequence: either a named expression at a weight, or explicit
/// contractions.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Keyframe {
    /// Seconds from the start.
    pub time: f64,
    /// A name from the expression library.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub expression: Option<String>,
    /// Scales the named expression's contractions (default 1).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub weight: Option<f64>,
    /// Explicit contractions, added to the named expression's if both are given.
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub contractions: Contractions,
}

/// An animation: keyframes in increasing time, sampled at `fps`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Sequence {
    /// Always [`SEQUENCE_FORMAT`].
    pub format: String,
    /// Always [`FORMAT_VERSION`].
    pub version: u32,
    /// Frames per second of the rendered animation.
    pub fps: f64,
    /// At least one keyframe, times strictly increasing.
    pub keyframes: Vec<Keyframe>,
}

/// Contractions accepted, in expressions and sequences: twice the strongest of the bundled
/// library (2.0) either way. Far beyond it the muscles drag vertices past their neighbours
/// and the face renders torn (a probe's 1e300 gave a shredded mesh).
pub const CONTRACTION_RANGE: std::ops::RangeInclusive<f64> = -4.0..=4.0;
/// Keyframe weights accepted: 0 (neutral) to twice the library's expression.
pub const WEIGHT_RANGE: std::ops::RangeInclusive<f64> = 0.0..=2.0;

/// Highest frame rate accepted: beyond it frames are indistinguishable and files explode.
pub const MAX_FPS: f64 = 120.0;
/// Longest sequence accepted, in seconds, so a typo cannot ask for hours of frames.
pub const MAX_DURATION_S: f64 = 600.0;

impl Sequence {
    /// A sequence that eases from neutral into `name`, holds, and eases back.
    pub fn for_expression(name: &str, fps: f64) -> Sequence {
        let key = |time: f64, expression: &str| Keyframe {
            time,
            expression: Some(expression.to_string()),
            weight: None,
            contractions: Contractions::new(),
        };
        Sequence {
            format: SEQUENCE_FORMAT.into(),
            version: FORMAT_VERSION,
            fps,
            keyframes: vec![
                key(0.0, "neutral"),
                key(0.8, name),
                key(1.4, name),
                key(2.2, "neutral"),
            ],
        }
    }

    /// Reads a sequence and checks it against the expression library and muscles.
    ///
    /// # Errors
    /// [`Error::Io`], [`Error::Json`], or [`Error::Invalid`] naming the keyframe at fault.
    pub fn load(path: &Path, set: &ExpressionSet, muscle_names: &[String]) -> Result<Sequence> {
        let seq: Sequence = crate::io::read_json_as(path, crate::io::ReadKind::Sequence)?;
        seq.validate(path, set, muscle_names)?;
        Ok(seq)
    }

    /// Checks format, frame rate, times and names.
    ///
    /// # Errors
    /// [`Error::Invalid`] naming the keyframe at fault.
    pub fn validate(
        &self,
        path: &Path,
        set: &ExpressionSet,
        muscle_names: &[String],
    ) -> Result<()> {
        let bad = |m: String| Err(Error::invalid(path, m));
        if self.format != SEQUENCE_FORMAT || self.version != FORMAT_VERSION {
            return bad(format!(
                "format '{}' version {} is not '{SEQUENCE_FORMAT}' version {FORMAT_VERSION}",
                self.format, self.version
            ));
        }
        if !(self.fps > 0.0 && self.fps <= MAX_FPS) {
            return bad(format!("fps {} is not in (0, {MAX_FPS}]", Shown(self.fps)));
        }
        if self.keyframes.is_empty() {
            return bad("a sequence needs at least one keyframe".into());
        }
        let mut last = f64::NEG_INFINITY;
        for (i, k) in self.keyframes.iter().enumerate() {
            if !k.time.is_finite() || k.time < 0.0 || k.time <= last {
                return bad(format!(
                    "keyframe {i}: time {} must be >= 0 and after the previous keyframe",
                    Shown(k.time)
                ));
            }
            if k.time > MAX_DURATION_S {
                return bad(format!(
                    "keyframe {i}: time {} exceeds {MAX_DURATION_S} s",
                    Shown(k.time)
                ));
            }
            last = k.time;
            if let Some(name) = &k.expression {
                if !set.expressions.contains_key(name) {
                    return bad(format!("keyframe {i}: unknown expression '{name}'"));
                }
            }
            if let Some(w) = k.weight {
                if !w.is_finite() {
                    return bad(format!("keyframe {i}: weight is not a finite number"));
                }
                if !WEIGHT_RANGE.contains(&w) {
                    return bad(format!(
                        "keyframe {i}: weight {} is not in {}..={}",
                        Shown(w),
                        WEIGHT_RANGE.start(),
                        WEIGHT_RANGE.end()
                    ));
                }
            }
            check_contractions(
                path,
                &format!("keyframe {i}"),
                &k.contractions,
                Some(muscle_names),
            )?;
        }
        Ok(())
    }

    /// Length in seconds (the last keyframe's time).
    pub fn duration(&self) -> f64 {
        self.keyframes.last().map_or(0.0, |k| k.time)
    }

    /// Number of frames rendered: one at t = 0 and one every 1/fps up to the end.
    pub fn frame_count(&self) -> usize {
        // Rounding guards against 2.2 * 25 = 54.99999 dropping the last frame.
        (self.duration() * self.fps + 1e-9).floor() as usize + 1
    }

    /// The contractions at time `t`, blended between the surrounding keyframes.
    pub fn contractions_at(&self, t: f64, set: &ExpressionSet) -> Contractions {
        let resolve = |k: &Keyframe| -> Contractions {
            let mut c = Contractions::new();
            if let Some(name) = &k.expression {
                let w = k.weight.unwrap_or(1.0);
                if let Some(e) = set.expressions.get(name) {
                    for (m, v) in e {
                        *c.entry(m.clone()).or_default() += w * v;
                    }
                }
            }
            for (m, v) in &k.contractions {
                *c.entry(m.clone()).or_default() += v;
            }
            c
        };
        let keys = &self.keyframes;
        let Some(first) = keys.first() else {
            return Contractions::new();
        };
        if t <= first.time {
            return resolve(first);
        }
        for pair in keys.windows(2) {
            let (a, b) = (&pair[0], &pair[1]);
            if t <= b.time {
                let s = (t - a.time) / (b.time - a.time);
                let s = s * s * (3.0 - 2.0 * s);
                return blend(&resolve(a), &resolve(b), s);
            }
        }
        keys.last().map(resolve).unwrap_or_default()
    }
}

/// `(1 - s) a + s b`, over the union of the muscles of both.
pub fn blend(a: &Contractions, b: &Contractions, s: f64) -> Contractions {
    let mut out = Contractions::new();
    for m in a.keys().chain(b.keys()) {
        let va = a.get(m).copied().unwrap_or(0.0);
        let vb = b.get(m).copied().unwrap_or(0.0);
        out.insert(m.clone(), (1.0 - s) * va + s * vb);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn set() -> ExpressionSet {
        let mut expressions = BTreeMap::new();
        expressions.insert("neutral".to_string(), Contractions::new());
        expressions.insert(
            "smile".to_string(),
            [("left.zygomatic_major".to_string(), 1.0)]
                .into_iter()
                .collect(),
        );
        ExpressionSet {
            format: EXPRESSIONS_FORMAT.into(),
            version: FORMAT_VERSION,
            note: String::new(),
            expressions,
        }
    }

    #[test]
    fn a_sequence_passes_through_its_keyframes_and_eases_between_them() {
        let s = set();
        let seq = Sequence::for_expression("smile", 25.0);
        let k = |t: f64| {
            seq.contractions_at(t, &s)
                .get("left.zygomatic_major")
                .copied()
                .unwrap_or(0.0)
        };
        assert_eq!(k(0.0), 0.0);
        assert!((k(0.8) - 1.0).abs() < 1e-12);
        assert!((k(0.4) - 0.5).abs() < 1e-12, "smoothstep is 1/2 half way");
        assert!(k(0.1) < 0.1 / 0.8, "eases in slower than linear");
        assert!((k(1.1) - 1.0).abs() < 1e-12);
        assert_eq!(k(5.0), 0.0);
        assert_eq!(seq.frame_count(), 56);
    }

    #[test]
    fn a_weight_or_contraction_far_out_of_range_is_refused_with_a_short_number() {
        let s = set();
        let muscles = ["left.zygomatic_major".to_string()];
        let mut seq = Sequence::for_expression("smile", 25.0);
        seq.keyframes[1].weight = Some(1e300);
        let err = seq
            .validate(Path::new("seq.json"), &s, &muscles)
            .unwrap_err()
            .to_string();
        assert_eq!(err, "seq.json: keyframe 1: weight 1e300 is not in 0..=2");
        let mut seq = Sequence::for_expression("smile", 25.0);
        seq.keyframes[2]
            .contractions
            .insert("left.zygomatic_major".into(), -1e300);
        let err = seq
            .validate(Path::new("seq.json"), &s, &muscles)
            .unwrap_err()
            .to_string();
        assert!(
            err.contains(
                "keyframe 2: contraction of 'left.zygomatic_major' = -1e300 is not in -4..=4"
            ),
            "{err}"
        );
        let mut fine = Sequence::for_expression("smile", 25.0);
        fine.keyframes[1].weight = Some(2.0);
        assert!(fine.validate(Path::new("seq.json"), &s, &muscles).is_ok());
    }

    #[test]
    fn a_sequence_with_times_out_of_order_is_refused_naming_the_keyframe() {
        let s = set();
        let mut seq = Sequence::for_expression("smile", 25.0);
        seq.keyframes[2].time = 0.5;
        let err = seq
            .validate(Path::new("seq.json"), &s, &["left.zygomatic_major".into()])
            .unwrap_err()
            .to_string();
        assert!(err.contains("keyframe 2"), "{err}");
    }

    #[test]
    fn an_unknown_expression_in_a_keyframe_is_refused() {
        let s = set();
        let seq = Sequence::for_expression("grin", 25.0);
        let err = seq
            .validate(Path::new("seq.json"), &s, &[])
            .unwrap_err()
            .to_string();
        assert!(err.contains("unknown expression 'grin'"), "{err}");
    }
}

#[cfg(test)]
mod bundled_tests {
    use super::*;
    use crate::model::generic::bundled_generic;

    #[test]
    fn the_bundled_library_has_neutral_and_the_six_expressions_on_real_muscles() {
        let set = ExpressionSet::bundled().unwrap();
        let model = bundled_generic().unwrap();
        let names: Vec<String> = model.muscles.iter().map(|m| m.name.clone()).collect();
        set.validate(Path::new("data/expressions.json"), Some(&names))
            .unwrap();
        assert!(set.get("neutral").unwrap().is_empty());
        for e in SIX_EXPRESSIONS {
            assert!(!set.get(e).unwrap().is_empty(), "{e}");
        }
    }

    #[test]
    fn the_bundled_greeting_sequence_loads_and_lasts_four_seconds() {
        let set = ExpressionSet::bundled().unwrap();
        let model = bundled_generic().unwrap();
        let names: Vec<String> = model.muscles.iter().map(|m| m.name.clone()).collect();
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("data/sequences/greeting.json");
        let seq = Sequence::load(&path, &set, &names).unwrap();
        assert_eq!(seq.duration(), 4.0);
        assert_eq!(seq.frame_count(), 101);
        let mid = seq.contractions_at(1.9, &set);
        assert_eq!(
            mid,
            *set.get("happiness").unwrap(),
            "held between 1.4 and 2.4 s"
        );
    }
}
