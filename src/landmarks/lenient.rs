//! A lexical pre-pass over a hand-edited JSON file, run before `serde_json` parses it.
//!
//! People (and Python's `json.dump`) write `NaN` and `Infinity`, which are not JSON, and a
//! plain JSON parser then reports only "expected value at line 9 column 31". So that the
//! landmark file can say "point 'pronasale' front: x is NaN" instead, this pass rewrites
//! every non-finite number token (`NaN`, `Infinity`, `-Infinity`, and numbers too large for
//! an `f64` such as `1e400`) into a sentinel string that the validator recognises. It also
//! catches what `serde_json` silently accepts, a key given twice in one object (the second
//! would win and the first, perhaps an operator's correction, be lost), and it can name the
//! key path at any byte offset, so a syntax error is reported with the enclosing point id.
//!
//! It is a tokenizer, not a parser: it trusts `serde_json` to reject malformed input and only
//! tracks enough structure (objects, arrays, the current key) to name where it is.

use std::collections::HashSet;

/// Start of the sentinel strings; a NUL character never appears in a real landmark file.
const SENTINEL_PREFIX: &str = "\u{0}facefit-non-finite:";

/// A number that JSON cannot carry, as the pre-pass found it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum NonFinite {
    /// `NaN` (or `nan`).
    NaN,
    /// `Infinity`, `inf` or an overflowing positive number.
    PositiveInfinity,
    /// `-Infinity`, `-inf` or an overflowing negative number.
    NegativeInfinity,
}

impl NonFinite {
    /// The word used in messages ("x is NaN", "x is infinite").
    pub(crate) fn describe(self) -> &'static str {
        match self {
            NonFinite::NaN => "NaN",
            NonFinite::PositiveInfinity => "infinite",
            NonFinite::NegativeInfinity => "negative infinite",
        }
    }

    fn tag(self) -> &'static str {
        match self {
            NonFinite::NaN => "nan",
            NonFinite::PositiveInfinity => "inf",
            NonFinite::NegativeInfinity => "-inf",
        }
    }

    /// The JSON string literal (with quotes) that stands for this value after the pre-pass.
    fn sentinel_literal(self) -> String {
        // serde_json escapes the NUL as \u0000, giving a valid JSON string.
        serde_json::Value::String(format!("{SENTINEL_PREFIX}{}", self.tag())).to_string()
    }

    /// Recognises a sentinel string left by the pre-pass.
    pub(crate) fn from_sentinel(s: &str) -> Option<NonFinite> {
        match s.strip_prefix(SENTINEL_PREFIX)? {
            "nan" => Some(NonFinite::NaN),
            "inf" => Some(NonFinite::PositiveInfinity),
            "-inf" => Some(NonFinite::NegativeInfinity),
            _ => None,
        }
    }

    /// Classifies a bare (unquoted) token, `None` when it is an ordinary JSON word or a
    /// finite number.
    fn classify(token: &str) -> Option<NonFinite> {
        match token {
            "NaN" | "nan" | "-NaN" | "-nan" | "+NaN" | "+nan" => return Some(NonFinite::NaN),
            "Infinity" | "+Infinity" | "inf" | "+inf" => return Some(NonFinite::PositiveInfinity),
            "-Infinity" | "-inf" => return Some(NonFinite::NegativeInfinity),
            _ => {}
        }
        let starts_like_a_number = token
            .chars()
            .next()
            .is_some_and(|c| c.is_ascii_digit() || c == '-');
        if !starts_like_a_number {
            return None;
        }
        match token.parse::<f64>() {
            Ok(v) if v == f64::INFINITY => Some(NonFinite::PositiveInfinity),
            Ok(v) if v == f64::NEG_INFINITY => Some(NonFinite::NegativeInfinity),
            _ => None,
        }
    }
}

/// One step of a key path: an object key or an array index.
#[derive(Clone, Debug, PartialEq, Eq)]
pub(crate) enum Segment {
    /// A key of an object.
    Key(String),
    /// A position in an array.
    Index(usize),
}

/// A key given twice in the same object.
#[derive(Clone, Debug, PartialEq, Eq)]
pub(crate) struct Duplicate {
    /// The path of the repeated key, the key last.
    pub path: Vec<Segment>,
    /// 1-based line of the second occurrence.
    pub line: usize,
}

/// The pre-pass's result.
#[derive(Debug)]
pub(crate) struct Prepared {
    /// The text with non-finite numbers replaced by sentinel strings.
    pub text: String,
    /// (offset in `text` where a replacement ends, original offset there), increasing.
    shifts: Vec<(usize, usize)>,
    /// The first key given twice, if any.
    pub duplicate: Option<Duplicate>,
}

