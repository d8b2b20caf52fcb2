//! `facefit synth`: seeded synthetic photo pairs of many different people, each with exact
//! ground truth.
//!
//! A subject is made in five independent seeded draws ([`rng::Stream`]): an identity (a
//! smooth anthropometric deformation of the generic model, [`identity`]) and in the hard
//! preset sometimes a mild expression (Waters' muscles, [`crate::anim::muscle::deform`]); an
//! appearance (skin, lips, brows, irises, hair, background, light, [`appearance`]); the
//! front and side cameras and the photos' flaws ([`shot`]). The face is drawn by facefit's
//! own rasterizer together with the eyeballs, [`head`]'s surfaces around the mask (one
//! smooth braincase, a forward-leaning neck and the throat; hair- or skin-coloured, the
//! hair standing off the scalp), its modelled ears and the skin skirt that blends the
//! mask's edge into them, so the photos show a head rather than a mask.
//!
//! Why the truth is exact: the rasterizer projects every vertex with the same
//! [`Camera::project`] that places the truth points, the cameras are stored in
//! `truth.json` as their rotation matrices (serde_json's float round trip keeps every
//! bit), and a point is marked hidden exactly when the rendered z-buffer covers it
//! ([`crate::render::is_visible`]) or when it is on the profile's far side or one of the
//! points [`crate::landmarks::scheme::visible_in`] rules out, or when the hair fringe is painted
//! over it ([`appearance::TexturePlan::under_fringe`]). Every subject's streams depend only on
//! `(seed, index)`, so a subject is the same byte for byte whatever `--count` is and on any
//! number of threads.

pub mod appearance;
mod assemble;
pub mod extras;
pub mod head;
pub mod identity;
mod output;
pub mod rng;
pub mod shot;
pub mod visibility;

use assemble::subject;
pub use assemble::{fill_for, light_for};
pub(crate) use assemble::{mix_colour, tint};
pub use output::{
    contact_sheet, thumbnails, truth_visible, write_set, write_subject, CONTACT_SHEET_FILE,
    SHEET_COLUMNS, THUMB_HEIGHT, TRUTH_FILE,
};
use output::{encode, truth_file};

use crate::anim::expression::{ExpressionSet, SIX_EXPRESSIONS};
use crate::anim::muscle::{deform, Contractions};
use crate::error::{Error, Result};
use crate::geometry::{Facing, PixelPoint, View};
use crate::landmarks::file::{
    sha256_hex, LandmarkFile, Observation, PointObservations, Source, ViewInfo, Views,
};
use crate::landmarks::scheme::LandmarkId;
use crate::model::eyeball::{eye_texture, eyeball_mesh};
use crate::model::FaceModel;
use crate::render::camera::Camera;
use crate::render::raster::{
    render_reusing, Background, DirectionalLight, Frame, LightFrame, Lighting, Material, Mesh,
    RenderSettings, Shading,
};
use appearance::{backdrop_image_into, Appearance, AppearanceRanges, Backdrop, TexturePlan};
use identity::{place_pupils, Identity};
use image::RgbImage;
use nalgebra::Vector3;
use rayon::prelude::*;
use rng::{Rng, Stream};
use serde::Serialize;
use serde_json::json;
use shot::{
    optical_low_pass_into, sample_camera, sample_facing, CameraRanges, EffectRanges, Effects,
};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::Mutex;

/// The `generator` tag in truth.json's `synth` block; bump when the same seed would give
/// different people or photos.
pub const GENERATOR: &str = "facefit-synth/9";

/// How demanding the photos are.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Preset {
    /// The paper's setting: orthographic front and left profile, even light, no flaws.
    Clean,
    /// Real-photo deviations: small head rotations, long-lens perspective, either facing,
    /// harsh light, expressions, noise, blur, JPEG.
    Hard,
}

impl Preset {
    /// The lower-case name used on the command line and in truth.json.
    pub fn name(self) -> &'static str {
        match self {
            Preset::Clean => "clean",
            Preset::Hard => "hard",
        }
    }
}

/// How the photos are encoded.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum PhotoFormat {
    /// Lossless PNG (`front.png`).
    Png,
    /// JPEG (`front.jpg`).
    Jpg,
}

impl PhotoFormat {
    /// The file extension.
    pub fn extension(self) -> &'static str {
        match self {
            PhotoFormat::Png => "png",
            PhotoFormat::Jpg => "jpg",
        }
    }
}

