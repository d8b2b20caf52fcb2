//! The triangle rasterizer: z-buffered, perspective-correct, supersampled, parallel over
//! horizontal bands.
//!
//! Why this design: the renders serve animation frames, review pictures and synthetic
//! photos whose landmark truth must match the pixels, so every vertex goes through
//! [`Camera::project`] (the same code as the truth) and is then only scaled by the
//! supersampling factor. Each band of output rows owns its slice of the image and walks the
//! triangles that touch it in mesh order, so the result does not depend on thread
//! scheduling: the same input gives the same bytes. Samples sit at sub-pixel centres; an
//! edge is inclusive and the first triangle in order wins an exact depth tie.
//!
//! Speed: shading is deferred. The depth pass keeps only a depth and an 8-byte
//! (mesh, triangle) id per sample, walking each triangle's rows over the span its edges
//! allow; once a band's triangles are in, each sample's final surface is shaded once, its
//! weights recomputed from the triangle's set-up (the depth pass steps them along each row
//! span from an exact value at its start). The per-triangle set-up (vertices, inverse area,
//! per-sample weight steps, edge slopes, culling) is made once per render, and a finished
//! frame's buffers can be rendered into again ([`render_reusing`]). At one sample a pixel
//! the depth pass writes the frame's depths in place, and each row is shaded in runs of
//! samples of one triangle (or of the background), gathering the triangle's vertex data
//! and matching its material once per run and stepping the weights along it; a run's
//! normals and colours are interpolated eight samples at a time, and the row's lit samples
//! are then lit together, eight at a time (the private `lighting` module). The shading
//! after the weights is the general path's operation for operation, so the two paths agree
//! to a level (a test renders both ways). The shading is single precision (a byte needs 1
//! part in 256).

use super::camera::{Camera, NEAR_MM};
use super::lighting::{bytes, light_sample, mix_into_bytes, LitSamples, ResolvedLights, LANES};
use crate::error::{Error, Result};
use image::RgbImage;
use nalgebra::Vector3;
use rayon::prelude::*;
use wide::f32x8;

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
    /// Indices (in the `meshes` given to [`render`]) of closed, outward-facing surfaces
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

pub use crate::model::smooth_normals;

/// A mesh ready to raster: projected vertices (in sample coordinates) and normals.
struct Prepared<'a> {
    mesh: &'a Mesh<'a>,
    normals: Vec<Vector3<f64>>,
    /// Per triangle, what both the depth pass and the shading need, computed once; `None`
    /// for a triangle not drawn (degenerate, culled, not finite or behind the camera).
    setups: Vec<Option<Setup>>,
}

/// A triangle's screen-space set-up: its vertices, the inverse of its doubled signed area
/// and of each vertex's w, and which side faces the camera. Made once per render so that
/// neither the depth pass nor the deferred shading gathers or divides per sample.
#[derive(Clone, Copy)]
struct Setup {
    v: [[f64; 4]; 3],
    inv_area: f64,
    inv_w: [f64; 3],
    /// All three w are 1 (an orthographic camera): the screen weights are the weights.
    affine: bool,
    front_facing: bool,
    /// How much each screen weight changes from one sample to the next along a row: the
    /// depth pass steps the weights across a span instead of evaluating three edge
    /// functions per sample.
    step: [f64; 3],
    /// How much the depth changes from one sample to the next along a row, for an
    /// orthographic (`affine`) triangle.
    depth_step: f64,
    /// Every vertex's w is its depth (a perspective camera's set-up): the depth at screen
    /// weights `b` is then `1 / sum(b_i / w_i)` (the perspective-correct weights' sum of
    /// `l_i w_i`), and that inverse depth is affine along a row.
    w_is_depth: bool,
    /// How much the inverse depth `sum(b_i / w_i)` changes from one sample to the next
    /// along a row.
    inv_depth_step: f64,
    /// Where each edge cuts a row ([`row_span`]).
    bounds: RowBounds,
}

impl Setup {
    /// `None` for a degenerate (zero or non-finite area) triangle.
    fn new(v: [[f64; 4]; 3]) -> Option<Setup> {
        let area = edge(&v[0], &v[1], v[2][0], v[2][1]);
        if area == 0.0 || !area.is_finite() {
            return None;
        }
        let inv_area = 1.0 / area;
        // d edge(a, b, px, py) / d px = -(b.y - a.y), per edge of `barycentrics`.
        let step = [(1, 2), (2, 0), (0, 1)].map(|(a, b)| -(v[b][1] - v[a][1]) * inv_area);
        let inv_w = v.map(|s| 1.0 / s[3]);
        Some(Setup {
            v,
            inv_area,
            inv_w,
            w_is_depth: v.iter().all(|s| s[3] == s[2]),
            inv_depth_step: step[0] * inv_w[0] + step[1] * inv_w[1] + step[2] * inv_w[2],
            affine: v.iter().all(|s| s[3] == 1.0),
            // Counter-clockwise in model terms is clockwise with y down: negative area.
            front_facing: area < 0.0,
            step,
            depth_step: step[0] * v[0][2] + step[1] * v[1][2] + step[2] * v[2][2],
            bounds: RowBounds::new(edge_bounds(&v, inv_area)),
        })
    }

    /// The screen barycentric weights of sample (px, py); all non-negative inside.
    #[inline(always)]
    fn barycentrics(&self, px: f64, py: f64) -> [f64; 3] {
        let v = &self.v;
        [
            edge(&v[1], &v[2], px, py) * self.inv_area,
            edge(&v[2], &v[0], px, py) * self.inv_area,
            edge(&v[0], &v[1], px, py) * self.inv_area,
        ]
    }

    /// Perspective-correct weights from screen barycentrics: over w, renormalised (for an
    /// orthographic camera they are the screen weights, no division per sample).
    #[inline(always)]
    fn perspective(&self, b: [f64; 3]) -> [f64; 3] {
        if self.affine {
            return b;
        }
        let l = [
            b[0] * self.inv_w[0],
            b[1] * self.inv_w[1],
            b[2] * self.inv_w[2],
        ];
        let r = 1.0 / (l[0] + l[1] + l[2]);
        [l[0] * r, l[1] * r, l[2] * r]
    }

    /// The depth at perspective-correct weights `l`.
    #[inline(always)]
    fn depth(&self, l: [f64; 3]) -> f64 {
        l[0] * self.v[0][2] + l[1] * self.v[1][2] + l[2] * self.v[2][2]
    }
}

/// Largest whole-number shininess raised by repeated multiplication (powi) rather than
/// powf: powf dominated the frame time (a fifth of it) at the default exponent.
const MAX_INTEGER_SHININESS: f64 = 256.0;

fn validate_mesh(index: usize, mesh: &Mesh) -> Result<()> {
    let n = mesh.positions.len();
    let bad = |m: String| Err(Error::Setting(format!("render: mesh {index}: {m}")));
    if let Some(t) = mesh
        .triangles
        .iter()
        .position(|t| t.iter().any(|&i| i as usize >= n))
    {
        return bad(format!("triangle {t} refers to a vertex beyond {n}"));
    }
    match mesh.material {
        Material::VertexColours(c) if c.len() != n => {
            bad(format!("{} vertex colours for {n} vertices", c.len()))
        }
        Material::Textured { uvs, .. } if uvs.len() != n => {
            bad(format!("{} uvs for {n} vertices", uvs.len()))
        }
        Material::Textured { texture, .. } if texture.width() == 0 || texture.height() == 0 => {
            bad("the texture is empty".into())
        }
        _ => Ok(()),
    }
}

fn validate_settings(settings: &RenderSettings) -> Result<()> {
    if settings.supersample == 0 || settings.supersample > MAX_SUPERSAMPLE {
        return Err(Error::Setting(format!(
            "render: supersample {} is outside 1..={MAX_SUPERSAMPLE}",
            settings.supersample
        )));
    }
    if settings.band_rows == 0 {
        return Err(Error::Setting(
            "render: band_rows must be at least 1".into(),
        ));
    }
    if let Background::Image(img) = &settings.background {
        if img.width() == 0 || img.height() == 0 {
            return Err(Error::Setting(
                "render: the background image is empty".into(),
            ));
        }
    }
    Ok(())
}

/// Bilinear sample of `img` at continuous pixel position (x, y) (centres at +0.5), clamped
/// to the edge. Single precision: a texture of up to 4096 texels is addressed to a
/// thousandth of a texel.
#[inline(always)]
fn bilinear(img: &RgbImage, x: f32, y: f32) -> [f32; 3] {
    let (w, h) = (img.width() as i32, img.height() as i32);
    let (xa, xb, ax) = lerp_taps_f32(x, w);
    let (ya, yb, ay) = lerp_taps_f32(y, h);
    let raw = img.as_raw();
    let stride = img.width() as usize * 3;
    lerp4(raw, [ya * stride, yb * stride], [xa * 3, xb * 3], ax, ay)
}

/// [`lerp_taps`] in single precision, for the texture lookups of the shading.
#[inline(always)]
fn lerp_taps_f32(x: f32, len: i32) -> (usize, usize, f32) {
    let f = x - 0.5;
    // floor without the libm call, as `lerp_taps` (`as` saturates; NaN goes to 0).
    let t = f as i32;
    let x0 = if (t as f32) > f { t - 1 } else { t };
    let a = f - x0 as f32;
    let clamp = |v: i32| v.clamp(0, len - 1) as usize;
    (clamp(x0), clamp(x0.saturating_add(1)), a)
}

/// The two texel indices (clamped to `0..len`) and the weight of the second for linear
/// interpolation at continuous position `x` (centres at +0.5).
#[inline(always)]
fn lerp_taps(x: f64, len: i64) -> (usize, usize, f32) {
    let f = x - 0.5;
    // floor without the libm call (x86-64's baseline has no rounding instruction and
    // `f64::floor` was a twentieth of a frame's time); NaN goes to 0 like `as` does.
    let t = f as i64;
    let x0 = if (t as f64) > f { t - 1 } else { t };
    let a = (f - x0 as f64) as f32;
    let clamp = |v: i64| v.clamp(0, len - 1) as usize;
    (clamp(x0), clamp(x0 + 1), a)
}

/// Bilinear mix of the four RGB texels at byte offsets `rows[i] + cols[j]` of `raw`: the
/// two rows' [`lerp2`] mixed by `ay`.
#[inline(always)]
fn lerp4(raw: &[u8], rows: [usize; 2], cols: [usize; 2], ax: f32, ay: f32) -> [f32; 3] {
    mix_rows(
        lerp2(raw, rows[0], cols, ax),
        lerp2(raw, rows[1], cols, ax),
        ay,
    )
}

/// Linear mix by `ax` of the RGB texels at byte offsets `row + cols[j]` of `raw` (0 for an
/// offset outside it).
#[inline(always)]
fn lerp2(raw: &[u8], row: usize, cols: [usize; 2], ax: f32) -> [f32; 3] {
    let p = |c: usize| {
        let i = row + c;
        match raw.get(i..i + 3) {
            Some(t) => [f32::from(t[0]), f32::from(t[1]), f32::from(t[2])],
            None => [0.0; 3],
        }
    };
    let (p0, p1) = (p(cols[0]), p(cols[1]));
    [0, 1, 2].map(|k| p0[k] + (p1[k] - p0[k]) * ax)
}

