//! Thin things stuck to the outline taken off it: a wall's grout line, a wisp of hair or a
//! collar's edge that the segmentation joins to the head stands out of the profile for a
//! few rows only, and the curve walk would take it for a nose tip or a lip. A morphological
//! opening of each outline's outward position (a running minimum, then a running maximum,
//! over a window of [`ProfileConfig::spike_rows`]) removes every protrusion narrower than the
//! window; it is applied only where it takes off at least [`ProfileConfig::spike_depth`],
//! so the face's own bumps, far wider than the window, keep their exact outline.

use super::config::ProfileConfig;
use super::silhouette::Outline;

/// Rows an opening may lower without being part of a spike it removes: half a pixel, the
/// outline's sub-pixel placement noise. A removed spike's run is grown through such rows
/// so its foot goes with it.
const FOOT_PX: f64 = 0.5;

/// `outline` with both edges' thin protrusions removed (see the module's doc), for a photo
/// `height` rows high.
pub(super) fn despiked(outline: &Outline, height: usize, cfg: &ProfileConfig) -> Outline {
    let half = ((cfg.spike_rows * height as f64) / 2.0).round() as usize;
    let depth = (cfg.spike_depth * height as f64).max(1.0);
    Outline {
        left: despike_edge(&outline.left, -1.0, half, depth),
        right: despike_edge(&outline.right, 1.0, half, depth),
        area: outline.area,
    }
}

/// One edge with its outward protrusions (towards `sign` times x) narrower than `2 half +
/// 1` rows and at least `depth` pixels high replaced by the opened edge.
fn despike_edge(edge: &[Option<f64>], sign: f64, half: usize, depth: f64) -> Vec<Option<f64>> {
    if half == 0 {
        return edge.to_vec();
    }
    let u: Vec<Option<f64>> = edge.iter().map(|x| x.map(|x| sign * x)).collect();
    let opened = running(&running(&u, half, f64::min), half, f64::max);
    let lowered: Vec<f64> = u
        .iter()
        .zip(&opened)
        .map(|(a, b)| match (a, b) {
            (Some(a), Some(b)) => a - b,
            _ => 0.0,
        })
        .collect();
    let mut spike = vec![false; u.len()];
    for (y, d) in lowered.iter().enumerate() {
        if *d >= depth && !spike[y] {
            let mut lo = y;
            while lo > 0 && lowered[lo - 1] > FOOT_PX {
                lo -= 1;
            }
            let mut hi = y;
            while hi + 1 < u.len() && lowered[hi + 1] > FOOT_PX {
                hi += 1;
            }
            spike[lo..=hi].iter_mut().for_each(|s| *s = true);
        }
    }
    edge.iter()
        .zip(&opened)
        .zip(&spike)
        .map(|((x, o), s)| if *s { o.map(|o| sign * o) } else { *x })
        .collect()
}

/// The running `pick` (min or max) of `v` over rows `y - half ..= y + half`, rows without a
/// value left out; `None` where the row itself has none.
fn running(v: &[Option<f64>], half: usize, pick: fn(f64, f64) -> f64) -> Vec<Option<f64>> {
    (0..v.len())
        .map(|y| {
            v[y]?;
            let (lo, hi) = (y.saturating_sub(half), (y + half).min(v.len() - 1));
            v[lo..=hi].iter().flatten().copied().reduce(pick)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn outline(left: Vec<Option<f64>>) -> Outline {
        let right = left.iter().map(|x| x.map(|x| x + 100.0)).collect();
        Outline {
            left,
            right,
            area: 0,
        }
    }

    /// A smooth bump (a nose) 40 rows wide and 12 px high on a straight edge, left-facing
    /// (anterior is small x), on a 600-row photo.
    fn nose_edge() -> Vec<Option<f64>> {
        (0..600)
            .map(|y| {
                let t = (y as f64 - 300.0) / 20.0;
                Some(150.0 - 12.0 * (-0.5 * t * t).exp())
            })
            .collect()
    }

    #[test]
    fn a_grout_line_five_rows_tall_is_taken_off_the_outline() {
        let mut edge = nose_edge();
        for x in &mut edge[200..205] {
            *x = Some(130.0);
        }
        let out = despiked(&outline(edge), 600, &ProfileConfig::default());
        for y in 195..210 {
            let x = out.left[y].unwrap();
            assert!((x - 150.0).abs() < 0.5, "row {y} at {x}");
        }
    }

    #[test]
    fn a_nose_keeps_its_exact_outline() {
        let edge = nose_edge();
        let out = despiked(&outline(edge.clone()), 600, &ProfileConfig::default());
        assert_eq!(out.left, edge);
    }

    #[test]
    fn the_back_edge_is_despiked_outwards_too() {
        let o = outline(nose_edge());
        let mut right = o.right.clone();
        for x in &mut right[400..403] {
            *x = Some(280.0);
        }
        let out = despiked(
            &Outline {
                right: right.clone(),
                ..o
            },
            600,
            &ProfileConfig::default(),
        );
        assert!(out.right[401].unwrap() < 251.0, "{:?}", out.right[401]);
        assert_eq!(out.right[300], right[300]);
    }

    #[test]
    fn rows_without_foreground_stay_without() {
        let mut edge = nose_edge();
        edge[0..50].iter_mut().for_each(|x| *x = None);
        let out = despiked(&outline(edge), 600, &ProfileConfig::default());
        assert!(out.left[..50].iter().all(Option::is_none));
        assert!(out.left[50..].iter().all(Option::is_some));
    }
}
