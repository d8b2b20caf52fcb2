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

mod background;
mod band;
mod depth;
mod pool;
mod round;
mod sample;
mod scene;
mod setup;
mod shade;
#[cfg(test)]
mod tests;

pub(crate) use round::floor_fast;
pub(in crate::render) use round::to_byte;
pub use scene::{
    is_visible, Background, Culling, DirectionalLight, Frame, LightFrame, Lighting, Material, Mesh,
    RenderSettings, Shading, MAX_SUPERSAMPLE,
};

use super::camera::{Camera, NEAR_MM};
use super::lighting::ResolvedLights;
use crate::error::{Error, Result};
use band::{Band, SampleBuffers};
use image::RgbImage;
use nalgebra::Vector3;
use rayon::prelude::*;
use sample::lerp_taps;
use setup::{edge, Prepared, Setup};

pub use crate::model::smooth_normals;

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
    let prepared: Vec<Prepared> = meshes
        .iter()
        .enumerate()
        .map(|(index, mesh)| prepare(index, mesh, camera, settings))
        .collect();
    let lights = resolve_lights(&settings.lighting, camera);

    let (width, height) = (camera.width, camera.height);
    let band_rows = settings.band_rows.min(height);
    let bins = bin_triangles(&prepared, height, band_rows, ssf);
    let background_columns = background_columns(&settings.background, width, ss);

    let row_len = width as usize * 3;
    let (mut color, mut depth) = frame_buffers(reuse, width as usize * height as usize);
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
        pool::keep(p.setups);
    }
    let color = RgbImage::from_raw(width, height, color)
        .ok_or_else(|| Error::Setting(format!("render: cannot build a {width}x{height} image")))?;
    Ok(Frame { color, depth })
}

/// Mesh `index` of a render projected into sample coordinates, its triangles set up (or
/// culled) and, if lit, its smooth normals.
fn prepare<'a>(
    index: usize,
    mesh: &'a Mesh<'a>,
    camera: &Camera,
    settings: &RenderSettings,
) -> Prepared<'a> {
    let ssf = f64::from(settings.supersample);
    let perspective = camera.is_perspective();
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
    let mut setups = pool::take();
    setups.extend(mesh.triangles.iter().map(|t| {
        let v = t.map(|i| screen[i as usize]);
        if v.iter().any(|s| !s.iter().all(|c| c.is_finite())) {
            return None;
        }
        if perspective && v.iter().any(|s| s[2] < NEAR_MM) {
            return None;
        }
        // Culled before the rest of the set-up is made (half of a closed mesh's
        // triangles): the orientation is the sign of the area `Setup::new` computes, and a
        // degenerate triangle, culled or not, has no set-up either way.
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
}

/// `lighting` in single precision, its lights' directions (and the Blinn-Phong half
/// vectors towards `camera`) in model space, the shininess as a whole number if it is one.
fn resolve_lights(lighting: &Lighting, camera: &Camera) -> ResolvedLights {
    let to_world = |d: &Vector3<f64>| match lighting.frame {
        LightFrame::Camera => camera.camera_to_world_direction(d),
        LightFrame::Model => *d,
    };
    let single = |v: Vector3<f64>| [v.x as f32, v.y as f32, v.z as f32];
    ResolvedLights {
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
    }
}

/// Per band of `band_rows` output rows, the (mesh, triangle) pairs whose screen bounding
/// box touches it, in mesh order (`ssf` samples a pixel along each axis).
fn bin_triangles(
    prepared: &[Prepared],
    height: u32,
    band_rows: u32,
    ssf: f64,
) -> Vec<Vec<(u32, u32)>> {
    let bands = height.div_ceil(band_rows) as usize;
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
    bins
}

/// An image background's horizontal taps (byte offsets of the two texels, weight of the
/// second) per sample column of a frame `width` pixels wide at `ss` samples a pixel,
/// shared by every band; empty for a plain colour.
fn background_columns(background: &Background, width: u32, ss: u32) -> Vec<(usize, usize, f32)> {
    let ssf = f64::from(ss);
    match background {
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
    }
}

/// The colour and depth buffers of a frame of `pixels` pixels, `reuse`'s where they have
/// the size. Every pixel's colour and depth is written by its band, so the buffers' old
/// contents do not matter: a reused buffer of the right size is taken as it is, otherwise
/// zeroed pages from the system, touched first by the band that fills them, in parallel
/// (an infinity fill here was a serial 8 MB pass and a twentieth of a photo's time).
fn frame_buffers(reuse: Frame, pixels: usize) -> (Vec<u8>, Vec<f64>) {
    let mut color = reuse.color.into_raw();
    if color.len() != pixels * 3 {
        color = vec![0u8; pixels * 3];
    }
    let mut depth = reuse.depth;
    if depth.len() != pixels {
        depth = vec![0.0; pixels];
    }
    (color, depth)
}
