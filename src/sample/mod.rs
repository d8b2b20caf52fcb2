//! The bundled sample subject of `facefit demo` (`data/samples/s001/`): one subject of
//! `facefit synth`, made by the command line in `scripts/make_sample.sh` (front.png,
//! side.png and truth.json, exactly as synth writes them).
//!
//! Why synth and no hand-made subject: the sample is then one of the people the detector
//! and the fitter are measured on, its truth is exact by synth's construction, and
//! re-running one command remakes it when the renderer changes (tests/sample.rs checks
//! that the shipped bytes are what that command makes). The truth file is itself a valid
//! landmark file (source `truth`), so `facefit fit data/samples/s001/truth.json` works;
//! [`sample_landmarks`] gives its seen points as an operator's manual file for tests that
//! need one. [`known`] holds the other known subjects: a smooth, known deformation of the
//! generic model with its landmarks projected exactly.

pub mod known;

use crate::error::Result;
use crate::geometry::{PixelPoint, View};
use crate::landmarks::file::{LandmarkFile, Source};
use crate::landmarks::scheme::LandmarkId;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// The sample's subject id and folder name.
pub const SAMPLE_ID: &str = "s001";

/// The sample's folder in the source tree.
pub fn sample_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("data/samples")
        .join(SAMPLE_ID)
}

/// The sample's truth file (a landmark file with source `truth`, the mesh and cameras).
pub fn sample_truth_path() -> PathBuf {
    sample_dir().join(crate::synth::TRUTH_FILE)
}

/// The sample's seen truth points as a plain landmark file: every point seen in a view
/// becomes a manual observation at its exact pixel; hidden points and the truth's extras
/// (mesh, cameras, synth parameters) are left out. What an operator who placed every
/// visible point perfectly would save.
///
/// # Errors
/// As [`LandmarkFile::load`] for the shipped truth file.
pub fn sample_landmarks() -> Result<LandmarkFile> {
    landmarks_from_truth(&LandmarkFile::load(&sample_truth_path())?)
}

/// [`sample_landmarks`] for any truth file.
///
/// # Errors
/// As [`LandmarkFile::from_positions`] (not expected for a valid truth file).
pub fn landmarks_from_truth(truth: &LandmarkFile) -> Result<LandmarkFile> {
    let mut positions: BTreeMap<LandmarkId, [Option<PixelPoint>; 2]> = BTreeMap::new();
    for (i, view) in View::ALL.into_iter().enumerate() {
        for (id, obs) in truth.observations_in(view) {
            if let Some(p) = obs.position() {
                positions.entry(id).or_default()[i] = Some(p);
            }
        }
    }
    LandmarkFile::from_positions(
        truth.subject.clone(),
        truth.views.clone(),
        Source::Manual,
        &positions,
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_sample_landmarks_are_the_truths_seen_points_marked_manual() {
        let truth = LandmarkFile::load(&sample_truth_path()).unwrap();
        let file = sample_landmarks().unwrap();
        assert_eq!(file.subject, SAMPLE_ID);
        assert_eq!(file.views, truth.views);
        assert!(file.extra().is_empty());
        let mut seen = 0;
        for view in View::ALL {
            for (id, obs) in truth.observations_in(view) {
                let got = file.points.get(&id).and_then(|o| o.get(view));
                match obs.position() {
                    Some(p) => {
                        seen += 1;
                        let got = got.unwrap_or_else(|| panic!("{id:?} {view} missing"));
                        assert_eq!(got.position(), Some(p));
                        assert_eq!(got.source(), Source::Manual);
                    }
                    None => assert!(got.is_none(), "{id:?} {view} hidden in the truth"),
                }
            }
        }
        // Both views of a clean pair show most of the 35 points.
        assert!(seen > 35, "{seen} seen points");
    }
}
