//! Re-detection from the review page: the detector is run again on a subject with every
//! point the operator placed as a constraint, through the same library path `facefit
//! detect` takes when re-run on an existing landmark file
//! ([`crate::detect::detect_images_with`] with the file as the existing one, whose merge
//! keeps every `manual` point exactly), and the result is saved as the page's other edits
//! are ([`store::replace`]: ETag-checked, previous file as `.bak`, atomic).
//!
//! Why the page asks the server rather than moving points itself: the detector is what
//! knows where the rest of the face lies given the operator's pins (the profile's chain
//! around a placed nose tip, the eyelids between placed canthi), so each correction places
//! the other points too. The answer lists every observation that changed, before and after,
//! so the page can highlight them and undo the whole re-detection as one step.
//!
//! The operator may also turn the side view round first ([`Turn::Flip`]) when the detector
//! read the profile facing the wrong way: [`LandmarkFile::flip_facing`] renames their side
//! points and fixes the facing, and the re-detection then reads the photo that way only.

use super::photos::{Missing, PhotoCache};
use super::store::{self, Loaded, SaveError};
use crate::detect::prior::{Rotation, ShapePrior};
use crate::detect::{detect_images_with, DetectConfig};
use crate::error::{Error, Result};
use crate::geometry::{PixelPoint, View};
use crate::landmarks::file::{LandmarkFile, Observation};
use crate::landmarks::scheme::{visible_in, LandmarkId};
use crate::model::FaceModel;
use std::path::Path;
use std::time::Instant;

/// Whether the side view is turned round before re-detecting.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Turn {
    /// Keep the facing (the detector may still choose, unless the operator fixed it).
    Keep,
    /// Turn the side view round ([`LandmarkFile::flip_facing`]), then re-detect.
    Flip,
}

/// One observation a re-detection changed.
#[derive(Clone, Debug, PartialEq)]
pub struct Moved {
    /// The landmark.
    pub id: LandmarkId,
    /// The photo.
    pub view: View,
    /// Its observation before (`None`: there was none).
    pub before: Option<Observation>,
    /// Its observation after (`None`: dropped).
    pub after: Option<Observation>,
}

/// A saved re-detection.
#[derive(Clone, Debug)]
pub struct Redetected {
    /// The file as saved.
    pub loaded: Loaded,
    /// The side view's facing fields before ([`store::facing_fields`]), for an undo.
    pub facing_before: Option<serde_json::Map<String, serde_json::Value>>,
    /// Every observation that changed, in the scheme's order, front before side.
    pub moved: Vec<Moved>,
    /// The detector's warnings (a view that showed no face and kept its points, an
    /// uncertain facing).
    pub warnings: Vec<String>,
    /// Milliseconds the photos' reading, the detection and the save took.
    pub elapsed_ms: f64,
}

/// Every observation that differs between `old` and `new`.
fn changes(old: &LandmarkFile, new: &LandmarkFile) -> Vec<Moved> {
    View::ALL
        .into_iter()
        .flat_map(|view| {
            LandmarkId::all().filter_map(move |id| {
                let (before, after) = (
                    old.observation(id, view).copied(),
                    new.observation(id, view).copied(),
                );
                (before != after).then_some(Moved {
                    id,
                    view,
                    before,
                    after,
                })
            })
        })
        .collect()
}

/// Re-runs detection on the subject at `path` when its ETag is still `expected` (after
/// turning the side view round for [`Turn::Flip`]) and saves the merged result. Manual
/// points are kept exactly. A view whose photo shows no face keeps its points as they were
/// and is named in the warnings.
///
/// # Errors
/// [`SaveError::Stale`] when the file changed since `expected` (nothing written);
/// [`SaveError::Refused`] when no photo shows a face (nothing written, every point kept), a
/// turned side view shows none, a photo cannot be read or is not the one the file was made
/// for, or the disk fails.
pub fn redetect(
    path: &Path,
    expected: &str,
    turn: Turn,
    generic: &FaceModel,
    cfg: &DetectConfig,
    cache: &PhotoCache,
) -> Result<Redetected, SaveError> {
    let start = Instant::now();
    let old = store::load_expected(path, expected)?;
    let existing = match turn {
        Turn::Keep => old.file.clone(),
        Turn::Flip => old.file.flip_facing()?,
    };
    let photos = cache.photos(&existing, path, Missing::Refuse)?;
    let subject = existing.subject.clone();
    let outcome = detect_images_with(&photos, Some(existing), path, &subject, generic, cfg)?;
    let mut warnings = outcome.warnings;
    if let Some(photo) = &outcome.no_face {
        if turn == Turn::Flip && photos.side.as_ref().is_some_and(|s| &s.path == photo) {
            return Err(Error::NoFace(photo.clone()).into());
        }
        warnings.push(format!(
            "{}: no face found; its points are kept as they were",
            photo.display()
        ));
    }
    let moved = changes(&old.file, &outcome.file);
    let old_file = old.file.clone();
    let loaded = if moved.is_empty() && turn == Turn::Keep {
        old
    } else {
        store::replace(path, &old, outcome.file)?
    };
    Ok(Redetected {
        facing_before: store::facing_fields(&old_file),
        loaded,
        moved,
        warnings,
        elapsed_ms: start.elapsed().as_secs_f64() * 1e3,
    })
}

