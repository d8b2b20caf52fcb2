//! Floor, ceiling and byte rounding without libm calls: x86-64's baseline has no rounding
//! instruction, and the library calls were a measurable share of a frame. Each is exact
//! where its callers use it (documented per function).

/// `x.floor()` without the libm call (x86-64's baseline has no rounding instruction):
/// exact for |x| < 2^52, which sample coordinates (and the painters' noise lattice
/// coordinates) are; NaN gives 0.
#[inline(always)]
pub(crate) fn floor_fast(x: f64) -> f64 {
    let t = x as i64 as f64;
    if t > x {
        t - 1.0
    } else {
        t
    }
}

/// `x.floor()` as a whole number, saturating at the ends of `i64` (NaN gives 0): the
/// integer [`floor_fast`] gives, where that is exact.
#[inline(always)]
pub(super) fn floor_to_int(x: f64) -> i64 {
    let t = x as i64;
    if t as f64 > x {
        t.saturating_sub(1)
    } else {
        t
    }
}

/// `x.ceil()` as [`floor_to_int`] does floor.
#[inline(always)]
pub(super) fn ceil_to_int(x: f64) -> i64 {
    floor_to_int(-x).saturating_neg()
}

/// `x.ceil()` as [`floor_fast`] does floor.
#[inline(always)]
pub(super) fn ceil_fast(x: f64) -> f64 {
    -floor_fast(-x)
}

/// A colour channel to a byte, rounded and clamped (`as` saturates, NaN becomes 0),
/// without the libm `roundf` call that was a twentieth of a frame's time.
#[inline(always)]
pub(in crate::render) fn to_byte(c: f32) -> u8 {
    (c + 0.5) as u8
}
