//! The parts of a synthetic head that the facemask lacks and a profile shows: the head's
//! surfaces, modelled ears, a skin skirt that blends the mask's edge into the head, and
//! the hair's volume.
//!
//! Why: the facemask stops at the jaw line, in front of the ears and at the hairline. Drawn
//! against plain ellipsoids its edge shows as a seam (a change of colour and of shading
//! along a line no real head has), its jaw edge ends in mid-air, and ellipsoid ears read
//! as beans. So:
//! - [`Surface`]s: the braincase as one [`Skull`] (the cranium and occiput ellipsoids
//!   joined by a rounded maximum of their radii seen from one centre: two ellipsoids drew
//!   a ridge where they crossed), and ellipsoids for the throat and the neck, the neck
//!   sheared so it leans forward as necks do and its back meets the occiput at the nape.
//! - [`ear`] builds an ear procedurally: a height field over an egg-shaped outline (the
//!   helix rim, the antihelix ridge, the concha's hollow, the tragus, a flat lobe), flared
//!   away from the head at the back, tilted back as ears are, and closed by a short wall
//!   to the scalp; a few hundred triangles per ear, darkened where it is hollow.
//! - [`skirt`] continues the mask's outer border ring outward along the surface and bends
//!   it down onto the nearest head surface (a cubic Bezier per border vertex that leaves
//!   along the mask's tangent and arrives along the surface's, landing just under it where
//!   a point 14 mm beyond the border projects, the landing line smoothed round the
//!   border's corners so the jaw's angle leaves no corner under the jaw), its colour
//!   fading from the mask's own edge colour to the colour of the surface it lands on, so no
//!   line marks where the mask ends; under the jaw it lands on the throat and the neck,
//!   forming the jaw's underside.
//! - [`hair_lift`] is how far the hair stands off the scalp: nothing at the hairline and
//!   the forehead, growing towards the crown and the back of the head, so the hair is a
//!   volume and not a painted cap.
//!
//! All are functions of the generic model's frame and of the subject's posed mesh
//! only, so they are deterministic; none carries landmarks (the truth's hidden flags come
//! from the z-buffer, so an ear covering a point hides it, as it should).

mod ear;

pub use ear::ear;

use super::appearance::smoothstep;
use super::mix_colour;
use crate::model::smooth_normals;
use crate::render::shapes::{uv_sphere, Shape};
use image::RgbImage;
use nalgebra::Vector3;
use std::collections::BTreeMap;

/// Which ear.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum EarSide {
    /// The subject's left (+x in the model frame).
    Left,
    /// The subject's right (-x).
    Right,
}

/// A coloured mesh of the head (positions in the generic frame until warped).
#[derive(Clone, Debug, Default)]
pub struct HeadPart {
    /// Vertex positions, mm.
    pub positions: Vec<Vector3<f64>>,
    /// Triangles.
    pub triangles: Vec<[u32; 3]>,
    /// A colour per vertex.
    pub colours: Vec<[u8; 3]>,
}

/// Flips every triangle of `part` when its centre vertex's normal (vertex 0) points
/// against `outwards`, so the lit side faces away from the head whatever the winding.
pub(super) fn orient_outwards(part: &mut HeadPart, outwards: Vector3<f64>) {
    let n = smooth_normals(&part.positions, &part.triangles);
    if n.first().is_some_and(|n0| n0.dot(&outwards) < 0.0) {
        for t in &mut part.triangles {
            t.swap(1, 2);
        }
    }
}

/// The mask's outer border: its longest loop of boundary edges (the others are the eye
/// openings), in order, as vertex indices, each with the third vertex of its edge's
/// triangle (which lies inside the mask).
pub fn outer_border(triangles: &[[u32; 3]]) -> Vec<(u32, u32)> {
    let mut count: BTreeMap<(u32, u32), u32> = BTreeMap::new();
    for t in triangles {
        for k in 0..3 {
            let (a, b) = (t[k], t[(k + 1) % 3]);
            *count.entry((a.min(b), a.max(b))).or_default() += 1;
        }
    }
    // Directed boundary edges a -> b with the triangle's third vertex.
    let mut next: BTreeMap<u32, (u32, u32)> = BTreeMap::new();
    for t in triangles {
        for k in 0..3 {
            let (a, b, c) = (t[k], t[(k + 1) % 3], t[(k + 2) % 3]);
            if count.get(&(a.min(b), a.max(b))) == Some(&1) {
                next.insert(a, (b, c));
            }
        }
    }
    let mut best: Vec<(u32, u32)> = Vec::new();
    let mut seen = std::collections::BTreeSet::new();
    for &start in next.keys() {
        if seen.contains(&start) {
            continue;
        }
        let mut lp = Vec::new();
        let mut v = start;
        while seen.insert(v) {
            let Some(&(b, inner)) = next.get(&v) else {
                break;
            };
            lp.push((v, inner));
            v = b;
        }
        if lp.len() > best.len() {
            best = lp;
        }
    }
    best
}