/// Weight of an anchor nothing vouches for (an `inferred` point or an `auto` one without
/// confidence) in [`prior_positions`]: small but not zero, so a view of such points alone
/// still places the missing ones.
const UNVOUCHED_WEIGHT: f64 = 0.05;

/// Where the generic face puts each point a view shows but the file lacks: the detector's
/// shape prior ([`ShapePrior`]) aligned through the points the view has, weighted by how
/// much the review trusts them, and clamped onto the photo. The page offers them as points
/// to add, ready to drag. A view with fewer than two seen points gives none.
pub fn prior_positions(
    file: &LandmarkFile,
    generic: &FaceModel,
) -> Vec<(LandmarkId, View, PixelPoint)> {
    let mut out = Vec::new();
    for view in View::ALL {
        let Some(info) = file.view(view) else {
            continue;
        };
        let facing = file.facing();
        let prior = ShapePrior::new(generic, view, facing);
        let anchors: Vec<(LandmarkId, PixelPoint, f64)> = file
            .observations_in(view)
            .filter_map(|(id, o)| {
                o.position()
                    .map(|p| (id, p, store::trust(o).max(UNVOUCHED_WEIGHT)))
            })
            .collect();
        let rotation = match view {
            View::Front => Rotation::Fitted,
            View::Side => Rotation::None,
        };
        let Some(sim) = prior.align(&anchors, rotation) else {
            continue;
        };
        for id in LandmarkId::all() {
            if !visible_in(view, facing, id) || file.observation(id, view).is_some() {
                continue;
            }
            let p = sim.apply(prior.get(id));
            let x = p.x.clamp(0.0, f64::from(info.width));
            let y = p.y.clamp(0.0, f64::from(info.height));
            out.push((id, view, PixelPoint::new(x, y)));
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::landmarks::file::Source;
    use crate::landmarks::scheme::Midline;
    use crate::model::generic::bundled_generic;

    /// The bundled sample detected once, in a temporary folder.
    fn detected_sample() -> (tempfile::TempDir, std::path::PathBuf) {
        let dir = tempfile::tempdir().unwrap();
        for f in ["front.png", "side.png"] {
            std::fs::copy(crate::sample::sample_dir().join(f), dir.path().join(f)).unwrap();
        }
        let path = dir.path().join("landmarks.json");
        let photos = crate::detect::Photos {
            front: Some(dir.path().join("front.png")),
            side: Some(dir.path().join("side.png")),
        };
        let generic = bundled_generic().unwrap();
        let out =
            crate::detect::detect_files(&photos, &path, "s001", &generic, &DetectConfig::default())
                .unwrap();
        out.file.save(&path).unwrap();
        (dir, path)
    }

    #[test]
    fn a_redetection_keeps_the_manual_point_moves_others_and_keeps_a_backup() {
        let (_dir, path) = detected_sample();
        let nose = LandmarkId::Midline(Midline::Pronasale);
        let l = store::load(&path).unwrap();
        let was = l.file.seen(nose, View::Side).unwrap();
        let placed = PixelPoint::new(was.x - 12.0, was.y + 9.0);
        let mut file = l.file.clone();
        file.set(nose, View::Side, Observation::manual(placed));
        let l = store::replace(&path, &l, file).unwrap();
        let before = std::fs::read(&path).unwrap();
        let generic = bundled_generic().unwrap();
        let r = redetect(
            &path,
            &l.etag,
            Turn::Keep,
            &generic,
            &DetectConfig::default(),
            &PhotoCache::new(),
        )
        .unwrap();
        assert_eq!(
            r.loaded.file.observation(nose, View::Side),
            Some(&Observation::manual(placed))
        );
        assert!(
            r.moved.iter().any(|m| m.view == View::Side),
            "{:?}",
            r.moved
        );
        assert!(r.moved.iter().all(|m| (m.id, m.view) != (nose, View::Side)));
        assert_eq!(std::fs::read(store::backup_path(&path)).unwrap(), before);
        // The ETag it was based on is now stale.
        let again = redetect(
            &path,
            &l.etag,
            Turn::Keep,
            &generic,
            &DetectConfig::default(),
            &PhotoCache::new(),
        );
        assert!(matches!(again, Err(SaveError::Stale { .. })));
    }

    #[test]
    fn turning_the_side_round_reads_the_profile_the_other_way_and_says_who_chose() {
        let (_dir, path) = detected_sample();
        let l = store::load(&path).unwrap();
        let facing = l.file.facing();
        let generic = bundled_generic().unwrap();
        let r = redetect(
            &path,
            &l.etag,
            Turn::Flip,
            &generic,
            &DetectConfig::default(),
            &PhotoCache::new(),
        );
        match r {
            Ok(r) => {
                let side = r.loaded.file.view(View::Side).unwrap();
                assert_ne!(r.loaded.file.facing(), facing);
                assert_eq!(side.facing_source, Some(Source::Manual));
                // Turned back, the detector reads it as at first and the operator's choice
                // stands.
                let back = redetect(
                    &path,
                    &r.loaded.etag,
                    Turn::Flip,
                    &generic,
                    &DetectConfig::default(),
                    &PhotoCache::new(),
                )
                .unwrap();
                assert_eq!(back.loaded.file.facing(), facing);
            }
            // A silhouette that shows no face the other way round is refused, file kept.
            Err(e) => {
                assert!(e.to_string().contains("side.png"), "{e}");
                assert_eq!(store::load(&path).unwrap().etag, l.etag);
            }
        }
    }
}