/// Every tunable of the generator.
#[derive(Clone, Debug, PartialEq)]
pub struct SynthConfig {
    /// The preset the ranges below came from (recorded in truth.json).
    pub preset: Preset,
    /// Photo width, pixels.
    pub width: u32,
    /// Photo height, pixels.
    pub height: u32,
    /// Encoding of the photos.
    pub format: PhotoFormat,
    /// Side of the face texture atlas, texels.
    pub texture_size: u32,
    /// Side of the eye texture, texels.
    pub eye_texture_size: u32,
    /// Rasterizer supersampling per axis.
    pub supersample: u32,
    /// The lens's anti-aliasing blur applied to each render.
    pub low_pass: LowPass,
    /// Probability that a subject shows an expression.
    pub expression_probability: f64,
    /// Range of the expression's strength (1 = the library's full expression).
    pub expression_strength: [f64; 2],
    /// Appearance ranges.
    pub appearance: AppearanceRanges,
    /// Camera ranges.
    pub cameras: CameraRanges,
    /// Photo flaw ranges.
    pub effects: EffectRanges,
    /// How often ponytails and clothes appear.
    pub extras: extras::ExtrasRanges,
}

/// Default photo size: the bundled sample's 800 x 1000 portrait.
pub const DEFAULT_SIZE: (u32, u32) = (800, 1000);
/// Default face atlas: 512 texels over the atlas's ~250 mm is 2 texels per mm, as fine as
/// the skin needs at portrait scale (~3 px/mm) once bilinear filtering smooths it.
pub const DEFAULT_TEXTURE_SIZE: u32 = 512;
/// Default eye texture: an iris is at most ~60 px across in these photos.
pub const DEFAULT_EYE_TEXTURE_SIZE: u32 = 128;

impl Default for SynthConfig {
    /// The clean preset at 800 x 1000, PNG.
    fn default() -> Self {
        SynthConfig::preset(Preset::Clean)
    }
}

impl SynthConfig {
    /// The settings of `preset` at the default size and format.
    pub fn preset(preset: Preset) -> SynthConfig {
        let hard = preset == Preset::Hard;
        SynthConfig {
            preset,
            width: DEFAULT_SIZE.0,
            height: DEFAULT_SIZE.1,
            format: PhotoFormat::Png,
            texture_size: DEFAULT_TEXTURE_SIZE,
            eye_texture_size: DEFAULT_EYE_TEXTURE_SIZE,
            // One sample per pixel and a camera's optical low-pass filter instead of 2 x 2
            // supersampling: a quarter of the rasterizer's work, and silhouettes as soft
            // as a real sensor's (see [`LowPass`]).
            supersample: 1,
            low_pass: LowPass::Binomial,
            // A third of hard subjects pull a face, at 20% to 60% of the library's
            // expressions (full expressions are caricatures on a photo).
            expression_probability: if hard { 0.3 } else { 0.0 },
            expression_strength: [0.2, 0.6],
            appearance: if hard {
                AppearanceRanges::hard()
            } else {
                AppearanceRanges::default()
            },
            cameras: if hard {
                CameraRanges::hard()
            } else {
                CameraRanges::default()
            },
            effects: if hard {
                EffectRanges::hard()
            } else {
                EffectRanges::default()
            },
            extras: if hard {
                extras::ExtrasRanges::hard()
            } else {
                extras::ExtrasRanges::default()
            },
        }
    }

    /// Checks the sizes before any work.
    ///
    /// # Errors
    /// [`Error::Setting`] naming the bad value.
    pub fn validate(&self) -> Result<()> {
        if !(MIN_PHOTO_SIDE..=MAX_PHOTO_SIDE).contains(&self.width)
            || !(MIN_PHOTO_SIDE..=MAX_PHOTO_SIDE).contains(&self.height)
        {
            return Err(Error::Setting(format!(
                "photo size {}x{} is outside {MIN_PHOTO_SIDE}..={MAX_PHOTO_SIDE} per side",
                self.width, self.height
            )));
        }
        if !(16..=4096).contains(&self.texture_size) {
            return Err(Error::Setting(format!(
                "texture size {} is outside 16..=4096",
                self.texture_size
            )));
        }
        Ok(())
    }
}

/// The anti-aliasing of the photos: what the optical low-pass filter in front of a
/// camera's sensor does (it spreads each point over about a pixel so that edges do not
/// alias).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum LowPass {
    /// The render as rasterized (anti-aliased only by supersampling).
    Off,
    /// A 3 x 3 binomial blur ([1, 2, 1] / 4 along each axis, sigma ~0.7 px): with one
    /// sample per pixel, stair-stepped silhouettes become the soft edges of a photo.
    Binomial,
}

/// Smallest photo side accepted, pixels: below this a face has no features left.
pub const MIN_PHOTO_SIDE: u32 = 64;
/// Largest photo side accepted, pixels (a 64-megapixel photo's long side is ~9000).
pub const MAX_PHOTO_SIDE: u32 = 8192;

/// A subject's id in a set: `s0000`, `s0001`, ...
pub fn subject_id(index: u64) -> String {
    format!("s{index:04}")
}

/// One rendered photo.
pub struct SynthPhoto {
    /// Which view.
    pub view: View,
    /// Its exact camera.
    pub camera: Camera,
    /// The render before the camera's flaws, with its z-buffer.
    pub frame: Frame,
    /// The encoded file's bytes.
    pub bytes: Vec<u8>,
    /// The file name (`front.png`, ...).
    pub file_name: String,
}

