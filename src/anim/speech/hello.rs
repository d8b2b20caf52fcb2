//! The bundled spoken clip: `data/speech/hello.tsv`, a Rhubarb track of a short greeting,
//! compiled in. `facefit demo` animates it and the review page plays it on the fitted face,
//! so both speak without any file beside the binary; one definition keeps them saying the
//! same thing the same way (blinking as `facefit animate` does, nothing under the speech).

use super::animation::SpeechAnimation;
use super::blink::{BlinkConfig, Blinking};
use super::timeline::CoarticulationConfig;
use super::visemes::VisemeSet;
use super::{rhubarb_tsv, SpeechTrack};
use crate::anim::muscle::Contractions;
use crate::anim::pose::Pose;
use crate::error::Result;
use std::path::Path;

/// The track's text.
const HELLO_TSV: &str = include_str!("../../../data/speech/hello.tsv");
/// Where it lives in the source tree, for messages.
pub const HELLO_PATH: &str = "data/speech/hello.tsv";

/// The poses of the clip at `fps`: the bundled visemes, coarticulated, with the default
/// seeded blinks and no expression under the speech.
///
/// # Errors
/// Only if the bundled track or visemes are broken, which a test rules out.
pub fn hello_poses(fps: f64) -> Result<Vec<Pose>> {
    let visemes = VisemeSet::bundled()?;
    let path = Path::new(HELLO_PATH);
    let raw = rhubarb_tsv::parse(path, HELLO_TSV)?;
    let track = SpeechTrack::resolve(path, &raw, &visemes)?;
    let animation = SpeechAnimation::new(
        &track,
        &visemes,
        &Contractions::new(),
        Blinking::Automatic,
        &CoarticulationConfig::default(),
        &BlinkConfig::default(),
    )?;
    Ok(animation.frame_poses(fps))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_clip_is_the_bundled_track_at_the_asked_rate_and_opens_and_shuts_the_jaw() {
        let poses = hello_poses(12.0).unwrap();
        // The last cue at 2.22 s is held 0.3 s: 2.52 s at 12 fps.
        assert_eq!(poses.len(), 31);
        let widest = poses.iter().map(|p| p.jaw).fold(0.0, f64::max);
        // The clip's one D (wide open) is short: coarticulation leaves it over half open.
        let wide = VisemeSet::bundled().unwrap().shapes["D"].jaw;
        assert!(widest > 0.5 * wide && widest <= wide, "{widest} of {wide}");
        assert!(poses.iter().any(|p| p.jaw == 0.0 && p.lips == 0.0));
    }
}
