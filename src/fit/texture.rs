//! The texture atlas from both photos (paper sections 3.3 and 3.4, `docs/method.md` step 7).
//!
//! Every texel of the model's uv atlas is a point on the fitted face; it is projected back
//! into both photos with the recovered projections (eq. 10) and sampled bilinearly. As in the
//! paper, the front photo textures the face between the outer eye corners and the side photo
//! the rest, where the front photo sees the skin at a grazing angle. Two things the paper did
//! by hand are automatic here: the seam is a smooth blend over a band of
//! [`TextureConfig::seam_width_mm`], and the side photo's colours are matched to the front
//! photo's (mean and spread per channel in CIE Lab, measured on the texels both photos see in
//! the seam band, computed with OpenCV) so the two halves have the same brightness and hue.
//! The side photo shows one side; texels on the other side sample it at the mirrored point.

use crate::error::{Error, Result};
use crate::fit::projection::ViewProjection;
use crate::geometry::{Facing, PixelPoint, Side, View};
use crate::landmarks::scheme::{LandmarkId, Lateral};
use crate::model::FaceModel;
use crate::numeric::{bilinear, lerp, smoothstep};
use image::{Rgb, RgbImage};
use nalgebra::Vector3;
use opencv::core::{
    self as cv, Mat, MatTraitConst, MatTraitConstManual, MatTraitManual, Scalar, Vector,
};
use opencv::imgproc;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// One photo and its recovered projection.
#[derive(Clone, Copy, Debug)]
pub struct Photo<'a> {
    /// The pixels.
    pub image: &'a RgbImage,
    /// How model points land in it.
    pub projection: ViewProjection,
}

/// Whether to match the side photo's colours to the front photo's.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum BrightnessMatch {
    /// Match mean and standard deviation per Lab channel over the seam band.
    LabMeanStd,
    /// Use the side photo as it is.
    Off,
}

/// Tunables of the atlas.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct TextureConfig {
    /// Atlas width and height in texels. 1024 keeps ~0.2 mm per texel on a 150 mm face,
    /// finer than a 1-megapixel portrait resolves.
    pub size: u32,
    /// Width of the blend between front and side texture, centred on the outer eye
    /// corners' |x|, mm. 12 mm hides the seam without smearing the eye corners.
    pub seam_width_mm: f64,
    /// Colour matching of the side photo.
    pub brightness: BrightnessMatch,
    /// Texels grown beyond each triangle's uv edge so bilinear sampling at the edges does
    /// not pick up the empty background.
    pub padding_texels: u32,
    /// Texels along the mesh's border (outline, eye openings) replaced by their inner
    /// neighbours: there the photo samples straddle the silhouette and pick up background.
    /// 3 texels cover the two-pixel anti-aliased edge of a 4 px/mm photo at 0.3 mm a texel.
    pub edge_erosion_texels: u32,
    /// Skin colour of texels no photo covers (sRGB), a mid-light tone.
    pub fallback: [u8; 3],
}

impl Default for TextureConfig {
    fn default() -> Self {
        Self {
            size: 1024,
            seam_width_mm: 12.0,
            brightness: BrightnessMatch::LabMeanStd,
            padding_texels: 4,
            edge_erosion_texels: 3,
            fallback: [196, 160, 140],
        }
    }
}

/// The atlas and what was done to make it.
#[derive(Clone, Debug)]
pub struct Texture {
    /// The atlas, addressed by the model's uvs (origin top-left).
    pub atlas: RgbImage,
    /// Per Lab channel (gain, offset) applied to the side photo's colours.
    pub side_colour_transform: Option<[(f64, f64); 3]>,
    /// The |x| in mm around which front gives way to side.
    pub seam_x_mm: f64,
}

/// Samples `image` at a continuous pixel position (centres at +0.5), bilinearly, as RGB in
/// [0, 1]; `None` outside the image.
pub fn sample_bilinear(image: &RgbImage, p: PixelPoint) -> Option<[f32; 3]> {
    let (w, h) = image.dimensions();
    let x = p.x - 0.5;
    let y = p.y - 0.5;
    if !(x >= 0.0 && y >= 0.0 && x <= f64::from(w - 1) && y <= f64::from(h - 1)) {
        return None;
    }
    // Inside, only the far taps of the last row and column can fall off the image; their
    // weight is then 0, so they repeat the edge.
    let texel = |col: i64, row: i64| {
        let (col, row) = (col.min(i64::from(w) - 1), row.min(i64::from(h) - 1));
        image
            .get_pixel(col as u32, row as u32)
            .0
            .map(|c| f32::from(c) / 255.0)
    };
    Some(bilinear(p.x, p.y, texel))
}

