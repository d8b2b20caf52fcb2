//! The shared fitter: landmarks in two photos to a customized, animation-ready model
//! (`docs/method.md` steps 1 to 6; the texture is [`crate::fit::texture`]).
//!
//! Detection and an operator both produce landmark observations; this one fitter turns
//! either into the model, so a correction on the review page and a batch run give the same
//! face for the same points. The steps are the paper's: global scaling of the generic model
//! (eq. 3), projection recovery per photo (eq. 4, least squares over reference points),
//! feature points lifted to 3D (eq. 5, with the paper's ty2 erratum fixed), every other
//! vertex by vector-displacement Levenberg-Marquardt (eqs. 6 to 8) from a smooth initial
//! guess, every muscle end the same way against the fitted facemask (eq. 9), and the eyes
//! from the eye landmarks.

pub mod displacement;
pub mod folds;
mod lift;
pub mod projection;
pub mod texture;
pub mod warp;

use crate::error::{Error, Result};
use crate::geometry::{Facing, ModelPoint, PixelPoint, Side, View};
use crate::landmarks::scheme::{LandmarkId, Lateral, Midline};
use crate::model::{Eye, FaceModel};
use displacement::{solve_point, Feature, LmConfig, Termination};
use folds::{find_folds, FoldConfig, FoldPolicy, FoldReport};
use lift::{lift_features, Lifted};
use nalgebra::Vector3;
use projection::ViewProjection;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::time::Instant;
use warp::DisplacementField;

/// The landmarks seen in one photo.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ViewObservations {
    /// Seen points, in that photo's pixels.
    pub points: BTreeMap<LandmarkId, PixelPoint>,
    /// Where the nose points (side photo only).
    pub facing: Facing,
}

/// What the fitter is given: the landmarks of either photo or both.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct FitInput {
    /// The front photo's landmarks, if there is a front photo.
    pub front: Option<ViewObservations>,
    /// The side photo's landmarks, if there is a side photo.
    pub side: Option<ViewObservations>,
}

impl FitInput {
    fn view(&self, view: View) -> Option<&ViewObservations> {
        match view {
            View::Front => self.front.as_ref(),
            View::Side => self.side.as_ref(),
        }
    }

    fn seen(&self, view: View, id: LandmarkId) -> Option<PixelPoint> {
        self.view(view).and_then(|v| v.points.get(&id).copied())
    }
}

/// Where a lateral point that no photo shows comes from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum MissingSide {
    /// Mirror the other side's point across x = 0 (the default: a face is nearly
    /// symmetric, far more than it is like the generic one).
    Mirror,
    /// Leave it to the vector-displacement fit like any non-feature vertex.
    Fit,
}

/// How the vertices that are not features, and the muscle ends, are placed.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum VertexFit {
    /// The paper's method (eqs. 6 to 9): Levenberg-Marquardt on the summed vector
    /// displacement, started from the smooth displacement field.
    VectorDisplacement,
    /// The smooth (biharmonic) displacement field through the features alone, which is the
    /// paper's method's initial guess. On smooth differences between faces it is about
    /// twice as accurate (docs/results.md), because direction preservation is
    /// exact only for similarity transforms.
    SmoothField,
}

/// Fewest reference points a projection is recovered from: scale and offset need two.
const MIN_REFERENCES: usize = 2;

