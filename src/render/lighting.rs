//! The shading's lighting: per sample ([`light_sample`]), and for a row's lit samples
//! eight at a time ([`LitSamples`]).
//!
//! The one-sample-a-pixel path of the rasterizer ([`super::raster`]) pushes its lit
//! samples' interpolated normals, material colours and facing into a [`LitSamples`] row,
//! eight lanes at a time, and lights the row here. Why this method: per sample the lighting is a normalisation (a
//! square root and a division), a dot product and a highlight power per light; done one
//! sample at a time, with a branch at each step, it was a fifth of a synthetic photo's
//! time. Here eight samples go through each step together in SIMD lanes (the `wide`
//! crate's `f32x8`: two SSE registers on x86-64's baseline, one AVX register where the
//! build enables it), every branch a per-lane select.
//!
//! The result is bit for bit the per-sample lighting's ([`light_sample`]):
//! each sample goes through the same IEEE operations in the same order (the lanes only
//! interleave samples, nothing is reassociated, and neither Rust nor `wide`'s operators
//! fuse a multiply and an add), and a select keeps exactly the value the branch kept. The
//! tests light the same samples both ways and compare the bytes.

use super::raster::to_byte;
use std::ops::MulAssign;
use wide::{f32x8, i16x8, u8x16, CmpGe, CmpGt, CmpLe, CmpLt};

/// Lights resolved into model space, in single precision: the shading's arithmetic is
/// f32 throughout (a byte of output needs 1 part in 256, f32 carries 1 in 16 million),
/// which halves the width of every operation of the per-sample lighting.
pub(super) struct ResolvedLights {
    pub(super) ambient: f32,
    pub(super) sky: f32,
    /// Direction towards each light (unit), its intensity, and the Blinn-Phong half vector
    /// between it and the direction to the camera (the same for every sample: exact for
    /// orthographic, the long-lens approximation for perspective).
    pub(super) lights: Vec<([f32; 3], f32, [f32; 3])>,
    pub(super) specular: f32,
    pub(super) shininess: f32,
    /// `shininess` as a whole number when it is one (up to [`super::raster`]'s
    /// `MAX_INTEGER_SHININESS`), decided once per render rather than per sample.
    pub(super) whole_shininess: Option<u32>,
}

impl ResolvedLights {
    /// The Blinn-Phong lobe for the cosine `ndh` between the normal and the half vector.
    #[inline(always)]
    fn highlight(&self, ndh: f32) -> f32 {
        if ndh <= 0.0 {
            return 0.0;
        }
        match self.whole_shininess {
            Some(n) => power_by_squaring(ndh, n, 1.0),
            None => ndh.powf(self.shininess),
        }
    }
}

/// `x` to the whole power `n` by repeated squaring, inlined (`one` is the unit of `T`):
/// `powi` with an exponent known only at run time is a call into the compiler's runtime
/// (`__powidf2`), a fiftieth of a photo's time; this is five or six multiplications for
/// the default exponent. One sample (`f32`) and eight lanes (`f32x8`) go through the same
/// multiplications.
#[inline(always)]
fn power_by_squaring<T: Copy + MulAssign>(mut x: T, mut n: u32, one: T) -> T {
    let mut out = one;
    while n > 0 {
        if n & 1 == 1 {
            out *= x;
        }
        x *= x;
        n >>= 1;
    }
    out
}

/// Sample `base` coloured with normal `n` (interpolated, not normalised) on a surface
/// seen from the side `flip` says (1 front, -1 back), lit by `lights`: ambient with the
/// sky term, Lambert and a Blinn-Phong highlight per light.
#[inline(always)]
pub(super) fn light_sample(
    lights: &ResolvedLights,
    mut n: [f32; 3],
    flip: f32,
    base: [f32; 3],
) -> [f32; 3] {
    let len2 = n[0] * n[0] + n[1] * n[1] + n[2] * n[2];
    // One division per sample, folded with the flip.
    if len2 > 0.0 {
        let k = flip / len2.sqrt();
        n = n.map(|c| c * k);
    }
    let dot = |a: &[f32; 3]| n[0] * a[0] + n[1] * a[1] + n[2] * a[2];
    // The sky term: the normal's up component takes the ambient from (1 - sky) facing
    // down to 1 facing up.
    let mut diffuse = lights.ambient * (1.0 - lights.sky * 0.5 * (1.0 - n[1]));
    let mut highlight = 0.0;
    for (dir, intensity, half) in &lights.lights {
        let ndl = dot(dir);
        if ndl <= 0.0 {
            continue;
        }
        diffuse += intensity * ndl;
        if lights.specular > 0.0 {
            highlight += lights.specular * intensity * lights.highlight(dot(half));
        }
    }
    let white = f32::from(u8::MAX);
    base.map(|c| c * diffuse + white * highlight)
}

