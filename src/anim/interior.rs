//! The inside of the mouth: a dark mouth bag, upper and lower teeth and a tongue, built
//! for each pose from the posed lips and the jaw rather than stored in `model.json`.
//!
//! Built, not stored: everything here follows from the lip seam, the lip landmarks and the
//! jaw, which the model already has, so storing it would only add bytes and a second copy
//! that could disagree with the fitted lips. It is a few hundred vertices, cheap to build
//! per frame.
//!
//! - **Bag.** A tube from the mouth opening's rim (the posed upper and lower seam, joined at
//!   the cheilions) back to an end wall, widening a little inside. Its rim *is* the lips'
//!   edge, so it can never poke out of the face; its lower half follows the jaw. Through an
//!   open mouth one sees its dark inside, never the inside of the mask or what is behind it.
//! - **Teeth.** Two arches of blocks (ten per jaw, incisors to premolars) a few millimetres
//!   behind the lips, the upper fixed to the skull, the lower turned with the jaw; they show
//!   only where the lips have parted, because everywhere else the lips are in front.
//! - **Tongue.** A flattened ellipsoid on the floor of the mouth, turned with the jaw.
//!
//! Sizes are in the mouth's proportions (its width cheilion to cheilion) and the face's
//! scale, placed in the face's frame ([`FaceFrame`]) from the stomion.

use crate::anim::frame::FaceFrame;
use crate::anim::mouth::Jaw;
use crate::geometry::Side;
use crate::landmarks::scheme::{LandmarkId, Lateral, Midline};
use crate::model::FaceModel;
use crate::render::shapes::uv_sphere;
use nalgebra::Vector3;

/// The bag's depth behind the stomion on the generic face, mm.
const BAG_DEPTH: f64 = 32.0;
/// The bag's end wall: half-width as a fraction of the mouth's, and its height above and
/// below the stomion on the generic face, mm.
const BAG_END: (f64, f64, f64) = (0.85, 14.0, 16.0);
/// How far the bag bulges out between its rim and its end wall, mm on the generic face.
const BAG_BULGE: f64 = 3.0;
/// Rings of the bag between its rim and its end wall.
const BAG_RINGS: usize = 5;
/// Teeth per jaw (five each side: two incisors, the canine, two premolars).
const TEETH_PER_JAW: usize = 10;
/// The arch's half-width as a fraction of the mouth's, and its depth (front teeth to the
/// second premolars), mm on the generic face.
const ARCH: (f64, f64) = (0.72, 20.0);
/// How far the upper incisors' front lies behind the stomion, mm on the generic face
/// (the lips' thickness).
const TEETH_BEHIND: f64 = 7.0;
/// Tooth thickness front to back, and the gap between neighbouring teeth, mm.
const TOOTH_DEPTH_GAP: (f64, f64) = (6.0, 0.35);
/// Upper teeth: from the gum line above the stomion down to the incisal edge below it, mm.
const UPPER_TEETH: (f64, f64) = (9.0, -1.5);
/// Lower teeth: their top edge (just over the upper edge: the overbite) down to the gum,
/// mm, and how far they sit inside the upper arch (the overjet).
const LOWER_TEETH: (f64, f64, f64) = (0.5, -9.0, 2.0);
/// How much shorter the teeth get towards the back of the arch, mm.
const TOOTH_TAPER: f64 = 1.0;
/// The tongue: its centre below the stomion and behind the front teeth, and its half-axes
/// (as a fraction of the mouth's half-width; up; back), mm on the generic face.
const TONGUE: (f64, f64, f64, f64, f64) = (8.0, 16.0, 0.55, 6.0, 15.0);
/// Colours: the bag's dark inside, enamel, the tongue.
pub const BAG_COLOUR: [u8; 3] = [52, 18, 22];
/// Enamel, a warm off-white.
pub const TEETH_COLOUR: [u8; 3] = [236, 230, 212];
/// The tongue's pink.
pub const TONGUE_COLOUR: [u8; 3] = [178, 84, 90];

/// What an interior part is made of and how it is drawn.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum InteriorKind {
    /// The dark bag, drawn unlit: a cavity is dark whatever the light.
    Bag,
    /// Teeth, lit.
    Teeth,
    /// The tongue, lit.
    Tongue,
}

/// One part of the mouth's inside: a triangle mesh and what it is.
#[derive(Clone, Debug, PartialEq)]
pub struct InteriorPart {
    /// What it is.
    pub kind: InteriorKind,
    /// Vertex positions, model space, mm.
    pub positions: Vec<Vector3<f64>>,
    /// Triangles as vertex indices.
    pub triangles: Vec<[u32; 3]>,
}

/// The mouth's inside at one pose.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct MouthInterior {
    /// Bag, upper teeth, lower teeth and tongue (none for a model without a lip seam).
    pub parts: Vec<InteriorPart>,
}

/// The mouth's frame: the neutral stomion, the face's axes and the mouth's half-width.
struct MouthFrame<'a> {
    frame: &'a FaceFrame,
    origin: Vector3<f64>,
    half_width: f64,
}

