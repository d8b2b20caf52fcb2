//! `facefit batch IN -o OUT [--jobs N] [--shard K/N] [--force]` and
//! `facefit batch --merge OUT`.

use crate::batch::plan::Shard;
use crate::batch::summary::{merge, Summary};
use crate::batch::{run_batch, BatchConfig, Redo};
use crate::budget::{self, JobsLimit};
use crate::error::{Error, Result};
use clap::Args;
use std::path::{Path, PathBuf};

/// Flags of `facefit batch`.
#[derive(Debug, Args)]
#[command(
    after_help = "Examples:\n  facefit batch photos -o out\n  facefit batch photos -o out --jobs 2 --texture-size 512\n  facefit batch photos -o out --shard 0/4     # one of 4 machines (K counts from 0)\n  facefit batch --merge out                 # join the 4 shards' summaries\n\nIN holds one folder per subject (front.*, side.*, optionally an operator's landmarks.json);\nOUT/<id>/ gets that subject's landmarks.json and fit outputs, OUT/summary.json and .csv the\noutcome of every subject. A second run redoes only subjects whose inputs, landmark edits or\nsettings changed (failures too: a fixed photo is retried, an unchanged one is not). Exit 0 when all are fitted, 3 when some failed."
)]
pub struct BatchArgs {
    /// The photo set: one folder per subject.
    #[arg(required_unless_present = "merge")]
    input: Option<PathBuf>,
    /// Output folder (created if missing); must not be inside IN.
    #[arg(short, long, required_unless_present = "merge")]
    out: Option<PathBuf>,
    /// Subjects processed at once: at most the cores x 2 (without --force-jobs), and as
    /// many as the memory budget holds at the texture size (default: one per core, fewer
    /// when memory is short).
    #[arg(long)]
    jobs: Option<usize>,
    /// Allow --jobs above the cores x 2.
    #[arg(long, requires = "jobs")]
    force_jobs: bool,
    /// Take only share K of N (K from 0 to N-1), chosen by a hash of the subject id.
    #[arg(long, value_name = "K/N")]
    shard: Option<String>,
    /// Redo every subject, even those up to date.
    #[arg(long)]
    force: bool,
    /// Texture atlas size in texels (width = height), 64 to 8192; jobs x the fit's
    /// estimated memory (about 150 bytes a texel) must stay within the budget, half the
    /// machine's memory (FACEFIT_MEMORY_BUDGET, bytes, changes it).
    #[arg(long, default_value_t = 1024)]
    texture_size: u32,
    /// Detector points with a confidence below this are listed for review.
    #[arg(long, default_value_t = crate::batch::DEFAULT_REVIEW_BELOW)]
    review_below: f64,
    /// Join the shard summaries in this folder into summary.json and summary.csv.
    #[arg(long, value_name = "OUT", conflicts_with_all = ["input", "out", "jobs", "shard", "force"])]
    merge: Option<PathBuf>,
}

/// Validated settings of `facefit batch`.
#[derive(Debug)]
pub enum BatchSettings {
    /// Process a photo set.
    Run {
        /// The photo set.
        input: PathBuf,
        /// The output folder.
        out: PathBuf,
        /// Everything else (boxed: it carries the detector's and fitter's configs).
        config: Box<BatchConfig>,
    },
    /// Join shard summaries.
    Merge {
        /// The shared output folder.
        out: PathBuf,
    },
}

/// `p` made absolute with symbolic links resolved, also when it does not exist yet: the
/// nearest existing ancestor is resolved and the rest appended, so IN and OUT compare alike.
fn absolute(p: &Path) -> PathBuf {
    let full = std::path::absolute(p).unwrap_or_else(|_| p.to_path_buf());
    let mut rest = Vec::new();
    let mut base = full.as_path();
    loop {
        if let Ok(real) = std::fs::canonicalize(base) {
            return rest.iter().rev().fold(real, |acc, c| acc.join(c));
        }
        match (base.parent(), base.file_name()) {
            (Some(parent), Some(name)) => {
                rest.push(name.to_owned());
                base = parent;
            }
            _ => return full,
        }
    }
}