/// Samples per SIMD step.
pub(super) const LANES: usize = 8;

/// The lit samples of one row, gathered for [`LitSamples::light_into`]. Its lanes are
/// kept from row to row at a row's length (written by index, not grown sample by sample).
#[derive(Default)]
pub(super) struct LitSamples {
    /// How many samples the row holds.
    len: usize,
    /// Byte offset of each sample's pixel in the row's output.
    at: Vec<usize>,
    /// Interpolated (not yet normalised) normal, per axis.
    normal: [Vec<f32>; 3],
    /// Material colour, per channel.
    base: [Vec<f32>; 3],
    /// 1 where the triangle faces the camera, -1 where its back is seen (two-sided
    /// lighting).
    flip: Vec<f32>,
}

impl LitSamples {
    /// Empties the list for a row of up to `width` samples (keeping its memory).
    pub(super) fn start_row(&mut self, width: usize) {
        self.len = 0;
        // Room for the row and a last, partly filled, group of lanes.
        let room = width + LANES;
        if self.at.len() < room {
            self.at.resize(room, 0);
            for lane in self.normal.iter_mut().chain(&mut self.base) {
                lane.resize(room, 0.0);
            }
            self.flip.resize(room, 0.0);
        }
    }

    /// Adds the first `count` (at most [`LANES`]) lanes as neighbouring samples from byte
    /// offset `at` of the row on, with interpolated normals `normal`, material colours
    /// `base` and facing `flip` (1 or -1). All eight lanes are stored, the ones past
    /// `count` to be overwritten by the next push (or left past the row's end). Lanes
    /// beyond the row's `width` (which the caller never has) are dropped.
    #[inline(always)]
    pub(super) fn push_lanes(
        &mut self,
        at: usize,
        count: usize,
        normal: [f32x8; 3],
        base: [f32x8; 3],
        flip: f32,
    ) {
        let i = self.len;
        if count > LANES || i + LANES > self.at.len() {
            return;
        }
        for k in 0..3 {
            self.normal[k][i..i + LANES].copy_from_slice(normal[k].as_array_ref());
            self.base[k][i..i + LANES].copy_from_slice(base[k].as_array_ref());
        }
        self.flip[i..i + LANES].fill(flip);
        for (j, a) in self.at[i..i + count].iter_mut().enumerate() {
            *a = at + 3 * j;
        }
        self.len += count;
    }

    /// Lights every sample with `lights` and writes its colour as three bytes at its
    /// offset in `out`.
    pub(super) fn light_into(&self, lights: &ResolvedLights, out: &mut [u8]) {
        let mut first = 0;
        while first < self.len {
            let [r, g, b] = self.lanes_lit(lights, first);
            let (r, g, b) = (bytes(r), bytes(g), bytes(b));
            let count = LANES.min(self.len - first);
            for (j, &at) in self.at[first..first + count].iter().enumerate() {
                if let Some(px) = out.get_mut(at..at + 3) {
                    px.copy_from_slice(&[r[j], g[j], b[j]]);
                }
            }
            first += LANES;
        }
    }

