//! What the cascaded regression sees: the photo's smoothed gradients seen through a
//! canonical frame fixed by the two eye centres (sampled there and turned with the frame,
//! so the photo is differentiated once), and around each current point a histogram of
//! their orientations (4 x 4 cells of 8 signed directions, weighted by magnitude,
//! normalised and clipped as in HOG/SIFT). Orientation histograms keep where the edges run and drop the skin's tone and
//! the light's level, so one linear map serves dark and light faces under any exposure.

use crate::detect::plane::Plane;
use crate::error::Result;
use crate::geometry::PixelPoint;

/// Canonical frame's size in pixels: the eyes 48 px apart leave room for the chin and a
/// patch's half below it.
pub const CANVAS: (usize, usize) = (160, 200);
/// Where the subject's right and left eye centres land in the canonical frame.
pub const EYES: [(f64, f64); 2] = [(56.0, 70.0), (104.0, 70.0)];
/// Side of the square patch described around each point, canonical pixels (half the eye
/// distance: a canthus, a nostril or a mouth corner with its surroundings).
pub const PATCH: i64 = 24;
/// Cells per patch side.
pub const CELLS: i64 = 4;
/// Orientation bins over the full circle (signed: a dark-to-light edge is not a
/// light-to-dark one).
pub const BINS: usize = 8;
/// Values per point's descriptor.
pub const PER_POINT: usize = (CELLS * CELLS) as usize * BINS;
/// Clip of a normalised descriptor's entries (Lowe's 0.2): one strong edge cannot drown
/// the patch.
const CLIP: f32 = 0.2;
/// Smoothing before the gradients, canonical pixels: removes pores and JPEG blocks.
pub const SMOOTH_SIGMA: f64 = 1.0;

/// A similarity transform `p -> a p + t` with `a` a complex number (scale and rotation).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Frame {
    a: (f64, f64),
    t: (f64, f64),
}

impl Frame {
    /// The similarity taking `from[0]` to `to[0]` and `from[1]` to `to[1]`; `None` when the
    /// two `from` points coincide.
    pub fn through(from: [(f64, f64); 2], to: [(f64, f64); 2]) -> Option<Frame> {
        let d = (from[1].0 - from[0].0, from[1].1 - from[0].1);
        let e = (to[1].0 - to[0].0, to[1].1 - to[0].1);
        let n = d.0 * d.0 + d.1 * d.1;
        if n.is_nan() || n <= 1e-12 {
            return None;
        }
        // a = e / d as complex numbers.
        let a = ((e.0 * d.0 + e.1 * d.1) / n, (e.1 * d.0 - e.0 * d.1) / n);
        let t = (
            to[0].0 - (a.0 * from[0].0 - a.1 * from[0].1),
            to[0].1 - (a.1 * from[0].0 + a.0 * from[0].1),
        );
        Some(Frame { a, t })
    }

    /// The frame taking a photo's eye centres to the canonical ones.
    pub fn from_eyes(right: (f64, f64), left: (f64, f64)) -> Option<Frame> {
        Frame::through([right, left], EYES)
    }

    /// `p` mapped.
    pub fn apply(&self, p: (f64, f64)) -> (f64, f64) {
        (
            self.a.0 * p.0 - self.a.1 * p.1 + self.t.0,
            self.a.1 * p.0 + self.a.0 * p.1 + self.t.1,
        )
    }

    /// The inverse map.
    pub fn inverse(&self) -> Frame {
        let n = self.a.0 * self.a.0 + self.a.1 * self.a.1;
        let a = (self.a.0 / n, -self.a.1 / n);
        let t = (
            -(a.0 * self.t.0 - a.1 * self.t.1),
            -(a.1 * self.t.0 + a.0 * self.t.1),
        );
        Frame { a, t }
    }
}

/// The eye centres (means of each eye's two canthi) of a shape whose first four points are
/// right exocanthion, right endocanthion, left endocanthion, left exocanthion.
pub fn eye_centres(shape: &[(f64, f64)]) -> ((f64, f64), (f64, f64)) {
    let mid = |a: (f64, f64), b: (f64, f64)| ((a.0 + b.0) / 2.0, (a.1 + b.1) / 2.0);
    (mid(shape[0], shape[1]), mid(shape[2], shape[3]))
}

/// A photo's smoothed luma gradients, Sobel's, in its own pixels. Sampled through a frame
/// and turned by its rotation they are the canonical view's gradients, so each photo is
/// smoothed and differentiated once, however many frames it is seen through.
pub struct Field {
    gx: Plane,
    gy: Plane,
}

