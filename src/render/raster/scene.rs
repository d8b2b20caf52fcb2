//! What a render is asked to draw and how: meshes and their materials, lights, culling,
//! the background and the settings, and the frame that comes back (colour and depth).
//! Plain data, kept apart from the rasterizer so that callers see the whole interface in
//! one place.

use crate::render::camera::Camera;
use image::RgbImage;
use nalgebra::Vector3;

/// What colours a mesh's surface.
#[derive(Clone, Copy, Debug)]
pub enum Material<'a> {
    /// One colour everywhere.
    Flat([u8; 3]),
    /// A colour per vertex, interpolated.
    VertexColours(&'a [[u8; 3]]),
    /// A texture sampled bilinearly at per-vertex uvs (origin top-left, v down, [0, 1]).
    Textured {
        /// The image.
        texture: &'a RgbImage,
        /// One uv per vertex.
        uvs: &'a [[f64; 2]],
    },
}

/// Whether a mesh is lit.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Shading {
    /// Ambient plus directional Lambert (and the optional specular) with smooth normals.
    Lit,
    /// The material's colour as is (overlays, tests of exact colours).
    Unlit,
}

/// A triangle mesh to draw, borrowing its data so animated positions need no copy.
#[derive(Clone, Copy, Debug)]
pub struct Mesh<'a> {
    /// Vertex positions, mm, model space.
    pub positions: &'a [Vector3<f64>],
    /// Triangles as vertex indices, counter-clockwise seen from the front side.
    pub triangles: &'a [[u32; 3]],
    /// Surface colour.
    pub material: Material<'a>,
    /// Lit or not.
    pub shading: Shading,
}

/// Which triangles are skipped by orientation.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Culling {
    /// Draw both sides (the facemask is an open sheet whose inside can show).
    #[default]
    Off,
    /// Skip triangles seen from behind (clockwise on screen in y-up terms).
    BackFaces,
    /// Skip triangles seen from the front.
    FrontFaces,
}

/// The frame directions of lights are given in.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum LightFrame {
    /// Camera axes (x right, y up, z towards the camera): the light moves with the camera,
    /// as a photographer's flash does.
    #[default]
    Camera,
    /// Model space: the light stays with the subject whatever the camera.
    Model,
}

/// A light at infinity.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DirectionalLight {
    /// Direction *towards* the light (need not be unit length).
    pub direction: Vector3<f64>,
    /// Diffuse intensity, 1 = full material colour on a surface facing it.
    pub intensity: f64,
}

/// Ambient, directional lights and a weak Blinn-Phong highlight.
#[derive(Clone, Debug, PartialEq)]
pub struct Lighting {
    /// Intensity everywhere, also in shadow.
    pub ambient: f64,
    /// How much of the ambient comes from above (0 = even from every direction, 1 = all
    /// from the sky): a surface facing up gets all of `ambient`, facing sideways `1 - sky
    /// / 2` of it, facing down `1 - sky`, as under a ceiling or the open sky. It darkens
    /// what faces the floor (under the jaw, the nose, the brow) without casting shadows.
    /// "Up" is the model's +y whatever the light frame.
    pub sky: f64,
    /// The directional lights.
    pub lights: Vec<DirectionalLight>,
    /// The frame `lights` are given in.
    pub frame: LightFrame,
    /// Strength of the white highlight (0 = none).
    pub specular: f64,
    /// Blinn-Phong exponent of the highlight.
    pub shininess: f64,
}

impl Default for Lighting {
    /// Ambient 0.35 (even, no sky term) plus a key light 0.7 from upper left in front of
    /// the camera, a soft portrait light that models shape without black shadows; a faint
    /// highlight (0.08, exponent 24) as skin has.
    fn default() -> Self {
        Self {
            ambient: 0.35,
            sky: 0.0,
            lights: vec![DirectionalLight {
                direction: Vector3::new(-0.4, 0.5, 1.0),
                intensity: 0.7,
            }],
            frame: LightFrame::Camera,
            specular: 0.08,
            shininess: 24.0,
        }
    }
}

