//! The software renderer: exact cameras, a z-buffered supersampling rasterizer, a face
//! convenience, overlay drawing and golden-image testing.
//!
//! A software renderer (rather than a GPU binding) because every consumer needs exact,
//! reproducible pixels on any machine: `facefit animate` writes frames, the review page
//! shows renders, and the synthetic photo generator needs landmark truth that agrees with
//! the pixels to the bit, which holds because the rasterizer projects every vertex with the
//! public [`Camera::project`]. See [`camera`] for the projection formulas and [`raster`]
//! for the rasterization rules.

pub mod camera;
pub mod draw;
pub mod golden;
pub mod raster;
pub mod shapes;

pub use camera::{Camera, Orientation, Projected, Projection, ViewPreset};
pub use draw::{draw_cross, draw_dot, draw_line};
pub use golden::{assert_matches_golden, GoldenTolerance};
pub use raster::{
    is_visible, render, smooth_normals, Background, Culling, DirectionalLight, Frame,
    LightFrame, Lighting, Material, Mesh, RenderSettings, Shading,
};

use crate::error::{Error, Result};
use crate::geometry::Side;
use crate::model::eyeball::{eye_texture, eyeball_mesh};
use crate::model::FaceModel;
use image::RgbImage;
use nalgebra::Vector3;

/// How a face without a photo texture looks.
#[derive(Clone, Debug, PartialEq)]
pub struct FaceStyle {
    /// Skin colour when no texture is given.
    pub skin: [u8; 3],
    /// Iris colour of the procedural eye texture.
    pub iris: [u8; 3],
    /// Side of the square eye texture, pixels.
    pub eye_texture_size: u32,
}

impl Default for FaceStyle {
    /// A neutral light skin tone (sRGB 224, 180, 150, mid of common skin swatches), a brown
    /// iris (the commonest eye colour worldwide) and a 256-pixel eye texture (an eye is
    /// rarely more than 100 pixels across in a portrait, so this never magnifies).
    fn default() -> Self {
        Self {
            skin: [224, 180, 150],
            iris: [96, 62, 36],
            eye_texture_size: 256,
        }
    }
}

/// Renders a face: the facemask at `positions` (the model's vertices, or deformed ones for
/// an animation frame) with the model's triangles and uvs, textured with `texture` or in
/// `style.skin`, plus both eyeballs with the procedural eye texture.
///
/// # Errors
/// [`Error::Setting`] when `positions` does not have one entry per model vertex, or as
/// [`render`].
pub fn render_face(
    model: &FaceModel,
    positions: &[Vector3<f64>],
    texture: Option<&RgbImage>,
    style: &FaceStyle,
    camera: &Camera,
    settings: &RenderSettings,
) -> Result<Frame> {
    if positions.len() != model.vertices.len() {
        return Err(Error::Setting(format!(
            "render_face: {} positions for a model of {} vertices",
            positions.len(),
            model.vertices.len()
        )));
    }
    let eye_tex = eye_texture(style.eye_texture_size.max(1), style.iris);
    let eyes: Vec<_> = Side::ALL
        .iter()
        .filter_map(|s| model.eyes.get(s))
        .map(eyeball_mesh)
        .collect();
    let face_material = match texture {
        Some(t) => Material::Textured {
            texture: t,
            uvs: &model.uvs,
        },
        None => Material::Flat(style.skin),
    };
    let mut meshes = vec![Mesh {
        positions,
        triangles: &model.triangles,
        material: face_material,
        shading: Shading::Lit,
    }];
    for eye in &eyes {
        meshes.push(Mesh {
            positions: &eye.positions,
            triangles: &eye.triangles,
            material: Material::Textured {
                texture: &eye_tex,
                uvs: &eye.uvs,
            },
            shading: Shading::Lit,
        });
    }
    render(&meshes, camera, settings)
}

/// Margin left around a framed mesh, per side, as a fraction of the image: enough that the
/// silhouette never touches the border.
pub const FRAMING_MARGIN: f64 = 0.08;

/// An orthographic camera that frames `positions` (e.g. a face's vertices) in a
/// `width` x `height` image from `preset`'s direction with [`FRAMING_MARGIN`].
///
/// # Errors
/// As [`Camera::framing`].
pub fn preset_camera(
    positions: &[Vector3<f64>],
    preset: ViewPreset,
    width: u32,
    height: u32,
) -> Result<Camera> {
    Camera::framing(positions, preset, width, height, FRAMING_MARGIN)
}

/// A three-quarter view of `positions` from the subject's `side`, framed with
/// [`FRAMING_MARGIN`].
///
/// # Errors
/// As [`Camera::framing`].
pub fn three_quarter_camera(
    positions: &[Vector3<f64>],
    side: Side,
    width: u32,
    height: u32,
) -> Result<Camera> {
    preset_camera(positions, ViewPreset::ThreeQuarter(side), width, height)
}

