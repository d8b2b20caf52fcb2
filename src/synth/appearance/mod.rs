//! How a synthetic person and their photo look: skin, lips, brows, lashes, irises, hair,
//! background and light, all drawn from a seeded stream, and the procedural face texture
//! painted into the generic model's uv atlas.
//!
//! The atlas is the generic model's parameter domain `(s, y)` scaled uniformly
//! ([`crate::model::generic`]): `s` is millimetres around the head, `y` millimetres up. So
//! the painter converts each texel back to `(s, y)` from two landmarks' uvs and draws every
//! feature in millimetres relative to the generic model's landmarks (brows as a band whose
//! upper edge passes through the three brow landmarks, lips between the vermilion
//! landmarks, lashes along the lid margins, nostrils beside the subnasale, shading in the
//! eye sockets and under the nose). The uvs are the same for every identity, so the paint
//! follows the deformed mesh exactly. Only the texels a render or the skin skirt can read
//! (around the uv chart's triangles) are painted; the rest of the atlas, never looked at,
//! is left plain skin.
//!
//! Skin tones are sampled along a Fitzpatrick-like ramp in CIELAB through published means
//! of measured skin colour (L* from about 72 for the lightest to 32 for the darkest, a* 9 to
//! 13, b* 14 to 22; Xiao et al. 2017, "Characterising the variations in ethnic skin
//! colours"), converted to sRGB with the D65 white point.

use super::rng::Rng;
use crate::geometry::Side;
use crate::landmarks::scheme::{LandmarkId, Lateral, Midline};
use crate::model::FaceModel;
use crate::render::raster::floor_fast;
use image::{Rgb, RgbImage};
use rayon::prelude::*;
use serde::Serialize;

/// The skin ramp: (L*, a*, b*) from Fitzpatrick type I (index 0) to VI (index 5).
const SKIN_RAMP: [[f64; 3]; 6] = [
    [72.0, 9.0, 14.0],
    [66.0, 11.0, 17.0],
    [59.0, 12.0, 20.0],
    [51.0, 13.0, 22.0],
    [42.0, 13.0, 20.0],
    [32.0, 11.0, 15.0],
];
/// Person-to-person spread around the ramp, (L*, a*, b*) half-ranges.
const SKIN_JITTER: [f64; 3] = [2.0, 2.0, 3.0];

/// Iris colours (sRGB): dark brown, brown, hazel, green, blue, grey.
const IRISES: [[u8; 3]; 6] = [
    [52, 34, 22],
    [96, 62, 36],
    [122, 94, 52],
    [84, 108, 76],
    [78, 108, 150],
    [118, 128, 136],
];
/// Hair colours (sRGB): black, dark brown, brown, light brown, blond, red, grey.
const HAIRS: [[u8; 3]; 7] = [
    [24, 21, 19],
    [52, 36, 27],
    [92, 63, 41],
    [138, 104, 70],
    [196, 166, 112],
    [142, 68, 36],
    [160, 158, 154],
];
/// Lash and lid-line colour (sRGB): near black whatever the hair.
const LASH: [f64; 3] = [28.0, 22.0, 20.0];

/// The preset-independent ranges of the appearance draw.
#[derive(Clone, Debug, PartialEq)]
pub struct AppearanceRanges {
    /// Probability that a subject has hair (the rest are shaved or bald).
    pub hair_probability: f64,
    /// Probability that the hair is cropped short, given hair.
    pub cropped_probability: f64,
    /// Probability of a fringe over the forehead, given full hair.
    pub fringe_probability: f64,
    /// Lowest fringe edge above the brow peak, mm (0 reaches the brows).
    pub fringe_min_above_brow_mm: f64,
    /// Highest fringe edge above the brow peak, mm.
    pub fringe_max_above_brow_mm: f64,
    /// Key light's largest sideways and upward direction components (camera axes; the
    /// toward-camera component is 1).
    pub light_spread: [f64; 2],
    /// Key light intensity range.
    pub light_intensity: [f64; 2],
    /// Ambient intensity range.
    pub ambient: [f64; 2],
    /// Range of the ambient's share from above ([`crate::render::raster::Lighting::sky`]).
    pub sky: [f64; 2],
    /// Range of the fill light's intensity as a fraction of the key's.
    pub fill_ratio: [f64; 2],
    /// Least sideways component of the profile's key light towards the nose (camera axes,
    /// the toward-camera component being 1); see [`super::light_for`].
    pub profile_key_lead: f64,
    /// Range of the backdrops' lightness (HSL, 0 black to 1 white); see [`muted_colour`].
    pub backdrop_lightness: [f64; 2],
}

impl Default for AppearanceRanges {
    /// The clean preset: most people with hair (85%, a fifth of them cropped), a third of
    /// the others with a fringe that stops at least 12 mm above the brows so the brows stay
    /// readable. Light as in a portrait studio: a key light from up to 35 degrees aside and
    /// 30 up (0.6 to 0.9), a fill from the camera's other side at a quarter to nearly half
    /// the key (key-to-fill ratios of 2:1 to 4:1, the photographer's usual range) and an
    /// ambient of 0.22 to 0.32 coming 40% to 70% from above (so what faces down, under the
    /// jaw, nose and brows, falls darker). The profile's key light leads by 1.5 (at least
    /// 56 degrees from the camera) towards the nose: the face's front is lit and the back of
    /// the head falls off, as photographers light a profile. Over the first 48 clean
    /// profiles of seed 1, OpenCV's profile cascade found 48% with this lead against 46% at
    /// 0.8 and 35% at 2.5 (and 50% of 48 at 0.3 against 35% with the light on either side,
    /// before the fill and sky terms). Backdrops are light ([`CLEAN_BACKDROP_LIGHTNESS`]).
    fn default() -> Self {
        Self {
            hair_probability: 0.85,
            cropped_probability: CROPPED_PROBABILITY,
            fringe_probability: 0.35,
            fringe_min_above_brow_mm: 12.0,
            fringe_max_above_brow_mm: FRINGE_HIGHEST_MM,
            light_spread: [0.7, 0.6],
            light_intensity: [0.6, 0.9],
            ambient: [0.22, 0.32],
            sky: [0.4, 0.7],
            fill_ratio: [0.25, 0.45],
            profile_key_lead: PROFILE_KEY_LEAD,
            backdrop_lightness: CLEAN_BACKDROP_LIGHTNESS,
        }
    }
}

impl AppearanceRanges {
    /// The hard preset: fringes down to the brows, light from far aside or below, dim or
    /// strong, with little or no fill, an ambient from anywhere between mostly even and
    /// mostly overhead, and backdrops from dark to light ([`HARD_BACKDROP_LIGHTNESS`]).
    pub fn hard() -> Self {
        Self {
            hair_probability: 0.8,
            cropped_probability: CROPPED_PROBABILITY,
            fringe_probability: 0.5,
            fringe_min_above_brow_mm: 0.0,
            fringe_max_above_brow_mm: FRINGE_HIGHEST_MM,
            light_spread: [1.6, 1.0],
            light_intensity: [0.35, 1.0],
            ambient: [0.15, 0.5],
            sky: [0.3, 0.8],
            fill_ratio: [0.0, 0.4],
            profile_key_lead: PROFILE_KEY_LEAD,
            backdrop_lightness: HARD_BACKDROP_LIGHTNESS,
        }
    }
}

/// The clean preset's backdrops: light, from a mid grey to near white, as a studio's
/// paper, a clinic's wall or the plain light background ID and passport photos ask for.
/// OpenCV's profile cascade finds a profile mostly when the backdrop in front of the face
/// is lighter than the face (on 400 clean profiles of seeds 1 and 5 drawn from the hard
/// range: 78% of the 144 whose backdrop was 40 grey levels or more lighter than the cheek,
/// 10% to 17% of the 146 whose backdrop was darker), as in the photos it was trained on.
const CLEAN_BACKDROP_LIGHTNESS: [f64; 2] = [0.6, 0.95];
/// The hard preset's backdrops: any lightness from dark offices to white walls (darker
/// than many faces, so the silhouette's polarity cannot be assumed).
const HARD_BACKDROP_LIGHTNESS: [f64; 2] = [0.15, 0.92];

