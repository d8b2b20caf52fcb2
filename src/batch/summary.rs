//! The batch's account of itself: one record per subject (status, the reason of a failure,
//! per-stage timings, confidences, the points an operator should look at), written as
//! `summary.json` for programs and `summary.csv` for spreadsheets, sorted by subject id so
//! the same set gives the same file. A shard of a job array writes
//! `summary-shard-K-of-N.json` (and `.csv`) instead, so shards sharing one output folder
//! never overwrite each other, and [`merge`] joins them once all have finished.

use crate::error::{Error, Result};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// `format` of summary files.
pub const SUMMARY_FORMAT: &str = "facefit-batch-summary";
/// Version of the summary format.
pub const SUMMARY_VERSION: u32 = 1;
/// The whole run's summary.
pub const SUMMARY_JSON: &str = "summary.json";
/// The whole run's summary as CSV.
pub const SUMMARY_CSV: &str = "summary.csv";

/// What happened to a subject.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Status {
    /// Fitted in this run.
    Done,
    /// Fitted by an earlier run and still up to date; nothing redone.
    Skipped,
    /// Could not be fitted; `reason` says why.
    Failed,
}

impl Status {
    /// The name used in the files.
    pub fn name(self) -> &'static str {
        match self {
            Status::Done => "done",
            Status::Skipped => "skipped",
            Status::Failed => "failed",
        }
    }
}

/// Milliseconds per stage of one subject.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct StageTimings {
    /// Reading the photos and proposing the landmarks.
    pub detect: f64,
    /// Recovering the projections and fitting the model.
    pub fit: f64,
    /// Building the texture atlas.
    pub texture: f64,
    /// Writing model.json, glTF and OBJ.
    pub export: f64,
    /// The subject's whole wall time (hashing and bookkeeping included).
    pub total: f64,
}

/// A point an operator should look at.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ReviewPoint {
    /// Landmark id (`landmarks.md`).
    pub point: String,
    /// `front` or `side`.
    pub view: String,
    /// The detector's confidence.
    pub confidence: f64,
}

/// One subject's line of the summary.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SubjectRecord {
    /// The subject id (its folder's name).
    pub subject: String,
    /// What happened.
    pub status: Status,
    /// Why it failed: the one-line error, naming the file.
    pub reason: Option<String>,
    /// The views fitted: `front+side`, `front` or `side`.
    pub views: Option<String>,
    /// Everything the operator should know about a fitted subject.
    pub warnings: Vec<String>,
    /// Milliseconds per stage (of the run that fitted it, for a skipped subject).
    pub timings_ms: StageTimings,
    /// Mean confidence of the detector's points.
    pub confidence_mean: Option<f64>,
    /// Lowest confidence of the detector's points.
    pub confidence_min: Option<f64>,
    /// Detector points below the review threshold, least confident first.
    pub review: Vec<ReviewPoint>,
}

impl SubjectRecord {
    /// A failed subject's record.
    pub fn failed(subject: &str, reason: String, timings_ms: StageTimings) -> Self {
        SubjectRecord {
            subject: subject.to_owned(),
            status: Status::Failed,
            reason: Some(reason),
            views: None,
            warnings: Vec::new(),
            timings_ms,
            confidence_mean: None,
            confidence_min: None,
            review: Vec::new(),
        }
    }
}

/// How many subjects ended each way.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Counts {
    /// Every subject of the run.
    pub total: usize,
    /// Fitted in this run.
    pub done: usize,
    /// Up to date from an earlier run.
    pub skipped: usize,
    /// Failed.
    pub failed: usize,
}

impl Counts {
    /// The counts of `records`.
    pub fn of(records: &[SubjectRecord]) -> Counts {
        let n = |s: Status| records.iter().filter(|r| r.status == s).count();
        Counts {
            total: records.len(),
            done: n(Status::Done),
            skipped: n(Status::Skipped),
            failed: n(Status::Failed),
        }
    }
}

/// A shard's identity in its summary.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct ShardInfo {
    /// 0-based shard number.
    pub index: u32,
    /// Number of shards.
    pub count: u32,
}

/// `summary.json`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    /// Always [`SUMMARY_FORMAT`].
    pub format: String,
    /// [`SUMMARY_VERSION`].
    pub version: u32,
    /// The facefit that wrote it.
    pub facefit_version: String,
    /// The photo set, as given on the command line.
    pub input: String,
    /// The shard this summary covers; `None` for the whole set.
    pub shard: Option<ShardInfo>,
    /// Subjects per status.
    pub counts: Counts,
    /// One record per subject, sorted by id.
    pub subjects: Vec<SubjectRecord>,
}

