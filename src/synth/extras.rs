//! What real photos show around a face that the head model lacks, and that detectors take
//! for a face: a ponytail behind the head (in profile, a second bump on the outline, which
//! a real side photo's detector once read as the nose), and clothes (shoulders and a shirt
//! collar at the frame's bottom, which join the silhouette and reach the photo's borders).
//!
//! Each is a few closed ellipsoids in the generic model's frame (mm, y up, z out of the
//! face), drawn with the head's other surfaces and warped with the head. They are drawn
//! from their own random stream ([`Stream::Extras`](super::rng::Stream)), so a subject
//! without them renders exactly as before they existed; the hard preset has them, the clean
//! one does not.

use super::head::{Ellipsoid, Surface};
use super::rng::Rng;
use serde::Serialize;

/// How often the extras appear.
#[derive(Clone, Debug, PartialEq)]
pub struct ExtrasRanges {
    /// Probability of a ponytail for a subject with full hair.
    pub ponytail_probability: f64,
    /// Probability that the shoulders and a collar show.
    pub clothes_probability: f64,
}

impl Default for ExtrasRanges {
    /// None: the clean preset's studio portraits of a bare head.
    fn default() -> Self {
        Self {
            ponytail_probability: 0.0,
            clothes_probability: 0.0,
        }
    }
}

impl ExtrasRanges {
    /// The hard preset: a third of long-haired subjects tie their hair back (the realdev
    /// set's profiles show two ponytails in five), and most portraits show the shoulders.
    pub fn hard() -> Self {
        Self {
            ponytail_probability: 0.35,
            clothes_probability: 0.7,
        }
    }
}

/// A ponytail: a gathered knot on the back of the head and a tail hanging from it.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Ponytail {
    /// Height of the knot, generic y, mm (from the nape to the crown).
    pub knot_y: f64,
    /// Length of the tail below the knot, mm.
    pub length_mm: f64,
    /// Thickness relative to a typical tail's 40 mm.
    pub thickness: f64,
}

/// Shoulders in clothes and, on some, a shirt collar round the neck.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Clothes {
    /// The cloth's colour, sRGB.
    pub colour: [u8; 3],
    /// The collar's colour when there is one.
    pub collar: Option<[u8; 3]>,
    /// How high the shoulders rise, mm above their lowest placement.
    pub shoulder_rise_mm: f64,
}

/// A subject's extras, recorded in truth.json.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct Extras {
    /// The ponytail, if any.
    pub ponytail: Option<Ponytail>,
    /// The clothes, if any.
    pub clothes: Option<Clothes>,
}

/// Cloth colours: black, navy, charcoal, white, light blue, red, green, beige.
const CLOTH_COLOURS: [[u8; 3]; 8] = [
    [25, 25, 28],
    [30, 40, 75],
    [70, 72, 76],
    [235, 235, 230],
    [160, 190, 220],
    [150, 35, 40],
    [50, 90, 60],
    [200, 180, 150],
];

/// Collar colours: white and light blue shirts, or the cloth's own.
const COLLAR_COLOURS: [[u8; 3]; 2] = [[240, 240, 236], [175, 200, 228]];

/// The knot's height range, generic y (mm): from the nape (low tail) to the crown's back
/// (high tail).
const KNOT_Y: [f64; 2] = [-10.0, 70.0];
/// The tail's length range below the knot, mm.
const TAIL_LENGTH_MM: [f64; 2] = [90.0, 220.0];
/// The tail's thickness range, relative to 40 mm.
const TAIL_THICKNESS: [f64; 2] = [0.7, 1.3];
/// The shoulders' lowest top, generic y (mm): about 70 mm of neck below the menton (y -82)
/// at the midline, as in portraits.
const SHOULDER_TOP_Y: f64 = -150.0;
/// How far below the shoulders' top the collar's middle sits, mm: the neck meets the
/// chest lower in front than at the midline's top, and a collar follows that seam.
const COLLAR_DROP_MM: f64 = 12.0;
/// How far the shoulders may rise above their lowest placement, mm.
const SHOULDER_RISE_MM: f64 = 30.0;

impl Extras {
    /// A subject's extras; `full_hair` is whether its hair can be tied back.
    pub fn sample(rng: &mut Rng, ranges: &ExtrasRanges, full_hair: bool) -> Extras {
        let tail = rng.chance(ranges.ponytail_probability);
        let ponytail = Ponytail {
            knot_y: rng.uniform(KNOT_Y[0], KNOT_Y[1]),
            length_mm: rng.uniform(TAIL_LENGTH_MM[0], TAIL_LENGTH_MM[1]),
            thickness: rng.uniform(TAIL_THICKNESS[0], TAIL_THICKNESS[1]),
        };
        let dressed = rng.chance(ranges.clothes_probability);
        let colour = CLOTH_COLOURS[rng.below(CLOTH_COLOURS.len())];
        let collar = rng
            .chance(0.5)
            .then(|| COLLAR_COLOURS[rng.below(COLLAR_COLOURS.len())]);
        let clothes = Clothes {
            colour,
            collar,
            shoulder_rise_mm: rng.uniform(0.0, SHOULDER_RISE_MM),
        };
        Extras {
            ponytail: (tail && full_hair).then_some(ponytail),
            clothes: dressed.then_some(clothes),
        }
    }

