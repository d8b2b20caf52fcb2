//! `facefit synth`: seeded synthetic photo pairs of many different people, each with exact
//! ground truth.
//!
//! A subject is made in five independent seeded draws ([`rng::Stream`]): an identity (a
//! smooth anthropometric deformation of the generic model, [`identity`]) and in the hard
//! preset sometimes a mild expression (Waters' muscles, [`crate::muscle::deform`]); an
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
//! points [`crate::subject::visible_in`] rules out, or when the hair fringe is painted
//! over it ([`appearance::TexturePlan::under_fringe`]). Every subject's streams depend only on
//! `(seed, index)`, so a subject is the same byte for byte whatever `--count` is and on any
//! number of threads.

pub mod appearance;
pub mod head;
pub mod identity;
pub mod rng;
pub mod shot;
pub mod visibility;

use crate::error::{Error, Result};
use crate::expression::{ExpressionSet, SIX_EXPRESSIONS};
use crate::geometry::{Facing, PixelPoint, View};
use crate::landmarks::file::{
    sha256_hex, LandmarkFile, Observation, PointObservations, Source, ViewInfo, Views,
};
use crate::landmarks::scheme::LandmarkId;
use crate::model::eyeball::{eye_texture, eyeball_mesh};
use crate::model::FaceModel;
use crate::muscle::{deform, Contractions};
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
pub const GENERATOR: &str = "facefit-synth/8";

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

fn sample_expression(
    rng: &mut Rng,
    config: &SynthConfig,
    library: &ExpressionSet,
) -> Result<Option<(ExpressionChoice, Contractions)>> {
    if !rng.chance(config.expression_probability) {
        return Ok(None);
    }
    let name = SIX_EXPRESSIONS[rng.below(SIX_EXPRESSIONS.len())];
    let [lo, hi] = config.expression_strength;
    let strength = rng.uniform(lo, hi);
    let full = library.get(name)?;
    let contractions = full
        .iter()
        .map(|(k, v)| (k.clone(), v * strength))
        .collect();
    Ok(Some((
        ExpressionChoice {
            name: name.to_owned(),
            strength,
        },
        contractions,
    )))
}

/// The head around the facemask, in the generic model's frame (mm): ellipsoids as
/// (centre, radii). The cranium's front meets the mask's top edge (y 95, z 76) from just
/// behind and stays behind the forehead, the eye openings and the brows; the occiput fills
/// the back of the head down to the nape; the two are one smooth braincase
/// ([`head::Skull`]). A test checks that no head surface covers a landmark in the ideal
/// views.
/// The radii are x, y, z in front of the centre and z behind it: the cranium's front must
/// be long to follow the forehead, its back short for a head length (glabella to
/// opisthocranion) of ~190 mm.
const CRANIUM: head::Ellipsoid = ([0.0, 65.0, -35.0], [74.0, 80.0, 118.0, 64.0]);
const OCCIPUT: head::Ellipsoid = ([0.0, 20.0, -40.0], [68.0, 75.0, 75.0, 58.0]);
/// The braincase's centre (inside both) and the width of the band where cranium and
/// occiput are rounded into each other, mm (wide enough that the meeting reads as one
/// curve at portrait scale; at most a quarter of it, 4 mm, of bulge, which would bury the
/// ears' roots if larger).
const SKULL: head::Skull = head::Skull {
    centre: [0.0, 40.0, -38.0],
    parts: [CRANIUM, OCCIPUT],
    blend_mm: 16.0,
};
/// The neck: ~110 mm wide and ~125 mm deep at mid-height (a ~38 cm circumference), its
/// top far up inside the head so the visible part is nearly a cylinder, leaning forward
/// by [`NECK_TILT`]: its front leaves the throat ~55 mm behind the pogonion, its back
/// meets the occiput at the nape ~20 mm ahead of the head's back.
const NECK: head::Ellipsoid = ([0.0, -200.0, -20.0], [55.0, 260.0, 60.0, 78.0]);
/// The neck's forward lean, mm of depth per mm of height (~9 degrees from the vertical:
/// the cervical spine carries the head ahead of the shoulders; with the ellipsoid's
/// widening downwards the front stays nearly upright and the back slopes to the
/// shoulders). 0.3 drew a swan's neck.
const NECK_TILT: f64 = 0.15;
/// The height about which the neck leans, mm (mid-neck, under the jaw).
const NECK_PIVOT_Y: f64 = -100.0;
/// The throat and the skin under the jaw: fills the profile between the chin and the neck
/// (the facemask stops at the jaw line), just behind the menton, and in the front view
/// only shows below the chin.
const THROAT: head::Ellipsoid = ([0.0, -68.0, 10.0], [36.0, 24.0, 60.0, 40.0]);
/// Every head surface the skirt may land on.
const SURFACES: [head::Surface; 3] = [
    head::Surface::Skull(SKULL),
    head::Surface::Ellipsoid {
        shape: NECK,
        tilt: NECK_TILT,
        pivot_y: NECK_PIVOT_Y,
    },
    head::Surface::ellipsoid(THROAT),
];
/// The neck's colour relative to the face's skin below the jaw (under the chin it is in
/// shadow; the front view's chin outline needs that contrast), reached from full skin
/// over the heights below (generic y, mm: from the jaw's angle to below the menton).
const NECK_SHADE: f64 = 0.85;
const NECK_SHADE_Y: [f64; 2] = [-50.0, -85.0];
/// The ear's colour relative to the skin: a little darker and redder (thin, vascular skin).
const EAR_TINT: [f64; 3] = [0.95, 0.85, 0.85];
/// Rings and segments of each head surface's mesh, in [`SURFACES`]' order: the braincase
/// 32 x 48, a vertex every ~8 mm up the cranium, fine enough for a smooth silhouette and
/// for the hairline's colour to be interpolated across; the neck, seen only between the
/// jaw and the photo's edge and nearly straight there, and the small throat need fewer
/// (their silhouettes stay within a pixel of the finer meshes' at portrait scale).
const SURFACE_RESOLUTION: [(u32, u32); 3] = [(32, 48), (24, 32), (16, 24)];

