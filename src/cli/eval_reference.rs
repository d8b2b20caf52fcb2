//! `facefit eval --reference FILE [-o OUT]`: detection accuracy on real photos whose
//! reference lists points only (no mesh), per photo and per person; the same flags and
//! files as the synthetic evaluation, without the fit.

use super::eval::{worker_pool, EvalSettings};
use crate::error::{Error, Result};
use crate::eval::operator::{self, play_operator};
use crate::eval::real::{evaluate_photos, summarise_photos, PhotoOutcome, ReferenceReport};
use crate::eval::reference::{self, ReferencePhoto};
use crate::eval::{report, sheet, NmeStats, Timings, EVAL_FILE, REPORT_FILE, WORST_FILE};
use crate::model::generic::bundled_generic;
use rayon::prelude::*;
use std::path::Path;
use std::time::Instant;

/// Folder under OUT of the operator loop's landmark files, one folder per photo.
const OPERATOR_DIR: &str = "operator";

/// Runs the evaluation of the photos `reference` lists.
///
/// # Errors
/// The reference's refusal (one line naming the file and the entry); [`Error::Invalid`]
/// when no photo could be read; a failed write, naming the file. A photo that cannot be
/// read is recorded and counted as refused, not an error.
pub fn run(s: &EvalSettings, reference: &Path) -> Result<()> {
    let started = Instant::now();
    if reference.is_dir() {
        let (_, skipped) = crate::eval::list_subjects_with(
            reference,
            Some(&s.out),
            reference::SUBJECT_REFERENCE_FILE,
        )?;
        for d in skipped {
            eprintln!(
                "facefit: warning: {}: no reference.json, skipped",
                d.display()
            );
        }
    }
    let mut photos = reference::load(reference)?;
    if let Some(n) = s.limit {
        photos.truncate(n);
    }
    let generic = bundled_generic()?;
    crate::io::create_dir(&s.out)?;
    let pool = worker_pool(s.jobs)?;
    let jobs = pool.current_num_threads();
    let results = pool.install(|| evaluate_photos(&photos, &s.out, &generic, &s.config));
    for r in results.iter().filter(|r| r.outcome == PhotoOutcome::Failed) {
        let why = r.error.as_deref().unwrap_or_default();
        eprintln!(
            "facefit: warning: {}: not read, counted as refused: {why}",
            r.id
        );
    }
    let photo_ms = results
        .iter()
        .map(|r| (r.id.clone(), r.elapsed_ms))
        .collect();
    let mut report = summarise_photos(
        reference,
        results,
        s.config.worst,
        Timings {
            total_s: 0.0,
            jobs,
            subject_ms: photo_ms,
        },
    );
    if let Some(op) = &s.operator {
        let runs = pool.install(|| {
            photos
                .par_iter()
                .map(|p| {
                    let dir = s.out.join(OPERATOR_DIR).join(&p.out_key);
                    play_operator(p, &dir, &generic, &s.config.detect, op)
                })
                .collect()
        });
        report.operator = Some(operator::summarise(runs, op));
    }
    write_reports(s, &photos, &mut report, started)?;
    if report.photos_failed == report.photos_evaluated {
        let first = report
            .photos
            .iter()
            .find_map(|p| p.error.clone())
            .unwrap_or_default();
        return Err(Error::invalid(
            reference,
            format!(
                "none of {} photos could be read (first: {first})",
                report.photos_evaluated
            ),
        ));
    }
    print_summary(s, &report);
    Ok(())
}

/// Writes the worst photos' sheet (when there are any), eval.json with the total time
/// since `started`, and the HTML report.
///
/// # Errors
/// A failed write, naming the file.
fn write_reports(
    s: &EvalSettings,
    photos: &[ReferencePhoto],
    report: &mut ReferenceReport,
    started: Instant,
) -> Result<()> {
    let worst: Vec<&ReferencePhoto> = report
        .worst
        .iter()
        .filter_map(|id| photos.iter().find(|p| &p.id == id))
        .collect();
    let sheet = sheet::reference_sheet(&s.out, &worst)?;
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
        report::reference_html(report, sheet.is_some()).as_bytes(),
    )
}

/// One line of figures: `N unit, R refused, NME mean .. median .., failure@T F/N, AUC ..`.
fn figures(count: usize, unit: &str, refused: usize, st: &NmeStats, threshold: f64) -> String {
    let fmt = |v: Option<f64>| v.map_or("-".into(), |x| format!("{x:.4}"));
    let failed = (st.failure_rate * count as f64).round() as usize;
    format!(
        "{count} {unit}, {refused} refused, NME mean {} median {}, failure@{threshold} {failed}/{count} ({:.1}%), AUC {:.3}",
        fmt(st.nme_mean),
        fmt(st.nme_median),
        100.0 * st.failure_rate,
        st.auc
    )
}

/// The figures per view, over photos and people, the worst photos, and where the report is.
fn print_summary(s: &EvalSettings, r: &ReferenceReport) {
    let t = r.failure_threshold;
    for (v, d) in &r.detection {
        let st = NmeStats {
            nme_mean: d.nme_mean,
            nme_median: d.nme_median,
            failure_rate: d.failure_rate,
            auc: d.auc,
            ced: Vec::new(),
        };
        let spearman = d
            .confidence
            .spearman
            .map_or("-".into(), |x| format!("{x:.3}"));
        println!(
            "{v}: {}, confidence-error Spearman {spearman}",
            figures(d.count, "photos", d.refused, &st, t)
        );
        if let Some(p) = r.people.get(v) {
            println!(
                "  per person: {}",
                figures(p.count, "people", p.refused, &p.stats, t)
            );
        }
    }
    if let Some(f) = &r.facing {
        println!(
            "side facing: {} of {} read photos the reference's way",
            f.right, f.read
        );
    }
    if let Some(op) = &r.operator {
        for (v, e) in &op.views {
            let f = |x: Option<f64>| x.map_or("-".into(), |x| format!("{x:.2}"));
            println!(
                "operator {v}: {} of {} photos reach NME {} with mean {} manual points (median {}), {} need none",
                e.converged, e.photos, e.target, f(e.mean), f(e.median), e.needing_none
            );
        }
    }
    if !r.worst.is_empty() {
        println!("worst photos:");
    }
    for id in &r.worst {
        if let Some(p) = r.photos.iter().find(|p| &p.id == id) {
            let nme = p
                .record
                .score
                .nme
                .map_or_else(|| "refused".to_string(), |x| format!("{x:.4}"));
            println!("  {nme:>8}  {id}");
        }
    }
    println!(
        "evaluated {} photos of {} people ({} could not be read) in {:.1} s; wrote {}",
        r.photos_evaluated,
        r.people_evaluated,
        r.photos_failed,
        r.timings.total_s,
        s.out.join(REPORT_FILE).display()
    );
}
