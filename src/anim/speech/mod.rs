//! Speech tracks: timed mouth shapes or phonemes, from the tools animators have, turned
//! into a pose per frame. Four formats are read, one module each: Rhubarb Lip Sync's TSV
//! ([`rhubarb_tsv`]) and JSON ([`rhubarb_json`]), a phoneme timing table ([`phones`]) and a
//! Praat TextGrid with a phones tier ([`textgrid`], what forced aligners such as the
//! Montreal Forced Aligner write). Every reader yields raw cues with their line numbers;
//! [`SpeechTrack::resolve`] checks them all the same way (times finite, non-negative, in
//! order, not overlapping; labels known) and maps each to a viseme ([`visemes`]). The
//! [`timeline`] blends the visemes by coarticulation, [`blink`] adds the eyelids and
//! [`layer`] puts an expression under the speech; [`animation`] samples all three per frame.
//! [`hello`] is the bundled clip the demo and the review page speak.

pub mod animation;
pub mod blink;
pub mod hello;
pub mod layer;
pub mod phones;
pub mod rhubarb_json;
pub mod rhubarb_tsv;
pub mod textgrid;
pub mod timeline;
pub mod visemes;

use crate::anim::expression::MAX_DURATION_S;
use crate::error::{Error, Result};
use crate::numeric::Shown;
use std::path::Path;
use visemes::{VisemeSet, REST_SHAPE};

/// The file formats of a speech track.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SpeechFormat {
    /// Rhubarb's `time<TAB>shape` lines, each cue lasting until the next.
    RhubarbTsv,
    /// Rhubarb's JSON: `mouthCues` of `start`, `end`, `value`.
    RhubarbJson,
    /// `start<TAB>end<TAB>phoneme` lines, ARPAbet with or without stress digits.
    Phones,
    /// A Praat TextGrid (long or short text format) with a tier named `phones` or `phone`.
    TextGrid,
}

impl SpeechFormat {
    /// The format of a track from its text: a TextGrid by its `ooTextFile` header, JSON by
    /// its opening brace, a table by the number of fields on its first cue line (two for
    /// Rhubarb's TSV, three for phonemes); the extension decides only what the content
    /// leaves open (an empty file).
    pub fn sniff(path: &Path, text: &str) -> Option<SpeechFormat> {
        let body = text.trim_start();
        if body.starts_with("File type") && body.lines().next()?.contains("ooTextFile") {
            return Some(SpeechFormat::TextGrid);
        }
        if body.starts_with('{') {
            return Some(SpeechFormat::RhubarbJson);
        }
        if let Some(line) = cue_lines(text).next() {
            return match fields(line.1).len() {
                2 => Some(SpeechFormat::RhubarbTsv),
                3 => Some(SpeechFormat::Phones),
                _ => None,
            };
        }
        let ext = path.extension()?.to_str()?.to_ascii_lowercase();
        match ext.as_str() {
            "textgrid" => Some(SpeechFormat::TextGrid),
            "json" => Some(SpeechFormat::RhubarbJson),
            "tsv" | "txt" => Some(SpeechFormat::RhubarbTsv),
            _ => None,
        }
    }

    /// What the format is called in messages.
    pub fn name(self) -> &'static str {
        match self {
            SpeechFormat::RhubarbTsv => "Rhubarb TSV",
            SpeechFormat::RhubarbJson => "Rhubarb JSON",
            SpeechFormat::Phones => "phoneme table",
            SpeechFormat::TextGrid => "TextGrid",
        }
    }
}

/// What a track's labels are.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Labels {
    /// Viseme shape names (Rhubarb's letters).
    Shapes,
    /// ARPAbet phonemes and silence labels.
    Phonemes,
}

/// One cue as read, before checking.
#[derive(Clone, Debug, PartialEq)]
pub struct RawCue {
    /// The line of the file it was read from (1-based), for messages.
    pub line: usize,
    /// Seconds from the start.
    pub start: f64,
    /// Seconds from the start, or `None` when the cue lasts until the next one.
    pub end: Option<f64>,
    /// The shape or phoneme, as written.
    pub label: String,
}

/// A track as read: its cues in file order and what their labels are.
#[derive(Clone, Debug, PartialEq)]
pub struct RawTrack {
    /// Shapes or phonemes.
    pub labels: Labels,
    /// In file order.
    pub cues: Vec<RawCue>,
}

/// One checked cue: a viseme shape over an interval.
#[derive(Clone, Debug, PartialEq)]
pub struct Cue {
    /// Seconds from the start.
    pub start: f64,
    /// Seconds from the start, after `start`.
    pub end: f64,
    /// A shape of the viseme set.
    pub shape: String,
}

impl Cue {
    /// The middle of the interval.
    pub fn centre(&self) -> f64 {
        0.5 * (self.start + self.end)
    }
}

