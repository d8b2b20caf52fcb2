//! `facefit eval SET [-o OUT]`: detection and fit accuracy on a set with truth files;
//! `facefit eval --reference FILE [-o OUT]`: detection accuracy on real photos with
//! reference points only.

use crate::budget::{self, JobsLimit};
use crate::error::{Error, Result};
use crate::eval::{
    evaluate_all, list_subjects, report, sheet, summarise, EvalConfig, EvalReport, Timings,
    EVAL_FILE, REPORT_FILE, WORST_FILE,
};
use crate::model::generic::bundled_generic;
use clap::Args;
use std::path::PathBuf;
use std::time::Instant;

/// Most subjects the contact sheet shows: 64 is 16 rows of four, already a large image.
const MAX_WORST: usize = 64;
/// Name of the default output folder inside the set.
const DEFAULT_OUT: &str = "eval";

/// Flags of `facefit eval`.
#[derive(Debug, Args)]
#[command(
    after_help = "Example:\n  facefit synth --count 200 --seed 90210 -o sets/clean\n  facefit eval sets/clean -o sets/clean-eval\n\nReads SET/<id>/truth.json and the photos it names (the layout `facefit synth` writes),\ndetects the landmarks, scores them (NME per docs/landmarks.md, CED, AUC and failure rate\nat 0.08, confidence against error), fits the face from the detected and from the truth\npoints and measures both against the truth mesh. Writes OUT/eval.json, OUT/report.html\n(self-contained, opens offline), OUT/worst.png and OUT/<id>/landmarks.json; nothing is\nwritten into the subject folders.\n\nReal photos with reference points only (no mesh):\n  facefit eval --reference ../shared/realdev/reference.json -o out/realdev\nreads each photo the reference lists alone (front, or side for side and oblique photos),\nscores it the same way, and reports per photo and per person (the S-number in the file\nname, or the reference's 'person'); FILE may also be a folder of subject folders, each\nwith a reference.json in the landmarks format (docs/formats.md). --operator adds the\noperator effort: manual points per photo to reach 4% (fronts) / 5% (profiles)."
)]
pub struct EvalArgs {
    /// The set: a folder of subject folders, each with truth.json and its photos.
    #[arg(required_unless_present = "reference", conflicts_with = "reference")]
    set: Option<PathBuf>,
    /// Real photos instead of a synthetic set: a reference file (images[] with file, view,
    /// facing, width, height, points), or a folder of subject folders with reference.json.
    #[arg(long, value_name = "FILE")]
    reference: Option<PathBuf>,
    /// Output folder (created if missing); default SET/eval, or eval beside FILE.
    #[arg(short, long)]
    out: Option<PathBuf>,
    /// Worker threads: at most the cores x 2 without --force-jobs (default: every core).
    #[arg(long)]
    jobs: Option<usize>,
    /// Allow --jobs above the cores x 2.
    #[arg(long, requires = "jobs")]
    force_jobs: bool,
    /// Evaluate only the first N subjects (by folder name).
    #[arg(long)]
    limit: Option<usize>,
    /// Subjects on the worst-subjects contact sheet.
    #[arg(long, default_value_t = EvalConfig::default().worst)]
    worst: usize,
    /// With --reference: also play a careful operator on each photo (place the worst point
    /// at its reference as a manual point, re-detect, repeat until the NME is within 4%
    /// for fronts, 5% for profiles, or 12 points) and report the manual points per view.
    #[arg(long, requires = "reference")]
    operator: bool,
}

/// What `facefit eval` measures on.
#[derive(Debug, Clone, PartialEq)]
pub enum EvalSource {
    /// A synthetic set: subject folders with truth.json.
    Set(PathBuf),
    /// Real photos with reference points: a reference file or a folder of subjects.
    Reference(PathBuf),
}

/// Validated settings of `facefit eval`.
#[derive(Debug)]
pub struct EvalSettings {
    /// The set folder (for a reference, the reference as given).
    pub set: PathBuf,
    /// The set or the reference.
    pub source: EvalSource,
    /// Output folder.
    pub out: PathBuf,
    /// Worker threads; `None` for rayon's default (every core).
    pub jobs: Option<usize>,
    /// Subjects to evaluate at most.
    pub limit: Option<usize>,
    /// Evaluation tunables.
    pub config: EvalConfig,
    /// The operator loop's settings, when `--operator` asked for it.
    pub operator: Option<crate::eval::operator::OperatorConfig>,
}