/// Every tunable of the fitter.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FitConfig {
    /// Reference points of the front photo's projection recovery, assumed to be where the
    /// scaled generic model has them. Default: nasion, menton and both zygia, which span
    /// the face's height and width and are barely moved by the differences between faces
    /// that matter most (eye spacing, nose, mouth, jaw).
    pub front_references: Vec<LandmarkId>,
    /// Reference points of the side photo. Default: glabella, nasion and menton, on the
    /// profile silhouette where they are easy to place, spanning its height. When a photo
    /// shows fewer than two of its references, the other midline points it shows stand in
    /// (with a warning).
    pub side_references: Vec<LandmarkId>,
    /// The face width of global scaling (eq. 3): the distance between these two front
    /// points. Default: the zygia (bizygomatic width, Farkas' zy-zy). When one of a
    /// mirror pair is not seen, twice the other's distance from the midline (a warning).
    pub width_points: (LandmarkId, LandmarkId),
    /// The face height of global scaling: default nasion to menton (Farkas' n-gn).
    pub height_points: (LandmarkId, LandmarkId),
    /// Largest allowed root-mean-square disagreement between the heights at which the two
    /// photos put the same points, as a fraction of the face height. Beyond it the photos
    /// show different faces or one is mislabelled. 0.08: a careful operator disagrees with
    /// themselves by ~2%, the worst automatic points by ~5%.
    pub max_view_disagreement: f64,
    /// What to do with a lateral point no photo shows.
    pub missing_side: MissingSide,
    /// How non-feature vertices and muscle ends are placed. Default:
    /// [`VertexFit::SmoothField`], about twice as accurate as the paper's vector
    /// displacement on the known-deformation test; the paper's method is one setting away.
    pub vertex_fit: VertexFit,
    /// Accepted range of the ratio between the depth extent the side photo gives the face
    /// (nose tip to jaw) and the generic model's. Faces differ in depth by well under a
    /// factor of 1.6 (Farkas' nasal tip protrusion and face depth span about +/-30% at 2 SD),
    /// so a ratio outside [0.5, 2] means the side photo is stretched or of someone else.
    pub depth_ratio_range: (f64, f64),
    /// Levenberg-Marquardt settings of every point's solve.
    pub lm: LmConfig,
    /// The fold checks' thresholds, and whether a folded mesh is refused.
    #[serde(default)]
    pub folds: FoldConfig,
}

impl Default for FitConfig {
    fn default() -> Self {
        let l = |s, p| LandmarkId::Lateral(s, p);
        let m = LandmarkId::Midline;
        Self {
            front_references: vec![
                m(Midline::Nasion),
                m(Midline::Menton),
                l(Side::Left, Lateral::Zygion),
                l(Side::Right, Lateral::Zygion),
            ],
            side_references: vec![m(Midline::Glabella), m(Midline::Nasion), m(Midline::Menton)],
            width_points: (
                l(Side::Left, Lateral::Zygion),
                l(Side::Right, Lateral::Zygion),
            ),
            height_points: (m(Midline::Nasion), m(Midline::Menton)),
            max_view_disagreement: 0.08,
            missing_side: MissingSide::Mirror,
            vertex_fit: VertexFit::SmoothField,
            depth_ratio_range: (0.5, 2.0),
            lm: LmConfig::default(),
            folds: FoldConfig::default(),
        }
    }
}

/// How a feature's 3D position was obtained.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FeatureOrigin {
    /// Both photos gave it (eq. 5).
    BothViews,
    /// One photo gave two coordinates; the third came from the other side's point, mirrored.
    OneViewMirrored,
    /// One photo gave two coordinates; the third came from the scaled generic model.
    OneViewGeneric,
    /// No photo shows it; it is the other side's point mirrored.
    Mirrored,
    /// No photo shows it; the vector-displacement fit placed it like any other vertex.
    Fitted,
}

impl FeatureOrigin {
    /// True when some coordinate did not come from a photo (the file's `inferred`).
    pub fn is_inferred(self) -> bool {
        !matches!(self, FeatureOrigin::BothViews)
    }
}

/// Per-landmark outcome in the report.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LandmarkReport {
    /// How its 3D position was obtained.
    pub origin: FeatureOrigin,
    /// Its position on the fitted model, mm.
    pub position: ModelPoint,
    /// Distance in pixels between the observation and the fitted point re-projected, per
    /// photo that shows it.
    pub residual_px: BTreeMap<View, f64>,
}

/// How the per-point solves ended, for the report.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct SolveStats {
    /// Points solved.
    pub points: usize,
    /// Mean iterations per point.
    pub mean_iterations: f64,
    /// Points per termination reason.
    pub terminations: BTreeMap<Termination, usize>,
}