/// A checked track: cues in time order, contiguous from 0 (gaps filled with the rest
/// shape), every shape in the viseme set.
#[derive(Clone, Debug, PartialEq)]
pub struct SpeechTrack {
    /// At least one.
    pub cues: Vec<Cue>,
}

/// How long Rhubarb's last cue (usually X, which has no end) is held: long enough for the
/// mouth to come to rest after the last sound (the coarticulation settles within ~0.2 s).
pub const LAST_CUE_HOLD_S: f64 = 0.3;
/// Slack allowed where one interval ends and the next starts: a microsecond, far below a
/// frame, absorbs decimal rounding in files that print times with different precision.
pub const TIME_SLACK_S: f64 = 1e-6;

impl SpeechTrack {
    /// Reads a track of `format` (sniffed from the file when `None`) and maps its labels
    /// to the shapes of `set`. The file is read under the sequence size limit.
    ///
    /// # Errors
    /// [`Error::Io`] or [`Error::Invalid`] naming `path`, and for a bad cue its line and
    /// value.
    pub fn load(path: &Path, format: Option<SpeechFormat>, set: &VisemeSet) -> Result<Self> {
        let bytes = crate::io::read(path, crate::io::ReadKind::Sequence)?;
        let text = decode_text(path, &bytes)?;
        let format = match format.or_else(|| SpeechFormat::sniff(path, &text)) {
            Some(f) => f,
            None => {
                return Err(Error::invalid(
                    path,
                    "is not a speech track (a TextGrid, Rhubarb TSV or JSON, or a start/end/phoneme table); give --speech-format",
                ))
            }
        };
        let raw = match format {
            SpeechFormat::RhubarbTsv => rhubarb_tsv::parse(path, &text)?,
            SpeechFormat::RhubarbJson => rhubarb_json::parse(path, &text)?,
            SpeechFormat::Phones => phones::parse(path, &text)?,
            SpeechFormat::TextGrid => textgrid::parse(path, &text)?,
        };
        SpeechTrack::resolve(path, &raw, set)
    }

    /// Checks raw cues and maps their labels to shapes: every time finite and >= 0, each
    /// cue after the previous one and not overlapping it, the track within
    /// [`MAX_DURATION_S`], every label known. Gaps become the rest shape.
    ///
    /// # Errors
    /// [`Error::Invalid`] naming `path`, the line and the value at fault.
    pub fn resolve(path: &Path, raw: &RawTrack, set: &VisemeSet) -> Result<Self> {
        if raw.cues.is_empty() {
            return Err(Error::invalid(path, "holds no cues"));
        }
        check_starts(path, raw)?;
        let mut cues: Vec<Cue> = Vec::with_capacity(raw.cues.len());
        for (i, c) in raw.cues.iter().enumerate() {
            let bad = |m: String| Error::invalid(path, format!("line {}: {m}", c.line));
            let end = match c.end {
                Some(e) => e,
                None => raw
                    .cues
                    .get(i + 1)
                    .map_or(c.start + LAST_CUE_HOLD_S, |n| n.start),
            };
            check_interval(c.start, end, cues.last()).map_err(bad)?;
            let shape = shape_of(raw.labels, &c.label, set).ok_or_else(|| {
                let what = match raw.labels {
                    Labels::Shapes => "mouth shape",
                    Labels::Phonemes => "phoneme",
                };
                bad(format!("unknown {what} '{}'", clip(&c.label)))
            })?;
            let gap_from = cues.last().map_or(0.0, |p| p.end);
            if c.start > gap_from + TIME_SLACK_S {
                cues.push(Cue {
                    start: gap_from,
                    end: c.start,
                    shape: REST_SHAPE.to_string(),
                });
            }
            cues.push(Cue {
                start: c.start.max(gap_from),
                end,
                shape: shape.to_string(),
            });
        }
        Ok(SpeechTrack { cues })
    }

    /// Seconds from 0 to the end of the last cue.
    pub fn duration(&self) -> f64 {
        self.cues.last().map_or(0.0, |c| c.end)
    }
}

/// The shape a label names.
fn shape_of<'a>(labels: Labels, label: &str, set: &'a VisemeSet) -> Option<&'a str> {
    match labels {
        Labels::Shapes => set
            .shapes
            .get_key_value(label.trim())
            .map(|(k, _)| k.as_str()),
        Labels::Phonemes => set.shape_of_phoneme(label),
    }
}