/// `top` and `bottom` mixed by `ay`, per channel.
#[inline(always)]
fn mix_rows(top: [f32; 3], bottom: [f32; 3], ay: f32) -> [f32; 3] {
    [0, 1, 2].map(|k| top[k] + (bottom[k] - top[k]) * ay)
}

/// `x.floor()` without the libm call (x86-64's baseline has no rounding instruction):
/// exact for |x| < 2^52, which sample coordinates (and the painters' noise lattice
/// coordinates) are; NaN gives 0.
#[inline(always)]
pub(crate) fn floor_fast(x: f64) -> f64 {
    let t = x as i64 as f64;
    if t > x {
        t - 1.0
    } else {
        t
    }
}

/// `x.floor()` as a whole number, saturating at the ends of `i64` (NaN gives 0): the
/// integer [`floor_fast`] gives, where that is exact.
#[inline(always)]
fn floor_to_int(x: f64) -> i64 {
    let t = x as i64;
    if t as f64 > x {
        t.saturating_sub(1)
    } else {
        t
    }
}

/// `x.ceil()` as [`floor_to_int`] does floor.
#[inline(always)]
fn ceil_to_int(x: f64) -> i64 {
    floor_to_int(-x).saturating_neg()
}

/// `x.ceil()` as [`floor_fast`] does floor.
#[inline(always)]
fn ceil_fast(x: f64) -> f64 {
    -floor_fast(-x)
}

/// A colour channel to a byte, rounded and clamped (`as` saturates, NaN becomes 0),
/// without the libm `roundf` call that was a twentieth of a frame's time.
#[inline(always)]
pub(super) fn to_byte(c: f32) -> u8 {
    (c + 0.5) as u8
}

/// Renders `meshes` with `camera`.
///
/// # Errors
/// [`Error::Setting`] for an unusable camera or setting, or a mesh whose triangles or
/// attributes do not match its vertices (naming the mesh and the triangle).
pub fn render(meshes: &[Mesh], camera: &Camera, settings: &RenderSettings) -> Result<Frame> {
    render_reusing(meshes, camera, settings, Frame::empty())
}

impl Frame {
    /// A frame of no pixels, holding no memory.
    pub fn empty() -> Frame {
        Frame {
            color: RgbImage::new(0, 0),
            depth: Vec::new(),
        }
    }
}

/// [`render`] into the memory of a finished frame (of any size; its pixels are all
/// overwritten). A photo's colour and depth are 9 MB at 800 x 1000, and fresh memory
/// costs a page fault per 4 kB on first touch: a tenth of a synthetic photo's time, which
/// reusing one frame's buffers for the next saves. The result is the same as [`render`]'s.
///
/// # Errors
/// As [`render`].
pub fn render_reusing(
    meshes: &[Mesh],
    camera: &Camera,
    settings: &RenderSettings,
    reuse: Frame,
) -> Result<Frame> {
    render_with(meshes, camera, settings, reuse, Resolve::ByRuns)
}

/// How a band's visible samples are shaded.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Resolve {
    /// One-sample-a-pixel rows in runs of samples of one triangle ([`Band::gather_run`]),
    /// the depths written straight into the frame: the fast path.
    ByRuns,
    /// Sample by sample: the general path, which tests check the fast one against (at more
    /// than one sample a pixel every render takes it, whatever is asked).
    #[cfg_attr(not(test), allow(dead_code))]
    BySample,
}

/// [`render_reusing`], its visible samples shaded as `resolve` says.
fn render_with(
    meshes: &[Mesh],
    camera: &Camera,
    settings: &RenderSettings,
    reuse: Frame,
    resolve: Resolve,
) -> Result<Frame> {
    camera.validate()?;
    validate_settings(settings)?;
    for (i, m) in meshes.iter().enumerate() {
        validate_mesh(i, m)?;
    }
    let ss = settings.supersample;
    let ssf = f64::from(ss);
    let perspective = camera.is_perspective();
    let prepared: Vec<Prepared> = meshes
        .iter()
        .enumerate()
        .map(|(index, mesh)| {
            let closed = settings.closed_meshes.contains(&index);
            // Sample-space x, y, depth, and the interpolation weight divisor w (depth for a
            // perspective camera, 1 for orthographic).
            let screen: Vec<[f64; 4]> = mesh
                .positions
                .iter()
                .map(|p| {
                    let q = camera.project(p);
                    let w = if perspective { q.depth } else { 1.0 };
                    [q.pixel.x * ssf, q.pixel.y * ssf, q.depth, w]
                })
                .collect();
            let mut setups = setup_pool::take();
            setups.extend(mesh.triangles.iter().map(|t| {
                let v = t.map(|i| screen[i as usize]);
                if v.iter().any(|s| !s.iter().all(|c| c.is_finite())) {
                    return None;
                }
                if perspective && v.iter().any(|s| s[2] < NEAR_MM) {
                    return None;
                }
                // Culled before the rest of the set-up is made (half of a closed
                // mesh's triangles): the orientation is the sign of the area
                // `Setup::new` computes, and a degenerate triangle, culled or not,
                // has no set-up either way.
                let front_facing = edge(&v[0], &v[1], v[2][0], v[2][1]) < 0.0;
                let culled = match settings.culling {
                    _ if closed && !front_facing => true,
                    Culling::BackFaces => !front_facing,
                    Culling::FrontFaces => front_facing,
                    _ => false,
                };
                if culled {
                    return None;
                }
                Setup::new(v)
            }));
            Prepared {
                mesh,
                normals: match mesh.shading {
                    Shading::Lit => smooth_normals(mesh.positions, mesh.triangles),
                    Shading::Unlit => Vec::new(),
                },
                setups,
            }
        })
        .collect();
    let lighting = &settings.lighting;
    let to_world = |d: &Vector3<f64>| match lighting.frame {
        LightFrame::Camera => camera.camera_to_world_direction(d),
        LightFrame::Model => *d,
    };
    let single = |v: Vector3<f64>| [v.x as f32, v.y as f32, v.z as f32];
    let lights = ResolvedLights {
        ambient: lighting.ambient as f32,
        sky: lighting.sky.clamp(0.0, 1.0) as f32,
        lights: lighting
            .lights
            .iter()
            .filter(|l| l.direction.norm() > 0.0)
            .map(|l| {
                let dir = to_world(&l.direction).normalize();
                let half = (dir - camera.view_direction()).normalize();
                (single(dir), l.intensity as f32, single(half))
            })
            .collect(),
        specular: lighting.specular as f32,
        shininess: lighting.shininess as f32,
        whole_shininess: (lighting.shininess.fract() == 0.0
            && (0.0..=MAX_INTEGER_SHININESS).contains(&lighting.shininess))
        .then_some(lighting.shininess as u32),
    };

    let (width, height) = (camera.width, camera.height);
    let band_rows = settings.band_rows.min(height);
    let bands = height.div_ceil(band_rows) as usize;
    // Bin triangles by the bands their screen bounding box touches, in mesh order.
    let mut bins: Vec<Vec<(u32, u32)>> = vec![Vec::new(); bands];
    let band_height = f64::from(band_rows) * ssf;
    for (mi, p) in prepared.iter().enumerate() {
        for (ti, s) in p.setups.iter().enumerate() {
            let Some(s) = s else {
                continue;
            };
            let v = &s.v;
            let ymin = v[0][1].min(v[1][1]).min(v[2][1]);
            let ymax = v[0][1].max(v[1][1]).max(v[2][1]);
            if ymax < 0.0 || ymin >= f64::from(height) * ssf {
                continue;
            }
            let first = (ymin.max(0.0) / band_height).floor() as usize;
            let last = ((ymax / band_height).floor() as usize).min(bands - 1);
            for bin in &mut bins[first..=last] {
                bin.push((mi as u32, ti as u32));
            }
        }
    }
    // An image background's horizontal taps, per sample column, shared by every band.
    let background_columns: Vec<(usize, usize, f32)> = match &settings.background {
        Background::Colour(_) => Vec::new(),
        Background::Image(img) => {
            let kx = f64::from(img.width()) / f64::from(width);
            (0..width * ss)
                .map(|sx| {
                    let (a, b, t) =
                        lerp_taps((f64::from(sx) + 0.5) / ssf * kx, i64::from(img.width()));
                    (a * 3, b * 3, t)
                })
                .collect()
        }
    };

    let row_len = width as usize * 3;
    // Every pixel's colour and depth is written by its band, so the buffers' old contents
    // do not matter: a reused buffer of the right size is taken as it is, otherwise zeroed
    // pages from the system, touched first by the band that fills them, in parallel (an
    // infinity fill here was a serial 8 MB pass and a twentieth of a photo's time).
    let pixels = width as usize * height as usize;
    let mut color = reuse.color.into_raw();
    if color.len() != pixels * 3 {
        color = vec![0u8; pixels * 3];
    }
    let mut depth = reuse.depth;
    if depth.len() != pixels {
        depth = vec![0.0; pixels];
    }
    color
        .par_chunks_mut(row_len * band_rows as usize)
        .zip(depth.par_chunks_mut(width as usize * band_rows as usize))
        .zip(bins.par_iter())
        .enumerate()
        // Each rayon job reuses one pair of sample buffers across its bands: a fresh
        // 200 kB pair per band cost a tenth of a frame in page faults.
        .for_each_init(
            SampleBuffers::default,
            |buffers, (band, ((color_out, depth_out), bin))| {
                let job = Band {
                    first_row: band as u32 * band_rows,
                    rows: (color_out.len() / row_len) as u32,
                    width,
                    height,
                    ss,
                    settings,
                    lights: &lights,
                    prepared: &prepared,
                    background_columns: &background_columns,
                    resolve,
                };
                job.run(bin, color_out, depth_out, buffers);
            },
        );
    // In reverse, so that the next render's first mesh takes back this one's buffer (the
    // pool is a stack) and no buffer has to grow to another mesh's size.
    for p in prepared.into_iter().rev() {
        setup_pool::keep(p.setups);
    }
    let color = RgbImage::from_raw(width, height, color)
        .ok_or_else(|| Error::Setting(format!("render: cannot build a {width}x{height} image")))?;
    Ok(Frame { color, depth })
}

/// Set-up buffers a render on this thread held, kept for the next render's meshes.
///
/// Why: a set-up is about 300 bytes, so a mesh's set-ups run to megabytes; a fresh buffer
/// per mesh and render is fresh memory from the system each time (malloc maps buffers
/// this large), and its page faults were three quarters of a synthetic photo pair's (about
/// 1 500 faults a pair, some 5% of its time). Per thread, so no locking; at most
/// [`KEPT_SETUP_BUFFERS`] are kept, so the memory held is a render's worth.
mod setup_pool {
    use super::Setup;
    use std::cell::RefCell;