impl SolveStats {
    fn from(solved: &[displacement::Solved]) -> Self {
        let mut terminations = BTreeMap::new();
        for s in solved {
            *terminations.entry(s.termination).or_insert(0) += 1;
        }
        let iterations: usize = solved.iter().map(|s| s.iterations).sum();
        SolveStats {
            points: solved.len(),
            mean_iterations: iterations as f64 / solved.len().max(1) as f64,
            terminations,
        }
    }
}

/// Everything the fitter found out besides the model: `fit-report.json`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FitReport {
    /// The global y scaling of eq. 3 (1 when there is no front photo).
    pub y_scale: f64,
    /// The recovered projection of each photo.
    pub projections: BTreeMap<View, ViewProjection>,
    /// Reprojection RMS of each photo's reference points, px.
    pub reference_rms_px: BTreeMap<View, f64>,
    /// RMS of the height disagreement between the photos over points both show, as a
    /// fraction of the face height (0 when only one photo).
    pub view_disagreement: f64,
    /// Every landmark's outcome.
    pub landmarks: BTreeMap<LandmarkId, LandmarkReport>,
    /// Facemask vertex solves.
    pub vertex_solves: SolveStats,
    /// Muscle end solves.
    pub muscle_solves: SolveStats,
    /// The fold checks' findings on the fitted mesh.
    #[serde(default)]
    pub folds: FoldReport,
    /// Wall-clock milliseconds per stage.
    pub timings_ms: BTreeMap<String, f64>,
    /// Things an operator should know (a missing photo, points taken from the model, ...).
    pub warnings: Vec<String>,
}

impl FitReport {
    /// Wall-clock milliseconds of the whole fit.
    pub fn total_ms(&self) -> f64 {
        self.timings_ms.get("total").copied().unwrap_or(0.0)
    }
}

/// The fitted model and its report.
#[derive(Clone, Debug)]
pub struct Fitted {
    /// The customized model, same topology as the generic one.
    pub model: FaceModel,
    /// How it was obtained.
    pub report: FitReport,
}

/// Global scaling (eq. 3): y multiplied by (h/w)/(h0/w0); x and z stay.
pub fn scale_model_y(model: &FaceModel, factor: f64) -> FaceModel {
    let mut out = model.clone();
    let s = |p: &mut ModelPoint| p.0.y *= factor;
    out.vertices.iter_mut().for_each(s);
    for m in &mut out.muscles {
        s(&mut m.head);
        s(&mut m.tail);
    }
    for e in out.eyes.values_mut() {
        s(&mut e.centre);
    }
    out.sync_landmark_positions();
    out
}

fn elapsed_ms(t: Instant) -> f64 {
    t.elapsed().as_secs_f64() * 1e3
}

