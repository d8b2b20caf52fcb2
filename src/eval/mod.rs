//! Accuracy evaluation (`facefit eval SET`) on a photo set whose subjects carry a truth
//! file (`truth.json`, as `facefit synth` writes): detection scored per view and per point
//! against the truth points ([`metrics`]), and the fitted face scored against the truth
//! mesh ([`mesh`]) twice, once fitted from the detector's points and once from the truth
//! points, so the detector's share of the final error shows beside the fitter's own.
//!
//! Every subject is evaluated on its own (in parallel); one that cannot be evaluated is
//! recorded with its reason and the others go on. Nothing is written into the set: the
//! detected landmarks go to `OUT/<id>/landmarks.json`, the summary to `OUT/eval.json`, the
//! report to `OUT/report.html` ([`report`]) and the worst subjects' overlays to
//! `OUT/worst.png` ([`sheet`]). The same set gives the same files except for the timings.

pub mod mesh;
pub mod metrics;
pub mod operator;
pub mod real;
pub mod reference;
pub mod report;
pub mod sheet;

use crate::detect::{detect_images, DetectConfig};
use crate::error::{Error, Result};
use crate::fit::{fit, FitConfig};
use crate::geometry::View;
use crate::landmarks::file::LandmarkFile;
use crate::landmarks::scheme::LandmarkId;
use crate::model::FaceModel;
use crate::photo::{LoadedPhoto, SubjectPhotos};
use crate::pipeline::input_from_landmarks;
use crate::synth::TRUTH_FILE;
use mesh::{mesh_accuracy, MeshAccuracy};
use metrics::{PointError, ViewScore};
use nalgebra::Vector3;
use rayon::prelude::*;
use serde::Serialize;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// The detected landmarks' file name in `OUT/<id>/`.
pub const DETECTED_FILE: &str = "landmarks.json";
/// The summary's file name in `OUT`.
pub const EVAL_FILE: &str = "eval.json";
/// The report's file name in `OUT`.
pub const REPORT_FILE: &str = "report.html";
/// The worst subjects' contact sheet in `OUT`.
pub const WORST_FILE: &str = "worst.png";
/// `eval.json`'s format name.
pub const EVAL_FORMAT: &str = "facefit-eval";
/// `eval.json`'s format version.
pub const EVAL_VERSION: u32 = 1;

/// Every tunable of an evaluation.
#[derive(Clone, Debug, PartialEq)]
pub struct EvalConfig {
    /// The detector's settings (its defaults: the evaluation measures what users get).
    pub detect: DetectConfig,
    /// The fitter's settings (its defaults, for the same reason).
    pub fit: FitConfig,
    /// Subjects shown on the worst-subjects contact sheet: 8 fill two rows of four, enough
    /// to see a pattern in the failures without a sheet too large to open.
    pub worst: usize,
}

impl Default for EvalConfig {
    fn default() -> Self {
        Self {
            detect: DetectConfig::default(),
            fit: FitConfig::default(),
            worst: 8,
        }
    }
}

/// The subject folders of a set: sorted by name, those with a truth file and those without.
///
/// # Errors
/// [`Error::Io`] when the set folder cannot be listed.
pub fn list_subjects(set: &Path, skip: Option<&Path>) -> Result<(Vec<PathBuf>, Vec<PathBuf>)> {
    list_subjects_with(set, skip, TRUTH_FILE)
}

/// As [`list_subjects`], with `marker` the file a subject folder must hold.
///
/// # Errors
/// [`Error::Io`] when the set folder cannot be listed.
pub fn list_subjects_with(
    set: &Path,
    skip: Option<&Path>,
    marker: &str,
) -> Result<(Vec<PathBuf>, Vec<PathBuf>)> {
    let entries = std::fs::read_dir(set).map_err(|e| Error::io(set, e))?;
    let skip = skip.and_then(|s| std::fs::canonicalize(s).ok());
    let mut dirs: Vec<PathBuf> = Vec::new();
    for e in entries {
        let e = e.map_err(|err| Error::io(set, err))?;
        let p = e.path();
        if !p.is_dir() {
            continue;
        }
        if skip.is_some() && std::fs::canonicalize(&p).ok() == skip {
            continue;
        }
        dirs.push(p);
    }
    dirs.sort();
    Ok(dirs.into_iter().partition(|d| d.join(marker).is_file()))
}

