//! The mirror test of a pupil pair: a face is nearly mirror-symmetric, so two irises'
//! surroundings match when one is mirrored, while an iris paired with the other eye's
//! corner or a socket shadow does not. Compared on a shading-free copy so side light does
//! not break the symmetry.

use super::super::FrontConfig;
use super::FaceBox;
use crate::detect::plane::{Plane, Window};
use crate::error::Result;
use crate::geometry::PixelPoint;

/// Sample columns and rows of the patches compared by [`mirror_similarity`]: about one
/// sample per 1.5 mm, finer than an iris radius (~6 mm) and a lid margin's blur (~3 mm).
pub(super) const MIRROR_SAMPLES: (usize, usize) = (13, 7);

/// Reach of a Gaussian blur, in its sigmas: the window [`shading_free`] filters is grown by
/// this much so its borders do not bias the local mean inside the area asked for.
pub(super) const BLUR_REACH: f64 = 3.0;

/// `gray` over `area` (x0, y0, x1, y1) smoothed at the scale of `sigma` and divided by its
/// local mean at `shading` pixels: the pattern of the face's features without the light's
/// gradients. Values are exact inside `area` grown by `reads` pixels (and one more for a
/// bilinear read); beyond that the window ends after the fine blur's reach.
///
/// The fine blur runs only on `area` grown by its own reach, not on the local mean's
/// wider window: inside `area` each value is then made from the same pixels with the same
/// taps in the same order, so it is the wider blur's bit for bit, at a third of its cost
/// (on the sample's 1 MP front the wider window was 657 x 477 pixels, a twentieth of the
/// front's time).
///
/// # Errors
/// [`Plane::blurred`]'s.
pub(super) fn shading_free(
    gray: &Plane,
    area: (f64, f64, f64, f64),
    reads: f64,
    sigma: f64,
    shading: f64,
) -> Result<Window> {
    let grown = |m: f64| gray.window(area.0 - m, area.1 - m, area.2 + m, area.3 + m);
    let (wide_win, wide_off) = grown(BLUR_REACH * shading);
    let wide = wide_win.blurred_wide(shading)?;
    // The kernel's reach, whole pixels, and one more for a bilinear read at the edge.
    let (win, off) = grown(reads + (BLUR_REACH * sigma).ceil() + 1.0);
    let fine = win.blurred(sigma)?;
    // Both windows are cut at whole pixels, so the fine one starts a whole number of
    // pixels into the wide one (none where both were clipped at the photo's edge).
    let (dx, dy) = ((off.0 - wide_off.0) as i64, (off.1 - wide_off.1) as i64);
    let mut data = Vec::with_capacity(fine.data.len());
    for y in 0..fine.height {
        for x in 0..fine.width {
            let w = wide.at(x as i64 + dx, y as i64 + dy);
            data.push(fine.data[y * fine.width + x] / w.max(1.0));
        }
    }
    let plane = Plane {
        width: fine.width,
        height: fine.height,
        data,
    };
    Ok(Window { plane, off })
}

/// How alike two candidate eyes look when one is mirrored: the normalised correlation
/// (-1..1) of `plane` sampled on a grid `cfg.mirror_patch` box widths around each, the
/// left one's grid mirrored across the perpendicular bisector of the line joining them
/// (so a rolled head still matches). A face is nearly mirror-symmetric, so two irises
/// match, while an iris paired with the other eye's corner, with a socket shadow or with a
/// brow end does not. 0 when either patch is flat.
pub(super) fn mirror_similarity(
    plane: &Window,
    face: &FaceBox,
    r: PixelPoint,
    l: PixelPoint,
    cfg: &FrontConfig,
) -> f64 {
    let (dx, dy) = (l.x - r.x, l.y - r.y);
    let len = dx.hypot(dy).max(f64::MIN_POSITIVE);
    let (ax, ay) = (dx / len, dy / len);
    let (nx, ny) = (-ay, ax);
    let (hw, hh) = (cfg.mirror_patch.0 * face.w, cfg.mirror_patch.1 * face.w);
    let (cols, rows) = MIRROR_SAMPLES;
    let step = |i: usize, n: usize| 2.0 * i as f64 / (n - 1) as f64 - 1.0;
    let (mut a, mut b) = (Vec::new(), Vec::new());
    for j in 0..rows {
        let v = hh * step(j, rows);
        for i in 0..cols {
            let u = hw * step(i, cols);
            a.push(f64::from(
                plane.sample(r.x + u * ax + v * nx, r.y + u * ay + v * ny),
            ));
            b.push(f64::from(
                plane.sample(l.x - u * ax + v * nx, l.y - u * ay + v * ny),
            ));
        }
    }
    let n = a.len() as f64;
    let (ma, mb) = (a.iter().sum::<f64>() / n, b.iter().sum::<f64>() / n);
    let (mut ab, mut aa, mut bb) = (0.0, 0.0, 0.0);
    for (x, y) in a.iter().zip(&b) {
        ab += (x - ma) * (y - mb);
        aa += (x - ma) * (x - ma);
        bb += (y - mb) * (y - mb);
    }
    if aa <= 0.0 || bb <= 0.0 {
        return 0.0;
    }
    ab / (aa * bb).sqrt()
}
