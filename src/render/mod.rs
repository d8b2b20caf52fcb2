//! The software renderer: exact cameras, a z-buffered supersampling rasterizer, a face
//! convenience and overlay drawing.
//!
//! A software renderer (rather than a GPU binding) because every consumer needs exact,
//! reproducible pixels on any machine: `facefit animate` writes frames, the review page
//! shows renders, and the synthetic photo generator needs landmark truth that agrees with
//! the pixels to the bit, which holds because the rasterizer projects every vertex with the
//! public [`Camera::project`]. See [`camera`] for the projection formulas and [`raster`]
//! for the rasterization rules.

pub mod camera;
pub mod draw;
/// Golden-image comparison for the unit tests; the file lives with the integration tests'
/// shared code, which include it too, so it is no part of the public library.
#[cfg(test)]
#[path = "../../tests/common/golden.rs"]
pub(crate) mod golden;
mod lighting;
pub mod raster;
pub mod shapes;

pub use camera::{Camera, Orientation, Projected, Projection, ViewPreset};
pub use draw::{draw_cross, draw_dot, draw_line};
#[cfg(test)]
pub(crate) use golden::{assert_matches_golden, GoldenTolerance};
pub use raster::{
    is_visible, render, smooth_normals, Background, Culling, DirectionalLight, Frame, LightFrame,
    Lighting, Material, Mesh, RenderSettings, Shading,
};

use crate::anim::interior::{InteriorKind, InteriorPart, BAG_COLOUR, TEETH_COLOUR, TONGUE_COLOUR};
use crate::anim::PosedFace;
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

/// A face ready to render many frames: the model, its eyeball meshes and the eye texture,
/// built once (the eye texture costs a few milliseconds) and reused for every frame of an
/// animation.
pub struct FaceScene<'a> {
    model: &'a FaceModel,
    skin: [u8; 3],
    eyes: Vec<crate::model::eyeball::EyeballMesh>,
    eye_texture: RgbImage,
}

impl<'a> FaceScene<'a> {
    /// Prepares `model`'s eyes and eye texture in `style`.
    pub fn new(model: &'a FaceModel, style: &FaceStyle) -> Self {
        Self {
            model,
            skin: style.skin,
            eyes: Side::ALL
                .iter()
                .filter_map(|s| model.eyes.get(s))
                .map(eyeball_mesh)
                .collect(),
            eye_texture: eye_texture(style.eye_texture_size.max(1), style.iris),
        }
    }

    /// Renders the facemask at `positions` (the model's vertices, or deformed ones for an
    /// animation frame) with the model's triangles and uvs, textured with `texture` or in
    /// the style's skin colour, plus both eyeballs.
    ///
    /// # Errors
    /// [`Error::Setting`] when `positions` does not have one entry per model vertex, or as
    /// [`render`].
    pub fn render(
        &self,
        positions: &[Vector3<f64>],
        texture: Option<&RgbImage>,
        camera: &Camera,
        settings: &RenderSettings,
    ) -> Result<Frame> {
        self.draw("render_face", positions, &[], texture, camera, settings)
    }

    /// Renders a posed face ([`crate::anim::deform_pose`]): the facemask at its posed
    /// positions (lids included) as [`FaceScene::render`] does, both eyeballs, and the
    /// mouth's inside (the dark bag unlit, teeth and tongue lit), which shows only where
    /// the lips have parted.
    ///
    /// # Errors
    /// As [`FaceScene::render`].
    pub fn render_posed(
        &self,
        posed: &PosedFace,
        texture: Option<&RgbImage>,
        camera: &Camera,
        settings: &RenderSettings,
    ) -> Result<Frame> {
        let parts = &posed.interior.parts;
        self.draw(
            "render_posed",
            &posed.positions,
            parts,
            texture,
            camera,
            settings,
        )
    }