/// Fit accuracy, or why there is none.
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum FitOutcome {
    /// The fit ran and was measured.
    Measured(MeshAccuracy),
    /// The fit (or its input) failed: the reason.
    Failed(String),
}

/// One view of one subject.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ViewRecord {
    /// Whether the detector refused the view (no face found).
    pub refused: bool,
    /// The score (NME `None` when refused).
    #[serde(flatten)]
    pub score: ViewScore,
}

/// One subject's evaluation.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SubjectEval {
    /// The subject folder's name.
    pub id: String,
    /// Why the subject could not be evaluated (then nothing else is filled in).
    pub error: Option<String>,
    /// Per view with truth points.
    pub views: BTreeMap<View, ViewRecord>,
    /// Fit accuracy from the detected points (`None` when detection refused both views).
    pub fit_auto: Option<FitOutcome>,
    /// Fit accuracy from the truth points.
    pub fit_truth: Option<FitOutcome>,
    /// The detector's warnings.
    pub warnings: Vec<String>,
    /// Wall-clock milliseconds (not part of the deterministic output).
    #[serde(skip)]
    pub elapsed_ms: f64,
}

impl SubjectEval {
    fn failed(id: &str, e: &Error) -> Self {
        SubjectEval {
            id: id.to_string(),
            error: Some(e.to_string()),
            views: BTreeMap::new(),
            fit_auto: None,
            fit_truth: None,
            warnings: Vec::new(),
            elapsed_ms: 0.0,
        }
    }

    /// The view's NME with a refusal as infinity; `None` when the view has no truth.
    pub fn nme(&self, view: View) -> Option<f64> {
        self.views
            .get(&view)
            .map(|r| metrics::nme_or_infinity(r.score.nme))
    }

    /// Front plus side NME, refusals infinite: the worst-subject ranking key.
    pub fn badness(&self) -> f64 {
        View::ALL.iter().filter_map(|v| self.nme(*v)).sum()
    }
}

/// The truth mesh of a truth file: `mesh.vertices`, checked against `model`'s topology.
/// A mesh made before the lips were split (the model's vertices less the lower lip's
/// seam twins, which come last) gets each twin at its upper vertex, where a closed mouth
/// has it, so older synthetic sets still compare.
///
/// # Errors
/// [`Error::Invalid`] naming the file when the mesh is missing, malformed or of another
/// vertex count.
pub fn truth_mesh(
    truth: &LandmarkFile,
    path: &Path,
    model: &FaceModel,
) -> Result<Vec<Vector3<f64>>> {
    let vertices = model.vertices.len();
    let unsplit = vertices.saturating_sub(model.rig.lip_seam.len());
    let mut mesh = truth_vertices(truth, path, &[vertices, unsplit])?;
    if mesh.len() == unsplit && unsplit < vertices {
        let mut twins: Vec<_> = model
            .rig
            .lip_seam
            .iter()
            .map(|[u, l]| (*l as usize, *u as usize))
            .collect();
        twins.sort_unstable();
        if twins
            .iter()
            .enumerate()
            .any(|(k, (l, u))| *l != unsplit + k || *u >= unsplit)
        {
            return Err(Error::invalid(
                path,
                format!("mesh.vertices has {unsplit} vertices, the model has {vertices}"),
            ));
        }
        for (_, u) in twins {
            mesh.push(mesh[u]);
        }
    }
    Ok(mesh)
}