/// `colour` scaled per channel by `factor`, rounded to 8 bits.
pub(crate) fn tint(colour: [u8; 3], factor: [f64; 3]) -> [u8; 3] {
    [0, 1, 2].map(|k| (f64::from(colour[k]) * factor[k]).round().clamp(0.0, 255.0) as u8)
}

/// The scalp's hairline on the head ellipsoids, generic frame (mm): in front of the ear
/// at the sideburns' lowest point (the face texture's [`appearance::SIDEBURN_Y_MM`]), so
/// the temple and the cheek behind the mask are skin as in a real profile; behind the ear
/// it falls to the nape.
const HAIRLINE_FRONT_Y: f64 = appearance::SIDEBURN_Y_MM;
const HAIRLINE_NAPE_Y: f64 = -40.0;
/// Depth (z) where the hairline starts to fall towards the nape (the ear's back) and how
/// far behind it reaches the nape, mm.
const HAIRLINE_FALL_Z: f64 = -25.0;
const HAIRLINE_FALL_MM: f64 = 35.0;
/// Width of the hairline's soft edge, mm: two vertex spacings or more, or the colour's
/// interpolation over the ellipsoid's triangles draws a sawtooth along the nape's line
/// (seen at 6 mm).
const HAIRLINE_SOFT_MM: f64 = 16.0;

/// How much hair covers the head ellipsoids at `p` (generic frame): 0 skin, 1 hair.
fn scalp_hair(p: &Vector3<f64>) -> f64 {
    let fall = ((HAIRLINE_FALL_Z - p.z) / HAIRLINE_FALL_MM).clamp(0.0, 1.0);
    let line = HAIRLINE_FRONT_Y + (HAIRLINE_NAPE_Y - HAIRLINE_FRONT_Y) * fall;
    ((p.y - line) / HAIRLINE_SOFT_MM + 0.5).clamp(0.0, 1.0)
}

/// The colour a fraction `t` of the way from `a` to `b`, rounded to 8 bits.
pub(crate) fn mix_colour(a: [u8; 3], b: [u8; 3], t: f64) -> [u8; 3] {
    [0, 1, 2].map(|k| {
        (f64::from(a[k]) + t * (f64::from(b[k]) - f64::from(a[k])))
            .round()
            .clamp(0.0, 255.0) as u8
    })
}