/// A fifth of people with hair wear it cropped short.
const CROPPED_PROBABILITY: f64 = 0.2;

/// See [`AppearanceRanges::profile_key_lead`].
const PROFILE_KEY_LEAD: f64 = 1.5;

/// What a background looks like.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "lowercase")]
pub enum Backdrop {
    /// One colour.
    Plain {
        /// sRGB.
        colour: [u8; 3],
    },
    /// A linear ramp between two colours.
    Gradient {
        /// sRGB at the start.
        from: [u8; 3],
        /// sRGB at the end.
        to: [u8; 3],
        /// Direction of the ramp in the image, degrees from +x (downwards positive).
        angle_deg: f64,
    },
    /// Smooth value noise between two colours.
    Noise {
        /// sRGB of the low values.
        from: [u8; 3],
        /// sRGB of the high values.
        to: [u8; 3],
        /// Size of the noise's cells, pixels.
        cell_px: f64,
        /// Seed of the lattice.
        seed: u64,
    },
}

impl Backdrop {
    /// The same backdrop for an image `factor` times the size (noise cells scale with it).
    pub fn scaled(&self, factor: f64) -> Backdrop {
        match *self {
            Backdrop::Noise {
                from,
                to,
                cell_px,
                seed,
            } => Backdrop::Noise {
                from,
                to,
                cell_px: cell_px * factor,
                seed,
            },
            other => other,
        }
    }
}

/// How a person's hair is cut.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum HairCut {
    /// Hair with volume standing off the scalp.
    Full,
    /// Cropped short: little volume, the scalp showing through.
    Cropped,
}

/// A person's colouring and the photo's light (recorded in truth.json's `synth`).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Appearance {
    /// Position on the skin ramp, 0 lightest to 1 darkest.
    pub skin_tone: f64,
    /// Skin in CIELAB.
    pub skin_lab: [f64; 3],
    /// Skin in sRGB.
    pub skin: [u8; 3],
    /// Lips in sRGB.
    pub lips: [u8; 3],
    /// Iris in sRGB.
    pub iris: [u8; 3],
    /// Hair (and brow base) colour in sRGB.
    pub hair: [u8; 3],
    /// Whether the head carries hair; without, the skull is skin-coloured.
    pub has_hair: bool,
    /// How the hair is cut (meaningful with hair).
    pub hair_cut: HairCut,
    /// Height of the fringe's edge above the brow peak, mm, when there is a fringe.
    pub fringe_above_brow_mm: Option<f64>,
    /// Brow opacity, 0 to 1.
    pub brow_density: f64,
    /// Darkening of the eye sockets, 0 to 1.
    pub socket_shadow: f64,
    /// Seed of the skin's blotch noise.
    pub skin_noise_seed: u64,
    /// Background of each view, front then side.
    pub backdrops: [Backdrop; 2],
    /// Key light direction towards the light, camera axes.
    pub light_direction: [f64; 3],
    /// Key light intensity.
    pub light_intensity: f64,
    /// Ambient intensity.
    pub ambient: f64,
    /// The ambient's share from above ([`crate::render::raster::Lighting::sky`]).
    pub sky: f64,
    /// Fill light intensity as a fraction of the key's (from the other side of the camera).
    pub fill_ratio: f64,
}

impl Appearance {
    /// A random person and photo light.
    pub fn sample(rng: &mut Rng, ranges: &AppearanceRanges) -> Appearance {
        let skin_tone = rng.unit();
        let base = ramp(skin_tone);
        let skin_lab = [0, 1, 2].map(|k| base[k] + rng.symmetric(SKIN_JITTER[k]));
        let skin = lab_to_srgb(skin_lab);
        // Lips: darker, redder and a little less yellow than the skin around them.
        let lips_lab = [
            skin_lab[0] - rng.uniform(6.0, 13.0),
            skin_lab[1] + rng.uniform(7.0, 15.0),
            skin_lab[2] - rng.uniform(1.0, 6.0),
        ];
        // Lighter skins carry more light irises and hair, as in European populations.
        let light = 1.0 - skin_tone;
        let iris = IRISES[rng.weighted(&[
            1.0 + skin_tone * 4.0,
            2.0,
            1.0 * light,
            1.0 * light,
            2.0 * light * light,
            0.5 * light,
        ])];
        let hair = HAIRS[rng.weighted(&[
            1.5 + skin_tone * 6.0,
            2.5,
            2.0,
            1.0 * light,
            1.2 * light * light,
            0.4 * light,
            0.8,
        ])];
        let has_hair = rng.chance(ranges.hair_probability);
        let fringe = rng.chance(ranges.fringe_probability);
        let fringe_above_brow_mm = (has_hair && fringe).then(|| {
            rng.uniform(
                ranges.fringe_min_above_brow_mm,
                ranges.fringe_max_above_brow_mm,
            )
        });
        let brow_density = rng.uniform(0.55, 0.9);
        let socket_shadow = rng.uniform(SOCKET_SHADOW[0], SOCKET_SHADOW[1]);
        let skin_noise_seed = rng.next_u64();
        let backdrops = [0, 1].map(|_| backdrop(rng, ranges.backdrop_lightness));
        let [sx, sy] = ranges.light_spread;
        let light_direction = [rng.symmetric(sx), rng.uniform(-0.3 * sy, sy), 1.0];
        let light_intensity = rng.uniform(ranges.light_intensity[0], ranges.light_intensity[1]);
        let ambient = rng.uniform(ranges.ambient[0], ranges.ambient[1]);
        let sky = rng.uniform(ranges.sky[0], ranges.sky[1]);
        let fill_ratio = rng.uniform(ranges.fill_ratio[0], ranges.fill_ratio[1]);
        let hair_cut = if rng.chance(ranges.cropped_probability) {
            HairCut::Cropped
        } else {
            HairCut::Full
        };
        // Cropped hair does not reach the forehead.
        let fringe_above_brow_mm = fringe_above_brow_mm.filter(|_| hair_cut == HairCut::Full);
        Appearance {
            skin_tone,
            skin_lab,
            skin,
            lips: lab_to_srgb(lips_lab),
            iris,
            hair,
            has_hair,
            hair_cut,
            fringe_above_brow_mm,
            brow_density,
            socket_shadow,
            skin_noise_seed,
            backdrops,
            light_direction,
            light_intensity,
            ambient,
            sky,
            fill_ratio,
        }
    }
}

impl Appearance {
    /// The hair's colour at generic point `p` (mm) of the head: clumps lighter and darker
    /// at two scales (hair is never a flat block), and for cropped hair the scalp's skin
    /// showing through.
    pub fn hair_colour_at(&self, p: &nalgebra::Vector3<f64>) -> [u8; 3] {
        let clumps = self.hair_noise(p, HAIR_CLUMP_MM);
        let grain = self.hair_noise(p, HAIR_GRAIN_MM);
        let f = 1.0
            + HAIR_CLUMP_CONTRAST * (2.0 * clumps - 1.0)
            + HAIR_GRAIN_CONTRAST * (2.0 * grain - 1.0);
        let hair = self.hair.map(|c| to_byte(f64::from(c) * f));
        match self.hair_cut {
            HairCut::Full => hair,
            HairCut::Cropped => {
                let t = CROPPED_SCALP_SHOWING;
                [0, 1, 2].map(|k| {
                    to_byte(f64::from(hair[k]) + t * (f64::from(self.skin[k]) - f64::from(hair[k])))
                })
            }
        }
    }