/// `mesh.vertices` of a truth file, of one of the `counts` allowed.
fn truth_vertices(
    truth: &LandmarkFile,
    path: &Path,
    counts: &[usize],
) -> Result<Vec<Vector3<f64>>> {
    let vertices = counts.first().copied().unwrap_or(0);
    let bad = |m: String| Error::invalid(path, m);
    let list = truth
        .extra()
        .get("mesh")
        .and_then(|m| m.get("vertices"))
        .and_then(|v| v.as_array())
        .ok_or_else(|| bad("no mesh.vertices: not a truth file with a mesh".into()))?;
    if !counts.contains(&list.len()) {
        return Err(bad(format!(
            "mesh.vertices has {} vertices, the model has {vertices}",
            list.len()
        )));
    }
    list.iter()
        .enumerate()
        .map(|(i, v)| {
            let c: Option<Vec<f64>> = v
                .as_array()
                .map(|a| a.iter().filter_map(|x| x.as_f64()).collect());
            match c.as_deref() {
                Some([x, y, z]) if x.is_finite() && y.is_finite() && z.is_finite() => {
                    Ok(Vector3::new(*x, *y, *z))
                }
                _ => Err(bad(format!(
                    "mesh.vertices[{i}] is not three finite numbers"
                ))),
            }
        })
        .collect()
}

/// Runs detection on the subject's photos. With two photos, [`detect_images`] keeps the
/// view that shows a face when the other does not (that view is then scored as refused);
/// `None` when no photo shows a face, or there is no photo.
fn detect_with_refusals(
    photos: &SubjectPhotos,
    out_file: &Path,
    id: &str,
    generic: &FaceModel,
    cfg: &DetectConfig,
) -> Result<(Option<LandmarkFile>, Vec<String>)> {
    if photos.front.is_none() && photos.side.is_none() {
        return Ok((None, Vec::new()));
    }
    match detect_images(photos, out_file, id, generic, cfg) {
        Ok(o) => {
            let mut warnings = o.warnings;
            if let Some(photo) = o.no_face {
                warnings.push(format!("no face found in {}", photo.display()));
            }
            Ok((Some(o.file), warnings))
        }
        // detect_images refuses only when no given photo shows a face.
        Err(Error::NoFace(_)) => Ok((None, Vec::new())),
        Err(e) => Err(e),
    }
}

fn measure(
    generic: &FaceModel,
    file: &LandmarkFile,
    truth: &[Vector3<f64>],
    cfg: &FitConfig,
) -> FitOutcome {
    match fit(generic, &input_from_landmarks(file), cfg) {
        Ok(f) => match mesh_accuracy(&f.model.positions(), truth, &generic.regions) {
            Some(a) => FitOutcome::Measured(a),
            None => FitOutcome::Failed("the fitted mesh cannot be aligned with the truth".into()),
        },
        Err(e) => FitOutcome::Failed(e.to_string()),
    }
}

/// Each photo of the truth read once, its bytes checked against the truth's size and hash
/// (as `LandmarkFile::check_images` does), to be decoded for detection.
///
/// # Errors
/// An unreadable photo, or one that is not the truth's.
fn read_checked_photos(
    truth: &LandmarkFile,
    dir: &Path,
) -> Result<BTreeMap<View, (PathBuf, Vec<u8>)>> {
    let mut read: BTreeMap<View, (PathBuf, Vec<u8>)> = BTreeMap::new();
    for view in View::ALL {
        let Some(info) = truth.view(view) else {
            continue;
        };
        let path = dir.join(&info.image);
        // A missing photo is refused when it is decoded, after the mesh check and the
        // clearing of an earlier run's file, in the order the checks always ran.
        if path.is_file() {
            let bytes = crate::io::read(&path, crate::io::ReadKind::Photo)?;
            truth.check_image(view, &path, &bytes)?;
            read.insert(view, (path, bytes));
        }
    }
    Ok(read)
}