    /// The facemask (its lip seam welded where closed, so closed lips shade as one
    /// sheet), both eyeballs and `interior`.
    fn draw(
        &self,
        caller: &str,
        positions: &[Vector3<f64>],
        interior: &[InteriorPart],
        texture: Option<&RgbImage>,
        camera: &Camera,
        settings: &RenderSettings,
    ) -> Result<Frame> {
        let model = self.model;
        if positions.len() != model.vertices.len() {
            return Err(Error::Setting(format!(
                "{caller}: {} positions for a model of {} vertices",
                positions.len(),
                model.vertices.len()
            )));
        }
        let face_material = match texture {
            Some(t) => Material::Textured {
                texture: t,
                uvs: &model.uvs,
            },
            None => Material::Flat(self.skin),
        };
        let triangles = model.welded_triangles(positions);
        let mut meshes = vec![Mesh {
            positions,
            triangles: &triangles,
            material: face_material,
            shading: Shading::Lit,
        }];
        self.push_eyes(&mut meshes);
        for part in interior {
            let (colour, shading) = match part.kind {
                InteriorKind::Bag => (BAG_COLOUR, Shading::Unlit),
                InteriorKind::Teeth => (TEETH_COLOUR, Shading::Lit),
                InteriorKind::Tongue => (TONGUE_COLOUR, Shading::Lit),
            };
            meshes.push(Mesh {
                positions: &part.positions,
                triangles: &part.triangles,
                material: Material::Flat(colour),
                shading,
            });
        }
        render(&meshes, camera, settings)
    }

    /// Appends both eyeballs, textured and lit.
    fn push_eyes<'m>(&'m self, meshes: &mut Vec<Mesh<'m>>) {
        for eye in &self.eyes {
            meshes.push(Mesh {
                positions: &eye.positions,
                triangles: &eye.triangles,
                material: Material::Textured {
                    texture: &self.eye_texture,
                    uvs: &eye.uvs,
                },
                shading: Shading::Lit,
            });
        }
    }
}