/// Noise backdrops are painted at 1 / this of the photo's size and stretched by the
/// renderer: they are smooth, and painting them at full size cost as much as a third of a
/// render.
const BACKDROP_REDUCTION: u32 = 2;

/// Gradient backdrops are painted at 1 / this of the photo's size: a linear ramp
/// stretched bilinearly is the ramp again, up to the half level each painted texel was
/// rounded by (and a ramp of ~100 levels over the frame flattening by a fraction of a
/// level in the outermost 4 pixels, where the stretch clamps to the edge texel).
const GRADIENT_REDUCTION: u32 = 8;

/// The renderer's background for `backdrop` behind a `width` x `height` photo, painted
/// into `reuse`'s memory where it is an image. A plain backdrop is the renderer's one
/// colour: a plain image stretched is that colour exactly, so the bytes are the same
/// without painting or stretching anything.
fn background_for(backdrop: &Backdrop, width: u32, height: u32, reuse: Vec<u8>) -> Background {
    let reduction = match backdrop {
        Backdrop::Plain { colour } => return Background::Colour(*colour),
        Backdrop::Gradient { .. } => GRADIENT_REDUCTION,
        Backdrop::Noise { .. } => BACKDROP_REDUCTION,
    };
    Background::Image(backdrop_image_into(
        &backdrop.scaled(1.0 / f64::from(reduction)),
        width.div_ceil(reduction),
        height.div_ceil(reduction),
        reuse,
    ))
}

/// Blinn-Phong highlight of skin: faint and broad (the renderer's default).
const SKIN_SPECULAR: f64 = 0.08;
const SKIN_SHININESS: f64 = 24.0;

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