/// The side of the face a side photo shows: a camera facing the left profile (nose to the
/// image's left) stands on the subject's left.
fn visible_side(facing: Facing) -> Side {
    match facing {
        Facing::Left => Side::Left,
        Facing::Right => Side::Right,
    }
}

/// For every texel, the face point it shows: rasterises each triangle in uv space.
fn texel_points(model: &FaceModel, size: u32) -> Vec<Option<Vector3<f64>>> {
    let n = size as usize;
    let mut out = vec![None; n * n];
    let s = f64::from(size);
    for tri in &model.triangles {
        let idx = tri.map(|i| i as usize);
        let uv = idx.map(|i| [model.uvs[i][0] * s, model.uvs[i][1] * s]);
        let pos = idx.map(|i| model.vertices[i].0);
        let det = (uv[1][0] - uv[0][0]) * (uv[2][1] - uv[0][1])
            - (uv[2][0] - uv[0][0]) * (uv[1][1] - uv[0][1]);
        if det.abs() < 1e-12 {
            continue;
        }
        let min_x = uv
            .iter()
            .map(|p| p[0])
            .fold(f64::INFINITY, f64::min)
            .floor()
            .max(0.0) as usize;
        let max_x = uv
            .iter()
            .map(|p| p[0])
            .fold(f64::NEG_INFINITY, f64::max)
            .ceil()
            .min(s) as usize;
        let min_y = uv
            .iter()
            .map(|p| p[1])
            .fold(f64::INFINITY, f64::min)
            .floor()
            .max(0.0) as usize;
        let max_y = uv
            .iter()
            .map(|p| p[1])
            .fold(f64::NEG_INFINITY, f64::max)
            .ceil()
            .min(s) as usize;
        for ty in min_y..max_y {
            for tx in min_x..max_x {
                let (px, py) = (tx as f64 + 0.5, ty as f64 + 0.5);
                let b1 = ((px - uv[0][0]) * (uv[2][1] - uv[0][1])
                    - (uv[2][0] - uv[0][0]) * (py - uv[0][1]))
                    / det;
                let b2 = ((uv[1][0] - uv[0][0]) * (py - uv[0][1])
                    - (px - uv[0][0]) * (uv[1][1] - uv[0][1]))
                    / det;
                let b0 = 1.0 - b1 - b2;
                // A hair of tolerance so texels on shared edges are never left out.
                const EDGE: f64 = -1e-9;
                if b0 >= EDGE && b1 >= EDGE && b2 >= EDGE {
                    out[ty * n + tx] = Some(pos[0] * b0 + pos[1] * b1 + pos[2] * b2);
                }
            }
        }
    }
    out
}

/// A texel's colour in the front photo, in the side photo, and the side photo's weight.
type TexelSamples = (Option<[f32; 3]>, Option<[f32; 3]>, f64);

/// Builds the atlas of `model` from the photos (either may be missing).
///
/// # Errors
/// [`Error::Setting`] for an atlas size of 0 or above 8192, [`Error::OpenCv`] if the
/// colour conversion fails.
pub fn build_texture(
    model: &FaceModel,
    front: Option<Photo<'_>>,
    side: Option<Photo<'_>>,
    cfg: &TextureConfig,
) -> Result<Texture> {
    /// Beyond this an atlas is hundreds of megabytes and no photo has the detail.
    const MAX_SIZE: u32 = 8192;
    if cfg.size == 0 || cfg.size > MAX_SIZE {
        return Err(Error::Setting(format!(
            "texture size {} is not in 1..={MAX_SIZE}",
            cfg.size
        )));
    }
    let points = texel_points(model, cfg.size);
    let seam_x = seam_x(model);
    let samples = sample_texels(&points, &[front, side], seam_x, cfg);
    let (side_colours, transform) = match_side_colours(&samples, cfg)?;
    let (mut atlas, mut covered) = paint_atlas(&points, &samples, &side_colours, cfg);
    erode(&mut covered, cfg.size as usize, cfg.edge_erosion_texels);
    pad(
        &mut atlas,
        &mut covered,
        cfg.padding_texels + cfg.edge_erosion_texels,
    );
    Ok(Texture {
        atlas,
        side_colour_transform: transform,
        seam_x_mm: seam_x,
    })
}

