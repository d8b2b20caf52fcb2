//! Simple test meshes (sphere, cube, plane grid) with texture coordinates, for the
//! renderer's own tests, its benchmark and other modules' render tests that must not wait
//! for the generic face model. All triangles are counter-clockwise seen from outside.

use nalgebra::Vector3;

/// An owned triangle mesh with per-vertex uvs (origin top-left).
#[derive(Clone, Debug, PartialEq)]
pub struct Shape {
    /// Vertex positions, mm.
    pub positions: Vec<Vector3<f64>>,
    /// Texture coordinates per vertex.
    pub uvs: Vec<[f64; 2]>,
    /// Triangles.
    pub triangles: Vec<[u32; 3]>,
}

/// A UV sphere about `centre`, its poles on the y axis; u runs once around (seam duplicated
/// so the texture wraps cleanly), v from the top pole (0) to the bottom (1).
/// `rings >= 2`, `segments >= 3` are enforced by clamping.
pub fn uv_sphere(centre: Vector3<f64>, radius: f64, rings: u32, segments: u32) -> Shape {
    let (rings, segments) = (rings.max(2), segments.max(3));
    let mut positions = Vec::new();
    let mut uvs = Vec::new();
    for r in 0..=rings {
        let theta = std::f64::consts::PI * f64::from(r) / f64::from(rings);
        for s in 0..=segments {
            // Azimuth from -x through +z (the front) to +x: on the front hemisphere u grows
            // to the front camera's right, and u = 0.25 faces the camera.
            let phi = std::f64::consts::TAU * f64::from(s) / f64::from(segments);
            let dir = Vector3::new(
                -theta.sin() * phi.cos(),
                theta.cos(),
                theta.sin() * phi.sin(),
            );
            positions.push(centre + radius * dir);
            uvs.push([
                f64::from(s) / f64::from(segments),
                f64::from(r) / f64::from(rings),
            ]);
        }
    }
    let row = segments + 1;
    let mut triangles = Vec::new();
    for r in 0..rings {
        for s in 0..segments {
            let a = r * row + s;
            let b = a + 1;
            let c = a + row;
            let d = c + 1;
            if r > 0 {
                triangles.push([a, c, b]);
            }
            if r + 1 < rings {
                triangles.push([b, c, d]);
            }
        }
    }
    Shape {
        positions,
        uvs,
        triangles,
    }
}

/// An axis-aligned cube of edge `size` about `centre`, four vertices per face (so faces keep
/// flat normals), each face mapped to the whole texture upright as seen from outside.
pub fn cube(centre: Vector3<f64>, size: f64) -> Shape {
    let h = size / 2.0;
    // Each face: outward normal, and its right and up directions as seen from outside.
    let faces: [([f64; 3], [f64; 3], [f64; 3]); 6] = [
        ([0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]),
        ([0.0, 0.0, -1.0], [-1.0, 0.0, 0.0], [0.0, 1.0, 0.0]),
        ([1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]),
        ([-1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, 1.0, 0.0]),
        ([0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]),
        ([0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]),
    ];
    let mut shape = Shape {
        positions: Vec::new(),
        uvs: Vec::new(),
        triangles: Vec::new(),
    };
    for (n, r, u) in faces {
        let (n, r, u) = (Vector3::from(n), Vector3::from(r), Vector3::from(u));
        let base = shape.positions.len() as u32;
        // Corners: top-left, top-right, bottom-right, bottom-left (as seen from outside).
        for (sr, su, uv) in [
            (-1.0, 1.0, [0.0, 0.0]),
            (1.0, 1.0, [1.0, 0.0]),
            (1.0, -1.0, [1.0, 1.0]),
            (-1.0, -1.0, [0.0, 1.0]),
        ] {
            shape.positions.push(centre + h * (n + sr * r + su * u));
            shape.uvs.push(uv);
        }
        // Counter-clockwise from outside: top-left, bottom-left, bottom-right, top-right.
        shape.triangles.push([base, base + 3, base + 2]);
        shape.triangles.push([base, base + 2, base + 1]);
    }
    shape
}

/// A plane grid in z = `z`, `cols` x `rows` cells spanning x in [x0, x1], y in [y0, y1],
/// facing +z; uv (0, 0) at the top-left corner (x0, y1) as the front camera sees it.
pub fn plane(x: [f64; 2], y: [f64; 2], z: f64, cols: u32, rows: u32) -> Shape {
    let (cols, rows) = (cols.max(1), rows.max(1));
    let mut shape = Shape {
        positions: Vec::new(),
        uvs: Vec::new(),
        triangles: Vec::new(),
    };
    for r in 0..=rows {
        let v = f64::from(r) / f64::from(rows);
        for c in 0..=cols {
            let u = f64::from(c) / f64::from(cols);
            shape.positions.push(Vector3::new(
                x[0] + u * (x[1] - x[0]),
                y[1] - v * (y[1] - y[0]),
                z,
            ));
            shape.uvs.push([u, v]);
        }
    }
    let row = cols + 1;
    for r in 0..rows {
        for c in 0..cols {
            let a = r * row + c;
            let (b, d, e) = (a + 1, a + row, a + row + 1);
            // a top-left, b top-right, d bottom-left, e bottom-right: CCW seen from +z.
            shape.triangles.push([a, d, e]);
            shape.triangles.push([a, e, b]);
        }
    }
    shape
}

#[cfg(test)]
mod tests {
    use super::*;

    fn faces_outwards(s: &Shape, centre: Vector3<f64>) -> bool {
        s.triangles.iter().all(|t| {
            let [a, b, c] = t.map(|i| s.positions[i as usize]);
            let n = (b - a).cross(&(c - a));
            n.dot(&((a + b + c) / 3.0 - centre)) > 0.0
        })
    }

    #[test]
    fn sphere_and_cube_triangles_face_outwards() {
        let c = Vector3::new(1.0, 2.0, 3.0);
        assert!(faces_outwards(&uv_sphere(c, 5.0, 8, 12), c));
        assert!(faces_outwards(&cube(c, 5.0), c));
    }

    #[test]
    fn plane_triangles_face_the_front_camera() {
        let p = plane([0.0, 4.0], [0.0, 2.0], 0.0, 4, 2);
        let below = Vector3::new(2.0, 1.0, -1.0);
        assert!(faces_outwards(&p, below));
        assert_eq!(p.triangles.len(), 16);
        assert_eq!(p.positions[0], Vector3::new(0.0, 2.0, 0.0));
    }
}
