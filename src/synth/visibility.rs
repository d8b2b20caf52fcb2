//! Whether a truth point shows in a rendered photo: the z-buffer first, a ray second.
//!
//! The z-buffer ([`crate::render::is_visible`]) keeps the nearest sample of each pixel. For
//! a point facing the camera that settles it, but a point on a silhouette (every midline
//! point in the profile, the lids seen from the side) has surface of its own beside it in
//! the same pixel that is nearer the camera, by up to the square root of (surface radius x
//! pixel footprint): 5 to 15 mm on the forehead of a small photo. No single depth tolerance
//! separates that from a real occluder. So a point the z-buffer cannot clear within
//! [`ZBUFFER_TOLERANCE_MM`] is decided by rays: it is hidden only if the ray from it to the
//! camera, and the rays from the four points [`SILHOUETTE_SLACK_MM`] beside it in the image
//! plane, all hit a triangle of the scene (farther than [`RAY_START_MM`] along the ray).
//! The slack is the convention that a midline point lies "on the profile silhouette"
//! (`docs/landmarks.md`) when the silhouette passes within a millimetre of it: the brow
//! ridge stands a fraction of a millimetre ahead of the glabella, the philtral columns
//! ahead of the labrale superius, yet an annotator marks both on the silhouette. A real
//! occluder (the nasal bridge before the endocanthion, the nose before the far alare)
//! stands several millimetres in front and still hides.

use crate::render::camera::{Camera, Projection};
use crate::render::raster::{is_visible, Frame, Mesh};
use nalgebra::Vector3;

/// Depth slack of the z-buffer test, mm: the renderer's advice for a face at portrait
/// scale (a pixel's depth change on a surface facing the camera).
pub const ZBUFFER_TOLERANCE_MM: f64 = 1.0;
/// How far beside the point, in the image plane, a clear line of sight still makes it
/// visible, mm (about 3 px at portrait scale).
pub const SILHOUETTE_SLACK_MM: f64 = 1.0;
/// Hits nearer than this along the ray are the point's own triangles, mm.
pub const RAY_START_MM: f64 = 0.3;
/// Determinant below which a ray is taken as parallel to a triangle.
const PARALLEL_EPSILON: f64 = 1e-12;

/// How a visibility decision was reached (for tests and reports).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Verdict {
    /// The z-buffer holds the point's own depth within the tolerance.
    ZBufferClear,
    /// The z-buffer is nearer, but no triangle lies between the point and the camera.
    RayClear,
    /// A triangle lies between the point and the camera.
    Occluded,
    /// The point projects outside the photo (or behind a perspective camera).
    OffImage,
}

impl Verdict {
    /// Whether the point is visible.
    pub fn visible(self) -> bool {
        matches!(self, Verdict::ZBufferClear | Verdict::RayClear)
    }
}

/// Decides whether `p` shows in `frame`, rendered from `meshes` with `camera`.
pub fn verdict(frame: &Frame, camera: &Camera, meshes: &[Mesh], p: &Vector3<f64>) -> Verdict {
    let q = camera.project(p);
    let (w, h) = (f64::from(camera.width), f64::from(camera.height));
    let inside = q.pixel.is_finite()
        && (0.0..w).contains(&q.pixel.x)
        && (0.0..h).contains(&q.pixel.y)
        && q.depth.is_finite();
    if !inside {
        return Verdict::OffImage;
    }
    if is_visible(frame, camera, p, ZBUFFER_TOLERANCE_MM) {
        return Verdict::ZBufferClear;
    }
    let right = camera.camera_to_world_direction(&Vector3::new(1.0, 0.0, 0.0));
    let up = camera.camera_to_world_direction(&Vector3::new(0.0, 1.0, 0.0));
    let r = SILHOUETTE_SLACK_MM;
    let origins = [*p, p + r * right, p - r * right, p + r * up, p - r * up];
    if origins.iter().any(|o| !blocked(camera, meshes, o)) {
        Verdict::RayClear
    } else {
        Verdict::Occluded
    }
}

/// Whether the segment from `o` to the camera passes through a triangle of `meshes`.
fn blocked(camera: &Camera, meshes: &[Mesh], o: &Vector3<f64>) -> bool {
    let (dir, length) = towards_camera(camera, o);
    meshes.iter().any(|m| {
        m.triangles.iter().any(|t| {
            let [a, b, c] = t.map(|i| m.positions[i as usize]);
            ray_hits(o, &dir, &a, &b, &c).is_some_and(|s| s > RAY_START_MM && s < length)
        })
    })
}

/// The unit direction from `p` to the camera and the distance to it (infinite for an
/// orthographic camera).
fn towards_camera(camera: &Camera, p: &Vector3<f64>) -> (Vector3<f64>, f64) {
    let back = -camera.view_direction();
    match camera.projection {
        Projection::Orthographic { .. } => (back, f64::INFINITY),
        Projection::Perspective { distance, .. } => {
            let eye = camera.target.0 + distance * back;
            let d = eye - p;
            let len = d.norm();
            (d / len, len)
        }
    }
}

/// Möller-Trumbore: the distance along the unit ray `o + s dir` to triangle (a, b, c).
fn ray_hits(
    o: &Vector3<f64>,
    dir: &Vector3<f64>,
    a: &Vector3<f64>,
    b: &Vector3<f64>,
    c: &Vector3<f64>,
) -> Option<f64> {
    let e1 = b - a;
    let e2 = c - a;
    let pv = dir.cross(&e2);
    let det = e1.dot(&pv);
    if det.abs() < PARALLEL_EPSILON {
        return None;
    }
    let inv = 1.0 / det;
    let tv = o - a;
    let u = tv.dot(&pv) * inv;
    if !(0.0..=1.0).contains(&u) {
        return None;
    }
    let qv = tv.cross(&e1);
    let v = dir.dot(&qv) * inv;
    if v < 0.0 || u + v > 1.0 {
        return None;
    }
    Some(e2.dot(&qv) * inv)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_ray_through_a_triangle_hits_it_at_the_right_distance() {
        let (a, b, c) = (
            Vector3::new(-1.0, -1.0, 5.0),
            Vector3::new(1.0, -1.0, 5.0),
            Vector3::new(0.0, 1.0, 5.0),
        );
        let o = Vector3::zeros();
        let up = Vector3::new(0.0, 0.0, 1.0);
        assert!((ray_hits(&o, &up, &a, &b, &c).unwrap() - 5.0).abs() < 1e-12);
        let aside = Vector3::new(3.0, 0.0, 0.0);
        assert!(ray_hits(&aside, &up, &a, &b, &c).is_none());
    }
}