/// Skirt rings beyond the mask's border: enough for the roll under the jaw to read as a
/// curve and not as facets.
const SKIRT_RINGS: usize = 6;
/// The skirt's end sinks this far under the surface it lands on, mm, so the z-buffer
/// hides its last edge (it arrives tangent to the surface, so a small sink suffices).
const SKIRT_SINK_MM: f64 = 0.8;
/// The skirt leaves the border along the mask's surface for this fraction of its span
/// (the first Bezier control point's distance), so the shading continues smoothly off
/// the mask.
const SKIRT_LEAD: f64 = 0.45;
/// The skirt arrives along the surface it lands on for this fraction of its span (the
/// second control point, in the landing point's tangent plane): a skirt that dived into
/// the surface drew a crease where it met it (seen as a line where the mask's top meets a
/// bald scalp).
const SKIRT_LAND_LEAD: f64 = 0.35;
/// The skirt lands where a point this far out along the surface from the border projects
/// onto the head, mm: the mask stands a few mm proud of the ellipsoids, and a skirt that
/// dived straight down to them was seen edge-on as a dark line round the mask.
const SKIRT_REACH_MM: f64 = 14.0;
/// Passes of neighbour averaging along the border loop applied to the skirt's aim points
/// (where it lands; it still leaves along each border vertex's own tangent): the mask's
/// border is a polygon with a corner at the jaw's angle, and a skirt that copied it drew
/// that corner under the jaw.
const SKIRT_SMOOTHING_PASSES: usize = 12;

/// A head ellipsoid as (centre, radii x, y, z in front, z behind), generic frame, mm.
pub type Ellipsoid = ([f64; 3], [f64; 4]);

/// The distance from `from` (inside `e`) along the unit direction `d` to `e`'s surface.
fn exit_distance(e: &Ellipsoid, from: &Vector3<f64>, d: &Vector3<f64>) -> f64 {
    let (c, r) = e;
    let o = from - Vector3::from(*c);
    let solve = |rz: f64| {
        let s = Vector3::new(1.0 / r[0], 1.0 / r[1], 1.0 / rz);
        let (oo, dd) = (o.component_mul(&s), d.component_mul(&s));
        let a = dd.norm_squared().max(f64::EPSILON);
        let b = oo.dot(&dd);
        let cc = oo.norm_squared() - 1.0;
        (-b + (b * b - a * cc).max(0.0).sqrt()) / a
    };
    let t = solve(r[2]);
    if o.z + t * d.z >= 0.0 {
        t
    } else {
        solve(r[3])
    }
}

/// The larger of `a` and `b`, rounded over a band `width` wide (a polynomial smooth
/// maximum: equal to the maximum when they differ by more than `width`, at most
/// `width / 4` above it where they meet).
fn smooth_max(a: f64, b: f64, width: f64) -> f64 {
    let h = (0.5 + 0.5 * (a - b) / width).clamp(0.0, 1.0);
    b + (a - b) * h + width * h * (1.0 - h)
}

/// The braincase as one smooth surface: the union of a cranium and an occiput ellipsoid
/// seen radially from a common centre, their meeting rounded by `smooth_max` so no
/// ridge runs where one passes into the other (two separate ellipsoids drew one round the
/// back of the head).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Skull {
    /// A point inside both ellipsoids, mm.
    pub centre: [f64; 3],
    /// The cranium and the occiput.
    pub parts: [Ellipsoid; 2],
    /// Width of the rounded band where they meet, mm.
    pub blend_mm: f64,
}

