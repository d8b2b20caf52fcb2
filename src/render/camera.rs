//! Cameras: the one projection from model space to pixels that the rasterizer, the overlays
//! and the synthetic ground truth all share.
//!
//! A camera is a rotation (world to camera), a target point in model space, the pixel the
//! target lands on, and an orthographic scale or a perspective focal length and distance.
//! Camera axes: `xc` is image right, `yc` image up, `zc` points from the target towards the
//! camera, so the camera looks along `-zc`. With `d = R (p - target)`:
//!
//! - orthographic: `u = s * xc + u0`, `v = v0 - s * yc`, depth `= -zc`;
//! - perspective: depth `= distance - zc`, `u = f * xc / depth + u0`,
//!   `v = v0 - f * yc / depth`.
//!
//! Depth is in millimetres along the viewing direction, larger is farther (for the
//! orthographic camera it is measured from the target's plane, so it may be negative).
//! Pixels follow [`crate::geometry`]: origin top-left, y down, pixel centres at +0.5.
//!
//! The rotation is built from yaw, pitch and roll in degrees with *exact* sines and cosines
//! at multiples of 90 degrees, so the front and side cameras are the zero-angle and
//! quarter-turn cases of the general one and still give the paper's eq. 4 to the bit:
//! front `u = c x + tu, v = -c y + tv`; side (facing left) `u = -c z + tu, v = -c y + tv`.
//! The serde form stores the rotation matrix itself (authoritative) so a reader of a truth
//! file can re-project points exactly without recomputing trigonometry.

use crate::error::{Error, Result};
use crate::geometry::{Facing, ModelPoint, PixelPoint, Side};
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

/// How points are projected onto the image plane.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "lowercase")]
pub enum Projection {
    /// Parallel projection: the paper's model of both photos.
    Orthographic {
        /// Pixels per millimetre.
        scale: f64,
    },
    /// Pinhole projection, for long-lens photos that are not quite orthographic.
    Perspective {
        /// Focal length in pixels.
        focal: f64,
        /// Distance from the camera centre to the target, mm.
        distance: f64,
    },
}

/// Camera orientation in degrees. The camera orbits the target: first `yaw` about the
/// model's +y axis (positive puts the camera towards the subject's left, +x; 90 is the
/// left-profile camera), then `pitch` (positive raises the camera so it looks down), then
/// `roll` about the viewing axis (positive turns the camera counter-clockwise as seen from
/// behind it, so the subject appears turned clockwise).
#[derive(Clone, Copy, Debug, PartialEq, Default, Serialize, Deserialize)]
pub struct Orientation {
    /// Degrees about +y.
    pub yaw: f64,
    /// Degrees of elevation.
    pub pitch: f64,
    /// Degrees about the viewing axis.
    pub roll: f64,
}

/// Where a point lands: its pixel and its depth along the viewing direction.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Projected {
    /// Continuous pixel position (centres at +0.5).
    pub pixel: PixelPoint,
    /// Millimetres along the viewing direction, larger is farther.
    pub depth: f64,
}

/// A camera: see the module docs for the exact formulas.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Camera {
    /// Image width in pixels.
    pub width: u32,
    /// Image height in pixels.
    pub height: u32,
    /// The orientation the rotation was built from (informational; `rotation` is used).
    pub orientation: Orientation,
    /// World-to-camera rotation; its rows are the camera's right, up and backward axes in
    /// model space.
    pub rotation: [[f64; 3]; 3],
    /// The model point the camera looks at.
    pub target: ModelPoint,
    /// The pixel the target projects to.
    pub principal: PixelPoint,
    /// Orthographic scale or perspective focal length and distance.
    pub projection: Projection,
}

/// Nearest depth in front of a perspective camera that is still drawn, mm: points closer
/// than this (or behind the camera) have no sensible projection.
pub const NEAR_MM: f64 = 1.0;

