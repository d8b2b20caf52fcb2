//! Painting a person's face texture from a [`TexturePlan`]: skin with blotches, cheeks,
//! shading, lips, nostrils, lashes, brows, and the hair's fringe and sideburns.

use super::colour::{to_byte, LASH};
use super::hair::CROPPED_SCALP_SHOWING;
use super::noise::CachedNoise;
use super::plan::*;
use super::{Appearance, HairCut};
use crate::landmarks::scheme::LandmarkId;
use crate::model::FaceModel;
use crate::numeric::smoothstep;
use image::{Rgb, RgbImage};
use rayon::prelude::*;

#[inline]
pub(super) fn blend(c: &mut [f64; 3], target: [f64; 3], alpha: f64) {
    for k in 0..3 {
        c[k] += alpha * (target[k] - c[k]);
    }
}

#[inline]
pub(super) fn as_f64(c: [u8; 3]) -> [f64; 3] {
    c.map(f64::from)
}

impl TexturePlan {
    /// The height (mm, domain y) of `look`'s fringe edge at `s_signed`, or `None` without a
    /// fringe.
    pub(super) fn fringe_edge(&self, look: &Appearance, s_signed: f64) -> Option<f64> {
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
        let palette = Palette::new(look);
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
                for (k, (px, t)) in out.chunks_exact_mut(3).zip(texels).enumerate() {
                    let col = lo + k;
                    let edge = edges.as_ref().map(|e| e[col]);
                    let c = texel_colour(look, &palette, t, edge, &mut noise);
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

/// A person's colours as the painter mixes them, in floating point.
struct Palette {
    skin: [f64; 3],
    lips: [f64; 3],
    /// Scalp hair (with the skin through it when cropped).
    hair: [f64; 3],
    brow: [f64; 3],
    nostril: [f64; 3],
    lip_line: [f64; 3],
}

impl Palette {
    fn new(look: &Appearance) -> Palette {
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
        Palette {
            skin,
            lips,
            hair,
            brow,
            nostril,
            lip_line,
        }
    }
}

/// The colour of texel `t` for `look` (its fringe's edge at the texel's column `edge`),
/// the noises in `noise` (blotches, brow streaks, the sideburn's coarse and fine
/// raggedness, hair strands).
#[inline]
fn texel_colour(
    look: &Appearance,
    p: &Palette,
    t: &Texel,
    edge: Option<f64>,
    noise: &mut [CachedNoise; 5],
) -> [f64; 3] {
    let [blotches, streaks, rag_coarse, rag_fine, strand] = noise;
    let (s_signed, y) = (f64::from(t.s_signed), f64::from(t.y));
    let blotch =
        1.0 + SKIN_NOISE.1 * (2.0 * blotches.at(s_signed / SKIN_NOISE.0, y / SKIN_NOISE.0) - 1.0);
    let skin = p.skin;
    let mut c = skin.map(|x| x * blotch);
    blend(
        &mut c,
        [skin[0] * 1.02, skin[1] * 0.86, skin[2] * 0.86],
        0.35 * f64::from(t.cheek),
    );
    let shade = (1.0 - look.socket_shadow * f64::from(t.socket)) * f64::from(t.shade);
    c = c.map(|x| x * shade);
    if t.lips > 0.0 || t.lip_line > 0.0 {
        blend(&mut c, p.lips, f64::from(t.lips));
        blend(&mut c, p.lip_line, f64::from(t.lip_line));
    }
    if t.nostril > 0.0 {
        blend(&mut c, p.nostril, f64::from(t.nostril));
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
        blend(
            &mut c,
            p.brow,
            look.brow_density * f64::from(t.brow) * streak,
        );
    }
    if look.has_hair {
        let fringe = edge.map_or(0.0, |e| fringe_coverage(y, e));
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
            let hair_here = p.hair.map(|x| x * strands);
            blend(&mut c, hair_here, fringe);
            blend(&mut c, hair_here, sideburn);
        }
    }
    c
}

/// Fringe coverage from which a point under it counts as hidden: the hair is painted more
/// than half over it.
pub const HIDDEN_UNDER_HAIR: f64 = 0.5;

/// The fringe edge's wave: amplitude and period, mm (locks of hair along the edge).
pub(super) const FRINGE_WAVE_MM: f64 = 1.5;
pub(super) const FRINGE_WAVE_PERIOD_MM: f64 = 4.0;
/// Number of distinct phases of the fringe's wave (drawn from the skin noise seed).
pub(super) const FRINGE_PHASES: u64 = 97;

/// Coverage of a fringe whose edge is at height `edge` at a texel at height `y` (mm).
#[inline]
pub(super) fn fringe_coverage(y: f64, edge: f64) -> f64 {
    coverage(y - edge, 2.0 * EDGE_MM)
}

pub(super) fn fringe_phase(look: &Appearance) -> f64 {
    (look.skin_noise_seed % FRINGE_PHASES) as f64
}

/// Paints the face texture for `generic`'s uv atlas: `size` x `size` texels (a
/// [`TexturePlan`] made and used once; sets reuse one plan).
pub fn face_texture(generic: &FaceModel, look: &Appearance, size: u32) -> RgbImage {
    TexturePlan::new(generic, size).paint(look)
}