impl Skull {
    /// The distance from the centre to the surface along the unit direction `d`.
    pub fn radius(&self, d: &Vector3<f64>) -> f64 {
        let c = Vector3::from(self.centre);
        let [a, b] = self.parts.map(|e| exit_distance(&e, &c, d));
        smooth_max(a, b, self.blend_mm)
    }
}

/// A closed surface of the head around the mask, generic frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Surface {
    /// The braincase.
    Skull(Skull),
    /// An ellipsoid (the neck, the throat), its z sheared by `tilt` mm per mm of height
    /// above `pivot_y` (a neck leans forward: its top is ahead of its base).
    Ellipsoid {
        /// The shape before the shear.
        shape: Ellipsoid,
        /// Forward lean, mm of z per mm of y.
        tilt: f64,
        /// Height where the shear is zero, mm.
        pivot_y: f64,
    },
}

impl Surface {
    /// An unsheared ellipsoid.
    pub const fn ellipsoid(shape: Ellipsoid) -> Surface {
        Surface::Ellipsoid {
            shape,
            tilt: 0.0,
            pivot_y: 0.0,
        }
    }

    /// The radial projection of `p` onto the surface and the outward direction there.
    fn project(&self, p: &Vector3<f64>) -> Option<(Vector3<f64>, Vector3<f64>)> {
        match *self {
            Surface::Skull(s) => {
                let c = Vector3::from(s.centre);
                let d = (p - c).try_normalize(f64::EPSILON)?;
                Some((c + s.radius(&d) * d, d))
            }
            Surface::Ellipsoid {
                shape: (c, r),
                tilt,
                pivot_y,
            } => {
                let shear = |q: Vector3<f64>, k: f64| {
                    Vector3::new(q.x, q.y, q.z + k * tilt * (q.y - pivot_y))
                };
                let q = shear(*p, -1.0);
                let c = Vector3::from(c);
                let d = q - c;
                let rz = if d.z >= 0.0 { r[2] } else { r[3] };
                let f = ((d.x / r[0]).powi(2) + (d.y / r[1]).powi(2) + (d.z / rz).powi(2)).sqrt();
                if f <= f64::EPSILON {
                    return None;
                }
                let on = c + d / f;
                // The ellipsoid's normal: the gradient of its implicit function.
                let g = Vector3::new(
                    (on.x - c.x) / (r[0] * r[0]),
                    (on.y - c.y) / (r[1] * r[1]),
                    (on.z - c.z) / (rz * rz),
                );
                let n = Vector3::new(g.x, g.y - tilt * g.z, g.z).try_normalize(f64::EPSILON)?;
                Some((shear(on, 1.0), n))
            }
        }
    }

    /// The surface as a mesh (`rings` x `segments` of a UV sphere mapped onto it) and a
    /// colour per vertex: `paint` sees the generic frame's position, each vertex is pushed
    /// out by `lift` mm (the hair's volume, [`hair_lift`]) and then placed by `warp`.
    pub fn mesh(
        &self,
        rings: u32,
        segments: u32,
        warp: &dyn Fn(&Vector3<f64>) -> Vector3<f64>,
        paint: &dyn Fn(&Vector3<f64>) -> [u8; 3],
        lift: &dyn Fn(&Vector3<f64>) -> f64,
    ) -> (Shape, Vec<[u8; 3]>) {
        let mut s = uv_sphere(Vector3::zeros(), 1.0, rings, segments);
        let mut colours = Vec::with_capacity(s.positions.len());
        for p in &mut s.positions {
            let q = match *self {
                Surface::Skull(skull) => Vector3::from(skull.centre) + skull.radius(p) * *p,
                Surface::Ellipsoid {
                    shape: (c, r),
                    tilt,
                    pivot_y,
                } => {
                    let rz = if p.z >= 0.0 { r[2] } else { r[3] };
                    let y = c[1] + r[1] * p.y;
                    Vector3::new(c[0] + r[0] * p.x, y, c[2] + rz * p.z + tilt * (y - pivot_y))
                }
            };
            colours.push(paint(&q));
            *p = warp(&(q + lift(&q) * *p));
        }
        (s, colours)
    }
}