fn subject(maker: &Synthesiser, seed: u64, index: u64) -> Result<SynthSubject> {
    let (generic, library, config) = (maker.generic, maker.library, &maker.config);
    let id = subject_id(index);
    let mut id_rng = Rng::for_subject(seed, index, Stream::Identity);
    let identity = Identity::sample(&mut id_rng);
    let model = identity.apply(generic);
    let expression = sample_expression(&mut id_rng, config, library)?;
    let mut posed = model.clone();
    if let Some((_, k)) = &expression {
        for (v, p) in posed.vertices.iter_mut().zip(deform(&model, k)) {
            v.0 = p;
        }
        // The eyes do not move with the face's muscles.
        place_pupils(&mut posed);
        posed.sync_landmark_positions();
    }
    let mesh = posed.positions();

    let mut look_rng = Rng::for_subject(seed, index, Stream::Appearance);
    let look = Appearance::sample(&mut look_rng, &config.appearance);
    let texture = maker
        .plan
        .paint_into(&look, Spares::take(&maker.spares.textures));
    let eye_tex = eye_texture(config.eye_texture_size, look.iris);
    let eyes: Vec<_> = posed.eyes.values().map(eyeball_mesh).collect();
    let warp = identity.head_warp(generic);
    // One colour field for every head surface (and the skirt that lands on them), so
    // surfaces meet without a change of paint.
    let scalp = |p: &Vector3<f64>| {
        let [top, bottom] = NECK_SHADE_Y;
        let below = ((top - p.y) / (top - bottom)).clamp(0.0, 1.0);
        let skin = tint(look.skin, [1.0 - below * (1.0 - NECK_SHADE); 3]);
        if look.has_hair {
            mix_colour(skin, look.hair_colour_at(p), scalp_hair(p))
        } else {
            skin
        }
    };
    // The hair stands off the scalp over the crown and the back ([`head::hair_lift`]).
    let lift = |p: &Vector3<f64>| {
        if look.has_hair {
            head::hair_lift(p, scalp_hair(p)) * look.hair_volume_at(p)
        } else {
            0.0
        }
    };
    let flat = |_: &Vector3<f64>| 0.0;
    let head: Vec<_> = SURFACES
        .iter()
        .zip(SURFACE_RESOLUTION)
        .map(|(s, (rings, segments))| {
            let lifted: &dyn Fn(&Vector3<f64>) -> f64 = match s {
                head::Surface::Skull(_) => &lift,
                head::Surface::Ellipsoid { .. } => &flat,
            };
            s.mesh(rings, segments, &warp, &scalp, lifted)
        })
        .collect();
    let ear_colour = tint(look.skin, EAR_TINT);
    let ears = [head::EarSide::Left, head::EarSide::Right].map(|side| {
        let mut e = head::ear(side, ear_colour);
        for p in &mut e.positions {
            *p = warp(p);
        }
        e
    });
    let generic_positions = generic.positions();
    let land = |g: &Vector3<f64>| {
        let (q, n) = head::landing(g, &SURFACES);
        (q, (warp(&q), n))
    };
    let mask = head::Mask {
        posed: &mesh,
        generic: &generic_positions,
        triangles: &posed.triangles,
        uvs: &posed.uvs,
        border: &maker.border,
    };
    let skirt = head::skirt(&mask, &texture, &land, &scalp);
    let mut meshes = vec![Mesh {
        positions: &mesh,
        triangles: &posed.triangles,
        material: Material::Textured {
            texture: &texture,
            uvs: &posed.uvs,
        },
        shading: Shading::Lit,
    }];
    for e in &eyes {
        meshes.push(Mesh {
            positions: &e.positions,
            triangles: &e.triangles,
            material: Material::Textured {
                texture: &eye_tex,
                uvs: &e.uvs,
            },
            shading: Shading::Lit,
        });
    }
    // The head's ellipsoids are closed and seen from outside: the renderer skips their back
    // faces, half their raster work, without changing a pixel.
    let first_ellipsoid = meshes.len();
    for (shape, colours) in &head {
        meshes.push(Mesh {
            positions: &shape.positions,
            triangles: &shape.triangles,
            material: Material::VertexColours(colours),
            shading: Shading::Lit,
        });
    }
    for part in ears.iter().chain(std::iter::once(&skirt)) {
        meshes.push(Mesh {
            positions: &part.positions,
            triangles: &part.triangles,
            material: Material::VertexColours(&part.colours),
            shading: Shading::Lit,
        });
    }
    let lighting = Lighting {
        ambient: look.ambient,
        sky: look.sky,
        lights: vec![
            DirectionalLight {
                direction: Vector3::from(look.light_direction),
                intensity: look.light_intensity,
            },
            DirectionalLight {
                direction: Vector3::from(look.light_direction),
                intensity: look.light_intensity * look.fill_ratio,
            },
        ],
        frame: LightFrame::Camera,
        specular: SKIN_SPECULAR,
        shininess: SKIN_SHININESS,
    };

    let mut cam_rng = Rng::for_subject(seed, index, Stream::Cameras);
    let facing = sample_facing(&mut cam_rng, &config.cameras);
    let mut fx_rng = Rng::for_subject(seed, index, Stream::Effects);
    let mut records = Vec::new();
    let mut photos = Vec::new();
    for (k, view) in View::ALL.into_iter().enumerate() {
        let (camera, choice) = sample_camera(
            &mut cam_rng,
            &config.cameras,
            view,
            facing,
            config.width,
            config.height,
        );
        let effects = Effects::sample(&mut fx_rng, &config.effects);
        let settings = RenderSettings {
            supersample: config.supersample,
            lighting: lighting.clone(),
            background: background_for(
                &look.backdrops[k],
                config.width,
                config.height,
                Spares::take(&maker.spares.backdrops),
            ),
            closed_meshes: (first_ellipsoid..first_ellipsoid + head.len()).collect(),
            ..RenderSettings::default()
        };
        let mut settings = settings;
        let light = light_for(view, facing, &look, &config.appearance);
        let fill = fill_for(&light);
        if let [key, fill_light] = settings.lighting.lights.as_mut_slice() {
            key.direction = light;
            fill_light.direction = fill;
        }
        let frame = render_reusing(&meshes, &camera, &settings, maker.spares.frame())?;
        if let Background::Image(backdrop) = settings.background {
            Spares::keep(&maker.spares.backdrops, backdrop.into_raw());
        }
        let flawed = match config.low_pass {
            LowPass::Off => effects.apply(frame.color.clone()),
            LowPass::Binomial => {
                effects.apply(optical_low_pass_into(&frame.color, maker.spares.image()))
            }
        };
        let bytes = encode(
            &flawed,
            config.format,
            effects.jpeg_quality,
            &id,
            maker.spares.bytes(),
        )?;
        Spares::keep(&maker.spares.images, flawed.into_raw());
        records.push((choice, effects, [light.x, light.y, light.z]));
        photos.push(SynthPhoto {
            view,
            file_name: format!("{}.{}", view.name(), config.format.extension()),
            camera,
            frame,
            bytes,
        });
    }
    let under_hair = |lid: LandmarkId| maker.plan.under_fringe(&look, lid);
    let mut truth = truth_file(&id, &posed, &photos, &meshes, facing, &under_hair)?;
    let mesh_json: Vec<[f64; 3]> = mesh.iter().map(|p| [p.x, p.y, p.z]).collect();
    truth.set_extra("mesh", json!({ "vertices": mesh_json }))?;
    truth.set_extra(
        "cameras",
        json!({ "front": photos[0].camera, "side": photos[1].camera }),
    )?;
    let views: BTreeMap<&str, serde_json::Value> = View::ALL
        .iter()
        .zip(&records)
        .map(|(v, (c, e, l))| {
            (
                v.name(),
                json!({ "camera": c, "effects": e, "light_direction": l }),
            )
        })
        .collect();
    truth.set_extra(
        "synth",
        json!({
            "generator": GENERATOR,
            "seed": seed,
            "index": index,
            "preset": config.preset,
            "size": [config.width, config.height],
            "format": config.format,
            "texture_size": config.texture_size,
            "supersample": config.supersample,
            "low_pass": config.low_pass,
            "zbuffer_tolerance_mm": visibility::ZBUFFER_TOLERANCE_MM,
            "facing": facing,
            "identity": identity,
            "expression": expression.as_ref().map(|(e, _)| e),
            "appearance": look,
            "views": views,
        }),
    )?;
    // The texture's memory goes to the next subject once nothing draws with it.
    drop(meshes);
    Spares::keep(&maker.spares.textures, texture.into_raw());
    let [front, side] = match <[SynthPhoto; 2]>::try_from(photos) {
        Ok(p) => p,
        Err(_) => return Err(Error::Setting("synth: expected two photos".into())),
    };
    Ok(SynthSubject {
        id,
        photos: [front, side],
        truth,
        mesh,
        model,
    })
}

