//! `facefit synth --count N --seed S -o DIR`: synthetic photo pairs with exact truth.

use crate::anim::expression::ExpressionSet;
use crate::error::{Error, Result};
use crate::synth::{
    contact_sheet, thumbnails, write_set, write_subject, PhotoFormat, Preset, SynthConfig,
    Synthesiser, CONTACT_SHEET_FILE,
};
use clap::{ArgGroup, Args, ValueEnum};
use std::path::PathBuf;

/// The presets as command-line values.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum PresetArg {
    /// The paper's orthographic views, even light, no camera flaws.
    Clean,
    /// Small head rotations, long lenses, either facing, harsh light, expressions, noise,
    /// blur and JPEG.
    Hard,
}

/// The photo formats as command-line values.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum FormatArg {
    /// Lossless PNG.
    Png,
    /// JPEG.
    Jpg,
}

/// Flags of `facefit synth`.
#[derive(Debug, Args)]
#[command(
    group(ArgGroup::new("which").args(["count", "index"]).required(true)),
    after_help = "Example:\n  facefit synth --count 200 --seed 1 -o sets/clean\n  facefit synth --count 50 --seed 7 --preset hard --size 1024x1280 --format jpg -o sets/hard --contact-sheet\n  facefit synth --seed 1 --index 4 --id s001 -o data/samples\n\nWrites DIR/s0000/front.png, side.png and truth.json (a landmarks.json with source\n\"truth\", plus the exact mesh, both cameras and every sampled parameter), one folder per\nsubject, the photo-set layout `facefit batch` reads. Subject i depends only on the seed\nand i, so a larger --count only adds subjects, and --index i makes subject i alone (the\nsame bytes as in any --count above i; --id renames its folder and truth `subject`)."
)]
pub struct SynthArgs {
    /// Number of subjects (s0000 .. s<N-1>).
    #[arg(long)]
    count: Option<u64>,
    /// Make only subject INDEX of the seed's set, the same person and photos as in a set
    /// made with a larger --count.
    #[arg(long)]
    index: Option<u64>,
    /// With --index: the subject's id (folder name and truth `subject`) instead of s<INDEX>.
    #[arg(long)]
    id: Option<String>,
    /// Seed of the whole set.
    #[arg(long)]
    seed: u64,
    /// Output folder (created if missing).
    #[arg(short, long)]
    out: PathBuf,
    /// How demanding the photos are.
    #[arg(long, value_enum, default_value_t = PresetArg::Clean)]
    preset: PresetArg,
    /// Photo size, WIDTHxHEIGHT pixels.
    #[arg(long, default_value = "800x1000")]
    size: String,
    /// Photo format.
    #[arg(long, value_enum, default_value_t = FormatArg::Png)]
    format: FormatArg,
    /// Also write DIR/contact-sheet.png: every subject's front and side with the truth
    /// points dotted, for checking the set by eye.
    #[arg(long)]
    contact_sheet: bool,
}

/// Which subjects of a seed's set to make.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Subjects {
    /// Subjects 0 .. N, named `s0000` ...
    First(u64),
    /// Subject `index` alone, named `id`.
    One {
        /// Its index in the seed's set.
        index: u64,
        /// Its folder name and truth `subject`.
        id: String,
    },
}

/// Validated settings of `facefit synth`.
#[derive(Debug)]
pub struct SynthSettings {
    /// Subjects to make.
    pub subjects: Subjects,
    /// Seed.
    pub seed: u64,
    /// Output folder.
    pub out: PathBuf,
    /// Generator settings.
    pub config: SynthConfig,
    /// Whether to write the contact sheet.
    pub contact_sheet: bool,
}

/// Most subjects one run makes: 100 000 pairs is ~100 GB of PNG; a typo beyond that is
/// more likely than a wish.
const MAX_COUNT: u64 = 100_000;

/// Parses `WIDTHxHEIGHT`.
///
/// # Errors
/// [`Error::Setting`] naming the text.
pub(crate) fn parse_size(text: &str) -> Result<(u32, u32)> {
    let bad = || {
        Error::Setting(format!(
            "--size '{text}' is not WIDTHxHEIGHT (e.g. 800x1000)"
        ))
    };
    let (w, h) = text.split_once(['x', 'X']).ok_or_else(bad)?;
    let w: u32 = w.trim().parse().map_err(|_| bad())?;
    let h: u32 = h.trim().parse().map_err(|_| bad())?;
    Ok((w, h))
}

