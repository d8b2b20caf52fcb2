//! The generic `FaceModel` from the half mesh: every point lifted to 3D by the analytic
//! surface, the half mirrored (midline vertices shared) so the model is exactly symmetric,
//! the pupils, texture coordinates, regions, eyes and muscles, all rounded to short decimals.

use super::anatomy::{self, Anatomy};
use super::domain::{s_of, ArcMap, Kind};
use super::half_mesh::{half_mesh, HalfMesh};
use super::{muscles, rigging, GenericConfig};
use crate::geometry::{ModelPoint, Side};
use crate::landmarks::scheme::{LandmarkId, Lateral};
use crate::model::{Eye, FaceModel, LandmarkVertex, Muscle, Region, MODEL_FORMAT, MODEL_VERSION};
use std::collections::BTreeMap;

/// Coordinates are rounded to 1 / this (0.1 um) so the shipped JSON is short and parses
/// back exactly (short decimals are exact in serde_json's fast path); the rounding is
/// symmetric, so mirror images stay exact mirrors.
const COORDINATE_STEPS_PER_MM: f64 = 1e4;
/// Texture coordinates are rounded to 1 / this.
const UV_STEPS: f64 = 1e6;
/// Margin left free at the texture atlas's borders, as a fraction of its size.
pub(super) const UV_MARGIN: f64 = 0.03;

/// Rounds to a multiple of `1 / steps`, symmetrically about zero (dividing by the integer
/// count gives the double nearest the short decimal).
pub(super) fn quantize(v: f64, steps: f64) -> f64 {
    let q = (v * steps).round() / steps;
    if q == 0.0 {
        0.0
    } else {
        q
    }
}

fn quantized_point(p: ModelPoint) -> ModelPoint {
    ModelPoint::new(
        quantize(p.x(), COORDINATE_STEPS_PER_MM),
        quantize(p.y(), COORDINATE_STEPS_PER_MM),
        quantize(p.z(), COORDINATE_STEPS_PER_MM),
    )
}

/// The eye region around the pupil: half-width, half-height and lift of its centre, mm
/// (lids, socket and brow).
const EYE_REGION: [f64; 3] = [24.0, 17.0, 5.0];
/// The mouth region: half-width beyond the cheilion and half-height around the stomion, mm.
const MOUTH_REGION: [f64; 2] = [5.0, 11.0];
/// The nose region: margin beyond the alare, below the subnasale and above the alae, and
/// the bridge's half-width up to the nasion, mm.
const NOSE_REGION: [f64; 4] = [3.0, 1.5, 8.0, 11.0];
/// Vertices beyond this angle round the head, or this close above the jaw line (mm), are
/// the face's outline.
const OUTLINE_REGION: (f64, f64) = (65.0, 8.0);

/// The region of a half-face vertex at frontal (x, y) and angle phi.
fn region_of(x: f64, y: f64, phi: f64) -> Region {
    let pupil = anatomy::pupil_xy();
    let [ew, eh, elift] = EYE_REGION;
    let eye = ((x - pupil[0]) / ew).powi(2) + ((y - pupil[1] - elift) / eh).powi(2) <= 1.0;
    let [side, below, above, bridge] = NOSE_REGION;
    let nose = (x <= anatomy::AL_AL / 2.0 + side
        && (anatomy::Y_SUBNASALE - below..=anatomy::Y_ALARE + above).contains(&y))
        || (x <= bridge && y > anatomy::Y_ALARE && y <= anatomy::Y_NASION);
    let [mw, mh] = MOUTH_REGION;
    let mouth =
        (x / (anatomy::CH_CH / 2.0 + mw)).powi(2) + ((y - anatomy::Y_STOMION) / mh).powi(2) <= 1.0;
    let outline =
        phi > OUTLINE_REGION.0.to_radians() || y < Anatomy::bottom_y(phi) + OUTLINE_REGION.1;
    if nose {
        Region::Nose
    } else if mouth {
        Region::Mouth
    } else if eye {
        Region::Eyes
    } else if outline {
        Region::Outline
    } else {
        Region::Other
    }
}