/// Sine and cosine of an angle in degrees, exact at multiples of 90 degrees so that the
/// axis-aligned cameras have rotation matrices of exact zeros and ones.
fn sin_cos_deg(degrees: f64) -> (f64, f64) {
    let quarter = degrees / 90.0;
    if quarter.fract() == 0.0 && quarter.is_finite() {
        // rem_euclid on an exact integer-valued float is exact.
        match quarter.rem_euclid(4.0) as u8 {
            0 => (0.0, 1.0),
            1 => (1.0, 0.0),
            2 => (0.0, -1.0),
            _ => (-1.0, 0.0),
        }
    } else {
        degrees.to_radians().sin_cos()
    }
}

/// 3x3 matrix product on plain arrays (exact when the entries are 0 and +-1).
fn multiply(a: &[[f64; 3]; 3], b: &[[f64; 3]; 3]) -> [[f64; 3]; 3] {
    let mut m = [[0.0; 3]; 3];
    for (i, row) in m.iter_mut().enumerate() {
        for (j, cell) in row.iter_mut().enumerate() {
            *cell = a[i][0] * b[0][j] + a[i][1] * b[1][j] + a[i][2] * b[2][j];
        }
    }
    m
}

impl Orientation {
    /// An orientation from yaw, pitch and roll in degrees.
    pub fn new(yaw: f64, pitch: f64, roll: f64) -> Self {
        Self { yaw, pitch, roll }
    }

    /// The world-to-camera rotation `R = roll * pitch * yaw`.
    pub fn rotation(&self) -> [[f64; 3]; 3] {
        let (sy, cy) = sin_cos_deg(self.yaw);
        let (sp, cp) = sin_cos_deg(self.pitch);
        let (sr, cr) = sin_cos_deg(self.roll);
        // The camera at yaw sits in direction (sin, 0, cos): its right axis is (cos, 0, -sin).
        let yaw = [[cy, 0.0, -sy], [0.0, 1.0, 0.0], [sy, 0.0, cy]];
        // Raised by pitch: backward axis (0, sin, cos), up axis (0, cos, -sin).
        let pitch = [[1.0, 0.0, 0.0], [0.0, cp, -sp], [0.0, sp, cp]];
        let roll = [[cr, sr, 0.0], [-sr, cr, 0.0], [0.0, 0.0, 1.0]];
        multiply(&roll, &multiply(&pitch, &yaw))
    }
}

impl Camera {
    /// A general camera: `orientation` about `target`, which lands on pixel `principal`.
    pub fn new(
        width: u32,
        height: u32,
        orientation: Orientation,
        target: ModelPoint,
        principal: PixelPoint,
        projection: Projection,
    ) -> Self {
        Self {
            width,
            height,
            orientation,
            rotation: orientation.rotation(),
            target,
            principal,
            projection,
        }
    }

    /// The front photo's camera, orthographic along -z: `u = c x + tu`, `v = -c y + tv`
    /// (the paper's eq. 4 with image y down), where `offset = (tu, tv)`.
    pub fn front(width: u32, height: u32, scale: f64, offset: PixelPoint) -> Self {
        Self::new(
            width,
            height,
            Orientation::default(),
            ModelPoint::default(),
            offset,
            Projection::Orthographic { scale },
        )
    }

    /// The side photo's camera, orthographic. [`Facing::Left`]: the camera on the subject's
    /// left looking along -x, `u = -c z + tu`, `v = -c y + tv`. [`Facing::Right`]: the
    /// mirror, camera on the subject's right looking along +x, `u = c z + tu`.
    pub fn side(facing: Facing, width: u32, height: u32, scale: f64, offset: PixelPoint) -> Self {
        Self::new(
            width,
            height,
            Orientation::new(side_yaw(facing), 0.0, 0.0),
            ModelPoint::default(),
            offset,
            Projection::Orthographic { scale },
        )
    }

