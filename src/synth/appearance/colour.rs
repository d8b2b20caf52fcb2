//! Colours of a synthetic person and backdrop: the skin ramp in CIELAB through measured
//! skin colours, iris and hair palettes, muted backdrop colours, and CIELAB to sRGB.

use crate::synth::rng::Rng;

/// The skin ramp: (L*, a*, b*) from Fitzpatrick type I (index 0) to VI (index 5).
pub(super) const SKIN_RAMP: [[f64; 3]; 6] = [
    [72.0, 9.0, 14.0],
    [66.0, 11.0, 17.0],
    [59.0, 12.0, 20.0],
    [51.0, 13.0, 22.0],
    [42.0, 13.0, 20.0],
    [32.0, 11.0, 15.0],
];

/// Person-to-person spread around the ramp, (L*, a*, b*) half-ranges.
pub(super) const SKIN_JITTER: [f64; 3] = [2.0, 2.0, 3.0];

/// Iris colours (sRGB): dark brown, brown, hazel, green, blue, grey.
pub(super) const IRISES: [[u8; 3]; 6] = [
    [52, 34, 22],
    [96, 62, 36],
    [122, 94, 52],
    [84, 108, 76],
    [78, 108, 150],
    [118, 128, 136],
];

/// Hair colours (sRGB): black, dark brown, brown, light brown, blond, red, grey.
pub(super) const HAIRS: [[u8; 3]; 7] = [
    [24, 21, 19],
    [52, 36, 27],
    [92, 63, 41],
    [138, 104, 70],
    [196, 166, 112],
    [142, 68, 36],
    [160, 158, 154],
];

/// Lash and lid-line colour (sRGB): near black whatever the hair.
pub(super) const LASH: [f64; 3] = [28.0, 22.0, 20.0];

/// A backdrop-like colour: any hue, lightness drawn from `lightness`, saturation at most
/// 35% (studio paper, walls and offices rather than saturated posters).
pub(super) fn muted_colour(rng: &mut Rng, lightness: [f64; 2]) -> [u8; 3] {
    let l = rng.uniform(lightness[0], lightness[1]);
    let s = rng.uniform(0.0, 0.35);
    let h = rng.uniform(0.0, 6.0);
    let c = (1.0 - (2.0 * l - 1.0).abs()) * s;
    let x = c * (1.0 - (h % 2.0 - 1.0).abs());
    let (r, g, b) = match h as u32 {
        0 => (c, x, 0.0),
        1 => (x, c, 0.0),
        2 => (0.0, c, x),
        3 => (0.0, x, c),
        4 => (x, 0.0, c),
        _ => (c, 0.0, x),
    };
    let m = l - c / 2.0;
    [r, g, b].map(|v| to_byte((v + m) * 255.0))
}

/// Rounded and clamped to a byte: `as` saturates (NaN becomes 0), so no libm `round`
/// call per channel (a texture paints 800 000 of them).
#[inline]
pub(super) fn to_byte(v: f64) -> u8 {
    (v + 0.5) as u8
}

/// The skin ramp at `t` in [0, 1], linear between the anchors.
pub(super) fn ramp(t: f64) -> [f64; 3] {
    let x = t.clamp(0.0, 1.0) * (SKIN_RAMP.len() - 1) as f64;
    let i = (x.floor() as usize).min(SKIN_RAMP.len() - 2);
    let f = x - i as f64;
    [0, 1, 2].map(|k| SKIN_RAMP[i][k] + f * (SKIN_RAMP[i + 1][k] - SKIN_RAMP[i][k]))
}

/// CIELAB (D65) to 8-bit sRGB, clamped to the gamut.
pub fn lab_to_srgb(lab: [f64; 3]) -> [u8; 3] {
    // The CIE's constants: delta = 6/29 joins the cube-root and linear pieces; Xn, Zn are
    // D65's white point; the matrix is sRGB's XYZ-to-linear-RGB (IEC 61966-2-1).
    const DELTA: f64 = 6.0 / 29.0;
    const WHITE: [f64; 3] = [0.95047, 1.0, 1.08883];
    let finv = |t: f64| {
        if t > DELTA {
            t * t * t
        } else {
            3.0 * DELTA * DELTA * (t - 4.0 / 29.0)
        }
    };
    let fy = (lab[0] + 16.0) / 116.0;
    let xyz = [
        WHITE[0] * finv(fy + lab[1] / 500.0),
        WHITE[1] * finv(fy),
        WHITE[2] * finv(fy - lab[2] / 200.0),
    ];
    let m = [
        [3.2406, -1.5372, -0.4986],
        [-0.9689, 1.8758, 0.0415],
        [0.0557, -0.2040, 1.0570],
    ];
    let gamma = |c: f64| {
        let c = c.clamp(0.0, 1.0);
        if c <= 0.003_130_8 {
            12.92 * c
        } else {
            1.055 * c.powf(1.0 / 2.4) - 0.055
        }
    };
    m.map(|row| to_byte(255.0 * gamma(row[0] * xyz[0] + row[1] * xyz[1] + row[2] * xyz[2])))
}