    /// The factor on the hair's standing-off ([`super::head::hair_lift`]) at generic point
    /// `p`: cropped hair lies close; full hair is uneven, fuller in some places than others,
    /// so its outline against the backdrop is not a smooth ellipse.
    pub fn hair_volume_at(&self, p: &nalgebra::Vector3<f64>) -> f64 {
        match self.hair_cut {
            HairCut::Cropped => CROPPED_VOLUME,
            HairCut::Full => {
                let lumps = self.hair_noise(p, HAIR_LUMP_MM);
                1.0 + HAIR_LUMP_AMPLITUDE * (2.0 * lumps - 1.0)
            }
        }
    }

    /// Smooth noise in [0, 1] over the head at `cell` mm, the person's own: the sum of two
    /// planes' value noise (sideways-up and front-up) so every side of the head varies.
    fn hair_noise(&self, p: &nalgebra::Vector3<f64>, cell: f64) -> f64 {
        let seed = self.skin_noise_seed ^ HAIR_NOISE_SALT;
        0.5 * (value_noise(seed, p.x / cell, p.y / cell)
            + value_noise(seed ^ 1, p.z / cell, p.y / cell + 0.5))
    }
}

/// Hair clumps and grain on the head: sizes (mm) and brightness half-ranges. The head's
/// vertices are ~8 mm apart, so the grain is the finest the colours can carry.
const HAIR_CLUMP_MM: f64 = 28.0;
const HAIR_GRAIN_MM: f64 = 9.0;
const HAIR_CLUMP_CONTRAST: f64 = 0.16;
const HAIR_GRAIN_CONTRAST: f64 = 0.08;
/// Lumps of the hair's volume: size, mm, and the lift's relative half-range.
const HAIR_LUMP_MM: f64 = 35.0;
const HAIR_LUMP_AMPLITUDE: f64 = 0.45;
/// Cropped hair: how much of the skin shows through, and its lift relative to full hair.
const CROPPED_SCALP_SHOWING: f64 = 0.35;
const CROPPED_VOLUME: f64 = 0.2;
/// Decorrelates the hair's noise from the skin's (same person seed).
const HAIR_NOISE_SALT: u64 = 0x6861_6972;

/// Highest fringe edge drawn, mm above the brow peak: lower than the mask's top edge
/// (about 42 mm above the brow peak) so the fringe shows.
const FRINGE_HIGHEST_MM: f64 = 32.0;

fn backdrop(rng: &mut Rng, lightness: [f64; 2]) -> Backdrop {
    let colour = |rng: &mut Rng| muted_colour(rng, lightness);
    match rng.weighted(&[1.0, 1.0, 1.0]) {
        0 => Backdrop::Plain {
            colour: colour(rng),
        },
        1 => Backdrop::Gradient {
            from: colour(rng),
            to: colour(rng),
            angle_deg: rng.uniform(0.0, 360.0),
        },
        _ => Backdrop::Noise {
            from: colour(rng),
            to: colour(rng),
            cell_px: rng.uniform(12.0, 90.0),
            seed: rng.next_u64(),
        },
    }
}

