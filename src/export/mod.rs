//! Export of a face model for other tools: glTF 2.0 binary (`face.glb`, [`gltf`]) and
//! Wavefront OBJ with its material library and textures (`face.obj`, [`obj`]).
//!
//! Both formats get the same geometry: the facemask with smooth area-weighted normals and
//! the model's texture coordinates, and the two eyeballs as separate objects. glTF also
//! carries the animation: one morph target per muscle at unit contraction and one per
//! expression, each computed exactly with [`crate::anim::muscle::deform`]. Waters' muscles
//! compose non-linearly (each acts on the positions the previous ones produced), so a
//! weighted sum of muscle targets only approximates an expression; that is why every
//! expression gets its own exact target, and why the animations drive those.
//!
//! The shared pieces live here so that other stages can reuse them: [`morph_targets`],
//! [`smooth_normals`] and the export's input and settings; [`bake`] fits the weights of
//! morph targets that reproduce a posed face, for tracks a player must blend linearly.

pub mod bake;
pub mod gltf;
pub mod obj;
pub mod targets;
#[cfg(any(test, feature = "test-support"))]
pub mod testing;

pub use gltf::{glb_bytes, glb_bytes_with, write_glb, write_glb_with};
pub use obj::{write_obj_bundle, write_obj_bundle_with};
pub use targets::{Target, TargetKind, Targets};

use crate::anim::expression::{ExpressionSet, SIX_EXPRESSIONS};
use crate::anim::muscle::Contractions;
use crate::anim::speech::visemes::VisemeSet;
use crate::error::{Error, Result};
use crate::geometry::Side;
use crate::model::{Eye, FaceModel};
pub use bake::PoseTrack;
use image::RgbImage;
use nalgebra::Vector3;

/// The expression that is the rest pose; it gets no morph target or animation.
pub const NEUTRAL: &str = "neutral";

/// How glTF players interpolate the expression animations' weights between keyframes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Interpolation {
    /// glTF `LINEAR`: straight ramps between keyframes, understood by every player.
    #[default]
    Linear,
    /// glTF `CUBICSPLINE` with zero tangents, which is exactly the smoothstep easing that
    /// [`crate::anim::expression::Sequence`] uses, so a player shows the same timing as
    /// `facefit animate`.
    SmoothStep,
}

/// Settings of the export.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ExportConfig {
    /// Side of the square procedural eye texture, pixels.
    pub eye_texture_size: u32,
    /// PBR roughness of the skin.
    pub skin_roughness: f64,
    /// PBR roughness of the eyeballs.
    pub eye_roughness: f64,
    /// Interpolation of the expression animations.
    pub interpolation: Interpolation,
    /// Frame rate handed to [`crate::anim::expression::Sequence::for_expression`], whose
    /// keyframe times the animations use; glTF itself is frame-rate free.
    pub fps: f64,
}

/// Eye texture side: 256 px puts ~5 texels across a 4 mm pupil's radius, plenty for a
/// 24 mm eyeball seen at portrait scale, and keeps the file small.
const DEFAULT_EYE_TEXTURE_SIZE: u32 = 256;
/// Skin is a dielectric with a broad, soft highlight; 0.6 is the usual starting value of
/// physically based skin shaders.
const DEFAULT_SKIN_ROUGHNESS: f64 = 0.6;
/// The cornea is wet and glossy.
const DEFAULT_EYE_ROUGHNESS: f64 = 0.15;
/// The frame rate `facefit animate` renders at by default.
const DEFAULT_FPS: f64 = 25.0;

impl Default for ExportConfig {
    /// A 256 px eye texture, skin roughness 0.6, eye roughness 0.15, linear
    /// interpolation, the 25 fps schedule of `facefit animate`.
    fn default() -> Self {
        Self {
            eye_texture_size: DEFAULT_EYE_TEXTURE_SIZE,
            skin_roughness: DEFAULT_SKIN_ROUGHNESS,
            eye_roughness: DEFAULT_EYE_ROUGHNESS,
            interpolation: Interpolation::default(),
            fps: DEFAULT_FPS,
        }
    }
}