/// Fits the generic model to the landmarks.
///
/// # Errors
/// [`Error::Fit`] when neither photo has landmarks, a photo shows fewer than two of the
/// reference points (and midline points standing in) its projection needs, the front
/// lacks the face's height or both width points, the photos contradict each other, or
/// fewer than 4 features are known.
pub fn fit(generic: &FaceModel, input: &FitInput, cfg: &FitConfig) -> Result<Fitted> {
    let start = Instant::now();
    let mut timings = BTreeMap::new();
    let mut warnings = Vec::new();
    if input.front.is_none() && input.side.is_none() {
        return Err(Error::Fit("no photo has landmarks".into()));
    }

    // Step 1: global scaling from the front photo's proportions.
    let y_scale = match input.front.as_ref() {
        Some(_) => global_y_scale(generic, input, cfg, &mut warnings)?,
        None => {
            warnings.push("no front photo: global scaling skipped (factor 1)".into());
            1.0
        }
    };
    if input.side.is_none() {
        warnings.push(
            "no side photo: every depth (z) comes from the generic model, marked inferred".into(),
        );
    }
    let scaled = scale_model_y(generic, y_scale);

    // Step 2: projections.
    let (projections, reference_rms) = recover_projections(&scaled, input, cfg, &mut warnings)?;
    timings.insert("projection".to_string(), elapsed_ms(start));

    // Step 3: feature points in 3D.
    let t = Instant::now();
    let lifted = lift_features(&scaled, input, &projections, cfg, &mut warnings);
    let face_height = (scaled.landmark_position(cfg.height_points.0).y()
        - scaled.landmark_position(cfg.height_points.1).y())
    .abs()
    .max(f64::EPSILON);
    let view_disagreement = check_views_agree(input, &projections, face_height, cfg)?;
    check_depth_proportions(&scaled, input, &lifted, cfg)?;
    let features = placed_features(&scaled, &lifted)?;
    timings.insert("features".to_string(), elapsed_ms(t));

    // Step 4: every other vertex.
    let t = Instant::now();
    let (from, to): (Vec<_>, Vec<_>) = features.iter().map(|(_, f)| (f.generic, f.fitted)).unzip();
    let field = DisplacementField::new(&from, &to)?;
    let generic_positions = scaled.positions();
    let (positions, vertex_stats) =
        fit_vertices(&scaled, &generic_positions, &features, &field, cfg);
    timings.insert("vertices".to_string(), elapsed_ms(t));

    // Step 5: muscles against the fitted facemask (eq. 9).
    let t = Instant::now();
    let muscle_solved = fit_muscle_ends(&scaled, &generic_positions, &positions, &field, cfg);
    timings.insert("muscles".to_string(), elapsed_ms(t));

    let mut model = fitted_model(&scaled, &positions, &muscle_solved);

    // Step 6: eyes.
    model.eyes = fit_eyes(&scaled, &model);

    let folds = check_folds(&scaled, &model, &lifted, &cfg.folds, &mut warnings)?;

    let landmarks = landmark_reports(&model, input, &projections, &lifted);
    timings.insert("total".to_string(), elapsed_ms(start));
    Ok(Fitted {
        model,
        report: FitReport {
            y_scale,
            projections,
            reference_rms_px: reference_rms,
            view_disagreement,
            landmarks,
            vertex_solves: vertex_stats,
            muscle_solves: SolveStats::from(&muscle_solved),
            folds,
            timings_ms: timings,
            warnings,
        },
    })
}

/// The fold checks on the fitted mesh ([`folds`]), traced to the landmarks the photos
/// placed; with [`FoldPolicy::Allow`] a folded mesh is kept with a warning.
///
/// # Errors
/// [`Error::Fit`] naming the folds and the landmarks that caused them, when the mesh folds
/// and the policy is [`FoldPolicy::Refuse`].
fn check_folds(
    scaled: &FaceModel,
    model: &FaceModel,
    lifted: &Lifted,
    cfg: &FoldConfig,
    warnings: &mut Vec<String>,
) -> Result<FoldReport> {
    let mut placed: Vec<LandmarkId> = Vec::new();
    for (id, (origin, _)) in lifted {
        let source = match origin {
            FeatureOrigin::Fitted => continue,
            FeatureOrigin::Mirrored => id.mirrored(),
            _ => *id,
        };
        if !placed.contains(&source) {
            placed.push(source);
        }
    }
    let report = find_folds(scaled, model, &placed, cfg);
    if report.folded() {
        match cfg.policy {
            FoldPolicy::Refuse => {
                return Err(Error::Fit(format!(
                    "{}: check those points (a side view's facing, a point on the wrong feature); `facefit fit --allow-folds` writes it anyway",
                    report.summary()
                )))
            }
            FoldPolicy::Allow => warnings.insert(
                0,
                format!(
                    "FOLDED MESH written because folds are allowed: {}",
                    report.summary()
                ),
            ),
        }
    }
    Ok(report)
}