impl BatchArgs {
    /// Checks the flags before any work.
    ///
    /// # Errors
    /// [`Error::Setting`] when IN is not a folder, OUT is a file or inside IN, `--jobs` is
    /// 0 or above the cores x 2 unless forced, jobs x texture memory is above the budget,
    /// `--shard` is not K/N with 0 <= K < N, the texture size or review threshold is out
    /// of range, or the merge folder is not a folder.
    pub fn settings(self) -> Result<BatchSettings> {
        if let Some(out) = self.merge {
            if !out.is_dir() {
                return Err(Error::Setting(format!(
                    "--merge {}: is not a folder",
                    out.display()
                )));
            }
            return Ok(BatchSettings::Merge { out });
        }
        let (Some(input), Some(out)) = (self.input, self.out) else {
            return Err(Error::Setting("give IN and -o OUT, or --merge OUT".into()));
        };
        if !input.is_dir() {
            return Err(Error::Setting(format!(
                "{}: is not a folder (give the photo set: one folder per subject)",
                input.display()
            )));
        }
        super::fit::check_out_dir(&out)?;
        let (abs_in, abs_out) = (absolute(&input), absolute(&out));
        if abs_out.starts_with(&abs_in) {
            return Err(Error::Setting(format!(
                "-o {}: is inside the photo set {}; batch never writes into IN, give a folder outside it",
                out.display(),
                input.display()
            )));
        }
        let mut config = BatchConfig::default();
        config.fit.texture.size = super::fit::checked_texture_size(self.texture_size)?;
        config.jobs = match self.jobs {
            Some(jobs) => {
                let limit = if self.force_jobs {
                    JobsLimit::Forced
                } else {
                    JobsLimit::Cores
                };
                budget::check_jobs(jobs, limit)?
            }
            None => budget::default_jobs(config.fit.texture.size)?,
        };
        budget::check_memory(config.fit.texture.size, config.jobs)?;
        if let Some(s) = &self.shard {
            config.shard = Shard::parse(s)?;
        }
        if self.force {
            config.redo = Redo::All;
        }
        if !(0.0..=1.0).contains(&self.review_below) {
            return Err(Error::Setting(format!(
                "--review-below {}: give a confidence in [0, 1]",
                self.review_below
            )));
        }
        config.review_below = self.review_below;
        Ok(BatchSettings::Run {
            input,
            out,
            config: Box::new(config),
        })
    }
}

fn counts_line(s: &Summary, json: &Path) -> String {
    format!(
        "{} done, {} skipped, {} failed; summary in {}",
        s.counts.done,
        s.counts.skipped,
        s.counts.failed,
        json.display()
    )
}

/// Runs `facefit batch` and returns the exit code: [`super::EXIT_OK`] when every subject
/// is fitted, [`super::EXIT_BATCH_PARTIAL`] when some failed.
///
/// # Errors
/// What stops the whole run (see [`run_batch`] and [`merge`]).
pub fn run(s: &BatchSettings) -> Result<i32> {
    let (summary, json) = match s {
        BatchSettings::Run { input, out, config } => {
            let started = std::time::Instant::now();
            let outcome = run_batch(input, out, config)?;
            let secs = started.elapsed().as_secs_f64();
            let shard = if config.shard.is_whole() {
                String::new()
            } else {
                format!(" (shard {})", config.shard)
            };
            println!(
                "{} subjects{shard} in {secs:.1} s with {} jobs",
                outcome.summary.counts.total, config.jobs
            );
            (outcome.summary, outcome.summary_path)
        }
        BatchSettings::Merge { out } => {
            let summary = merge(out)?;
            (summary, out.join(crate::batch::summary::SUMMARY_JSON))
        }
    };
    println!("{}", counts_line(&summary, &json));
    Ok(if summary.counts.failed > 0 {
        super::EXIT_BATCH_PARTIAL
    } else {
        super::EXIT_OK
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_path_that_does_not_exist_yet_resolves_through_its_existing_ancestor() {
        let dir = tempfile::tempdir().unwrap();
        let real = std::fs::canonicalize(dir.path()).unwrap();
        let p = absolute(&dir.path().join("a/b"));
        assert_eq!(p, real.join("a").join("b"));
        assert!(p.starts_with(absolute(dir.path())));
    }
}
