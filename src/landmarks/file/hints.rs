//! How refusals name what the file holds: typo suggestions by edit distance, text from the
//! file quoted safely on one line, and descriptions of values and key paths.

use crate::landmarks::lenient::Segment;
use serde_json::Value;

/// An unknown key this close (in edits) to a known one is taken for a typo and refused;
/// two edits catch a swapped or doubled letter without flagging unrelated names.
pub(super) const TYPO_DISTANCE: usize = 2;

/// Levenshtein distance, for "did you mean" suggestions.
pub(super) fn edit_distance(a: &str, b: &str) -> usize {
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
pub(super) fn closest<'a>(
    word: &str,
    candidates: impl IntoIterator<Item = &'a str>,
) -> Option<&'a str> {
    candidates
        .into_iter()
        .min_by_key(|c| edit_distance(word, c))
}

/// The known key `key` is probably a misspelling of, if any.
pub(super) fn typo_of<'a>(key: &str, known: &[&'a str]) -> Option<&'a str> {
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
pub(super) fn shown(s: &str) -> String {
    let escaped: String = s.escape_debug().collect();
    if escaped.chars().count() <= MAX_QUOTED_CHARS {
        escaped
    } else {
        let cut: String = escaped.chars().take(MAX_QUOTED_CHARS).collect();
        format!("{cut}...")
    }
}

/// Describes a JSON value's type for "is not a number" messages.
pub(super) fn describe_value(v: &Value) -> String {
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
pub(super) fn describe_path(path: &[Segment]) -> String {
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
