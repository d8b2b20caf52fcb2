//! The tests that tell a glasses frame from an iris: a bar's elongated response peak (Lowe's
//! edge test) and the junction where a rim meets the temple or bridge. An iris is round
//! and has bright sclera to both sides; a frame's parts are bars.

use crate::detect::plane::{Plane, Window};
use crate::geometry::PixelPoint;

/// How elongated the response's peak at `at` is: tr(H)^2 / det(H) of the response's
/// Hessian from differences `h` pixels apart, Lowe's edge test (SIFT): 4 for a round blob,
/// (r + 1)^2 / r for one r times longer than wide, without bound for a bar; infinite where
/// the peak is no maximum in every direction. An iris (round, even under a lid and lashes)
/// measured 4 to 7 on the two real photos; a glasses frame's rim or bar, a brow, a lid
/// crease 11 to 250.
pub(super) fn elongation(resp: &Window, at: PixelPoint, h: f64) -> f64 {
    let r = |dx: f64, dy: f64| f64::from(resp.sample(at.x + dx * h, at.y + dy * h));
    let c = r(0.0, 0.0);
    let dxx = r(1.0, 0.0) + r(-1.0, 0.0) - 2.0 * c;
    let dyy = r(0.0, 1.0) + r(0.0, -1.0) - 2.0 * c;
    let dxy = (r(1.0, 1.0) - r(1.0, -1.0) - r(-1.0, 1.0) + r(-1.0, -1.0)) / 4.0;
    let det = dxx * dyy - dxy * dxy;
    if det <= 0.0 || dxx + dyy >= 0.0 {
        return f64::INFINITY;
    }
    (dxx + dyy).powi(2) / det
}

/// Whether the dark blob at `at` (scale `sigma`) is where bars of a glasses frame meet:
/// dark straight up or down and to one side, near and far ([`JUNCTION_REACH`]), as a lens
/// rim's upright side and the temple or the bridge leaving it, or a rim's corner. An iris
/// has bright sclera to both sides, so its dark lid and brow above do not make it one.
/// "Dark" is below `dark_fraction` of the way from the blob's centre to the median of the
/// eight patches around it at the near reach. Directions are the image's: the test
/// tolerates the few degrees of roll a reading is left with ([`JUNCTION_ACROSS`] at the
/// far reach).
pub(super) fn frame_junction(gray: &Plane, at: PixelPoint, sigma: f64, dark_fraction: f64) -> bool {
    let r = (sigma * JUNCTION_PATCH).max(1.0);
    let p = |dx: f64, dy: f64| {
        let (x, y) = (at.x + dx * sigma, at.y + dy * sigma);
        gray.mean_in(
            (x - r).floor() as i64,
            (y - r).floor() as i64,
            (x + r).ceil() as i64,
            (y + r).ceil() as i64,
        )
        .unwrap_or(f64::NAN)
    };
    let c = p(0.0, 0.0);
    let (near, far) = JUNCTION_REACH;
    let mut ring: Vec<f64> = (0..8)
        .map(|k| {
            let a = f64::from(k) * std::f64::consts::FRAC_PI_4;
            p(near * a.cos(), near * a.sin())
        })
        .collect();
    ring.sort_by(f64::total_cmp);
    let reference = (ring[3] + ring[4]) / 2.0;
    let contrast = reference - c;
    // The darkest of three patches across the arm: the blob's peak lies a pixel or two
    // off a thin rim's centre line, towards the mass of the bars that meet there.
    let darkest = |dx: f64, dy: f64, reach: f64| {
        [-JUNCTION_ACROSS, 0.0, JUNCTION_ACROSS]
            .iter()
            .map(|o| p(dx * reach - dy * o, dy * reach + dx * o))
            .fold(f64::INFINITY, f64::min)
    };
    let dark = |dx: f64, dy: f64| {
        darkest(dx, dy, near) < c + dark_fraction * contrast
            && darkest(dx, dy, far) < c + dark_fraction * contrast
    };
    contrast > JUNCTION_MIN_CONTRAST
        && (dark(0.0, 1.0) || dark(0.0, -1.0))
        && (dark(-1.0, 0.0) || dark(1.0, 0.0))
}

/// Half-size of the patches [`frame_junction`] averages, in blob sigmas.
pub(super) const JUNCTION_PATCH: f64 = 0.25;
/// How far across an arm [`frame_junction`] looks for it, in blob sigmas: a 4-pixel rim
/// at a sigma of 6 pixels, or one turned by 8 degrees at the far reach.
pub(super) const JUNCTION_ACROSS: f64 = 0.6;
/// The two distances [`frame_junction`] looks along each direction, in blob sigmas: both
/// beyond an iris (radius ~1.4) and its sclera's first half.
pub(super) const JUNCTION_REACH: (f64, f64) = (2.5, 4.0);
/// Least contrast (grey levels) between the blob and its ring for the test to apply.
pub(super) const JUNCTION_MIN_CONTRAST: f64 = 10.0;
