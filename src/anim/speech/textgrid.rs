//! Praat TextGrids (`File type = "ooTextFile"`, `Object class = "TextGrid"`), what forced
//! aligners such as the Montreal Forced Aligner write: tiers of labelled intervals, one of
//! them the phones. Both of Praat's text formats are read by one tokenizer, as Praat itself
//! does: the long format's `xmin = 0` labels, `item [1]:` headings and `!` comments are
//! skipped, leaving the same stream of numbers, quoted texts (`""` is a quote) and
//! `<flags>` as the short format. The interval tier named `phones` or `phone` (any case;
//! also MFA's `speaker - phones`) becomes the track; its labels are phonemes.

use super::{clip, Labels, RawCue, RawTrack};
use crate::error::{Error, Result};
use crate::numeric::Shown;
use std::path::Path;

/// One token of a TextGrid.
#[derive(Clone, Debug, PartialEq)]
enum Token {
    Number(f64),
    Text(String),
    Flag(String),
}

/// A token and the line it starts on.
#[derive(Clone, Debug, PartialEq)]
struct Tok {
    line: usize,
    token: Token,
}

/// The numbers, texts and flags of `text`, skipping labels, headings and comments.
fn tokens(path: &Path, text: &str) -> Result<Vec<Tok>> {
    let mut out = Vec::new();
    let mut chars = text.chars().peekable();
    let mut line = 1;
    while let Some(c) = chars.next() {
        match c {
            '\n' => line += 1,
            '"' => {
                let start = line;
                let text = quoted(&mut chars, &mut line).ok_or_else(|| {
                    Error::invalid(path, format!("line {start}: a quoted text never ends"))
                })?;
                out.push(Tok {
                    line: start,
                    token: Token::Text(text),
                });
            }
            '<' => {
                let mut flag = String::new();
                loop {
                    match chars.next() {
                        Some('>') => break,
                        Some(ch) if ch != '\n' => flag.push(ch),
                        _ => {
                            return Err(Error::invalid(
                                path,
                                format!("line {line}: a <flag> does not end on its line"),
                            ))
                        }
                    }
                }
                out.push(Tok {
                    line,
                    token: Token::Flag(flag),
                });
            }
            '!' => {
                for ch in chars.by_ref() {
                    if ch == '\n' {
                        line += 1;
                        break;
                    }
                }
            }
            '[' => {
                for ch in chars.by_ref() {
                    line += usize::from(ch == '\n');
                    if ch == ']' {
                        break;
                    }
                }
            }
            c if c.is_whitespace() => {}
            c => {
                let mut word = String::from(c);
                while let Some(&ch) = chars.peek() {
                    if ch.is_whitespace() || matches!(ch, '"' | '<' | '[' | '!') {
                        break;
                    }
                    word.push(ch);
                    chars.next();
                }
                if let Some(n) = number_word(path, line, &word)? {
                    out.push(Tok {
                        line,
                        token: Token::Number(n),
                    });
                }
            }
        }
    }
    Ok(out)
}

/// The rest of a quoted text after its opening quote (`""` is one quote), counting the
/// lines it spans into `line`; `None` when the file ends first.
fn quoted(chars: &mut std::iter::Peekable<std::str::Chars>, line: &mut usize) -> Option<String> {
    let mut s = String::new();
    loop {
        match chars.next()? {
            '"' if chars.peek() == Some(&'"') => {
                chars.next();
                s.push('"');
            }
            '"' => return Some(s),
            ch => {
                *line += usize::from(ch == '\n');
                s.push(ch);
            }
        }
    }
}

/// A word that starts like a number must be one; other words are labels, skipped.
fn number_word(path: &Path, line: usize, word: &str) -> Result<Option<f64>> {
    let numeric_start = word
        .chars()
        .next()
        .is_some_and(|c| c.is_ascii_digit() || matches!(c, '-' | '+' | '.'));
    match word.parse::<f64>() {
        Ok(n) => Ok(Some(n)),
        Err(_) if numeric_start => Err(Error::invalid(
            path,
            format!("line {line}: '{}' is not a number", clip(word)),
        )),
        Err(_) => Ok(None),
    }
}

/// Reads tokens in order, naming the line of any that is not what the grammar expects.
struct Reader<'a> {
    path: &'a Path,
    toks: std::vec::IntoIter<Tok>,
    last_line: usize,
}

