//! The synthetic generator's random numbers: xoshiro256** seeded through SplitMix64, both
//! written out here (a few lines each, published by Blackman and Vigna with reference
//! outputs) so the same seed gives the same stream on every machine and every version of
//! every dependency.
//!
//! Each subject gets its own generator derived from `(seed, index)` alone, and each aspect
//! of a subject (identity, appearance, cameras, photo effects) its own stream forked from
//! it, so subject 17 is the same person whatever `--count` is, subjects can be generated in
//! any order on any number of threads, and adding a draw to one aspect does not change the
//! others.

/// SplitMix64's increment, the golden ratio in 64-bit fixed point (Steele, Lea, Flood 2014).
const SPLITMIX_GAMMA: u64 = 0x9e37_79b9_7f4a_7c15;

/// One SplitMix64 output for state `z` (the finaliser of Stafford's "Mix13" variant).
fn splitmix64(z: u64) -> u64 {
    let mut z = z.wrapping_add(SPLITMIX_GAMMA);
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// Which aspect of a subject a stream draws for.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Stream {
    /// Face shape and expression.
    Identity,
    /// Skin, eyes, hair, background and lighting.
    Appearance,
    /// Camera poses, scales and offsets.
    Cameras,
    /// Noise, blur and compression.
    Effects,
    /// Ponytails and clothes ([`crate::synth::extras`]).
    Extras,
}

impl Stream {
    fn tag(self) -> u64 {
        match self {
            Stream::Identity => 1,
            Stream::Appearance => 2,
            Stream::Cameras => 3,
            Stream::Effects => 4,
            Stream::Extras => 5,
        }
    }
}

/// xoshiro256** (Blackman and Vigna 2018): fast, 256 bits of state, passes BigCrush.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Rng {
    s: [u64; 4],
}

/// 2^-53: turns the top 53 bits of an output into a double in [0, 1).
const UNIT_53: f64 = 1.0 / (1u64 << 53) as f64;

impl Rng {
    /// A generator from one 64-bit seed, its state filled by SplitMix64 as the authors
    /// recommend (never all zero).
    pub fn from_seed(seed: u64) -> Self {
        let mut z = seed;
        let mut s = [0u64; 4];
        for word in &mut s {
            *word = splitmix64(z);
            z = z.wrapping_add(SPLITMIX_GAMMA);
        }
        Rng { s }
    }

    /// The generator of subject `index` in the set made with `seed` and of one `stream`.
    pub fn for_subject(seed: u64, index: u64, stream: Stream) -> Self {
        Rng::from_seed(splitmix64(
            splitmix64(splitmix64(seed) ^ index) ^ stream.tag(),
        ))
    }

    /// The next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        let result = self.s[1].wrapping_mul(5).rotate_left(7).wrapping_mul(9);
        let t = self.s[1] << 17;
        self.s[2] ^= self.s[0];
        self.s[3] ^= self.s[1];
        self.s[1] ^= self.s[2];
        self.s[0] ^= self.s[3];
        self.s[2] ^= t;
        self.s[3] = self.s[3].rotate_left(45);
        result
    }

    /// Uniform in [0, 1).
    pub fn unit(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * UNIT_53
    }

    /// Uniform in [lo, hi).
    pub fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.unit()
    }

    /// Uniform in [-half, half).
    pub fn symmetric(&mut self, half: f64) -> f64 {
        self.uniform(-half, half)
    }

    /// True with probability `p`.
    pub fn chance(&mut self, p: f64) -> bool {
        self.unit() < p
    }

    /// A standard normal deviate (Box-Muller; one of the pair is dropped so every call
    /// consumes exactly two draws, keeping streams easy to reason about).
    pub fn normal(&mut self) -> f64 {
        // 1 - unit() is in (0, 1], so the logarithm is finite.
        let u1 = 1.0 - self.unit();
        let u2 = self.unit();
        (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
    }

    /// A standard normal deviate clamped to [-limit, limit]: anthropometric z-scores are
    /// kept inside the population's plausible range.
    pub fn clamped_normal(&mut self, limit: f64) -> f64 {
        self.normal().clamp(-limit, limit)
    }

    /// An index in 0..n chosen with the given relative `weights` (0 when all are zero).
    pub fn weighted(&mut self, weights: &[f64]) -> usize {
        let total: f64 = weights.iter().sum();
        let mut x = self.unit() * total;
        for (i, w) in weights.iter().enumerate() {
            if x < *w {
                return i;
            }
            x -= w;
        }
        weights.len().saturating_sub(1)
    }

    /// An index in 0..n, uniformly (0 when n is 0).
    pub fn below(&mut self, n: usize) -> usize {
        ((self.unit() * n as f64) as usize).min(n.saturating_sub(1))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn splitmix_matches_the_reference_output_for_seed_zero() {
        // The first outputs of the reference SplitMix64 seeded with 0.
        assert_eq!(splitmix64(0), 0xe220_a839_7b1d_cdaf);
        assert_eq!(splitmix64(SPLITMIX_GAMMA), 0x6e78_9e6a_a1b9_65f4);
    }

    #[test]
    fn xoshiro_matches_the_reference_sequence_from_a_known_state() {
        // Reference: xoshiro256** from state [1, 2, 3, 4] (the authors' C code).
        let mut r = Rng { s: [1, 2, 3, 4] };
        let got: Vec<u64> = (0..3).map(|_| r.next_u64()).collect();
        assert_eq!(got, vec![11520, 0, 1509978240]);
    }

    #[test]
    fn subjects_and_streams_get_different_generators() {
        let a = Rng::for_subject(7, 0, Stream::Identity).next_u64();
        let b = Rng::for_subject(7, 1, Stream::Identity).next_u64();
        let c = Rng::for_subject(7, 0, Stream::Appearance).next_u64();
        let d = Rng::for_subject(8, 0, Stream::Identity).next_u64();
        assert!(a != b && a != c && a != d && b != c);
        assert_eq!(a, Rng::for_subject(7, 0, Stream::Identity).next_u64());
    }

    #[test]
    fn normal_deviates_have_zero_mean_and_unit_variance() {
        let mut r = Rng::from_seed(42);
        let n = 20_000;
        let xs: Vec<f64> = (0..n).map(|_| r.normal()).collect();
        let mean = xs.iter().sum::<f64>() / n as f64;
        let var = xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n as f64;
        assert!(mean.abs() < 0.03, "{mean}");
        assert!((var - 1.0).abs() < 0.05, "{var}");
    }

    #[test]
    fn weighted_choice_never_picks_a_zero_weight() {
        let mut r = Rng::from_seed(3);
        for _ in 0..1000 {
            assert_ne!(r.weighted(&[1.0, 0.0, 2.0]), 1);
        }
    }
}
