//! Automatic blinks: a person speaking blinks every few seconds, irregularly, each blink a
//! quick close and a slower open of about 150 ms. The times come from a seeded generator,
//! so the same track always gets the same blinks (frames are reproducible) while the gaps
//! still vary the way a real face's do.

use crate::numeric::smoothstep;
use crate::synth::rng::Rng;

/// The tunables of the blinks.
#[derive(Clone, Debug, PartialEq)]
pub struct BlinkConfig {
    /// Mean seconds from one blink to the next.
    pub mean_interval_s: f64,
    /// Each gap is the mean plus a uniform draw in `-jitter..jitter` seconds; below the
    /// mean, so blinks never run together.
    pub jitter_s: f64,
    /// Seconds from the lids leaving open to open again.
    pub duration_s: f64,
    /// Share of the blink spent closing; the rest is the slower opening.
    pub close_fraction: f64,
    /// Seed of the gaps' generator.
    pub seed: u64,
}

impl Default for BlinkConfig {
    /// A blink every 4 s on average, each gap 2.5 to 5.5 s (adults in conversation blink
    /// about 15 to 25 times a minute); 150 ms per blink, 40 % of it closing (the lids fall
    /// faster than they rise); a fixed seed.
    fn default() -> Self {
        BlinkConfig {
            mean_interval_s: 4.0,
            jitter_s: 1.5,
            duration_s: 0.15,
            close_fraction: 0.4,
            seed: 0x0B11_4C5E,
        }
    }
}

/// Whether a speech animation blinks.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Blinking {
    /// Every few seconds, seeded ([`BlinkConfig`]).
    Automatic,
    /// Never: the eyes stay open.
    Off,
}

/// The blinks of one animation: their start times and shape.
#[derive(Clone, Debug, PartialEq)]
pub struct Blinks {
    starts: Vec<f64>,
    duration_s: f64,
    close_fraction: f64,
}

impl Blinks {
    /// No blinks.
    pub fn none() -> Blinks {
        Blinks {
            starts: Vec::new(),
            duration_s: 0.0,
            close_fraction: 0.0,
        }
    }

    /// The blinks of an animation of `duration` seconds: the first about half a mean gap
    /// in, each next one a jittered gap later, each wholly inside the animation.
    pub fn schedule(duration: f64, cfg: &BlinkConfig) -> Blinks {
        let mut rng = Rng::from_seed(cfg.seed);
        let mut starts = Vec::new();
        let gap =
            |rng: &mut Rng| (cfg.mean_interval_s + rng.symmetric(cfg.jitter_s)).max(cfg.duration_s);
        let mut t = 0.5 * gap(&mut rng);
        while t + cfg.duration_s <= duration {
            starts.push(t);
            t += gap(&mut rng);
        }
        Blinks {
            starts,
            duration_s: cfg.duration_s,
            close_fraction: cfg.close_fraction,
        }
    }

    /// The start times, seconds.
    pub fn starts(&self) -> &[f64] {
        &self.starts
    }

    /// Eyelid closure at `t`: 0 open, 1 shut at the middle of a blink.
    pub fn closure_at(&self, t: f64) -> f64 {
        let after = self.starts.partition_point(|&s| s <= t);
        let Some(&start) = after.checked_sub(1).and_then(|i| self.starts.get(i)) else {
            return 0.0;
        };
        let s = (t - start) / self.duration_s;
        if !(0.0..=1.0).contains(&s) {
            return 0.0;
        }
        let c = self.close_fraction;
        if s < c {
            smoothstep(s / c)
        } else {
            1.0 - smoothstep((s - c) / (1.0 - c))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn blinks_come_every_few_seconds_within_the_jitter_and_the_animation() {
        let cfg = BlinkConfig::default();
        let b = Blinks::schedule(60.0, &cfg);
        assert!(
            (10..=20).contains(&b.starts().len()),
            "{}",
            b.starts().len()
        );
        for pair in b.starts().windows(2) {
            let gap = pair[1] - pair[0];
            assert!(
                (cfg.mean_interval_s - cfg.jitter_s..=cfg.mean_interval_s + cfg.jitter_s)
                    .contains(&gap),
                "{gap}"
            );
        }
        assert!(b
            .starts()
            .iter()
            .all(|&s| s > 0.0 && s + cfg.duration_s <= 60.0));
    }

    #[test]
    fn the_same_seed_gives_the_same_blinks_and_another_seed_others() {
        let cfg = BlinkConfig::default();
        assert_eq!(Blinks::schedule(30.0, &cfg), Blinks::schedule(30.0, &cfg));
        let other = BlinkConfig {
            seed: 7,
            ..cfg.clone()
        };
        assert_ne!(
            Blinks::schedule(30.0, &cfg).starts(),
            Blinks::schedule(30.0, &other).starts()
        );
    }

    #[test]
    fn a_blink_shuts_the_lids_fully_and_opens_them_again_within_its_duration() {
        let cfg = BlinkConfig::default();
        let b = Blinks::schedule(30.0, &cfg);
        let s = b.starts()[0];
        assert_eq!(b.closure_at(s - 0.01), 0.0);
        assert_eq!(b.closure_at(s), 0.0);
        assert!((b.closure_at(s + cfg.close_fraction * cfg.duration_s) - 1.0).abs() < 1e-12);
        assert!(b.closure_at(s + 0.1) > 0.0 && b.closure_at(s + 0.1) < 1.0);
        assert_eq!(b.closure_at(s + cfg.duration_s + 0.001), 0.0);
    }

    #[test]
    fn an_animation_shorter_than_the_first_gap_does_not_blink() {
        let b = Blinks::schedule(0.5, &BlinkConfig::default());
        assert!(b.starts().is_empty());
        assert_eq!(b.closure_at(0.2), 0.0);
        assert_eq!(Blinks::none().closure_at(1.0), 0.0);
    }
}