/// Removes an earlier run's detected file: it would be merged into this one, and the
/// evaluation must depend on the photos only.
///
/// # Errors
/// [`Error::Io`] when it exists and cannot be removed.
fn remove_earlier(out_file: &Path) -> Result<()> {
    match std::fs::remove_file(out_file) {
        Ok(()) => Ok(()),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(()),
        Err(e) => Err(Error::io(out_file, e)),
    }
}

/// The truth's photos decoded, from the bytes already `read` or, for one that was
/// missing then, read now (and refused if still missing).
///
/// # Errors
/// An unreadable or undecodable photo.
fn decode_photos(
    truth: &LandmarkFile,
    dir: &Path,
    mut read: BTreeMap<View, (PathBuf, Vec<u8>)>,
) -> Result<SubjectPhotos> {
    let mut decode = |view: View| -> Result<Option<LoadedPhoto>> {
        let Some(info) = truth.view(view) else {
            return Ok(None);
        };
        let (path, bytes) = match read.remove(&view) {
            Some(r) => r,
            None => {
                let path = dir.join(&info.image);
                let bytes = crate::io::read(&path, crate::io::ReadKind::Photo)?;
                (path, bytes)
            }
        };
        LoadedPhoto::decode(&path, bytes).map(Some)
    };
    Ok(SubjectPhotos {
        front: decode(View::Front)?,
        side: decode(View::Side)?,
    })
}

/// Each view's detection score against the truth (refused when it has no NME).
fn view_records(
    truth: &LandmarkFile,
    detected: Option<&LandmarkFile>,
) -> BTreeMap<View, ViewRecord> {
    View::ALL
        .iter()
        .filter_map(|v| {
            let score = metrics::score_view(truth, detected, *v)?;
            Some((
                *v,
                ViewRecord {
                    refused: score.nme.is_none(),
                    score,
                },
            ))
        })
        .collect()
}

/// Evaluates one subject folder, writing its detected landmarks to `out/landmarks.json`.
///
/// # Errors
/// The truth file's refusal, an unreadable photo, or a failed write; a refused view is
/// not an error.
pub fn evaluate_subject(
    dir: &Path,
    out: &Path,
    generic: &FaceModel,
    cfg: &EvalConfig,
) -> Result<SubjectEval> {
    let start = Instant::now();
    let id = dir
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let truth_path = dir.join(TRUTH_FILE);
    let truth = LandmarkFile::load(&truth_path)?;
    let read = read_checked_photos(&truth, dir)?;
    let mesh = truth_mesh(&truth, &truth_path, generic)?;
    crate::io::create_dir(out)?;
    let out_file = out.join(DETECTED_FILE);
    remove_earlier(&out_file)?;
    let photos = decode_photos(&truth, dir, read)?;
    let (detected, warnings) = detect_with_refusals(&photos, &out_file, &id, generic, &cfg.detect)?;
    if let Some(d) = &detected {
        d.save(&out_file)?;
    }
    let views = view_records(&truth, detected.as_ref());
    let fit_auto = detected
        .as_ref()
        .map(|d| measure(generic, d, &mesh, &cfg.fit));
    let fit_truth = Some(measure(generic, &truth, &mesh, &cfg.fit));
    Ok(SubjectEval {
        id,
        error: None,
        views,
        fit_auto,
        fit_truth,
        warnings,
        elapsed_ms: start.elapsed().as_secs_f64() * 1e3,
    })
}

/// Evaluates every subject folder in `subjects` in parallel, in `out/<id>/`; the results
/// in the folders' order. A subject that fails is recorded with its reason.
pub fn evaluate_all(
    subjects: &[PathBuf],
    out: &Path,
    generic: &FaceModel,
    cfg: &EvalConfig,
) -> Vec<SubjectEval> {
    subjects
        .par_iter()
        .map(|dir| {
            let id = dir
                .file_name()
                .map(|n| n.to_string_lossy().into_owned())
                .unwrap_or_default();
            evaluate_subject(dir, &out.join(&id), generic, cfg)
                .unwrap_or_else(|e| SubjectEval::failed(&id, &e))
        })
        .collect()
}

