//! The face model shared by every stage: the facemask mesh, its texture coordinates, the
//! 18 linear muscles, the two eyes and the landmark vertices. The generic model
//! ([`generic`]) and every customized model have this same structure and topology, so a
//! vertex index means the same anatomical place on every face.

pub mod eyeball;
pub mod generic;
pub mod rig;

use crate::error::{Error, Result};
use crate::geometry::{ModelPoint, Side};
use crate::landmarks::scheme::{LandmarkId, Midline};
use nalgebra::Vector3;
pub use rig::{LidMargins, Rig};
use serde::{Deserialize, Serialize};
use std::borrow::Cow;
use std::collections::BTreeMap;
use std::path::Path;

/// The tag in `model.json`'s `format` field.
pub const MODEL_FORMAT: &str = "facefit-model";
/// The current `model.json` version: 2 added the [`Rig`] (lip seam, jaw, lips, lids).
pub const MODEL_VERSION: u32 = 2;

/// A Waters linear muscle (see [`crate::anim::muscle`] for how it moves the skin).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Muscle {
    /// `left.<name>` or `right.<name>`, the subject's side (e.g. `left.zygomatic_major`).
    pub name: String,
    /// The insertion in the skin, which moves towards the tail on contraction.
    pub head: ModelPoint,
    /// The bony attachment, fixed.
    pub tail: ModelPoint,
    /// Falloff start radius from the tail, mm.
    pub fs: f64,
    /// Falloff end radius from the tail, mm; beyond it the muscle has no effect.
    pub fe: f64,
    /// Half-angle of the cone of influence around the tail-to-head axis, degrees.
    pub zone: f64,
}

/// An eyeball: a sphere behind the eye opening.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Eye {
    /// Centre of the sphere.
    pub centre: ModelPoint,
    /// Radius, mm.
    pub radius: f64,
}

/// Which part of the face a vertex belongs to, for per-region accuracy figures.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Region {
    /// Around the eyes and brows.
    Eyes,
    /// The nose.
    Nose,
    /// Lips and mouth corners.
    Mouth,
    /// The face outline: cheeks, jaw, chin sides.
    Outline,
    /// Everything else (forehead, cheeks' centre).
    Other,
}

/// Where a landmark sits on the model.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct LandmarkVertex {
    /// Index into [`FaceModel::vertices`].
    pub vertex: usize,
    /// Its position (a copy of the vertex, for readers of `model.json`).
    pub position: ModelPoint,
}

/// A face model: generic or customized, always the same topology.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FaceModel {
    /// Always [`MODEL_FORMAT`].
    pub format: String,
    /// Always [`MODEL_VERSION`] when written by this version.
    pub version: u32,
    /// Facemask vertices, mm.
    pub vertices: Vec<ModelPoint>,
    /// Triangles as vertex indices, counter-clockwise seen from outside the face.
    pub triangles: Vec<[u32; 3]>,
    /// Texture coordinates per vertex into the texture atlas, in [0, 1], origin top-left
    /// (glTF's convention; the OBJ writer flips v).
    pub uvs: Vec<[f64; 2]>,
    /// For each vertex, the index of its mirror image across x = 0 (itself on the midline).
    pub mirror: Vec<u32>,
    /// For each vertex, its region.
    pub regions: Vec<Region>,
    /// The 18 muscles in the fixed order in which they are applied.
    pub muscles: Vec<Muscle>,
    /// The subject's left and right eye.
    pub eyes: BTreeMap<Side, Eye>,
    /// Every landmark id of the scheme and its vertex.
    pub landmarks: BTreeMap<LandmarkId, LandmarkVertex>,
    /// The jaw, lips and lids (absent from version 1 files, which
    /// [`FaceModel::validate`] then refuses by their version).
    #[serde(default)]
    pub rig: Rig,
}

/// Normal assumed for a vertex no triangle of non-zero area touches: towards the front
/// camera, which is where the facemask faces.
pub const FALLBACK_NORMAL: Vector3<f64> = Vector3::new(0.0, 0.0, 1.0);

/// Smooth vertex normals, each the normalised sum of its triangles' unnormalised normals
/// (so larger triangles weigh more), assuming counter-clockwise triangles. Vertices without
/// any area get +z.
pub fn smooth_normals(positions: &[Vector3<f64>], triangles: &[[u32; 3]]) -> Vec<Vector3<f64>> {
    let mut sum = vec![Vector3::zeros(); positions.len()];
    for t in triangles {
        let [a, b, c] = t.map(|i| i as usize);
        let (Some(pa), Some(pb), Some(pc)) = (positions.get(a), positions.get(b), positions.get(c))
        else {
            continue;
        };
        // Twice the triangle's area times its unit normal.
        let n = (pb - pa).cross(&(pc - pa));
        for i in [a, b, c] {
            sum[i] += n;
        }
    }
    sum.into_iter()
        .map(|n| n.try_normalize(f64::EPSILON).unwrap_or(FALLBACK_NORMAL))
        .collect()
}

impl FaceModel {
    /// The vertex index of a landmark.
    ///
    /// # Panics
    /// Never for a model that passed [`FaceModel::validate`], which requires every id.
    pub fn landmark_vertex(&self, id: LandmarkId) -> usize {
        self.landmarks[&id].vertex
    }