impl EvalArgs {
    /// Checks the flags before any work.
    ///
    /// # Errors
    /// [`Error::Setting`] when SET is not a folder, OUT is a file, or --jobs, --limit or
    /// --worst is out of range.
    pub fn settings(self) -> Result<EvalSettings> {
        let source = match (self.set, self.reference) {
            (_, Some(r)) if !r.exists() => {
                return Err(Error::Setting(format!(
                    "--reference {}: no such file or folder",
                    r.display()
                )))
            }
            (_, Some(r)) => EvalSource::Reference(r),
            (Some(set), None) if set.is_dir() => EvalSource::Set(set),
            (Some(set), None) => {
                return Err(Error::Setting(format!(
                "{}: the set is not a folder (give a folder of subject folders with truth.json)",
                set.display()
            )))
            }
            (None, None) => {
                return Err(Error::Setting(
                    "give a set folder or --reference FILE".into(),
                ))
            }
        };
        if let Some(j) = self.jobs {
            let limit = if self.force_jobs {
                JobsLimit::Forced
            } else {
                JobsLimit::Cores
            };
            budget::check_jobs(j, limit)?;
        }
        if self.limit == Some(0) {
            return Err(Error::Setting("--limit 0: nothing to evaluate".into()));
        }
        if self.worst > MAX_WORST {
            return Err(Error::Setting(format!(
                "--worst {} is not in 0..={MAX_WORST}",
                self.worst
            )));
        }
        let set = match &source {
            EvalSource::Set(p) | EvalSource::Reference(p) => p.clone(),
        };
        let out = self.out.unwrap_or_else(|| default_out(&source));
        super::fit::check_out_dir(&out)?;
        Ok(EvalSettings {
            set,
            source,
            out,
            jobs: self.jobs,
            limit: self.limit,
            config: EvalConfig {
                worst: self.worst,
                ..EvalConfig::default()
            },
            operator: self
                .operator
                .then(crate::eval::operator::OperatorConfig::default),
        })
    }
}

/// The default output folder: `SET/eval`, or `eval` beside the reference file (inside a
/// reference folder).
fn default_out(source: &EvalSource) -> PathBuf {
    match source {
        EvalSource::Set(set) => set.join(DEFAULT_OUT),
        EvalSource::Reference(r) if r.is_dir() => r.join(DEFAULT_OUT),
        EvalSource::Reference(r) => r
            .parent()
            .unwrap_or(std::path::Path::new("."))
            .join(DEFAULT_OUT),
    }
}

/// Runs `facefit eval`.
///
/// # Errors
/// [`Error::Invalid`] when no subject folder has a truth file; a failed write, naming
/// the file. A subject that cannot be evaluated is recorded in eval.json, not an error.
pub fn run(s: &EvalSettings) -> Result<()> {
    if let EvalSource::Reference(r) = &s.source {
        return super::eval_reference::run(s, r);
    }
    let started = Instant::now();
    let (subjects, skipped) = subjects_to_evaluate(s)?;
    let generic = bundled_generic()?;
    crate::io::create_dir(&s.out)?;
    let pool = worker_pool(s.jobs)?;
    let jobs = pool.current_num_threads();
    let results = pool.install(|| evaluate_all(&subjects, &s.out, &generic, &s.config));
    for r in &results {
        if let Some(e) = &r.error {
            eprintln!("facefit: warning: {}: not evaluated: {e}", r.id);
        }
    }
    let subject_ms = results
        .iter()
        .map(|r| (r.id.clone(), r.elapsed_ms))
        .collect();
    let mut report = summarise(
        &s.set,
        results,
        &skipped,
        s.config.worst,
        Timings {
            total_s: 0.0,
            jobs,
            subject_ms,
        },
    );
    write_reports(s, &mut report, started)?;
    if report.subjects_failed == report.subjects_evaluated {
        let first = report
            .subjects
            .iter()
            .find_map(|r| r.error.clone())
            .unwrap_or_default();
        return Err(Error::invalid(
            &s.set,
            format!(
                "none of {} subjects could be evaluated (first: {first})",
                report.subjects_evaluated
            ),
        ));
    }
    print_summary(s, &report);
    Ok(())
}

/// The subject folders to evaluate (at most `--limit`) and those skipped for want of a
/// truth file, each of which is warned about.
///
/// # Errors
/// [`Error::Invalid`] when no subject folder has a truth file.
fn subjects_to_evaluate(s: &EvalSettings) -> Result<(Vec<PathBuf>, Vec<PathBuf>)> {
    let (mut subjects, skipped) = list_subjects(&s.set, Some(&s.out))?;
    for d in &skipped {
        eprintln!("facefit: warning: {}: no truth.json, skipped", d.display());
    }
    if subjects.is_empty() {
        return Err(Error::invalid(
            &s.set,
            "no subject folder has a truth.json (expected SET/<id>/truth.json, as facefit synth writes)",
        ));
    }
    if let Some(n) = s.limit {
        subjects.truncate(n);
    }
    Ok((subjects, skipped))
}

