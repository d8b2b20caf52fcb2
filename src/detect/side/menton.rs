//! The menton, where the chin's front turns into its underside: the corner of the chin's
//! lower contour followed column by column back from the pogonion, the point farthest below
//! the chord to where the contour reaches the neck. The row-wise outline cannot follow an
//! underside that runs nearly level, and a corner holds whatever the head's pitch.

use super::silhouette::Foreground;
use crate::geometry::{Facing, PixelPoint};

/// The menton as the corner of the chin's lower contour: column by column back from the
/// pogonion, the chin's underside is the first backdrop pixel below it (sub-pixel, where the
/// distance crosses the threshold), until a column reaches the neck (no backdrop within
/// `reach` rows) or, once a column has fallen by at most `slopes.0` rows (the contour running
/// under the jaw), one falls by more than `slopes.1` (down the neck's front); the menton is
/// the contour point farthest below the chord from the pogonion to that last column, where
/// the chin's front turns into its underside whatever the head's pitch. Returns the point
/// and its depth below the chord (pixels); `None` when the contour is too short to have a
/// corner.
pub(super) fn menton_corner(
    fg: &Foreground,
    pog: PixelPoint,
    facing: Facing,
    reach: usize,
    slopes: (f64, f64),
) -> Option<(PixelPoint, f64)> {
    // Columns step away from the nose side.
    let back: i64 = match facing {
        Facing::Left => 1,
        Facing::Right => -1,
    };
    let (x0, y0) = (pog.x.floor() as i64, pog.y.floor() as i64);
    let mut contour = vec![pog];
    let reach = reach as i64;
    let mut prev: Option<i64> = None;
    let mut level = false;
    for k in 1..=reach {
        let x = x0 + back * k;
        if !fg.is_fg(x, y0) {
            // In front of the chin (a column or two at the pogonion's own row), or, once
            // the contour has begun, where it rises above the pogonion: not the chin.
            if prev.is_some() {
                break;
            }
            continue;
        }
        let Some(y) = (y0 + 1..=y0 + reach).find(|&y| !fg.is_fg(x, y)) else {
            break;
        };
        // A jump of half the reach between neighbouring columns leaves the chin's contour
        // (a gap between chin and collar, a strand of hair).
        if prev.is_some_and(|p| (y - p).abs() > reach / 2) {
            break;
        }
        // Past the chin's front the contour runs nearly level under the jaw; where it then
        // falls steeply again it has turned down the front of the neck, which is no chin:
        // a chord to a column far down the neck runs so steeply that the corner below it
        // is the pogonion's own rounding.
        if let Some(p) = prev {
            let fall = (y - p) as f64;
            if fall <= slopes.0 {
                level = true;
            } else if level && fall > slopes.1 {
                break;
            }
        }
        prev = Some(y);
        let (df, db) = (f64::from(fg.dist.at(x, y - 1)), f64::from(fg.dist.at(x, y)));
        let t = if (df - db).abs() > f64::EPSILON {
            ((df - fg.thr) / (df - db)).clamp(0.0, 1.0)
        } else {
            0.5
        };
        contour.push(PixelPoint::new(x as f64 + 0.5, y as f64 - 0.5 + t));
    }
    let last = *contour.last()?;
    let (cx, cy) = (last.x - pog.x, last.y - pog.y);
    let len = cx.hypot(cy);
    if contour.len() < MENTON_MIN_COLUMNS || len <= f64::EPSILON {
        return None;
    }
    // Below the chord is the side away from the face: the cross product's sign depends on
    // which way the chord runs.
    let sign = back as f64;
    let box_side = MENTON_BOX * reach as f64;
    contour
        .iter()
        .map(|p| {
            let d = sign * (cx * (p.y - pog.y) - cy * (p.x - pog.x)) / len;
            (*p, d)
        })
        .max_by(|a, b| a.1.total_cmp(&b.1))
        .filter(|(p, d)| *d > 0.0 && (p.x - pog.x).abs() <= box_side && p.y - pog.y <= box_side)
}

/// The menton's row by the slope rule, when the chin's lower contour shows no corner: the
/// first row below the pogonion's `py` (within `chin` rows) where the curve `o` recedes by
/// at least `slope` pixels to the next row, or where it leaves the silhouette.
pub(super) fn menton_by_slope(
    o: &[Option<f64>],
    py: usize,
    chin: usize,
    slope: f64,
) -> Option<usize> {
    let mut yy = py;
    let mut menton = None;
    while yy + 1 < o.len() && yy < py + chin {
        match (o[yy], o[yy + 1]) {
            (Some(a), Some(b)) if a - b >= slope => {
                menton = Some(yy);
                break;
            }
            (Some(_), Some(_)) => yy += 1,
            _ => {
                menton = Some(yy);
                break;
            }
        }
    }
    menton
}

/// The menton lies within this fraction of the search reach (0.4 of two nose lengths)
/// behind and below the pogonion: the chin is about as deep and as tall as the nose is
/// long. A corner found farther off is not the chin's and the slope rule is kept.
pub(super) const MENTON_BOX: f64 = 0.4;

/// Fewest contour columns for a menton corner: three, the least that has a corner.
pub(super) const MENTON_MIN_COLUMNS: usize = 3;