/// facefit's generic face with the default [`GenericConfig`].
pub fn generic_model() -> FaceModel {
    generic_model_with(&GenericConfig::default())
}

/// The generic face built with the given tunables (deterministic: the same config gives
/// the same model, bit for bit).
pub fn generic_model_with(cfg: &GenericConfig) -> FaceModel {
    let anatomy = Anatomy::new();
    let arc = ArcMap::new(&anatomy);
    let half = half_mesh(&anatomy, &arc, cfg);
    let Lifted {
        mut vertices,
        mut uv_domain,
        mut regions,
        pupil_index,
        is_midline,
    } = lift_half(&anatomy, &arc, &half);
    let mirror = mirror_half(&mut vertices, &mut uv_domain, &mut regions, &is_midline);
    let triangles = mirrored_triangles(&half, &mirror);
    let uvs = atlas_uvs(&arc, &uv_domain);
    let landmarks = model_landmarks(&half, pupil_index, &vertices, &mirror);
    let eyes = model_eyes(&anatomy);
    let muscles = quantized_muscles(&anatomy);
    let mut model = FaceModel {
        format: MODEL_FORMAT.to_string(),
        version: MODEL_VERSION,
        vertices,
        triangles,
        uvs,
        mirror,
        regions,
        muscles,
        eyes,
        landmarks,
        rig: Default::default(),
    };
    rigging::rig_model(&mut model, &half);
    model
}

/// The half face lifted to 3D, before mirroring.
struct Lifted {
    vertices: Vec<ModelPoint>,
    /// Each vertex's domain point (s, y), for the texture atlas.
    uv_domain: Vec<[f64; 2]>,
    regions: Vec<Region>,
    /// The left pupil's vertex, isolated (in no triangle).
    pupil_index: usize,
    /// Whether each vertex is on the midline (its own mirror image).
    is_midline: Vec<bool>,
}

/// Half-face vertices, then the pupil (isolated), each with its domain point and region.
fn lift_half(anatomy: &Anatomy, arc: &ArcMap, half: &HalfMesh) -> Lifted {
    let mut vertices = Vec::new();
    let mut uv_domain = Vec::new();
    let mut regions = Vec::new();
    for p in &half.points {
        let phi = arc.phi(p.s);
        let mut v = anatomy.point(phi, p.y);
        if p.kind == Kind::Midline {
            v = ModelPoint::new(0.0, v.y(), v.z());
        }
        regions.push(region_of(v.x(), v.y(), phi));
        vertices.push(quantized_point(v));
        uv_domain.push([p.s, p.y]);
    }
    let eye_c = anatomy.eye_centre;
    let pole = ModelPoint::new(eye_c.x(), eye_c.y(), eye_c.z() + anatomy::EYE_RADIUS);
    let pupil_index = vertices.len();
    vertices.push(quantized_point(pole));
    uv_domain.push([s_of(anatomy, arc, pole.x(), pole.y()), pole.y()]);
    regions.push(Region::Eyes);
    let mut is_midline: Vec<bool> = half
        .points
        .iter()
        .map(|p| p.kind == Kind::Midline)
        .collect();
    is_midline.push(false);
    Lifted {
        vertices,
        uv_domain,
        regions,
        pupil_index,
        is_midline,
    }
}

/// Appends the mirror image of every non-midline vertex and returns each vertex's mirror
/// (midline vertices are their own).
fn mirror_half(
    vertices: &mut Vec<ModelPoint>,
    uv_domain: &mut Vec<[f64; 2]>,
    regions: &mut Vec<Region>,
    is_midline: &[bool],
) -> Vec<u32> {
    let n_half = vertices.len();
    let mut twin: Vec<usize> = (0..n_half).collect();
    for i in 0..n_half {
        if !is_midline[i] {
            twin[i] = vertices.len();
            vertices.push(vertices[i].mirrored());
            uv_domain.push([-uv_domain[i][0], uv_domain[i][1]]);
            regions.push(regions[i]);
        }
    }
    let mut mirror: Vec<u32> = vec![0; vertices.len()];
    for (i, &j) in twin.iter().enumerate() {
        mirror[i] = j as u32;
        mirror[j] = i as u32;
    }
    mirror
}