impl Reader<'_> {
    fn next(&mut self, what: &str) -> Result<Tok> {
        match self.toks.next() {
            Some(t) => {
                self.last_line = t.line;
                Ok(t)
            }
            None => Err(Error::invalid(
                self.path,
                format!(
                    "line {}: the file ends where {what} was due",
                    self.last_line
                ),
            )),
        }
    }

    fn wrong(&self, t: &Tok, what: &str) -> Error {
        let found = match &t.token {
            Token::Number(n) => format!("the number {}", Shown(*n)),
            Token::Text(s) => format!("the text \"{}\"", clip(s)),
            Token::Flag(f) => format!("<{}>", clip(f)),
        };
        Error::invalid(
            self.path,
            format!("line {}: {what} expected, found {found}", t.line),
        )
    }

    fn number(&mut self, what: &str) -> Result<(usize, f64)> {
        let t = self.next(what)?;
        match t.token {
            Token::Number(n) => Ok((t.line, n)),
            _ => Err(self.wrong(&t, what)),
        }
    }

    fn text(&mut self, what: &str) -> Result<String> {
        let t = self.next(what)?;
        match t.token {
            Token::Text(s) => Ok(s),
            _ => Err(self.wrong(&t, what)),
        }
    }

    /// A count of items: a whole number no larger than the tokens left, so a huge count
    /// cannot ask for memory the file does not hold.
    fn count(&mut self, what: &str) -> Result<usize> {
        let (line, n) = self.number(what)?;
        let left = self.toks.len();
        if !(n.fract() == 0.0 && n >= 0.0 && n <= left as f64) {
            return Err(Error::invalid(
                self.path,
                format!(
                    "line {line}: {what} {} is not a whole number of items the file holds",
                    Shown(n)
                ),
            ));
        }
        Ok(n as usize)
    }
}

/// One tier as read.
struct Tier {
    class: String,
    name: String,
    /// (line, start, end, label); points have start = end.
    items: Vec<(usize, f64, f64, String)>,
}

/// The cues of the phones tier of a TextGrid.
///
/// # Errors
/// [`Error::Invalid`] naming `path` and the line where the file departs from Praat's
/// TextGrid grammar, or when no interval tier is named `phones` or `phone`.
pub fn parse(path: &Path, text: &str) -> Result<RawTrack> {
    let mut r = Reader {
        path,
        toks: tokens(path, text)?.into_iter(),
        last_line: 1,
    };
    for (want, what) in [
        ("ooTextFile", "the file type"),
        ("TextGrid", "the object class"),
    ] {
        let got = r.text(what)?;
        if got != want {
            return Err(Error::invalid(
                path,
                format!(
                    "line {}: {what} is \"{}\", not \"{want}\"",
                    r.last_line,
                    clip(&got)
                ),
            ));
        }
    }
    r.number("the grid's start time")?;
    r.number("the grid's end time")?;
    let t = r.next("<exists> or <absent>")?;
    let tiers = match &t.token {
        Token::Flag(f) if f == "exists" => read_tiers(&mut r)?,
        Token::Flag(f) if f == "absent" => Vec::new(),
        _ => return Err(r.wrong(&t, "<exists> or <absent>")),
    };
    let Some(phones) = tiers
        .iter()
        .find(|t| t.class == "IntervalTier" && is_phones_name(&t.name))
    else {
        let names: Vec<String> = tiers
            .iter()
            .map(|t| format!("'{}'", clip(&t.name)))
            .collect();
        return Err(Error::invalid(
            path,
            format!(
                "has no interval tier named 'phones' or 'phone' (tiers: {})",
                if names.is_empty() {
                    "none".to_string()
                } else {
                    names.join(", ")
                }
            ),
        ));
    };
    Ok(RawTrack {
        labels: Labels::Phonemes,
        cues: phones
            .items
            .iter()
            .map(|(line, start, end, label)| RawCue {
                line: *line,
                start: *start,
                end: Some(*end),
                label: label.clone(),
            })
            .collect(),
    })
}

/// The tiers after `<exists>`: a count, then each tier's class, name, extent and items.
fn read_tiers(r: &mut Reader) -> Result<Vec<Tier>> {
    let n = r.count("the number of tiers")?;
    let mut tiers = Vec::new();
    for _ in 0..n {
        let class = r.text("a tier class")?;
        let name = r.text("a tier name")?;
        r.number("the tier's start time")?;
        r.number("the tier's end time")?;
        let count = r.count("the number of items")?;
        let mut items = Vec::new();
        for _ in 0..count {
            let item = if class == "IntervalTier" {
                let (line, start) = r.number("an interval's start time")?;
                let (_, end) = r.number("an interval's end time")?;
                (line, start, end, r.text("an interval's text")?)
            } else {
                let (line, time) = r.number("a point's time")?;
                (line, time, time, r.text("a point's mark")?)
            };
            items.push(item);
        }
        tiers.push(Tier { class, name, items });
    }
    Ok(tiers)
}

/// `phones` or `phone` in any case, alone or after a speaker (`anna - phones`).
fn is_phones_name(name: &str) -> bool {
    let n = name.trim().to_ascii_lowercase();
    let last = n.rsplit(" - ").next().unwrap_or(&n);
    matches!(last.trim(), "phones" | "phone")
}

#[cfg(test)]
mod tests {
    use super::*;

