//! Smooth value noise on an integer lattice (hashed corners, Hermite-eased bilinear mix),
//! with a one-cell cache for rasters that stay in a cell for many samples.

use crate::render::raster::floor_fast;

/// A 64-bit integer hash of a lattice point (SplitMix64's finaliser on a combination).
pub(super) fn lattice_hash(seed: u64, i: i64, j: i64) -> f64 {
    let mut z = seed
        ^ (i as u64).wrapping_mul(0x9e37_79b9_7f4a_7c15)
        ^ (j as u64).wrapping_mul(0xc2b2_ae3d_27d4_eb4f);
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^= z >> 31;
    (z >> 11) as f64 / (1u64 << 53) as f64
}

/// Smooth value noise in [0, 1] at (x, y) in lattice cells.
#[inline]
pub fn value_noise(seed: u64, x: f64, y: f64) -> f64 {
    CachedNoise::new(seed).at(x, y)
}

/// [`value_noise`] of one seed that keeps the last cell's four lattice values: a raster of
/// nearby points stays in one cell for many samples, and the four hashes per sample were
/// most of a noise backdrop's and the texture's noise cost. The same values, bit for bit.
pub(super) struct CachedNoise {
    pub(super) seed: u64,
    pub(super) cell: Option<(i64, i64)>,
    pub(super) corners: [f64; 4],
}

impl CachedNoise {
    #[inline]
    pub(super) fn new(seed: u64) -> Self {
        Self {
            seed,
            cell: None,
            corners: [0.0; 4],
        }
    }

    /// The noise at (x, y) in lattice cells.
    #[inline]
    pub(super) fn at(&mut self, x: f64, y: f64) -> f64 {
        // Without the libm call (a sixth of the noise's cost); the same value for these
        // coordinates, which are far below 2^52 cells.
        let (x0, y0) = (floor_fast(x), floor_fast(y));
        let (fx, fy) = (x - x0, y - y0);
        let (sx, sy) = (fx * fx * (3.0 - 2.0 * fx), fy * fy * (3.0 - 2.0 * fy));
        let (i, j) = (x0 as i64, y0 as i64);
        if self.cell != Some((i, j)) {
            let seed = self.seed;
            self.corners = [
                lattice_hash(seed, i, j),
                lattice_hash(seed, i + 1, j),
                lattice_hash(seed, i, j + 1),
                lattice_hash(seed, i + 1, j + 1),
            ];
            self.cell = Some((i, j));
        }
        let [a, b, c, d] = self.corners;
        let top = a + (b - a) * sx;
        let bottom = c + (d - c) * sx;
        top + (bottom - top) * sy
    }
}