/// The key light of `view` in camera axes: the sampled direction, except that in the
/// profile its sideways part points to where the nose points, by at least
/// [`AppearanceRanges::profile_key_lead`] (the face's front is lit, as portrait
/// photographers light a profile; a profile lit from behind the face loses its features).
pub fn light_for(
    view: View,
    facing: Facing,
    look: &Appearance,
    ranges: &AppearanceRanges,
) -> Vector3<f64> {
    let [x, y, z] = look.light_direction;
    match view {
        View::Front => Vector3::new(x, y, z),
        View::Side => {
            // The nose points to the image's left (-x in camera axes) when facing left.
            let towards_nose = match facing {
                Facing::Left => -1.0,
                Facing::Right => 1.0,
            };
            Vector3::new(towards_nose * (x.abs() + ranges.profile_key_lead), y, z)
        }
    }
}

/// The fill light's direction (camera axes) for the key light `key`: from the camera's
/// other side, [`FILL_SIDE`] aside and level, as a reflector or second lamp opposite the
/// key fills its shadows.
pub fn fill_for(key: &Vector3<f64>) -> Vector3<f64> {
    let side = if key.x > 0.0 { -1.0 } else { 1.0 };
    Vector3::new(side * FILL_SIDE, 0.0, 1.0)
}

/// The fill light's sideways component (the toward-camera one being 1): about 30 degrees.
const FILL_SIDE: f64 = 0.6;

/// Whether landmark `id` at `p` shows in `photo` (rendered from `meshes`): allowed by
/// the views' rules ([`crate::subject::visible_in`]) and not covered
/// ([`visibility::verdict`]).
pub fn truth_visible(
    photo: &SynthPhoto,
    meshes: &[Mesh],
    facing: Facing,
    id: LandmarkId,
    p: &Vector3<f64>,
) -> bool {
    crate::subject::visible_in(photo.view, facing, id)
        && visibility::verdict(&photo.frame, &photo.camera, meshes, p).visible()
}