/// One point's errors over the set in one view.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct PointSummary {
    /// Subject-views where the truth shows the point and the view was answered.
    pub count: usize,
    /// Mean normalised error (misses at 1.0).
    pub mean_error: f64,
    /// Median normalised error (misses at 1.0).
    pub median_error: Option<f64>,
    /// Mean error in pixels (misses at one normalising length).
    pub mean_error_px: f64,
    /// How often the detector called the visible point hidden.
    pub misses: usize,
    /// Spearman's rank correlation of the point's confidence with its error across the
    /// subjects or photos where it was placed (negative when confidence ranks error).
    pub spearman: Option<f64>,
}

/// Confidence against error over one view's placed points.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ConfidenceSummary {
    /// Placed points with a confidence (misses have none and are left out).
    pub points: usize,
    /// Spearman's rank correlation of confidence with normalised error: negative when a
    /// higher confidence means a smaller error, as it should.
    pub spearman: Option<f64>,
    /// Errors per confidence band.
    pub bands: Vec<metrics::ConfidenceBand>,
}

/// One view over the set.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ViewSummary {
    /// Subject-views scored (answered or refused).
    pub count: usize,
    /// Views the detector refused.
    pub refused: usize,
    /// Mean NME over the answered views.
    pub nme_mean: Option<f64>,
    /// Median NME over the answered views.
    pub nme_median: Option<f64>,
    /// Fraction of subject-views with NME above [`metrics::FAILURE_THRESHOLD`] or refused.
    pub failure_rate: f64,
    /// Area under the CED up to the threshold over the threshold (refusals infinite).
    pub auc: f64,
    /// The CED: `[threshold, fraction at or below]`.
    pub ced: Vec<[f64; 2]>,
    /// Per landmark.
    pub points: BTreeMap<LandmarkId, PointSummary>,
    /// Confidence against error.
    pub confidence: ConfidenceSummary,
}

fn view_summary(subjects: &[SubjectEval], view: View) -> Option<ViewSummary> {
    let records: Vec<&ViewRecord> = subjects.iter().filter_map(|s| s.views.get(&view)).collect();
    summarise_records(&records)
}

/// One point's summary from its scored errors over the set.
fn point_summary(v: &[&PointError]) -> PointSummary {
    let n = v.len() as f64;
    let pairs: Vec<(f64, f64)> = v
        .iter()
        .filter_map(|p| p.confidence.map(|c| (c, p.error)))
        .collect();
    PointSummary {
        count: v.len(),
        mean_error: v.iter().map(|p| p.error).sum::<f64>() / n,
        median_error: crate::numeric::median(&v.iter().map(|p| p.error).collect::<Vec<_>>()),
        mean_error_px: v.iter().map(|p| p.error_px).sum::<f64>() / n,
        misses: v.iter().filter(|p| p.miss).count(),
        spearman: metrics::spearman(&pairs),
    }
}

/// The view's summary over its scored records (one per subject or photo); `None` for none.
pub fn summarise_records(records: &[&ViewRecord]) -> Option<ViewSummary> {
    if records.is_empty() {
        return None;
    }
    let errors: Vec<f64> = records
        .iter()
        .map(|r| metrics::nme_or_infinity(r.score.nme))
        .collect();
    let all_points: Vec<&PointError> = records.iter().flat_map(|r| &r.score.points).collect();
    let mut per: BTreeMap<LandmarkId, Vec<&PointError>> = BTreeMap::new();
    for p in &all_points {
        per.entry(p.id).or_default().push(p);
    }
    let points = per
        .into_iter()
        .map(|(id, v)| (id, point_summary(&v)))
        .collect();
    let pairs: Vec<(f64, f64)> = all_points
        .iter()
        .filter_map(|p| p.confidence.map(|c| (c, p.error)))
        .collect();
    let stats = NmeStats::of(&errors);
    Some(ViewSummary {
        count: records.len(),
        refused: records.iter().filter(|r| r.refused).count(),
        nme_mean: stats.nme_mean,
        nme_median: stats.nme_median,
        failure_rate: stats.failure_rate,
        auc: stats.auc,
        ced: stats.ced,
        points,
        confidence: ConfidenceSummary {
            points: pairs.len(),
            spearman: metrics::spearman(&pairs),
            bands: metrics::confidence_bands(&pairs),
        },
    })
}

