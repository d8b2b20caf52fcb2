//! The person-independent half of the face texture: each texel's place in the atlas domain
//! `(s, y)` and its feature masks (lids, lashes, brows, lips, nostrils, shading, sideburns)
//! drawn from the generic model's landmarks, computed once per set.

use crate::geometry::Side;
use crate::landmarks::scheme::{LandmarkId, Lateral, Midline};
use crate::model::FaceModel;
use crate::numeric::smoothstep;
use rayon::prelude::*;

/// The generic model's landmarks in the atlas domain `(s, y)` (mm), and the map between
/// texels and the domain.
pub(super) struct Domain {
    /// uv units per mm.
    pub(super) k: f64,
    /// v of the reference landmark and its y.
    pub(super) v_ref: f64,
    pub(super) y_ref: f64,
    pub(super) points: std::collections::BTreeMap<LandmarkId, [f64; 2]>,
}

impl Domain {
    pub(super) fn new(generic: &FaceModel) -> Domain {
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

    pub(super) fn at(&self, id: LandmarkId) -> [f64; 2] {
        self.points[&id]
    }

    pub(super) fn left(&self, l: Lateral) -> [f64; 2] {
        self.at(LandmarkId::Lateral(Side::Left, l))
    }

    pub(super) fn mid(&self, m: Midline) -> [f64; 2] {
        self.at(LandmarkId::Midline(m))
    }
}

/// The parabola through three points (x, y) evaluated at x.
#[inline]
pub(super) fn parabola(p: [[f64; 2]; 3], x: f64) -> f64 {
    let [[x0, y0], [x1, y1], [x2, y2]] = p;
    y0 * (x - x1) * (x - x2) / ((x0 - x1) * (x0 - x2))
        + y1 * (x - x0) * (x - x2) / ((x1 - x0) * (x1 - x2))
        + y2 * (x - x0) * (x - x1) / ((x2 - x0) * (x2 - x1))
}

/// 1 inside, 0 outside, a linear ramp `soft` wide centred on the edge at signed distance 0
/// (positive inside).
#[inline]
pub(super) fn coverage(inside_by: f64, soft: f64) -> f64 {
    (inside_by / soft + 0.5).clamp(0.0, 1.0)
}

#[inline]
pub(super) fn gauss2(ds: f64, dy: f64, ss: f64, sy: f64) -> f64 {
    (-0.5 * ((ds / ss).powi(2) + (dy / sy).powi(2))).exp()
}

/// Darkening at the outer eye corner (the lateral canthus' recess).
pub(super) const CANTHUS_SHADOW: f64 = 0.3;
/// Height of the upper lid's crease above the lid margin, mm (Farkas: 7 to 10 mm above the
/// lashes in adults; the fold itself sits lower), and its darkening.
pub(super) const LID_CREASE_MM: f64 = 4.0;
pub(super) const LID_CREASE_SHADOW: f64 = 0.3;
/// Range of the person's eye-socket darkening under the brow ridge
/// ([`Appearance::socket_shadow`]): the socket is the darkest skin of a lit face.
pub(super) const SOCKET_SHADOW: [f64; 2] = [0.1, 0.24];
/// Darkening of the alar crease: the nose wing's groove, the feature that outlines the
/// nose in a profile.
pub(super) const ALAR_SHADOW: f64 = 0.3;
/// Soft edge of painted features, mm: about a texel and a half at the default atlas size,
/// so edges are smooth but sharp at portrait scale.
pub(super) const EDGE_MM: f64 = 0.8;
/// Height of the upper lash line above the lid margin, mm, and its opacity at the margin
/// (lashes read as a near-black stroke, the eye's outline in a profile).
pub(super) const LASH_MM: f64 = 2.0;
pub(super) const LASH_OPACITY: f64 = 0.92;
/// How far the lash line runs on past the outer eye corner, mm: the lashes' outer tuft,
/// which marks the eye in a profile.
pub(super) const LASH_WING_MM: f64 = 5.0;
/// Height of the lower lid line, mm, and its opacity (the lower lashes and the lid's wet
/// margin, fainter than the upper line).
pub(super) const LOWER_LID_MM: f64 = 0.7;
pub(super) const LOWER_LID_OPACITY: f64 = 0.5;
/// Brow thickness at its inner end and at its outer end, mm (Farkas' brow height ~ 6 to
/// 8 mm medially, tapering laterally).
pub(super) const BROW_THICKNESS_MM: [f64; 2] = [7.5, 3.0];
/// Nostril ellipse: centre's fraction of the alare's s, centre above the subnasale, semi
/// axes across and up, mm.
pub(super) const NOSTRIL: [f64; 4] = [0.5, 2.5, 4.5, 2.0];
/// Skin blotch noise: cell size, mm, and relative brightness amplitude.
pub(super) const SKIN_NOISE: (f64, f64) = (9.0, 0.05);
/// Hairline rise towards the temples: mm per mm^2 of s (the hairline's M shape).
pub(super) const HAIRLINE_RISE: f64 = 0.004;
/// Sideburns: hair where |s| exceeds this, mm (the mask's back edge is at ~110) and above
/// the height below.
pub(super) const SIDEBURN_S_MM: f64 = 102.0;
/// Lowest point of the sideburns, mm (about the zygion's height).
pub const SIDEBURN_Y_MM: f64 = 18.0;
/// Clamp of the sideburn's stored depth, mm: far enough past the raggedness and soft edge.
pub(super) const SIDEBURN_DEPTH_MM: f64 = 12.0;
/// The sideburn edge's raggedness (half-range of its noise offset) and softness, mm.
pub(super) const SIDEBURN_RAGGED_MM: f64 = 3.0;
pub(super) const SIDEBURN_SOFT_MM: f64 = 3.0;
/// Hair density at the sideburn's edge relative to inside (temples thin out).
pub(super) const SIDEBURN_THIN: f64 = 0.55;
/// How far the hair's front edge comes forward per mm of height above the sideburn's
/// lowest point (the temple's hairline runs up and forward to the forehead's corner).
pub(super) const SIDEBURN_SLANT: f64 = 0.3;

/// What the face texture's painter needs at one texel that is the same for every person:
/// its place in the atlas domain and the feature masks drawn from the generic model's
/// landmarks (alphas in [0, 1], shading factors).
#[derive(Clone, Copy, Debug, Default)]
pub(super) struct Texel {
    /// Signed s (mm around the head, + on the left) and y (mm up).
    pub(super) s_signed: f32,
    pub(super) y: f32,
    /// Weight of the cheeks' redness.
    pub(super) cheek: f32,
    /// The eye socket's Gaussian (scaled per person by [`Appearance::socket_shadow`]).
    pub(super) socket: f32,
    /// The product of the person-independent shading factors (canthus, lid crease, under
    /// the nose, alar crease).
    pub(super) shade: f32,
    /// Lip coverage and the dark line where the lips meet.
    pub(super) lips: f32,
    pub(super) lip_line: f32,
    /// Nostril coverage.
    pub(super) nostril: f32,
    /// Upper lash line and lower lid line.
    pub(super) lash: f32,
    pub(super) lower_lid: f32,
    /// Brow coverage (before the person's density and hair streaks).
    pub(super) brow: f32,
    /// How far inside the temple hair and sideburn's smooth outline the texel is, mm
    /// (negative outside, clamped to +-[`SIDEBURN_DEPTH_MM`]); the painter roughens the
    /// edge per person.
    pub(super) sideburn: f32,
}

/// The generic model's landmarks the face's features are drawn from, in the atlas domain
/// (mm, the left side's): lids, brows, pupil, nose and mouth.
#[derive(Clone, Copy)]
struct Features {
    endo: [f64; 2],
    exo: [f64; 2],
    upper_lid: [[f64; 2]; 3],
    lower_lid: [[f64; 2]; 3],
    brow_pts: [[f64; 2]; 3],
    pupil: [f64; 2],
    alare: [f64; 2],
    cheilion: [f64; 2],
    sn: [f64; 2],
    ls: [f64; 2],
    st: [f64; 2],
    li: [f64; 2],
}

impl Features {
    fn new(d: &Domain) -> Features {
        let (endo, exo) = (d.left(Lateral::Endocanthion), d.left(Lateral::Exocanthion));
        Features {
            endo,
            exo,
            upper_lid: [endo, d.left(Lateral::PalpebraleSuperius), exo],
            lower_lid: [endo, d.left(Lateral::PalpebraleInferius), exo],
            brow_pts: [
                d.left(Lateral::BrowInner),
                d.left(Lateral::BrowPeak),
                d.left(Lateral::BrowOuter),
            ],
            pupil: d.left(Lateral::Pupil),
            alare: d.left(Lateral::Alare),
            cheilion: d.left(Lateral::Cheilion),
            sn: d.mid(Midline::Subnasale),
            ls: d.mid(Midline::LabraleSuperius),
            st: d.mid(Midline::Stomion),
            li: d.mid(Midline::LabraleInferius),
        }
    }