/// Step 2: each photo's projection, recovered from its reference points on the scaled
/// model, and the reprojection RMS of those points.
///
/// # Errors
/// [`Error::Fit`] when a photo shows too few reference points; errors of the recovery.
fn recover_projections(
    scaled: &FaceModel,
    input: &FitInput,
    cfg: &FitConfig,
    warnings: &mut Vec<String>,
) -> Result<(BTreeMap<View, ViewProjection>, BTreeMap<View, f64>)> {
    let mut projections = BTreeMap::new();
    let mut reference_rms = BTreeMap::new();
    for view in View::ALL {
        let Some(obs) = input.view(view) else {
            continue;
        };
        let ids = match view {
            View::Front => &cfg.front_references,
            View::Side => &cfg.side_references,
        };
        let refs = view_references(scaled, view, obs, ids, warnings)?;
        let facing = match view {
            View::Front => Facing::Left,
            View::Side => obs.facing,
        };
        let p = ViewProjection::recover(view, facing, &refs)?;
        reference_rms.insert(view, p.rms_residual(&refs));
        projections.insert(view, p);
    }
    Ok((projections, reference_rms))
}

/// The reference pairs (scaled model point, pixel) of one photo: its configured
/// references, or, when it shows fewer than [`MIN_REFERENCES`] of them, those plus every
/// other midline point it shows (with a warning).
///
/// # Errors
/// [`Error::Fit`] when even the stand-ins do not make [`MIN_REFERENCES`].
fn view_references(
    scaled: &FaceModel,
    view: View,
    obs: &ViewObservations,
    ids: &[LandmarkId],
    warnings: &mut Vec<String>,
) -> Result<Vec<(ModelPoint, PixelPoint)>> {
    let reference = |id: &LandmarkId| {
        obs.points
            .get(id)
            .map(|px| (scaled.landmark_position(*id), *px))
    };
    let mut refs: Vec<(ModelPoint, PixelPoint)> = ids.iter().filter_map(reference).collect();
    if refs.len() < MIN_REFERENCES {
        // Hair over the forehead can hide the glabella and nasion of a profile: the
        // other midline points the photo shows stand in for them. They vary more
        // between faces than the configured references, hence the warning.
        let missing: Vec<String> = ids
            .iter()
            .filter(|id| !obs.points.contains_key(id))
            .map(|id| id.to_string())
            .collect();
        let extra: Vec<LandmarkId> = LandmarkId::all()
            .filter(|id| id.side().is_none() && !ids.contains(id))
            .filter(|id| obs.points.contains_key(id))
            .collect();
        if refs.len() + extra.len() < MIN_REFERENCES {
            return Err(Error::Fit(format!(
                "{view} photo: missing required reference points {}",
                missing.join(", ")
            )));
        }
        refs.extend(extra.iter().filter_map(reference));
        warnings.push(format!(
            "{view} photo: reference points {} not seen; the projection also rests on {}",
            missing.join(", "),
            extra
                .iter()
                .map(|id| id.to_string())
                .collect::<Vec<_>>()
                .join(", ")
        ));
    }
    Ok(refs)
}

/// Fewest features the displacement field and the solves need.
const MIN_FEATURES: usize = 4;

/// The lifted landmarks that are features (every one but those left to the fit), each
/// with its scaled-model position.
///
/// # Errors
/// [`Error::Fit`] when fewer than [`MIN_FEATURES`] are placed.
fn placed_features(scaled: &FaceModel, lifted: &Lifted) -> Result<Vec<(LandmarkId, Feature)>> {
    let features: Vec<(LandmarkId, Feature)> = lifted
        .iter()
        .filter(|(_, (origin, _))| *origin != FeatureOrigin::Fitted)
        .map(|(id, (_, p))| {
            (
                *id,
                Feature {
                    generic: scaled.landmark_position(*id).0,
                    fitted: *p,
                },
            )
        })
        .collect();
    if features.len() < MIN_FEATURES {
        return Err(Error::Fit(format!(
            "only {} landmarks could be placed in 3D; at least {MIN_FEATURES} are needed",
            features.len()
        )));
    }
    Ok(features)
}