/// Where a skirt from generic point `p` lands: the radial projection of `p` onto the
/// nearest of `surfaces`, sunk `SKIRT_SINK_MM` under it, and the surface's outward
/// direction there.
pub fn landing(p: &Vector3<f64>, surfaces: &[Surface]) -> (Vector3<f64>, Vector3<f64>) {
    let mut best = (f64::INFINITY, *p, Vector3::zeros());
    for s in surfaces {
        let Some((on, n)) = s.project(p) else {
            continue;
        };
        let dist = (on - p).norm();
        if dist < best.0 {
            best = (dist, on - SKIRT_SINK_MM * n, n);
        }
    }
    (best.1, best.2)
}

/// `points` (a closed loop) averaged with their neighbours `passes` times.
fn smooth_loop(points: &[Vector3<f64>], passes: usize) -> Vec<Vector3<f64>> {
    let n = points.len();
    let mut cur = points.to_vec();
    for _ in 0..passes {
        cur = (0..n)
            .map(|i| 0.25 * cur[(i + n - 1) % n] + 0.5 * cur[i] + 0.25 * cur[(i + 1) % n])
            .collect();
    }
    cur
}

/// The unit direction leaving the mask at border vertex `i`: along the surface (normal to
/// the vertex normal), across the border, away from the mask's inside.
fn outward(
    positions: &[Vector3<f64>],
    normals: &[Vector3<f64>],
    border: &[(u32, u32)],
    i: usize,
) -> Vector3<f64> {
    let n = border.len();
    let (v, inner) = border[i];
    let p = positions[v as usize];
    let prev = positions[border[(i + n - 1) % n].0 as usize];
    let next = positions[border[(i + 1) % n].0 as usize];
    let out = (next - prev)
        .cross(&normals[v as usize])
        .try_normalize(f64::EPSILON)
        .unwrap_or_else(Vector3::zeros);
    if out.dot(&(p - positions[inner as usize])) < 0.0 {
        -out
    } else {
        out
    }
}

/// The rings of a skirt from `positions`' border `border` to `ends` (one per border
/// vertex: where it lands and the landing surface's outward direction): ring 0 is the
/// border itself, the last ring the landing points, between them a cubic Bezier curve
/// that leaves the border along the mask's surface (towards `aims`) and arrives along the
/// landing surface.
fn skirt_rings(
    positions: &[Vector3<f64>],
    border: &[(u32, u32)],
    leads: &[Vector3<f64>],
    ends: &[(Vector3<f64>, Vector3<f64>)],
) -> Vec<Vec<Vector3<f64>>> {
    let n = border.len();
    let controls: Vec<[Vector3<f64>; 2]> = border
        .iter()
        .enumerate()
        .map(|(i, &(v, _))| {
            let p = positions[v as usize];
            let (end, normal) = ends[i];
            let span = (end - p).norm();
            let first = p + SKIRT_LEAD * span * leads[i];
            let back = first - end;
            let along = (back - back.dot(&normal) * normal)
                .try_normalize(f64::EPSILON)
                .unwrap_or_else(Vector3::zeros);
            [first, end + SKIRT_LAND_LEAD * span * along]
        })
        .collect();
    (0..=SKIRT_RINGS)
        .map(|k| {
            let s = ring_parameter(k);
            let (a, b) = (1.0 - s, s);
            (0..n)
                .map(|i| {
                    let p = positions[border[i].0 as usize];
                    let [c1, c2] = controls[i];
                    a * a * a * p
                        + 3.0 * a * a * b * c1
                        + 3.0 * a * b * b * c2
                        + b * b * b * ends[i].0
                })
                .collect()
        })
        .collect()
}

/// Where ring `k` lies along the skirt's curve (0 at the border, 1 at the landing):
/// quadratically spaced, so the first ring is a short step along the mask's own tangent
/// plane and the skirt's normals at the border agree with the mask's (the renderer
/// smooths normals per mesh; a long first step bent them and lit the border as a line).
fn ring_parameter(k: usize) -> f64 {
    (k as f64 / SKIRT_RINGS as f64).powi(2)
}

/// Half-width of the box over which the mask's edge colour is averaged, texels: wider than
/// the skin's pores and the hair's strands, so one texel's detail does not set the skirt's
/// colour.
pub(crate) const EDGE_COLOUR_RADIUS: i64 = 3;