impl Summary {
    /// A summary of `records` (sorted here by id).
    pub fn new(input: &Path, shard: Option<ShardInfo>, mut records: Vec<SubjectRecord>) -> Self {
        records.sort_by(|a, b| a.subject.cmp(&b.subject));
        Summary {
            format: SUMMARY_FORMAT.to_owned(),
            version: SUMMARY_VERSION,
            facefit_version: env!("CARGO_PKG_VERSION").to_owned(),
            input: input.display().to_string(),
            shard,
            counts: Counts::of(&records),
            subjects: records,
        }
    }
}

/// The JSON and CSV names of a summary: `summary.*` for the whole set,
/// `summary-shard-K-of-N.*` for a shard.
pub fn summary_names(shard: Option<ShardInfo>) -> (String, String) {
    match shard {
        None => (SUMMARY_JSON.to_owned(), SUMMARY_CSV.to_owned()),
        Some(s) => (
            format!("summary-shard-{}-of-{}.json", s.index, s.count),
            format!("summary-shard-{}-of-{}.csv", s.index, s.count),
        ),
    }
}

/// The CSV header.
pub const CSV_COLUMNS: [&str; 13] = [
    "subject",
    "status",
    "reason",
    "views",
    "detect_ms",
    "fit_ms",
    "texture_ms",
    "export_ms",
    "total_ms",
    "confidence_mean",
    "confidence_min",
    "review",
    "warnings",
];

/// One CSV field, quoted when it holds a comma, quote or line break (RFC 4180).
fn csv_field(text: &str) -> String {
    if text.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", text.replace('"', "\"\""))
    } else {
        text.to_owned()
    }
}

/// The summary as CSV text, one line per subject.
pub fn to_csv(summary: &Summary) -> String {
    let mut out = CSV_COLUMNS.join(",");
    out.push('\n');
    let opt = |v: Option<f64>| v.map(|v| format!("{v:.3}")).unwrap_or_default();
    for r in &summary.subjects {
        let t = &r.timings_ms;
        let review: Vec<String> = r
            .review
            .iter()
            .map(|p| format!("{}/{} {:.2}", p.point, p.view, p.confidence))
            .collect();
        let fields = [
            r.subject.clone(),
            r.status.name().to_owned(),
            r.reason.clone().unwrap_or_default(),
            r.views.clone().unwrap_or_default(),
            format!("{:.1}", t.detect),
            format!("{:.1}", t.fit),
            format!("{:.1}", t.texture),
            format!("{:.1}", t.export),
            format!("{:.1}", t.total),
            opt(r.confidence_mean),
            opt(r.confidence_min),
            review.join("; "),
            r.warnings.join("; "),
        ];
        let line: Vec<String> = fields.iter().map(|f| csv_field(f)).collect();
        out.push_str(&line.join(","));
        out.push('\n');
    }
    out
}

/// Writes the summary's JSON and CSV into `out`, each atomically; returns the JSON's path.
///
/// # Errors
/// [`Error::Io`] naming the file that could not be written.
pub fn write_summary(out: &Path, summary: &Summary) -> Result<PathBuf> {
    let (json, csv) = summary_names(summary.shard);
    crate::io::write_atomic(&out.join(csv), to_csv(summary).as_bytes())?;
    let path = out.join(json);
    crate::io::write_json_atomic(&path, summary)?;
    Ok(path)
}

/// Reads a summary file, refusing other formats.
///
/// # Errors
/// [`Error::Io`], [`Error::Json`], or [`Error::Invalid`] for another format or version.
pub fn read_summary(path: &Path) -> Result<Summary> {
    let s: Summary = crate::io::read_json(path)?;
    if s.format != SUMMARY_FORMAT || s.version != SUMMARY_VERSION {
        return Err(Error::invalid(
            path,
            format!(
                "format {} version {} is not {SUMMARY_FORMAT} version {SUMMARY_VERSION}",
                s.format, s.version
            ),
        ));
    }
    Ok(s)
}

/// `summary-shard-K-of-N.json` -> (K, N).
fn shard_file(name: &str) -> Option<(u32, u32)> {
    let rest = name.strip_prefix("summary-shard-")?.strip_suffix(".json")?;
    let (k, n) = rest.split_once("-of-")?;
    Some((k.parse().ok()?, n.parse().ok()?))
}