    /// The masks of the texel at domain point (`s_signed`, `y`), mm.
    fn texel(&self, s_signed: f64, y: f64) -> Texel {
        let s = s_signed.abs();
        let (cheek, socket, shade) = self.shading(s, y);
        let (lips, lip_line, nostril) = self.mouth_and_nose(s, y);
        let (lash, lower, brow) = self.lids_and_brows(s, y);
        // Temple hair and sideburn: behind a front edge that slants forward as
        // it rises, down to about the zygion's height.
        let front = SIDEBURN_S_MM - SIDEBURN_SLANT * (y - SIDEBURN_Y_MM).max(0.0);
        let sideburn = (s - front)
            .min(y - SIDEBURN_Y_MM)
            .clamp(-SIDEBURN_DEPTH_MM, SIDEBURN_DEPTH_MM);
        Texel {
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
        }
    }

    /// Cheek redness, the eye socket's Gaussian and the product of the shading factors at
    /// (|s|, y).
    fn shading(&self, s: f64, y: f64) -> (f64, f64, f64) {
        let Features {
            endo,
            exo,
            upper_lid,
            pupil,
            alare,
            sn,
            ..
        } = *self;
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
        let mut shade = 1.0 - CANTHUS_SHADOW * gauss2(s - exo[0] - 2.0, y - exo[1] - 1.0, 5.0, 4.0);
        if s > endo[0] && s < exo[0] + 2.0 {
            let crease = parabola(upper_lid, s.min(exo[0])) + LID_CREASE_MM;
            shade *= 1.0 - LID_CREASE_SHADOW * gauss2(0.0, y - crease, 1.0, 1.0);
        }
        // Shadow under the nose and in the alar crease.
        shade *= 1.0 - 0.22 * gauss2(s, y - sn[1], 7.0, 2.5);
        shade *= 1.0 - ALAR_SHADOW * gauss2(s - alare[0], y - alare[1], 3.0, 5.0);
        (cheek, socket, shade)
    }

