//! `facefit batch`: a whole photo set, subject by subject, in parallel, resumable, and
//! splittable over the machines of a job array.
//!
//! Each subject goes through the same steps as `facefit detect` then `facefit fit` (the
//! operator's manual points kept), into `OUT/<id>/`; one subject's failure is recorded with
//! its reason and never stops the others. Subjects run on a rayon pool of `jobs` threads,
//! built per run, so a library caller (the benchmark) gets exactly the parallelism asked
//! for. Resuming rests on two things: every file is written atomically, and a subject's
//! completion marker ([`run::MARKER_FILE`]) is written after its outputs, recording the
//! hash of its inputs (see [`run`]). Summaries are in [`summary`]; discovery, hashing and
//! sharding in [`plan`].

pub mod lock;
pub mod plan;
pub mod run;
pub mod summary;

use crate::anim::expression::ExpressionSet;
use crate::detect::DetectConfig;
use crate::error::{Error, Result};
use crate::model::generic::bundled_generic;
use crate::pipeline::FitOptions;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use plan::Shard;
use rayon::prelude::*;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use summary::{ShardInfo, Status, Summary};

/// Which subjects a run redoes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Redo {
    /// Only those not yet processed or whose inputs, landmark edits or settings changed,
    /// and failures from an I/O error (a full disk); other failures are final until their
    /// inputs change (fix the photo, add an operator's landmark file).
    #[default]
    Changed,
    /// Every subject (`--force`).
    All,
}

/// Whether the progress bar is drawn.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Progress {
    /// On stderr when it is a terminal; nothing when it is a file or a pipe (a job log).
    #[default]
    Auto,
    /// Never (library callers, benchmarks).
    Hidden,
}

/// Detector confidence below which a point is listed for the operator to look at: points
/// under it are typically beyond the 0.08 NME that counts as a failure, points above it not.
pub const DEFAULT_REVIEW_BELOW: f64 = 0.4;

/// Every tunable of a batch.
#[derive(Clone, Debug, PartialEq)]
pub struct BatchConfig {
    /// Subjects processed at once (threads of the pool); at least 1.
    pub jobs: usize,
    /// This run's share of the set.
    pub shard: Shard,
    /// Which subjects are redone.
    pub redo: Redo,
    /// The detector's tunables.
    pub detect: DetectConfig,
    /// The fitter's and texture's tunables.
    pub fit: FitOptions,
    /// Confidence under which a point is listed in `review`.
    pub review_below: f64,
    /// The progress bar.
    pub progress: Progress,
}

impl Default for BatchConfig {
    /// All cores, the whole set, only what changed, default detection and fit.
    fn default() -> Self {
        BatchConfig {
            jobs: std::thread::available_parallelism().map_or(1, usize::from),
            shard: Shard::default(),
            redo: Redo::Changed,
            detect: DetectConfig::default(),
            fit: FitOptions::default(),
            review_below: DEFAULT_REVIEW_BELOW,
            progress: Progress::Auto,
        }
    }
}

impl BatchConfig {
    /// A fingerprint of everything that shapes a subject's outputs (the version, the
    /// detector, fitter and texture settings, the review threshold): a subject done under
    /// other settings is not up to date. Jobs, shard and progress do not change outputs.
    pub fn fingerprint(&self) -> String {
        let text = format!(
            "{} {:?} {:?} {}",
            env!("CARGO_PKG_VERSION"),
            self.detect,
            self.fit,
            self.review_below
        );
        let mut h = crate::landmarks::file::sha256_hex(text.as_bytes());
        h.truncate(FINGERPRINT_DIGITS);
        h
    }
}

/// Hex digits kept of the settings fingerprint: 64 bits tell settings apart.
const FINGERPRINT_DIGITS: usize = 16;

/// The end of a run.
#[derive(Clone, Debug)]
pub struct BatchOutcome {
    /// What happened to each subject.
    pub summary: Summary,
    /// Where the summary's JSON went.
    pub summary_path: PathBuf,
}

