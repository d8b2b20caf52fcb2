//! The invariants every landmark file holds, whether loaded, built in memory or about to be
//! saved: at least one view, `facing` on the side view only, points inside their declared
//! image, confidences in [0, 1] on auto points only, no NaN or infinity.

use super::{Observation, PointObservations, Seen, Source, ViewInfo, Views};
use crate::geometry::{Facing, Side, View};
use crate::landmarks::lenient::NonFinite;
use crate::landmarks::scheme::LandmarkId;
use crate::numeric::Shown;
use std::collections::BTreeMap;

/// Checks the invariants a parsed or constructed file must hold, returning a message
/// without the file name.
pub(super) fn validate(
    views: &Views,
    points: &BTreeMap<LandmarkId, PointObservations>,
) -> std::result::Result<(), String> {
    if views.front.is_none() && views.side.is_none() {
        return Err("views: declares neither a front nor a side view".into());
    }
    for view in View::ALL {
        let Some(info) = views.get(view) else {
            continue;
        };
        if info.width == 0 || info.height == 0 {
            return Err(format!(
                "views.{view}: the image is {}x{} pixels; width and height must be positive",
                info.width, info.height
            ));
        }
        match (view, info.facing) {
            (View::Side, None) => {
                return Err(
                    "views.side: 'facing' is missing (where the nose points: 'left' or 'right')"
                        .into(),
                )
            }
            (View::Front, Some(_)) => {
                return Err("views.front: 'facing' is only for the side view".into())
            }
            _ => {}
        }
    }
    for (id, obs) in points {
        if obs.is_empty() {
            return Err(format!(
                "point '{id}' has no observation; give front and/or side, or remove it"
            ));
        }
        for view in View::ALL {
            let Some(o) = obs.get(view) else {
                continue;
            };
            let at = format!("point '{id}' {view}");
            let Some(info) = views.get(view) else {
                return Err(format!("{at}: the file declares no {view} view in 'views'"));
            };
            match o {
                Observation::Hidden { .. } => {}
                Observation::Seen(s) => seen(&at, view, info, *id, s)?,
            }
        }
    }
    Ok(())
}

/// Checks one seen observation `s` of point `id` in `view` (`at` names both): on the
/// near side, on the image, and a confidence only on an auto point, within [0, 1].
fn seen(
    at: &str,
    view: View,
    info: &ViewInfo,
    id: LandmarkId,
    s: &Seen,
) -> std::result::Result<(), String> {
    far_side(view, info.facing, id)?;
    let p = s.position;
    for (axis, value, limit) in [("x", p.x, info.width), ("y", p.y, info.height)] {
        if let Some(nf) = non_finite(value) {
            return Err(format!("{at}: {axis} is {}", nf.describe()));
        }
        if !(0.0..=f64::from(limit)).contains(&value) {
            return Err(format!(
                "{at}: {axis} = {} is off the image (0 to {limit} for {} {}x{})",
                Shown(value),
                info.image,
                info.width,
                info.height
            ));
        }
    }
    if let Some(c) = s.confidence {
        if s.source != Source::Auto {
            return Err(format!(
                "{at}: confidence is only for auto points, this one is {}",
                s.source
            ));
        }
        if let Some(nf) = non_finite(c) {
            return Err(format!("{at}: confidence is {}", nf.describe()));
        }
        if !(0.0..=1.0).contains(&c) {
            return Err(format!("{at}: confidence = {} is outside [0, 1]", Shown(c)));
        }
    }
    Ok(())
}

/// Refuses a point seen in a side view on the head's far side: its facing says the photo
/// shows the other side, so either the facing or the point's name is wrong, and a fit of
/// both tears the face.
fn far_side(view: View, facing: Option<Facing>, id: LandmarkId) -> std::result::Result<(), String> {
    let (View::Side, Some(facing), LandmarkId::Lateral(side, _)) = (view, facing, id) else {
        return Ok(());
    };
    let near = match facing {
        Facing::Left => Side::Left,
        Facing::Right => Side::Right,
    };
    if side == near {
        return Ok(());
    }
    Err(format!(
        "point '{id}' side: seen on the subject's {} side, but views.side.facing is '{}', which shows the {} side; set the facing the nose points, or mark the point hidden",
        side.name(),
        near.name(),
        near.name()
    ))
}

fn non_finite(v: f64) -> Option<NonFinite> {
    if v.is_nan() {
        Some(NonFinite::NaN)
    } else if v == f64::INFINITY {
        Some(NonFinite::PositiveInfinity)
    } else if v == f64::NEG_INFINITY {
        Some(NonFinite::NegativeInfinity)
    } else {
        None
    }
}