/// The texture's mean colour over a small box at `uv`.
fn edge_colour(texture: &RgbImage, uv: [f64; 2]) -> [u8; 3] {
    let (w, h) = (i64::from(texture.width()), i64::from(texture.height()));
    let cx = (uv[0] * w as f64).floor() as i64;
    let cy = (uv[1] * h as f64).floor() as i64;
    let mut sum = [0.0f64; 3];
    let mut n = 0.0;
    for y in cy - EDGE_COLOUR_RADIUS..=cy + EDGE_COLOUR_RADIUS {
        for x in cx - EDGE_COLOUR_RADIUS..=cx + EDGE_COLOUR_RADIUS {
            let px = texture.get_pixel(x.clamp(0, w - 1) as u32, y.clamp(0, h - 1) as u32);
            for k in 0..3 {
                sum[k] += f64::from(px[k]);
            }
            n += 1.0;
        }
    }
    sum.map(|s| (s / n).round().clamp(0.0, 255.0) as u8)
}

/// The facemask a skirt is made for.
pub struct Mask<'a> {
    /// The subject's mask vertices (the skirt starts exactly on them: no crack).
    pub posed: &'a [Vector3<f64>],
    /// The generic model's (the same topology), for the colours of the head's surfaces.
    pub generic: &'a [Vector3<f64>],
    /// The mask's triangles and per-vertex texture coordinates.
    pub triangles: &'a [[u32; 3]],
    pub uvs: &'a [[f64; 2]],
    /// Its outer border ([`outer_border`]).
    pub border: &'a [(u32, u32)],
}

/// Where a skirt ends, given a generic-frame point: the generic frame's landing point (for
/// the colour) and the subject's (for the geometry) with the landing surface's outward
/// direction there.
pub type Landing<'a> = &'a dyn Fn(&Vector3<f64>) -> (Vector3<f64>, (Vector3<f64>, Vector3<f64>));

/// The mask's blend skirt for one subject.
///
/// For each border vertex the skirt ends where `land` puts a generic-frame point
/// `SKIRT_REACH_MM` out beyond it. `texture` is the subject's face texture (the skirt
/// starts with the mask's edge colour) and `surface` the colour of the head's ellipsoids
/// at a generic-frame point (the skirt ends with it).
pub fn skirt(
    mask: &Mask,
    texture: &RgbImage,
    land: Landing,
    surface: &dyn Fn(&Vector3<f64>) -> [u8; 3],
) -> HeadPart {
    let Mask {
        posed,
        generic,
        triangles,
        uvs,
        border,
    } = *mask;
    let generic_normals = smooth_normals(generic, triangles);
    let posed_normals = smooth_normals(posed, triangles);
    let nb = border.len();
    // Aim points beyond the border, smoothed along the loop so the skirt's landing line
    // rounds the border's corners instead of copying them.
    let aims: Vec<Vector3<f64>> = (0..nb)
        .map(|i| {
            generic[border[i].0 as usize]
                + SKIRT_REACH_MM * outward(generic, &generic_normals, border, i)
        })
        .collect();
    let (generic_ends, ends): (Vec<_>, Vec<_>) = smooth_loop(&aims, SKIRT_SMOOTHING_PASSES)
        .iter()
        .map(land)
        .unzip();
    let leads: Vec<Vector3<f64>> = (0..nb)
        .map(|i| outward(posed, &posed_normals, border, i))
        .collect();
    let rings = skirt_rings(posed, border, &leads, &ends);
    let n = border.len();
    let mut part = HeadPart::default();
    let edge: Vec<[u8; 3]> = border
        .iter()
        .map(|&(v, _)| edge_colour(texture, uvs[v as usize]))
        .collect();
    let end_colour: Vec<[u8; 3]> = generic_ends.iter().map(surface).collect();
    for (k, ring) in rings.iter().enumerate() {
        let t = smoothstep(ring_parameter(k));
        for i in 0..n {
            part.positions.push(ring[i]);
            part.colours.push(mix_colour(edge[i], end_colour[i], t));
        }
    }
    let at = |k: usize, i: usize| (k * n + i % n) as u32;
    for k in 0..SKIRT_RINGS {
        for i in 0..n {
            let (a, b, c, d) = (at(k, i), at(k, i + 1), at(k + 1, i), at(k + 1, i + 1));
            part.triangles.push([a, c, b]);
            part.triangles.push([b, c, d]);
        }
    }
    part
}