fn progress_bar(len: u64, progress: Progress) -> ProgressBar {
    let target = match progress {
        // indicatif's stderr target draws nothing when stderr is not a terminal.
        Progress::Auto => ProgressDrawTarget::stderr(),
        Progress::Hidden => ProgressDrawTarget::hidden(),
    };
    let bar = ProgressBar::with_draw_target(Some(len), target);
    if let Ok(style) = ProgressStyle::with_template(
        "{bar:30} {pos}/{len} subjects, {msg} [{elapsed_precise}, ETA {eta}]",
    ) {
        bar.set_style(style);
    }
    bar
}

/// Runs a batch over the photo set `input` into `out`: discovers the subjects, keeps this
/// shard's, processes them on `config.jobs` threads, and writes the summary (JSON and CSV).
///
/// # Errors
/// Only what stops the whole run: the set cannot be listed, the bundled models do not
/// load, `out` cannot be created, the pool cannot start, the summary cannot be written.
/// A subject's own failure is a record in the summary, never an error here.
pub fn run_batch(input: &Path, out: &Path, config: &BatchConfig) -> Result<BatchOutcome> {
    let subjects: Vec<_> = plan::discover(input)?
        .into_iter()
        .filter(|s| config.shard.contains(&s.id))
        .collect();
    let generic = bundled_generic()?;
    let expressions = ExpressionSet::bundled()?;
    crate::io::create_dir(out)?;
    let (lock, taken) = lock::BatchLock::take(out, &lock::lock_name(&config.shard))?;
    if let lock::Taken::Stale(pid) = taken {
        eprintln!(
            "facefit: warning: {}: took over the lock of pid {pid}, which no longer holds it (a killed batch)",
            lock.path().display()
        );
    }
    let shared = run::Shared {
        generic: &generic,
        expressions: &expressions,
        config,
    };
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(config.jobs.max(1))
        .build()
        .map_err(|e| {
            Error::Setting(format!(
                "--jobs {}: cannot start the threads: {e}",
                config.jobs
            ))
        })?;
    // Subjects are the unit of parallelism: OpenCV's own worker pool inside each cascade
    // search would compete with the `jobs` threads for the same cores (and make `--jobs 1`
    // use more than one), so OpenCV runs single-threaded for the batch and is restored after.
    let opencv_threads = opencv::core::get_num_threads().ok();
    if opencv_threads.is_some() {
        // A refusal only costs speed, never correctness.
        opencv::core::set_num_threads(1).ok();
    }
    let bar = progress_bar(subjects.len() as u64, config.progress);
    let failed = AtomicUsize::new(0);
    bar.set_message("0 failed");
    let records: Vec<_> = pool.install(|| {
        subjects
            .par_iter()
            .map(|s| {
                let r = run::process(s, out, &shared);
                if r.status == Status::Failed {
                    let n = failed.fetch_add(1, Ordering::Relaxed) + 1;
                    bar.set_message(format!("{n} failed"));
                    // One line per failure, also in a job log where the bar is hidden.
                    bar.suspend(|| {
                        eprintln!(
                            "facefit: {} failed: {}",
                            r.subject,
                            r.reason.as_deref().unwrap_or("")
                        );
                    });
                }
                bar.inc(1);
                r
            })
            .collect()
    });
    bar.finish_and_clear();
    if let Some(n) = opencv_threads {
        opencv::core::set_num_threads(n).ok();
    }
    let shard = (!config.shard.is_whole()).then_some(ShardInfo {
        index: config.shard.index,
        count: config.shard.count,
    });
    let summary = Summary::new(input, shard, records);
    let summary_path = summary::write_summary(out, &summary)?;
    Ok(BatchOutcome {
        summary,
        summary_path,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_settings_fingerprint_follows_what_shapes_outputs_and_not_parallelism() {
        let base = BatchConfig::default();
        let more_jobs = BatchConfig {
            jobs: base.jobs + 3,
            shard: Shard { index: 1, count: 2 },
            redo: Redo::All,
            progress: Progress::Hidden,
            ..base.clone()
        };
        assert_eq!(base.fingerprint(), more_jobs.fingerprint());
        let mut texture = base.clone();
        texture.fit.texture.size /= 2;
        assert_ne!(base.fingerprint(), texture.fingerprint());
        let mut threshold = base.clone();
        threshold.review_below = 0.2;
        assert_ne!(base.fingerprint(), threshold.fingerprint());
    }
}