/// One synthetic subject: photos and truth.
pub struct SynthSubject {
    /// The subject id.
    pub id: String,
    /// Front then side.
    pub photos: [SynthPhoto; 2],
    /// The truth file (a landmark file with `mesh`, `cameras` and `synth` extras).
    pub truth: LandmarkFile,
    /// The exact facemask vertices, mm (the truth file's `mesh`).
    pub mesh: Vec<Vector3<f64>>,
    /// The person's model (identity applied, neutral), for tests and the fitter.
    pub model: FaceModel,
}

/// The expression a subject shows.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ExpressionChoice {
    /// Library name.
    pub name: String,
    /// Fraction of the library's contractions.
    pub strength: f64,
}

/// Makes subject `index` of the set made with `seed` (a [`Synthesiser`] made and used
/// once; sets reuse one).
///
/// # Errors
/// [`Error::Setting`] for an unusable configuration; rendering or encoding failures.
pub fn synthesise(
    generic: &FaceModel,
    library: &ExpressionSet,
    config: &SynthConfig,
    seed: u64,
    index: u64,
) -> Result<SynthSubject> {
    Synthesiser::new(generic, library, config)?.subject(seed, index)
}

/// What every subject of a set shares, prepared once: the generic model, the expression
/// library, the settings and the person-independent half of the face texture.
pub struct Synthesiser<'a> {
    generic: &'a FaceModel,
    library: &'a ExpressionSet,
    config: SynthConfig,
    plan: TexturePlan,
    /// The mask's outer border ([`head::outer_border`]), where the skin skirt starts.
    border: Vec<(u32, u32)>,
    /// Big buffers of finished subjects ([`Synthesiser::recycle`]) for the next ones.
    spares: Spares,
}

/// Frames and photo buffers handed back by [`Synthesiser::recycle`], taken by the next
/// subjects: reused memory costs no page faults (fresh, a tenth of a subject's time).
/// Shared by the set's worker threads under a lock held only to push or pop.
#[derive(Default)]
struct Spares {
    frames: Mutex<Vec<Frame>>,
    images: Mutex<Vec<Vec<u8>>>,
    /// Encoded photos' buffers.
    bytes: Mutex<Vec<Vec<u8>>>,
    /// Face textures' and backdrops' pixels.
    textures: Mutex<Vec<Vec<u8>>>,
    backdrops: Mutex<Vec<Vec<u8>>>,
}

/// Most spare frames (and photo buffers) kept: two views for each of up to eight
/// subjects in flight at once; more would only hold memory.
const MAX_SPARES: usize = 16;

impl Spares {
    fn frame(&self) -> Frame {
        let spare = self.frames.lock().ok().and_then(|mut f| f.pop());
        spare.unwrap_or_else(Frame::empty)
    }

    fn image(&self) -> Vec<u8> {
        let spare = self.images.lock().ok().and_then(|mut f| f.pop());
        spare.unwrap_or_default()
    }

    fn bytes(&self) -> Vec<u8> {
        Spares::take(&self.bytes)
    }

    /// A buffer from `pool`, or a new empty one.
    fn take(pool: &Mutex<Vec<Vec<u8>>>) -> Vec<u8> {
        let spare = pool.lock().ok().and_then(|mut f| f.pop());
        spare.unwrap_or_default()
    }

    /// Keeps `item` in `pool` unless the pool is full (or its lock poisoned: a pool is
    /// only an optimisation).
    fn keep<T>(pool: &Mutex<Vec<T>>, item: T) {
        if let Ok(mut p) = pool.lock() {
            if p.len() < MAX_SPARES {
                p.push(item);
            }
        }
    }
}

impl<'a> Synthesiser<'a> {
    /// Checks `config` and prepares the set's shared work.
    ///
    /// # Errors
    /// [`Error::Setting`] for an unusable configuration.
    pub fn new(
        generic: &'a FaceModel,
        library: &'a ExpressionSet,
        config: &SynthConfig,
    ) -> Result<Synthesiser<'a>> {
        config.validate()?;
        Ok(Synthesiser {
            generic,
            library,
            config: config.clone(),
            plan: TexturePlan::new(generic, config.texture_size),
            border: head::outer_border(&generic.triangles),
            spares: Spares::default(),
        })
    }

    /// Hands a finished subject's frames and photo bytes back so the next subjects render
    /// and encode into their memory: the results are the same, only the page faults of
    /// fresh memory are saved.
    pub fn recycle(&self, subject: SynthSubject) {
        for photo in subject.photos {
            Spares::keep(&self.spares.frames, photo.frame);
            Spares::keep(&self.spares.bytes, photo.bytes);
        }
    }

    /// Makes subject `index` of the set made with `seed`.
    ///
    /// # Errors
    /// Rendering or encoding failures.
    pub fn subject(&self, seed: u64, index: u64) -> Result<SynthSubject> {
        subject(self, seed, index)
    }
}

#[cfg(test)]
mod tests;