/// Hair thickness over the crown and the back of the head, mm.
pub const HAIR_VOLUME_MM: f64 = 10.0;
/// The hair's lift starts behind this depth (generic z, mm: the forehead's hairline stays
/// on the scalp) and reaches full thickness this far further back.
const HAIR_LIFT_FRONT_Z: f64 = 45.0;
const HAIR_LIFT_RAMP_MM: f64 = 45.0;
/// The lift starts above this height (mm: the ears and the nape stay clear) and reaches
/// full thickness this far higher.
const HAIR_LIFT_LOW_Y: f64 = 25.0;
const HAIR_LIFT_RAMP_Y_MM: f64 = 40.0;

/// How far the hair stands off the scalp at generic point `p`, mm, where `cover` (0..1)
/// is how much hair covers it.
pub fn hair_lift(p: &Vector3<f64>, cover: f64) -> f64 {
    HAIR_VOLUME_MM
        * cover
        * smoothstep((HAIR_LIFT_FRONT_Z - p.z) / HAIR_LIFT_RAMP_MM)
        * smoothstep((p.y - HAIR_LIFT_LOW_Y) / HAIR_LIFT_RAMP_Y_MM)
}

#[cfg(test)]
mod tests {
    use super::ear::*;
    use super::*;

    const SKIN: [u8; 3] = [200, 150, 120];

    #[test]
    fn an_ear_has_a_few_hundred_triangles_and_spans_brow_to_nose_base() {
        let e = ear(EarSide::Left, SKIN);
        assert!(
            (300..800).contains(&e.triangles.len()),
            "{}",
            e.triangles.len()
        );
        let ys: Vec<f64> = e.positions.iter().map(|p| p.y).collect();
        let top = ys.iter().cloned().fold(f64::MIN, f64::max);
        let bottom = ys.iter().cloned().fold(f64::MAX, f64::min);
        assert!((35.0..50.0).contains(&top), "top {top}");
        assert!((-25.0..-10.0).contains(&bottom), "bottom {bottom}");
        assert_eq!(e.positions.len(), e.colours.len());
    }

    #[test]
    fn an_ear_faces_away_from_the_head_and_the_right_one_is_the_mirror() {
        let left = ear(EarSide::Left, SKIN);
        let right = ear(EarSide::Right, SKIN);
        let nl = smooth_normals(&left.positions, &left.triangles);
        let nr = smooth_normals(&right.positions, &right.triangles);
        assert!(nl[0].x > 0.5, "{:?}", nl[0]);
        assert!(nr[0].x < -0.5, "{:?}", nr[0]);
        for (a, b) in left.positions.iter().zip(&right.positions) {
            assert_eq!(a.x, -b.x);
            assert_eq!((a.y, a.z), (b.y, b.z));
        }
    }

    #[test]
    fn an_ear_has_a_hollow_concha_and_a_raised_rim() {
        let at = |u: f64, v: f64| {
            let rho =
                ((u - EAR_WIDTH_MM / 2.0) / (EAR_WIDTH_MM / 2.0)).hypot(v / (EAR_LENGTH_MM / 2.0));
            ear_height(rho, 0.0, u, v)
        };
        assert!(at(CONCHA[1], CONCHA[2]) < -3.0);
        // The top of the helix stands above the surface just inside it.
        let rim = ear_height(HELIX[1], 0.0, EAR_WIDTH_MM / 2.0, HELIX[1] * 31.0);
        let inside = ear_height(0.75, 0.0, EAR_WIDTH_MM / 2.0, 0.75 * 31.0);
        assert!(rim > inside + 1.0, "rim {rim} inside {inside}");
    }

    /// A square grid's triangles (a sheet with one border loop).
    type Sheet = (Vec<Vector3<f64>>, Vec<[u32; 3]>, Vec<[f64; 2]>);

    fn sheet(n: u32) -> Sheet {
        let mut p = Vec::new();
        let mut uv = Vec::new();
        for y in 0..=n {
            for x in 0..=n {
                p.push(Vector3::new(f64::from(x) * 10.0, f64::from(y) * 10.0, 0.0));
                uv.push([f64::from(x) / f64::from(n), f64::from(y) / f64::from(n)]);
            }
        }
        let mut t = Vec::new();
        let at = |x: u32, y: u32| y * (n + 1) + x;
        for y in 0..n {
            for x in 0..n {
                t.push([at(x, y), at(x + 1, y), at(x, y + 1)]);
                t.push([at(x + 1, y), at(x + 1, y + 1), at(x, y + 1)]);
            }
        }
        (p, t, uv)
    }