    /// The lit colour (per channel) of the eight samples from `first` on, as
    /// [`light_sample`] gives each (lanes past the row's samples hold what was left there).
    #[inline(always)]
    fn lanes_lit(&self, lights: &ResolvedLights, first: usize) -> [f32x8; 3] {
        let zero = f32x8::splat(0.0);
        let one = f32x8::splat(1.0);
        let lane = |v: &[f32]| load(&v[first..first + LANES]);
        // (No array `map`s here: their closures were not inlined.)
        let [nx, ny, nz] = &self.normal;
        let (x, y, z) = (lane(nx), lane(ny), lane(nz));
        // Normalised and flipped towards the camera; a zero normal stays as it is.
        let len2 = x * x + y * y + z * z;
        let k = lane(&self.flip) / len2.sqrt();
        let scale = len2.cmp_gt(zero);
        let (x, y, z) = (
            scale.blend(x * k, x),
            scale.blend(y * k, y),
            scale.blend(z * k, z),
        );
        // The sky term: the normal's up component takes the ambient from (1 - sky) facing
        // down to 1 facing up.
        let sky_half = f32x8::splat(lights.sky * 0.5);
        let mut diffuse = f32x8::splat(lights.ambient) * (one - sky_half * (one - y));
        let mut highlight = zero;
        for (dir, intensity, half) in &lights.lights {
            let dot = |a: &[f32; 3]| {
                x * f32x8::splat(a[0]) + y * f32x8::splat(a[1]) + z * f32x8::splat(a[2])
            };
            let ndl = dot(dir);
            // A light from behind the surface adds nothing (the branch `ndl <= 0`).
            let behind = ndl.cmp_le(zero);
            diffuse = behind.blend(diffuse, diffuse + f32x8::splat(*intensity) * ndl);
            if lights.specular > 0.0 {
                let ndh = dot(half);
                let lobe = ndh.cmp_le(zero).blend(zero, power(lights, ndh));
                let strength = f32x8::splat(lights.specular * intensity);
                highlight = behind.blend(highlight, highlight + strength * lobe);
            }
        }
        let white = f32x8::splat(f32::from(u8::MAX));
        let shine = white * highlight;
        let [r, g, b] = &self.base;
        [
            lane(r) * diffuse + shine,
            lane(g) * diffuse + shine,
            lane(b) * diffuse + shine,
        ]
    }
}

/// `out[i] = to_byte(top[i] + (bottom[i] - top[i]) * t)` for every byte of `out` (`top`
/// and `bottom` at least as long), eight at a time: an image background's two stretched
/// rows mixed down the frame, the same bytes as one by one.
pub(super) fn mix_into_bytes(top: &[f32], bottom: &[f32], t: f32, out: &mut [u8]) {
    let n = out.len().min(top.len()).min(bottom.len());
    let whole = n - n % LANES;
    let weight = f32x8::splat(t);
    for ((o, a), b) in out[..whole]
        .chunks_exact_mut(LANES)
        .zip(top.chunks_exact(LANES))
        .zip(bottom.chunks_exact(LANES))
    {
        let (a, b) = (load(a), load(b));
        o.copy_from_slice(&bytes(a + (b - a) * weight));
    }
    for ((o, &a), &b) in out[whole..n]
        .iter_mut()
        .zip(&top[whole..])
        .zip(&bottom[whole..])
    {
        *o = to_byte(a + (b - a) * t);
    }
}

/// Eight lanes from a slice of eight.
#[inline(always)]
fn load(v: &[f32]) -> f32x8 {
    let mut a = [0.0; LANES];
    a.copy_from_slice(v);
    f32x8::new(a)
}

/// The Blinn-Phong power of each cosine in `ndh`, as [`ResolvedLights::highlight`] raises
/// it where the cosine is positive (its value elsewhere is not used): a whole exponent by
/// the same repeated squaring, else `powf` lane by lane.
#[inline(always)]
fn power(lights: &ResolvedLights, ndh: f32x8) -> f32x8 {
    match lights.whole_shininess {
        Some(e) => power_by_squaring(ndh, e, f32x8::splat(1.0)),
        None => f32x8::new(ndh.to_array().map(|c| c.powf(lights.shininess))),
    }
}

