//! Small, fully specified inputs for tests of the exporters and of anything else that
//! needs a [`FaceModel`] before the generic model exists: a tessellated dome-shaped patch
//! the size of a face, with every landmark id, two zygomatic muscles and two eyes.
//!
//! A dome rather than a flat sheet so that normals vary and a muscle's pull has components
//! along all three axes, which catches axis mix-ups in exporters.

use crate::anim::expression::{ExpressionSet, EXPRESSIONS_FORMAT, FORMAT_VERSION};
use crate::anim::muscle::Contractions;
use crate::geometry::{ModelPoint, Side};
use crate::landmarks::scheme::LandmarkId;
use crate::model::{Eye, FaceModel, LandmarkVertex, Muscle, Region, MODEL_FORMAT, MODEL_VERSION};
use image::{Rgb, RgbImage};
use std::collections::BTreeMap;

/// Grid columns (x from -60 to +60 mm), an odd count so that x = 0 is a column.
pub const PATCH_COLUMNS: usize = 13;
/// Grid rows (y from +80 down to -80 mm).
pub const PATCH_ROWS: usize = 17;
/// Grid spacing, mm: 120 x 160 mm is about a face's width and height.
pub const PATCH_SPACING: f64 = 10.0;
/// Height of the dome's apex above z = 0, mm.
const DOME_APEX: f64 = 90.0;
/// The dome is z = apex - r^2 / this, which drops 25 mm at the corners like a face's sides.
const DOME_FLATNESS: f64 = 400.0;
/// Depth of a muscle's bony attachment below the skin, mm.
const TAIL_DEPTH: f64 = 5.0;
/// Depth of an eyeball's centre below the skin, mm (just over its radius).
const EYE_DEPTH: f64 = 14.0;
/// Eyeball radius, mm: the adult globe's ~12 mm.
const EYE_RADIUS: f64 = 12.0;
/// The zygomatic major's insertion at the mouth corner (|x|, y), mm, roughly a face's.
const MOUTH_CORNER: (f64, f64) = (22.0, -35.0);
/// Its bony attachment on the cheekbone (|x|, y), mm.
const CHEEKBONE: (f64, f64) = (50.0, 20.0);
/// Falloff start, mm: covers the cheek between tail and head (the tail-to-head length is
/// 62 mm).
const ZYGOMATIC_FS: f64 = 40.0;
/// Falloff end, mm: just beyond the mouth corner, so the corner moves most.
const ZYGOMATIC_FE: f64 = 75.0;
/// Cone half-angle, degrees.
const ZYGOMATIC_ZONE: f64 = 35.0;
/// Eye centre (|x|, y), mm: half the ~64 mm interpupillary distance, above the midface.
const EYE_CENTRE: (f64, f64) = (32.0, 35.0);
/// Side of the fixture texture, pixels.
const TEXTURE_SIZE: u32 = 64;
/// Blue of the fixture texture; red and green ramp with x and y.
const TEXTURE_BLUE: u8 = 160;
/// Landmark vertices are spread over the grid this many indices apart; 35 ids x 6 fit in
/// the 221 vertices, so every id gets its own vertex.
const LANDMARK_STRIDE: usize = 6;

/// The dome's height at (x, y).
pub fn patch_height(x: f64, y: f64) -> f64 {
    DOME_APEX - (x * x + y * y) / DOME_FLATNESS
}

/// A point on the dome, `depth` mm below the skin.
fn on_patch(x: f64, y: f64, depth: f64) -> ModelPoint {
    ModelPoint::new(x, y, patch_height(x, y) - depth)
}