    #[test]
    fn the_outer_border_of_a_sheet_is_one_closed_loop_round_its_edge() {
        let (_, t, _) = sheet(4);
        let b = outer_border(&t);
        assert_eq!(b.len(), 16);
        let generic = crate::model::generic::bundled_generic().unwrap();
        let mask = outer_border(&generic.triangles);
        // The mask's border is longer than either eye opening's (35 vertices each).
        assert!(mask.len() > 100, "{}", mask.len());
    }

    #[test]
    fn a_skirt_starts_on_the_border_with_its_colour_and_ends_with_the_surfaces() {
        let (p, t, uv) = sheet(4);
        let border = outer_border(&t);
        let texture = RgbImage::from_pixel(8, 8, image::Rgb([100, 50, 25]));
        // Land everything 10 mm out beyond the sheet's corner-free edge, in the plane.
        let land = |q: &Vector3<f64>| {
            let c = Vector3::new(20.0, 20.0, 0.0);
            let out = (q - c).normalize();
            let e = q + out * 10.0;
            (e, (e, Vector3::new(0.0, 0.0, 1.0)))
        };
        let mask = Mask {
            posed: &p,
            generic: &p,
            triangles: &t,
            uvs: &uv,
            border: &border,
        };
        let s = skirt(&mask, &texture, &land, &|_| [10, 20, 30]);
        let n = border.len();
        assert_eq!(s.positions.len(), n * (SKIRT_RINGS + 1));
        assert_eq!(s.triangles.len(), 2 * n * SKIRT_RINGS);
        for (i, &(v, _)) in border.iter().enumerate() {
            assert_eq!(s.positions[i], p[v as usize], "no crack at the border");
            assert_eq!(s.colours[i], [100, 50, 25]);
            assert_eq!(s.colours[SKIRT_RINGS * n + i], [10, 20, 30]);
        }
        // The skirt leaves the sheet outwards.
        for q in &s.positions[SKIRT_RINGS * n..] {
            let inside = (0.5..39.5).contains(&q.x) && (0.5..39.5).contains(&q.y);
            assert!(!inside, "{q:?}");
        }
    }

    #[test]
    fn a_skirt_lands_just_under_the_nearest_surface_with_its_outward_direction() {
        let small: Ellipsoid = ([0.0, 0.0, 0.0], [10.0, 10.0, 10.0, 10.0]);
        let far: Ellipsoid = ([100.0, 0.0, 0.0], [10.0, 10.0, 10.0, 10.0]);
        let surfaces = [Surface::ellipsoid(far), Surface::ellipsoid(small)];
        let (q, n) = landing(&Vector3::new(0.0, 20.0, 0.0), &surfaces);
        assert!(
            (q - Vector3::new(0.0, 10.0 - SKIRT_SINK_MM, 0.0)).norm() < 1e-9,
            "{q:?}"
        );
        assert!((n - Vector3::new(0.0, 1.0, 0.0)).norm() < 1e-9, "{n:?}");
    }

    #[test]
    fn a_sheared_ellipsoid_lands_points_on_its_leaning_surface() {
        let neck = Surface::Ellipsoid {
            shape: ([0.0, 0.0, 0.0], [40.0, 200.0, 50.0, 50.0]),
            tilt: 0.2,
            pivot_y: 0.0,
        };
        // The landing point, raised back out of its sink, is on the leaning surface.
        let on_surface = |p: &Vector3<f64>| {
            let z = p.z - 0.2 * p.y;
            (p.x / 40.0).powi(2) + (p.y / 200.0).powi(2) + (z / 50.0).powi(2)
        };
        let (q, n) = landing(&Vector3::new(0.0, 100.0, 200.0), &[neck]);
        let f = on_surface(&(q + SKIRT_SINK_MM * n));
        assert!((f - 1.0).abs() < 1e-3, "{q:?} ({f})");
        // 100 mm up its front has moved 20 mm forward: a point just ahead of it is
        // outside, one just behind it inside.
        let front = 50.0 * (1.0 - 0.25f64).sqrt() + 20.0;
        assert!(on_surface(&Vector3::new(0.0, 100.0, front + 1.0)) > 1.0);
        assert!(on_surface(&Vector3::new(0.0, 100.0, front - 1.0)) < 1.0);
        let (mesh, colours) = neck.mesh(8, 12, &|p| *p, &|_| [1, 2, 3], &|_| 0.0);
        assert_eq!(mesh.positions.len(), colours.len());
        for p in &mesh.positions {
            let z = p.z - 0.2 * p.y;
            let f = (p.x / 40.0).powi(2) + (p.y / 200.0).powi(2) + (z / 50.0).powi(2);
            assert!((f - 1.0).abs() < 1e-9, "{p:?} off the surface ({f})");
        }
    }