fn truth_file(
    id: &str,
    posed: &FaceModel,
    photos: &[SynthPhoto],
    meshes: &[Mesh],
    facing: Facing,
    under_hair: &dyn Fn(LandmarkId) -> bool,
) -> Result<LandmarkFile> {
    let info = |p: &SynthPhoto| {
        ViewInfo::new(
            p.file_name.clone(),
            p.camera.width,
            p.camera.height,
            Some(sha256_hex(&p.bytes)),
            (p.view == View::Side).then_some(facing),
        )
    };
    let views = Views::new(Some(info(&photos[0])), Some(info(&photos[1])));
    let points = LandmarkId::all()
        .map(|lid| {
            let p = posed.landmark_position(lid).0;
            // A point under the fringe is painted over in both views.
            let covered = under_hair(lid);
            let obs = |photo: &SynthPhoto| {
                if !covered && truth_visible(photo, meshes, facing, lid, &p) {
                    Observation::seen(photo.camera.project(&p).pixel, Source::Truth)
                } else {
                    Observation::hidden(Source::Truth)
                }
            };
            (
                lid,
                PointObservations::new(Some(obs(&photos[0])), Some(obs(&photos[1]))),
            )
        })
        .collect();
    LandmarkFile::new(id, views, points)
}

/// Encodes `image`; a PNG goes into `reuse`'s memory (its old bytes are dropped; a
/// recycled buffer has room for a photo, so the file does not grow by reallocation and
/// copying).
fn encode(
    image: &RgbImage,
    format: PhotoFormat,
    jpeg: Option<u8>,
    id: &str,
    reuse: Vec<u8>,
) -> Result<Vec<u8>> {
    let fail = |e: image::ImageError| Error::Image {
        path: PathBuf::from(id),
        message: format!("cannot encode the photo: {e}"),
    };
    let jpeg_bytes = |q: u8| -> Result<Vec<u8>> {
        let mut bytes = Vec::new();
        image::codecs::jpeg::JpegEncoder::new_with_quality(&mut bytes, q)
            .encode_image(image)
            .map_err(fail)?;
        Ok(bytes)
    };
    match format {
        PhotoFormat::Jpg => jpeg_bytes(jpeg.unwrap_or(shot::CLEAN_JPEG_QUALITY)),
        PhotoFormat::Png => {
            let decoded;
            let pixels = match jpeg {
                // JPEG artefacts in a lossless file: compress, decode, store.
                Some(q) => {
                    decoded = image::load_from_memory_with_format(
                        &jpeg_bytes(q)?,
                        image::ImageFormat::Jpeg,
                    )
                    .map_err(fail)?
                    .to_rgb8();
                    &decoded
                }
                None => image,
            };
            let mut bytes = reuse;
            bytes.clear();
            let encoder = image::codecs::png::PngEncoder::new_with_quality(
                &mut bytes,
                image::codecs::png::CompressionType::Fast,
                // Paeth on every row: on these photos it was both faster than Adaptive
                // (8 vs 13 ms per 800 x 1000 photo) and smaller (260 vs 330 kB for Up).
                image::codecs::png::FilterType::Paeth,
            );
            image::ImageEncoder::write_image(
                encoder,
                pixels.as_raw(),
                pixels.width(),
                pixels.height(),
                image::ExtendedColorType::Rgb8,
            )
            .map_err(fail)?;
            Ok(bytes)
        }
    }
}

/// Writes `subject` as `dir/<id>/front.*`, `side.*` and `truth.json` (photos first, the
/// truth last, each atomically, so a truth file always has its photos).
///
/// # Errors
/// [`Error::Io`] naming the file that could not be written.
pub fn write_subject(dir: &Path, subject: &SynthSubject) -> Result<PathBuf> {
    let folder = dir.join(&subject.id);
    crate::io::create_dir(&folder)?;
    for p in &subject.photos {
        crate::io::write_atomic(&folder.join(&p.file_name), &p.bytes)?;
    }
    subject.truth.save(&folder.join(TRUTH_FILE))?;
    Ok(folder)
}

/// The truth file's name in a subject folder.
pub const TRUTH_FILE: &str = "truth.json";

