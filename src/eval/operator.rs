//! Operator effort as a measured figure (`facefit eval --reference FILE --operator`): how
//! many points a careful operator places by hand before a photo's reading is good.
//!
//! The loop plays the operator of the semi-automatic pipeline on a photo with reference
//! points: detect; while the view's NME is above its target, place the worst point (by
//! reference error) at its reference position as a manual point and re-detect, the
//! detectors keeping every manual point and searching the others around them (the same
//! [`detect_images`] merge that `facefit detect` runs on an existing landmark file); stop at
//! the target or after a cap. The count of manual points is the effort; a photo that does not
//! reach the target within the cap is recorded as not converged, never as a small count.

use super::metrics::{self, PointError};
use super::reference::ReferencePhoto;
use super::DETECTED_FILE;
use crate::detect::{detect_images, DetectConfig};
use crate::error::{Error, Result};
use crate::geometry::View;
use crate::landmarks::file::{LandmarkFile, Observation, Source};
use crate::landmarks::scheme::LandmarkId;
use crate::model::FaceModel;
use crate::photo::SubjectPhotos;
use serde::Serialize;
use std::collections::BTreeMap;
use std::path::Path;

/// Targets and cap of the operator loop.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct OperatorConfig {
    /// NME a front view must reach: 0.04, the target, about twice the reference's
    /// own noise on fronts (2 to 3% of the eye-corner distance).
    pub front_target: f64,
    /// NME a profile must reach: 0.05, looser because the side's normaliser (the points'
    /// bounding box) is smaller and its hand-placed reference is uncertain by 1.5 to 8 px.
    pub side_target: f64,
    /// Most manual points before the loop gives up: 12 is a third of the scheme, more than
    /// an operator would place before redoing the photo by hand.
    pub max_points: usize,
}

impl Default for OperatorConfig {
    fn default() -> Self {
        Self {
            front_target: 0.04,
            side_target: 0.05,
            max_points: 12,
        }
    }
}

impl OperatorConfig {
    /// The NME target of `view`.
    pub fn target(&self, view: View) -> f64 {
        match view {
            View::Front => self.front_target,
            View::Side => self.side_target,
        }
    }
}

/// One photo's operator loop.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct OperatorRun {
    /// The photo as the reference names it.
    pub id: String,
    /// The person it shows.
    pub person: String,
    /// The view read.
    pub view: View,
    /// Manual points placed when the target was reached; `None` when it was not (cap
    /// reached, no face, or a failure).
    pub manual_points: Option<usize>,
    /// NME after the first detection (none when refused).
    pub nme_start: Option<f64>,
    /// NME at the end.
    pub nme_end: Option<f64>,
    /// The points placed, in order, each with the NME after its re-detection.
    pub steps: Vec<(LandmarkId, Option<f64>)>,
    /// Why the loop stopped short, if it did.
    pub error: Option<String>,
}

/// The photo's detection into `out_file` (merged with the manual points already there).
fn detect_into(
    photos: &SubjectPhotos,
    out_file: &Path,
    p: &ReferencePhoto,
    generic: &FaceModel,
    cfg: &DetectConfig,
) -> Result<LandmarkFile> {
    let o = detect_images(photos, out_file, &p.person, generic, cfg)?;
    o.file.save(out_file)?;
    Ok(o.file)
}

/// The worst point the operator has not placed yet: largest reference error.
fn worst_unplaced<'a>(
    points: &'a [PointError],
    file: &LandmarkFile,
    view: View,
) -> Option<&'a PointError> {
    points
        .iter()
        .filter(|e| {
            file.observation(e.id, view)
                .is_none_or(|o| o.source() != Source::Manual)
        })
        .max_by(|a, b| a.error.total_cmp(&b.error))
}

/// Plays the operator on one photo, its files under `dir`.
pub fn play_operator(
    p: &ReferencePhoto,
    dir: &Path,
    generic: &FaceModel,
    detect: &DetectConfig,
    cfg: &OperatorConfig,
) -> OperatorRun {
    let view = p.view();
    let mut run = OperatorRun {
        id: p.id.clone(),
        person: p.person.clone(),
        view,
        manual_points: None,
        nme_start: None,
        nme_end: None,
        steps: Vec::new(),
        error: None,
    };
    if let Err(e) = operator_loop(p, dir, generic, detect, cfg, &mut run) {
        run.error = Some(e.to_string());
    }
    run
}