impl Field {
    /// The gradients of `gray` smoothed by `sigma` pixels (about one canonical pixel).
    ///
    /// # Errors
    /// [`Plane::blurred`]'s.
    pub fn of(gray: &Plane, sigma: f64) -> Result<Field> {
        let smooth = gray.blurred(sigma)?;
        let (w, h) = (smooth.width, smooth.height);
        let mut gx = Plane::filled(w, h, 0.0);
        let mut gy = Plane::filled(w, h, 0.0);
        for y in 0..h as i64 {
            for x in 0..w as i64 {
                let p = |dx: i64, dy: i64| smooth.at(x + dx, y + dy);
                let i = y as usize * w + x as usize;
                gx.data[i] =
                    p(1, -1) + 2.0 * p(1, 0) + p(1, 1) - p(-1, -1) - 2.0 * p(-1, 0) - p(-1, 1);
                gy.data[i] =
                    p(-1, 1) + 2.0 * p(0, 1) + p(1, 1) - p(-1, -1) - 2.0 * p(0, -1) - p(1, -1);
            }
        }
        Ok(Field { gx, gy })
    }

    /// The field of the photo mirrored left to right.
    pub fn mirrored(&self) -> Field {
        let (w, h) = (self.gx.width, self.gx.height);
        let mut gx = Plane::filled(w, h, 0.0);
        let mut gy = Plane::filled(w, h, 0.0);
        for y in 0..h {
            for x in 0..w {
                let (i, j) = (y * w + x, y * w + (w - 1 - x));
                gx.data[i] = -self.gx.data[j];
                gy.data[i] = self.gy.data[j];
            }
        }
        Field { gx, gy }
    }

    /// Both gradients, bilinear at continuous (x, y) (pixel centres at +0.5), borders
    /// replicated.
    fn sample(&self, x: f64, y: f64) -> (f32, f32) {
        let (w, h) = (self.gx.width as i64, self.gx.height as i64);
        let (fx, fy) = (x - 0.5, y - 0.5);
        let (x0, y0) = (fx.floor(), fy.floor());
        let (tx, ty) = ((fx - x0) as f32, (fy - y0) as f32);
        let (x0, y0) = (x0 as i64, y0 as i64);
        let col = |c: i64| c.clamp(0, w - 1) as usize;
        let row = |r: i64| r.clamp(0, h - 1) as usize * w as usize;
        let (c0, c1, r0, r1) = (col(x0), col(x0 + 1), row(y0), row(y0 + 1));
        let lerp2 = |p: &Plane| {
            let top = p.data[r0 + c0] + (p.data[r0 + c1] - p.data[r0 + c0]) * tx;
            let bottom = p.data[r1 + c0] + (p.data[r1 + c1] - p.data[r1 + c0]) * tx;
            top + (bottom - top) * ty
        };
        (lerp2(&self.gx), lerp2(&self.gy))
    }

    /// Width of the photo, pixels.
    pub fn width(&self) -> usize {
        self.gx.width
    }

    /// The descriptor of the canonical patch centred on canonical point `p` seen through
    /// `frame`, appended to `out`. Cells beyond the canonical frame stay empty.
    pub fn describe(&self, frame: &Frame, p: (f64, f64), out: &mut Vec<f32>) {
        let (w, h) = (CANVAS.0 as i64, CANVAS.1 as i64);
        let back = frame.inverse();
        let n = frame.a.0.hypot(frame.a.1).max(f64::EPSILON);
        let (c, s) = ((frame.a.0 / n) as f32, (frame.a.1 / n) as f32);
        let cell = PATCH / CELLS;
        let x0 = p.0.round() as i64 - PATCH / 2;
        let y0 = p.1.round() as i64 - PATCH / 2;
        let start = out.len();
        out.resize(start + PER_POINT, 0.0);
        for y in (y0.max(0))..((y0 + PATCH).min(h)) {
            for x in (x0.max(0))..((x0 + PATCH).min(w)) {
                let (sx, sy) = back.apply((x as f64 + 0.5, y as f64 + 0.5));
                let (gx, gy) = self.sample(sx, sy);
                let (u, v) = (c * gx - s * gy, s * gx + c * gy);
                let bin = octant(u, v);
                let k = ((y - y0) / cell * CELLS + (x - x0) / cell) as usize;
                out[start + k * BINS + bin] += (u * u + v * v).sqrt();
            }
        }
        let d = &mut out[start..];
        normalise(d);
        d.iter_mut().for_each(|v| *v = v.min(CLIP));
        normalise(d);
    }
}

/// The orientation bin of vector (u, v): eighths of the circle counted from the direction
/// -x, anticlockwise in image terms (the bins of `(atan2(v, u) + pi) / (2 pi) * 8`), found by
/// comparisons instead of an arctangent.
fn octant(u: f32, v: f32) -> usize {
    let (au, av) = (u.abs(), v.abs());
    match (v < 0.0, u < 0.0, av > au) {
        // Lower half (angle below 0): bins 0 to 3.
        (true, true, false) => 0,
        (true, true, true) => 1,
        (true, false, true) => 2,
        (true, false, false) => 3,
        // Upper half: bins 4 to 7.
        (false, false, false) => 4,
        (false, false, true) => 5,
        (false, true, true) => 6,
        (false, true, false) => 7,
    }
}

/// `v` scaled to unit length (left alone when all zero).
fn normalise(v: &mut [f32]) {
    let n = v.iter().map(|x| x * x).sum::<f32>().sqrt() + 1e-6;
    v.iter_mut().for_each(|x| *x /= n);
}