/// The set-level figures of a list of NMEs (refusals infinite).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct NmeStats {
    /// Mean NME over the answered ones.
    pub nme_mean: Option<f64>,
    /// Median NME over the answered ones.
    pub nme_median: Option<f64>,
    /// Fraction above [`metrics::FAILURE_THRESHOLD`] or refused.
    pub failure_rate: f64,
    /// Area under the CED up to the threshold over the threshold.
    pub auc: f64,
    /// The CED: `[threshold, fraction at or below]`.
    pub ced: Vec<[f64; 2]>,
}

impl NmeStats {
    /// The figures of `errors`, refusals as infinity.
    pub fn of(errors: &[f64]) -> Self {
        let answered: Vec<f64> = errors.iter().copied().filter(|e| e.is_finite()).collect();
        NmeStats {
            nme_mean: metrics::mean(&answered),
            nme_median: crate::numeric::median(&answered),
            failure_rate: metrics::failure_rate(errors, metrics::FAILURE_THRESHOLD),
            auc: metrics::auc(errors, metrics::FAILURE_THRESHOLD),
            ced: metrics::ced_curve(errors, metrics::CED_MAX, metrics::CED_STEPS)
                .into_iter()
                .map(|(t, f)| [t, f])
                .collect(),
        }
    }
}

/// Error statistics of one region over the set.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct PooledStats {
    /// RMSE over every vertex of every measured subject, mm.
    pub rmse_mm: f64,
    /// Median of the subjects' median errors, mm.
    pub median_mm: f64,
    /// Largest vertex error of any subject, mm.
    pub max_mm: f64,
}

/// Fit accuracy over the set, from one source of landmarks.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct FitSummary {
    /// Subjects measured.
    pub measured: usize,
    /// Subjects whose fit failed (or, from auto points, whose detection refused both views).
    pub failed: usize,
    /// Over the whole facemask.
    pub facemask: Option<PooledStats>,
    /// Per region.
    pub regions: BTreeMap<crate::model::Region, PooledStats>,
    /// Mean scale of the aligning similarity.
    pub alignment_scale_mean: Option<f64>,
}

fn pooled(stats: &[mesh::ErrorStats]) -> Option<PooledStats> {
    let n: usize = stats.iter().map(|s| s.count).sum();
    if n == 0 {
        return None;
    }
    let sq: f64 = stats
        .iter()
        .map(|s| s.rmse_mm * s.rmse_mm * s.count as f64)
        .sum();
    Some(PooledStats {
        rmse_mm: (sq / n as f64).sqrt(),
        median_mm: crate::numeric::median(&stats.iter().map(|s| s.median_mm).collect::<Vec<_>>())?,
        max_mm: stats.iter().map(|s| s.max_mm).fold(0.0, f64::max),
    })
}

fn fit_summary<'a>(outcomes: impl Iterator<Item = Option<&'a FitOutcome>>) -> FitSummary {
    let mut measured: Vec<&MeshAccuracy> = Vec::new();
    let mut failed = 0;
    for o in outcomes {
        match o {
            Some(FitOutcome::Measured(a)) => measured.push(a),
            _ => failed += 1,
        }
    }
    let facemask = pooled(&measured.iter().map(|a| a.facemask).collect::<Vec<_>>());
    let mut by_region: BTreeMap<crate::model::Region, Vec<mesh::ErrorStats>> = BTreeMap::new();
    for a in &measured {
        for (r, s) in &a.regions {
            by_region.entry(*r).or_default().push(*s);
        }
    }
    FitSummary {
        measured: measured.len(),
        failed,
        facemask,
        regions: by_region
            .iter()
            .filter_map(|(r, v)| Some((*r, pooled(v)?)))
            .collect(),
        alignment_scale_mean: metrics::mean(
            &measured
                .iter()
                .map(|a| a.alignment_scale)
                .collect::<Vec<_>>(),
        ),
    }
}