/// The worker threads of `--jobs` (rayon's default, one per core, without it).
///
/// # Errors
/// [`Error::Setting`] when the threads cannot be started.
pub(super) fn worker_pool(jobs: Option<usize>) -> Result<rayon::ThreadPool> {
    let mut builder = rayon::ThreadPoolBuilder::new();
    if let Some(j) = jobs {
        builder = builder.num_threads(j);
    }
    builder
        .build()
        .map_err(|e| Error::Setting(format!("--jobs: cannot start the worker threads: {e}")))
}

/// Writes the worst-cases sheet (when there are any), then eval.json with the total time
/// since `started`, then the HTML report.
///
/// # Errors
/// A failed write, naming the file.
fn write_reports(s: &EvalSettings, report: &mut EvalReport, started: Instant) -> Result<()> {
    let sheet = sheet::worst_sheet(&s.set, &s.out, &report.worst)?;
    if let Some(img) = &sheet {
        crate::io::write_png_atomic(
            &s.out.join(WORST_FILE),
            &image::DynamicImage::ImageRgb8(img.clone()),
        )?;
    }
    report.timings.total_s = started.elapsed().as_secs_f64();
    crate::io::write_json_atomic(&s.out.join(EVAL_FILE), &*report)?;
    crate::io::write_atomic(
        &s.out.join(REPORT_FILE),
        report::html(report, sheet.is_some()).as_bytes(),
    )
}

/// The detection and fit figures and where the report is, on stdout.
fn print_summary(s: &EvalSettings, report: &EvalReport) {
    for (v, d) in &report.detection {
        println!(
            "{v}: {} subject-views, {} refused, NME mean {} median {}, failure@{} {:.1}%, AUC {:.3}",
            d.count,
            d.refused,
            d.nme_mean.map_or("-".into(), |x| format!("{x:.4}")),
            d.nme_median.map_or("-".into(), |x| format!("{x:.4}")),
            report.failure_threshold,
            100.0 * d.failure_rate,
            d.auc
        );
    }
    for (label, f) in [("detected", &report.fit.auto), ("truth", &report.fit.truth)] {
        match f.facemask {
            Some(m) => println!(
                "fit from {label} points: {} measured, {} failed, facemask RMSE {:.2} mm, median {:.2}, max {:.2}",
                f.measured, f.failed, m.rmse_mm, m.median_mm, m.max_mm
            ),
            None => println!("fit from {label} points: none measured ({} failed)", f.failed),
        }
    }
    println!(
        "evaluated {} subjects ({} failed) in {:.1} s; wrote {}",
        report.subjects_evaluated,
        report.subjects_failed,
        report.timings.total_s,
        s.out.join(REPORT_FILE).display()
    );
}

#[cfg(test)]
mod tests {
    use super::*;

    fn args(set: PathBuf) -> EvalArgs {
        EvalArgs {
            set: Some(set),
            reference: None,
            out: None,
            jobs: None,
            force_jobs: false,
            limit: None,
            worst: EvalConfig::default().worst,
            operator: false,
        }
    }

    #[test]
    fn out_defaults_to_an_eval_folder_inside_the_set() {
        let dir = tempfile::tempdir().unwrap();
        let s = args(dir.path().to_path_buf()).settings().unwrap();
        assert_eq!(s.out, dir.path().join(DEFAULT_OUT));
    }

    #[test]
    fn out_of_range_flags_are_refused_naming_the_flag_and_value() {
        let dir = tempfile::tempdir().unwrap();
        let set = dir.path().to_path_buf();
        for (a, needle) in [
            (
                EvalArgs {
                    jobs: Some(0),
                    ..args(set.clone())
                },
                "--jobs 0",
            ),
            (
                EvalArgs {
                    jobs: Some(100_000),
                    ..args(set.clone())
                },
                "add --force-jobs",
            ),
            (
                EvalArgs {
                    limit: Some(0),
                    ..args(set.clone())
                },
                "--limit 0",
            ),
            (
                EvalArgs {
                    worst: MAX_WORST + 1,
                    ..args(set.clone())
                },
                "--worst 65",
            ),
        ] {
            let e = a.settings().unwrap_err();
            assert!(matches!(e, Error::Setting(_)), "{e}");
            assert!(e.to_string().contains(needle), "{e}");
        }
    }
}