/// Step 4: every vertex's fitted position (features' vertices keep their lifted point;
/// the rest by [`place_point`], in parallel; lower lip-seam twins copy their upper twin)
/// and the solves' statistics.
fn fit_vertices(
    scaled: &FaceModel,
    generic_positions: &[Vector3<f64>],
    features: &[(LandmarkId, Feature)],
    field: &DisplacementField,
    cfg: &FitConfig,
) -> (Vec<Vector3<f64>>, SolveStats) {
    let feature_list: Vec<Feature> = features.iter().map(|(_, f)| *f).collect();
    let mut fixed: BTreeMap<usize, Vector3<f64>> = BTreeMap::new();
    for (id, f) in features {
        fixed.insert(scaled.landmark_vertex(*id), f.fitted);
    }
    let solved: Vec<Option<displacement::Solved>> = generic_positions
        .par_iter()
        .enumerate()
        .map(|(i, p0)| {
            if fixed.contains_key(&i) {
                None
            } else {
                Some(place_point(p0, field, &feature_list, cfg))
            }
        })
        .collect();
    let mut positions: Vec<Vector3<f64>> = solved
        .iter()
        .enumerate()
        .map(|(i, s)| match s {
            Some(s) => s.position,
            None => fixed[&i],
        })
        .collect();
    // A lower seam twin takes its upper twin's place, so the fitted lips stay closed at
    // rest (the stomion is a feature; its twin would otherwise get the smooth field's
    // estimate).
    for &[u, l] in &scaled.rig.lip_seam {
        if let Some(&p) = positions.get(u as usize) {
            if let Some(twin) = positions.get_mut(l as usize) {
                *twin = p;
            }
        }
    }
    let vertex_stats = SolveStats::from(&solved.iter().flatten().copied().collect::<Vec<_>>());
    (positions, vertex_stats)
}

/// Step 5 (eq. 9): every muscle end (head, tail, muscle by muscle) placed against the
/// whole fitted facemask as features (each lip-seam pair once).
fn fit_muscle_ends(
    scaled: &FaceModel,
    generic_positions: &[Vector3<f64>],
    positions: &[Vector3<f64>],
    field: &DisplacementField,
    cfg: &FitConfig,
) -> Vec<displacement::Solved> {
    // Lower lip-seam twins repeat their upper twin: as features they would count the lip
    // line twice.
    let twins: std::collections::BTreeSet<usize> =
        scaled.rig.lip_seam.iter().map(|p| p[1] as usize).collect();
    let mask: Vec<Feature> = generic_positions
        .iter()
        .zip(positions)
        .enumerate()
        .filter(|(i, _)| !twins.contains(i))
        .map(|(_, (g, f))| Feature {
            generic: *g,
            fitted: *f,
        })
        .collect();
    let ends: Vec<Vector3<f64>> = scaled
        .muscles
        .iter()
        .flat_map(|m| [m.head.0, m.tail.0])
        .collect();
    ends.par_iter()
        .map(|p0| place_point(p0, field, &mask, cfg))
        .collect()
}

/// The scaled model with the fitted vertices and muscle ends (eyes not yet fitted).
fn fitted_model(
    scaled: &FaceModel,
    positions: &[Vector3<f64>],
    muscle_solved: &[displacement::Solved],
) -> FaceModel {
    let mut model = scaled.clone();
    for (v, p) in model.vertices.iter_mut().zip(positions) {
        *v = ModelPoint(*p);
    }
    for (m, pair) in model.muscles.iter_mut().zip(muscle_solved.chunks(2)) {
        m.head = ModelPoint(pair[0].position);
        m.tail = ModelPoint(pair[1].position);
    }
    model.sync_landmark_positions();
    model
}

/// One point by the configured [`VertexFit`].
fn place_point(
    p0: &Vector3<f64>,
    field: &DisplacementField,
    features: &[Feature],
    cfg: &FitConfig,
) -> displacement::Solved {
    let initial = field.apply(p0);
    match cfg.vertex_fit {
        VertexFit::VectorDisplacement => solve_point(p0, &initial, features, &cfg.lm),
        VertexFit::SmoothField => displacement::Solved {
            position: initial,
            cost: 0.0,
            iterations: 0,
            termination: Termination::NotRefined,
        },
    }
}

