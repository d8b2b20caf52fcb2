//! Visemes: the mouth shapes of speech (`data/visemes.json`). Each of Rhubarb Lip Sync's
//! nine shapes (A closed for M B P, B slightly open, C open, D wide open, E rounded,
//! F puckered, G F/V, H L, X rest) is a [`Pose`]: muscle contractions, jaw opening and lip
//! parting. A table maps the 39 ARPAbet phonemes of CMUdict, and the aligners' silence
//! labels, to the shapes, so a phoneme track and a Rhubarb track drive the same poses.
//!
//! Shapes rather than one pose per phoneme because lip-sync tools already speak in them,
//! and because many phonemes look alike (the tongue and the velum do not show): the nine
//! are the distinctions an animator draws.

use crate::anim::expression::CONTRACTION_RANGE;
use crate::anim::pose::{Pose, JAW_MAX_DEGREES};
use crate::error::{Error, Result};
use crate::numeric::Shown;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::Path;

/// The tag in `visemes.json`'s `format` field.
pub const VISEMES_FORMAT: &str = "facefit-visemes";
/// The version of the format written by this facefit.
pub const VISEMES_VERSION: u32 = 1;
/// The bundled viseme set, `data/visemes.json`, compiled in.
pub const BUNDLED_VISEMES: &str = include_str!("../../../data/visemes.json");

/// The shape of a closed mouth at rest (Rhubarb's X): silence, gaps between phonemes.
pub const REST_SHAPE: &str = "X";
/// The shape of the bilabials M, B and P (Rhubarb's A): the lips meet, whatever the
/// neighbours do ([`super::timeline`] holds it closed at its time).
pub const CLOSURE_SHAPE: &str = "A";
/// Rhubarb's shapes, every one of which a viseme set must define.
pub const RHUBARB_SHAPES: [&str; 9] = ["A", "B", "C", "D", "E", "F", "G", "H", "X"];

/// The 39 phonemes of CMUdict's ARPAbet (stress digits removed), every one of which the
/// phoneme table must map.
pub const CMUDICT_PHONEMES: [&str; 39] = [
    "AA", "AE", "AH", "AO", "AW", "AY", "B", "CH", "D", "DH", "EH", "ER", "EY", "F", "G", "HH",
    "IH", "IY", "JH", "K", "L", "M", "N", "NG", "OW", "OY", "P", "R", "S", "SH", "T", "TH", "UH",
    "UW", "V", "W", "Y", "Z", "ZH",
];

/// The viseme library: shape name to pose, and phoneme to shape name.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct VisemeSet {
    /// Always [`VISEMES_FORMAT`].
    pub format: String,
    /// Always [`VISEMES_VERSION`].
    pub version: u32,
    /// Prose for readers of the file.
    #[serde(default, skip_serializing_if = "String::is_empty")]
    pub note: String,
    /// Poses by shape name.
    pub shapes: BTreeMap<String, Pose>,
    /// Shape name by ARPAbet phoneme (upper case, no stress digit) or silence label.
    pub phonemes: BTreeMap<String, String>,
}

impl VisemeSet {
    /// The bundled set, checked against the generic model's muscles.
    ///
    /// # Errors
    /// Only if the bundled file is broken, which a test rules out.
    pub fn bundled() -> Result<VisemeSet> {
        VisemeSet::from_json_str(BUNDLED_VISEMES, Path::new("data/visemes.json"), None)
    }

    /// Reads and validates a viseme set.
    ///
    /// # Errors
    /// [`Error::Io`], [`Error::Json`] or [`Error::Invalid`] naming `path`.
    pub fn load(path: &Path, muscle_names: Option<&[String]>) -> Result<VisemeSet> {
        let set: VisemeSet = crate::io::read_json(path)?;
        set.validate(path, muscle_names)?;
        Ok(set)
    }

    /// Parses and validates a viseme set from text, `path` named in errors.
    ///
    /// # Errors
    /// [`Error::Json`] or [`Error::Invalid`] naming `path`.
    pub fn from_json_str(
        text: &str,
        path: &Path,
        muscle_names: Option<&[String]>,
    ) -> Result<VisemeSet> {
        let set: VisemeSet = serde_json::from_str(text).map_err(|e| Error::Json {
            path: path.into(),
            message: e.to_string(),
        })?;
        set.validate(path, muscle_names)?;
        Ok(set)
    }