/// A point as a tuple.
pub fn tuple(p: PixelPoint) -> (f64, f64) {
    (p.x, p.y)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_frame_maps_its_two_points_and_back() {
        let f = Frame::through([(10.0, 20.0), (40.0, 25.0)], EYES).unwrap();
        for (a, b) in [((10.0, 20.0), EYES[0]), ((40.0, 25.0), EYES[1])] {
            let m = f.apply(a);
            assert!((m.0 - b.0).abs() < 1e-9 && (m.1 - b.1).abs() < 1e-9);
            let back = f.inverse().apply(m);
            assert!((back.0 - a.0).abs() < 1e-9 && (back.1 - a.1).abs() < 1e-9);
        }
    }

    #[test]
    fn a_turned_frame_turns_the_orientations_with_it() {
        // The same edge seen upright and through a frame turned a quarter: the descriptor
        // of the turned view, read in the turned frame, is the upright one.
        let mut gray = Plane::filled(CANVAS.0, CANVAS.1, 0.0);
        for y in 0..CANVAS.1 {
            for x in CANVAS.0 / 2..CANVAS.0 {
                gray.set(x, y, 200.0);
            }
        }
        let g = Field::of(&gray, SMOOTH_SIGMA).unwrap();
        let c = (80.0, 100.0);
        let upright = Frame::through([c, (c.0 + 10.0, c.1)], [c, (c.0 + 10.0, c.1)]).unwrap();
        let turned = Frame::through([c, (c.0 + 10.0, c.1)], [c, (c.0, c.1 + 10.0)]).unwrap();
        let (mut a, mut b) = (Vec::new(), Vec::new());
        g.describe(&upright, c, &mut a);
        g.describe(&turned, c, &mut b);
        let per_bin = |d: &[f32]| -> Vec<f32> {
            (0..BINS)
                .map(|k| d.iter().skip(k).step_by(BINS).sum())
                .collect()
        };
        let (pa, pb) = (per_bin(&a), per_bin(&b));
        // A quarter turn moves the strongest bin by two of eight.
        let top = |v: &[f32]| (0..BINS).max_by(|&i, &j| v[i].total_cmp(&v[j])).unwrap();
        assert_eq!((top(&pa) + 2) % BINS, top(&pb), "{pa:?} {pb:?}");
    }

    #[test]
    fn a_mirrored_field_is_the_field_of_the_mirrored_photo() {
        let mut gray = Plane::filled(40, 30, 0.0);
        for y in 0..30 {
            for x in 0..40 {
                gray.set(x, y, ((x * 7 + y * 3) % 23) as f32 * 10.0);
            }
        }
        let mut flipped = Plane::filled(40, 30, 0.0);
        for y in 0..30 {
            for x in 0..40 {
                flipped.set(39 - x, y, gray.at(x as i64, y as i64));
            }
        }
        let a = Field::of(&gray, 1.0).unwrap().mirrored();
        let b = Field::of(&flipped, 1.0).unwrap();
        for i in 0..a.gx.data.len() {
            assert!((a.gx.data[i] - b.gx.data[i]).abs() < 1e-2, "gx at {i}");
            assert!((a.gy.data[i] - b.gy.data[i]).abs() < 1e-2, "gy at {i}");
        }
    }

    #[test]
    fn the_octant_is_the_arctangents_bin() {
        for k in 0..720 {
            let a = (k as f32 + 0.25) * std::f32::consts::TAU / 720.0;
            let (u, v) = (a.cos(), a.sin());
            let turn = (v.atan2(u) + std::f32::consts::PI) / std::f32::consts::TAU;
            let bin = ((turn * BINS as f32) as usize).min(BINS - 1);
            assert_eq!(octant(u, v), bin, "angle {a}");
        }
    }

    #[test]
    fn coincident_points_give_no_frame() {
        assert!(Frame::through([(1.0, 1.0), (1.0, 1.0)], EYES).is_none());
    }

    #[test]
    fn a_vertical_edge_fills_the_two_bins_about_plus_x() {
        // Dark left half, bright right half: every gradient points along +x, the boundary
        // between bins 3 and 4, so rounding shares it between those two alone.
        let mut gray = Plane::filled(CANVAS.0, CANVAS.1, 0.0);
        for y in 0..CANVAS.1 {
            for x in CANVAS.0 / 2..CANVAS.0 {
                gray.set(x, y, 200.0);
            }
        }
        let identity = Frame::through(EYES, EYES).unwrap();
        let g = Field::of(&gray, SMOOTH_SIGMA).unwrap();
        let mut d = Vec::new();
        g.describe(&identity, (80.0, 100.0), &mut d);
        assert_eq!(d.len(), PER_POINT);
        let per_bin: Vec<f32> = (0..BINS)
            .map(|b| d.iter().skip(b).step_by(BINS).sum())
            .collect();
        let total: f32 = per_bin.iter().sum();
        let about_x = per_bin[BINS / 2 - 1] + per_bin[BINS / 2];
        assert!(total > 0.5 && about_x > 0.999 * total, "{per_bin:?}");
    }
}