impl Prepared {
    /// Maps a byte offset in the rewritten text back to the original text.
    pub(crate) fn original_offset(&self, rewritten: usize) -> usize {
        match self.shifts.iter().rev().find(|(end, _)| *end <= rewritten) {
            Some((end, original_end)) => original_end + (rewritten - end),
            None => rewritten,
        }
    }
}

enum Frame {
    Object {
        keys: HashSet<String>,
        current: Option<String>,
        expect_key: bool,
    },
    Array {
        index: usize,
    },
}

fn path_of(stack: &[Frame]) -> Vec<Segment> {
    stack
        .iter()
        .filter_map(|f| match f {
            Frame::Object { current, .. } => current.clone().map(Segment::Key),
            Frame::Array { index } => Some(Segment::Index(*index)),
        })
        .collect()
}

/// Where a scan ended: at the end of the text or at a requested offset.
struct Scan {
    prepared: Prepared,
    path_at_stop: Vec<Segment>,
}

fn is_bare_token_char(c: u8) -> bool {
    c.is_ascii_alphanumeric() || matches!(c, b'+' | b'-' | b'.' | b'_')
}

/// Decodes a JSON string's content (between its quotes), falling back to the raw text if it
/// is malformed (serde_json will report that later).
fn decode_key(raw: &str) -> String {
    if !raw.contains('\\') {
        return raw.to_owned();
    }
    serde_json::from_str::<String>(&format!("\"{raw}\"")).unwrap_or_else(|_| raw.to_owned())
}

/// The pre-pass's state while it walks the text.
struct Scanner<'t> {
    text: &'t str,
    /// The rewritten text so far, up to `copied` of the original.
    out: String,
    shifts: Vec<(usize, usize)>,
    duplicate: Option<Duplicate>,
    stack: Vec<Frame>,
    line: usize,
    /// How much of the original text `out` covers.
    copied: usize,
}

impl Scanner<'_> {
    /// A string starting at the quote at `i`: a key when an object expects one. Returns the
    /// offset after its closing quote.
    fn string(&mut self, i: usize) -> usize {
        let bytes = self.text.as_bytes();
        let start = i + 1;
        let mut j = start;
        while j < bytes.len() && bytes[j] != b'"' {
            j += if bytes[j] == b'\\' { 2 } else { 1 };
        }
        let end = j.min(bytes.len());
        // An escape before a multi-byte character (invalid JSON) can leave `end`
        // inside a character; such a string is treated as empty here and
        // serde_json reports the real problem.
        let content = self.text.get(start..end).unwrap_or("");
        let mut repeated = false;
        if let Some(Frame::Object {
            keys,
            current,
            expect_key,
        }) = self.stack.last_mut()
        {
            if *expect_key {
                let key = decode_key(content);
                *expect_key = false;
                repeated = !keys.insert(key.clone());
                *current = Some(key);
            }
        }
        if repeated && self.duplicate.is_none() {
            self.duplicate = Some(Duplicate {
                path: path_of(&self.stack),
                line: self.line,
            });
        }
        self.line += content.matches('\n').count();
        end + 1
    }

    /// A comma: the next key of an object, or the next element of an array.
    fn comma(&mut self) {
        match self.stack.last_mut() {
            Some(Frame::Object {
                current,
                expect_key,
                ..
            }) => {
                *expect_key = true;
                *current = None;
            }
            Some(Frame::Array { index }) => *index += 1,
            None => {}
        }
    }

    /// A bare token (number, literal) starting at `i`, rewritten to a sentinel when it is
    /// non-finite. Returns the offset after it.
    fn bare_token(&mut self, mut i: usize) -> usize {
        let bytes = self.text.as_bytes();
        let start = i;
        while i < bytes.len() && is_bare_token_char(bytes[i]) {
            i += 1;
        }
        if let Some(kind) = NonFinite::classify(&self.text[start..i]) {
            self.out.push_str(&self.text[self.copied..start]);
            self.out.push_str(&kind.sentinel_literal());
            self.copied = i;
            self.shifts.push((self.out.len(), i));
        }
        i
    }
}

