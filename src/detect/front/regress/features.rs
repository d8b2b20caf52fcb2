//! What the cascaded regression sees: the photo warped into a canonical frame fixed by the
//! two eye centres, and around each current point a histogram of gradient orientations
//! (4 x 4 cells of 8 signed directions, weighted by magnitude, normalised and clipped as in
//! HOG/SIFT). Orientation histograms keep where the edges run and drop the skin's tone and
//! the light's level, so one linear map serves dark and light faces under any exposure.

use crate::detect::plane::Plane;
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
const SMOOTH_SIGMA: f32 = 1.0;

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

/// Gradient magnitude and orientation bin of a photo's luma warped into the canonical frame.
pub struct Gradients {
    magnitude: Vec<f32>,
    bin: Vec<u8>,
}

impl Gradients {
    /// The canonical view of `gray` through `frame` (photo to canonical pixels, pixel
    /// centres at +0.5), smoothed, and its Sobel gradients.
    pub fn of(gray: &Plane, frame: &Frame) -> Gradients {
        let (w, h) = CANVAS;
        let back = frame.inverse();
        let mut canvas = Plane::filled(w, h, 0.0);
        for v in 0..h {
            for u in 0..w {
                let (x, y) = back.apply((u as f64 + 0.5, v as f64 + 0.5));
                canvas.set(u, v, gray.sample(x, y));
            }
        }
        let smooth = smoothed(&canvas, SMOOTH_SIGMA);
        let mut magnitude = vec![0f32; w * h];
        let mut bin = vec![0u8; w * h];
        for y in 0..h as i64 {
            for x in 0..w as i64 {
                let p = |dx: i64, dy: i64| smooth.at(x + dx, y + dy);
                let gx = p(1, -1) + 2.0 * p(1, 0) + p(1, 1) - p(-1, -1) - 2.0 * p(-1, 0) - p(-1, 1);
                let gy = p(-1, 1) + 2.0 * p(0, 1) + p(1, 1) - p(-1, -1) - 2.0 * p(0, -1) - p(1, -1);
                let i = y as usize * w + x as usize;
                magnitude[i] = gx.hypot(gy);
                let turn = (gy.atan2(gx) + std::f32::consts::PI) / std::f32::consts::TAU;
                bin[i] = ((turn * BINS as f32) as usize).min(BINS - 1) as u8;
            }
        }
        Gradients { magnitude, bin }
    }

    /// The descriptor of the patch centred on canonical point `p`, appended to `out`.
    pub fn describe(&self, p: (f64, f64), out: &mut Vec<f32>) {
        let (w, h) = (CANVAS.0 as i64, CANVAS.1 as i64);
        let cell = PATCH / CELLS;
        let x0 = p.0.round() as i64 - PATCH / 2;
        let y0 = p.1.round() as i64 - PATCH / 2;
        let start = out.len();
        out.resize(start + PER_POINT, 0.0);
        for y in (y0.max(0))..((y0 + PATCH).min(h)) {
            for x in (x0.max(0))..((x0 + PATCH).min(w)) {
                let c = ((y - y0) / cell * CELLS + (x - x0) / cell) as usize;
                let i = (y * w + x) as usize;
                out[start + c * BINS + usize::from(self.bin[i])] += self.magnitude[i];
            }
        }
        let d = &mut out[start..];
        normalise(d);
        d.iter_mut().for_each(|v| *v = v.min(CLIP));
        normalise(d);
    }
}

/// `v` scaled to unit length (left alone when all zero).
fn normalise(v: &mut [f32]) {
    let n = v.iter().map(|x| x * x).sum::<f32>().sqrt() + 1e-6;
    v.iter_mut().for_each(|x| *x /= n);
}

/// A separable Gaussian blur (+-4 sigma, borders replicated) of a small plane. Written out
/// rather than OpenCV's, so the descriptors do not depend on a library's rounding.
fn smoothed(p: &Plane, sigma: f32) -> Plane {
    let r = (4.0 * sigma).ceil() as i64;
    let k: Vec<f32> = (-r..=r)
        .map(|i| (-(i * i) as f32 / (2.0 * sigma * sigma)).exp())
        .collect();
    let sum: f32 = k.iter().sum();
    let k: Vec<f32> = k.iter().map(|v| v / sum).collect();
    let pass = |src: &Plane, dx: i64, dy: i64| {
        let mut out = Plane::filled(src.width, src.height, 0.0);
        for y in 0..src.height {
            for x in 0..src.width {
                let v: f32 = k
                    .iter()
                    .enumerate()
                    .map(|(j, w)| {
                        let o = j as i64 - r;
                        w * src.at(x as i64 + o * dx, y as i64 + o * dy)
                    })
                    .sum();
                out.set(x, y, v);
            }
        }
        out
    };
    pass(&pass(p, 1, 0), 0, 1)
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
    fn coincident_points_give_no_frame() {
        assert!(Frame::through([(1.0, 1.0), (1.0, 1.0)], EYES).is_none());
    }

    #[test]
    fn a_vertical_edge_fills_one_orientation_bin() {
        // Dark left half, bright right half: every gradient points along +x.
        let mut gray = Plane::filled(CANVAS.0, CANVAS.1, 0.0);
        for y in 0..CANVAS.1 {
            for x in CANVAS.0 / 2..CANVAS.0 {
                gray.set(x, y, 200.0);
            }
        }
        let identity = Frame::through(EYES, EYES).unwrap();
        let g = Gradients::of(&gray, &identity);
        let mut d = Vec::new();
        g.describe((80.0, 100.0), &mut d);
        assert_eq!(d.len(), PER_POINT);
        let per_bin: Vec<f32> = (0..BINS)
            .map(|b| d.iter().skip(b).step_by(BINS).sum())
            .collect();
        let top = per_bin.iter().cloned().fold(0.0, f32::max);
        assert!(per_bin[BINS / 2] == top && top > 0.5, "{per_bin:?}");
    }
}