/// Fit accuracy from both sources of landmarks.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct FitComparison {
    /// Fitted from the detector's points.
    pub auto: FitSummary,
    /// Fitted from the truth points.
    pub truth: FitSummary,
}

/// `eval.json`.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct EvalReport {
    /// Always [`EVAL_FORMAT`].
    pub format: &'static str,
    /// Always [`EVAL_VERSION`].
    pub version: u32,
    /// The set evaluated, as given.
    pub set: String,
    /// The failure threshold used (and the AUC's limit).
    pub failure_threshold: f64,
    /// How NME, misses, refusals and the alignment are defined.
    pub conventions: BTreeMap<&'static str, &'static str>,
    /// Subjects evaluated (with a truth file, within the limit).
    pub subjects_evaluated: usize,
    /// Subjects that failed (listed with their reasons in `subjects`).
    pub subjects_failed: usize,
    /// Subject folders without a truth file, skipped.
    pub skipped: Vec<String>,
    /// Detection per view.
    pub detection: BTreeMap<View, ViewSummary>,
    /// Fit accuracy.
    pub fit: FitComparison,
    /// The worst subjects by front + side NME (refusals infinite), worst first.
    pub worst: Vec<String>,
    /// Every subject, sorted by id.
    pub subjects: Vec<SubjectEval>,
    /// Wall-clock figures (the only part that changes between runs).
    pub timings: Timings,
}

/// Wall-clock figures of a run.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Timings {
    /// The whole evaluation, seconds.
    pub total_s: f64,
    /// Worker threads.
    pub jobs: usize,
    /// Per subject, milliseconds.
    pub subject_ms: BTreeMap<String, f64>,
}

/// The conventions, stated in `eval.json` so the numbers travel with their meaning.
pub fn conventions() -> BTreeMap<&'static str, &'static str> {
    BTreeMap::from([
        ("nme_front", "mean point error / distance between the truth's two exocanthia"),
        ("nme_side", "mean point error / sqrt(w*h) of the box around the truth's seen side points"),
        ("truth_hidden", "points hidden in truth are not scored"),
        ("miss", "a point the truth shows but the detector calls hidden scores 1.0 (one normalising length)"),
        ("refused", "a view the detector refused counts as NME = infinity in CED, AUC and failure rate, and is excluded from the mean and median NME"),
        ("auc", "area under the CED from 0 to the threshold, divided by the threshold, computed exactly"),
        ("confidence", "Spearman rank correlation of confidence with normalised error over placed points; misses have no confidence and are left out"),
        ("fit_alignment", "fitted facemask mapped onto the truth mesh by the least-squares similarity (Umeyama) before measuring; its scale is reported"),
        ("fit_pooling", "set RMSE over every vertex of every subject; median = median of subjects' medians; max = largest of any subject"),
    ])
}