    pub(crate) const LONG: &str = "File type = \"ooTextFile\"
Object class = \"TextGrid\"

xmin = 0 
xmax = 0.6 
tiers? <exists> 
size = 2 
item []: 
    item [1]:
        class = \"IntervalTier\" 
        name = \"words\" 
        xmin = 0 
        xmax = 0.6 
        intervals: size = 1 
        intervals [1]:
            xmin = 0 
            xmax = 0.6 
            text = \"map\" 
    item [2]:
        class = \"IntervalTier\" 
        name = \"Phones\" 
        xmin = 0 
        xmax = 0.6 
        intervals: size = 4 
        intervals [1]:
            xmin = 0 
            xmax = 0.1 
            text = \"\" 
        intervals [2]:
            xmin = 0.1 
            xmax = 0.25 
            text = \"M\" 
        intervals [3]:
            xmin = 0.25 
            xmax = 0.45 
            text = \"AE1\" 
        intervals [4]:
            xmin = 0.45 
            xmax = 0.6 
            text = \"P\" 
";

    const SHORT: &str = "File type = \"ooTextFile\"
Object class = \"TextGrid\"

0
0.6
<exists>
1
\"IntervalTier\"
\"phone\"
0
0.6
2
0
0.3
\"say \"\"ah\"\"\"
0.3
0.6
\"AA1\"
";

    fn summary(t: &RawTrack) -> Vec<(usize, f64, Option<f64>, String)> {
        t.cues
            .iter()
            .map(|c| (c.line, c.start, c.end, c.label.clone()))
            .collect()
    }

    #[test]
    fn the_long_format_gives_the_phones_tier_with_each_intervals_line() {
        let t = parse(Path::new("g.TextGrid"), LONG).unwrap();
        assert_eq!(t.labels, Labels::Phonemes);
        assert_eq!(
            summary(&t),
            [
                (26, 0.0, Some(0.1), String::new()),
                (30, 0.1, Some(0.25), "M".into()),
                (34, 0.25, Some(0.45), "AE1".into()),
                (38, 0.45, Some(0.6), "P".into())
            ]
        );
    }

    #[test]
    fn the_short_format_reads_the_same_and_doubled_quotes_are_one_quote() {
        let t = parse(Path::new("g.TextGrid"), SHORT).unwrap();
        assert_eq!(
            summary(&t),
            [
                (13, 0.0, Some(0.3), "say \"ah\"".into()),
                (16, 0.3, Some(0.6), "AA1".into())
            ]
        );
    }

    #[test]
    fn a_speakers_phones_tier_is_found_and_a_grid_without_one_names_its_tiers() {
        assert!(is_phones_name("anna - phones") && is_phones_name(" PHONE "));
        assert!(!is_phones_name("words") && !is_phones_name("phonemes"));
        let text = LONG.replace("\"Phones\"", "\"segments\"");
        let err = parse(Path::new("g.TextGrid"), &text)
            .unwrap_err()
            .to_string();
        assert_eq!(
            err,
            "g.TextGrid: has no interval tier named 'phones' or 'phone' (tiers: 'words', 'segments')"
        );
    }

    #[test]
    fn a_bad_number_or_a_cut_file_is_refused_naming_the_line() {
        let err = parse(
            Path::new("g.TextGrid"),
            &LONG.replace("xmax = 0.25", "xmax = 0.2.5"),
        )
        .unwrap_err()
        .to_string();
        assert_eq!(err, "g.TextGrid: line 31: '0.2.5' is not a number");
        let cut = &LONG[..LONG.find("text = \"AE1\"").unwrap()];
        let err = parse(Path::new("g.TextGrid"), cut).unwrap_err().to_string();
        assert_eq!(
            err,
            "g.TextGrid: line 35: the file ends where an interval's text was due"
        );
    }

    #[test]
    fn a_text_where_a_time_belongs_is_refused_naming_both() {
        let text = LONG.replace("xmin = 0.25", "xmin = \"soon\"");
        let err = parse(Path::new("g.TextGrid"), &text)
            .unwrap_err()
            .to_string();
        assert_eq!(
            err,
            "g.TextGrid: line 34: an interval's start time expected, found the text \"soon\""
        );
    }

    #[test]
    fn a_flag_or_label_across_lines_is_refused_or_quoted_on_one_line() {
        let text = LONG.replace("tiers? <exists>", "tiers? <exists");
        let err = parse(Path::new("g.TextGrid"), &text)
            .unwrap_err()
            .to_string();
        assert_eq!(err, "g.TextGrid: line 6: a <flag> does not end on its line");
        let text = LONG.replace("xmin = 0.25", "xmin = \"two\nlines\"");
        let err = parse(Path::new("g.TextGrid"), &text)
            .unwrap_err()
            .to_string();
        assert!(err.ends_with("found the text \"two\\nlines\""), "{err}");
    }

    #[test]
    fn an_item_count_beyond_the_file_is_refused() {
        let text = LONG.replace("intervals: size = 4", "intervals: size = 4000000000");
        let err = parse(Path::new("g.TextGrid"), &text)
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("line 24: the number of items 4e9 is not"),
            "{err}"
        );
    }
}