/// Everything an export needs.
#[derive(Clone, Copy, Debug)]
pub struct ExportInput<'a> {
    /// The (customized) face model, millimetres.
    pub model: &'a FaceModel,
    /// The face texture, addressed by the model's uvs (origin top-left).
    pub texture: &'a RgbImage,
    /// The expressions; each one except [`NEUTRAL`] becomes a morph target and an
    /// animation. Contractions of muscles the model lacks are ignored, as
    /// [`crate::anim::muscle::deform`] does.
    pub expressions: &'a ExpressionSet,
    /// Iris colour of the procedural eye texture, sRGB.
    pub iris: [u8; 3],
    /// The visemes whose targets (with the jaw's, the lips' and the blink's) a model with
    /// a speech rig gets; `None` leaves the rig out of the targets.
    pub visemes: Option<&'a VisemeSet>,
    /// A pose track (speech) baked into one more animation, named after it.
    pub track: Option<&'a PoseTrack>,
}

impl<'a> ExportInput<'a> {
    /// An input from its parts.
    pub fn new(
        model: &'a FaceModel,
        texture: &'a RgbImage,
        expressions: &'a ExpressionSet,
        iris: [u8; 3],
    ) -> Self {
        Self {
            model,
            texture,
            expressions,
            iris,
            visemes: None,
            track: None,
        }
    }

    /// The same input with the speech rig's targets from `visemes`.
    pub fn with_visemes(self, visemes: &'a VisemeSet) -> Self {
        Self {
            visemes: Some(visemes),
            ..self
        }
    }

    /// The same input with `track` baked into an animation.
    pub fn with_track(self, track: &'a PoseTrack) -> Self {
        Self {
            track: Some(track),
            ..self
        }
    }

    /// Checks what the writers index into, so that a broken model is an error, not a
    /// panic.
    ///
    /// # Errors
    /// [`Error::Invalid`] (path `model`) naming the first triangle or array at fault, or
    /// [`Error::Setting`] for an empty texture.
    pub fn check(&self) -> Result<()> {
        let m = self.model;
        let n = m.vertices.len();
        let bad = |msg: String| Err(Error::invalid("model", msg));
        if m.triangles.is_empty() {
            return bad(format!("{n} vertices but no triangles to export"));
        }
        if m.uvs.len() != n {
            return bad(format!("{n} vertices but {} uvs", m.uvs.len()));
        }
        if let Some(i) = m
            .vertices
            .iter()
            .position(|v| !v.0.iter().all(|c| c.is_finite()))
        {
            return bad(format!("vertex {i} has a non-finite coordinate"));
        }
        if let Some(t) = m
            .triangles
            .iter()
            .position(|t| t.iter().any(|&i| i as usize >= n))
        {
            return bad(format!(
                "triangle {t} {:?} refers to a vertex beyond {n}",
                m.triangles[t]
            ));
        }
        for (side, eye) in &m.eyes {
            if !(eye.radius.is_finite() && eye.radius > 0.0) {
                return bad(format!("{} eye has radius {}", side.name(), eye.radius));
            }
        }
        if self.texture.width() == 0 || self.texture.height() == 0 {
            return Err(Error::Setting("the face texture is empty (0 px)".into()));
        }
        Ok(())
    }
}

impl ExportConfig {
    /// Checks that every setting is usable.
    ///
    /// # Errors
    /// [`Error::Setting`] naming the setting and its value.
    pub fn check(&self) -> Result<()> {
        if self.eye_texture_size == 0 {
            return Err(Error::Setting("export eye_texture_size is 0 px".into()));
        }
        if !(self.fps.is_finite() && self.fps > 0.0) {
            return Err(Error::Setting(format!(
                "export fps {} is not > 0",
                self.fps
            )));
        }
        for (name, r) in [
            ("skin_roughness", self.skin_roughness),
            ("eye_roughness", self.eye_roughness),
        ] {
            if !(0.0..=1.0).contains(&r) {
                return Err(Error::Setting(format!(
                    "export {name} {r} is not in [0, 1]"
                )));
            }
        }
        Ok(())
    }
}

