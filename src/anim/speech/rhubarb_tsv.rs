//! Rhubarb Lip Sync's TSV output (`rhubarb -f tsv`): one `time<TAB>shape` line per cue,
//! each cue lasting until the next; the last one (usually X, the mouth at rest) marks the
//! end of the sound. Blank lines and `#` comments are skipped.

use super::{cue_lines, fields, time_field, Labels, RawCue, RawTrack};
use crate::error::{Error, Result};
use std::path::Path;

/// The cues of a Rhubarb TSV file.
///
/// # Errors
/// [`Error::Invalid`] naming `path` and the line that is not `time<TAB>shape`.
pub fn parse(path: &Path, text: &str) -> Result<RawTrack> {
    let mut cues = Vec::new();
    for (line, l) in cue_lines(text) {
        let f = fields(l);
        let [time, shape] = f.as_slice() else {
            return Err(Error::invalid(
                path,
                format!(
                    "line {line}: {} where Rhubarb's TSV has two (time, shape)",
                    super::count_fields(f.len())
                ),
            ));
        };
        cues.push(RawCue {
            line,
            start: time_field(path, line, time)?,
            end: None,
            label: (*shape).to_string(),
        });
    }
    Ok(RawTrack {
        labels: Labels::Shapes,
        cues,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_line_is_a_cue_that_lasts_until_the_next() {
        let t = parse(
            Path::new("t.tsv"),
            "0.00\tX\n0.05\tA\n\n# comment\n0.27\tC\r\n",
        )
        .unwrap();
        assert_eq!(t.labels, Labels::Shapes);
        let got: Vec<(usize, f64, &str)> = t
            .cues
            .iter()
            .map(|c| (c.line, c.start, c.label.as_str()))
            .collect();
        assert_eq!(got, [(1, 0.0, "X"), (2, 0.05, "A"), (5, 0.27, "C")]);
        assert!(t.cues.iter().all(|c| c.end.is_none()));
    }

    #[test]
    fn a_line_of_three_fields_is_refused_naming_the_line() {
        let err = parse(Path::new("t.tsv"), "0.0\tX\n0.1\tA\textra\n")
            .unwrap_err()
            .to_string();
        assert_eq!(
            err,
            "t.tsv: line 2: 3 fields where Rhubarb's TSV has two (time, shape)"
        );
        let err = parse(Path::new("t.tsv"), "0.0\n").unwrap_err().to_string();
        assert!(err.starts_with("t.tsv: line 1: 1 field where"), "{err}");
    }

    #[test]
    fn a_time_that_is_not_a_number_is_refused_naming_the_line_and_value() {
        let err = parse(Path::new("t.tsv"), "0.0\tX\nsoon\tA\n")
            .unwrap_err()
            .to_string();
        assert_eq!(err, "t.tsv: line 2: time 'soon' is not a number");
    }
}
