//! A speech animation: the coarticulated visemes of a track ([`super::timeline`]), an
//! expression under them ([`super::layer`]) and the blinks ([`super::blink`]), sampled as
//! one pose per frame.

use super::blink::{BlinkConfig, Blinking, Blinks};
use super::layer::under_speech;
use super::timeline::{CoarticulationConfig, SpeechTimeline};
use super::visemes::VisemeSet;
use super::SpeechTrack;
use crate::anim::muscle::Contractions;
use crate::anim::pose::Pose;
use crate::error::Result;
use std::collections::BTreeMap;

/// Everything that moves a speaking face.
#[derive(Clone, Debug)]
pub struct SpeechAnimation {
    timeline: SpeechTimeline,
    blinks: Blinks,
    under: Contractions,
    mouth: BTreeMap<String, f64>,
}

impl SpeechAnimation {
    /// The animation of `track` with the poses of `set`, `expression` (possibly empty)
    /// under the speech, blinking or not.
    ///
    /// # Errors
    /// As [`SpeechTimeline::new`].
    pub fn new(
        track: &SpeechTrack,
        set: &VisemeSet,
        expression: &Contractions,
        blinking: Blinking,
        coarticulation: &CoarticulationConfig,
        blink: &BlinkConfig,
    ) -> Result<Self> {
        let timeline = SpeechTimeline::new(track, set, coarticulation)?;
        let blinks = match blinking {
            Blinking::Automatic => Blinks::schedule(timeline.duration(), blink),
            Blinking::Off => Blinks::none(),
        };
        Ok(SpeechAnimation {
            timeline,
            blinks,
            under: expression.clone(),
            mouth: set.mouth_muscles(),
        })
    }

    /// Seconds from 0 to the end of the track.
    pub fn duration(&self) -> f64 {
        self.timeline.duration()
    }

    /// The blinks.
    pub fn blinks(&self) -> &Blinks {
        &self.blinks
    }

    /// One pose per frame at `fps` ([`SpeechTimeline::frame_poses`]), the expression
    /// layered under each and the eyelids closed as the blinks say.
    pub fn frame_poses(&self, fps: f64) -> Vec<Pose> {
        self.timeline
            .frame_poses(fps)
            .into_iter()
            .enumerate()
            .map(|(i, speech)| {
                let mut p = under_speech(&speech, &self.under, &self.mouth);
                p.blink = p.blink.max(self.blinks.closure_at(i as f64 / fps));
                p.clamped()
            })
            .collect()
    }
}
