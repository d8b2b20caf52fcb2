//! Coarticulation: the pose at any instant of a speech track, blended from the visemes of
//! the cues around it by a dominance model in the manner of Cohen and Massaro (1993). Each
//! cue's target (its viseme's pose) carries a dominance that is full over the middle of the
//! cue and falls off outside it as a negative exponential,
//! `D(t) = alpha exp(-theta max(0, |t - centre| - hold)^c)`;
//! the pose at `t` is the dominance-weighted mean of the targets. Neighbouring sounds
//! therefore shape each other (a rounded vowel rounds the consonant before it) and the
//! mouth moves continuously instead of cutting from shape to shape; short cues undershoot
//! their targets, as fast speech does.
//!
//! Averaging alone would let open neighbours hold a short M, B or P ajar, but the lips must
//! meet for a bilabial to read. So after the blend the jaw and lips of every closure cue
//! (shape A) are pulled to A's values: fully over the middle of the cue (at least half a
//! frame either side of its centre, so one rendered frame shows the lips shut) and easing
//! back to the blend over [`CoarticulationConfig::closure_ramp_s`].

use super::visemes::{VisemeSet, CLOSURE_SHAPE, REST_SHAPE};
use super::SpeechTrack;
use crate::anim::muscle::Contractions;
use crate::anim::pose::Pose;
use crate::error::{Error, Result};
use crate::numeric::smoothstep;

/// The tunables of the dominance model.
#[derive(Clone, Debug, PartialEq)]
pub struct CoarticulationConfig {
    /// `theta`, how fast a cue's dominance falls outside its hold, per second.
    pub rate_per_s: f64,
    /// `c`, the exponent of the distance in the dominance; 1 is Cohen and Massaro's
    /// negative exponential.
    pub power: f64,
    /// Share of a cue's half-length, about its centre, over which its dominance is full.
    pub hold_fraction: f64,
    /// `alpha` of the rest shape (silence), below the others' 1: a pause lets the
    /// neighbouring sounds' shapes linger and arrive early rather than dragging them shut.
    pub rest_dominance: f64,
    /// `alpha` of the closure shape (M, B, P), above the others' 1: bilabials do not yield
    /// to their neighbours.
    pub closure_dominance: f64,
    /// Seconds over which a closure eases back into the blend on either side of its hold.
    pub closure_ramp_s: f64,
}

impl Default for CoarticulationConfig {
    /// `theta` 14 per second: a cue's pull falls to 1/e 70 ms beyond its hold, about a
    /// phoneme's length, so each sound reaches into its neighbours but not two beyond.
    /// `c` 1, Cohen and Massaro's negative exponential. A hold over the middle half of
    /// each cue, so a long vowel reaches and keeps its target. Rest 0.5 and closure 2
    /// times the others' dominance. A 60 ms closure ramp, a little over a frame at 25 fps,
    /// so the lips close over two frames rather than snapping shut.
    fn default() -> Self {
        CoarticulationConfig {
            rate_per_s: 14.0,
            power: 1.0,
            hold_fraction: 0.5,
            rest_dominance: 0.5,
            closure_dominance: 2.0,
            closure_ramp_s: 0.06,
        }
    }
}

/// Log-dominance below the strongest at which a cue is left out of the blend: e^-16 is
/// 1e-7 of the strongest's weight, below what moves a vertex by a micrometre.
const NEGLIGIBLE_LOG_WEIGHT: f64 = 16.0;

/// One cue ready for blending.
#[derive(Clone, Debug)]
struct Target {
    start: f64,
    end: f64,
    centre: f64,
    hold: f64,
    log_alpha: f64,
    closure: bool,
    pose: Pose,
}

/// A speech track as a function of time: the coarticulated pose at every instant.
#[derive(Clone, Debug)]
pub struct SpeechTimeline {
    targets: Vec<Target>,
    closure_pose: Pose,
    config: CoarticulationConfig,
}

impl SpeechTimeline {
    /// The timeline of `track` with the poses of `set`.
    ///
    /// # Errors
    /// [`Error::Setting`] when the track names a shape `set` lacks (a track resolved
    /// against another set) or the set lacks the closure shape.
    pub fn new(
        track: &SpeechTrack,
        set: &VisemeSet,
        config: &CoarticulationConfig,
    ) -> Result<Self> {
        let missing = |s: &str| Error::Setting(format!("the viseme set has no shape '{s}'"));
        let closure_pose = set
            .shape(CLOSURE_SHAPE)
            .ok_or_else(|| missing(CLOSURE_SHAPE))?;
        let mut targets = Vec::with_capacity(track.cues.len());
        for c in &track.cues {
            let pose = set.shape(&c.shape).ok_or_else(|| missing(&c.shape))?;
            let alpha = match c.shape.as_str() {
                REST_SHAPE => config.rest_dominance,
                CLOSURE_SHAPE => config.closure_dominance,
                _ => 1.0,
            };
            targets.push(Target {
                start: c.start,
                end: c.end,
                centre: c.centre(),
                hold: config.hold_fraction * 0.5 * (c.end - c.start),
                log_alpha: alpha.ln(),
                closure: c.shape == CLOSURE_SHAPE,
                pose: pose.clone(),
            });
        }
        Ok(SpeechTimeline {
            targets,
            closure_pose: closure_pose.clone(),
            config: config.clone(),
        })
    }

