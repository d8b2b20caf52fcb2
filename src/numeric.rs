//! Small numeric helpers that several rooms share: the Hermite ease, linear and bilinear
//! interpolation, medians. One definition each, so that the synthetic generator, the
//! generic model, the texture and the detectors mix and rank values the same way.
//!
//! The renderer keeps its own texel addressing (`render::raster`): it runs per sample in
//! the hot loop, in single precision with a floor that avoids the libm call, and its
//! clamping differs (edge texels repeat instead of refusing the position).

/// A number as messages print it: as written for ordinary magnitudes (`1024.5`, `-0.5`),
/// in exponent form beyond them (`1e308`, not a 309-digit number), so a one-line error
/// stays one short line whatever a file holds.
#[derive(Clone, Copy, Debug)]
pub struct Shown(pub f64);

/// Magnitudes from which [`Shown`] switches to exponent form: a million pixels or
/// millimetres is beyond any real value, and below 1e-4 the decimals are only zeros.
const SHOWN_PLAIN: std::ops::Range<f64> = 1e-4..1e6;

impl std::fmt::Display for Shown {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let v = self.0;
        if v == 0.0 || !v.is_finite() || SHOWN_PLAIN.contains(&v.abs()) {
            write!(f, "{v}")
        } else {
            write!(f, "{v:e}")
        }
    }
}

/// Hermite ease from 0 at `t <= 0` to 1 at `t >= 1`, C1 smooth in between.
#[inline]
pub fn smoothstep(t: f64) -> f64 {
    let t = t.clamp(0.0, 1.0);
    t * t * (3.0 - 2.0 * t)
}

/// `a` at `t = 0`, `b` at `t = 1`, as `a (1 - t) + b t`: exact at both ends.
#[inline]
pub fn lerp(a: f32, b: f32, t: f32) -> f32 {
    a * (1.0 - t) + b * t
}

/// Bilinear interpolation at continuous pixel position (x, y) (pixel centres at +0.5) of
/// the `N` channels `texel(col, row)` returns; `texel` decides what lies outside.
#[inline]
pub fn bilinear<const N: usize>(x: f64, y: f64, texel: impl Fn(i64, i64) -> [f32; N]) -> [f32; N] {
    let (fx, fy) = (x - 0.5, y - 0.5);
    let (x0, y0) = (fx.floor(), fy.floor());
    let (tx, ty) = ((fx - x0) as f32, (fy - y0) as f32);
    let (x0, y0) = (x0 as i64, y0 as i64);
    let (a, b) = (texel(x0, y0), texel(x0 + 1, y0));
    let (c, d) = (texel(x0, y0 + 1), texel(x0 + 1, y0 + 1));
    std::array::from_fn(|k| lerp(lerp(a[k], b[k], tx), lerp(c[k], d[k], tx), ty))
}

/// The upper median of `v` (the element at `len / 2` once sorted), sorting `v` in place;
/// 0 for an empty slice. For robust scales, where an even count needs no averaging.
pub fn upper_median(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    v.get(v.len() / 2).copied().unwrap_or(0.0)
}

/// Median of the finite values (the mean of the middle two for an even count); `None`
/// when there are none. For reported figures.
pub fn median(values: &[f64]) -> Option<f64> {
    let mut v: Vec<f64> = values.iter().copied().filter(|x| x.is_finite()).collect();
    if v.is_empty() {
        return None;
    }
    v.sort_by(f64::total_cmp);
    let n = v.len();
    Some(if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    })
}

#[cfg(test)]
mod tests {

    #[test]
    fn numbers_in_messages_are_short_whatever_their_size() {
        assert_eq!(Shown(1024.5).to_string(), "1024.5");
        assert_eq!(Shown(-0.5).to_string(), "-0.5");
        assert_eq!(Shown(0.0).to_string(), "0");
        assert_eq!(Shown(1e308).to_string(), "1e308");
        assert_eq!(Shown(-2.5e-7).to_string(), "-2.5e-7");
        assert_eq!(Shown(f64::NAN).to_string(), "NaN");
    }

    use super::*;

    #[test]
    fn smoothstep_is_clamped_to_its_ends_and_half_way_at_the_middle() {
        assert_eq!(smoothstep(-1.0), 0.0);
        assert_eq!(smoothstep(2.0), 1.0);
        assert_eq!(smoothstep(0.5), 0.5);
        assert!(smoothstep(0.25) < 0.25 && smoothstep(0.75) > 0.75);
    }

    #[test]
    fn bilinear_gives_the_pixel_at_its_centre_and_the_mean_between_four() {
        let texel = |c: i64, r: i64| [(c + 10 * r) as f32];
        assert_eq!(bilinear(2.5, 1.5, texel), [12.0]);
        assert_eq!(
            bilinear(3.0, 2.0, texel),
            [(12.0 + 13.0 + 22.0 + 23.0) / 4.0]
        );
    }

    #[test]
    fn the_upper_median_takes_the_higher_middle_and_the_median_averages_both() {
        let mut v = [4.0, 1.0, 3.0, 2.0];
        assert_eq!(upper_median(&mut v), 3.0);
        assert_eq!(upper_median(&mut []), 0.0);
        assert_eq!(median(&[4.0, 1.0, f64::NAN, 3.0, 2.0]), Some(2.5));
        assert_eq!(median(&[f64::INFINITY]), None);
    }
}