    /// The lip seam's pair `[upper, lower]` at the stomion, where the mouth opens widest;
    /// `None` on a model without a lip seam.
    pub fn stomion_pair(&self) -> Option<[usize; 2]> {
        let sto = self
            .landmarks
            .get(&LandmarkId::Midline(Midline::Stomion))?
            .vertex;
        self.rig
            .lip_seam
            .iter()
            .find(|p| p[0] as usize == sto)
            .map(|p| [p[0] as usize, p[1] as usize])
    }

    /// The current position of a landmark's vertex.
    pub fn landmark_position(&self, id: LandmarkId) -> ModelPoint {
        self.vertices[self.landmark_vertex(id)]
    }

    /// Refreshes the copied positions in [`FaceModel::landmarks`] after the vertices moved.
    pub fn sync_landmark_positions(&mut self) {
        for lv in self.landmarks.values_mut() {
            lv.position = self.vertices[lv.vertex];
        }
    }

    /// Checks the model's internal consistency: array lengths, indices in range, every
    /// landmark present, finite coordinates.
    ///
    /// # Errors
    /// [`Error::Invalid`] naming `path` and the first problem found.
    pub fn validate(&self, path: &Path) -> Result<()> {
        let bad = |m: String| Err(Error::invalid(path, m));
        if self.format != MODEL_FORMAT {
            return bad(format!(
                "format is '{}', expected '{MODEL_FORMAT}'",
                self.format
            ));
        }
        if self.version == 1 {
            return bad(
                "version 1 has no jaw, lips or eyelids (this facefit reads version 2): fit the photos again".into(),
            );
        }
        if self.version != MODEL_VERSION {
            return bad(format!(
                "version {} is not supported (this facefit reads {MODEL_VERSION})",
                self.version
            ));
        }
        let n = self.vertices.len();
        if self.uvs.len() != n || self.mirror.len() != n || self.regions.len() != n {
            return bad(format!(
                "{n} vertices but {} uvs, {} mirror entries, {} regions",
                self.uvs.len(),
                self.mirror.len(),
                self.regions.len()
            ));
        }
        if let Some(i) = self
            .vertices
            .iter()
            .position(|v| !v.0.iter().all(|c| c.is_finite()))
        {
            return bad(format!("vertex {i} has a non-finite coordinate"));
        }
        for (t, tri) in self.triangles.iter().enumerate() {
            if tri.iter().any(|&i| i as usize >= n) {
                return bad(format!("triangle {t} refers to a vertex beyond {n}"));
            }
        }
        if let Some(i) = self.mirror.iter().position(|&m| m as usize >= n) {
            return bad(format!("mirror of vertex {i} is out of range"));
        }
        for id in LandmarkId::all() {
            match self.landmarks.get(&id) {
                None => return bad(format!("landmark '{id}' has no vertex")),
                Some(lv) if lv.vertex >= n => {
                    return bad(format!("landmark '{id}' refers to vertex {}", lv.vertex))
                }
                Some(_) => {}
            }
        }
        if let Some(problem) = self.rig.problem(&self.positions()) {
            return bad(problem);
        }
        for m in &self.muscles {
            if !(m.fe > m.fs && m.fs >= 0.0 && m.zone > 0.0 && m.zone < 90.0) {
                return bad(format!(
                    "muscle '{}' has fs {} fe {} zone {}",
                    m.name, m.fs, m.fe, m.zone
                ));
            }
        }
        Ok(())
    }

    /// Reads and validates a `model.json`.
    ///
    /// # Errors
    /// [`Error::Io`], [`Error::Json`] or [`Error::Invalid`] naming `path`.
    pub fn load(path: &Path) -> Result<FaceModel> {
        let model: FaceModel = crate::io::read_json(path)?;
        model.validate(path)?;
        Ok(model)
    }

    /// Writes the model as `model.json`, atomically.
    ///
    /// # Errors
    /// As [`crate::io::write_atomic`].
    pub fn save(&self, path: &Path) -> Result<()> {
        crate::io::write_json_atomic(path, self)
    }

    /// The triangles with the lip seam joined wherever its twins coincide in `positions`
    /// ([`Rig::welded`]): what to draw and shade, so closed lips show no seam.
    pub fn welded_triangles(&self, positions: &[Vector3<f64>]) -> Cow<'_, [[u32; 3]]> {
        self.rig.welded(&self.triangles, positions)
    }

    /// Smooth normals of the facemask at `positions`, over [`FaceModel::welded_triangles`]
    /// (a closed lip seam shaded as one surface), then copied onto each coinciding lower
    /// seam twin.
    pub fn smooth_normals_at(&self, positions: &[Vector3<f64>]) -> Vec<Vector3<f64>> {
        let mut normals = smooth_normals(positions, &self.welded_triangles(positions));
        for &[u, l] in &self.rig.lip_seam {
            let (u, l) = (u as usize, l as usize);
            if u < positions.len()
                && l < positions.len()
                && (positions[u] - positions[l]).norm() <= rig::SEAM_WELD_MM
            {
                normals[l] = normals[u];
            }
        }
        normals
    }

    /// Vertex positions as plain vectors, for the numeric code.
    pub fn positions(&self) -> Vec<nalgebra::Vector3<f64>> {
        self.vertices.iter().map(|p| p.0).collect()
    }
}