/// Joins the shard summaries in `out` (written by `--shard K/N` runs sharing that folder)
/// into `summary.json` and `summary.csv` there. Every shard 0..N must be present, all of
/// the same N and the same photo set, and no subject may appear twice.
///
/// # Errors
/// [`Error::Invalid`] naming the folder or file: no shard summaries, a missing shard,
/// mixed N, another photo set, a subject in two shards; read errors of the files.
pub fn merge(out: &Path) -> Result<Summary> {
    let mut found: BTreeMap<(u32, u32), PathBuf> = BTreeMap::new();
    for entry in std::fs::read_dir(out).map_err(|e| Error::io(out, e))? {
        let entry = entry.map_err(|e| Error::io(out, e))?;
        if let Some(kn) = shard_file(&entry.file_name().to_string_lossy()) {
            found.insert(kn, entry.path());
        }
    }
    let Some(&(_, count)) = found.keys().next() else {
        return Err(Error::invalid(
            out,
            "no summary-shard-K-of-N.json here to merge (run facefit batch --shard K/N -o this folder first)",
        ));
    };
    let counts: Vec<u32> = found.keys().map(|(_, n)| *n).collect();
    if counts.iter().any(|n| *n != count) {
        let mut distinct = counts.clone();
        distinct.dedup();
        return Err(Error::invalid(
            out,
            format!(
                "shard summaries of different shard counts ({distinct:?}); remove the stale ones"
            ),
        ));
    }
    let missing: Vec<String> = (0..count)
        .filter(|k| !found.contains_key(&(*k, count)))
        .map(|k| format!("{k}/{count}"))
        .collect();
    if !missing.is_empty() {
        return Err(Error::invalid(
            out,
            format!(
                "{} {} no summary yet (not run, or still running)",
                if missing.len() == 1 {
                    "shard"
                } else {
                    "shards"
                },
                missing.join(", ") + if missing.len() == 1 { " has" } else { " have" }
            ),
        ));
    }
    let mut input: Option<String> = None;
    let mut owner: BTreeMap<String, PathBuf> = BTreeMap::new();
    let mut records = Vec::new();
    for path in found.values() {
        let s = read_summary(path)?;
        match &input {
            None => input = Some(s.input.clone()),
            Some(i) if *i != s.input => {
                return Err(Error::invalid(
                    path,
                    format!("is of photo set {}, the others of {i}", s.input),
                ))
            }
            Some(_) => {}
        }
        for r in s.subjects {
            if let Some(first) = owner.insert(r.subject.clone(), path.clone()) {
                return Err(Error::invalid(
                    path,
                    format!(
                        "subject {} is also in {}: the shards overlap",
                        r.subject,
                        first.display()
                    ),
                ));
            }
            records.push(r);
        }
    }
    let summary = Summary::new(Path::new(&input.unwrap_or_default()), None, records);
    write_summary(out, &summary)?;
    Ok(summary)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn record(id: &str, status: Status) -> SubjectRecord {
        SubjectRecord {
            subject: id.into(),
            status,
            reason: (status == Status::Failed).then(|| format!("{id}/front.jpg: bad, \"really\"")),
            views: Some("front+side".into()),
            warnings: vec!["one".into(), "two".into()],
            timings_ms: StageTimings::default(),
            confidence_mean: Some(0.8),
            confidence_min: Some(0.31),
            review: vec![ReviewPoint {
                point: "left.cheilion".into(),
                view: "front".into(),
                confidence: 0.31,
            }],
        }
    }

    #[test]
    fn the_csv_has_one_quoted_line_per_subject_in_id_order() {
        let s = Summary::new(
            Path::new("in"),
            None,
            vec![record("b", Status::Failed), record("a", Status::Done)],
        );
        let csv = to_csv(&s);
        let lines: Vec<&str> = csv.lines().collect();
        assert_eq!(lines.len(), 3);
        assert!(lines[0].starts_with("subject,status,reason"));
        assert!(lines[1].starts_with("a,done,,front+side,"));
        assert!(
            lines[2].starts_with("b,failed,\"b/front.jpg: bad, \"\"really\"\"\","),
            "{}",
            lines[2]
        );
        assert!(lines[1].contains("left.cheilion/front 0.31"));
        assert_eq!(s.counts.done + s.counts.failed, 2);
    }

    #[test]
    fn shard_summaries_merge_into_one_and_a_missing_shard_is_named() {
        let dir = tempfile::tempdir().unwrap();
        let shard = |k: u32, ids: &[&str]| {
            let s = Summary::new(
                Path::new("in"),
                Some(ShardInfo { index: k, count: 2 }),
                ids.iter().map(|i| record(i, Status::Done)).collect(),
            );
            write_summary(dir.path(), &s).unwrap();
        };
        shard(1, &["b", "d"]);
        let err = merge(dir.path()).unwrap_err().to_string();
        assert!(err.contains("shard 0/2 has no summary"), "{err}");
        shard(0, &["a", "c"]);
        let m = merge(dir.path()).unwrap();
        let ids: Vec<&str> = m.subjects.iter().map(|r| r.subject.as_str()).collect();
        assert_eq!(ids, ["a", "b", "c", "d"]);
        assert_eq!(m.shard, None);
        assert_eq!(read_summary(&dir.path().join(SUMMARY_JSON)).unwrap(), m);
        shard(0, &["a", "b"]);
        let err = merge(dir.path()).unwrap_err().to_string();
        assert!(err.contains("subject b is also in"), "{err}");
    }
}
