//! `facefit synth --count N --seed S -o DIR`: synthetic photo pairs with exact truth.

use crate::error::{Error, Result};
use crate::synth::{write_set, PhotoFormat, Preset, SynthConfig, CONTACT_SHEET_FILE};
use clap::{Args, ValueEnum};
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
    after_help = "Example:\n  facefit synth --count 200 --seed 1 -o sets/clean\n  facefit synth --count 50 --seed 7 --preset hard --size 1024x1280 --format jpg -o sets/hard --contact-sheet\n\nWrites DIR/s0000/front.png, side.png and truth.json (a landmarks.json with source\n\"truth\", plus the exact mesh, both cameras and every sampled parameter), one folder per\nsubject, the photo-set layout `facefit batch` reads. Subject i depends only on the seed\nand i, so a larger --count only adds subjects."
)]
pub struct SynthArgs {
    /// Number of subjects.
    #[arg(long)]
    count: u64,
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

/// Validated settings of `facefit synth`.
#[derive(Debug)]
pub struct SynthSettings {
    /// Subjects to make.
    pub count: u64,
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
    /// [`Error::Setting`] for a count of 0 or above the limit, a malformed or out-of-range
    /// size, or an output path that is a file.
    pub fn settings(self) -> Result<SynthSettings> {
        if self.count == 0 || self.count > MAX_COUNT {
            return Err(Error::Setting(format!(
                "--count {} is not in 1..={MAX_COUNT}",
                self.count
            )));
        }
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
            count: self.count,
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
    let (folders, sheet) = write_set(&s.config, s.seed, s.count, &s.out, s.contact_sheet)?;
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
}