    /// Seconds from 0 to the end of the last cue.
    pub fn duration(&self) -> f64 {
        self.targets.last().map_or(0.0, |t| t.end)
    }

    /// The pose at `t` seconds, closures held for the cue's own hold only.
    pub fn pose_at(&self, t: f64) -> Pose {
        self.pose_with_hold(t, 0.0)
    }

    /// The pose of every frame at `fps`, from 0 to the end: `floor(duration fps) + 1`
    /// frames, frame `i` at `i / fps`; every closure held at least half a frame either side
    /// of its centre, so the frame nearest it shows the lips shut.
    pub fn frame_poses(&self, fps: f64) -> Vec<Pose> {
        let n = frame_count(self.duration(), fps);
        (0..n)
            .map(|i| self.pose_with_hold(i as f64 / fps, 0.5 / fps))
            .collect()
    }

    /// The blend at `t`, then the closures, each held at least `min_hold` either side.
    fn pose_with_hold(&self, t: f64, min_hold: f64) -> Pose {
        let Some(k) = self.containing(t) else {
            return Pose::neutral();
        };
        let near = self.near(k, t);
        let mut pose = blend_targets(&self.targets[near.clone()], t, &self.config);
        let close = self.targets[near]
            .iter()
            .filter(|g| g.closure)
            .map(|g| closure_weight(g, t, min_hold, self.config.closure_ramp_s))
            .fold(0.0, f64::max);
        if close > 0.0 {
            pose.jaw += close * (self.closure_pose.jaw - pose.jaw);
            pose.lips += close * (self.closure_pose.lips - pose.lips);
        }
        pose.clamped()
    }

    /// The index of the cue holding `t` (the first or last one beyond the track).
    fn containing(&self, t: f64) -> Option<usize> {
        if self.targets.is_empty() {
            return None;
        }
        let after = self.targets.partition_point(|g| g.start <= t);
        Some(after.saturating_sub(1))
    }

    /// The cues around cue `k` whose dominance at `t` is not negligible against the
    /// strongest: the distance to a cue's interval bounds its dominance from above, and it
    /// only grows outwards because cues do not overlap.
    fn near(&self, k: usize, t: f64) -> std::ops::Range<usize> {
        let cfg = &self.config;
        let best = (k.saturating_sub(1)..(k + 2).min(self.targets.len()))
            .map(|i| log_dominance(&self.targets[i], t, cfg))
            .fold(f64::NEG_INFINITY, f64::max);
        let max_log_alpha = cfg.closure_dominance.max(cfg.rest_dominance).max(1.0).ln();
        let reachable = |g: &Target| {
            let gap = (g.start - t).max(t - g.end).max(0.0);
            max_log_alpha - cfg.rate_per_s * gap.powf(cfg.power) > best - NEGLIGIBLE_LOG_WEIGHT
        };
        let mut lo = k;
        while lo > 0 && reachable(&self.targets[lo - 1]) {
            lo -= 1;
        }
        let mut hi = k + 1;
        while hi < self.targets.len() && reachable(&self.targets[hi]) {
            hi += 1;
        }
        lo..hi
    }
}

/// `ln D(t)` of one cue.
fn log_dominance(g: &Target, t: f64, cfg: &CoarticulationConfig) -> f64 {
    let tau = ((t - g.centre).abs() - g.hold).max(0.0);
    g.log_alpha - cfg.rate_per_s * tau.powf(cfg.power)
}

/// The dominance-weighted mean of the targets' poses at `t`, computed from log-dominances
/// less their maximum so that far from every centre the weights do not all underflow.
fn blend_targets(targets: &[Target], t: f64, cfg: &CoarticulationConfig) -> Pose {
    let logs: Vec<f64> = targets.iter().map(|g| log_dominance(g, t, cfg)).collect();
    let top = logs.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let mut total = 0.0;
    let (mut jaw, mut lips, mut blink) = (0.0, 0.0, 0.0);
    let mut contractions = Contractions::new();
    for (g, l) in targets.iter().zip(&logs) {
        let w = (l - top).exp();
        total += w;
        jaw += w * g.pose.jaw;
        lips += w * g.pose.lips;
        blink += w * g.pose.blink;
        for (m, k) in &g.pose.contractions {
            *contractions.entry(m.clone()).or_default() += w * k;
        }
    }
    // total >= 1: the strongest cue's weight is exp(0).
    for k in contractions.values_mut() {
        *k /= total;
    }
    Pose {
        contractions,
        jaw: jaw / total,
        lips: lips / total,
        blink: blink / total,
    }
}

/// How far a closure cue pulls the jaw and lips to closed at `t`: 1 within its hold (at
/// least `min_hold` either side of its centre), easing to 0 over `ramp` beyond.
fn closure_weight(g: &Target, t: f64, min_hold: f64, ramp: f64) -> f64 {
    let hold = g.hold.max(min_hold);
    let beyond = (t - g.centre).abs() - hold;
    if beyond <= 0.0 {
        1.0
    } else if ramp <= 0.0 {
        0.0
    } else {
        1.0 - smoothstep(beyond / ramp)
    }
}

/// Frames of an animation of `duration` seconds at `fps`: one at 0 and one every 1/fps up
/// to the end (rounding guards against 2.2 * 25 = 54.99999 dropping the last frame).
pub fn frame_count(duration: f64, fps: f64) -> usize {
    (duration * fps + 1e-9).floor() as usize + 1
}

#[cfg(test)]
mod tests;
