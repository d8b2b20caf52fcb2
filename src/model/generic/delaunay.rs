//! A small Bowyer-Watson Delaunay triangulation of a 2D point set, enough for the generic
//! face's ~1500 points (the naive O(n^2) cavity search takes milliseconds there).
//!
//! Hand-written rather than a crate so that the generic model depends on nothing but the
//! order of its points: the same input gives the same triangles on every platform. The
//! caller breaks exact cocircularity (a regular grid is full of it) by jittering its points
//! deterministically; ties are then rare and only decide between equally valid diagonals.

/// How far the enclosing super-triangle's corners sit, in multiples of the points' extent;
/// far enough that no circumcircle of a real triangle near the hull reaches them.
const SUPER_TRIANGLE_SCALE: f64 = 1.0e3;

/// Twice the signed area of (a, b, c): positive when counter-clockwise.
pub fn orient(a: [f64; 2], b: [f64; 2], c: [f64; 2]) -> f64 {
    (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])
}

/// True when `p` lies strictly inside the circumcircle of the counter-clockwise triangle
/// (a, b, c) (the classic 3x3 in-circle determinant).
fn in_circumcircle(a: [f64; 2], b: [f64; 2], c: [f64; 2], p: [f64; 2]) -> bool {
    let (adx, ady) = (a[0] - p[0], a[1] - p[1]);
    let (bdx, bdy) = (b[0] - p[0], b[1] - p[1]);
    let (cdx, cdy) = (c[0] - p[0], c[1] - p[1]);
    let ad = adx * adx + ady * ady;
    let bd = bdx * bdx + bdy * bdy;
    let cd = cdx * cdx + cdy * cdy;
    let det =
        adx * (bdy * cd - bd * cdy) - ady * (bdx * cd - bd * cdx) + ad * (bdx * cdy - bdy * cdx);
    det > 0.0
}

/// The Delaunay triangles of `points`, each counter-clockwise, as indices into `points`.
/// Returns no triangles for fewer than three points.
pub fn triangulate(points: &[[f64; 2]]) -> Vec<[usize; 3]> {
    let n = points.len();
    if n < 3 {
        return Vec::new();
    }
    let (mut lo, mut hi) = ([f64::MAX; 2], [f64::MIN; 2]);
    for p in points {
        for k in 0..2 {
            lo[k] = lo[k].min(p[k]);
            hi[k] = hi[k].max(p[k]);
        }
    }
    let centre = [(lo[0] + hi[0]) / 2.0, (lo[1] + hi[1]) / 2.0];
    let size = (hi[0] - lo[0]).max(hi[1] - lo[1]).max(1.0) * SUPER_TRIANGLE_SCALE;
    let mut all: Vec<[f64; 2]> = points.to_vec();
    all.push([centre[0] - size, centre[1] - size]);
    all.push([centre[0] + size, centre[1] - size]);
    all.push([centre[0], centre[1] + size]);
    let mut tris: Vec<[usize; 3]> = vec![[n, n + 1, n + 2]];
    for (i, &p) in points.iter().enumerate() {
        let (bad, good): (Vec<[usize; 3]>, Vec<[usize; 3]>) = tris
            .into_iter()
            .partition(|t| in_circumcircle(all[t[0]], all[t[1]], all[t[2]], p));
        tris = good;
        // The cavity's boundary: edges of bad triangles not shared with another bad one.
        let mut edges: Vec<[usize; 2]> = Vec::with_capacity(bad.len() * 3);
        for t in &bad {
            for k in 0..3 {
                edges.push([t[k], t[(k + 1) % 3]]);
            }
        }
        for &[a, b] in &edges {
            if !edges.contains(&[b, a]) {
                tris.push([a, b, i]);
            }
        }
    }
    tris.retain(|t| t.iter().all(|&v| v < n));
    tris
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_square_with_a_centre_point_gives_four_counter_clockwise_triangles() {
        let pts = [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0], [0.5, 0.45]];
        let tris = triangulate(&pts);
        assert_eq!(tris.len(), 4);
        for t in &tris {
            assert!(orient(pts[t[0]], pts[t[1]], pts[t[2]]) > 0.0);
        }
    }

    #[test]
    fn the_triangulation_of_a_jittered_grid_covers_its_hull_and_is_delaunay() {
        let mut pts = Vec::new();
        for j in 0..8 {
            for i in 0..8 {
                let jitter = ((i * 7 + j * 13) % 5) as f64 * 1e-3;
                pts.push([i as f64 + jitter, j as f64 - jitter]);
            }
        }
        let tris = triangulate(&pts);
        let area: f64 = tris
            .iter()
            .map(|t| orient(pts[t[0]], pts[t[1]], pts[t[2]]) / 2.0)
            .sum();
        // The hull of the jittered 8x8 grid is within a few thousandths of the 7x7 square.
        assert!((area - 49.0).abs() < 0.05, "{area}");
        for t in &tris {
            for (k, &p) in pts.iter().enumerate() {
                if !t.contains(&k) {
                    assert!(!in_circumcircle(pts[t[0]], pts[t[1]], pts[t[2]], p));
                }
            }
        }
    }
}
