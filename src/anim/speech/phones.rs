//! A phoneme timing table: one `start<TAB>end<TAB>phoneme` line per phoneme (times in
//! seconds, ARPAbet with or without a stress digit, silence as `sil`, `sp` or an empty
//! label), as forced aligners export them. Fields split at tabs, or at spaces when a line
//! has no tab; blank lines and `#` comments are skipped.

use super::{cue_lines, fields, time_field, Labels, RawCue, RawTrack};
use crate::error::{Error, Result};
use std::path::Path;

/// The cues of a phoneme table.
///
/// # Errors
/// [`Error::Invalid`] naming `path` and the line that is not `start<TAB>end<TAB>phoneme`.
pub fn parse(path: &Path, text: &str) -> Result<RawTrack> {
    let mut cues = Vec::new();
    for (line, l) in cue_lines(text) {
        let f = fields(l);
        let [start, end, phoneme] = f.as_slice() else {
            return Err(Error::invalid(
                path,
                format!(
                    "line {line}: {} where a phoneme table has three (start, end, phoneme)",
                    super::count_fields(f.len())
                ),
            ));
        };
        cues.push(RawCue {
            line,
            start: time_field(path, line, start)?,
            end: Some(time_field(path, line, end)?),
            label: (*phoneme).to_string(),
        });
    }
    Ok(RawTrack {
        labels: Labels::Phonemes,
        cues,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_line_is_a_phoneme_over_its_interval() {
        let t = parse(
            Path::new("p.tsv"),
            "0.0\t0.12\tsil\n0.12\t0.2\tHH\n0.2 0.31 AH0\n0.31\t0.4\t\n",
        )
        .unwrap();
        assert_eq!(t.labels, Labels::Phonemes);
        let got: Vec<(f64, Option<f64>, &str)> = t
            .cues
            .iter()
            .map(|c| (c.start, c.end, c.label.as_str()))
            .collect();
        assert_eq!(
            got,
            [
                (0.0, Some(0.12), "sil"),
                (0.12, Some(0.2), "HH"),
                (0.2, Some(0.31), "AH0"),
                (0.31, Some(0.4), "")
            ]
        );
    }

    #[test]
    fn a_line_of_two_fields_is_refused_naming_the_line() {
        let err = parse(Path::new("p.tsv"), "0.0\t0.1\tM\n0.1\tAA\n")
            .unwrap_err()
            .to_string();
        assert!(err.starts_with("p.tsv: line 2: 2 fields"), "{err}");
    }

    #[test]
    fn an_end_time_that_is_not_a_number_is_refused_naming_it() {
        let err = parse(Path::new("p.tsv"), "0.0\tlater\tM\n")
            .unwrap_err()
            .to_string();
        assert_eq!(err, "p.tsv: line 1: time 'later' is not a number");
    }
}