/// What is behind the meshes.
#[derive(Clone, Debug, PartialEq)]
pub enum Background {
    /// One colour.
    Colour([u8; 3]),
    /// An image stretched to the frame (sampled bilinearly).
    Image(RgbImage),
}

/// Every tunable of a render.
#[derive(Clone, Debug, PartialEq)]
pub struct RenderSettings {
    /// Samples per pixel along each axis; the frame is the box average of `n x n` samples.
    pub supersample: u32,
    /// Orientation culling.
    pub culling: Culling,
    /// Lights of [`Shading::Lit`] meshes.
    pub lighting: Lighting,
    /// Behind everything.
    pub background: Background,
    /// Output rows per parallel band (does not change the result, only the speed).
    pub band_rows: u32,
    /// Indices (in the `meshes` given to [`render`](super::render)) of closed, outward-facing surfaces
    /// seen from outside (the synthetic head's ellipsoids): their back faces are skipped
    /// whatever `culling` says. Along any line of sight a closed surface is entered
    /// through a front face, nearer than every back face, so this changes no pixel; it
    /// halves such a mesh's raster work. Open meshes (the facemask) must not be listed.
    pub closed_meshes: Vec<usize>,
}

/// Mid grey: neutral behind skin tones and distinct from both hair and sclera.
const DEFAULT_BACKGROUND: [u8; 3] = [128, 128, 128];

impl Default for RenderSettings {
    /// Supersample 2 (4 samples per pixel: smooth silhouettes at a quarter of the speed),
    /// no culling, [`Lighting::default`], a mid-grey background, bands of 16 rows (about
    /// 60 bands for a 1000-row frame, enough to balance two to eight threads).
    fn default() -> Self {
        Self {
            supersample: 2,
            culling: Culling::Off,
            lighting: Lighting::default(),
            background: Background::Colour(DEFAULT_BACKGROUND),
            band_rows: 16,
            closed_meshes: Vec::new(),
        }
    }
}

/// A rendered image and its depth per pixel.
#[derive(Clone, Debug, PartialEq)]
pub struct Frame {
    /// The picture.
    pub color: RgbImage,
    /// Per final pixel, row-major, the nearest depth (mm) of any sample in the pixel;
    /// `f64::INFINITY` where nothing was drawn.
    pub depth: Vec<f64>,
}

impl Frame {
    /// The depth at pixel (col, row), infinity outside the image or where empty.
    pub fn depth_at(&self, col: u32, row: u32) -> f64 {
        if col >= self.color.width() || row >= self.color.height() {
            return f64::INFINITY;
        }
        self.depth[(row as usize) * (self.color.width() as usize) + col as usize]
    }
}

/// Largest supersampling factor accepted: 8 x 8 = 64 samples per pixel is already far past
/// visible improvement and 64x the memory.
pub const MAX_SUPERSAMPLE: u32 = 8;

/// True when point `p` is not hidden in `frame` (rendered with `camera`): its own depth is
/// within `tolerance_mm` of the z-buffer at its pixel. A point outside the image is not
/// visible; a point where nothing was drawn is (nothing covers it).
///
/// The z-buffer holds the nearest sample in each pixel, so a point on a surface seen at a
/// grazing angle can lie behind its own pixel's depth by the surface's depth change across
/// a pixel: choose `tolerance_mm` at least that (about 1 mm for a face at portrait scale).
pub fn is_visible(frame: &Frame, camera: &Camera, p: &Vector3<f64>, tolerance_mm: f64) -> bool {
    let q = camera.project(p);
    if !q.pixel.is_finite() || q.pixel.x < 0.0 || q.pixel.y < 0.0 {
        return false;
    }
    let (col, row) = (q.pixel.x.floor(), q.pixel.y.floor());
    if col >= f64::from(frame.color.width()) || row >= f64::from(frame.color.height()) {
        return false;
    }
    q.depth <= frame.depth_at(col as u32, row as u32) + tolerance_mm
}