/// Summarises the evaluated subjects into `eval.json`'s content.
pub fn summarise(
    set: &Path,
    subjects: Vec<SubjectEval>,
    skipped: &[PathBuf],
    worst: usize,
    timings: Timings,
) -> EvalReport {
    let ok: Vec<&SubjectEval> = subjects.iter().filter(|s| s.error.is_none()).collect();
    let owned: Vec<SubjectEval> = ok.iter().map(|s| (*s).clone()).collect();
    let detection = View::ALL
        .iter()
        .filter_map(|v| Some((*v, view_summary(&owned, *v)?)))
        .collect();
    let fit = FitComparison {
        auto: fit_summary(ok.iter().map(|s| s.fit_auto.as_ref())),
        truth: fit_summary(ok.iter().map(|s| s.fit_truth.as_ref())),
    };
    let mut ranked: Vec<&SubjectEval> = ok.clone();
    ranked.sort_by(|a, b| b.badness().total_cmp(&a.badness()).then(a.id.cmp(&b.id)));
    EvalReport {
        format: EVAL_FORMAT,
        version: EVAL_VERSION,
        set: set.display().to_string(),
        failure_threshold: metrics::FAILURE_THRESHOLD,
        conventions: conventions(),
        subjects_evaluated: subjects.len(),
        subjects_failed: subjects.len() - ok.len(),
        skipped: skipped
            .iter()
            .filter_map(|p| p.file_name().map(|n| n.to_string_lossy().into_owned()))
            .collect(),
        detection,
        fit,
        worst: ranked.iter().take(worst).map(|s| s.id.clone()).collect(),
        subjects,
        timings,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_truth_mesh_from_before_the_lip_split_gets_its_twins_at_the_upper_lip() {
        let generic = crate::model::generic::bundled_generic().unwrap();
        let path = crate::sample::sample_dir().join(TRUTH_FILE);
        let mut truth = LandmarkFile::load(&path).unwrap();
        let split = truth_mesh(&truth, &path, &generic).unwrap();
        let unsplit = generic.vertices.len() - generic.rig.lip_seam.len();
        let old: Vec<serde_json::Value> = split[..unsplit]
            .iter()
            .map(|p| serde_json::json!([p.x, p.y, p.z]))
            .collect();
        truth
            .set_extra("mesh", serde_json::json!({ "vertices": old }))
            .unwrap();
        assert_eq!(truth_mesh(&truth, &path, &generic).unwrap(), split);
        truth
            .set_extra(
                "mesh",
                serde_json::json!({ "vertices": &old[..unsplit - 1] }),
            )
            .unwrap();
        let err = truth_mesh(&truth, &path, &generic).unwrap_err().to_string();
        assert!(err.contains("vertices"), "{err}");
    }

    #[test]
    fn a_subject_reads_and_decodes_each_photo_once_for_the_truth_check_and_detection() {
        use crate::io::counted::{DECODES, READS};
        let dir = tempfile::tempdir().unwrap();
        let subject = dir.path().join("set/s1");
        std::fs::create_dir_all(&subject).unwrap();
        for f in ["front.png", "side.png", TRUTH_FILE] {
            std::fs::copy(crate::sample::sample_dir().join(f), subject.join(f)).unwrap();
        }
        let generic = crate::model::generic::bundled_generic().unwrap();
        let out = dir.path().join("out/s1");
        let e = evaluate_subject(&subject, &out, &generic, &EvalConfig::default()).unwrap();
        assert_eq!(e.views.len(), 2, "{e:?}");
        assert!(out.join(DETECTED_FILE).is_file());
        for f in ["front.png", "side.png"] {
            let p = subject.join(f);
            assert_eq!((READS.of(&p), DECODES.of(&p)), (1, 1), "{f}");
        }
    }

    #[test]
    fn a_photo_that_is_not_the_truths_is_refused_naming_it_before_detection() {
        let dir = tempfile::tempdir().unwrap();
        let subject = dir.path().join("s1");
        std::fs::create_dir_all(&subject).unwrap();
        let sample = crate::sample::sample_dir();
        std::fs::copy(sample.join(TRUTH_FILE), subject.join(TRUTH_FILE)).unwrap();
        // The two photos swapped: same size, other hashes.
        std::fs::copy(sample.join("side.png"), subject.join("front.png")).unwrap();
        std::fs::copy(sample.join("front.png"), subject.join("side.png")).unwrap();
        let generic = crate::model::generic::bundled_generic().unwrap();
        let out = dir.path().join("out");
        let err = evaluate_subject(&subject, &out, &generic, &EvalConfig::default())
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("front.png") && err.contains("made for another photo"),
            "{err}"
        );
        assert!(!out.join(DETECTED_FILE).exists());
    }
}