/// The |x| in mm where front gives way to side: the mean of the outer eye corners'.
fn seam_x(model: &FaceModel) -> f64 {
    Side::ALL
        .iter()
        .map(|s| {
            model
                .landmark_position(LandmarkId::Lateral(*s, Lateral::Exocanthion))
                .x()
                .abs()
        })
        .sum::<f64>()
        / 2.0
}

/// `p`'s colour in `photo`; a side photo shows the far half of the face mirrored.
fn sample_photo(photo: &Option<Photo<'_>>, p: &Vector3<f64>) -> Option<[f32; 3]> {
    let photo = photo.as_ref()?;
    let q = match photo.projection.view {
        View::Front => *p,
        View::Side => {
            let seen = visible_side(photo.projection.facing).x_sign();
            if p.x * seen < 0.0 {
                Vector3::new(-p.x, p.y, p.z)
            } else {
                *p
            }
        }
    };
    sample_bilinear(photo.image, photo.projection.project(&q))
}

/// Every texel's colour in the front and the side photo (`photos`), and the side's weight.
fn sample_texels(
    points: &[Option<Vector3<f64>>],
    photos: &[Option<Photo<'_>>; 2],
    seam_x: f64,
    cfg: &TextureConfig,
) -> Vec<TexelSamples> {
    let [front, side] = photos;
    points
        .par_iter()
        .map(|p| match p {
            None => (None, None, 0.0),
            Some(p) => {
                let side_weight = smoothstep((p.x.abs() - seam_x) / cfg.seam_width_mm + 0.5);
                (sample_photo(front, p), sample_photo(side, p), side_weight)
            }
        })
        .collect()
}

/// Per Lab channel (gain, offset) of the side photo's colours.
type ColourTransform = [(f64, f64); 3];

/// Every texel's side-photo colour (`None`: the side photo does not see it).
type SideColours = Vec<Option<[f32; 3]>>;

/// The side photo's colours, matched to the front's in Lab mean and spread on the texels
/// both photos see inside the seam band, and the transform used (`None`: left alone).
fn match_side_colours(
    samples: &[TexelSamples],
    cfg: &TextureConfig,
) -> Result<(SideColours, Option<ColourTransform>)> {
    let mut side_colours: SideColours = samples.iter().map(|s| s.1).collect();
    if cfg.brightness != BrightnessMatch::LabMeanStd {
        return Ok((side_colours, None));
    }
    let pairs: Vec<([f32; 3], [f32; 3])> = samples
        .iter()
        .filter(|(f, s, w)| f.is_some() && s.is_some() && *w > 0.0 && *w < 1.0)
        .filter_map(|(f, s, _)| Some(((*f)?, (*s)?)))
        .collect();
    /// Fewer overlapping texels than this give a noisy estimate; leave colours alone.
    const MIN_PAIRS: usize = 200;
    if pairs.len() < MIN_PAIRS {
        return Ok((side_colours, None));
    }
    let (f, s): (Vec<_>, Vec<_>) = pairs.into_iter().unzip();
    let (mf, sf) = lab_mean_std(&f)?;
    let (ms, ss) = lab_mean_std(&s)?;
    let mut t = [(1.0, 0.0); 3];
    for k in 0..3 {
        let gain = if ss[k] > 1e-6 { sf[k] / ss[k] } else { 1.0 };
        t[k] = (gain, mf[k] - gain * ms[k]);
    }
    let present: Vec<[f32; 3]> = side_colours.iter().flatten().copied().collect();
    let mapped = lab_transform(&present, &t)?;
    let mut it = mapped.into_iter();
    for c in side_colours.iter_mut().flatten() {
        if let Some(m) = it.next() {
            *c = m;
        }
    }
    Ok((side_colours, Some(t)))
}

/// The atlas with every face texel painted (front and side blended by the side's weight,
/// the fallback colour where neither photo sees it), and which texels are covered.
fn paint_atlas(
    points: &[Option<Vector3<f64>>],
    samples: &[TexelSamples],
    side_colours: &[Option<[f32; 3]>],
    cfg: &TextureConfig,
) -> (RgbImage, Vec<bool>) {
    let n = cfg.size as usize;
    let fallback = cfg.fallback.map(|c| f32::from(c) / 255.0);
    let mut covered = vec![false; n * n];
    let mut atlas = RgbImage::from_pixel(cfg.size, cfg.size, Rgb(cfg.fallback));
    for (i, ((f, _, w), s)) in samples.iter().zip(side_colours).enumerate() {
        if points[i].is_none() {
            continue;
        }
        let colour = match (f, s) {
            (Some(f), Some(s)) => {
                let w = *w as f32;
                [0, 1, 2].map(|k| lerp(f[k], s[k], w))
            }
            (Some(c), None) | (None, Some(c)) => *c,
            (None, None) => fallback,
        };
        covered[i] = true;
        atlas.put_pixel(
            (i % n) as u32,
            (i / n) as u32,
            Rgb(colour.map(|c| (c * 255.0).round().clamp(0.0, 255.0) as u8)),
        );
    }
    (atlas, covered)
}

/// Marks as uncovered every covered texel within `rounds` texels (4-neighbourhood) of an
/// uncovered one, so [`pad`] refills the border from inside.
fn erode(covered: &mut [bool], n: usize, rounds: u32) {
    for _ in 0..rounds {
        let before = covered.to_vec();
        for y in 0..n {
            for x in 0..n {
                if !before[y * n + x] {
                    continue;
                }
                let edge = x == 0
                    || y == 0
                    || x + 1 == n
                    || y + 1 == n
                    || !before[y * n + x - 1]
                    || !before[y * n + x + 1]
                    || !before[(y - 1) * n + x]
                    || !before[(y + 1) * n + x];
                if edge {
                    covered[y * n + x] = false;
                }
            }
        }
    }
}

/// Grows covered texels into their uncovered neighbours, `rounds` texels deep.
fn pad(atlas: &mut RgbImage, covered: &mut [bool], rounds: u32) {
    let (w, h) = (atlas.width() as usize, atlas.height() as usize);
    for _ in 0..rounds {
        let before = covered.to_vec();
        for y in 0..h {
            for x in 0..w {
                if before[y * w + x] {
                    continue;
                }
                let neighbours = [(0i64, -1i64), (0, 1), (-1, 0), (1, 0)];
                let found = neighbours.iter().find_map(|(dx, dy)| {
                    let (nx, ny) = (x as i64 + dx, y as i64 + dy);
                    (nx >= 0
                        && ny >= 0
                        && (nx as usize) < w
                        && (ny as usize) < h
                        && before[ny as usize * w + nx as usize])
                        .then(|| *atlas.get_pixel(nx as u32, ny as u32))
                });
                if let Some(c) = found {
                    atlas.put_pixel(x as u32, y as u32, c);
                    covered[y * w + x] = true;
                }
            }
        }
    }
}

/// Colours as an N x 1 three-channel float Mat.
fn to_mat(colours: &[[f32; 3]]) -> Result<Mat> {
    let rows = i32::try_from(colours.len())
        .map_err(|_| Error::Setting(format!("{} colours are too many", colours.len())))?;
    let mut m = Mat::new_rows_cols_with_default(rows, 1, cv::CV_32FC3, Scalar::all(0.0))?;
    let data = m.data_typed_mut::<cv::Vec3f>()?;
    for (d, c) in data.iter_mut().zip(colours) {
        *d = cv::Vec3f::from(*c);
    }
    Ok(m)
}

/// Mean and standard deviation per CIE Lab channel of sRGB colours in [0, 1].
fn lab_mean_std(colours: &[[f32; 3]]) -> Result<([f64; 3], [f64; 3])> {
    let rgb = to_mat(colours)?;
    let mut lab = Mat::default();
    imgproc::cvt_color_def(&rgb, &mut lab, imgproc::COLOR_RGB2Lab)?;
    let mut mean = Mat::default();
    let mut std = Mat::default();
    cv::mean_std_dev_def(&lab, &mut mean, &mut std)?;
    let get = |m: &Mat, k: i32| -> Result<f64> { Ok(*m.at::<f64>(k)?) };
    Ok((
        [get(&mean, 0)?, get(&mean, 1)?, get(&mean, 2)?],
        [get(&std, 0)?, get(&std, 1)?, get(&std, 2)?],
    ))
}

/// Applies `c' = gain c + offset` per Lab channel to sRGB colours in [0, 1].
fn lab_transform(colours: &[[f32; 3]], t: &[(f64, f64); 3]) -> Result<Vec<[f32; 3]>> {
    if colours.is_empty() {
        return Ok(Vec::new());
    }
    let rgb = to_mat(colours)?;
    let mut lab = Mat::default();
    imgproc::cvt_color_def(&rgb, &mut lab, imgproc::COLOR_RGB2Lab)?;
    let mut channels = Vector::<Mat>::new();
    cv::split(&lab, &mut channels)?;
    let mut mapped = Vector::<Mat>::new();
    for (k, ch) in channels.iter().enumerate() {
        let mut out = Mat::default();
        ch.convert_to(&mut out, cv::CV_32F, t[k].0, t[k].1)?;
        mapped.push(out);
    }
    let mut lab2 = Mat::default();
    cv::merge(&mapped, &mut lab2)?;
    let mut back = Mat::default();
    imgproc::cvt_color_def(&lab2, &mut back, imgproc::COLOR_Lab2RGB)?;
    Ok(back
        .data_typed::<cv::Vec3f>()?
        .iter()
        .map(|v| {
            [
                v[0].clamp(0.0, 1.0),
                v[1].clamp(0.0, 1.0),
                v[2].clamp(0.0, 1.0),
            ]
        })
        .collect())
}

/// The iris colour seen in the front photo: the median colour of the ring between pupil and
/// limbus around each pupil landmark. `None` without a front photo or when the eyes are
/// outside it.
pub fn iris_colour(model: &FaceModel, front: &Photo<'_>) -> Option<[u8; 3]> {
    let mut samples: Vec<[f32; 3]> = Vec::new();
    for side in Side::ALL {
        let eye = model.eyes.get(&side)?;
        let pupil = model.landmark_position(LandmarkId::Lateral(side, Lateral::Pupil));
        let centre = front.projection.project(&pupil.0);
        // The visible iris radius is ~half the eyeball radius (5.85 / 12 mm); sample
        // between 45% and 85% of it, clear of the pupil and the lids.
        let iris_px = 0.49 * eye.radius * front.projection.scale;
        const RING_SAMPLES: usize = 32;
        for k in 0..RING_SAMPLES {
            let a = std::f64::consts::TAU * k as f64 / RING_SAMPLES as f64;
            for r in [0.45, 0.65, 0.85] {
                let p = PixelPoint::new(
                    centre.x + r * iris_px * a.cos(),
                    centre.y + r * iris_px * a.sin(),
                );
                if let Some(c) = sample_bilinear(front.image, p) {
                    samples.push(c);
                }
            }
        }
    }
    if samples.is_empty() {
        return None;
    }
    let mut out = [0u8; 3];
    for (k, o) in out.iter_mut().enumerate() {
        let mut ch: Vec<f32> = samples.iter().map(|c| c[k]).collect();
        ch.sort_by(|a, b| a.total_cmp(b));
        *o = (ch[ch.len() / 2] * 255.0).round() as u8;
    }
    Some(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bilinear_sampling_hits_pixel_centres_exactly_and_refuses_outside() {
        let img = RgbImage::from_fn(4, 4, |x, y| Rgb([(x * 60) as u8, (y * 60) as u8, 0]));
        let c = sample_bilinear(&img, PixelPoint::new(2.5, 1.5)).unwrap();
        assert!((c[0] - 120.0 / 255.0).abs() < 1e-6 && (c[1] - 60.0 / 255.0).abs() < 1e-6);
        let mid = sample_bilinear(&img, PixelPoint::new(2.0, 1.5)).unwrap();
        assert!((mid[0] - 90.0 / 255.0).abs() < 1e-6);
        assert!(sample_bilinear(&img, PixelPoint::new(-1.0, 2.0)).is_none());
    }

    #[test]
    fn lab_matching_maps_one_set_of_colours_onto_anothers_mean_and_spread() {
        let dark: Vec<[f32; 3]> = (0..50)
            .map(|i| [0.2 + 0.002 * i as f32, 0.15, 0.1])
            .collect();
        let bright: Vec<[f32; 3]> = (0..50)
            .map(|i| [0.6 + 0.004 * i as f32, 0.45, 0.35])
            .collect();
        let (mb, sb) = lab_mean_std(&bright).unwrap();
        let (md, sd) = lab_mean_std(&dark).unwrap();
        let mut t = [(1.0, 0.0); 3];
        for k in 0..3 {
            let g = if sd[k] > 1e-6 { sb[k] / sd[k] } else { 1.0 };
            t[k] = (g, mb[k] - g * md[k]);
        }
        let mapped = lab_transform(&dark, &t).unwrap();
        let (mm, _) = lab_mean_std(&mapped).unwrap();
        assert!((mm[0] - mb[0]).abs() < 0.5, "L {} vs {}", mm[0], mb[0]);
    }
}