    /// Projects a model point (mm) to its pixel and depth. The rasterizer uses this very
    /// function for every vertex, so truth and pictures agree to the bit.
    pub fn project(&self, p: &Vector3<f64>) -> Projected {
        let r = &self.rotation;
        let t = self.target.0;
        let d = [p.x - t.x, p.y - t.y, p.z - t.z];
        let xc = r[0][0] * d[0] + r[0][1] * d[1] + r[0][2] * d[2];
        let yc = r[1][0] * d[0] + r[1][1] * d[1] + r[1][2] * d[2];
        let zc = r[2][0] * d[0] + r[2][1] * d[1] + r[2][2] * d[2];
        let (u0, v0) = (self.principal.x, self.principal.y);
        match self.projection {
            Projection::Orthographic { scale } => Projected {
                pixel: PixelPoint::new(scale * xc + u0, v0 - scale * yc),
                depth: -zc,
            },
            Projection::Perspective { focal, distance } => {
                let depth = distance - zc;
                Projected {
                    pixel: PixelPoint::new(focal * xc / depth + u0, v0 - focal * yc / depth),
                    depth,
                }
            }
        }
    }

    /// Projects a [`ModelPoint`].
    pub fn project_point(&self, p: ModelPoint) -> Projected {
        self.project(&p.0)
    }

    /// The unit direction the camera looks along, in model space.
    pub fn view_direction(&self) -> Vector3<f64> {
        let b = self.rotation[2];
        -Vector3::new(b[0], b[1], b[2])
    }

    /// Converts a direction given in camera axes (x right, y up, z towards the camera) to
    /// model space.
    pub fn camera_to_world_direction(&self, d: &Vector3<f64>) -> Vector3<f64> {
        let r = &self.rotation;
        Vector3::new(
            r[0][0] * d.x + r[1][0] * d.y + r[2][0] * d.z,
            r[0][1] * d.x + r[1][1] * d.y + r[2][1] * d.z,
            r[0][2] * d.x + r[1][2] * d.y + r[2][2] * d.z,
        )
    }

    /// True when the camera projects perspectively (depth must then stay beyond [`NEAR_MM`]).
    pub fn is_perspective(&self) -> bool {
        matches!(self.projection, Projection::Perspective { .. })
    }

    /// Checks that the camera can render: a non-empty image, finite parameters, a positive
    /// scale or focal length and distance.
    ///
    /// # Errors
    /// [`Error::Setting`] naming the bad value.
    pub fn validate(&self) -> Result<()> {
        if self.width == 0 || self.height == 0 {
            return Err(Error::Setting(format!(
                "camera image size {}x{} is empty",
                self.width, self.height
            )));
        }
        let finite = self.rotation.iter().flatten().all(|c| c.is_finite())
            && self.target.0.iter().all(|c| c.is_finite())
            && self.principal.is_finite();
        if !finite {
            return Err(Error::Setting(format!(
                "camera has a non-finite parameter: {}",
                self.describe()
            )));
        }
        let good = match self.projection {
            Projection::Orthographic { scale } => scale.is_finite() && scale > 0.0,
            Projection::Perspective { focal, distance } => {
                focal.is_finite() && focal > 0.0 && distance.is_finite() && distance > NEAR_MM
            }
        };
        if good {
            Ok(())
        } else {
            Err(Error::Setting(format!(
                "camera projection {:?} needs a positive finite scale, focal length and distance",
                self.projection
            )))
        }
    }

    /// One line describing the camera and its exact formula, for logs and reports.
    pub fn describe(&self) -> String {
        let o = self.orientation;
        let t = self.target.0;
        let what = match self.projection {
            Projection::Orthographic { scale } => format!("orthographic {scale} px/mm"),
            Projection::Perspective { focal, distance } => {
                format!("perspective focal {focal} px at {distance} mm")
            }
        };
        format!(
            "{}x{} {what}, yaw {} pitch {} roll {} deg about ({}, {}, {}) mm at pixel ({}, {}); \
             rows of R {:?}; d = R (p - target), u = u0 + s xc, v = v0 - s yc",
            self.width,
            self.height,
            o.yaw,
            o.pitch,
            o.roll,
            t.x,
            t.y,
            t.z,
            self.principal.x,
            self.principal.y,
            self.rotation
        )
    }