    #[test]
    fn a_skull_is_the_rounded_union_of_its_two_ellipsoids() {
        let skull = Skull {
            centre: [0.0, 0.0, 0.0],
            parts: [
                ([0.0, 20.0, 0.0], [60.0, 60.0, 60.0, 60.0]),
                ([0.0, -20.0, 0.0], [60.0, 60.0, 60.0, 60.0]),
            ],
            blend_mm: 16.0,
        };
        // Straight up only the upper ellipsoid reaches: its top, 80 mm.
        let up = skull.radius(&Vector3::new(0.0, 1.0, 0.0));
        assert!((up - 80.0).abs() < 1e-9, "{up}");
        // Sideways both reach sqrt(60^2 - 20^2) = 56.6 mm: the union is rounded out by
        // a quarter of the blend there, no more.
        let side = skull.radius(&Vector3::new(1.0, 0.0, 0.0));
        let each = (60.0f64 * 60.0 - 20.0 * 20.0).sqrt();
        assert!((side - each - 4.0).abs() < 1e-9, "{side}");
        // No ridge: the radius changes smoothly with the direction across the meeting.
        let r = |deg: f64| {
            let a = deg.to_radians();
            skull.radius(&Vector3::new(a.cos(), a.sin(), 0.0))
        };
        let step = 0.5;
        for k in -20..20 {
            let a = f64::from(k) * step;
            let bend = r(a + step) - 2.0 * r(a) + r(a - step);
            assert!(bend.abs() < 0.2, "a kink of {bend} mm at {a} degrees");
        }
    }

    #[test]
    fn the_skirt_starts_along_the_mask_and_lands_along_the_surface() {
        let p = vec![Vector3::new(0.0, 0.0, 0.0), Vector3::new(10.0, 0.0, 0.0)];
        let border = [(0, 1), (1, 0)];
        let leads = [Vector3::new(0.0, 1.0, 0.0); 2];
        let ends = [(Vector3::new(0.0, 30.0, -30.0), Vector3::new(0.0, 0.0, 1.0)); 2];
        let rings = skirt_rings(&p, &border, &leads, &ends);
        assert_eq!(rings.len(), SKIRT_RINGS + 1);
        assert_eq!(rings[0][0], p[0]);
        assert_eq!(rings[SKIRT_RINGS][0], ends[0].0);
        // The first step runs along the lead (+y), the last in the landing plane (z const).
        let first = rings[1][0] - rings[0][0];
        assert!(first.y > 0.0 && first.z.abs() < 0.2 * first.y, "{first:?}");
        // The last step comes in flatter than the straight chord's 45 degrees.
        let last = rings[SKIRT_RINGS][0] - rings[SKIRT_RINGS - 1][0];
        assert!(last.z.abs() < 0.6 * last.norm(), "{last:?}");
    }

    #[test]
    fn hair_stands_off_the_crown_but_not_the_forehead_or_over_the_ears() {
        assert!(hair_lift(&Vector3::new(0.0, 120.0, -40.0), 1.0) > 0.9 * HAIR_VOLUME_MM);
        assert_eq!(hair_lift(&Vector3::new(0.0, 100.0, 70.0), 1.0), 0.0);
        assert_eq!(hair_lift(&Vector3::new(60.0, 20.0, -30.0), 1.0), 0.0);
        assert_eq!(hair_lift(&Vector3::new(0.0, 120.0, -40.0), 0.0), 0.0);
    }
}
