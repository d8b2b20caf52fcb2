//! Feature points lifted to 3D (paper eq. 5, `docs/method.md` step 3): x from the front
//! photo, z from the side, y their mean; a point one photo shows takes its missing
//! coordinate from its mirror twin or the scaled generic model, and a point neither shows
//! is mirrored or left to the vertex fit, as [`FitConfig`] says.

use super::projection::ViewProjection;
use super::{FeatureOrigin, FitConfig, FitInput, MissingSide};
use crate::geometry::View;
use crate::landmarks::scheme::LandmarkId;
use crate::model::FaceModel;
use nalgebra::Vector3;
use std::collections::BTreeMap;

/// A landmark's 3D position and how it was obtained.
pub(super) type Lifted = BTreeMap<LandmarkId, (FeatureOrigin, Vector3<f64>)>;

/// Eq. 5 for every landmark, completing one-view points as `FitConfig` says.
pub(super) fn lift_features(
    scaled: &FaceModel,
    input: &FitInput,
    projections: &BTreeMap<View, ViewProjection>,
    cfg: &FitConfig,
    warnings: &mut Vec<String>,
) -> Lifted {
    let obs = |view: View, id: LandmarkId| -> Option<(f64, f64)> {
        let p = projections.get(&view)?;
        input.seen(view, id).map(|px| p.unproject(px))
    };
    let mut out = BTreeMap::new();
    lift_seen_in_both(&obs, &mut out);
    lift_seen_in_one(scaled, &obs, &mut out);
    place_unseen(cfg, &mut out, warnings);
    out
}

/// Pass 1: everything both photos show, x from the front, z from the side, y their mean.
fn lift_seen_in_both(obs: &dyn Fn(View, LandmarkId) -> Option<(f64, f64)>, out: &mut Lifted) {
    for id in LandmarkId::all() {
        let front = obs(View::Front, id);
        let side = obs(View::Side, id);
        if let (Some((x, y1)), Some((z, y2))) = (front, side) {
            out.insert(
                id,
                (
                    FeatureOrigin::BothViews,
                    Vector3::new(x, 0.5 * (y1 + y2), z),
                ),
            );
        }
    }
}

/// Pass 2: one-view points, the missing coordinate from the mirror twin (lifted in pass
/// 1) or the scaled generic model.
fn lift_seen_in_one(
    scaled: &FaceModel,
    obs: &dyn Fn(View, LandmarkId) -> Option<(f64, f64)>,
    out: &mut Lifted,
) {
    for id in LandmarkId::all() {
        if out.contains_key(&id) {
            continue;
        }
        let generic = scaled.landmark_position(id).0;
        let twin = out.get(&id.mirrored()).map(|(_, p)| *p);
        let lifted = match (obs(View::Front, id), obs(View::Side, id)) {
            (Some((x, y)), None) => Some(match (twin, id.side()) {
                (Some(t), Some(_)) => (FeatureOrigin::OneViewMirrored, Vector3::new(x, y, t.z)),
                _ => (FeatureOrigin::OneViewGeneric, Vector3::new(x, y, generic.z)),
            }),
            (None, Some((z, y))) => Some(match (twin, id.side()) {
                (Some(t), Some(_)) => (FeatureOrigin::OneViewMirrored, Vector3::new(-t.x, y, z)),
                _ => (FeatureOrigin::OneViewGeneric, Vector3::new(generic.x, y, z)),
            }),
            _ => None,
        };
        if let Some(l) = lifted {
            out.insert(id, l);
        }
    }
}

/// Pass 3: points no photo shows, mirrored from their twin or left to the fit as
/// [`MissingSide`] says, with a warning naming each group.
fn place_unseen(cfg: &FitConfig, out: &mut Lifted, warnings: &mut Vec<String>) {
    let mut mirrored = Vec::new();
    for id in LandmarkId::all() {
        if out.contains_key(&id) {
            continue;
        }
        // A twin that no photo shows either has no position to mirror: both are fitted.
        let twin = out
            .get(&id.mirrored())
            .filter(|(origin, _)| *origin != FeatureOrigin::Fitted);
        match (cfg.missing_side, twin) {
            (MissingSide::Mirror, Some((_, twin))) if id.side().is_some() => {
                out.insert(
                    id,
                    (
                        FeatureOrigin::Mirrored,
                        Vector3::new(-twin.x, twin.y, twin.z),
                    ),
                );
                mirrored.push(id.to_string());
            }
            _ => {
                out.insert(id, (FeatureOrigin::Fitted, Vector3::zeros()));
            }
        }
    }
    if !mirrored.is_empty() {
        warnings.push(format!(
            "mirrored from the other side: {}",
            mirrored.join(", ")
        ));
    }
    let unseen: Vec<String> = out
        .iter()
        .filter(|(_, (o, _))| *o == FeatureOrigin::Fitted)
        .map(|(id, _)| id.to_string())
        .collect();
    if !unseen.is_empty() {
        warnings.push(format!(
            "not seen in any photo, placed by the fit: {}",
            unseen.join(", ")
        ));
    }
}