impl SynthArgs {
    /// Checks the flags before any work.
    ///
    /// # Errors
    /// [`Error::Setting`] for a count of 0 or above the limit, an index at or above it, an
    /// id with --count or one that is not a plain folder name, a malformed or out-of-range
    /// size, or an output path that is a file.
    pub fn settings(self) -> Result<SynthSettings> {
        let subjects = match (self.count, self.index) {
            (Some(count), None) => {
                if let Some(id) = &self.id {
                    return Err(Error::Setting(format!(
                        "--id {id} names one subject: give it with --index I, not --count"
                    )));
                }
                if count == 0 || count > MAX_COUNT {
                    return Err(Error::Setting(format!(
                        "--count {count} is not in 1..={MAX_COUNT}"
                    )));
                }
                Subjects::First(count)
            }
            (None, Some(index)) => {
                if index >= MAX_COUNT {
                    return Err(Error::Setting(format!(
                        "--index {index} is not in 0..{MAX_COUNT}"
                    )));
                }
                let id = match self.id {
                    Some(id) => check_id(&id)?,
                    None => crate::synth::subject_id(index),
                };
                Subjects::One { index, id }
            }
            // clap's group makes exactly one of the two present.
            _ => return Err(Error::Setting("give either --count N or --index I".into())),
        };
        let (width, height) = parse_size(&self.size)?;
        let preset = match self.preset {
            PresetArg::Clean => Preset::Clean,
            PresetArg::Hard => Preset::Hard,
        };
        let config = SynthConfig {
            width,
            height,
            format: match self.format {
                FormatArg::Png => PhotoFormat::Png,
                FormatArg::Jpg => PhotoFormat::Jpg,
            },
            ..SynthConfig::preset(preset)
        };
        config
            .validate()
            .map_err(|e| Error::Setting(format!("--size {}: {e}", self.size)))?;
        super::fit::check_out_dir(&self.out)?;
        Ok(SynthSettings {
            subjects,
            seed: self.seed,
            out: self.out,
            config,
            contact_sheet: self.contact_sheet,
        })
    }
}

/// Runs `facefit synth`.
///
/// # Errors
/// The first subject that could not be made or written, naming the file.
pub fn run(s: &SynthSettings) -> Result<()> {
    let started = std::time::Instant::now();
    let (folders, sheet) = match &s.subjects {
        Subjects::First(count) => write_set(&s.config, s.seed, *count, &s.out, s.contact_sheet)?,
        Subjects::One { index, id } => write_one(s, *index, id)?,
    };
    let seconds = started.elapsed().as_secs_f64();
    println!(
        "made {} {} subjects (seed {}) in {seconds:.1} s ({:.1} pairs/s) in {}",
        folders.len(),
        s.config.preset.name(),
        s.seed,
        folders.len() as f64 / seconds.max(f64::MIN_POSITIVE),
        s.out.display()
    );
    if let Some(sheet) = sheet {
        let path = s.out.join(CONTACT_SHEET_FILE);
        crate::io::write_png_atomic(&path, &image::DynamicImage::ImageRgb8(sheet))?;
        println!("contact sheet: {}", path.display());
    }
    Ok(())
}

/// Longest `--id`: a folder name, not a sentence.
const MAX_ID_LEN: usize = 64;

/// Checks that `id` is a plain folder name: ASCII letters, digits, `-`, `_` and `.`, not
/// starting with `.` (so never `..` or a hidden folder).
///
/// # Errors
/// [`Error::Setting`] naming the id.
fn check_id(id: &str) -> Result<String> {
    let plain = |c: char| c.is_ascii_alphanumeric() || matches!(c, '-' | '_' | '.');
    if id.is_empty() || id.len() > MAX_ID_LEN || id.starts_with('.') || !id.chars().all(plain) {
        return Err(Error::Setting(format!(
            "--id '{id}' is not a plain folder name (letters, digits, - _ ., at most {MAX_ID_LEN})"
        )));
    }
    Ok(id.to_string())
}

/// Makes subject `index` of the seed's set alone and writes it as `out/<id>`.
///
/// # Errors
/// As [`write_set`].
fn write_one(
    s: &SynthSettings,
    index: u64,
    id: &str,
) -> Result<(Vec<std::path::PathBuf>, Option<image::RgbImage>)> {
    let generic = crate::model::generic::bundled_generic()?;
    let library = ExpressionSet::bundled()?;
    let mut subject = Synthesiser::new(&generic, &library, &s.config)?.subject(s.seed, index)?;
    // The id names the folder and the truth only: the person and photos depend on
    // (seed, index) alone.
    subject.id = id.to_string();
    subject.truth.subject = id.to_string();
    crate::io::create_dir(&s.out)?;
    let folder = write_subject(&s.out, &subject)?;
    let sheet = if s.contact_sheet {
        Some(contact_sheet(&[thumbnails(&subject)?]))
    } else {
        None
    };
    Ok((vec![folder], sheet))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sizes_parse_and_malformed_ones_are_refused_by_name() {
        assert_eq!(parse_size("800x1000").unwrap(), (800, 1000));
        assert_eq!(parse_size("64X64").unwrap(), (64, 64));
        let err = parse_size("800by1000").unwrap_err().to_string();
        assert!(err.contains("800by1000"), "{err}");
        assert!(parse_size("x100").is_err());
    }

    #[test]
    fn ids_are_plain_folder_names_and_others_are_refused_by_name() {
        assert_eq!(check_id("s001").unwrap(), "s001");
        assert_eq!(check_id("demo-1_a.b").unwrap(), "demo-1_a.b");
        for bad in ["", "..", ".hidden", "a/b", "a b", "é"] {
            let err = check_id(bad).unwrap_err().to_string();
            assert!(err.contains(&format!("'{bad}'")), "{err}");
        }
        assert!(check_id(&"x".repeat(MAX_ID_LEN + 1)).is_err());
    }
}
