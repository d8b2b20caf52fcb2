//! Eyeball geometry and its texture: a UV sphere around each [`Eye`], looking along +z.
//!
//! The sphere's texture coordinates are an azimuthal equidistant map around the front pole
//! (the gaze direction): the uv distance from the centre (0.5, 0.5) grows linearly with the
//! angle from the gaze, so iris and pupil are concentric discs in the texture and the map's
//! only singularity is at the back pole, which is never seen.

use super::Eye;
use image::{Rgb, RgbImage};
use nalgebra::Vector3;

/// Rings of latitude from the front pole to the back pole; enough that the silhouette of a
/// 12 mm sphere looks round at portrait resolutions.
pub const EYEBALL_RINGS: usize = 16;
/// Segments around the gaze axis.
pub const EYEBALL_SEGMENTS: usize = 24;

/// Half-angle of the iris seen from the eyeball's centre: the adult iris is ~11.7 mm across
/// on a ~12 mm radius globe (Bron, Tripathi & Tripathi, Wolff's Anatomy of the Eye), so
/// asin(5.85 / 12) = 29 degrees.
pub const IRIS_HALF_ANGLE_DEG: f64 = 29.0;
/// Half-angle of a mid-sized (~4 mm) pupil: asin(2 / 12) = 9.6 degrees.
pub const PUPIL_HALF_ANGLE_DEG: f64 = 9.6;

/// A triangle mesh of an eyeball.
#[derive(Clone, Debug, PartialEq)]
pub struct EyeballMesh {
    /// Vertex positions, mm.
    pub positions: Vec<Vector3<f64>>,
    /// Texture coordinates into [`eye_texture`], origin top-left.
    pub uvs: Vec<[f64; 2]>,
    /// Triangles, counter-clockwise seen from outside.
    pub triangles: Vec<[u32; 3]>,
}

/// The sphere of `eye` as a mesh whose front pole is the pupil's centre.
pub fn eyeball_mesh(eye: &Eye) -> EyeballMesh {
    let mut positions = Vec::new();
    let mut uvs = Vec::new();
    let c = eye.centre.0;
    // Front pole.
    positions.push(c + Vector3::new(0.0, 0.0, eye.radius));
    uvs.push([0.5, 0.5]);
    for ring in 1..EYEBALL_RINGS {
        let theta = std::f64::consts::PI * ring as f64 / EYEBALL_RINGS as f64;
        for seg in 0..EYEBALL_SEGMENTS {
            let phi = std::f64::consts::TAU * seg as f64 / EYEBALL_SEGMENTS as f64;
            let dir = Vector3::new(
                theta.sin() * phi.cos(),
                theta.sin() * phi.sin(),
                theta.cos(),
            );
            positions.push(c + eye.radius * dir);
            let r = 0.5 * theta / std::f64::consts::PI;
            uvs.push([0.5 + r * phi.cos(), 0.5 - r * phi.sin()]);
        }
    }
    // Back pole.
    positions.push(c - Vector3::new(0.0, 0.0, eye.radius));
    uvs.push([0.5, 0.0]);
    let back = (positions.len() - 1) as u32;
    let ring_start = |ring: usize| (1 + (ring - 1) * EYEBALL_SEGMENTS) as u32;
    let mut triangles = Vec::new();
    let seg = EYEBALL_SEGMENTS as u32;
    for s in 0..seg {
        let a = ring_start(1) + s;
        let b = ring_start(1) + (s + 1) % seg;
        triangles.push([0, a, b]);
    }
    for ring in 1..EYEBALL_RINGS - 1 {
        for s in 0..seg {
            let a = ring_start(ring) + s;
            let b = ring_start(ring) + (s + 1) % seg;
            let c2 = ring_start(ring + 1) + s;
            let d = ring_start(ring + 1) + (s + 1) % seg;
            triangles.push([a, c2, d]);
            triangles.push([a, d, b]);
        }
    }
    let last = ring_start(EYEBALL_RINGS - 1);
    for s in 0..seg {
        triangles.push([last + s, back, last + (s + 1) % seg]);
    }
    EyeballMesh {
        positions,
        uvs,
        triangles,
    }
}

/// Sclera colour: off-white, slightly warm, as real sclera photographs.
const SCLERA: [f64; 3] = [232.0, 226.0, 218.0];
/// Pupil colour.
const PUPIL: [f64; 3] = [12.0, 10.0, 10.0];
/// Width of the dark limbal ring at the iris edge, as a fraction of the iris radius.
const LIMBAL_RING: f64 = 0.12;

/// A square eye texture of `size` pixels for [`eyeball_mesh`]'s uvs: sclera, an iris of
/// colour `iris` with radial striations and a dark limbal ring, and a black pupil.
pub fn eye_texture(size: u32, iris: [u8; 3]) -> RgbImage {
    let iris_r = 0.5 * IRIS_HALF_ANGLE_DEG / 180.0;
    let pupil_r = 0.5 * PUPIL_HALF_ANGLE_DEG / 180.0;
    RgbImage::from_fn(size, size, |x, y| {
        let u = (x as f64 + 0.5) / size as f64 - 0.5;
        let v = (y as f64 + 0.5) / size as f64 - 0.5;
        let r = u.hypot(v);
        let colour = if r < pupil_r {
            PUPIL
        } else if r < iris_r {
            // Striations: a deterministic angular ripple, darker towards the limbus.
            let angle = v.atan2(u);
            let ripple = 0.85 + 0.15 * (angle * 37.0).sin() * (angle * 11.0).cos();
            let t = (r - pupil_r) / (iris_r - pupil_r);
            let limbus = if t > 1.0 - LIMBAL_RING { 0.45 } else { 1.0 };
            let shade = ripple * limbus * (1.1 - 0.3 * t);
            [
                f64::from(iris[0]) * shade,
                f64::from(iris[1]) * shade,
                f64::from(iris[2]) * shade,
            ]
        } else {
            SCLERA
        };
        Rgb(colour.map(|c| c.clamp(0.0, 255.0) as u8))
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::ModelPoint;

    #[test]
    fn every_eyeball_vertex_lies_on_the_sphere() {
        let eye = Eye {
            centre: ModelPoint::new(32.0, 40.0, 60.0),
            radius: 12.0,
        };
        let mesh = eyeball_mesh(&eye);
        for p in &mesh.positions {
            assert!(((p - eye.centre.0).norm() - 12.0).abs() < 1e-9);
        }
        assert_eq!(mesh.positions[0].z, 72.0, "the front pole looks along +z");
        assert_eq!(mesh.positions.len(), mesh.uvs.len());
    }

    #[test]
    fn eyeball_triangles_face_outwards() {
        let eye = Eye {
            centre: ModelPoint::new(0.0, 0.0, 0.0),
            radius: 12.0,
        };
        let mesh = eyeball_mesh(&eye);
        for t in &mesh.triangles {
            let [a, b, c] = t.map(|i| mesh.positions[i as usize]);
            let n = (b - a).cross(&(c - a));
            let centroid = (a + b + c) / 3.0;
            assert!(n.dot(&centroid) > 0.0, "{t:?}");
        }
    }

    #[test]
    fn the_eye_texture_has_a_dark_pupil_in_the_middle_and_white_sclera_outside() {
        let tex = eye_texture(64, [90, 60, 30]);
        assert!(tex.get_pixel(32, 32).0.iter().all(|&c| c < 30));
        assert!(tex.get_pixel(1, 1).0.iter().all(|&c| c > 200));
    }
}