impl MouthFrame<'_> {
    /// A point at (lateral, up, back) mm from the stomion.
    fn at(&self, lateral: f64, up: f64, back: f64) -> Vector3<f64> {
        self.origin + self.frame.world(&Vector3::new(lateral, up, -back))
    }
}

/// The inside of the mouth of `model` at the posed facemask `positions` with the jaw open
/// by `jaw_degrees`.
pub fn mouth_interior(
    model: &FaceModel,
    frame: &FaceFrame,
    jaw: &Jaw,
    jaw_degrees: f64,
    positions: &[Vector3<f64>],
) -> MouthInterior {
    if model.rig.lip_seam.is_empty() || positions.len() != model.vertices.len() {
        return MouthInterior::default();
    }
    let p = |id| model.landmark_position(id).0;
    let cl = p(LandmarkId::Lateral(Side::Left, Lateral::Cheilion));
    let cr = p(LandmarkId::Lateral(Side::Right, Lateral::Cheilion));
    let mouth = MouthFrame {
        frame,
        origin: p(LandmarkId::Midline(Midline::Stomion)),
        half_width: ((cl - cr).dot(&frame.lateral) / 2.0)
            .abs()
            .max(f64::EPSILON),
    };
    let lower = |q: Vector3<f64>| jaw.moved(&q, jaw_degrees, 1.0);
    let upper_teeth = teeth(&mouth, UPPER_TEETH.0, UPPER_TEETH.1, 0.0, TOOTH_TAPER);
    let mut lower_teeth = teeth(
        &mouth,
        LOWER_TEETH.0,
        LOWER_TEETH.1,
        LOWER_TEETH.2,
        -TOOTH_TAPER,
    );
    lower_teeth
        .positions
        .iter_mut()
        .for_each(|q| *q = lower(*q));
    let mut tongue = tongue(&mouth);
    tongue.positions.iter_mut().for_each(|q| *q = lower(*q));
    MouthInterior {
        parts: vec![
            bag(model, &mouth, jaw, jaw_degrees, positions),
            upper_teeth,
            lower_teeth,
            tongue,
        ],
    }
}

/// Which half of the mouth a point of the bag's rim belongs to.
#[derive(Clone, Copy, PartialEq)]
enum Half {
    Upper,
    Lower,
    Corner,
}

/// The bag: rings from the posed rim to the end wall, and the wall's fan.
fn bag(
    model: &FaceModel,
    mouth: &MouthFrame,
    jaw: &Jaw,
    jaw_degrees: f64,
    positions: &[Vector3<f64>],
) -> InteriorPart {
    let s = mouth.frame.scale;
    let rim = rim_of(model);
    let (end_w, end_up, end_down) = BAG_END;
    let place = |q: Vector3<f64>, half: Half| match half {
        Half::Upper => q,
        Half::Lower => jaw.moved(&q, jaw_degrees, 1.0),
        Half::Corner => jaw.moved(&q, jaw_degrees, 0.5),
    };
    let centre_of = |half| place(mouth.at(0.0, 0.0, BAG_DEPTH * s), half);
    let mut positions_out = Vec::with_capacity(rim.len() * (BAG_RINGS + 1) + 1);
    let ends: Vec<(Vector3<f64>, Vector3<f64>)> = rim
        .iter()
        .map(|&(v, half)| {
            let u = (mouth.frame.local(&(model.vertices[v].0 - mouth.origin)).x / mouth.half_width)
                .clamp(-1.0, 1.0);
            let arch = (1.0 - u * u).sqrt();
            let h = match half {
                Half::Upper => end_up * s * arch,
                Half::Lower => -end_down * s * arch,
                Half::Corner => 0.0,
            };
            let end = place(
                mouth.at(end_w * u * mouth.half_width, h, BAG_DEPTH * s),
                half,
            );
            let out = (end - centre_of(half))
                .try_normalize(f64::EPSILON)
                .unwrap_or_default();
            (end, out)
        })
        .collect();
    for k in 0..=BAG_RINGS {
        let t = k as f64 / BAG_RINGS as f64;
        let bulge = BAG_BULGE * s * (std::f64::consts::PI * t).sin();
        for (&(v, _), &(end, out)) in rim.iter().zip(&ends) {
            positions_out.push(positions[v] * (1.0 - t) + end * t + out * bulge);
        }
    }
    positions_out.push((centre_of(Half::Upper) + centre_of(Half::Lower)) / 2.0);
    InteriorPart {
        kind: InteriorKind::Bag,
        positions: positions_out,
        triangles: tube_triangles(rim.len()),
    }
}