/// The half's triangles, then their mirror images (reversed to stay counter-clockwise).
fn mirrored_triangles(half: &HalfMesh, mirror: &[u32]) -> Vec<[u32; 3]> {
    let mut triangles: Vec<[u32; 3]> = half
        .triangles
        .iter()
        .map(|t| [t[0] as u32, t[1] as u32, t[2] as u32])
        .collect();
    let mirrored: Vec<[u32; 3]> = triangles
        .iter()
        .map(|t| {
            [
                mirror[t[0] as usize],
                mirror[t[2] as usize],
                mirror[t[1] as usize],
            ]
        })
        .collect();
    triangles.extend(mirrored);
    triangles
}

/// Texture atlas: the domain, scaled uniformly into [margin, 1 - margin], v down.
fn atlas_uvs(arc: &ArcMap, uv_domain: &[[f64; 2]]) -> Vec<[f64; 2]> {
    let s_extent = arc.s_max();
    let (y_lo, y_hi) = (anatomy::Y_MENTON, Anatomy::top_y(0.0));
    let scale = (1.0 - 2.0 * UV_MARGIN) / (2.0 * s_extent).max(y_hi - y_lo);
    let y_mid = (y_lo + y_hi) / 2.0;
    uv_domain
        .iter()
        .map(|&[s, y]| {
            [
                quantize(0.5 + s * scale, UV_STEPS),
                quantize(0.5 - (y - y_mid) * scale, UV_STEPS),
            ]
        })
        .collect()
}

/// Every landmark's vertex and position: the half's, the pupil, and their mirror images.
fn model_landmarks(
    half: &HalfMesh,
    pupil_index: usize,
    vertices: &[ModelPoint],
    mirror: &[u32],
) -> BTreeMap<LandmarkId, LandmarkVertex> {
    let mut landmarks = BTreeMap::new();
    let mut half_landmarks = half.landmarks.clone();
    half_landmarks.insert(LandmarkId::Lateral(Side::Left, Lateral::Pupil), pupil_index);
    for (&id, &i) in &half_landmarks {
        landmarks.insert(
            id,
            LandmarkVertex {
                vertex: i,
                position: vertices[i],
            },
        );
        if let LandmarkId::Lateral(Side::Left, l) = id {
            let j = mirror[i] as usize;
            landmarks.insert(
                LandmarkId::Lateral(Side::Right, l),
                LandmarkVertex {
                    vertex: j,
                    position: vertices[j],
                },
            );
        }
    }
    landmarks
}

/// The two eyeballs, the right one the left's mirror image.
fn model_eyes(anatomy: &Anatomy) -> BTreeMap<Side, Eye> {
    let eye_c = anatomy.eye_centre;
    let left_eye = Eye {
        centre: quantized_point(eye_c),
        radius: anatomy::EYE_RADIUS,
    };
    let mut eyes = BTreeMap::new();
    eyes.insert(Side::Left, left_eye);
    eyes.insert(
        Side::Right,
        Eye {
            centre: left_eye.centre.mirrored(),
            radius: left_eye.radius,
        },
    );
    eyes
}

/// The muscles of [`muscles::muscles`], rounded like the vertices.
fn quantized_muscles(anatomy: &Anatomy) -> Vec<Muscle> {
    muscles::muscles(anatomy)
        .into_iter()
        .map(|mut m| {
            m.head = quantized_point(m.head);
            m.tail = quantized_point(m.tail);
            m.fs = quantize(m.fs, COORDINATE_STEPS_PER_MM);
            m.fe = quantize(m.fe, COORDINATE_STEPS_PER_MM);
            m
        })
        .collect()
}