    /// Checks format and version, that every Rhubarb shape is defined with controls in
    /// range (and, when given, muscles the model has), and that every CMUdict phoneme maps
    /// to a defined shape.
    ///
    /// # Errors
    /// [`Error::Invalid`] naming the shape, phoneme or muscle at fault.
    pub fn validate(&self, path: &Path, muscle_names: Option<&[String]>) -> Result<()> {
        let bad = |m: String| Err(Error::invalid(path, m));
        if self.format != VISEMES_FORMAT || self.version != VISEMES_VERSION {
            return bad(format!(
                "format '{}' version {} is not '{VISEMES_FORMAT}' version {VISEMES_VERSION}",
                self.format, self.version
            ));
        }
        for name in RHUBARB_SHAPES {
            if !self.shapes.contains_key(name) {
                return bad(format!("shape '{name}' is missing"));
            }
        }
        for (name, pose) in &self.shapes {
            check_pose(path, name, pose, muscle_names)?;
        }
        for p in CMUDICT_PHONEMES {
            if !self.phonemes.contains_key(p) {
                return bad(format!("phoneme '{p}' has no shape"));
            }
        }
        for (p, shape) in &self.phonemes {
            if !self.shapes.contains_key(shape) {
                return bad(format!("phoneme '{p}': unknown shape '{shape}'"));
            }
        }
        Ok(())
    }

    /// The pose of a shape, if the set has it.
    pub fn shape(&self, name: &str) -> Option<&Pose> {
        self.shapes.get(name)
    }

    /// The shape of a phoneme label as aligners write it: any case, with or without a
    /// stress digit (`AH0`, `ah1`), silence as `sil`, `sp`, `spn` or an empty label.
    pub fn shape_of_phoneme(&self, label: &str) -> Option<&str> {
        let bare = label.trim().trim_end_matches(|c: char| c.is_ascii_digit());
        if bare.is_empty() {
            return Some(REST_SHAPE);
        }
        self.phonemes
            .get(&bare.to_ascii_uppercase())
            .map(String::as_str)
    }

    /// The muscles any shape contracts: the mouth muscles, whose speech values win over an
    /// expression layered under the speech ([`super::timeline`]).
    pub fn mouth_muscles(&self) -> BTreeMap<String, f64> {
        let mut out = BTreeMap::new();
        for pose in self.shapes.values() {
            for (m, k) in &pose.contractions {
                let e = out.entry(m.clone()).or_insert(0.0_f64);
                *e = e.max(k.abs());
            }
        }
        out
    }
}

