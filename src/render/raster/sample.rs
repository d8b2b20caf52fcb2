//! Texture sampling: the taps and weights of linear interpolation and the bilinear mix of
//! RGB texels, in single precision for the shading and in double for the background's
//! taps. Edges clamp; positions put texel centres at +0.5.

use image::RgbImage;

/// Bilinear sample of `img` at continuous pixel position (x, y) (centres at +0.5), clamped
/// to the edge. Single precision: a texture of up to 4096 texels is addressed to a
/// thousandth of a texel.
#[inline(always)]
pub(super) fn bilinear(img: &RgbImage, x: f32, y: f32) -> [f32; 3] {
    let (w, h) = (img.width() as i32, img.height() as i32);
    let (xa, xb, ax) = lerp_taps_f32(x, w);
    let (ya, yb, ay) = lerp_taps_f32(y, h);
    let raw = img.as_raw();
    let stride = img.width() as usize * 3;
    lerp4(raw, [ya * stride, yb * stride], [xa * 3, xb * 3], ax, ay)
}

/// [`lerp_taps`] in single precision, for the texture lookups of the shading.
#[inline(always)]
pub(super) fn lerp_taps_f32(x: f32, len: i32) -> (usize, usize, f32) {
    let f = x - 0.5;
    // floor without the libm call, as `lerp_taps` (`as` saturates; NaN goes to 0).
    let t = f as i32;
    let x0 = if (t as f32) > f { t - 1 } else { t };
    let a = f - x0 as f32;
    let clamp = |v: i32| v.clamp(0, len - 1) as usize;
    (clamp(x0), clamp(x0.saturating_add(1)), a)
}

/// The two texel indices (clamped to `0..len`) and the weight of the second for linear
/// interpolation at continuous position `x` (centres at +0.5).
#[inline(always)]
pub(super) fn lerp_taps(x: f64, len: i64) -> (usize, usize, f32) {
    let f = x - 0.5;
    // floor without the libm call (x86-64's baseline has no rounding instruction and
    // `f64::floor` was a twentieth of a frame's time); NaN goes to 0 like `as` does.
    let t = f as i64;
    let x0 = if (t as f64) > f { t - 1 } else { t };
    let a = (f - x0 as f64) as f32;
    let clamp = |v: i64| v.clamp(0, len - 1) as usize;
    (clamp(x0), clamp(x0 + 1), a)
}

/// Bilinear mix of the four RGB texels at byte offsets `rows[i] + cols[j]` of `raw`: the
/// two rows' [`lerp2`] mixed by `ay`.
#[inline(always)]
pub(super) fn lerp4(raw: &[u8], rows: [usize; 2], cols: [usize; 2], ax: f32, ay: f32) -> [f32; 3] {
    mix_rows(
        lerp2(raw, rows[0], cols, ax),
        lerp2(raw, rows[1], cols, ax),
        ay,
    )
}

/// Linear mix by `ax` of the RGB texels at byte offsets `row + cols[j]` of `raw` (0 for an
/// offset outside it).
#[inline(always)]
pub(super) fn lerp2(raw: &[u8], row: usize, cols: [usize; 2], ax: f32) -> [f32; 3] {
    let p = |c: usize| {
        let i = row + c;
        match raw.get(i..i + 3) {
            Some(t) => [f32::from(t[0]), f32::from(t[1]), f32::from(t[2])],
            None => [0.0; 3],
        }
    };
    let (p0, p1) = (p(cols[0]), p(cols[1]));
    [0, 1, 2].map(|k| p0[k] + (p1[k] - p0[k]) * ax)
}

/// `top` and `bottom` mixed by `ay`, per channel.
#[inline(always)]
pub(super) fn mix_rows(top: [f32; 3], bottom: [f32; 3], ay: f32) -> [f32; 3] {
    [0, 1, 2].map(|k| top[k] + (bottom[k] - top[k]) * ay)
}
