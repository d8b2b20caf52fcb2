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

mod backdrop;
mod colour;
mod hair;
mod noise;
mod paint;
mod plan;
#[cfg(test)]
mod tests;

pub(crate) use crate::numeric::smoothstep;
pub use backdrop::{backdrop_image, backdrop_image_into, Backdrop};
pub use colour::lab_to_srgb;
pub use noise::value_noise;
pub use paint::{face_texture, HIDDEN_UNDER_HAIR};
pub use plan::{TexturePlan, SIDEBURN_Y_MM};

use super::rng::Rng;
use backdrop::{backdrop, CLEAN_BACKDROP_LIGHTNESS, HARD_BACKDROP_LIGHTNESS};
use colour::{ramp, HAIRS, IRISES, SKIN_JITTER};
use plan::SOCKET_SHADOW;
use serde::Serialize;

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
    /// Range of the backdrops' lightness (HSL, 0 black to 1 white); drawn as muted colours.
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
    /// the head falls off, as photographers light a profile. Backdrops are light
    /// (`CLEAN_BACKDROP_LIGHTNESS`).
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
    /// mostly overhead, and backdrops from dark to light (`HARD_BACKDROP_LIGHTNESS`).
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

/// A fifth of people with hair wear it cropped short.
const CROPPED_PROBABILITY: f64 = 0.2;

/// See [`AppearanceRanges::profile_key_lead`].
const PROFILE_KEY_LEAD: f64 = 1.5;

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

/// Highest fringe edge drawn, mm above the brow peak: lower than the mask's top edge
/// (about 42 mm above the brow peak) so the fringe shows.
const FRINGE_HIGHEST_MM: f64 = 32.0;
