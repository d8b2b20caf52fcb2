//! Merging a detector re-run into an existing file: the operator's `manual` (and `truth`)
//! observations are kept exactly, `auto` and `inferred` ones give way to the proposal.

use super::photo::short_hash;
use super::{LandmarkFile, Source};
use crate::error::{Error, Result};
use crate::geometry::{Facing, Side, View};
use crate::landmarks::scheme::LandmarkId;
use std::path::PathBuf;

impl LandmarkFile {
    /// Merges a new proposal (a detector re-run) into this file. Per point and view: an
    /// observation here that is `manual` or `truth` is kept exactly; an `auto` or `inferred`
    /// one is replaced by the proposal's when it has one; one the proposal lacks is kept;
    /// one only the proposal has is added. Views and the subject are taken from this file,
    /// views only the proposal declares are added, and a missing hash is filled in. The side
    /// view's facing is the proposal's (the detector chose it with the operator's points as
    /// constraints) unless an operator set it here (`facing_source` manual); when it turns, the estimates of the side the photo no longer shows are
    /// dropped, since they name the wrong side.
    ///
    /// # Errors
    /// [`Error::Image`] naming the photo when a view is declared in both with different
    /// sizes or hashes: the points here were placed on another photo.
    pub fn merge(&self, proposed: &LandmarkFile) -> Result<LandmarkFile> {
        let mut merged = self.clone();
        for view in View::ALL {
            let (mine, theirs) = (merged.views.get_mut(view), proposed.views.get(view));
            match (mine.as_mut(), theirs) {
                (_, None) => {}
                (None, Some(t)) => *mine = Some(t.clone()),
                (Some(m), Some(t)) => {
                    let mismatch = |detail: String| {
                        Error::Image {
                        path: PathBuf::from(&m.image),
                        message: format!(
                            "the existing landmarks were made for another photo ({view} view: {detail})"
                        ),
                    }
                    };
                    if (m.width, m.height) != (t.width, t.height) {
                        return Err(mismatch(format!(
                            "{}x{} in the existing file, {}x{} in the proposal",
                            m.width, m.height, t.width, t.height
                        )));
                    }
                    match (&m.sha256, &t.sha256) {
                        (Some(a), Some(b)) if !a.eq_ignore_ascii_case(b) => {
                            return Err(mismatch(format!(
                                "sha256 {} in the existing file, {} in the proposal",
                                short_hash(a),
                                short_hash(b)
                            )))
                        }
                        (None, Some(b)) => m.sha256 = Some(b.clone()),
                        _ => {}
                    }
                    let operator_set = m.facing_source == Some(Source::Manual);
                    if view == View::Side && t.facing.is_some() && !operator_set {
                        m.facing = t.facing;
                        m.facing_confidence = t.facing_confidence;
                        m.facing_source = t.facing_source;
                    }
                }
            }
        }
        drop_far_side_estimates(&mut merged);
        for (id, theirs) in &proposed.points {
            let mine = merged.points.entry(*id).or_default();
            for view in View::ALL {
                let Some(t) = theirs.get(view) else {
                    continue;
                };
                let replace = mine.get(view).is_none_or(|m| m.source().is_replaceable());
                if replace {
                    mine.set(view, Some(*t));
                }
            }
        }
        for (k, v) in &proposed.extra {
            merged.extra.entry(k.clone()).or_insert_with(|| v.clone());
        }
        Ok(merged)
    }
}

impl LandmarkFile {
    /// Turns the side view's facing round, as an operator does when the detector read the
    /// profile the wrong way: the facing becomes the other one, set by the operator
    /// (`facing_source` manual, no confidence), so a re-detection reads the photo that way
    /// round only. The operator's lateral points in the side photo keep their places under
    /// the other side's names (what they marked is where it is; only the side it belongs
    /// to was wrong), and the estimates of the side the photo now hides are dropped for the
    /// detector to place again. The front view is untouched.
    ///
    /// # Errors
    /// [`Error::Setting`] when the file has no side view.
    pub fn flip_facing(&self) -> Result<LandmarkFile> {
        let mut flipped = self.clone();
        let Some(side) = flipped.views.side.as_mut() else {
            return Err(Error::Setting(format!(
                "{}: no side view to turn round",
                self.subject
            )));
        };
        side.facing = Some(match side.facing.unwrap_or_default() {
            Facing::Left => Facing::Right,
            Facing::Right => Facing::Left,
        });
        side.facing_confidence = None;
        side.facing_source = Some(Source::Manual);
        let placed: Vec<(LandmarkId, super::Observation)> = flipped
            .points
            .iter()
            .filter(|(id, _)| matches!(id, LandmarkId::Lateral(..)))
            .filter_map(|(id, o)| o.get(View::Side).map(|s| (*id, *s)))
            .filter(|(_, o)| !o.source().is_replaceable())
            .collect();
        for (id, _) in &placed {
            if let Some(o) = flipped.points.get_mut(id) {
                o.set(View::Side, None);
            }
        }
        for (id, o) in placed {
            flipped
                .points
                .entry(id.mirrored())
                .or_default()
                .set(View::Side, Some(o));
        }
        drop_far_side_estimates(&mut flipped);
        Ok(flipped)
    }
}

/// Removes the side view's replaceable observations of points its facing does not show.
fn drop_far_side_estimates(file: &mut LandmarkFile) {
    let Some(facing) = file.views.side.as_ref().and_then(|s| s.facing) else {
        return;
    };
    let near = match facing {
        Facing::Left => Side::Left,
        Facing::Right => Side::Right,
    };
    for (id, obs) in &mut file.points {
        let far = matches!(id, LandmarkId::Lateral(side, _) if *side != near);
        let replaceable = obs
            .get(View::Side)
            .is_some_and(|o| o.source().is_replaceable());
        if far && replaceable {
            obs.set(View::Side, None);
        }
    }
    file.points.retain(|_, o| !o.is_empty());
}