    /// Buffers kept per thread: a render's meshes (the synthetic head has nine).
    pub(super) const KEPT_SETUP_BUFFERS: usize = 16;

    thread_local! {
        static KEPT: RefCell<Vec<Vec<Option<Setup>>>> = const { RefCell::new(Vec::new()) };
    }

    /// An empty buffer, with the capacity of one an earlier render on this thread used.
    pub(super) fn take() -> Vec<Option<Setup>> {
        KEPT.with(|k| k.borrow_mut().pop()).unwrap_or_default()
    }

    /// Keeps `buffer` (emptied) for a later [`take`].
    pub(super) fn keep(mut buffer: Vec<Option<Setup>>) {
        buffer.clear();
        KEPT.with(|k| {
            let mut kept = k.borrow_mut();
            if kept.len() < KEPT_SETUP_BUFFERS {
                kept.push(buffer);
            }
        });
    }
}

/// One band of output rows and what it needs.
struct Band<'a> {
    first_row: u32,
    rows: u32,
    width: u32,
    height: u32,
    ss: u32,
    settings: &'a RenderSettings,
    lights: &'a ResolvedLights,
    prepared: &'a [Prepared<'a>],
    /// Per sample column, an image background's two byte offsets and weight.
    background_columns: &'a [(usize, usize, f32)],
    /// How the visible samples are shaded (runs apply only at one sample a pixel).
    resolve: Resolve,
}

/// The (mesh, triangle) a sample shows after the depth test, meaningful only where the
/// sample's depth is finite (something was drawn). Eight bytes a sample: the weights are
/// recomputed from the triangle's [`Setup`] when the sample is shaded, which is cheaper
/// than storing them for every sample overdrawn.
type HitId = [u32; 2];

/// A triangle's surface as its shading needs it, gathered from its mesh once for a run of
/// samples that show it ([`Band::triangle_shading`]), in single precision as the shading
/// is.
struct TriangleShading<'a> {
    setup: &'a Setup,
    base: BaseColour<'a>,
    /// The three vertices' normals; `None` for an unlit mesh.
    normals: Option<[[f32; 3]; 3]>,
}

/// A triangle's material at its three vertices.
#[derive(Clone, Copy)]
enum BaseColour<'a> {
    Flat([f32; 3]),
    Vertex([[f32; 3]; 3]),
    Textured {
        texture: &'a RgbImage,
        /// The vertices' uvs in texels (u times the texture's width, v its height), so
        /// that a sample's texel position is the weighted sum, no scaling per sample.
        texels: [[f32; 2]; 3],
    },
}

impl BaseColour<'_> {
    /// The material's colour at perspective-correct weights `l`.
    #[inline(always)]
    fn at(&self, l: [f32; 3]) -> [f32; 3] {
        match *self {
            BaseColour::Flat(c) => c,
            BaseColour::Vertex(cs) => vertex_colour(&cs, l),
            BaseColour::Textured { texture, texels } => texture_colour(texture, &texels, l),
        }
    }
}

/// The vertex colours `cs` mixed by weights `l`.
#[inline(always)]
fn vertex_colour(cs: &[[f32; 3]; 3], l: [f32; 3]) -> [f32; 3] {
    [0, 1, 2].map(|k| l[0] * cs[0][k] + l[1] * cs[1][k] + l[2] * cs[2][k])
}

/// `texture` sampled bilinearly at the texel position the weights `l` give the vertices'
/// texel positions `texels`.
#[inline(always)]
fn texture_colour(texture: &RgbImage, texels: &[[f32; 2]; 3], l: [f32; 3]) -> [f32; 3] {
    let x = l[0] * texels[0][0] + l[1] * texels[1][0] + l[2] * texels[2][0];
    let y = l[0] * texels[0][1] + l[1] * texels[1][1] + l[2] * texels[2][1];
    bilinear(texture, x, y)
}

/// [`interpolate_normal`] of eight samples' weights `l`, lane by lane.
#[inline(always)]
fn interpolate_normal_lanes(ns: &[[f32; 3]; 3], l: &[f32x8; 3]) -> [f32x8; 3] {
    let axis = |k: usize| {
        f32x8::splat(ns[0][k]) * l[0]
            + f32x8::splat(ns[1][k]) * l[1]
            + f32x8::splat(ns[2][k]) * l[2]
    };
    [axis(0), axis(1), axis(2)]
}

/// [`vertex_colour`] of eight samples' weights `l`, lane by lane.
#[inline(always)]
fn vertex_colour_lanes(cs: &[[f32; 3]; 3], l: &[f32x8; 3]) -> [f32x8; 3] {
    let channel = |k: usize| {
        l[0] * f32x8::splat(cs[0][k])
            + l[1] * f32x8::splat(cs[1][k])
            + l[2] * f32x8::splat(cs[2][k])
    };
    [channel(0), channel(1), channel(2)]
}

/// [`texture_colour`] of the first `count` of eight samples' weights `l` (the texel
/// positions lane by lane, the bilinear lookups one by one; later lanes are black).
#[inline(always)]
fn texture_colour_lanes(
    texture: &RgbImage,
    texels: &[[f32; 2]; 3],
    l: &[f32x8; 3],
    count: usize,
) -> [f32x8; 3] {
    let at = |k: usize| {
        (l[0] * f32x8::splat(texels[0][k])
            + l[1] * f32x8::splat(texels[1][k])
            + l[2] * f32x8::splat(texels[2][k]))
        .to_array()
    };
    let (x, y) = (at(0), at(1));
    let mut c = [[0f32; LANES]; 3];
    for j in 0..count.min(LANES) {
        let [r, g, b] = bilinear(texture, x[j], y[j]);
        c[0][j] = r;
        c[1][j] = g;
        c[2][j] = b;
    }
    [f32x8::new(c[0]), f32x8::new(c[1]), f32x8::new(c[2])]
}

/// The vertex normals `ns` mixed by weights `l` (not normalised).
#[inline(always)]
fn interpolate_normal(ns: &[[f32; 3]; 3], l: [f32; 3]) -> [f32; 3] {
    [0, 1, 2].map(|k| ns[0][k] * l[0] + ns[1][k] * l[1] + ns[2][k] * l[2])
}

/// Signed doubled area of (a, b, p) in sample coordinates (y down).
#[inline(always)]
fn edge(a: &[f64; 4], b: &[f64; 4], px: f64, py: f64) -> f64 {
    (b[0] - a[0]) * (py - a[1]) - (b[1] - a[1]) * (px - a[0])
}

/// Samples tested beyond each end of a row's computed span: the span comes from the
/// edges' slopes, the exact test from the edge functions, and they may round apart.
const SPAN_MARGIN: f64 = 1.0;
/// [`SPAN_MARGIN`] in whole samples.
const SPAN_MARGIN_SAMPLES: i64 = SPAN_MARGIN as i64;
/// Height of an edge (samples) below which its crossing with a row is not used to cut
/// the row's span.
const NEAR_HORIZONTAL: f64 = 1e-6;

/// Which end of a row's span an edge bounds, and where it crosses row `py`:
/// `x = x0 + slope * (py - y0)`. Made once per triangle so that finding a row's span is
/// three multiply-adds, not three divisions.
#[derive(Clone, Copy)]
enum EdgeBound {
    /// Nearly horizontal: its crossing is ill-conditioned, left to the exact test rather
    /// than risk cutting the span short.
    None,
    /// The weight grows to the right: the span starts at the crossing.
    Left { x0: f64, y0: f64, slope: f64 },
    /// The weight falls to the right: the span ends at the crossing.
    Right { x0: f64, y0: f64, slope: f64 },
}

/// The three edges' bounds of triangle `v` (the edges of [`Setup::barycentrics`]).
fn edge_bounds(v: &[[f64; 4]; 3], inv_area: f64) -> [EdgeBound; 3] {
    [(1, 2), (2, 0), (0, 1)].map(|(i, j)| {
        let (a, b) = (&v[i], &v[j]);
        let dy = b[1] - a[1];
        if dy.abs() < NEAR_HORIZONTAL {
            return EdgeBound::None;
        }
        // The weight along a row is alpha + beta * px with beta = -dy * inv_area; it is
        // zero where the row meets the edge's line.
        let (x0, y0, slope) = (a[0], a[1], (b[0] - a[0]) / dy);
        if -dy * inv_area > 0.0 {
            EdgeBound::Left { x0, y0, slope }
        } else {
            EdgeBound::Right { x0, y0, slope }
        }
    })
}

/// A triangle's [`EdgeBound`]s as the lines `x = x0 + slope * (py - y0)` that start a
/// row's span and those that end it, each set padded to three with a line at minus
/// (start) or plus (end) infinity: finding a row's span is then the same six multiply-adds
/// and four comparisons for every triangle, with no branch on the kind of each edge (with
/// the whole-number rounding of the span's ends, 115 -> 101 M instructions for a clean
/// pair's depth passes, by callgrind). The span is the
/// per-edge one exactly: a padding line's crossing is the infinity the per-edge loop
/// starts from, and the maximum and minimum of finite crossings do not depend on order.
#[derive(Clone, Copy)]
struct RowBounds {
    /// Per end (start, end) and edge: x0, y0, slope.
    lines: [[[f64; 3]; 3]; 2],
}

impl RowBounds {
    fn new(bounds: [EdgeBound; 3]) -> RowBounds {
        let pad = |x0: f64| [x0, 0.0, 0.0];
        let mut lines = [[pad(f64::NEG_INFINITY); 3], [pad(f64::INFINITY); 3]];
        for (k, bound) in bounds.into_iter().enumerate() {
            match bound {
                EdgeBound::None => {}
                EdgeBound::Left { x0, y0, slope } => lines[0][k] = [x0, y0, slope],
                EdgeBound::Right { x0, y0, slope } => lines[1][k] = [x0, y0, slope],
            }
        }
        RowBounds { lines }
    }
}

/// The x range (sample coordinates) of row `py` where all three barycentric weights of a
/// triangle with edge bounds `bounds` are non-negative, or `None` when the row misses it.
#[inline(always)]
fn row_span(bounds: &RowBounds, py: f64) -> Option<(f64, f64)> {
    let cross = |[x0, y0, slope]: [f64; 3]| x0 + slope * (py - y0);
    // Plain comparisons rather than `f64::max` and `min`, whose NaN handling costs
    // instructions: a crossing is never NaN (a set-up's vertices are finite, a bound's
    // slope is finite, a padding line's crossing is an infinity).
    let larger = |a: f64, b: f64| if a > b { a } else { b };
    let smaller = |a: f64, b: f64| if a < b { a } else { b };
    let [starts, ends] = bounds.lines;
    let lo = larger(larger(cross(starts[0]), cross(starts[1])), cross(starts[2]));
    let hi = smaller(smaller(cross(ends[0]), cross(ends[1])), cross(ends[2]));
    (lo <= hi + 2.0 * SPAN_MARGIN).then_some((lo, hi))
}

