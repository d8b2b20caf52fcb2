//! Rhubarb Lip Sync's JSON output (`rhubarb -f json`): `mouthCues`, a list of
//! `{"start": s, "end": s, "value": shape}`. Other fields (`metadata` with the sound file
//! and duration) are ignored. Each cue is kept as raw text while the file is parsed, so a
//! bad cue is named by its line.

use super::{Labels, RawCue, RawTrack};
use crate::error::{Error, Result};
use serde::Deserialize;
use serde_json::value::RawValue;
use std::path::Path;

/// The file: only `mouthCues` is read.
#[derive(Deserialize)]
struct RhubarbFile<'a> {
    #[serde(rename = "mouthCues", borrow)]
    mouth_cues: Vec<&'a RawValue>,
}

/// One cue.
#[derive(Deserialize)]
struct MouthCue {
    start: f64,
    end: f64,
    value: String,
}

/// The cues of a Rhubarb JSON file.
///
/// # Errors
/// [`Error::Json`] naming `path` when it is not JSON with `mouthCues`;
/// [`Error::Invalid`] naming it and the line of a cue without a numeric `start` and `end`
/// and a string `value`.
pub fn parse(path: &Path, text: &str) -> Result<RawTrack> {
    let file: RhubarbFile = serde_json::from_str(text).map_err(|e| Error::Json {
        path: path.into(),
        message: e.to_string(),
    })?;
    let mut cues = Vec::with_capacity(file.mouth_cues.len());
    for raw in file.mouth_cues {
        let line = line_of(text, raw.get());
        let cue: MouthCue = serde_json::from_str(raw.get()).map_err(|e| {
            let message = e.to_string();
            let what = message.split(" at line ").next().unwrap_or(&message);
            Error::invalid(
                path,
                format!("line {}: mouth cue: {what}", line + e.line() - 1),
            )
        })?;
        cues.push(RawCue {
            line,
            start: cue.start,
            end: Some(cue.end),
            label: cue.value,
        });
    }
    Ok(RawTrack {
        labels: Labels::Shapes,
        cues,
    })
}

/// The 1-based line of `part`, a slice of `text`, in `text`.
fn line_of(text: &str, part: &str) -> usize {
    let offset = (part.as_ptr() as usize).saturating_sub(text.as_ptr() as usize);
    let before = text.get(..offset.min(text.len())).unwrap_or("");
    before.bytes().filter(|&b| b == b'\n').count() + 1
}

#[cfg(test)]
mod tests {
    use super::*;

    const RHUBARB: &str = r#"{
  "metadata": {
    "soundFile": "hello.wav",
    "duration": 0.62
  },
  "mouthCues": [
    { "start": 0.00, "end": 0.05, "value": "X" },
    { "start": 0.05, "end": 0.27, "value": "D" },
    { "start": 0.27, "end": 0.62, "value": "X" }
  ]
}"#;

    #[test]
    fn the_mouth_cues_are_read_with_their_lines_and_the_metadata_ignored() {
        let t = parse(Path::new("r.json"), RHUBARB).unwrap();
        let got: Vec<(usize, f64, Option<f64>, &str)> = t
            .cues
            .iter()
            .map(|c| (c.line, c.start, c.end, c.label.as_str()))
            .collect();
        assert_eq!(
            got,
            [
                (7, 0.0, Some(0.05), "X"),
                (8, 0.05, Some(0.27), "D"),
                (9, 0.27, Some(0.62), "X")
            ]
        );
    }

    #[test]
    fn a_cue_with_a_string_time_is_refused_naming_its_line() {
        let text = RHUBARB.replace("\"end\": 0.27", "\"end\": \"late\"");
        let err = parse(Path::new("r.json"), &text).unwrap_err().to_string();
        assert!(
            err.starts_with("r.json: line 8: mouth cue: invalid type"),
            "{err}"
        );
    }

    #[test]
    fn a_file_without_mouth_cues_is_refused_naming_it() {
        let err = parse(Path::new("r.json"), r#"{"metadata": {}}"#)
            .unwrap_err()
            .to_string();
        assert!(err.contains("r.json") && err.contains("mouthCues"), "{err}");
    }
}