/// The loop of [`play_operator`], filling `run` as it goes.
///
/// # Errors
/// An unreadable photo, no face, a failed write or a refused merge.
fn operator_loop(
    p: &ReferencePhoto,
    dir: &Path,
    generic: &FaceModel,
    detect: &DetectConfig,
    cfg: &OperatorConfig,
    run: &mut OperatorRun,
) -> Result<()> {
    let view = p.view();
    crate::io::create_dir(dir)?;
    let out_file = dir.join(DETECTED_FILE);
    super::remove_earlier(&out_file)?;
    let loaded = super::real::load_checked(p)?;
    let photos = super::real::one_view(view, loaded);
    let mut file = detect_into(&photos, &out_file, p, generic, detect)?;
    let target = cfg.target(view);
    loop {
        let score = metrics::score_view(&p.truth, Some(&file), view)
            .ok_or_else(|| Error::invalid(p.photo(), "the reference cannot be scored"))?;
        if run.steps.is_empty() {
            run.nme_start = score.nme;
        } else if let Some(last) = run.steps.last_mut() {
            last.1 = score.nme;
        }
        run.nme_end = score.nme;
        if score.nme.is_some_and(|n| n <= target) {
            run.manual_points = Some(run.steps.len());
            return Ok(());
        }
        if run.steps.len() >= cfg.max_points {
            return Ok(());
        }
        let Some(worst) = worst_unplaced(&score.points, &file, view) else {
            return Ok(());
        };
        let Some(at) = p.truth.seen(worst.id, view) else {
            return Ok(());
        };
        file.set(worst.id, view, Observation::manual(at));
        file.save(&out_file)?;
        run.steps.push((worst.id, None));
        file = detect_into(&photos, &out_file, p, generic, detect)?;
    }
}

/// Manual points per view over the photos that reached the target.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct EffortSummary {
    /// Photos in the view.
    pub photos: usize,
    /// Photos that reached the target within the cap.
    pub converged: usize,
    /// The NME target.
    pub target: f64,
    /// Mean manual points over the converged photos.
    pub mean: Option<f64>,
    /// Median manual points over the converged photos.
    pub median: Option<f64>,
    /// Photos per count of manual points (converged photos only).
    pub distribution: BTreeMap<usize, usize>,
    /// Per person: the mean manual points of their converged photos.
    pub people: BTreeMap<String, f64>,
    /// Photos needing none.
    pub needing_none: usize,
}

/// The operator figures of every view, and every photo's run.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct OperatorReport {
    /// The loop's targets and cap.
    pub config: OperatorConfig,
    /// Per view.
    pub views: BTreeMap<View, EffortSummary>,
    /// Every photo's run, in the reference's order.
    pub runs: Vec<OperatorRun>,
}

/// Summarises the runs per view.
pub fn summarise(runs: Vec<OperatorRun>, cfg: &OperatorConfig) -> OperatorReport {
    let mut views = BTreeMap::new();
    for view in View::ALL {
        let of_view: Vec<&OperatorRun> = runs.iter().filter(|r| r.view == view).collect();
        if of_view.is_empty() {
            continue;
        }
        let mut counts: Vec<usize> = of_view.iter().filter_map(|r| r.manual_points).collect();
        counts.sort_unstable();
        let mut distribution = BTreeMap::new();
        for c in &counts {
            *distribution.entry(*c).or_insert(0) += 1;
        }
        let mut by_person: BTreeMap<String, Vec<usize>> = BTreeMap::new();
        for r in &of_view {
            if let Some(c) = r.manual_points {
                by_person.entry(r.person.clone()).or_default().push(c);
            }
        }
        let mean_of = |v: &[usize]| v.iter().sum::<usize>() as f64 / v.len() as f64;
        views.insert(
            view,
            EffortSummary {
                photos: of_view.len(),
                converged: counts.len(),
                target: cfg.target(view),
                mean: (!counts.is_empty()).then(|| mean_of(&counts)),
                median: median(&counts),
                needing_none: counts.iter().filter(|c| **c == 0).count(),
                distribution,
                people: by_person
                    .iter()
                    .map(|(p, v)| (p.clone(), mean_of(v)))
                    .collect(),
            },
        );
    }
    OperatorReport {
        config: cfg.clone(),
        views,
        runs,
    }
}

/// The median of sorted counts.
fn median(sorted: &[usize]) -> Option<f64> {
    let n = sorted.len();
    match n {
        0 => None,
        _ if n % 2 == 1 => Some(sorted[n / 2] as f64),
        _ => Some((sorted[n / 2 - 1] + sorted[n / 2]) as f64 / 2.0),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn run(view: View, person: &str, points: Option<usize>) -> OperatorRun {
        OperatorRun {
            id: format!("{person}-{view}"),
            person: person.into(),
            view,
            manual_points: points,
            nme_start: None,
            nme_end: None,
            steps: Vec::new(),
            error: None,
        }
    }

    #[test]
    fn effort_is_summarised_over_converged_photos_with_a_median_and_per_person() {
        let runs = vec![
            run(View::Front, "a", Some(0)),
            run(View::Front, "a", Some(2)),
            run(View::Front, "b", Some(4)),
            run(View::Front, "c", None),
            run(View::Side, "a", Some(1)),
        ];
        let r = summarise(runs, &OperatorConfig::default());
        let f = &r.views[&View::Front];
        assert_eq!((f.photos, f.converged, f.needing_none), (4, 3, 1));
        assert_eq!(f.mean, Some(2.0));
        assert_eq!(f.median, Some(2.0));
        assert_eq!(f.people["a"], 1.0);
        assert_eq!(f.distribution[&4], 1);
        assert_eq!(r.views[&View::Side].median, Some(1.0));
    }
}