/// `z` if it is nearer than the `held` depth; a NaN depth (degenerate input) never wins.
#[inline(always)]
fn nearer(z: f64, held: f64) -> Option<f64> {
    (z < held).then_some(z)
}

/// The depth test of one row span of a triangle: the samples of `zrow` (their hits in
/// `idrow`), with screen weights `b` at the first sample stepped by `step`, and a value
/// affine along the row (`value`, stepped by `value_step`: the depth or its inverse).
/// `wins(value, weights, held)` is the sample's new depth where it beats the `held` one.
/// Samples outside the triangle (a negative weight) are skipped.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn depth_span(
    zrow: &mut [f64],
    idrow: &mut [HitId],
    id: HitId,
    mut b: [f64; 3],
    step: &[f64; 3],
    mut value: f64,
    value_step: f64,
    wins: impl Fn(f64, [f64; 3], f64) -> Option<f64>,
) {
    for (z_here, hit) in zrow.iter_mut().zip(idrow.iter_mut()) {
        let (here, v) = (b, value);
        b = [b[0] + step[0], b[1] + step[1], b[2] + step[2]];
        value += value_step;
        if here[0] < 0.0 || here[1] < 0.0 || here[2] < 0.0 {
            continue;
        }
        if let Some(z) = wins(v, here, *z_here) {
            *z_here = z;
            *hit = id;
        }
    }
}

/// A band's depth and hit per sample, kept between the bands one job renders.
#[derive(Default)]
struct SampleBuffers {
    zbuf: Vec<f64>,
    ids: Vec<HitId>,
    /// The image background's rows last stretched across the frame.
    across: AcrossRows,
    /// The lit samples of the row being shaded (one sample a pixel).
    lit: LitSamples,
}

/// An image background's source rows interpolated across the frame's sample columns
/// ([`lerp2`] at each column's taps), the two most recently used, keyed by the row's byte
/// offset. Bilinear filtering mixes two such rows, and with the backdrop at a fraction of
/// the frame's size consecutive sample rows share their source rows: each row is
/// stretched once for all of them, not twice per sample, with the same values.
#[derive(Default)]
struct AcrossRows {
    /// The channels of each stretched row one after another (r, g, b of the first column,
    /// then the second's...), flat so that mixing two rows is one loop over plain floats,
    /// which the compiler vectorises.
    rows: [(Option<usize>, Vec<f32>); 2],
}

impl AcrossRows {
    /// The stretched source rows at byte offsets `a` and `b` of `raw` (for the sample
    /// columns' taps `columns`), made if not held.
    fn get(
        &mut self,
        raw: &[u8],
        columns: &[(usize, usize, f32)],
        a: usize,
        b: usize,
    ) -> (&[f32], &[f32]) {
        for (want, other) in [(a, b), (b, a)] {
            if self.rows.iter().any(|(held, _)| *held == Some(want)) {
                continue;
            }
            // Into the slot that does not hold the other row wanted.
            let slot = usize::from(self.rows[0].0 == Some(other));
            let (held, across) = &mut self.rows[slot];
            across.clear();
            across.extend(
                columns
                    .iter()
                    .flat_map(|&(left, right, ax)| lerp2(raw, want, [left, right], ax)),
            );
            *held = Some(want);
        }
        let slot = |want: usize| usize::from(self.rows[0].0 != Some(want));
        (&self.rows[slot(a)].1, &self.rows[slot(b)].1)
    }
}