/// [`to_byte`] of each lane: the clamps give the saturating cast's 0 (below zero and for
/// NaN, where `cmp_ge` is false) and 255, and the truncation of a value in [0, 255] is the
/// cast's.
#[inline(always)]
pub(super) fn bytes(c: f32x8) -> [u8; LANES] {
    let v = c + f32x8::splat(0.5);
    let v = v.cmp_ge(f32x8::splat(0.0)).blend(v, f32x8::splat(0.0));
    let top = f32x8::splat(f32::from(u8::MAX));
    let v = v.cmp_lt(top).blend(v, top);
    // Each lane is a finite number in 0..=255 here: the plain truncation (no NaN or
    // range fix-ups) is exact, and the saturating narrowings to 16 and then 8 bits keep
    // it.
    let half = i16x8::from_i32x8_saturate(v.fast_trunc_int());
    let packed = u8x16::narrow_i16x8(half, half).to_array();
    let mut out = [0u8; LANES];
    out.copy_from_slice(&packed[..LANES]);
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Pushes one sample (the first lane of a push).
    fn push_one(row: &mut LitSamples, at: usize, n: [f32; 3], base: [f32; 3], flip: f32) {
        let lanes = |v: [f32; 3]| v.map(|c| f32x8::new([c, -7.0, 0.0, 1e30, 3.0, -1.0, 0.5, 2.0]));
        row.push_lanes(at, 1, lanes(n), lanes(base), flip);
    }

    /// A small deterministic generator of test values in [0, 1).
    struct Values(u64);

    impl Values {
        fn next(&mut self) -> f32 {
            // xorshift64*: plenty for test inputs, and the same on every run.
            self.0 ^= self.0 >> 12;
            self.0 ^= self.0 << 25;
            self.0 ^= self.0 >> 27;
            (self.0.wrapping_mul(0x2545_f491_4f6c_dd1d) >> 40) as f32 / (1u64 << 24) as f32
        }

        fn signed(&mut self) -> f32 {
            2.0 * self.next() - 1.0
        }
    }

    fn lights(shininess: f32, specular: f32, count: usize) -> ResolvedLights {
        let unit = |v: [f32; 3]| {
            let n = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
            v.map(|c| c / n)
        };
        let all = [
            (unit([-0.4, 0.5, 1.0]), 0.7, unit([-0.2, 0.25, 1.0])),
            (unit([0.6, -0.8, 0.3]), 0.35, unit([0.3, -0.4, 1.0])),
            (unit([0.0, 0.0, 1.0]), 1.3, unit([0.0, 0.0, 1.0])),
        ];
        ResolvedLights {
            ambient: 0.35,
            sky: 0.4,
            lights: all[..count].to_vec(),
            specular,
            shininess,
            whole_shininess: (shininess.fract() == 0.0).then_some(shininess as u32),
        }
    }

    /// Lights `count` made-up samples both ways; returns the lanes' bytes and the
    /// per-sample bytes, pixel by pixel, after checking that the lanes' colours before
    /// rounding are the per-sample ones bit for bit.
    fn both_ways(lights: &ResolvedLights, count: usize, seed: u64) -> (Vec<u8>, Vec<u8>) {
        let mut v = Values(seed);
        let mut row = LitSamples::default();
        row.start_row(count);
        let mut expected = vec![0u8; count * 3];
        let (mut normals, mut flips, mut bases) = (Vec::new(), Vec::new(), Vec::new());
        for i in 0..count {
            let mut n = [v.signed(), v.signed(), v.signed()].map(|c| c * 1.7);
            match i % 11 {
                // A zero normal (a degenerate interpolation) and a non-finite one.
                3 => n = [0.0; 3],
                7 => n[1] = f32::NAN,
                _ => {}
            }
            let flip = if v.next() < 0.3 { -1.0 } else { 1.0 };
            let base = [v.next(), v.next(), v.next()].map(|c| c * 255.0);
            push_one(&mut row, i * 3, n, base, flip);
            normals.push(n);
            flips.push(flip);
            bases.push(base);
            let lit = light_sample(lights, n, flip, base);
            for k in 0..3 {
                expected[i * 3 + k] = to_byte(lit[k]);
            }
        }
        for first in (0..count).step_by(LANES) {
            let lanes = row.lanes_lit(lights, first).map(|c| c.to_array());
            for i in first..count.min(first + LANES) {
                let lit = light_sample(lights, normals[i], flips[i], bases[i]);
                for (k, (channel, want)) in lanes.iter().zip(lit).enumerate() {
                    let got = channel[i - first];
                    assert!(
                        got.to_bits() == want.to_bits() || (got.is_nan() && want.is_nan()),
                        "sample {i} channel {k}: {got} against {want}"
                    );
                }
            }
        }
        let mut out = vec![0u8; count * 3];
        row.light_into(lights, &mut out);
        (out, expected)
    }

    #[test]
    fn the_inlined_whole_power_agrees_with_powf() {
        for x in [0.0f32, 0.3, 0.77, 0.999, 1.0, 1.5] {
            for n in [0u32, 1, 2, 7, 24, 255, 256] {
                let (got, want) = (power_by_squaring(x, n, 1.0), x.powf(n as f32));
                // Single precision: 1.5^255 overflows to infinity both ways.
                assert!(
                    got == want || (got - want).abs() <= 1e-4 * want.abs(),
                    "{x}^{n}: {got} {want}"
                );
            }
        }
    }

    #[test]
    fn eight_lanes_light_every_sample_to_the_bit_the_per_sample_lighting_gives() {
        // Whole and fractional exponents, no highlight, one to three lights; row lengths
        // below, at and past a multiple of the lanes.
        for (shininess, specular) in [(24.0, 0.08), (13.5, 0.3), (1.0, 0.5), (24.0, 0.0)] {
            for count in 1..=3 {
                let lights = lights(shininess, specular, count);
                for (seed, samples) in [(1, 1), (2, 7), (3, 8), (4, 9), (5, 203)] {
                    let (lanes, one_by_one) = both_ways(&lights, samples, seed);
                    assert_eq!(lanes, one_by_one, "shininess {shininess} lights {count}");
                }
            }
        }
    }

    #[test]
    fn a_bright_highlight_saturates_and_a_nan_colour_is_black_as_the_byte_cast_gives() {
        let mut lights = lights(2.0, 40.0, 3);
        lights.ambient = 3.0;
        let mut row = LitSamples::default();
        row.start_row(3);
        push_one(&mut row, 0, [0.0, 0.0, 1.0], [200.0; 3], 1.0);
        push_one(&mut row, 3, [0.0, 0.0, 1.0], [f32::NAN; 3], 1.0);
        push_one(&mut row, 6, [0.0, 0.0, -1.0], [-500.0; 3], 1.0);
        let mut out = [7u8; 9];
        row.light_into(&lights, &mut out);
        assert_eq!(out, [255, 255, 255, 0, 0, 0, 0, 0, 0]);
    }

    #[test]
    fn a_row_starts_empty_and_never_writes_past_its_width() {
        let lights = lights(24.0, 0.08, 1);
        let mut row = LitSamples::default();
        row.start_row(2);
        push_one(&mut row, 0, [0.0, 0.0, 1.0], [100.0; 3], 1.0);
        let mut out = [9u8; 6];
        row.light_into(&lights, &mut out);
        assert_ne!(out[..3], [9; 3]);
        assert_eq!(out[3..], [9; 3]);
        // The next row holds nothing until pushed to.
        row.start_row(2);
        let mut untouched = [9u8; 6];
        row.light_into(&lights, &mut untouched);
        assert_eq!(untouched, [9; 6]);
    }

    #[test]
    fn background_rows_mix_to_the_bytes_one_by_one_gives() {
        let mut v = Values(11);
        for len in [1, 7, 8, 9, 16, 61] {
            let top: Vec<f32> = (0..len).map(|_| v.next() * 300.0 - 20.0).collect();
            let bottom: Vec<f32> = (0..len).map(|_| v.next() * 255.0).collect();
            let t = v.next();
            let mut out = vec![0u8; len];
            mix_into_bytes(&top, &bottom, t, &mut out);
            let one_by_one: Vec<u8> = top
                .iter()
                .zip(&bottom)
                .map(|(&a, &b)| to_byte(a + (b - a) * t))
                .collect();
            assert_eq!(out, one_by_one, "{len}");
        }
    }

    #[test]
    fn a_push_keeps_only_its_first_lanes_and_the_next_push_follows_them() {
        let lights = lights(24.0, 0.08, 2);
        let mut v = Values(5);
        let mut lanes = || [0; 3].map(|_| f32x8::new([0; LANES].map(|_| v.signed() * 200.0)));
        let (n1, c1, n2, c2) = (lanes(), lanes(), lanes(), lanes());
        let mut row = LitSamples::default();
        row.start_row(10);
        // Three samples from pixel 2 on, then two from pixel 7 on (pixels 5 and 6 stay).
        row.push_lanes(6, 3, n1, c1, 1.0);
        row.push_lanes(21, 2, n2, c2, -1.0);
        let mut out = [1u8; 30];
        row.light_into(&lights, &mut out);
        let lane = |v: &[f32x8; 3], j: usize| [0, 1, 2].map(|k| v[k].as_array_ref()[j]);
        let mut want = [1u8; 30];
        for (px, n, c, j, flip) in [
            (2, &n1, &c1, 0, 1.0),
            (3, &n1, &c1, 1, 1.0),
            (4, &n1, &c1, 2, 1.0),
            (7, &n2, &c2, 0, -1.0),
            (8, &n2, &c2, 1, -1.0),
        ] {
            let lit = light_sample(&lights, lane(n, j), flip, lane(c, j));
            for k in 0..3 {
                want[px * 3 + k] = to_byte(lit[k]);
            }
        }
        assert_eq!(out, want);
    }
}