/// The mouth opening's rim as facemask vertices: the right corner, the upper seam right to
/// left, the left corner, the lower seam back.
fn rim_of(model: &FaceModel) -> Vec<(usize, Half)> {
    let corner = |side| model.landmark_vertex(LandmarkId::Lateral(side, Lateral::Cheilion));
    let seam = &model.rig.lip_seam;
    std::iter::once((corner(Side::Right), Half::Corner))
        .chain(seam.iter().map(|p| (p[0] as usize, Half::Upper)))
        .chain(std::iter::once((corner(Side::Left), Half::Corner)))
        .chain(seam.iter().rev().map(|p| (p[1] as usize, Half::Lower)))
        .collect()
}

/// The bag's triangles: [`BAG_RINGS`] bands between rings of `m` vertices, then a fan from
/// the last ring to the hub vertex after them.
fn tube_triangles(m: usize) -> Vec<[u32; 3]> {
    let mut triangles = Vec::new();
    for k in 0..BAG_RINGS {
        for j in 0..m {
            let (a, b) = ((k * m + j) as u32, (k * m + (j + 1) % m) as u32);
            let (c, d) = (a + m as u32, b + m as u32);
            triangles.push([a, b, d]);
            triangles.push([a, d, c]);
        }
    }
    let hub = ((BAG_RINGS + 1) * m) as u32;
    let last = (BAG_RINGS * m) as u32;
    for j in 0..m as u32 {
        triangles.push([last + j, last + (j + 1) % m as u32, hub]);
    }
    triangles
}

/// One arch of teeth in the neutral mouth: blocks from `top` to `bottom` (mm from the
/// stomion), `inset` mm inside the upper arch, each `taper` mm shorter at the back end
/// (positive raises the lower edge, negative lowers the upper).
fn teeth(mouth: &MouthFrame, top: f64, bottom: f64, inset: f64, taper: f64) -> InteriorPart {
    let s = mouth.frame.scale;
    let (depth, gap) = (TOOTH_DEPTH_GAP.0 * s, TOOTH_DEPTH_GAP.1 * s);
    let half_w = ARCH.0 * mouth.half_width - inset * s;
    let arch_depth = ARCH.1 * s;
    let front = (TEETH_BEHIND + inset) * s;
    // The arch: x = half_w sin a, back = front + arch_depth (1 - cos a), a in +-90 degrees.
    let point = |a: f64, inward: f64, y: f64| {
        let (x, back) = (half_w * a.sin(), front + arch_depth * (1.0 - a.cos()));
        // Inward: towards the arch's inside (the mouth's middle, further back), along the
        // normal of the arch's tangent (half_w cos a, arch_depth sin a).
        let (nx, nb) = (-a.sin() * arch_depth, a.cos() * half_w);
        let len = nx.hypot(nb).max(f64::EPSILON);
        mouth.at(x + nx / len * inward, y, back + nb / len * inward)
    };
    let mut positions = Vec::new();
    let mut triangles = Vec::new();
    let span = std::f64::consts::PI / TEETH_PER_JAW as f64;
    for i in 0..TEETH_PER_JAW {
        let a0 = -std::f64::consts::FRAC_PI_2 + i as f64 * span;
        let ends = [a0, a0 + span];
        let base = positions.len() as u32;
        for (e, &a) in ends.iter().enumerate() {
            // The gap's angle: `gap` of arch length, half on each side.
            let a = a + if e == 0 { 1.0 } else { -1.0 } * gap / (2.0 * half_w.max(1.0));
            let back_share = (a.abs() / std::f64::consts::FRAC_PI_2).min(1.0);
            let (t, b) = if taper > 0.0 {
                (top, bottom + taper * s * back_share)
            } else {
                (top + taper * s * back_share, bottom)
            };
            for (inward, y) in [(0.0, t * s), (0.0, b * s), (depth, b * s), (depth, t * s)] {
                positions.push(point(a, inward, y));
            }
        }
        // Corners 0..4 at the first end, 4..8 at the second: front top, front bottom,
        // back bottom, back top.
        let quads = [
            [0, 4, 5, 1],
            [1, 5, 6, 2],
            [2, 6, 7, 3],
            [3, 7, 4, 0],
            [0, 1, 2, 3],
            [4, 7, 6, 5],
        ];
        for q in quads {
            let [a, b, c, d] = q.map(|k| base + k);
            triangles.push([a, b, c]);
            triangles.push([a, c, d]);
        }
    }
    InteriorPart {
        kind: InteriorKind::Teeth,
        positions,
        triangles,
    }
}

/// The tongue in the neutral mouth: a flattened ellipsoid on the mouth's floor.
fn tongue(mouth: &MouthFrame) -> InteriorPart {
    let s = mouth.frame.scale;
    let (below, behind, wide, tall, long) = TONGUE;
    let ball = uv_sphere(Vector3::zeros(), 1.0, 10, 16);
    let positions = ball
        .positions
        .iter()
        .map(|q| {
            mouth.at(
                q.x * wide * mouth.half_width,
                -below * s + q.y * tall * s,
                (TEETH_BEHIND + behind) * s - q.z * long * s,
            )
        })
        .collect();
    InteriorPart {
        kind: InteriorKind::Tongue,
        positions,
        triangles: ball.triangles,
    }
}