/// A backdrop-like colour: any hue, lightness drawn from `lightness`, saturation at most
/// 35% (studio paper, walls and offices rather than saturated posters).
fn muted_colour(rng: &mut Rng, lightness: [f64; 2]) -> [u8; 3] {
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
fn to_byte(v: f64) -> u8 {
    (v + 0.5) as u8
}

/// The skin ramp at `t` in [0, 1], linear between the anchors.
fn ramp(t: f64) -> [f64; 3] {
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

/// A 64-bit integer hash of a lattice point (SplitMix64's finaliser on a combination).
fn lattice_hash(seed: u64, i: i64, j: i64) -> f64 {
    let mut z = seed
        ^ (i as u64).wrapping_mul(0x9e37_79b9_7f4a_7c15)
        ^ (j as u64).wrapping_mul(0xc2b2_ae3d_27d4_eb4f);
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^= z >> 31;
    (z >> 11) as f64 / (1u64 << 53) as f64
}

/// Smooth value noise in [0, 1] at (x, y) in lattice cells.
pub fn value_noise(seed: u64, x: f64, y: f64) -> f64 {
    CachedNoise::new(seed).at(x, y)
}

/// [`value_noise`] of one seed that keeps the last cell's four lattice values: a raster of
/// nearby points stays in one cell for many samples, and the four hashes per sample were
/// most of a noise backdrop's and the texture's noise cost. The same values, bit for bit.
struct CachedNoise {
    seed: u64,
    cell: Option<(i64, i64)>,
    corners: [f64; 4],
}

impl CachedNoise {
    fn new(seed: u64) -> Self {
        Self {
            seed,
            cell: None,
            corners: [0.0; 4],
        }
    }

    /// The noise at (x, y) in lattice cells.
    fn at(&mut self, x: f64, y: f64) -> f64 {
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

/// The background image of `backdrop` at `width` x `height`.
pub fn backdrop_image(backdrop: &Backdrop, width: u32, height: u32) -> RgbImage {
    backdrop_image_into(backdrop, width, height, Vec::new())
}

/// [`backdrop_image`] painted into the memory of `reuse` (any length; every byte is
/// overwritten), which saves a fresh buffer's page faults when photos are made in a row.
pub fn backdrop_image_into(
    backdrop: &Backdrop,
    width: u32,
    height: u32,
    reuse: Vec<u8>,
) -> RgbImage {
    let mut buf = reuse;
    buf.resize(width as usize * height as usize * 3, 0);
    let row = width as usize * 3;
    let mix = |a: [u8; 3], b: [u8; 3], t: f64| {
        Rgb([0, 1, 2].map(|k| to_byte(f64::from(a[k]) + t * (f64::from(b[k]) - f64::from(a[k])))))
    };
    match *backdrop {
        Backdrop::Plain { colour } => fill_pixels(&mut buf, row, |_, _| Rgb(colour)),
        Backdrop::Gradient {
            from,
            to,
            angle_deg,
        } => {
            let (s, c) = angle_deg.to_radians().sin_cos();
            let (w, h) = (f64::from(width), f64::from(height));
            // Project the corners on the direction to normalise the ramp to [0, 1].
            let corners = [(0.0, 0.0), (w, 0.0), (0.0, h), (w, h)].map(|(x, y)| x * c + y * s);
            let lo = corners.iter().copied().fold(f64::INFINITY, f64::min);
            let hi = corners.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            fill_pixels(&mut buf, row, |x, y| {
                let t = ((f64::from(x) + 0.5) * c + (f64::from(y) + 0.5) * s - lo) / (hi - lo);
                mix(from, to, t)
            });
        }
        Backdrop::Noise {
            from,
            to,
            cell_px,
            seed,
        } => {
            let (mut coarse, mut fine) = (CachedNoise::new(seed), CachedNoise::new(seed ^ 1));
            fill_pixels(&mut buf, row, |x, y| {
                let (u, v) = (f64::from(x) / cell_px, f64::from(y) / cell_px);
                // Two octaves: blotches and a finer grain at a third of their weight.
                let t = 0.75 * coarse.at(u, v) + 0.25 * fine.at(4.0 * u, 4.0 * v);
                mix(from, to, t)
            });
        }
    }
    // `buf` was sized for the image, so this cannot fail; fall back to black.
    RgbImage::from_raw(width, height, buf).unwrap_or_else(|| RgbImage::new(width, height))
}

/// Sets every RGB pixel of `buf` (rows of `row` bytes) to `at(x, y)`, row by row as
/// `RgbImage::from_fn` goes (the noise's cached cell only saves time, in any order).
fn fill_pixels(buf: &mut [u8], row: usize, mut at: impl FnMut(u32, u32) -> Rgb<u8>) {
    for (y, pixels) in buf.chunks_exact_mut(row.max(1)).enumerate() {
        for (x, px) in pixels.chunks_exact_mut(3).enumerate() {
            px.copy_from_slice(&at(x as u32, y as u32).0);
        }
    }
}

/// The generic model's landmarks in the atlas domain `(s, y)` (mm), and the map between
/// texels and the domain.
struct Domain {
    /// uv units per mm.
    k: f64,
    /// v of the reference landmark and its y.
    v_ref: f64,
    y_ref: f64,
    points: std::collections::BTreeMap<LandmarkId, [f64; 2]>,
}

impl Domain {
    fn new(generic: &FaceModel) -> Domain {
        let glabella = LandmarkId::Midline(Midline::Glabella);
        let menton = LandmarkId::Midline(Midline::Menton);
        let uv = |id| generic.uvs[generic.landmark_vertex(id)];
        let y = |id| generic.landmark_position(id).y();
        let k = (uv(menton)[1] - uv(glabella)[1]) / (y(glabella) - y(menton));
        let (v_ref, y_ref) = (uv(glabella)[1], y(glabella));
        let points = LandmarkId::all()
            .map(|id| {
                let [u, v] = uv(id);
                (id, [(u - 0.5) / k, y_ref - (v - v_ref) / k])
            })
            .collect();
        Domain {
            k,
            v_ref,
            y_ref,
            points,
        }
    }

    fn at(&self, id: LandmarkId) -> [f64; 2] {
        self.points[&id]
    }

    fn left(&self, l: Lateral) -> [f64; 2] {
        self.at(LandmarkId::Lateral(Side::Left, l))
    }

    fn mid(&self, m: Midline) -> [f64; 2] {
        self.at(LandmarkId::Midline(m))
    }
}

/// The parabola through three points (x, y) evaluated at x.
fn parabola(p: [[f64; 2]; 3], x: f64) -> f64 {
    let [[x0, y0], [x1, y1], [x2, y2]] = p;
    y0 * (x - x1) * (x - x2) / ((x0 - x1) * (x0 - x2))
        + y1 * (x - x0) * (x - x2) / ((x1 - x0) * (x1 - x2))
        + y2 * (x - x0) * (x - x1) / ((x2 - x0) * (x2 - x1))
}

/// 1 inside, 0 outside, a linear ramp `soft` wide centred on the edge at signed distance 0
/// (positive inside).
fn coverage(inside_by: f64, soft: f64) -> f64 {
    (inside_by / soft + 0.5).clamp(0.0, 1.0)
}

/// Hermite ease from 0 at `t <= 0` to 1 at `t >= 1`.
pub(crate) fn smoothstep(t: f64) -> f64 {
    let t = t.clamp(0.0, 1.0);
    t * t * (3.0 - 2.0 * t)
}

fn gauss2(ds: f64, dy: f64, ss: f64, sy: f64) -> f64 {
    (-0.5 * ((ds / ss).powi(2) + (dy / sy).powi(2))).exp()
}

fn blend(c: &mut [f64; 3], target: [f64; 3], alpha: f64) {
    for k in 0..3 {
        c[k] += alpha * (target[k] - c[k]);
    }
}

fn as_f64(c: [u8; 3]) -> [f64; 3] {
    c.map(f64::from)
}

/// Darkening at the outer eye corner (the lateral canthus' recess).
const CANTHUS_SHADOW: f64 = 0.3;
/// Height of the upper lid's crease above the lid margin, mm (Farkas: 7 to 10 mm above the
/// lashes in adults; the fold itself sits lower), and its darkening.
const LID_CREASE_MM: f64 = 4.0;
const LID_CREASE_SHADOW: f64 = 0.3;
/// Range of the person's eye-socket darkening under the brow ridge
/// ([`Appearance::socket_shadow`]): the socket is the darkest skin of a lit face.
const SOCKET_SHADOW: [f64; 2] = [0.1, 0.24];
/// Darkening of the alar crease: the nose wing's groove, the feature that outlines the
/// nose in a profile.
const ALAR_SHADOW: f64 = 0.3;
/// Soft edge of painted features, mm: about a texel and a half at the default atlas size,
/// so edges are smooth but sharp at portrait scale.
const EDGE_MM: f64 = 0.8;
/// Height of the upper lash line above the lid margin, mm, and its opacity at the margin
/// (lashes read as a near-black stroke, the eye's outline in a profile).
const LASH_MM: f64 = 2.0;
const LASH_OPACITY: f64 = 0.92;
/// How far the lash line runs on past the outer eye corner, mm: the lashes' outer tuft,
/// which marks the eye in a profile.
const LASH_WING_MM: f64 = 5.0;
/// Height of the lower lid line, mm, and its opacity (the lower lashes and the lid's wet
/// margin, fainter than the upper line).
const LOWER_LID_MM: f64 = 0.7;
const LOWER_LID_OPACITY: f64 = 0.5;
/// Brow thickness at its inner end and at its outer end, mm (Farkas' brow height ~ 6 to
/// 8 mm medially, tapering laterally).
const BROW_THICKNESS_MM: [f64; 2] = [7.5, 3.0];
/// Nostril ellipse: centre's fraction of the alare's s, centre above the subnasale, semi
/// axes across and up, mm.
const NOSTRIL: [f64; 4] = [0.5, 2.5, 4.5, 2.0];
/// Skin blotch noise: cell size, mm, and relative brightness amplitude.
const SKIN_NOISE: (f64, f64) = (9.0, 0.05);
/// Hairline rise towards the temples: mm per mm^2 of s (the hairline's M shape).
const HAIRLINE_RISE: f64 = 0.004;
/// Sideburns: hair where |s| exceeds this, mm (the mask's back edge is at ~110) and above
/// the height below.
const SIDEBURN_S_MM: f64 = 102.0;
/// Lowest point of the sideburns, mm (about the zygion's height).
pub const SIDEBURN_Y_MM: f64 = 18.0;
/// Clamp of the sideburn's stored depth, mm: far enough past the raggedness and soft edge.
const SIDEBURN_DEPTH_MM: f64 = 12.0;
/// The sideburn edge's raggedness (half-range of its noise offset) and softness, mm.
const SIDEBURN_RAGGED_MM: f64 = 3.0;
const SIDEBURN_SOFT_MM: f64 = 3.0;
/// Hair density at the sideburn's edge relative to inside (temples thin out).
const SIDEBURN_THIN: f64 = 0.55;
/// How far the hair's front edge comes forward per mm of height above the sideburn's
/// lowest point (the temple's hairline runs up and forward to the forehead's corner).
const SIDEBURN_SLANT: f64 = 0.3;

/// What the face texture's painter needs at one texel that is the same for every person:
/// its place in the atlas domain and the feature masks drawn from the generic model's
/// landmarks (alphas in [0, 1], shading factors).
#[derive(Clone, Copy, Debug, Default)]
struct Texel {
    /// Signed s (mm around the head, + on the left) and y (mm up).
    s_signed: f32,
    y: f32,
    /// Weight of the cheeks' redness.
    cheek: f32,
    /// The eye socket's Gaussian (scaled per person by [`Appearance::socket_shadow`]).
    socket: f32,
    /// The product of the person-independent shading factors (canthus, lid crease, under
    /// the nose, alar crease).
    shade: f32,
    /// Lip coverage and the dark line where the lips meet.
    lips: f32,
    lip_line: f32,
    /// Nostril coverage.
    nostril: f32,
    /// Upper lash line and lower lid line.
    lash: f32,
    lower_lid: f32,
    /// Brow coverage (before the person's density and hair streaks).
    brow: f32,
    /// How far inside the temple hair and sideburn's smooth outline the texel is, mm
    /// (negative outside, clamped to +-[`SIDEBURN_DEPTH_MM`]); the painter roughens the
    /// edge per person.
    sideburn: f32,
}

/// The person-independent half of the face texture, computed once per set: every texel's
/// domain position and feature masks. Painting a person then costs a few noise look-ups
/// and blends per texel instead of a dozen Gaussians (the masks were two thirds of the
/// painter's time).
pub struct TexturePlan {
    size: u32,
    texels: Vec<Texel>,
    /// Per texel row, the columns `lo..hi` that a render or the skirt can read
    /// ([`painted_spans`]); the rest of the row is never looked at and left plain skin.
    spans: Vec<(usize, usize)>,
    /// The brow peak's height in the domain, mm (the fringe is placed above it).
    brow_peak_y: f64,
    domain: Domain,
}

impl TexturePlan {
    /// The plan for `generic`'s uv atlas at `size` x `size` texels.
    pub fn new(generic: &FaceModel, size: u32) -> TexturePlan {
        let d = Domain::new(generic);
        let (endo, exo) = (d.left(Lateral::Endocanthion), d.left(Lateral::Exocanthion));
        let upper_lid = [endo, d.left(Lateral::PalpebraleSuperius), exo];
        let lower_lid = [endo, d.left(Lateral::PalpebraleInferius), exo];
        let brow_pts = [
            d.left(Lateral::BrowInner),
            d.left(Lateral::BrowPeak),
            d.left(Lateral::BrowOuter),
        ];
        let pupil = d.left(Lateral::Pupil);
        let alare = d.left(Lateral::Alare);
        let cheilion = d.left(Lateral::Cheilion);
        let sn = d.mid(Midline::Subnasale);
        let ls = d.mid(Midline::LabraleSuperius);
        let st = d.mid(Midline::Stomion);
        let li = d.mid(Midline::LabraleInferius);
        let n = size as usize;
        let mut texels = vec![Texel::default(); n * n];
        texels.par_chunks_mut(n).enumerate().for_each(|(row, out)| {
            let v = (row as f64 + 0.5) / n as f64;
            let y = d.y_ref - (v - d.v_ref) / d.k;
            for (col, t) in out.iter_mut().enumerate() {
                let u = (col as f64 + 0.5) / n as f64;
                let s_signed = (u - 0.5) / d.k;
                let s = s_signed.abs();
                // Cheeks a little redder.
                let cheek = gauss2(s - 40.0, y + 4.0, 14.0, 10.0);
                // Eye socket shadow, deepest under the brow's inner half: mostly above
                // the eye (under the brow ridge), little below it.
                let below_eye = y < pupil[1];
                let socket = gauss2(
                    s - pupil[0] + 3.0,
                    y - pupil[1] - 4.0,
                    12.0,
                    if below_eye { 4.0 } else { 7.0 },
                );
                // The outer corner's shadow and the lid crease above the margin: what
                // makes the eye a dark wedge in a profile.
                let mut shade =
                    1.0 - CANTHUS_SHADOW * gauss2(s - exo[0] - 2.0, y - exo[1] - 1.0, 5.0, 4.0);
                if s > endo[0] && s < exo[0] + 2.0 {
                    let crease = parabola(upper_lid, s.min(exo[0])) + LID_CREASE_MM;
                    shade *= 1.0 - LID_CREASE_SHADOW * gauss2(0.0, y - crease, 1.0, 1.0);
                }
                // Shadow under the nose and in the alar crease.
                shade *= 1.0 - 0.22 * gauss2(s, y - sn[1], 7.0, 2.5);
                shade *= 1.0 - ALAR_SHADOW * gauss2(s - alare[0], y - alare[1], 3.0, 5.0);
                let (mut lips, mut lip_line) = (0.0, 0.0);
                if s < cheilion[0] + 2.0 && y < ls[1] + 2.0 && y > li[1] - 2.0 {
                    let t = (s / cheilion[0]).min(1.0);
                    let base = st[1] + (cheilion[1] - st[1]) * t * t;
                    let bow = 1.0 - 0.15 * (-(t / 0.12).powi(2)).exp();
                    let top = base + (ls[1] - st[1]) * (1.0 - t * t).max(0.0).powf(0.55) * bow;
                    let bottom = base - (st[1] - li[1]) * (1.0 - t * t).max(0.0).powf(0.5);
                    lips = coverage((top - y).min(y - bottom), EDGE_MM);
                    // The line where the lips meet.
                    let line = 1.0 - ((y - base).abs() / 0.7).min(1.0);
                    lip_line = 0.8 * line * (1.0 - t.powi(4));
                }
                let nc = [NOSTRIL[0] * alare[0], sn[1] + NOSTRIL[1]];
                let e = ((s - nc[0]) / NOSTRIL[2]).powi(2) + ((y - nc[1]) / NOSTRIL[3]).powi(2);
                let nostril = if e < 1.5 {
                    0.9 * coverage(1.0 - e, 0.5)
                } else {
                    0.0
                };
                // Lashes along the upper lid, a thinner line along the lower one.
                let (mut lash, mut lower) = (0.0, 0.0);
                if s > endo[0] - 1.0 && s < exo[0] + LASH_WING_MM {
                    let above = y - parabola(upper_lid, s.min(exo[0]));
                    if (0.0..LASH_MM).contains(&above) {
                        let fade = if s > exo[0] {
                            1.0 - (s - exo[0]) / LASH_WING_MM
                        } else {
                            1.0
                        };
                        lash = LASH_OPACITY * (1.0 - above / LASH_MM) * fade;
                    }
                    let below = parabola(lower_lid, s.min(exo[0])) - y;
                    if (0.0..LOWER_LID_MM).contains(&below) && s < exo[0] {
                        lower = LOWER_LID_OPACITY * (1.0 - below / LOWER_LID_MM);
                    }
                }
                // Brows: a band whose upper edge passes through the three brow
                // landmarks.
                let mut brow = 0.0;
                if s > brow_pts[0][0] - 3.0 && s < brow_pts[2][0] + 2.0 {
                    let t =
                        ((s - brow_pts[0][0]) / (brow_pts[2][0] - brow_pts[0][0])).clamp(0.0, 1.0);
                    let upper = parabola(brow_pts, s);
                    let thick =
                        BROW_THICKNESS_MM[0] + t * (BROW_THICKNESS_MM[1] - BROW_THICKNESS_MM[0]);
                    let inside = (upper - y).min(y - (upper - thick));
                    let ends = smoothstep((s - brow_pts[0][0] + 3.0) / 4.0)
                        * smoothstep((brow_pts[2][0] + 2.0 - s) / 4.0);
                    brow = coverage(inside, EDGE_MM) * ends;
                }
                // Temple hair and sideburn: behind a front edge that slants forward as
                // it rises, down to about the zygion's height.
                let front = SIDEBURN_S_MM - SIDEBURN_SLANT * (y - SIDEBURN_Y_MM).max(0.0);
                let sideburn = (s - front)
                    .min(y - SIDEBURN_Y_MM)
                    .clamp(-SIDEBURN_DEPTH_MM, SIDEBURN_DEPTH_MM);
                *t = Texel {
                    s_signed: s_signed as f32,
                    y: y as f32,
                    cheek: cheek as f32,
                    socket: socket as f32,
                    shade: shade as f32,
                    lips: lips as f32,
                    lip_line: lip_line as f32,
                    nostril: nostril as f32,
                    lash: lash as f32,
                    lower_lid: lower as f32,
                    brow: brow as f32,
                    sideburn: sideburn as f32,
                };
            }
        });
        TexturePlan {
            size,
            texels,
            spans: painted_spans(&generic.uvs, &generic.triangles, size),
            brow_peak_y: brow_pts[1][1],
            domain: d,
        }
    }

    /// The atlas side, texels.
    pub fn size(&self) -> u32 {
        self.size
    }

    /// The height (mm, domain y) of `look`'s fringe edge at `s_signed`, or `None` without a
    /// fringe.
    fn fringe_edge(&self, look: &Appearance, s_signed: f64) -> Option<f64> {
        let h = look.fringe_above_brow_mm.filter(|_| look.has_hair)?;
        let s = s_signed.abs();
        let wave = FRINGE_WAVE_MM * (s_signed / FRINGE_WAVE_PERIOD_MM + fringe_phase(look)).sin();
        Some(self.brow_peak_y + h + HAIRLINE_RISE * s * s + wave)
    }

    /// The fringe's coverage at domain point `(s_signed, y)` (mm) for `look`: 1 under the
    /// hair, 0 clear of it, a soft edge between. The painter and the truth's hidden flags
    /// ([`TexturePlan::under_fringe`]) both use it, so a point is hidden exactly where the
    /// hair is painted over it.
    pub fn fringe_alpha(&self, look: &Appearance, s_signed: f64, y: f64) -> f64 {
        self.fringe_edge(look, s_signed)
            .map_or(0.0, |edge| fringe_coverage(y, edge))
    }

    /// Whether landmark `id` lies under `look`'s fringe (coverage at least
    /// [`HIDDEN_UNDER_HAIR`]): an annotator cannot see a brow through the hair.
    pub fn under_fringe(&self, look: &Appearance, id: LandmarkId) -> bool {
        self.fringe_cover(look, id) >= HIDDEN_UNDER_HAIR
    }

    /// The fringe's coverage ([`TexturePlan::fringe_alpha`]) at landmark `id`.
    pub fn fringe_cover(&self, look: &Appearance, id: LandmarkId) -> f64 {
        let [s, y] = self.domain.at(id);
        self.fringe_alpha(look, s, y)
    }

    /// Paints `look`'s face texture.
    pub fn paint(&self, look: &Appearance) -> RgbImage {
        self.paint_into(look, Vec::new())
    }

    /// [`TexturePlan::paint`] into the memory of `reuse` (any length; every byte is
    /// overwritten), which saves a fresh buffer's page faults when subjects are made in a
    /// row.
    pub fn paint_into(&self, look: &Appearance, reuse: Vec<u8>) -> RgbImage {
        let skin = as_f64(look.skin);
        let lips = as_f64(look.lips);
        let hair = as_f64(look.hair);
        // Brows are the hair colour, darkened for the lightest hair (brows are darker than
        // scalp hair, most of all in blond and grey people).
        let brow = hair.map(|c| c * 0.55 + 10.0);
        // Cropped hair shows the skin through, as on the head ([`Appearance::hair_colour_at`]).
        let hair = match look.hair_cut {
            HairCut::Full => hair,
            HairCut::Cropped => {
                let mut h = hair;
                blend(&mut h, skin, CROPPED_SCALP_SHOWING);
                h
            }
        };
        let nostril = skin.map(|x| x * 0.22);
        let lip_line = lips.map(|x| x * 0.35);
        let seed = look.skin_noise_seed;
        let n = self.size as usize;
        // The fringe's edge depends on s alone: one sine per column, not per texel.
        let edges: Option<Vec<f64>> = self.texels[..n]
            .iter()
            .map(|t| self.fringe_edge(look, f64::from(t.s_signed)))
            .collect();
        let mut buf = reuse;
        buf.resize(n * n * 3, 0);
        buf.par_chunks_mut(n * 3)
            .zip(self.texels.par_chunks(n))
            .zip(self.spans.par_iter())
            .for_each(|((out, texels), &(lo, hi))| {
                // Texels no render reads (outside the uv chart): plain skin, not painted;
                // every texel of the span is written below, so only the rest is filled.
                let (before, rest) = out.split_at_mut(lo * 3);
                let (out, after) = rest.split_at_mut((hi - lo) * 3);
                for px in before.chunks_exact_mut(3).chain(after.chunks_exact_mut(3)) {
                    px.copy_from_slice(&look.skin);
                }
                let texels = &texels[lo..hi];
                let mut noise = [0, 7, 13, 17, 11].map(|k| CachedNoise::new(seed ^ k));
                let [blotches, streaks, rag_coarse, rag_fine, strand] = &mut noise;
                for (k, (px, t)) in out.chunks_exact_mut(3).zip(texels).enumerate() {
                    let col = lo + k;
                    let (s_signed, y) = (f64::from(t.s_signed), f64::from(t.y));
                    let blotch = 1.0
                        + SKIN_NOISE.1
                            * (2.0 * blotches.at(s_signed / SKIN_NOISE.0, y / SKIN_NOISE.0) - 1.0);
                    let mut c = skin.map(|x| x * blotch);
                    blend(
                        &mut c,
                        [skin[0] * 1.02, skin[1] * 0.86, skin[2] * 0.86],
                        0.35 * f64::from(t.cheek),
                    );
                    let shade =
                        (1.0 - look.socket_shadow * f64::from(t.socket)) * f64::from(t.shade);
                    c = c.map(|x| x * shade);
                    if t.lips > 0.0 || t.lip_line > 0.0 {
                        blend(&mut c, lips, f64::from(t.lips));
                        blend(&mut c, lip_line, f64::from(t.lip_line));
                    }
                    if t.nostril > 0.0 {
                        blend(&mut c, nostril, f64::from(t.nostril));
                    }
                    if t.lash > 0.0 {
                        blend(&mut c, LASH, f64::from(t.lash));
                    }
                    if t.lower_lid > 0.0 {
                        blend(&mut c, LASH, f64::from(t.lower_lid));
                    }
                    if t.brow > 0.0 {
                        // Hairs: fine streaks along the brow.
                        let streak = 0.75 + 0.25 * streaks.at(s_signed / 0.6, y / 2.5);
                        blend(&mut c, brow, look.brow_density * f64::from(t.brow) * streak);
                    }
                    if look.has_hair {
                        let fringe = edges.as_ref().map_or(0.0, |e| fringe_coverage(y, e[col]));
                        let depth = f64::from(t.sideburn);
                        let sideburn = if depth > -SIDEBURN_RAGGED_MM - SIDEBURN_SOFT_MM {
                            // A ragged edge (noise at two scales), hair thinning over the
                            // first millimetres inside it.
                            let rag = 0.65 * rag_coarse.at(s_signed / 3.0, y / 3.0)
                                + 0.35 * rag_fine.at(s_signed / 1.2, y / 1.2);
                            let d = depth + SIDEBURN_RAGGED_MM * (2.0 * rag - 1.0);
                            coverage(d, SIDEBURN_SOFT_MM)
                                * (SIDEBURN_THIN + (1.0 - SIDEBURN_THIN) * smoothstep(d / 6.0))
                        } else {
                            0.0
                        };
                        if fringe > 0.0 || sideburn > 0.0 {
                            let strands = 0.85 + 0.3 * strand.at(s_signed / 0.8, y / 6.0);
                            let hair_here = hair.map(|x| x * strands);
                            blend(&mut c, hair_here, fringe);
                            blend(&mut c, hair_here, sideburn);
                        }
                    }
                    for k in 0..3 {
                        px[k] = to_byte(c[k]);
                    }
                }
            });
        // `buf` has exactly size * size * 3 bytes, so this cannot fail; fall back to plain
        // skin.
        RgbImage::from_raw(self.size, self.size, buf)
            .unwrap_or_else(|| RgbImage::from_pixel(self.size, self.size, Rgb(look.skin)))
    }
}

/// How far outside the uv chart's triangles a texel can still be read, texels: bilinear
/// filtering reads the texels either side of a sample's uv (1), and the skin skirt takes
/// the mask's edge colour as the mean of a box of [`super::head::EDGE_COLOUR_RADIUS`]
/// texels around the floored uv of a border vertex; one more for rounding.
const READ_MARGIN_TEXELS: f64 = super::head::EDGE_COLOUR_RADIUS as f64 + 2.0;

/// Per row of a `size` x `size` atlas, the column range `lo..hi` holding every texel a
/// render of `triangles` (at `uvs`) or the skirt can read: each triangle's uv bounding
/// box grown by [`READ_MARGIN_TEXELS`]. About 45% of the bundled model's atlas lies
/// outside, and painting only the rest (exactly the texels that are ever read, so the
/// renders are the same) saves that share of the painter's time. A row no box touches is
/// `(0, 0)`.
fn painted_spans(uvs: &[[f64; 2]], triangles: &[[u32; 3]], size: u32) -> Vec<(usize, usize)> {
    let n = size as usize;
    let side = f64::from(size);
    let mut spans: Vec<Option<(usize, usize)>> = vec![None; n];
    // Clamped to the atlas, as the samplers clamp their taps.
    let texel = |x: f64| (x.max(0.0) as usize).min(n - 1);
    for t in triangles {
        let corners = t.map(|i| uvs.get(i as usize).copied().unwrap_or([0.0, 0.0]));
        let lo = |k: usize| {
            corners
                .iter()
                .map(|c| c[k] * side)
                .fold(f64::INFINITY, f64::min)
        };
        let hi = |k: usize| {
            corners
                .iter()
                .map(|c| c[k] * side)
                .fold(f64::NEG_INFINITY, f64::max)
        };
        let (x0, x1) = (lo(0) - READ_MARGIN_TEXELS, hi(0) + READ_MARGIN_TEXELS);
        let (y0, y1) = (lo(1) - READ_MARGIN_TEXELS, hi(1) + READ_MARGIN_TEXELS);
        if !(x0.is_finite() && x1.is_finite() && y0.is_finite() && y1.is_finite()) {
            // A uv that is not a number: paint every row in full.
            return vec![(0, n); n];
        }
        let (c0, c1) = (texel(x0), texel(x1) + 1);
        for span in &mut spans[texel(y0)..=texel(y1)] {
            *span = Some(span.map_or((c0, c1), |(a, b)| (a.min(c0), b.max(c1))));
        }
    }
    spans.into_iter().map(|s| s.unwrap_or((0, 0))).collect()
}

/// Fringe coverage from which a point under it counts as hidden: the hair is painted more
/// than half over it.
pub const HIDDEN_UNDER_HAIR: f64 = 0.5;
/// The fringe edge's wave: amplitude and period, mm (locks of hair along the edge).
const FRINGE_WAVE_MM: f64 = 1.5;
const FRINGE_WAVE_PERIOD_MM: f64 = 4.0;
/// Number of distinct phases of the fringe's wave (drawn from the skin noise seed).
const FRINGE_PHASES: u64 = 97;

/// Coverage of a fringe whose edge is at height `edge` at a texel at height `y` (mm).
fn fringe_coverage(y: f64, edge: f64) -> f64 {
    coverage(y - edge, 2.0 * EDGE_MM)
}

fn fringe_phase(look: &Appearance) -> f64 {
    (look.skin_noise_seed % FRINGE_PHASES) as f64
}

/// Paints the face texture for `generic`'s uv atlas: `size` x `size` texels (a
/// [`TexturePlan`] made and used once; sets reuse one plan).
pub fn face_texture(generic: &FaceModel, look: &Appearance, size: u32) -> RgbImage {
    TexturePlan::new(generic, size).paint(look)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::generic::bundled_generic;

    #[test]
    fn the_painted_spans_hold_every_texel_a_render_or_the_skirt_reads() {
        let generic = bundled_generic().unwrap();
        for size in [64, 512] {
            let plan = TexturePlan::new(&generic, size);
            let n = size as i64;
            let inside = |x: i64, y: i64| {
                let (lo, hi) = plan.spans[y.clamp(0, n - 1) as usize];
                (lo as i64..hi as i64).contains(&x.clamp(0, n - 1))
            };
            let mut checked = 0;
            for t in &generic.triangles {
                let c = t.map(|i| generic.uvs[i as usize]);
                // Points over the triangle (corners, edges, inside) and the bilinear taps
                // either side of each, and the skirt's colour box round each corner.
                for (a, b) in [
                    (0.0, 0.0),
                    (1.0, 0.0),
                    (0.0, 1.0),
                    (0.5, 0.5),
                    (0.2, 0.3),
                    (0.5, 0.0),
                ] {
                    let uv =
                        [0, 1].map(|k| c[0][k] + a * (c[1][k] - c[0][k]) + b * (c[2][k] - c[0][k]));
                    let (x, y) = (uv[0] * n as f64 - 0.5, uv[1] * n as f64 - 0.5);
                    let (x0, y0) = (x.floor() as i64, y.floor() as i64);
                    for (dx, dy) in [(0, 0), (1, 0), (0, 1), (1, 1)] {
                        assert!(inside(x0 + dx, y0 + dy), "size {size} uv {uv:?}");
                        checked += 1;
                    }
                }
                for corner in c {
                    let (cx, cy) = (
                        (corner[0] * n as f64).floor() as i64,
                        (corner[1] * n as f64).floor() as i64,
                    );
                    let r = super::super::head::EDGE_COLOUR_RADIUS;
                    for y in cy - r..=cy + r {
                        for x in cx - r..=cx + r {
                            assert!(inside(x, y), "size {size} box at {corner:?}");
                        }
                    }
                }
            }
            assert!(checked > 1000);
            // And it is worth having: a good part of the atlas is never painted.
            let painted: usize = plan.spans.iter().map(|(lo, hi)| hi - lo).sum();
            assert!(painted < (size * size) as usize * 3 / 4, "{painted}");
        }
    }

    #[test]
    fn lab_white_and_black_convert_to_srgb_white_and_black() {
        assert_eq!(lab_to_srgb([100.0, 0.0, 0.0]), [255, 255, 255]);
        assert_eq!(lab_to_srgb([0.0, 0.0, 0.0]), [0, 0, 0]);
        // A mid skin tone is reddish: R > G > B.
        let [r, g, b] = lab_to_srgb([59.0, 12.0, 20.0]);
        assert!(r > g && g > b, "{r} {g} {b}");
    }

    #[test]
    fn the_skin_ramp_runs_from_light_to_dark() {
        let light = lab_to_srgb(ramp(0.0));
        let dark = lab_to_srgb(ramp(1.0));
        assert!(light[0] > 200 && dark[0] < 110, "{light:?} {dark:?}");
    }

    #[test]
    fn the_texture_has_dark_brows_and_red_lips_where_the_landmarks_are() {
        let g = bundled_generic().unwrap();
        let mut rng = Rng::from_seed(5);
        let mut look = Appearance::sample(&mut rng, &AppearanceRanges::default());
        look.has_hair = false;
        look.skin = [200, 150, 120];
        look.lips = [170, 80, 80];
        look.hair = [30, 25, 20];
        look.brow_density = 0.9;
        let size = 512;
        let tex = face_texture(&g, &look, size);
        let at = |id: LandmarkId, dv: f64| {
            let [u, v] = g.uvs[g.landmark_vertex(id)];
            let p = tex.get_pixel(
                (u * f64::from(size)) as u32,
                ((v + dv) * f64::from(size)) as u32,
            );
            p.0
        };
        // Just below the brow peak's upper edge: brow colour.
        let brow = at(LandmarkId::Lateral(Side::Left, Lateral::BrowPeak), 0.006);
        assert!(brow[0] < 90, "{brow:?}");
        // Between labrale superius and stomion: lip colour, redder than skin.
        let lip = at(LandmarkId::Midline(Midline::LabraleSuperius), 0.012);
        assert!(lip[0] > lip[1] + 50, "{lip:?}");
        // The forehead between the brows and the top: plain skin.
        let forehead = at(LandmarkId::Midline(Midline::Glabella), -0.06);
        assert!((i32::from(forehead[0]) - 200).abs() < 25, "{forehead:?}");
    }

    fn haired(cut: HairCut) -> Appearance {
        let mut rng = Rng::from_seed(9);
        let mut look = Appearance::sample(&mut rng, &AppearanceRanges::default());
        look.has_hair = true;
        look.hair_cut = cut;
        look.fringe_above_brow_mm = None;
        look.skin = [200, 200, 200];
        look.hair = [40, 40, 40];
        look
    }

    /// Points over the crown and the back of the head, generic frame (mm).
    fn head_points() -> Vec<nalgebra::Vector3<f64>> {
        (0..60)
            .map(|k| {
                let a = f64::from(k) * 0.1;
                nalgebra::Vector3::new(
                    60.0 * a.cos(),
                    60.0 + 20.0 * (3.0 * a).sin(),
                    -40.0 * a.sin(),
                )
            })
            .collect()
    }

    #[test]
    fn full_hair_varies_in_colour_and_volume_over_the_head() {
        let look = haired(HairCut::Full);
        let pts = head_points();
        let grey: Vec<u8> = pts.iter().map(|p| look.hair_colour_at(p)[0]).collect();
        let (lo, hi) = (grey.iter().min().unwrap(), grey.iter().max().unwrap());
        assert!(hi - lo >= 8, "hair from {lo} to {hi}");
        let vol: Vec<f64> = pts.iter().map(|p| look.hair_volume_at(p)).collect();
        let lo = vol.iter().cloned().fold(f64::MAX, f64::min);
        let hi = vol.iter().cloned().fold(f64::MIN, f64::max);
        assert!(hi - lo > 0.3 && lo > 0.3, "volume from {lo} to {hi}");
    }

    #[test]
    fn cropped_hair_shows_the_skin_through_and_lies_close() {
        let full = haired(HairCut::Full);
        let cropped = haired(HairCut::Cropped);
        for p in head_points() {
            let c = cropped.hair_colour_at(&p)[0];
            assert!(c > 80 && c < 140, "{c}");
            assert!(cropped.hair_volume_at(&p) < full.hair_volume_at(&p));
        }
        // No fringe on cropped hair, whatever the draw.
        let mut rng = Rng::from_seed(3);
        let ranges = AppearanceRanges {
            cropped_probability: 1.0,
            fringe_probability: 1.0,
            hair_probability: 1.0,
            ..AppearanceRanges::default()
        };
        let look = Appearance::sample(&mut rng, &ranges);
        assert_eq!(look.hair_cut, HairCut::Cropped);
        assert_eq!(look.fringe_above_brow_mm, None);
    }

    #[test]
    fn the_sideburn_edge_is_ragged_not_a_straight_cut() {
        let g = bundled_generic().unwrap();
        let plan = TexturePlan::new(&g, 256);
        let look = haired(HairCut::Full);
        let tex = plan.paint(&look);
        // Texels on the sideburn's smooth outline: a straight soft edge would paint them
        // all half way (neither skin nor hair); the ragged one leaves some skin and covers
        // some with hair.
        let on_edge: Vec<u8> = plan
            .texels
            .iter()
            .zip(tex.pixels())
            .filter(|(t, _)| t.sideburn.abs() < 0.5)
            .map(|(_, p)| p.0[0])
            .collect();
        assert!(on_edge.len() > 50, "{}", on_edge.len());
        let share = |f: &dyn Fn(u8) -> bool| {
            on_edge.iter().filter(|&&v| f(v)).count() as f64 / on_edge.len() as f64
        };
        let skin = share(&|v| v > 170);
        let hair = share(&|v| v < 110);
        assert!(skin > 0.1 && hair > 0.1, "skin {skin} hair {hair}");
    }

    #[test]
    fn backdrops_are_deterministic_and_gradients_span_their_colours() {
        let b = Backdrop::Gradient {
            from: [0, 0, 0],
            to: [200, 100, 50],
            angle_deg: 90.0,
        };
        let img = backdrop_image(&b, 20, 100);
        assert!(img.get_pixel(10, 0).0[0] < 5);
        assert!(img.get_pixel(10, 99).0[0] > 195);
        let n = Backdrop::Noise {
            from: [0, 0, 0],
            to: [255, 255, 255],
            cell_px: 10.0,
            seed: 3,
        };
        assert_eq!(backdrop_image(&n, 50, 50), backdrop_image(&n, 50, 50));
    }

    #[test]
    fn painting_into_used_memory_gives_what_fresh_memory_gives() {
        let generic = bundled_generic().unwrap();
        let plan = TexturePlan::new(&generic, 64);
        let mut rng = Rng::from_seed(4);
        let look = Appearance::sample(&mut rng, &AppearanceRanges::hard());
        // Too long, too short and of the right length, all full of another picture.
        for len in [64 * 64 * 3 + 99, 10, 64 * 64 * 3] {
            assert_eq!(plan.paint_into(&look, vec![77; len]), plan.paint(&look));
        }
        let backdrops = [
            Backdrop::Plain { colour: [1, 2, 3] },
            Backdrop::Gradient {
                from: [0, 0, 0],
                to: [200, 100, 50],
                angle_deg: 30.0,
            },
            Backdrop::Noise {
                from: [0, 9, 0],
                to: [255, 255, 255],
                cell_px: 7.0,
                seed: 5,
            },
        ];
        for b in &backdrops {
            for len in [0, 5, 31 * 17 * 3, 5000] {
                let fresh = backdrop_image(b, 31, 17);
                assert_eq!(backdrop_image_into(b, 31, 17, vec![200; len]), fresh);
            }
        }
        // The row-by-row fill matches a pixel-by-pixel construction.
        let n = backdrops[2];
        let by_pixel = RgbImage::from_fn(31, 17, |x, y| {
            let Backdrop::Noise { cell_px, seed, .. } = n else {
                unreachable!()
            };
            let (u, v) = (f64::from(x) / cell_px, f64::from(y) / cell_px);
            let t = 0.75 * value_noise(seed, u, v) + 0.25 * value_noise(seed ^ 1, 4.0 * u, 4.0 * v);
            Rgb([0, 1, 2].map(|k| {
                let (a, b) = (f64::from([0u8, 9, 0][k]), 255.0);
                to_byte(a + t * (b - a))
            }))
        });
        assert_eq!(backdrop_image(&n, 31, 17), by_pixel);
    }

    /// The HSL lightness of every colour in `b`.
    fn lightnesses(b: &Backdrop) -> Vec<f64> {
        let colours = match *b {
            Backdrop::Plain { colour } => vec![colour],
            Backdrop::Gradient { from, to, .. } | Backdrop::Noise { from, to, .. } => {
                vec![from, to]
            }
        };
        colours
            .iter()
            .map(|c| {
                let max = c.iter().copied().max().map_or(0.0, f64::from);
                let min = c.iter().copied().min().map_or(0.0, f64::from);
                (max + min) / 2.0 / 255.0
            })
            .collect()
    }

    #[test]
    fn clean_backdrops_are_light_and_hard_ones_run_from_dark_to_light() {
        // A byte's rounding moves the lightness by at most half a level.
        let slack = 1.0 / 255.0;
        let mut rng = Rng::from_seed(4);
        let clean = AppearanceRanges::default();
        let hard = AppearanceRanges::hard();
        let (mut clean_l, mut hard_l) = (Vec::new(), Vec::new());
        for _ in 0..100 {
            for b in Appearance::sample(&mut rng, &clean).backdrops.iter() {
                clean_l.extend(lightnesses(b));
            }
            for b in Appearance::sample(&mut rng, &hard).backdrops.iter() {
                hard_l.extend(lightnesses(b));
            }
        }
        let [lo, hi] = CLEAN_BACKDROP_LIGHTNESS;
        assert!(clean_l.iter().all(|&l| l >= lo - slack && l <= hi + slack));
        assert!(hard_l.iter().any(|&l| l < 0.3), "no dark hard backdrop");
        assert!(hard_l.iter().any(|&l| l > 0.8), "no light hard backdrop");
    }
}