    /// A camera that frames `points` in a `width` x `height` image from `preset`'s direction,
    /// orthographic, leaving `margin` (a fraction of the image, per side) free around the
    /// points' extent.
    ///
    /// # Errors
    /// [`Error::Setting`] when there are no finite points, the image is empty or the margin
    /// leaves no room.
    pub fn framing(
        points: &[Vector3<f64>],
        preset: ViewPreset,
        width: u32,
        height: u32,
        margin: f64,
    ) -> Result<Camera> {
        if width == 0 || height == 0 || !(0.0..0.5).contains(&margin) {
            return Err(Error::Setting(format!(
                "framing needs a non-empty image and a margin in [0, 0.5): {width}x{height}, \
                 margin {margin}"
            )));
        }
        let orientation = preset.orientation();
        // A unit camera about the origin gives the points' extent in camera axes.
        let unit = Camera::new(
            width,
            height,
            orientation,
            ModelPoint::default(),
            PixelPoint::default(),
            Projection::Orthographic { scale: 1.0 },
        );
        let mut lo = [f64::INFINITY; 2];
        let mut hi = [f64::NEG_INFINITY; 2];
        let mut centre = Vector3::zeros();
        let mut count = 0usize;
        for p in points.iter().filter(|p| p.iter().all(|c| c.is_finite())) {
            let q = unit.project(p).pixel;
            lo = [lo[0].min(q.x), lo[1].min(q.y)];
            hi = [hi[0].max(q.x), hi[1].max(q.y)];
            centre += p;
            count += 1;
        }
        if count == 0 {
            return Err(Error::Setting("framing: no finite points to frame".into()));
        }
        centre /= count as f64;
        let extent = [
            (hi[0] - lo[0]).max(MIN_EXTENT_MM),
            (hi[1] - lo[1]).max(MIN_EXTENT_MM),
        ];
        let usable = 1.0 - 2.0 * margin;
        let scale =
            (f64::from(width) * usable / extent[0]).min(f64::from(height) * usable / extent[1]);
        // Centre the extent's box (not the centroid) in the image: with the target at the
        // centroid, its pixel is offset by the centroid's position inside the box.
        let c = unit.project(&centre).pixel;
        let box_mid = [(lo[0] + hi[0]) / 2.0, (lo[1] + hi[1]) / 2.0];
        let principal = PixelPoint::new(
            f64::from(width) / 2.0 + scale * (c.x - box_mid[0]),
            f64::from(height) / 2.0 + scale * (c.y - box_mid[1]),
        );
        Ok(Camera::new(
            width,
            height,
            orientation,
            ModelPoint(centre),
            principal,
            Projection::Orthographic { scale },
        ))
    }
}

/// Smallest extent framed, mm, so that a single point or a flat sheet seen edge-on still
/// gives a finite scale.
const MIN_EXTENT_MM: f64 = 1e-3;

/// Yaw of a profile camera: +90 puts it on the subject's left (+x).
fn side_yaw(facing: Facing) -> f64 {
    match facing {
        Facing::Left => 90.0,
        Facing::Right => -90.0,
    }
}

/// Yaw of a three-quarter view: halfway between front and profile, the usual portrait
/// three-quarter angle.
pub const THREE_QUARTER_YAW_DEG: f64 = 45.0;

/// Standard viewing directions for reports and tests.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ViewPreset {
    /// Looking along -z, as the front photo.
    Front,
    /// A profile, as the side photo with this facing.
    Side(Facing),
    /// Halfway between front and profile, the camera towards the subject's `Side`.
    ThreeQuarter(Side),
}