impl Band<'_> {
    fn run(
        &self,
        bin: &[(u32, u32)],
        color_out: &mut [u8],
        depth_out: &mut [f64],
        buffers: &mut SampleBuffers,
    ) {
        let ss = self.ss as usize;
        let sw = self.width as usize * ss;
        let sh = self.rows as usize * ss;
        let y0 = self.first_row as usize * ss;
        let SampleBuffers {
            zbuf,
            ids,
            across,
            lit,
        } = buffers;
        // Only the depths are reset: a sample's id is read only where a triangle won its
        // depth test in this band (a finite depth), so stale ids from the job's previous
        // band are never seen, and a band's reset costs half the memory traffic.
        if ids.len() < sw * sh {
            ids.resize(sw * sh, [0, 0]);
        }
        if ss == 1 && self.resolve == Resolve::ByRuns {
            // One sample a pixel (the synthetic photos): the samples' depths are the
            // frame's, so the depth pass writes them in place (no band buffer to copy).
            depth_out.fill(f64::INFINITY);
            for &(mi, ti) in bin {
                self.raster_triangle(mi, ti, ids, depth_out, sw, sh, y0);
            }
            self.resolve_by_runs(depth_out, ids, across, lit, color_out);
            return;
        }
        zbuf.clear();
        zbuf.resize(sw * sh, f64::INFINITY);
        for &(mi, ti) in bin {
            self.raster_triangle(mi, ti, ids, zbuf, sw, sh, y0);
        }
        // Deferred shading: only the sample's final surface is shaded, once, and the
        // background only where no surface landed (a photo's head covers half the frame);
        // then the box average of each pixel's samples.
        let n = (ss * ss) as f32;
        let width = self.width as usize;
        for row in 0..self.rows as usize {
            let background_rows = self.background_rows(row);
            for col in 0..width {
                let mut sum = [0f32; 3];
                let mut near = f64::INFINITY;
                for (sy, &bg_row) in background_rows.iter().take(ss).enumerate() {
                    let srow = row * ss + sy;
                    for sx in 0..ss {
                        let scol = col * ss + sx;
                        let i = srow * sw + scol;
                        // Infinity is the reset depth: no triangle won this sample.
                        let c = if zbuf[i] == f64::INFINITY {
                            self.background(scol, bg_row)
                        } else {
                            let [mi, ti] = ids[i];
                            let py = (y0 + srow) as f64 + 0.5;
                            self.shade_sample(mi, ti, scol as f64 + 0.5, py)
                        };
                        for k in 0..3 {
                            sum[k] += c[k];
                        }
                        near = near.min(zbuf[i]);
                    }
                }
                let o = row * width + col;
                for k in 0..3 {
                    color_out[o * 3 + k] = to_byte(sum[k] / n);
                }
                depth_out[o] = near;
            }
        }
    }

    /// An image background's vertical taps (top and bottom byte offsets, weight) for each
    /// sample row of the band's output row `row`.
    fn background_rows(&self, row: usize) -> [(usize, usize, f32); MAX_SUPERSAMPLE as usize] {
        let mut taps = [(0usize, 0usize, 0f32); MAX_SUPERSAMPLE as usize];
        if let Background::Image(img) = &self.settings.background {
            let ss = self.ss as usize;
            let y0 = self.first_row as usize * ss;
            let ky = f64::from(img.height()) / f64::from(self.height);
            let stride = img.width() as usize * 3;
            for (sy, t) in taps.iter_mut().take(ss).enumerate() {
                let y = ((y0 + row * ss + sy) as f64 + 0.5) / f64::from(self.ss) * ky;
                let (a, b, w) = lerp_taps(y, i64::from(img.height()));
                *t = (a * stride, b * stride, w);
            }
        }
        taps
    }

    /// The deferred shading of a one-sample-a-pixel band whose depth pass left `zbuf`
    /// (the frame's depths) and `ids`: no averaging to do. Each row is walked in runs of
    /// samples showing the same triangle (or the background), so what a triangle's
    /// shading needs is gathered once per run rather than once per sample; the lit
    /// samples are then lit together ([`LitSamples`]). The arithmetic per sample is the
    /// general path's.
    fn resolve_by_runs(
        &self,
        zbuf: &[f64],
        ids: &[HitId],
        across: &mut AcrossRows,
        lit: &mut LitSamples,
        color_out: &mut [u8],
    ) {
        let sw = self.width as usize;
        for row in 0..self.rows as usize {
            let (zrow, idrow) = (&zbuf[row * sw..][..sw], &ids[row * sw..][..sw]);
            let py = (self.first_row as usize + row) as f64 + 0.5;
            let out = &mut color_out[row * sw * 3..][..sw * 3];
            let taps = self.background_rows(row)[0];
            lit.start_row(sw);
            let mut col = 0;
            while col < sw {
                let start = col;
                if zrow[col] == f64::INFINITY {
                    while col < sw && zrow[col] == f64::INFINITY {
                        col += 1;
                    }
                    self.background_run(start, taps, across, &mut out[start * 3..col * 3]);
                } else {
                    let id = idrow[col];
                    while col < sw && zrow[col] != f64::INFINITY && idrow[col] == id {
                        col += 1;
                    }
                    self.gather_run(id, start, col, py, out, lit);
                }
            }
            lit.light_into(self.lights, out);
        }
    }

    /// The background's colour at sample column `scol` of a sample row with image taps
    /// `(top, bottom, weight)`.
    #[inline]
    fn background(&self, scol: usize, (top, bottom, ay): (usize, usize, f32)) -> [f32; 3] {
        match &self.settings.background {
            Background::Colour(c) => c.map(f32::from),
            Background::Image(img) => {
                let (left, right, ax) = self.background_columns[scol];
                lerp4(img.as_raw(), [top, bottom], [left, right], ax, ay)
            }
        }
    }

    /// The background of the samples of one row from sample column `first` on, written
    /// as bytes into `out` (three per sample), as [`Band::background`] colours them.
    /// An image background's rows come stretched from `across` ([`AcrossRows`]).
    fn background_run(
        &self,
        first: usize,
        (top, bottom, ay): (usize, usize, f32),
        across: &mut AcrossRows,
        out: &mut [u8],
    ) {
        match &self.settings.background {
            Background::Colour(c) => {
                let c = c.map(|x| to_byte(f32::from(x)));
                for px in out.chunks_exact_mut(3) {
                    px.copy_from_slice(&c);
                }
            }
            Background::Image(img) => {
                let (top, bottom) = across.get(img.as_raw(), self.background_columns, top, bottom);
                // Channel by channel, what `mix_rows` does per pixel (the same bytes).
                mix_into_bytes(&top[first * 3..], &bottom[first * 3..], ay, out);
            }
        }
    }

    /// The samples of one row from sample column `first` to `end` (exclusive) that all
    /// show triangle `id` (sample row centre `py`): a lit triangle's go into `lit` with
    /// their normal and colour, an unlit one's are written as bytes into the row's `out`.
    fn gather_run(
        &self,
        [mi, ti]: HitId,
        first: usize,
        end: usize,
        py: f64,
        out: &mut [u8],
        lit: &mut LitSamples,
    ) {
        let Some(t) = self.triangle_shading(mi, ti) else {
            out[first * 3..end * 3].fill(0);
            return;
        };
        // The material is matched once per run, not per sample: each arm is its own loop.
        match t.base {
            BaseColour::Flat(c) => {
                let c = c.map(f32x8::splat);
                self.gather_run_with(&t, first, end, py, out, lit, |_, _| c)
            }
            BaseColour::Vertex(cs) => self.gather_run_with(&t, first, end, py, out, lit, |l, _| {
                vertex_colour_lanes(&cs, l)
            }),
            BaseColour::Textured { texture, texels } => {
                self.gather_run_with(&t, first, end, py, out, lit, |l, count| {
                    texture_colour_lanes(texture, &texels, l, count)
                })
            }
        }
    }

    /// [`Band::gather_run`] with the material's colour at the weights `l` of eight
    /// samples (the first `count` of them real) given by `base`. The screen weights are
    /// exact at the run's first sample and stepped along it (three additions a sample
    /// instead of three edge functions, drifting by ~1e-13 of a weight over a row, far
    /// below what the f32 shading resolves); the rest is done eight samples at a time, each
    /// lane going through the per-sample path's operations.
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    fn gather_run_with(
        &self,
        t: &TriangleShading,
        first: usize,
        end: usize,
        py: f64,
        out: &mut [u8],
        lit: &mut LitSamples,
        base: impl Fn(&[f32x8; 3], usize) -> [f32x8; 3],
    ) {
        let s = t.setup;
        let mut b = s.barycentrics(first as f64 + 0.5, py);
        let flip = if s.front_facing { 1.0 } else { -1.0 };
        let mut col = first;
        while col < end {
            let count = LANES.min(end - col);
            let mut w = [[0f32; LANES]; 3];
            // Lane `j` of each of the three weights' arrays.
            #[allow(clippy::needless_range_loop)]
            for j in 0..count {
                let l = s.perspective(b);
                b = [b[0] + s.step[0], b[1] + s.step[1], b[2] + s.step[2]];
                w[0][j] = l[0] as f32;
                w[1][j] = l[1] as f32;
                w[2][j] = l[2] as f32;
            }
            let l = [f32x8::new(w[0]), f32x8::new(w[1]), f32x8::new(w[2])];
            let c = base(&l, count);
            match &t.normals {
                Some(ns) => {
                    lit.push_lanes(col * 3, count, interpolate_normal_lanes(ns, &l), c, flip)
                }
                None => {
                    let (r, g, b) = (bytes(c[0]), bytes(c[1]), bytes(c[2]));
                    for (j, px) in out[col * 3..(col + count) * 3]
                        .chunks_exact_mut(3)
                        .enumerate()
                    {
                        px.copy_from_slice(&[r[j], g[j], b[j]]);
                    }
                }
            }
            col += count;
        }
    }

    /// The shaded colour of triangle `ti` of mesh `mi` at sample (px, py).
    #[inline]
    fn shade_sample(&self, mi: u32, ti: u32, px: f64, py: f64) -> [f32; 3] {
        match self.triangle_shading(mi, ti) {
            Some(t) => self.shade(&t, px, py),
            None => [0.0; 3],
        }
    }

    /// What shading triangle `ti` of mesh `mi` needs, gathered from its mesh; `None` for a
    /// triangle that was not drawn.
    #[inline(always)]
    fn triangle_shading(&self, mi: u32, ti: u32) -> Option<TriangleShading<'_>> {
        let p = self.prepared.get(mi as usize)?;
        let s = p.setups.get(ti as usize)?.as_ref()?;
        let idx = p.mesh.triangles.get(ti as usize)?.map(|i| i as usize);
        let base = match p.mesh.material {
            Material::Flat(c) => BaseColour::Flat(c.map(f32::from)),
            Material::VertexColours(cs) => BaseColour::Vertex(idx.map(|i| cs[i].map(f32::from))),
            Material::Textured { texture, uvs } => {
                let (w, h) = (f64::from(texture.width()), f64::from(texture.height()));
                BaseColour::Textured {
                    texture,
                    texels: idx.map(|i| [(uvs[i][0] * w) as f32, (uvs[i][1] * h) as f32]),
                }
            }
        };
        let normals = match p.mesh.shading {
            Shading::Lit => Some(idx.map(|i| {
                let n = &p.normals[i];
                [n.x as f32, n.y as f32, n.z as f32]
            })),
            Shading::Unlit => None,
        };
        Some(TriangleShading {
            setup: s,
            base,
            normals,
        })
    }

    #[allow(clippy::too_many_arguments)]
    fn raster_triangle(
        &self,
        mi: u32,
        ti: u32,
        ids: &mut [HitId],
        zbuf: &mut [f64],
        sw: usize,
        sh: usize,
        y0: usize,
    ) {
        let p = &self.prepared[mi as usize];
        let Some(Some(s)) = p.setups.get(ti as usize) else {
            return;
        };
        let v = &s.v;
        let xmin = v[0][0].min(v[1][0]).min(v[2][0]);
        let xmax = v[0][0].max(v[1][0]).max(v[2][0]);
        let ymin = v[0][1].min(v[1][1]).min(v[2][1]) - y0 as f64;
        let ymax = v[0][1].max(v[1][1]).max(v[2][1]) - y0 as f64;
        // Samples at centres c + 0.5 with c in [ceil(min - 0.5), floor(max - 0.5)].
        let c0 = ceil_fast(xmin - 0.5).max(0.0) as usize;
        let c1 = floor_fast(xmax - 0.5).min(sw as f64 - 1.0);
        let r0 = ceil_fast(ymin - 0.5).max(0.0) as usize;
        let r1 = floor_fast(ymax - 0.5).min(sh as f64 - 1.0);
        if c1 < 0.0 || r1 < 0.0 {
            return;
        }
        let (c1, r1) = (c1 as usize, r1 as usize);
        for row in r0..=r1 {
            let py = (y0 + row) as f64 + 0.5;
            // Only the row's span inside the triangle (and a sample either side for
            // rounding) goes through the exact test below: walking the whole bounding box
            // was most of a frame's time, and the exact test keeps every pixel as it was.
            let Some((lo, hi)) = row_span(&s.bounds, py) else {
                continue;
            };
            // In whole samples (an unbounded end, +-infinity, saturates and is then
            // clipped): the same columns as rounding and clipping in floating point, at a
            // fraction of the instructions.
            let lo = ceil_to_int(lo - 0.5)
                .saturating_sub(SPAN_MARGIN_SAMPLES)
                .max(c0 as i64);
            let hi = floor_to_int(hi - 0.5)
                .saturating_add(SPAN_MARGIN_SAMPLES)
                .min(c1 as i64);
            if lo > hi {
                continue;
            }
            // Both within 0..sw here (c0 >= 0, c1 < sw).
            let (lo, hi) = (lo as usize, hi as usize);
            let zrow = &mut zbuf[row * sw + lo..=row * sw + hi];
            let idrow = &mut ids[row * sw + lo..=row * sw + hi];
            // The weights at the span's first sample, exactly, then stepped along the row:
            // three additions a sample instead of three edge functions. Over a span of at
            // most a few thousand samples the steps drift by ~1e-12 of a weight, far below
            // the 1e-6 px at which a sample's side of an edge is ever tested.
            let b = s.barycentrics(lo as f64 + 0.5, py);
            let id = [mi, ti];
            if s.affine {
                // An orthographic triangle's depth is affine in x too: stepped along with
                // the weights (one addition a sample instead of three multiply-adds), from
                // the exact value at the span's start.
                depth_span(
                    zrow,
                    idrow,
                    id,
                    b,
                    &s.step,
                    s.depth(b),
                    s.depth_step,
                    |z, _, held| nearer(z, held),
                );
            } else if s.w_is_depth {
                // A perspective triangle's inverse depth is affine in x: stepped too, and
                // tested against the held depth by a multiplication (1 / q < z exactly
                // when q z > 1, both positive in front of the camera), so that the one
                // division a sample is only made where the sample wins.
                let q = b[0] * s.inv_w[0] + b[1] * s.inv_w[1] + b[2] * s.inv_w[2];
                depth_span(
                    zrow,
                    idrow,
                    id,
                    b,
                    &s.step,
                    q,
                    s.inv_depth_step,
                    |q, _, held| (q * held > 1.0).then(|| 1.0 / q),
                );
            } else {
                depth_span(zrow, idrow, id, b, &s.step, 0.0, 0.0, |_, b, held| {
                    nearer(s.depth(s.perspective(b)), held)
                });
            }
        }
    }

    /// The shaded colour of triangle `t` at sample (px, py).
    #[inline(always)]
    fn shade(&self, t: &TriangleShading, px: f64, py: f64) -> [f32; 3] {
        let s = t.setup;
        let l = s.perspective(s.barycentrics(px, py)).map(|w| w as f32);
        self.lit(t, l, t.base.at(l))
    }

    /// Colour `base` of triangle `t` at weights `l`, lit if its mesh is.
    #[inline(always)]
    fn lit(&self, t: &TriangleShading, l: [f32; 3], base: [f32; 3]) -> [f32; 3] {
        let Some(ns) = &t.normals else {
            return base;
        };
        // Two-sided lighting: the inside of the open mask is lit as seen.
        let flip = if t.setup.front_facing { 1.0 } else { -1.0 };
        light_sample(self.lights, interpolate_normal(ns, l), flip, base)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::{ModelPoint, PixelPoint};
    use crate::render::camera::{Orientation, Projection};
    use crate::render::shapes::{plane, uv_sphere};

    const WHITE: [u8; 3] = [255, 255, 255];
    const RED: [u8; 3] = [255, 0, 0];
    const BLUE: [u8; 3] = [0, 0, 255];

    fn exact(supersample: u32) -> RenderSettings {
        RenderSettings {
            supersample,
            background: Background::Colour([0, 0, 0]),
            ..RenderSettings::default()
        }
    }

    fn flat<'a>(shape: &'a crate::render::shapes::Shape, colour: [u8; 3]) -> Mesh<'a> {
        Mesh {
            positions: &shape.positions,
            triangles: &shape.triangles,
            material: Material::Flat(colour),
            shading: Shading::Unlit,
        }
    }

    fn oblique_cameras() -> Vec<Camera> {
        let o = Orientation::new(27.0, -11.0, 6.0);
        let t = ModelPoint::new(1.0, 2.0, 3.0);
        let c = PixelPoint::new(40.3, 37.8);
        vec![
            Camera::new(80, 70, o, t, c, Projection::Orthographic { scale: 1.7 }),
            Camera::new(
                80,
                70,
                o,
                t,
                c,
                Projection::Perspective {
                    focal: 120.0,
                    distance: 90.0,
                },
            ),
        ]
    }

    #[test]
    fn a_pixel_is_filled_exactly_when_its_centre_projects_inside_the_triangle() {
        let positions = vec![
            Vector3::new(-15.0, -10.0, 4.0),
            Vector3::new(14.0, -6.0, -9.0),
            Vector3::new(2.0, 17.0, 6.0),
        ];
        let triangles = vec![[0, 1, 2]];
        let mesh = Mesh {
            positions: &positions,
            triangles: &triangles,
            material: Material::Flat(WHITE),
            shading: Shading::Unlit,
        };
        for cam in oblique_cameras() {
            let frame = render(&[mesh], &cam, &exact(1)).unwrap();
            let q = positions
                .iter()
                .map(|p| cam.project(p).pixel)
                .collect::<Vec<_>>();
            let mut filled = 0;
            for (x, y, px) in frame.color.enumerate_pixels() {
                let (cx, cy) = (f64::from(x) + 0.5, f64::from(y) + 0.5);
                // Signed distances (px) of the centre to the three edges, positive inside.
                let side = |a: PixelPoint, b: PixelPoint| {
                    let cross = (b.x - a.x) * (cy - a.y) - (b.y - a.y) * (cx - a.x);
                    cross / a.distance(b)
                };
                let d = [side(q[0], q[1]), side(q[1], q[2]), side(q[2], q[0])];
                let orientation = if d.iter().sum::<f64>() < 0.0 {
                    -1.0
                } else {
                    1.0
                };
                let inside = d
                    .iter()
                    .map(|x| x * orientation)
                    .fold(f64::INFINITY, f64::min);
                if inside > 1e-6 {
                    assert_eq!(px.0, WHITE, "{x} {y} inside by {inside}");
                    filled += 1;
                } else if inside < -1e-6 {
                    assert_eq!(px.0, [0, 0, 0], "{x} {y} outside by {inside}");
                }
            }
            assert!(filled > 100, "{filled}");
        }
    }

    #[test]
    fn a_vertex_projected_by_project_lands_on_the_pixel_the_rasterizer_fills_for_it() {
        // A fine grid whose one marked vertex is red and all others black: the reddest pixel
        // is the one whose centre is nearest the vertex, i.e. the pixel containing it.
        let grid = plane([-20.0, 20.0], [-20.0, 20.0], 5.0, 10, 10);
        for cam in oblique_cameras() {
            // An interior vertex well inside its pixel, so that "nearest centre" is unique.
            let away = |x: f64| (0.2..0.8).contains(&x.fract());
            let marked = (0..grid.positions.len())
                .filter(|i| (1..10).contains(&(i % 11)) && (1..10).contains(&(i / 11)))
                .find(|&i| {
                    let q = cam.project(&grid.positions[i]).pixel;
                    away(q.x) && away(q.y)
                })
                .unwrap();
            let mut colours = vec![[0u8; 3]; grid.positions.len()];
            colours[marked] = RED;
            let mesh = Mesh {
                positions: &grid.positions,
                triangles: &grid.triangles,
                material: Material::VertexColours(&colours),
                shading: Shading::Unlit,
            };
            let frame = render(&[mesh], &cam, &exact(1)).unwrap();
            let q = cam.project(&grid.positions[marked]).pixel;
            let (best, _) = frame
                .color
                .enumerate_pixels()
                .map(|(x, y, p)| ((x, y), p.0[0]))
                .max_by_key(|&(_, r)| r)
                .unwrap();
            assert_eq!(best, (q.x.floor() as u32, q.y.floor() as u32), "{q:?}");
        }
    }

    #[test]
    fn the_near_triangle_hides_the_far_one_whatever_the_drawing_order() {
        let near = plane([-10.0, 10.0], [-10.0, 10.0], 10.0, 1, 1);
        let far = plane([-20.0, 20.0], [-20.0, 20.0], 0.0, 1, 1);
        let cam = Camera::front(60, 60, 1.0, PixelPoint::new(30.0, 30.0));
        for order in [
            [flat(&near, RED), flat(&far, BLUE)],
            [flat(&far, BLUE), flat(&near, RED)],
        ] {
            let frame = render(&order, &cam, &exact(2)).unwrap();
            assert_eq!(frame.color.get_pixel(30, 30).0, RED);
            assert_eq!(frame.color.get_pixel(15, 30).0, BLUE);
            assert_eq!(frame.color.get_pixel(2, 2).0, [0, 0, 0]);
            assert!((frame.depth_at(30, 30) + 10.0).abs() < 1e-9);
            assert!(frame.depth_at(15, 30).abs() < 1e-9);
            assert_eq!(frame.depth_at(2, 2), f64::INFINITY);
        }
    }

    #[test]
    fn a_perspective_depth_is_the_perspective_correct_depth_of_the_surface() {
        // A tilted plane under the oblique perspective camera: every filled pixel's depth
        // (from the stepped inverse depth) is the general path's depth at its centre.
        let mut shape = plane([-12.0, 12.0], [-10.0, 10.0], 0.0, 3, 2);
        for p in &mut shape.positions {
            p.z = 0.6 * p.x - 0.4 * p.y;
        }
        let cam = &oblique_cameras()[1];
        let frame = render(&[flat(&shape, WHITE)], cam, &exact(1)).unwrap();
        let screen: Vec<[f64; 4]> = shape
            .positions
            .iter()
            .map(|p| {
                let q = cam.project(p);
                [q.pixel.x, q.pixel.y, q.depth, q.depth]
            })
            .collect();
        let mut filled = 0;
        for row in 0..cam.height {
            for col in 0..cam.width {
                let got = frame.depth_at(col, row);
                if got == f64::INFINITY {
                    continue;
                }
                filled += 1;
                let (px, py) = (f64::from(col) + 0.5, f64::from(row) + 0.5);
                let want = shape
                    .triangles
                    .iter()
                    .filter_map(|t| Setup::new(t.map(|i| screen[i as usize])))
                    .map(|s| (s.barycentrics(px, py), s))
                    .filter(|(b, _)| b.iter().all(|&w| w >= -1e-9))
                    .map(|(b, s)| s.depth(s.perspective(b)))
                    .fold(f64::INFINITY, f64::min);
                assert!(
                    (got - want).abs() < 1e-9 * want.abs().max(1.0),
                    "pixel ({col}, {row}): depth {got}, the surface is at {want}"
                );
            }
        }
        assert!(filled > 300, "only {filled} pixels filled");
    }

    #[test]
    fn under_perspective_the_near_surface_hides_the_far_one_whatever_the_order() {
        // Two tilted planes a millimetre apart, the far one the smaller so that none of it
        // lies outside the near one's silhouette: the inverse-depth test keeps the near.
        let cam = &oblique_cameras()[1];
        // +1 or -1: the side of z = 0 the camera sees the planes from.
        let toward = -cam.view_direction().z.signum();
        let tilted = |offset: f64, half: f64| {
            let mut shape = plane([-half, half], [-half, half], 0.0, 4, 4);
            for p in &mut shape.positions {
                p.z = 0.3 * p.x + 0.2 * p.y + toward * offset;
            }
            shape
        };
        let (front, back) = (tilted(1.0, 12.0), tilted(0.0, 6.0));
        let mut seen = Vec::new();
        for order in [
            [flat(&front, RED), flat(&back, BLUE)],
            [flat(&back, BLUE), flat(&front, RED)],
        ] {
            let frame = render(&order, cam, &exact(1)).unwrap();
            let mut red = 0;
            for px in frame.color.pixels() {
                assert_ne!(px.0, BLUE, "the far plane showed through");
                red += usize::from(px.0 == RED);
            }
            seen.push((red, frame.depth));
        }
        assert!(
            seen[0].0 > 300,
            "only {} pixels of the near plane",
            seen[0].0
        );
        assert_eq!(seen[0], seen[1]);
    }

    /// Width in pixels of the non-black run along row `row`.
    fn run_width(frame: &Frame, row: u32) -> u32 {
        (0..frame.color.width())
            .filter(|&x| frame.color.get_pixel(x, row).0 != [0, 0, 0])
            .count() as u32
    }

    #[test]
    fn rendering_into_a_used_frame_gives_the_fresh_render() {
        let ball = uv_sphere(Vector3::new(0.0, 0.0, 0.0), 20.0, 12, 16);
        let wall = plane([-30.0, 30.0], [-30.0, 30.0], -5.0, 2, 2);
        let cam = Camera::front(70, 50, 1.0, PixelPoint::new(35.0, 25.0));
        let scene = [flat(&ball, RED), flat(&wall, BLUE)];
        let fresh = render(&scene, &cam, &exact(1)).unwrap();
        // A used frame of the same size (other pixels) and one of another size.
        let other = Camera::front(70, 50, 2.0, PixelPoint::new(10.0, 10.0));
        let same_size = render(&[flat(&wall, WHITE)], &other, &exact(1)).unwrap();
        let bigger = render(
            &scene,
            &Camera::front(90, 90, 1.0, PixelPoint::default()),
            &exact(1),
        )
        .unwrap();
        for used in [same_size, bigger, Frame::empty()] {
            let again = render_reusing(&scene, &cam, &exact(1), used).unwrap();
            assert_eq!(again.color, fresh.color);
            assert!(again
                .depth
                .iter()
                .zip(&fresh.depth)
                .all(|(a, b)| a.to_bits() == b.to_bits()));
            assert_eq!(again.depth.len(), fresh.depth.len());
        }
    }

    #[test]
    fn renders_on_one_thread_do_not_see_each_others_set_ups() {
        // The set-up buffers are kept per thread between renders: scenes of more, fewer and
        // differently sized meshes in turn still render as they do alone.
        let ball = uv_sphere(Vector3::new(0.0, 0.0, 0.0), 20.0, 12, 16);
        let fine = uv_sphere(Vector3::new(4.0, -3.0, 10.0), 9.0, 30, 40);
        let wall = plane([-30.0, 30.0], [-30.0, 30.0], -5.0, 2, 2);
        let cam = Camera::front(70, 50, 1.0, PixelPoint::new(35.0, 25.0));
        let scenes = [
            vec![flat(&ball, RED), flat(&wall, BLUE)],
            vec![flat(&fine, WHITE)],
            vec![flat(&wall, BLUE), flat(&fine, RED), flat(&ball, WHITE)],
        ];
        let alone: Vec<Frame> = scenes
            .iter()
            .map(|scene| {
                std::thread::scope(|t| {
                    t.spawn(|| render(scene, &cam, &exact(1)).unwrap())
                        .join()
                        .unwrap()
                })
            })
            .collect();
        for round in 0..2 {
            for (scene, want) in scenes.iter().zip(&alone).rev() {
                let got = render(scene, &cam, &exact(1)).unwrap();
                assert_eq!(&got, want, "round {round}");
            }
        }
    }

    #[test]
    fn perspective_shrinks_the_far_square_and_orthographic_does_not() {
        let near = plane([-10.0, 10.0], [-10.0, 10.0], 10.0, 1, 1);
        let far = plane([-10.0, 10.0], [-10.0, 10.0], -10.0, 1, 1);
        let (f, d) = (400.0, 100.0);
        let persp = Camera::new(
            200,
            200,
            Orientation::default(),
            ModelPoint::default(),
            PixelPoint::new(100.0, 100.0),
            Projection::Perspective {
                focal: f,
                distance: d,
            },
        );
        let ortho = Camera::front(200, 200, f / d, PixelPoint::new(100.0, 100.0));
        let w = |shape, cam: &Camera| {
            run_width(&render(&[flat(shape, WHITE)], cam, &exact(1)).unwrap(), 100)
        };
        // Pixel centres k + 0.5 within half the projected width of the image centre.
        let centres = |half: f64| {
            (0..200u32)
                .filter(|&k| (f64::from(k) + 0.5 - 100.0).abs() <= half)
                .count() as u32
        };
        assert_eq!(w(&near, &persp), centres(f * 10.0 / (d - 10.0)));
        assert_eq!(w(&far, &persp), centres(f * 10.0 / (d + 10.0)));
        assert!(w(&near, &persp) > w(&far, &persp) + 15);
        assert_eq!(w(&near, &ortho), 80);
        assert_eq!(w(&far, &ortho), 80);
    }

    #[test]
    fn texture_coordinates_are_interpolated_perspective_correctly() {
        // One quad (two triangles) seen steeply in perspective; the texture's black/white
        // boundary at u = 0.5 is the plane's x = 0 line, which affine interpolation would
        // put several pixels away.
        let quad = plane([-50.0, 50.0], [-20.0, 20.0], 0.0, 1, 1);
        let mut tex = RgbImage::from_pixel(64, 8, image::Rgb([0, 0, 0]));
        for y in 0..8 {
            for x in 32..64 {
                tex.put_pixel(x, y, image::Rgb(WHITE));
            }
        }
        let cam = Camera::new(
            200,
            100,
            Orientation::new(60.0, 0.0, 0.0),
            ModelPoint::default(),
            PixelPoint::new(100.0, 50.0),
            Projection::Perspective {
                focal: 150.0,
                distance: 70.0,
            },
        );
        let mesh = Mesh {
            positions: &quad.positions,
            triangles: &quad.triangles,
            material: Material::Textured {
                texture: &tex,
                uvs: &quad.uvs,
            },
            shading: Shading::Unlit,
        };
        let frame = render(&[mesh], &cam, &exact(1)).unwrap();
        let edge = cam.project(&Vector3::new(0.0, 0.0, 0.0)).pixel;
        let row = edge.y.floor() as u32;
        let probe = |dx: f64| frame.color.get_pixel((edge.x + dx).floor() as u32, row).0[0];
        assert!(
            probe(-2.0) < 40,
            "left of the boundary is black: {}",
            probe(-2.0)
        );
        assert!(
            probe(2.0) > 215,
            "right of the boundary is white: {}",
            probe(2.0)
        );
        // Affine interpolation would put the boundary at the projected quad's midpoint.
        let l = cam.project(&quad.positions[0]).pixel.x;
        let r = cam.project(&quad.positions[1]).pixel.x;
        assert!(
            ((l + r) / 2.0 - edge.x).abs() > 5.0,
            "the test must discriminate"
        );
    }

    #[test]
    fn a_texture_corner_appears_at_the_same_corner_of_the_picture() {
        let quad = plane([-20.0, 20.0], [-20.0, 20.0], 0.0, 1, 1);
        let mut tex = RgbImage::from_pixel(8, 8, image::Rgb([100, 100, 100]));
        tex.put_pixel(0, 0, image::Rgb(RED));
        let cam = Camera::front(40, 40, 1.0, PixelPoint::new(20.0, 20.0));
        let mesh = Mesh {
            positions: &quad.positions,
            triangles: &quad.triangles,
            material: Material::Textured {
                texture: &tex,
                uvs: &quad.uvs,
            },
            shading: Shading::Unlit,
        };
        let frame = render(&[mesh], &cam, &exact(1)).unwrap();
        assert_eq!(frame.color.get_pixel(1, 1).0, RED);
        for (x, y) in [(38, 1), (1, 38), (38, 38), (20, 20)] {
            assert_eq!(frame.color.get_pixel(x, y).0, [100, 100, 100], "{x} {y}");
        }
    }

    #[test]
    fn supersampling_averages_a_half_covered_pixel() {
        // The quad's left edge runs through the middle of column 10.
        let quad = plane([10.5, 30.0], [-30.0, 30.0], 0.0, 1, 1);
        let cam = Camera::front(40, 40, 1.0, PixelPoint::new(0.0, 20.0));
        let frame = render(&[flat(&quad, WHITE)], &cam, &exact(2)).unwrap();
        assert_eq!(frame.color.get_pixel(10, 20).0, [128, 128, 128]);
        assert_eq!(frame.color.get_pixel(9, 20).0, [0, 0, 0]);
        assert_eq!(frame.color.get_pixel(11, 20).0, WHITE);
    }

    #[test]
    fn back_face_culling_drops_triangles_seen_from_behind() {
        let mut quad = plane([-10.0, 10.0], [-10.0, 10.0], 0.0, 1, 1);
        let cam = Camera::front(40, 40, 1.0, PixelPoint::new(20.0, 20.0));
        let culled = RenderSettings {
            culling: Culling::BackFaces,
            ..exact(1)
        };
        let drawn = |q: &crate::render::shapes::Shape, s: &RenderSettings| {
            render(&[flat(q, WHITE)], &cam, s)
                .unwrap()
                .color
                .get_pixel(20, 20)
                .0
                == WHITE
        };
        assert!(drawn(&quad, &culled), "front faces stay");
        for t in &mut quad.triangles {
            t.swap(1, 2);
        }
        assert!(!drawn(&quad, &culled), "back faces go");
        assert!(drawn(&quad, &exact(1)), "no culling by default");
    }

    #[test]
    fn listing_a_closed_mesh_skips_only_back_faces_that_never_show() {
        let ball = uv_sphere(Vector3::new(0.0, 0.0, 0.0), 20.0, 16, 24);
        // A wall through the ball: only the ball's front half may cover it.
        let wall = plane([-40.0, 40.0], [-40.0, 40.0], -5.0, 2, 2);
        let cam = Camera::front(80, 80, 1.0, PixelPoint::new(40.0, 40.0));
        let meshes = [flat(&ball, RED), flat(&wall, BLUE)];
        let closed = RenderSettings {
            closed_meshes: vec![0],
            ..exact(1)
        };
        let plain = render(&meshes, &cam, &exact(1)).unwrap();
        let listed = render(&meshes, &cam, &closed).unwrap();
        assert_eq!(listed.color.as_raw(), plain.color.as_raw());
        assert!(listed
            .depth
            .iter()
            .zip(&plain.depth)
            .all(|(a, b)| a.to_bits() == b.to_bits()));
        // The culling is real: a bowl (the ball without its front half) shows its inside,
        // back faces, unless it is (wrongly) listed as closed.
        let mut bowl = ball.clone();
        bowl.triangles
            .retain(|t| t.iter().map(|&i| ball.positions[i as usize].z).sum::<f64>() < 0.0);
        let bowl_mesh = [flat(&bowl, RED)];
        let centre = |s: &RenderSettings| {
            render(&bowl_mesh, &cam, s)
                .unwrap()
                .color
                .get_pixel(40, 40)
                .0
        };
        assert_eq!(centre(&exact(1)), RED);
        assert_eq!(centre(&closed), [0, 0, 0]);
    }

    #[test]
    fn is_visible_agrees_with_occlusion() {
        let ball = uv_sphere(Vector3::new(0.0, 0.0, 20.0), 10.0, 12, 16);
        let wall = plane([-40.0, 40.0], [-40.0, 40.0], 0.0, 4, 4);
        let cam = Camera::new(
            120,
            120,
            Orientation::new(20.0, 10.0, 0.0),
            ModelPoint::new(0.0, 0.0, 10.0),
            PixelPoint::new(60.0, 60.0),
            Projection::Orthographic { scale: 1.4 },
        );
        let frame = render(&[flat(&ball, RED), flat(&wall, BLUE)], &cam, &exact(2)).unwrap();
        let tol = 0.5;
        // The ball's nearest point to the camera is visible, its far side is not.
        let towards = -cam.view_direction();
        let centre = Vector3::new(0.0, 0.0, 20.0);
        assert!(is_visible(&frame, &cam, &(centre + 10.0 * towards), tol));
        assert!(!is_visible(&frame, &cam, &(centre - 10.0 * towards), tol));
        // The wall behind the ball is hidden, the wall's corner region is not.
        let behind = centre - 20.0 / towards.z * towards;
        assert!(behind.z.abs() < 1e-9);
        assert!(!is_visible(&frame, &cam, &behind, tol));
        assert!(is_visible(
            &frame,
            &cam,
            &Vector3::new(-30.0, 30.0, 0.0),
            tol
        ));
        // Off the image.
        assert!(!is_visible(
            &frame,
            &cam,
            &Vector3::new(500.0, 0.0, 0.0),
            tol
        ));
    }

    #[test]
    fn the_same_scene_gives_the_same_bytes_whatever_the_bands() {
        let ball = uv_sphere(Vector3::new(0.0, 0.0, 0.0), 30.0, 20, 32);
        let tex = RgbImage::from_fn(64, 32, |x, y| {
            image::Rgb([(x * 4) as u8, (y * 8) as u8, ((x ^ y) * 5) as u8])
        });
        let mesh = Mesh {
            positions: &ball.positions,
            triangles: &ball.triangles,
            material: Material::Textured {
                texture: &tex,
                uvs: &ball.uvs,
            },
            shading: Shading::Lit,
        };
        let cam = Camera::framing(
            &ball.positions,
            crate::render::ViewPreset::ThreeQuarter(crate::geometry::Side::Left),
            97,
            83,
            0.05,
        )
        .unwrap();
        let base = render(&[mesh], &cam, &RenderSettings::default()).unwrap();
        for band_rows in [16, 1, 7, 200] {
            let s = RenderSettings {
                band_rows,
                ..RenderSettings::default()
            };
            let again = render(&[mesh], &cam, &s).unwrap();
            assert_eq!(
                again.color.as_raw(),
                base.color.as_raw(),
                "bands of {band_rows}"
            );
            assert!(again
                .depth
                .iter()
                .zip(&base.depth)
                .all(|(a, b)| a.to_bits() == b.to_bits()));
        }
    }

    #[test]
    fn shading_in_runs_agrees_with_the_general_path_to_a_level() {
        // Every material and shading, overlapping meshes, both backgrounds, an
        // orthographic and a perspective camera, one sample a pixel: the fast path (rows in
        // runs of one triangle, depths written in place) must match the general one (the
        // depths exactly, the colours to a level).
        let ball = uv_sphere(Vector3::new(0.0, 0.0, 0.0), 30.0, 20, 32);
        let small = uv_sphere(Vector3::new(12.0, 8.0, 25.0), 9.0, 10, 16);
        let sheet = plane([-40.0, 10.0], [-35.0, 5.0], 20.0, 6, 5);
        let tex = RgbImage::from_fn(64, 32, |x, y| {
            image::Rgb([(x * 4) as u8, (y * 8) as u8, ((x ^ y) * 5) as u8])
        });
        let colours: Vec<[u8; 3]> = (0..small.positions.len())
            .map(|i| [(i * 7 % 256) as u8, (i * 13 % 256) as u8, 90])
            .collect();
        let meshes = [
            Mesh {
                positions: &ball.positions,
                triangles: &ball.triangles,
                material: Material::Textured {
                    texture: &tex,
                    uvs: &ball.uvs,
                },
                shading: Shading::Lit,
            },
            Mesh {
                positions: &small.positions,
                triangles: &small.triangles,
                material: Material::VertexColours(&colours),
                shading: Shading::Lit,
            },
            Mesh {
                positions: &sheet.positions,
                triangles: &sheet.triangles,
                material: Material::Flat(RED),
                shading: Shading::Unlit,
            },
        ];
        let backdrop =
            RgbImage::from_fn(7, 5, |x, y| image::Rgb([(x * 30) as u8, (y * 50) as u8, 7]));
        for cam in oblique_cameras() {
            for background in [
                Background::Colour([9, 200, 31]),
                Background::Image(backdrop.clone()),
            ] {
                let settings = RenderSettings {
                    supersample: 1,
                    background,
                    lighting: Lighting {
                        sky: 0.4,
                        ..Lighting::default()
                    },
                    band_rows: 9,
                    ..RenderSettings::default()
                };
                let fast =
                    render_with(&meshes, &cam, &settings, Frame::empty(), Resolve::ByRuns).unwrap();
                let general =
                    render_with(&meshes, &cam, &settings, Frame::empty(), Resolve::BySample)
                        .unwrap();
                // The runs step the weights where the general path evaluates them: the
                // last bits may differ, so a channel may round the other way, by one level.
                let (a, b) = (fast.color.as_raw(), general.color.as_raw());
                let off = a.iter().zip(b).filter(|(x, y)| x != y).count();
                assert!(a.iter().zip(b).all(|(x, y)| x.abs_diff(*y) <= 1));
                assert!(off * 1000 <= a.len(), "{off} of {} values differ", a.len());
                assert!(fast
                    .depth
                    .iter()
                    .zip(&general.depth)
                    .all(|(a, b)| a.to_bits() == b.to_bits()));
                // Something of each mesh and of the background shows.
                let pixels: std::collections::HashSet<[u8; 3]> =
                    fast.color.pixels().map(|p| p.0).collect();
                assert!(
                    pixels.contains(&RED) && pixels.len() > 50,
                    "{}",
                    pixels.len()
                );
            }
        }
    }

    /// A sphere of radius 30 at the origin, for the shading tests.
    fn lit_ball() -> crate::render::shapes::Shape {
        uv_sphere(Vector3::new(0.0, 0.0, 0.0), 30.0, 24, 32)
    }

    fn white_lit(ball: &crate::render::shapes::Shape) -> Mesh<'_> {
        Mesh {
            positions: &ball.positions,
            triangles: &ball.triangles,
            material: Material::Flat(WHITE),
            shading: Shading::Lit,
        }
    }

    #[test]
    fn lambert_shading_is_brightest_where_the_surface_faces_the_light() {
        let ball = lit_ball();
        let mesh = white_lit(&ball);
        let settings = RenderSettings {
            lighting: Lighting {
                ambient: 0.1,
                sky: 0.0,
                lights: vec![DirectionalLight {
                    direction: Vector3::new(1.0, 0.0, 0.0),
                    intensity: 0.8,
                }],
                frame: LightFrame::Model,
                specular: 0.0,
                shininess: 1.0,
            },
            ..exact(1)
        };
        let cam = Camera::front(80, 80, 1.0, PixelPoint::new(40.0, 40.0));
        let frame = render(&[mesh], &cam, &settings).unwrap();
        let at = |x: u32| frame.color.get_pixel(x, 40).0[0];
        // Lit from +x (image right): right limb bright, centre ambient + ~0, left ambient.
        assert!(at(68) > 200, "{}", at(68));
        let ambient = (0.1 * 255.0_f64).round() as u8;
        assert!(at(40).abs_diff(ambient) <= 3, "{}", at(40));
        assert!(at(12).abs_diff(ambient) <= 1, "{}", at(12));
    }

    #[test]
    fn a_sky_ambient_lights_what_faces_up_and_leaves_what_faces_down_dark() {
        let ball = lit_ball();
        let mesh = white_lit(&ball);
        let lit = |sky: f64| {
            let settings = RenderSettings {
                lighting: Lighting {
                    ambient: 0.5,
                    sky,
                    lights: Vec::new(),
                    frame: LightFrame::Model,
                    specular: 0.0,
                    shininess: 1.0,
                },
                ..exact(1)
            };
            let cam = Camera::front(80, 80, 1.0, PixelPoint::new(40.0, 40.0));
            let frame = render(std::slice::from_ref(&mesh), &cam, &settings).unwrap();
            // Near the top (normal up), the centre (facing the camera), near the bottom.
            [14, 40, 66].map(|row| frame.color.get_pixel(40, row).0[0])
        };
        // Without the sky term the ambient is even.
        let even = lit(0.0);
        assert!(even.iter().all(|&v| v.abs_diff(128) <= 1), "{even:?}");
        // All from above: half the ambient facing sideways, little facing down.
        let [top, centre, bottom] = lit(1.0);
        assert!(top > 105, "{top}");
        assert!(centre.abs_diff(64) <= 3, "{centre}");
        assert!(bottom < 20, "{bottom}");
    }

    #[test]
    fn smooth_normals_of_a_sphere_point_outwards() {
        let ball = uv_sphere(Vector3::new(1.0, 2.0, 3.0), 5.0, 16, 24);
        let n = smooth_normals(&ball.positions, &ball.triangles);
        for (p, n) in ball.positions.iter().zip(&n).skip(25).take(300) {
            let radial = (p - Vector3::new(1.0, 2.0, 3.0)) / 5.0;
            assert!(n.dot(&radial) > 0.98, "{n:?} {radial:?}");
        }
    }

    #[test]
    fn a_background_image_is_stretched_to_the_frame() {
        let mut bg = RgbImage::new(2, 2);
        bg.put_pixel(0, 0, image::Rgb(RED));
        bg.put_pixel(1, 0, image::Rgb(BLUE));
        bg.put_pixel(0, 1, image::Rgb(WHITE));
        let cam = Camera::front(40, 20, 1.0, PixelPoint::default());
        let settings = RenderSettings {
            background: Background::Image(bg),
            ..RenderSettings::default()
        };
        let frame = render(&[], &cam, &settings).unwrap();
        assert_eq!(frame.color.get_pixel(0, 0).0, RED);
        assert_eq!(frame.color.get_pixel(39, 0).0, BLUE);
        assert_eq!(frame.color.get_pixel(0, 19).0, WHITE);
        assert_eq!(frame.color.get_pixel(39, 19).0, [0, 0, 0]);
        assert!(frame.depth.iter().all(|d| d.is_infinite()));
    }

    #[test]
    fn triangles_reaching_behind_a_perspective_camera_are_not_drawn() {
        let wall = plane([-10.0, 10.0], [-10.0, 10.0], 0.0, 1, 1);
        let mut through = wall.clone();
        through.positions[0].z = 200.0;
        let cam = Camera::new(
            40,
            40,
            Orientation::default(),
            ModelPoint::default(),
            PixelPoint::new(20.0, 20.0),
            Projection::Perspective {
                focal: 40.0,
                distance: 100.0,
            },
        );
        let frame = render(&[flat(&through, RED), flat(&wall, BLUE)], &cam, &exact(1)).unwrap();
        // Both triangles of the quad share vertex 0, behind the camera: neither is drawn,
        // and the wall behind shows.
        assert_eq!(frame.color.get_pixel(20, 20).0, BLUE);
        assert!(frame.color.pixels().all(|p| p.0 != RED));
    }

    #[test]
    fn a_mesh_with_too_few_uvs_is_refused_naming_the_mesh() {
        let quad = plane([-1.0, 1.0], [-1.0, 1.0], 0.0, 1, 1);
        let tex = RgbImage::new(2, 2);
        let mesh = Mesh {
            positions: &quad.positions,
            triangles: &quad.triangles,
            material: Material::Textured {
                texture: &tex,
                uvs: &quad.uvs[..2],
            },
            shading: Shading::Unlit,
        };
        let cam = Camera::front(4, 4, 1.0, PixelPoint::default());
        let err = render(&[flat(&quad, RED), mesh], &cam, &exact(1))
            .unwrap_err()
            .to_string();
        assert!(err.contains("mesh 1") && err.contains("2 uvs"), "{err}");
        let bad = RenderSettings {
            supersample: 0,
            ..exact(1)
        };
        assert!(render(&[], &cam, &bad).is_err());
    }

    #[test]
    fn the_whole_number_floor_and_ceiling_are_the_float_ones_and_saturate() {
        for x in [
            -3.5,
            -3.0,
            -0.0,
            0.0,
            0.2,
            2.0,
            2.5,
            1e15 + 0.5,
            -7e14 - 0.25,
        ] {
            assert_eq!(floor_to_int(x) as f64, floor_fast(x), "floor {x}");
            assert_eq!(ceil_to_int(x) as f64, ceil_fast(x), "ceil {x}");
        }
        assert_eq!(floor_to_int(f64::INFINITY), i64::MAX);
        assert_eq!(floor_to_int(f64::NEG_INFINITY), i64::MIN);
        assert_eq!(ceil_to_int(f64::NEG_INFINITY), i64::MIN + 1);
        assert_eq!(ceil_to_int(f64::INFINITY), i64::MAX);
        assert_eq!(floor_to_int(f64::NAN), 0);
    }

    #[test]
    fn a_row_span_from_the_padded_lines_is_the_per_edge_one() {
        // The span as the edges give it one by one, each bounding the start or the end.
        let per_edge = |bounds: &[EdgeBound; 3], py: f64| {
            let (mut lo, mut hi) = (f64::NEG_INFINITY, f64::INFINITY);
            for bound in bounds {
                match *bound {
                    EdgeBound::None => {}
                    EdgeBound::Left { x0, y0, slope } => lo = lo.max(x0 + slope * (py - y0)),
                    EdgeBound::Right { x0, y0, slope } => hi = hi.min(x0 + slope * (py - y0)),
                }
            }
            (lo <= hi + 2.0 * SPAN_MARGIN).then_some((lo, hi))
        };
        let mut state = 0x9e37_79b9_7f4a_7c15u64;
        let mut next = || {
            state = state
                .wrapping_mul(6_364_136_223_846_793_005)
                .wrapping_add(1);
            (state >> 11) as f64 / (1u64 << 53) as f64 * 40.0 - 20.0
        };
        let mut spans = 0;
        for t in 0..500 {
            let mut v = [0.0; 3].map(|_| [next(), next(), 1.0, 1.0]);
            // Some triangles with a horizontal edge (a bound left to the exact test).
            if t % 5 == 0 {
                v[1][1] = v[0][1];
            }
            let Some(setup) = Setup::new(v) else {
                continue;
            };
            let bounds = edge_bounds(&v, setup.inv_area);
            for row in -25..25 {
                let py = f64::from(row) + 0.5;
                let (got, want) = (row_span(&setup.bounds, py), per_edge(&bounds, py));
                assert_eq!(
                    got.map(|(a, b)| (a.to_bits(), b.to_bits())),
                    want.map(|(a, b)| (a.to_bits(), b.to_bits())),
                    "triangle {t} row {row}"
                );
                spans += usize::from(got.is_some());
            }
        }
        assert!(spans > 1000, "{spans}");
    }
}