/// The expressions that become targets and animations, in export order: those of
/// [`SIX_EXPRESSIONS`] present in the set, in that order, then any others alphabetically;
/// never [`NEUTRAL`].
pub fn expression_order(expressions: &ExpressionSet) -> Vec<(&str, &Contractions)> {
    let mut out: Vec<(&str, &Contractions)> = SIX_EXPRESSIONS
        .iter()
        .filter_map(|&name| expressions.expressions.get_key_value(name))
        .map(|(k, v)| (k.as_str(), v))
        .collect();
    // BTreeMap iteration is alphabetical.
    for (name, c) in &expressions.expressions {
        if name != NEUTRAL && !SIX_EXPRESSIONS.contains(&name.as_str()) {
            out.push((name.as_str(), c));
        }
    }
    out
}

/// The muscle and expression morph targets as (name, per-vertex displacement from the
/// neutral face, mm): one per muscle in model order at unit contraction, then one per
/// expression in [`expression_order`], each computed exactly ([`Targets`] has the rig's too).
pub fn morph_targets(
    model: &FaceModel,
    expressions: &ExpressionSet,
) -> Vec<(String, Vec<Vector3<f64>>)> {
    Targets::of(model, expressions, None)
        .targets
        .into_iter()
        .map(|t| (t.name, t.face))
        .collect()
}

pub use crate::model::{smooth_normals, FALLBACK_NORMAL};

/// The model's eyes in a fixed order (left, then right) with their node / object names.
pub(crate) fn named_eyes(model: &FaceModel) -> Vec<(&'static str, Eye)> {
    Side::ALL
        .into_iter()
        .filter_map(|side| {
            model.eyes.get(&side).map(|e| {
                let name = match side {
                    Side::Left => "left_eye",
                    Side::Right => "right_eye",
                };
                (name, *e)
            })
        })
        .collect()
}