/// Thumbnail height of the contact sheet, pixels.
pub const THUMB_HEIGHT: u32 = 250;
/// Subjects per contact-sheet row (each shows front and side).
pub const SHEET_COLUMNS: usize = 4;
/// Colour of seen truth points on the contact sheet: green, visible on skin and hair.
const SHEET_POINT: [u8; 3] = [40, 230, 60];

/// Front and side of one subject, scaled to [`THUMB_HEIGHT`], truth points dotted.
///
/// # Errors
/// [`Error::Image`] naming the photo when its encoded bytes cannot be decoded.
pub fn thumbnails(subject: &SynthSubject) -> Result<[RgbImage; 2]> {
    let make = |p: &SynthPhoto| -> Result<RgbImage> {
        let img = image::load_from_memory(&p.bytes)
            .map_err(|e| Error::Image {
                path: PathBuf::from(&subject.id).join(&p.file_name),
                message: e.to_string(),
            })?
            .to_rgb8();
        let f = f64::from(THUMB_HEIGHT) / f64::from(img.height());
        let w = ((f64::from(img.width()) * f).round() as u32).max(1);
        let mut t =
            image::imageops::resize(&img, w, THUMB_HEIGHT, image::imageops::FilterType::Triangle);
        for (_, obs) in subject.truth.observations_in(p.view) {
            if let Some(q) = obs.position() {
                crate::render::draw_dot(
                    &mut t,
                    PixelPoint::new(q.x * f, q.y * f),
                    1.2,
                    SHEET_POINT,
                );
            }
        }
        Ok(t)
    };
    Ok([make(&subject.photos[0])?, make(&subject.photos[1])?])
}

/// A grid of subjects' thumbnails, [`SHEET_COLUMNS`] subjects (front, side) per row.
pub fn contact_sheet(thumbs: &[[RgbImage; 2]]) -> RgbImage {
    let (tw, th) = thumbs
        .first()
        .map_or((1, 1), |t| (t[0].width(), t[0].height()));
    let cols = SHEET_COLUMNS.min(thumbs.len().max(1));
    let rows = thumbs.len().div_ceil(cols).max(1);
    let mut sheet = RgbImage::from_pixel(
        (cols as u32) * 2 * tw,
        (rows as u32) * th,
        image::Rgb([0, 0, 0]),
    );
    for (i, pair) in thumbs.iter().enumerate() {
        let (c, r) = ((i % cols) as i64, (i / cols) as i64);
        for (k, t) in pair.iter().enumerate() {
            let x = (2 * c + k as i64) * i64::from(tw);
            image::imageops::overlay(&mut sheet, t, x, r * i64::from(th));
        }
    }
    sheet
}

/// The file name of the contact sheet written beside the subject folders.
pub const CONTACT_SHEET_FILE: &str = "contact-sheet.png";

/// Makes and writes subjects `0..count` of the set `seed` into `out`, in parallel;
/// returns the subject folders and, when asked, the contact sheet.
///
/// # Errors
/// The first subject's failure (by index), naming the file.
pub fn write_set(
    config: &SynthConfig,
    seed: u64,
    count: u64,
    out: &Path,
    with_sheet: bool,
) -> Result<(Vec<PathBuf>, Option<RgbImage>)> {
    let generic = crate::model::generic::bundled_generic()?;
    let library = ExpressionSet::bundled()?;
    let maker = Synthesiser::new(&generic, &library, config)?;
    crate::io::create_dir(out)?;
    let results: Vec<Result<(PathBuf, Option<[RgbImage; 2]>)>> = (0..count)
        .into_par_iter()
        .map(|i| {
            let subject = maker.subject(seed, i)?;
            let folder = write_subject(out, &subject)?;
            let thumbs = if with_sheet {
                Some(thumbnails(&subject)?)
            } else {
                None
            };
            maker.recycle(subject);
            Ok((folder, thumbs))
        })
        .collect();
    let mut folders = Vec::new();
    let mut thumbs = Vec::new();
    for r in results {
        let (f, t) = r?;
        folders.push(f);
        thumbs.extend(t);
    }
    let sheet = with_sheet.then(|| contact_sheet(&thumbs));
    Ok((folders, sheet))
}

#[cfg(test)]
mod tests;