/// The fixture model: a 13 x 17 grid on the dome, triangles counter-clockwise seen from +z,
/// uvs spanning [0, 1] with v down, a mirror map, `left.zygomatic_major` /
/// `right.zygomatic_major` pulling the mouth corners towards the cheekbones, two eyes, and
/// all 35 landmark ids on distinct (but anatomically arbitrary) vertices.
pub fn curved_patch_model() -> FaceModel {
    let half_w = PATCH_SPACING * (PATCH_COLUMNS - 1) as f64 / 2.0;
    let half_h = PATCH_SPACING * (PATCH_ROWS - 1) as f64 / 2.0;
    let index = |col: usize, row: usize| (row * PATCH_COLUMNS + col) as u32;
    let mut vertices = Vec::new();
    let mut uvs = Vec::new();
    let mut mirror = Vec::new();
    for row in 0..PATCH_ROWS {
        for col in 0..PATCH_COLUMNS {
            let x = -half_w + PATCH_SPACING * col as f64;
            let y = half_h - PATCH_SPACING * row as f64;
            vertices.push(on_patch(x, y, 0.0));
            uvs.push([
                col as f64 / (PATCH_COLUMNS - 1) as f64,
                row as f64 / (PATCH_ROWS - 1) as f64,
            ]);
            mirror.push(index(PATCH_COLUMNS - 1 - col, row));
        }
    }
    let mut triangles = Vec::new();
    for row in 0..PATCH_ROWS - 1 {
        for col in 0..PATCH_COLUMNS - 1 {
            // Rows go down (-y), columns right (+x): (a, c, b) is counter-clockwise from +z.
            let a = index(col, row);
            let b = index(col + 1, row);
            let c = index(col, row + 1);
            let d = index(col + 1, row + 1);
            triangles.push([a, c, b]);
            triangles.push([b, c, d]);
        }
    }
    let muscles = Side::ALL
        .into_iter()
        .map(|side| {
            let s = side.x_sign();
            Muscle {
                name: format!("{}.zygomatic_major", side.name()),
                head: on_patch(s * MOUTH_CORNER.0, MOUTH_CORNER.1, 0.0),
                tail: on_patch(s * CHEEKBONE.0, CHEEKBONE.1, TAIL_DEPTH),
                fs: ZYGOMATIC_FS,
                fe: ZYGOMATIC_FE,
                zone: ZYGOMATIC_ZONE,
            }
        })
        .collect();
    let eyes: BTreeMap<Side, Eye> = Side::ALL
        .into_iter()
        .map(|side| {
            let eye = Eye {
                centre: on_patch(side.x_sign() * EYE_CENTRE.0, EYE_CENTRE.1, EYE_DEPTH),
                radius: EYE_RADIUS,
            };
            (side, eye)
        })
        .collect();
    let landmarks = LandmarkId::all()
        .map(|id| {
            let vertex = id.index() * LANDMARK_STRIDE;
            (
                id,
                LandmarkVertex {
                    vertex,
                    position: vertices[vertex],
                },
            )
        })
        .collect();
    FaceModel {
        format: MODEL_FORMAT.into(),
        version: MODEL_VERSION,
        regions: vec![Region::Other; vertices.len()],
        vertices,
        triangles,
        uvs,
        mirror,
        muscles,
        eyes,
        landmarks,
        rig: Default::default(),
    }
}

/// A 64 x 64 texture with a smooth, position-dependent colour, so uv mix-ups are visible.
pub fn patch_texture() -> RgbImage {
    let ramp = |c: u32| (c * 255 / (TEXTURE_SIZE - 1)) as u8;
    RgbImage::from_fn(TEXTURE_SIZE, TEXTURE_SIZE, |x, y| {
        Rgb([ramp(x), ramp(y), TEXTURE_BLUE])
    })
}

/// An expression library for the fixture's two muscles: `neutral`, an asymmetric
/// `happiness` (both muscles), and a one-sided `smirk` that is not one of the six.
pub fn patch_expressions() -> ExpressionSet {
    let c = |pairs: &[(&str, f64)]| -> Contractions {
        pairs.iter().map(|(m, k)| (m.to_string(), *k)).collect()
    };
    let mut expressions = BTreeMap::new();
    expressions.insert("neutral".to_string(), Contractions::new());
    expressions.insert(
        "happiness".to_string(),
        c(&[
            ("left.zygomatic_major", 1.1),
            ("right.zygomatic_major", 1.0),
        ]),
    );
    expressions.insert("smirk".to_string(), c(&[("left.zygomatic_major", 1.5)]));
    ExpressionSet {
        format: EXPRESSIONS_FORMAT.into(),
        version: FORMAT_VERSION,
        note: String::new(),
        expressions,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::Path;

    #[test]
    fn the_fixture_model_is_a_valid_face_model() {
        curved_patch_model()
            .validate(Path::new("fixture"))
            .expect("valid");
    }

    #[test]
    fn the_fixture_s_triangles_face_the_front_camera() {
        let m = curved_patch_model();
        for t in &m.triangles {
            let [a, b, c] = t.map(|i| m.vertices[i as usize].0);
            assert!((b - a).cross(&(c - a)).z > 0.0, "{t:?}");
        }
    }

    #[test]
    fn the_fixture_s_mirror_map_mirrors_positions() {
        let m = curved_patch_model();
        for (i, &j) in m.mirror.iter().enumerate() {
            let d = m.vertices[i].mirrored().distance(m.vertices[j as usize]);
            assert!(d < 1e-12, "vertex {i}");
        }
    }
}