/// Eq. 3's factor (h/w)/(h0/w0), measured on the front photo and the generic model.
///
/// When one of the width points is missing (a slightly turned face hides its far zygion,
/// and the operator or a synthetic truth marks it hidden) and the other is a lateral point,
/// the width is twice the seen one's distance from the face's midline (the mean x of the
/// midline points the front photo shows), with a warning: faces are near-symmetric, and the
/// paper's scaling needs only the width's ratio to the height.
///
/// # Errors
/// [`Error::Fit`] when a height point, both width points, or (with one width point) every
/// midline point is missing, or a measured width or height is zero.
fn global_y_scale(
    generic: &FaceModel,
    input: &FitInput,
    cfg: &FitConfig,
    warnings: &mut Vec<String>,
) -> Result<f64> {
    let (w0, w1) = cfg.width_points;
    let (h0, h1) = cfg.height_points;
    let seen = |id: LandmarkId| input.seen(View::Front, id);
    let missing_of = |ids: &[LandmarkId]| -> Vec<String> {
        ids.iter()
            .filter(|id| seen(**id).is_none())
            .map(|id| id.to_string())
            .collect()
    };
    let missing_height = missing_of(&[h0, h1]);
    let missing_width = missing_of(&[w0, w1]);
    let width = match (seen(w0), seen(w1)) {
        (Some(a), Some(b)) => Some((a.x - b.x).abs()),
        (Some(p), None) | (None, Some(p)) if w0.mirrored() == w1 => {
            let mids: Vec<f64> = LandmarkId::all()
                .filter(|id| id.side().is_none())
                .filter_map(|id| seen(id).map(|q| q.x))
                .collect();
            (!mids.is_empty()).then(|| {
                let mid = mids.iter().sum::<f64>() / mids.len() as f64;
                let (shown, hidden) = if seen(w0).is_some() {
                    (w0, w1)
                } else {
                    (w1, w0)
                };
                warnings.push(format!(
                    "front photo: {hidden} not seen; the face's width is {shown}'s distance \
                     from the midline, doubled"
                ));
                2.0 * (p.x - mid).abs()
            })
        }
        _ => None,
    };
    let (Some(w), true) = (width, missing_height.is_empty()) else {
        let mut missing = if width.is_none() {
            missing_width
        } else {
            Vec::new()
        };
        missing.extend(missing_height);
        return Err(Error::Fit(format!(
            "front photo: missing required points {} (needed for the face's proportions)",
            missing.join(", ")
        )));
    };
    let get = |id: LandmarkId| seen(id).unwrap_or_default();
    let (c, d) = (get(h0), get(h1));
    let h = (c.y - d.y).abs();
    let gw = (generic.landmark_position(w0).x() - generic.landmark_position(w1).x()).abs();
    let gh = (generic.landmark_position(h0).y() - generic.landmark_position(h1).y()).abs();
    if !(w > 0.0 && h > 0.0 && gw > 0.0 && gh > 0.0) {
        return Err(Error::Fit(format!(
            "front photo: face width {w:.1} px or height {h:.1} px is zero ({w0}-{w1}, {h0}-{h1})"
        )));
    }
    Ok((h / w) / (gh / gw))
}

/// The RMS height disagreement between the two photos over the points both show, as a
/// fraction of the face height.
///
/// # Errors
/// [`Error::Fit`] naming the worst point when it exceeds `cfg.max_view_disagreement`.
fn check_views_agree(
    input: &FitInput,
    projections: &BTreeMap<View, ViewProjection>,
    face_height: f64,
    cfg: &FitConfig,
) -> Result<f64> {
    let (Some(pf), Some(ps)) = (projections.get(&View::Front), projections.get(&View::Side)) else {
        return Ok(0.0);
    };
    let mut worst: Option<(LandmarkId, f64)> = None;
    let mut sum = 0.0;
    let mut n = 0usize;
    for id in LandmarkId::all() {
        if let (Some(a), Some(b)) = (input.seen(View::Front, id), input.seen(View::Side, id)) {
            let d = (pf.unproject(a).1 - ps.unproject(b).1) / face_height;
            sum += d * d;
            n += 1;
            if worst.is_none_or(|(_, w)| d.abs() > w) {
                worst = Some((id, d.abs()));
            }
        }
    }
    let rms = if n == 0 { 0.0 } else { (sum / n as f64).sqrt() };
    if rms > cfg.max_view_disagreement {
        let (id, w) = worst.unwrap_or((cfg.height_points.0, rms));
        return Err(Error::Fit(format!(
            "the photos contradict each other: points shown in both differ in height by {:.0}% of the face height on average (limit {:.0}%), worst {id} by {:.0}%; are they of the same face, and are the points right?",
            rms * 100.0,
            cfg.max_view_disagreement * 100.0,
            w * 100.0
        )));
    }
    Ok(rms)
}

