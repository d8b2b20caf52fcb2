//! The head's hair: its colour (clumps and grain, the scalp showing through cropped hair)
//! and its volume (lumps), both from the person's own smooth noise over the head.

use super::colour::to_byte;
use super::noise::value_noise;
use super::{Appearance, HairCut};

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

    /// The factor on the hair's standing-off ([`crate::synth::head::hair_lift`]) at generic point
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
pub(super) const HAIR_CLUMP_MM: f64 = 28.0;
pub(super) const HAIR_GRAIN_MM: f64 = 9.0;
pub(super) const HAIR_CLUMP_CONTRAST: f64 = 0.16;
pub(super) const HAIR_GRAIN_CONTRAST: f64 = 0.08;
/// Lumps of the hair's volume: size, mm, and the lift's relative half-range.
pub(super) const HAIR_LUMP_MM: f64 = 35.0;
pub(super) const HAIR_LUMP_AMPLITUDE: f64 = 0.45;
/// Cropped hair: how much of the skin shows through, and its lift relative to full hair.
pub(super) const CROPPED_SCALP_SHOWING: f64 = 0.35;
pub(super) const CROPPED_VOLUME: f64 = 0.2;
/// Decorrelates the hair's noise from the skin's (same person seed).
pub(super) const HAIR_NOISE_SALT: u64 = 0x6861_6972;