fn scan(text: &str, stop: usize) -> Scan {
    let bytes = text.as_bytes();
    let mut sc = Scanner {
        text,
        out: String::with_capacity(text.len()),
        shifts: Vec::new(),
        duplicate: None,
        stack: Vec::new(),
        line: 1,
        copied: 0,
    };
    let mut i = 0;
    while i < bytes.len() && i < stop {
        let c = bytes[i];
        match c {
            b'\n' => {
                sc.line += 1;
                i += 1;
            }
            b'"' => i = sc.string(i),
            b'{' => {
                sc.stack.push(Frame::Object {
                    keys: HashSet::new(),
                    current: None,
                    expect_key: true,
                });
                i += 1;
            }
            b'[' => {
                sc.stack.push(Frame::Array { index: 0 });
                i += 1;
            }
            b'}' | b']' => {
                sc.stack.pop();
                i += 1;
            }
            b',' => {
                sc.comma();
                i += 1;
            }
            c if is_bare_token_char(c) => i = sc.bare_token(i),
            _ => i += 1,
        }
    }
    let path_at_stop = path_of(&sc.stack);
    sc.out.push_str(&text[sc.copied..]);
    Scan {
        prepared: Prepared {
            text: sc.out,
            shifts: sc.shifts,
            duplicate: sc.duplicate,
        },
        path_at_stop,
    }
}

/// Rewrites non-finite numbers into sentinels and looks for repeated keys.
pub(crate) fn prepare(text: &str) -> Prepared {
    scan(text, usize::MAX).prepared
}

/// The key path enclosing byte `offset` of `text` (best effort on malformed text).
pub(crate) fn path_at(text: &str, offset: usize) -> Vec<Segment> {
    scan(text, offset).path_at_stop
}

/// Byte offset of a 1-based line and column (serde_json's convention), clamped to the text.
pub(crate) fn offset_of(text: &str, line: usize, column: usize) -> usize {
    let line_start = if line <= 1 {
        0
    } else {
        text.match_indices('\n')
            .nth(line - 2)
            .map_or(text.len(), |(i, _)| i + 1)
    };
    (line_start + column.saturating_sub(1)).min(text.len())
}

/// 1-based line and column of a byte offset.
pub(crate) fn line_column(text: &str, offset: usize) -> (usize, usize) {
    let mut end = offset.min(text.len());
    while !text.is_char_boundary(end) {
        end -= 1;
    }
    let before = &text[..end];
    let line = before.matches('\n').count() + 1;
    let column = before
        .rfind('\n')
        .map_or(before.len(), |i| before.len() - i - 1)
        + 1;
    (line, column)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn key(s: &str) -> Segment {
        Segment::Key(s.to_owned())
    }

    #[test]
    fn nan_and_infinities_become_sentinel_strings_that_parse_as_json() {
        let p = prepare(r#"{"a": NaN, "b": [-Infinity, 1e400, 2.5], "c": "NaN"}"#);
        let v: serde_json::Value = serde_json::from_str(&p.text).unwrap();
        let s = |v: &serde_json::Value| NonFinite::from_sentinel(v.as_str().unwrap());
        assert_eq!(s(&v["a"]), Some(NonFinite::NaN));
        assert_eq!(s(&v["b"][0]), Some(NonFinite::NegativeInfinity));
        assert_eq!(s(&v["b"][1]), Some(NonFinite::PositiveInfinity));
        assert_eq!(v["b"][2], 2.5);
        assert_eq!(s(&v["c"]), None, "a quoted \"NaN\" is a plain string");
    }

    #[test]
    fn offsets_after_a_replacement_map_back_to_the_original_text() {
        let text = r#"{"a": NaN, "b": 1}"#;
        let p = prepare(text);
        let b_rewritten = p.text.find("\"b\"").unwrap();
        assert_eq!(p.original_offset(b_rewritten), text.find("\"b\"").unwrap());
        assert_eq!(p.original_offset(1), 1);
    }

    #[test]
    fn a_key_given_twice_is_reported_with_its_path_and_line() {
        let p = prepare("{\"points\": {\n\"nasion\": {},\n\"nasion\": {}}}");
        let d = p.duplicate.unwrap();
        assert_eq!(d.path, vec![key("points"), key("nasion")]);
        assert_eq!(d.line, 3);
    }

    #[test]
    fn the_same_key_in_different_objects_is_not_a_duplicate() {
        let p = prepare(r#"{"a": {"x": 1, "y": 2}, "b": {"x": 1, "y": 2}}"#);
        assert_eq!(p.duplicate, None);
    }

    #[test]
    fn the_path_at_an_offset_names_the_enclosing_keys() {
        let text = r#"{"points": {"pronasale": {"front": {"x": 1 "y": 2}}}}"#;
        let at = text.find("\"y\"").unwrap();
        assert_eq!(
            path_at(text, at),
            vec![key("points"), key("pronasale"), key("front"), key("x")]
        );
    }

    #[test]
    fn line_and_column_convert_both_ways() {
        let text = "ab\ncde\nf";
        let off = offset_of(text, 2, 3);
        assert_eq!(&text[off..off + 1], "e");
        assert_eq!(line_column(text, off), (2, 3));
    }
}