/// The side photo's depth extent against the generic model's, over the points it shows.
///
/// # Errors
/// [`Error::Fit`] when the ratio is outside `cfg.depth_ratio_range`.
fn check_depth_proportions(
    scaled: &FaceModel,
    input: &FitInput,
    lifted: &Lifted,
    cfg: &FitConfig,
) -> Result<()> {
    let Some(side) = input.side.as_ref() else {
        return Ok(());
    };
    let (mut lo, mut hi, mut glo, mut ghi) = (
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
    );
    for id in side.points.keys() {
        if let Some((_, p)) = lifted.get(id) {
            lo = lo.min(p.z);
            hi = hi.max(p.z);
            let g = scaled.landmark_position(*id).z();
            glo = glo.min(g);
            ghi = ghi.max(g);
        }
    }
    /// Below this depth extent (mm) the side photo shows too few points to judge.
    const MIN_EXTENT_MM: f64 = 10.0;
    if ghi - glo < MIN_EXTENT_MM {
        return Ok(());
    }
    let ratio = (hi - lo) / (ghi - glo);
    let (min, max) = cfg.depth_ratio_range;
    if !(min..=max).contains(&ratio) {
        return Err(Error::Fit(format!(
            "the photos contradict each other: the side photo makes the face {ratio:.2} times as deep (for its height) as the front photo and the generic face allow (accepted {min}..{max}); is the side photo stretched, or of someone else?"
        )));
    }
    Ok(())
}

/// Eyeballs follow the eye landmarks: the radius scales with the eye's width
/// (endocanthion to exocanthion) and the centre keeps its offset from the pupil, scaled.
fn fit_eyes(scaled: &FaceModel, fitted: &FaceModel) -> BTreeMap<Side, Eye> {
    let mut eyes = BTreeMap::new();
    for (side, eye) in &scaled.eyes {
        let l = |p| LandmarkId::Lateral(*side, p);
        let width = |m: &FaceModel| {
            m.landmark_position(l(Lateral::Exocanthion))
                .distance(m.landmark_position(l(Lateral::Endocanthion)))
        };
        let ratio = width(fitted) / width(scaled).max(f64::EPSILON);
        let pupil0 = scaled.landmark_position(l(Lateral::Pupil)).0;
        let pupil = fitted.landmark_position(l(Lateral::Pupil)).0;
        eyes.insert(
            *side,
            Eye {
                centre: ModelPoint(pupil + (eye.centre.0 - pupil0) * ratio),
                radius: eye.radius * ratio,
            },
        );
    }
    eyes
}

fn landmark_reports(
    model: &FaceModel,
    input: &FitInput,
    projections: &BTreeMap<View, ViewProjection>,
    lifted: &Lifted,
) -> BTreeMap<LandmarkId, LandmarkReport> {
    LandmarkId::all()
        .map(|id| {
            let position = model.landmark_position(id);
            let mut residual_px = BTreeMap::new();
            for (view, p) in projections {
                if let Some(px) = input.seen(*view, id) {
                    residual_px.insert(*view, p.project(&position.0).distance(px));
                }
            }
            let origin = lifted.get(&id).map_or(FeatureOrigin::Fitted, |(o, _)| *o);
            (
                id,
                LandmarkReport {
                    origin,
                    position,
                    residual_px,
                },
            )
        })
        .collect()
}

#[cfg(test)]
mod tests;