/// Checks every start time is a number >= 0 and, for cues that last until the next,
/// that each comes after the one before, so a misordered TSV line is named rather than
/// the line whose interval it cuts short.
fn check_starts(path: &Path, raw: &RawTrack) -> Result<()> {
    let mut previous: Option<f64> = None;
    for c in &raw.cues {
        let bad = |m: String| Err(Error::invalid(path, format!("line {}: {m}", c.line)));
        if !(c.start.is_finite() && c.start >= 0.0) {
            return bad(format!(
                "start time {} is not a number >= 0",
                Shown(c.start)
            ));
        }
        if let Some(p) = previous.filter(|p| c.start <= *p) {
            if c.end.is_none() {
                return bad(format!(
                    "time {} is not after the previous cue's {} (times out of order)",
                    Shown(c.start),
                    Shown(p)
                ));
            }
        }
        previous = Some(c.start);
    }
    Ok(())
}

/// Checks one cue's interval against the previous checked cue; the problem, if any.
fn check_interval(start: f64, end: f64, previous: Option<&Cue>) -> std::result::Result<(), String> {
    if !end.is_finite() {
        return Err(format!("end time {} is not a number", Shown(end)));
    }
    if let Some(p) = previous {
        if start < p.start {
            return Err(format!(
                "time {} is before the previous cue's {} (times out of order)",
                Shown(start),
                Shown(p.start)
            ));
        }
        if start < p.end - TIME_SLACK_S {
            return Err(format!(
                "interval {}..{} overlaps the previous one, which ends at {}",
                Shown(start),
                Shown(end),
                Shown(p.end)
            ));
        }
    }
    if end <= start {
        return Err(format!(
            "end time {} is not after the start time {}",
            Shown(end),
            Shown(start)
        ));
    }
    if end > MAX_DURATION_S {
        return Err(format!(
            "time {} exceeds the longest track, {MAX_DURATION_S} s",
            Shown(end)
        ));
    }
    Ok(())
}

/// The text of a track file: UTF-8 (a byte-order mark dropped), or UTF-16 with a
/// byte-order mark, which Praat writes when a label is not ASCII.
///
/// # Errors
/// [`Error::Invalid`] naming `path` when the bytes are neither.
pub fn decode_text(path: &Path, bytes: &[u8]) -> Result<String> {
    let utf16 = |be: bool| -> Result<String> {
        let units: Vec<u16> = bytes[2..]
            .chunks_exact(2)
            .map(|p| {
                if be {
                    u16::from_be_bytes([p[0], p[1]])
                } else {
                    u16::from_le_bytes([p[0], p[1]])
                }
            })
            .collect();
        String::from_utf16(&units).map_err(|_| Error::invalid(path, "is not valid UTF-16 text"))
    };
    match bytes {
        [0xFE, 0xFF, ..] => utf16(true),
        [0xFF, 0xFE, ..] => utf16(false),
        _ => {
            let b = bytes.strip_prefix(&[0xEF, 0xBB, 0xBF]).unwrap_or(bytes);
            String::from_utf8(b.to_vec()).map_err(|e| {
                Error::invalid(
                    path,
                    format!("is not UTF-8 text (byte {})", e.utf8_error().valid_up_to()),
                )
            })
        }
    }
}

/// The lines of a table that hold cues, numbered from 1: blank lines and `#` comments
/// skipped.
pub(crate) fn cue_lines(text: &str) -> impl Iterator<Item = (usize, &str)> {
    text.lines()
        .enumerate()
        .map(|(i, l)| (i + 1, l.trim_end_matches('\r')))
        .filter(|(_, l)| !l.trim().is_empty() && !l.trim_start().starts_with('#'))
}

/// The fields of a table line: split at tabs when it has any (so an empty last field, a
/// silent phoneme, survives), else at runs of spaces.
pub(crate) fn fields(line: &str) -> Vec<&str> {
    if line.contains('\t') {
        line.split('\t').map(str::trim).collect()
    } else {
        line.split_whitespace().collect()
    }
}

/// "1 field", "3 fields": a field count for a message.
pub(crate) fn count_fields(n: usize) -> String {
    if n == 1 {
        "1 field".to_string()
    } else {
        format!("{n} fields")
    }
}

/// A time field: a decimal number of seconds.
pub(crate) fn time_field(path: &Path, line: usize, field: &str) -> Result<f64> {
    field.parse::<f64>().map_err(|_| {
        Error::invalid(
            path,
            format!("line {line}: time '{}' is not a number", clip(field)),
        )
    })
}

/// Longest piece of a bad value quoted in a message: enough to recognise it, short enough
/// that a line of garbage does not flood the terminal.
const QUOTED_CHARS: usize = 40;

/// `s` cut to [`QUOTED_CHARS`] characters for a message, control characters (a line
/// break inside a quoted label) escaped so the message stays one line.
pub(crate) fn clip(s: &str) -> String {
    let mut out = String::new();
    for c in s.chars().take(QUOTED_CHARS) {
        if c.is_control() {
            out.extend(c.escape_default());
        } else {
            out.push(c);
        }
    }
    if s.chars().count() > QUOTED_CHARS {
        out.push_str("...");
    }
    out
}

#[cfg(test)]
mod tests;