    /// Lip coverage, the line where the lips meet and nostril coverage at (|s|, y).
    fn mouth_and_nose(&self, s: f64, y: f64) -> (f64, f64, f64) {
        let Features {
            alare,
            cheilion,
            sn,
            ls,
            st,
            li,
            ..
        } = *self;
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
        (lips, lip_line, nostril)
    }

    /// The upper lash line, the lower lid line and brow coverage at (|s|, y).
    fn lids_and_brows(&self, s: f64, y: f64) -> (f64, f64, f64) {
        let Features {
            endo,
            exo,
            upper_lid,
            lower_lid,
            brow_pts,
            ..
        } = *self;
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
            let t = ((s - brow_pts[0][0]) / (brow_pts[2][0] - brow_pts[0][0])).clamp(0.0, 1.0);
            let upper = parabola(brow_pts, s);
            let thick = BROW_THICKNESS_MM[0] + t * (BROW_THICKNESS_MM[1] - BROW_THICKNESS_MM[0]);
            let inside = (upper - y).min(y - (upper - thick));
            let ends = smoothstep((s - brow_pts[0][0] + 3.0) / 4.0)
                * smoothstep((brow_pts[2][0] + 2.0 - s) / 4.0);
            brow = coverage(inside, EDGE_MM) * ends;
        }
        (lash, lower, brow)
    }
}

/// The person-independent half of the face texture, computed once per set: every texel's
/// domain position and feature masks. Painting a person then costs a few noise look-ups
/// and blends per texel instead of a dozen Gaussians (the masks were two thirds of the
/// painter's time).
pub struct TexturePlan {
    pub(super) size: u32,
    pub(super) texels: Vec<Texel>,
    /// Per texel row, the columns `lo..hi` that a render or the skirt can read
    /// ([`painted_spans`]); the rest of the row is never looked at and left plain skin.
    pub(super) spans: Vec<(usize, usize)>,
    /// The brow peak's height in the domain, mm (the fringe is placed above it).
    pub(super) brow_peak_y: f64,
    pub(super) domain: Domain,
}

impl TexturePlan {
    /// The plan for `generic`'s uv atlas at `size` x `size` texels.
    pub fn new(generic: &FaceModel, size: u32) -> TexturePlan {
        let d = Domain::new(generic);
        let features = Features::new(&d);
        let n = size as usize;
        let mut texels = vec![Texel::default(); n * n];
        texels.par_chunks_mut(n).enumerate().for_each(|(row, out)| {
            let v = (row as f64 + 0.5) / n as f64;
            let y = d.y_ref - (v - d.v_ref) / d.k;
            for (col, t) in out.iter_mut().enumerate() {
                let u = (col as f64 + 0.5) / n as f64;
                let s_signed = (u - 0.5) / d.k;
                *t = features.texel(s_signed, y);
            }
        });
        TexturePlan {
            size,
            texels,
            spans: painted_spans(&generic.uvs, &generic.triangles, size),
            brow_peak_y: features.brow_pts[1][1],
            domain: d,
        }
    }

    /// The atlas side, texels.
    pub fn size(&self) -> u32 {
        self.size
    }
}

/// How far outside the uv chart's triangles a texel can still be read, texels: bilinear
/// filtering reads the texels either side of a sample's uv (1), and the skin skirt takes
/// the mask's edge colour as the mean of a box of [`crate::synth::head::EDGE_COLOUR_RADIUS`]
/// texels around the floored uv of a border vertex; one more for rounding.
pub(super) const READ_MARGIN_TEXELS: f64 = crate::synth::head::EDGE_COLOUR_RADIUS as f64 + 2.0;

/// Per row of a `size` x `size` atlas, the column range `lo..hi` holding every texel a
/// render of `triangles` (at `uvs`) or the skirt can read: each triangle's uv bounding
/// box grown by [`READ_MARGIN_TEXELS`]. About 45% of the bundled model's atlas lies
/// outside, and painting only the rest (exactly the texels that are ever read, so the
/// renders are the same) saves that share of the painter's time. A row no box touches is
/// `(0, 0)`.
pub(super) fn painted_spans(
    uvs: &[[f64; 2]],
    triangles: &[[u32; 3]],
    size: u32,
) -> Vec<(usize, usize)> {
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