/// PNG encoding of an RGB image, deterministic (fixed encoder settings).
///
/// # Errors
/// [`Error::Image`] naming `name` when the encoder fails.
pub(crate) fn png_bytes(image: &RgbImage, name: &str) -> Result<Vec<u8>> {
    use image::ImageEncoder;
    let mut bytes = Vec::new();
    image::codecs::png::PngEncoder::new(&mut bytes)
        .write_image(
            image.as_raw(),
            image.width(),
            image.height(),
            image::ExtendedColorType::Rgb8,
        )
        .map_err(|e| Error::Image {
            path: name.into(),
            message: format!("cannot encode PNG: {e}"),
        })?;
    Ok(bytes)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::anim::expression::ExpressionSet;

    #[test]
    fn muscle_targets_come_first_then_the_six_expressions_in_order_then_others_alphabetically() {
        let model = testing::curved_patch_model();
        let mut set = ExpressionSet::bundled().unwrap();
        set.expressions.insert("zany".into(), Contractions::new());
        set.expressions.insert("awe".into(), Contractions::new());
        let names: Vec<String> = morph_targets(&model, &set)
            .into_iter()
            .map(|(n, _)| n)
            .collect();
        let mut expected = vec![
            "left.zygomatic_major".to_string(),
            "right.zygomatic_major".to_string(),
        ];
        expected.extend(SIX_EXPRESSIONS.iter().map(|s| s.to_string()));
        expected.extend(["awe".to_string(), "zany".to_string()]);
        assert_eq!(names, expected);
    }

    #[test]
    fn a_muscle_target_is_exactly_that_muscle_s_displacement_at_unit_contraction() {
        let model = testing::curved_patch_model();
        let set = testing::patch_expressions();
        let targets = morph_targets(&model, &set);
        let mut moved = model.positions();
        crate::anim::muscle::apply_muscle(&model.muscles[0], 1.0, &mut moved);
        let (name, delta) = &targets[0];
        assert_eq!(name, &model.muscles[0].name);
        let mut largest = 0.0f64;
        for ((d, m), p) in delta.iter().zip(&moved).zip(model.positions()) {
            assert!((d - (m - p)).norm() < 1e-9);
            largest = largest.max(d.norm());
        }
        assert!(
            largest > 0.5,
            "the fixture muscle moves the skin: {largest} mm"
        );
    }

    #[test]
    fn an_expression_target_added_to_the_base_gives_the_deformed_face() {
        let model = testing::curved_patch_model();
        let set = testing::patch_expressions();
        let targets = morph_targets(&model, &set);
        let (name, delta) = &targets[model.muscles.len()];
        assert_eq!(name, "happiness");
        let deformed = crate::anim::muscle::deform(&model, &set.expressions["happiness"]);
        for ((d, p), q) in delta.iter().zip(model.positions()).zip(&deformed) {
            // One rounding of the subtraction and one of the addition, at ~100 mm.
            assert!((p + d - q).norm() < 1e-12, "{}", (p + d - q).norm());
        }
    }

    #[test]
    fn smooth_normals_of_a_flat_sheet_point_along_its_face() {
        let p = [
            Vector3::new(0.0, 0.0, 0.0),
            Vector3::new(1.0, 0.0, 0.0),
            Vector3::new(1.0, 1.0, 0.0),
            Vector3::new(0.0, 1.0, 0.0),
            Vector3::new(5.0, 5.0, 5.0),
        ];
        let n = smooth_normals(&p, &[[0, 1, 2], [0, 2, 3]]);
        for v in &n[..4] {
            assert!((v - Vector3::new(0.0, 0.0, 1.0)).norm() < 1e-12);
        }
        assert_eq!(n[4], FALLBACK_NORMAL, "an unused vertex gets the fallback");
    }

    #[test]
    fn smooth_normals_weigh_triangles_by_area() {
        // A big triangle in z = 0 and a small one in x = 0 sharing vertex 0.
        let p = [
            Vector3::new(0.0, 0.0, 0.0),
            Vector3::new(10.0, 0.0, 0.0),
            Vector3::new(0.0, 10.0, 0.0),
            Vector3::new(0.0, 1.0, 0.0),
            Vector3::new(0.0, 0.0, 1.0),
        ];
        let n = smooth_normals(&p, &[[0, 1, 2], [0, 3, 4]]);
        // Cross products: (0, 0, 100) and (1, 0, 0).
        let expected = Vector3::new(1.0, 0.0, 100.0).normalize();
        assert!((n[0] - expected).norm() < 1e-12);
    }

    #[test]
    fn an_out_of_range_setting_is_refused_naming_it() {
        let bad = ExportConfig {
            skin_roughness: 1.5,
            ..ExportConfig::default()
        };
        let err = bad.check().unwrap_err().to_string();
        assert!(err.contains("skin_roughness 1.5"), "{err}");
        let zero = ExportConfig {
            eye_texture_size: 0,
            ..ExportConfig::default()
        };
        assert!(zero.check().is_err());
        assert!(ExportConfig::default().check().is_ok());
    }

    #[test]
    fn a_triangle_beyond_the_vertices_is_refused_naming_it() {
        let mut model = testing::curved_patch_model();
        model.triangles[3] = [0, 1, 9999];
        let tex = testing::patch_texture();
        let set = testing::patch_expressions();
        let err = ExportInput::new(&model, &tex, &set, [80, 60, 40])
            .check()
            .unwrap_err()
            .to_string();
        assert!(err.contains("triangle 3"), "{err}");
    }
}