/// Checks one shape's controls: finite, in range, known muscles.
fn check_pose(path: &Path, name: &str, pose: &Pose, muscle_names: Option<&[String]>) -> Result<()> {
    let bad = |m: String| Err(Error::invalid(path, format!("shape '{name}': {m}")));
    let ranges = [
        ("jaw", pose.jaw, 0.0, JAW_MAX_DEGREES),
        ("lips", pose.lips, 0.0, 1.0),
        ("blink", pose.blink, 0.0, 1.0),
    ];
    for (what, v, lo, hi) in ranges {
        if !(v.is_finite() && (lo..=hi).contains(&v)) {
            return bad(format!("{what} {} is not in {lo}..={hi}", Shown(v)));
        }
    }
    for (muscle, k) in &pose.contractions {
        if !(k.is_finite() && CONTRACTION_RANGE.contains(k)) {
            return bad(format!(
                "contraction of '{muscle}' = {} is not in {}..={}",
                Shown(*k),
                CONTRACTION_RANGE.start(),
                CONTRACTION_RANGE.end()
            ));
        }
        if let Some(names) = muscle_names {
            if !names.iter().any(|n| n == muscle) {
                return bad(format!("unknown muscle '{muscle}'"));
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn muscle_names() -> Vec<String> {
        let generic = crate::model::generic::bundled_generic().unwrap();
        generic.muscles.iter().map(|m| m.name.clone()).collect()
    }

    fn edited(edit: impl FnOnce(&mut serde_json::Value)) -> Result<VisemeSet> {
        let mut v: serde_json::Value = serde_json::from_str(BUNDLED_VISEMES).unwrap();
        edit(&mut v);
        let text = serde_json::to_string(&v).unwrap();
        VisemeSet::from_json_str(&text, Path::new("v.json"), Some(&muscle_names()))
    }

    #[test]
    fn the_bundled_set_loads_with_the_generic_models_muscles_and_covers_every_phoneme() {
        let set =
            VisemeSet::from_json_str(BUNDLED_VISEMES, Path::new("v.json"), Some(&muscle_names()))
                .unwrap();
        for p in CMUDICT_PHONEMES {
            let shape = set.shape_of_phoneme(p).unwrap();
            assert!(set.shape(shape).is_some(), "{p} -> {shape}");
        }
        assert_eq!(set.phonemes.len(), 39 + 3, "the 39 and sil, sp, spn");
    }

    #[test]
    fn the_bilabials_close_and_the_open_vowel_opens_widest() {
        let set = VisemeSet::bundled().unwrap();
        for p in ["M", "B", "P"] {
            assert_eq!(set.shape_of_phoneme(p), Some(CLOSURE_SHAPE));
        }
        let a = set.shape(CLOSURE_SHAPE).unwrap();
        assert_eq!((a.jaw, a.lips), (0.0, 0.0));
        let widest = set
            .shapes
            .iter()
            .max_by(|x, y| x.1.jaw.total_cmp(&y.1.jaw))
            .unwrap();
        assert_eq!(widest.0, "D");
        assert_eq!(set.shape_of_phoneme("AA1"), Some("D"));
    }

    #[test]
    fn phoneme_labels_are_read_in_any_case_with_or_without_stress() {
        let set = VisemeSet::bundled().unwrap();
        for label in ["AH0", "ah1", "Ah2", "AH"] {
            assert_eq!(set.shape_of_phoneme(label), Some("C"), "{label}");
        }
        for silence in ["sil", "SP", "spn", "", "  "] {
            assert_eq!(
                set.shape_of_phoneme(silence),
                Some(REST_SHAPE),
                "{silence:?}"
            );
        }
        assert_eq!(set.shape_of_phoneme("QX"), None);
    }

    #[test]
    fn an_unknown_muscle_is_refused_naming_the_shape_and_muscle() {
        let err = edited(|v| v["shapes"]["E"]["contractions"]["left.biceps"] = 0.5.into())
            .unwrap_err()
            .to_string();
        assert_eq!(err, "v.json: shape 'E': unknown muscle 'left.biceps'");
    }

    #[test]
    fn a_jaw_or_lip_parting_out_of_range_is_refused() {
        let err = edited(|v| v["shapes"]["D"]["jaw"] = 45.into())
            .unwrap_err()
            .to_string();
        assert_eq!(err, "v.json: shape 'D': jaw 45 is not in 0..=30");
        let err = edited(|v| v["shapes"]["C"]["lips"] = (-0.5).into())
            .unwrap_err()
            .to_string();
        assert_eq!(err, "v.json: shape 'C': lips -0.5 is not in 0..=1");
    }

    #[test]
    fn a_missing_shape_or_phoneme_or_an_unknown_target_shape_is_refused() {
        let err = edited(|v| {
            v["shapes"].as_object_mut().unwrap().remove("G");
        })
        .unwrap_err()
        .to_string();
        assert!(err.contains("shape 'G' is missing"), "{err}");
        let err = edited(|v| {
            v["phonemes"].as_object_mut().unwrap().remove("ZH");
        })
        .unwrap_err()
        .to_string();
        assert!(err.contains("phoneme 'ZH' has no shape"), "{err}");
        let err = edited(|v| v["phonemes"]["AA"] = "Q".into())
            .unwrap_err()
            .to_string();
        assert!(err.contains("phoneme 'AA': unknown shape 'Q'"), "{err}");
    }

    #[test]
    fn the_mouth_muscles_are_those_the_shapes_contract_with_their_strongest_value() {
        let m = VisemeSet::bundled().unwrap().mouth_muscles();
        assert_eq!(m["left.zygomatic_major"], 0.8);
        assert!(!m.contains_key("left.frontalis_inner"));
    }
}