impl ViewPreset {
    /// The camera orientation of this preset.
    pub fn orientation(self) -> Orientation {
        match self {
            ViewPreset::Front => Orientation::default(),
            ViewPreset::Side(facing) => Orientation::new(side_yaw(facing), 0.0, 0.0),
            ViewPreset::ThreeQuarter(side) => {
                Orientation::new(side.x_sign() * THREE_QUARTER_YAW_DEG, 0.0, 0.0)
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample_points() -> Vec<Vector3<f64>> {
        vec![
            Vector3::new(12.5, -33.25, 71.0),
            Vector3::new(-41.3, 17.9, 2.0e-3),
            Vector3::new(0.1, 0.2, -0.3),
            Vector3::new(1e3, -7.77, 3.3),
        ]
    }

    #[test]
    fn the_front_camera_is_the_papers_equation_four_to_the_bit() {
        let (c, tu, tv) = (3.7, 411.3, 520.9);
        let cam = Camera::front(800, 1000, c, PixelPoint::new(tu, tv));
        for p in sample_points() {
            let q = cam.project(&p);
            assert_eq!(q.pixel.x, c * p.x + tu);
            assert_eq!(q.pixel.y, -c * p.y + tv);
            assert_eq!(q.depth, -p.z);
        }
    }

    #[test]
    fn the_side_cameras_are_the_papers_equation_four_to_the_bit() {
        let (c, tu, tv) = (2.9, 300.25, 480.5);
        let left = Camera::side(Facing::Left, 800, 1000, c, PixelPoint::new(tu, tv));
        let right = Camera::side(Facing::Right, 800, 1000, c, PixelPoint::new(tu, tv));
        for p in sample_points() {
            let l = left.project(&p);
            assert_eq!(l.pixel.x, -c * p.z + tu);
            assert_eq!(l.pixel.y, -c * p.y + tv);
            assert_eq!(l.depth, -p.x, "the left camera sits at +x");
            let r = right.project(&p);
            assert_eq!(r.pixel.x, c * p.z + tu);
            assert_eq!(r.pixel.y, -c * p.y + tv);
            assert_eq!(r.depth, p.x);
        }
    }

    #[test]
    fn the_left_profile_puts_the_nose_on_the_image_left() {
        let cam = Camera::side(Facing::Left, 100, 100, 1.0, PixelPoint::new(50.0, 50.0));
        let nose = cam.project(&Vector3::new(0.0, 0.0, 20.0));
        let ear = cam.project(&Vector3::new(0.0, 0.0, -20.0));
        assert!(nose.pixel.x < ear.pixel.x);
    }

    #[test]
    fn rotations_are_orthonormal_for_arbitrary_angles() {
        let r = Orientation::new(31.0, -12.5, 7.25).rotation();
        for i in 0..3 {
            for j in 0..3 {
                let dot: f64 = (0..3).map(|k| r[i][k] * r[j][k]).sum();
                let want = if i == j { 1.0 } else { 0.0 };
                assert!((dot - want).abs() < 1e-12, "{i} {j} {dot}");
            }
        }
    }

    #[test]
    fn positive_pitch_raises_the_camera_so_it_looks_down() {
        let cam = Camera::new(
            10,
            10,
            Orientation::new(0.0, 30.0, 0.0),
            ModelPoint::default(),
            PixelPoint::default(),
            Projection::Orthographic { scale: 1.0 },
        );
        assert!(cam.view_direction().y < -0.4);
    }

    #[test]
    fn positive_roll_turns_the_subject_clockwise_in_the_image() {
        let cam = Camera::new(
            10,
            10,
            Orientation::new(0.0, 0.0, 90.0),
            ModelPoint::default(),
            PixelPoint::new(5.0, 5.0),
            Projection::Orthographic { scale: 1.0 },
        );
        // The top of the head ends up on the image's right.
        let top = cam.project(&Vector3::new(0.0, 3.0, 0.0)).pixel;
        assert_eq!((top.x, top.y), (8.0, 5.0));
    }

    #[test]
    fn a_perspective_camera_shrinks_far_points_and_matches_orthographic_at_the_target_plane() {
        let f = 2000.0;
        let dist = 500.0;
        let persp = Camera::new(
            200,
            200,
            Orientation::default(),
            ModelPoint::default(),
            PixelPoint::new(100.0, 100.0),
            Projection::Perspective {
                focal: f,
                distance: dist,
            },
        );
        let ortho = Camera::front(200, 200, f / dist, PixelPoint::new(100.0, 100.0));
        let on_plane = Vector3::new(10.0, 5.0, 0.0);
        let a = persp.project(&on_plane);
        let b = ortho.project(&on_plane);
        assert!(a.pixel.distance(b.pixel) < 1e-9);
        assert!((a.depth - dist).abs() < 1e-12);
        let near = persp.project(&Vector3::new(10.0, 5.0, 50.0));
        let far = persp.project(&Vector3::new(10.0, 5.0, -50.0));
        assert!(near.pixel.x - 100.0 > a.pixel.x - 100.0);
        assert!(far.pixel.x - 100.0 < a.pixel.x - 100.0);
        // u - u0 = f x / (d - z) exactly as the pinhole model says.
        let want = f * 10.0 / (dist - 50.0);
        assert!((near.pixel.x - 100.0 - want).abs() < 1e-9);
        assert!(near.depth < far.depth);
    }

    #[test]
    fn a_camera_survives_json_and_reprojects_to_the_bit() {
        let cam = Camera::new(
            640,
            480,
            Orientation::new(37.3, -4.1, 1.7),
            ModelPoint::new(1.25, 30.1, 40.7),
            PixelPoint::new(320.3, 240.9),
            Projection::Perspective {
                focal: 3210.123,
                distance: 1234.5,
            },
        );
        let json = serde_json::to_string(&cam).unwrap();
        let back: Camera = serde_json::from_str(&json).unwrap();
        assert_eq!(back, cam);
        for p in sample_points() {
            assert_eq!(back.project(&p), cam.project(&p));
        }
        assert!(json.contains("\"perspective\""), "{json}");
        let text = cam.describe();
        assert!(
            text.contains("perspective focal 3210.123") && text.contains("640x480"),
            "{text}"
        );
    }

    #[test]
    fn full_precision_cameras_survive_json_exactly() {
        // Arbitrary 17-digit values: serde_json without float_roundtrip loses the last bit
        // of about one in ten of these.
        let mut state = 0x2545_f491_4f6c_dd1d_u64;
        let mut next = || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 11) as f64 / (1u64 << 53) as f64
        };
        for _ in 0..100 {
            let cam = Camera::new(
                800,
                1000,
                Orientation::new(90.0 * next() - 45.0, 20.0 * next() - 10.0, 10.0 * next()),
                ModelPoint::new(next(), 50.0 * next(), 80.0 * next()),
                PixelPoint::new(800.0 * next(), 1000.0 * next()),
                Projection::Orthographic {
                    scale: 1.0 + 5.0 * next(),
                },
            );
            let back: Camera = serde_json::from_str(&serde_json::to_string(&cam).unwrap()).unwrap();
            assert_eq!(back, cam);
        }
    }

    #[test]
    fn framing_keeps_every_point_inside_the_margin() {
        let pts = sample_points()[..3].to_vec();
        for preset in [
            ViewPreset::Front,
            ViewPreset::Side(Facing::Right),
            ViewPreset::ThreeQuarter(Side::Left),
        ] {
            let cam = Camera::framing(&pts, preset, 300, 200, 0.1).unwrap();
            for p in &pts {
                let q = cam.project(p).pixel;
                assert!(
                    q.x >= 30.0 - 1e-9 && q.x <= 270.0 + 1e-9,
                    "{preset:?} {q:?}"
                );
                assert!(
                    q.y >= 20.0 - 1e-9 && q.y <= 180.0 + 1e-9,
                    "{preset:?} {q:?}"
                );
            }
        }
    }

    #[test]
    fn a_camera_with_zero_scale_is_refused_with_its_value() {
        let cam = Camera::front(10, 10, 0.0, PixelPoint::default());
        let err = cam.validate().unwrap_err().to_string();
        assert!(err.contains("scale"), "{err}");
    }
}