/// Renders one face frame: [`FaceScene::new`] then [`FaceScene::render`]. For many frames
/// of the same model build the [`FaceScene`] once instead.
///
/// # Errors
/// As [`FaceScene::render`].
pub fn render_face(
    model: &FaceModel,
    positions: &[Vector3<f64>],
    texture: Option<&RgbImage>,
    style: &FaceStyle,
    camera: &Camera,
    settings: &RenderSettings,
) -> Result<Frame> {
    FaceScene::new(model, style).render(positions, texture, camera, settings)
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::{ModelPoint, PixelPoint};
    use crate::model::{Eye, FaceModel, Region, MODEL_FORMAT, MODEL_VERSION};
    use crate::render::shapes::{cube, plane, uv_sphere};
    use std::collections::BTreeMap;

    /// A checkerboard with a red patch at the texture's top-left, so a flipped or mirrored
    /// mapping shows in the golden.
    fn checker() -> RgbImage {
        RgbImage::from_fn(64, 32, |x, y| {
            if x < 8 && y < 8 {
                image::Rgb([220, 30, 30])
            } else if (x / 8 + y / 8) % 2 == 0 {
                image::Rgb([230, 230, 230])
            } else {
                image::Rgb([40, 70, 160])
            }
        })
    }

    #[test]
    fn the_textured_sphere_matches_its_golden() {
        let ball = uv_sphere(Vector3::new(0.0, 0.0, 0.0), 30.0, 24, 32);
        let tex = checker();
        let mesh = Mesh {
            positions: &ball.positions,
            triangles: &ball.triangles,
            material: Material::Textured {
                texture: &tex,
                uvs: &ball.uvs,
            },
            shading: Shading::Lit,
        };
        let cam = three_quarter_camera(&ball.positions, Side::Right, 160, 160).unwrap();
        let frame = render(&[mesh], &cam, &RenderSettings::default()).unwrap();
        assert_matches_golden("textured_sphere", &frame.color, GoldenTolerance::default());
    }

    #[test]
    fn the_lit_cube_matches_its_golden() {
        let block = cube(Vector3::new(0.0, 0.0, 0.0), 40.0);
        let mesh = Mesh {
            positions: &block.positions,
            triangles: &block.triangles,
            material: Material::Flat([230, 150, 60]),
            shading: Shading::Lit,
        };
        let cam = Camera::new(
            160,
            160,
            Orientation::new(30.0, 25.0, 0.0),
            ModelPoint::default(),
            PixelPoint::new(80.0, 80.0),
            Projection::Perspective {
                focal: 400.0,
                distance: 200.0,
            },
        );
        let frame = render(&[mesh], &cam, &RenderSettings::default()).unwrap();
        // Three faces visible with three different shades.
        let shades: Vec<u8> = [(80, 40), (55, 100), (110, 100)]
            .iter()
            .map(|&(x, y)| frame.color.get_pixel(x, y).0[0])
            .collect();
        assert!(
            shades[0] != shades[1] && shades[1] != shades[2],
            "{shades:?}"
        );
        assert_matches_golden("lit_cube", &frame.color, GoldenTolerance::default());
    }

    #[test]
    fn the_eyeball_matches_its_golden_with_the_pupil_at_the_front_pole() {
        let eye = Eye {
            centre: ModelPoint::new(0.0, 0.0, 0.0),
            radius: 12.0,
        };
        let mesh = eyeball_mesh(&eye);
        let tex = eye_texture(256, FaceStyle::default().iris);
        let m = Mesh {
            positions: &mesh.positions,
            triangles: &mesh.triangles,
            material: Material::Textured {
                texture: &tex,
                uvs: &mesh.uvs,
            },
            shading: Shading::Lit,
        };
        let cam = Camera::new(
            128,
            128,
            Orientation::new(-20.0, 10.0, 0.0),
            ModelPoint::default(),
            PixelPoint::new(64.0, 64.0),
            Projection::Orthographic { scale: 4.5 },
        );
        let frame = render(&[m], &cam, &RenderSettings::default()).unwrap();
        let pupil = cam.project(&mesh.positions[0]).pixel;
        let p = frame
            .color
            .get_pixel(pupil.x.floor() as u32, pupil.y.floor() as u32);
        assert!(p.0.iter().all(|&c| c < 30), "pupil {p:?}");
        assert_matches_golden("eyeball", &frame.color, GoldenTolerance::default());
    }

    /// A stand-in face model: a gently curved sheet with two eyes just behind it poking
    /// through two holes (no generic model is needed to test the renderer).
    fn stub_face() -> FaceModel {
        let mut sheet = plane([-60.0, 60.0], [-80.0, 80.0], 0.0, 12, 16);
        for p in &mut sheet.positions {
            p.z = 60.0 - p.x * p.x / 120.0 - p.y * p.y / 300.0;
        }
        let eye_centres = [
            Vector3::new(30.0, 20.0, 45.0),
            Vector3::new(-30.0, 20.0, 45.0),
        ];
        // Drop the triangles over the eyes: the eye openings.
        let triangles: Vec<[u32; 3]> = sheet
            .triangles
            .iter()
            .copied()
            .filter(|t| {
                let c: Vector3<f64> = t
                    .iter()
                    .map(|&i| sheet.positions[i as usize])
                    .sum::<Vector3<f64>>()
                    / 3.0;
                eye_centres
                    .iter()
                    .all(|e| (c.x - e.x).hypot(c.y - e.y) > 12.0)
            })
            .collect();
        let n = sheet.positions.len();
        let mut eyes = BTreeMap::new();
        for (side, c) in Side::ALL.iter().zip(eye_centres) {
            eyes.insert(
                *side,
                Eye {
                    centre: ModelPoint(c),
                    radius: 12.0,
                },
            );
        }
        FaceModel {
            format: MODEL_FORMAT.into(),
            version: MODEL_VERSION,
            vertices: sheet.positions.iter().map(|&p| ModelPoint(p)).collect(),
            triangles,
            uvs: sheet.uvs.clone(),
            mirror: (0..n as u32).collect(),
            regions: vec![Region::Other; n],
            muscles: Vec::new(),
            eyes,
            landmarks: BTreeMap::new(),
            rig: Default::default(),
        }
    }

    #[test]
    fn a_face_renders_with_skin_and_both_pupils_where_they_project() {
        let model = stub_face();
        let positions = model.positions();
        let cam = preset_camera(&positions, ViewPreset::Front, 120, 160).unwrap();
        let style = FaceStyle::default();
        let frame = render_face(
            &model,
            &positions,
            None,
            &style,
            &cam,
            &RenderSettings::default(),
        )
        .unwrap();
        for eye in model.eyes.values() {
            let front_pole = eye.centre.0 + Vector3::new(0.0, 0.0, eye.radius);
            let q = cam.project(&front_pole).pixel;
            let p = frame.color.get_pixel(q.x as u32, q.y as u32);
            assert!(p.0.iter().all(|&c| c < 40), "pupil {p:?} at {q:?}");
            assert!(raster::is_visible(&frame, &cam, &front_pole, 0.5));
        }
        // Below the eyes: lit skin, reddish, not grey background.
        let cheek = cam.project(&Vector3::new(0.0, -30.0, 57.0)).pixel;
        let p = frame.color.get_pixel(cheek.x as u32, cheek.y as u32).0;
        assert!(p[0] > p[2] + 30, "skin {p:?}");
        assert_matches_golden("face_stub", &frame.color, GoldenTolerance::default());
        let short = &positions[..10];
        let err = render_face(
            &model,
            short,
            None,
            &style,
            &cam,
            &RenderSettings::default(),
        )
        .unwrap_err()
        .to_string();
        assert!(err.contains("10 positions"), "{err}");
    }
}