    /// The extras' surfaces, each with its colour (`hair` for the ponytail) and its mesh
    /// resolution (rings, segments).
    pub fn surfaces(&self, hair: [u8; 3]) -> Vec<(Surface, [u8; 3], (u32, u32))> {
        let mut out = Vec::new();
        if let Some(p) = self.ponytail {
            out.extend(
                p.ellipsoids()
                    .map(|e| (Surface::ellipsoid(e), hair, (12, 16))),
            );
        }
        if let Some(c) = self.clothes {
            out.push((Surface::ellipsoid(c.torso()), c.colour, (24, 32)));
            if let Some(collar) = c.collar {
                out.push((Surface::ellipsoid(c.collar_band()), collar, (12, 32)));
            }
        }
        out
    }
}

/// The back of the head's depth at the knot's heights, generic z (mm): the braincase's
/// back (the occiput's -98, the cranium's -99) plus the hair standing off it.
const HEAD_BACK_Z: f64 = -104.0;

impl Ponytail {
    /// The knot and three tapering segments of the tail, each overlapping the one above,
    /// hanging down and a little back from the head.
    fn ellipsoids(&self) -> [Ellipsoid; 4] {
        let r = 20.0 * self.thickness;
        let knot = ([0.0, self.knot_y, HEAD_BACK_Z], [r, 0.8 * r, r, r]);
        let seg = self.length_mm / 3.0;
        let segment = |k: f64, taper: f64| -> Ellipsoid {
            let y = self.knot_y - seg * (k + 0.5);
            // The tail falls away from the head's back and then hangs nearly straight.
            let z = HEAD_BACK_Z - 8.0 - 6.0 * k;
            let w = r * taper;
            ([0.0, y, z], [w, 0.9 * seg + 6.0, 0.7 * w, 0.7 * w])
        };
        [
            knot,
            segment(0.0, 0.95),
            segment(1.0, 0.8),
            segment(2.0, 0.55),
        ]
    }
}

impl Clothes {
    /// The shoulders and chest: a wide ellipsoid whose top meets the neck below the
    /// frame's centre, its front behind the chin.
    fn torso(&self) -> Ellipsoid {
        let top = SHOULDER_TOP_Y + self.shoulder_rise_mm;
        ([0.0, top - 110.0, -25.0], [190.0, 110.0, 110.0, 100.0])
    }

    /// A collar: a flat band round the neck where it leaves the shoulders.
    fn collar_band(&self) -> Ellipsoid {
        let y = SHOULDER_TOP_Y + self.shoulder_rise_mm - COLLAR_DROP_MM;
        ([0.0, y, -22.0], [64.0, 14.0, 74.0, 86.0])
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::synth::rng::Stream;

    #[test]
    fn the_clean_ranges_give_no_extras() {
        for i in 0..50 {
            let mut rng = Rng::for_subject(1, i, Stream::Extras);
            let e = Extras::sample(&mut rng, &ExtrasRanges::default(), true);
            assert_eq!(e, Extras::default());
        }
    }

    #[test]
    fn the_hard_ranges_give_ponytails_only_to_full_hair() {
        let ranges = ExtrasRanges::hard();
        let (mut tails, mut clothes) = (0, 0);
        for i in 0..200 {
            let mut rng = Rng::for_subject(1, i, Stream::Extras);
            let e = Extras::sample(&mut rng, &ranges, true);
            tails += usize::from(e.ponytail.is_some());
            clothes += usize::from(e.clothes.is_some());
            let mut rng = Rng::for_subject(1, i, Stream::Extras);
            assert!(Extras::sample(&mut rng, &ranges, false).ponytail.is_none());
        }
        assert!((40..=100).contains(&tails), "{tails}");
        assert!((110..=170).contains(&clothes), "{clothes}");
    }

    #[test]
    fn the_ponytail_hangs_behind_the_head_and_the_torso_below_the_chin() {
        let p = Ponytail {
            knot_y: 30.0,
            length_mm: 200.0,
            thickness: 1.3,
        };
        for (c, r) in p.ellipsoids() {
            // The front of each piece stays behind the back of the braincase's surface
            // minus its own radius: nothing of the tail reaches the ears (z ~ -10).
            assert!(c[2] + r[2] < -70.0, "{c:?} {r:?}");
        }
        let clothes = Clothes {
            colour: [0, 0, 0],
            collar: None,
            shoulder_rise_mm: SHOULDER_RISE_MM,
        };
        let (c, r) = clothes.torso();
        // The generic menton is at y -82: the shoulders' top stays below it.
        assert!(c[1] + r[1] < -110.0);
        let (c, r) = clothes.collar_band();
        assert!(c[1] + r[1] < -100.0);
    }
}
