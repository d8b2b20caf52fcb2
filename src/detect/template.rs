//! Template matching of the front photo's corner-like points (canthi, alare, cheilion):
//! small average-appearance patches, made by this repo's own process
//! (`examples/make_templates/process.rs`, `cargo run --release --example make_templates`) from
//! synthetic renders, are compared with the photo by OpenCV's `matchTemplate`
//! (normalised correlation coefficient, `TM_CCOEFF_NORMED`) in a small window around the
//! cue-based estimate, at the face's scale and roll.
//!
//! Why templates on top of the edge cues: a corner is where several edges meet, and a
//! single ray's strongest change (what [`super::scan`] measures) can stop at a lash, a
//! crease or a shadow; a 2D patch sees the whole local configuration at once. Both sides
//! share one template (the left is sampled mirrored, columns always running outwards from
//! the midline), and every patch is normalised to zero mean and unit variance, so neither
//! skin tone nor exposure matter. Gradient-magnitude templates are made too: they keep the
//! edges' layout and drop the shading, which transfers better from renders to real light.
//!
//! The templates are embedded in the binary (`include_bytes!`), so detection works from any
//! directory.

use super::front::{Found, FrontCtx};
use super::plane::Plane;
use crate::error::Result;
use crate::geometry::{PixelPoint, Side};
use crate::landmarks::scheme::{LandmarkId, Lateral};
use image::RgbImage;
use std::sync::OnceLock;

/// The appearance a template records.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum TemplateKind {
    /// Normalised grey levels.
    Intensity,
    /// Normalised gradient magnitude of the grey levels.
    Gradient,
}

impl TemplateKind {
    /// Both kinds, in file order.
    pub const ALL: [TemplateKind; 2] = [TemplateKind::Intensity, TemplateKind::Gradient];

    /// The file-name suffix (`""` or `"_gradient"`).
    pub fn suffix(self) -> &'static str {
        match self {
            TemplateKind::Intensity => "",
            TemplateKind::Gradient => "_gradient",
        }
    }
}

/// One template's geometry: which point, how large a patch around it and how finely
/// sampled. The point is at the patch's centre.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TemplateSpec {
    /// The lateral point (both sides share the template; the left is mirrored).
    pub point: Lateral,
    /// Side of the square patch, in outer-eye-corner distances (iod).
    pub size_iod: f64,
    /// Pixels per side of the template.
    pub pixels: usize,
}

impl TemplateSpec {
    /// The file stem, e.g. `exocanthion` or `exocanthion_gradient`.
    pub fn file_stem(&self, kind: TemplateKind) -> String {
        format!("{}{}", self.point.name(), kind.suffix())
    }

    /// Image pixels between two template pixels, for a face whose iod is `iod` pixels.
    pub fn step(&self, iod: f64) -> f64 {
        self.size_iod * iod / self.pixels as f64
    }
}

/// Template side in pixels: 32 samples over a ~20 mm patch is ~0.7 mm per sample, finer
/// than a canthus's or a mouth corner's blur in a portrait.
const PIXELS: usize = 32;

/// The templates made and used. Sizes: an eye is ~0.33 iod wide, so a 0.22 iod patch around
/// a canthus holds the corner, part of the eye opening and the skin beyond; the nose wing's
/// edge and the mouth corner are read in a 0.25 iod patch (wing and cheek, the lips' ends
/// and the skin around them).
pub const SPECS: [TemplateSpec; 4] = [
    TemplateSpec {
        point: Lateral::Exocanthion,
        size_iod: 0.22,
        pixels: PIXELS,
    },
    TemplateSpec {
        point: Lateral::Endocanthion,
        size_iod: 0.22,
        pixels: PIXELS,
    },
    TemplateSpec {
        point: Lateral::Alare,
        size_iod: 0.25,
        pixels: PIXELS,
    },
    TemplateSpec {
        point: Lateral::Cheilion,
        size_iod: 0.25,
        pixels: PIXELS,
    },
];

/// Grey level of a normalised value of 0 in the stored PNGs.
pub const STORED_ZERO: f64 = 128.0;
/// Grey levels per standard deviation in the stored PNGs: +-3 standard deviations fit
/// in 8 bits (the few values beyond are clipped; correlation hardly notices).
pub const STORED_SCALE: f64 = 42.0;

/// Blur before sampling, as a fraction of the sampling step: half a step is the usual
/// anti-aliasing for resampling (the Gaussian's cut-off near the new Nyquist frequency).
const ANTI_ALIAS: f64 = 0.5;
/// Blurs narrower than this (pixels) are skipped: they do not change 8-bit values.
const MIN_BLUR: f64 = 0.3;
/// The blur's reach in standard deviations (its window margin).
const BLUR_REACH: f64 = 3.0;
/// Standard deviations below this count as a flat patch (grey levels or gradient units):
/// nothing to correlate with.
const FLAT: f64 = 1e-3;

/// Luma of `rgb` in the pixel window [x0, x1) x [y0, y1) (clipped), and the window's origin.
fn luma_window(rgb: &RgbImage, x0: f64, y0: f64, x1: f64, y1: f64) -> (Plane, (f64, f64)) {
    let (w, h) = (i64::from(rgb.width()), i64::from(rgb.height()));
    let xa = (x0.floor() as i64).clamp(0, w - 1);
    let ya = (y0.floor() as i64).clamp(0, h - 1);
    let xb = (x1.ceil() as i64).clamp(xa + 1, w);
    let yb = (y1.ceil() as i64).clamp(ya + 1, h);
    let mut p = Plane::filled((xb - xa) as usize, (yb - ya) as usize, 0.0);
    for y in ya..yb {
        for x in xa..xb {
            let v = super::plane::luma(rgb.get_pixel(x as u32, y as u32).0);
            p.set((x - xa) as usize, (y - ya) as usize, v);
        }
    }
    (p, (xa as f64, ya as f64))
}

/// A sampling grid on the photo: `cols` x `rows` samples `step` pixels apart, columns along
/// the unit vector `u` and rows along `v`, centred on `centre`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Grid {
    /// The grid's centre, photo pixels.
    pub centre: PixelPoint,
    /// Unit vector along the columns.
    pub u: (f64, f64),
    /// Unit vector along the rows.
    pub v: (f64, f64),
    /// Pixels between samples.
    pub step: f64,
    /// Samples per row.
    pub cols: usize,
    /// Rows.
    pub rows: usize,
}

impl Grid {
    /// The photo position of sample (i, j) (column, row; continuous).
    pub fn at(&self, i: f64, j: f64) -> PixelPoint {
        let a = (i + 0.5 - self.cols as f64 / 2.0) * self.step;
        let b = (j + 0.5 - self.rows as f64 / 2.0) * self.step;
        PixelPoint::new(
            self.centre.x + a * self.u.0 + b * self.v.0,
            self.centre.y + a * self.u.1 + b * self.v.1,
        )
    }

    /// The photo's luma on the grid, anti-aliased for the step: only the window the grid
    /// covers is converted and blurred, so the cost is the patch's, not the photo's.
    ///
    /// # Errors
    /// [`Plane::blurred`]'s.
    pub fn sample(&self, rgb: &RgbImage) -> Result<Plane> {
        let sigma = ANTI_ALIAS * self.step;
        let corners = [
            self.at(-0.5, -0.5),
            self.at(self.cols as f64 - 0.5, -0.5),
            self.at(-0.5, self.rows as f64 - 0.5),
            self.at(self.cols as f64 - 0.5, self.rows as f64 - 0.5),
        ];
        let margin = BLUR_REACH * sigma + 2.0;
        let x0 = corners.iter().map(|p| p.x).fold(f64::MAX, f64::min) - margin;
        let x1 = corners.iter().map(|p| p.x).fold(f64::MIN, f64::max) + margin;
        let y0 = corners.iter().map(|p| p.y).fold(f64::MAX, f64::min) - margin;
        let y1 = corners.iter().map(|p| p.y).fold(f64::MIN, f64::max) + margin;
        let (win, (ox, oy)) = luma_window(rgb, x0, y0, x1, y1);
        let win = if sigma >= MIN_BLUR {
            win.blurred(sigma)?
        } else {
            win
        };
        let mut out = Plane::filled(self.cols, self.rows, 0.0);
        for j in 0..self.rows {
            for i in 0..self.cols {
                let p = self.at(i as f64, j as f64);
                out.set(i, j, win.sample(p.x - ox, p.y - oy));
            }
        }
        Ok(out)
    }
}

/// Gradient magnitude by central differences (one-sided at the border), per sample.
pub fn gradient_magnitude(p: &Plane) -> Plane {
    let mut out = Plane::filled(p.width, p.height, 0.0);
    for y in 0..p.height as i64 {
        for x in 0..p.width as i64 {
            let gx = (p.at(x + 1, y) - p.at(x - 1, y)) * 0.5;
            let gy = (p.at(x, y + 1) - p.at(x, y - 1)) * 0.5;
            out.set(x as usize, y as usize, gx.hypot(gy));
        }
    }
    out
}

/// The plane in the template's kind (grey levels or their gradient magnitude).
pub fn in_kind(p: Plane, kind: TemplateKind) -> Plane {
    match kind {
        TemplateKind::Intensity => p,
        TemplateKind::Gradient => gradient_magnitude(&p),
    }
}

/// `p` shifted and scaled to zero mean and unit variance; `None` when it is flat.
pub fn normalised(p: &Plane) -> Option<Plane> {
    let n = p.data.len() as f64;
    if n == 0.0 {
        return None;
    }
    let mean = p.data.iter().map(|&v| f64::from(v)).sum::<f64>() / n;
    let var = p
        .data
        .iter()
        .map(|&v| (f64::from(v) - mean).powi(2))
        .sum::<f64>()
        / n;
    let sd = var.sqrt();
    if sd < FLAT {
        return None;
    }
    Some(Plane {
        width: p.width,
        height: p.height,
        data: p
            .data
            .iter()
            .map(|&v| ((f64::from(v) - mean) / sd) as f32)
            .collect(),
    })
}

/// The shipped templates, embedded: (file stem, PNG bytes), in [`SPECS`] x
/// [`TemplateKind::ALL`] order.
const EMBEDDED: [(&str, &[u8]); 8] = [
    (
        "exocanthion",
        include_bytes!("../../templates/detect/exocanthion.png"),
    ),
    (
        "exocanthion_gradient",
        include_bytes!("../../templates/detect/exocanthion_gradient.png"),
    ),
    (
        "endocanthion",
        include_bytes!("../../templates/detect/endocanthion.png"),
    ),
    (
        "endocanthion_gradient",
        include_bytes!("../../templates/detect/endocanthion_gradient.png"),
    ),
    ("alare", include_bytes!("../../templates/detect/alare.png")),
    (
        "alare_gradient",
        include_bytes!("../../templates/detect/alare_gradient.png"),
    ),
    (
        "cheilion",
        include_bytes!("../../templates/detect/cheilion.png"),
    ),
    (
        "cheilion_gradient",
        include_bytes!("../../templates/detect/cheilion_gradient.png"),
    ),
];

/// A decoded template.
#[derive(Clone, Debug, PartialEq)]
pub struct Template {
    /// Its geometry.
    pub spec: TemplateSpec,
    /// What it records.
    pub kind: TemplateKind,
    /// Its samples as stored (grey levels), `pixels` x `pixels`.
    pub plane: Plane,
}

/// Decodes a stored template PNG; `None` when it is not a `pixels`-square 8-bit image.
fn decode(bytes: &[u8], spec: TemplateSpec, kind: TemplateKind) -> Option<Template> {
    let img = image::load_from_memory(bytes).ok()?.to_luma8();
    if img.width() as usize != spec.pixels || img.height() as usize != spec.pixels {
        return None;
    }
    let mut plane = Plane::filled(spec.pixels, spec.pixels, 0.0);
    for (x, y, p) in img.enumerate_pixels() {
        plane.set(x as usize, y as usize, f32::from(p.0[0]));
    }
    Some(Template { spec, kind, plane })
}

/// The embedded templates, decoded once. A template that does not decode to its spec's
/// size is left out (the point then keeps its cue-based estimate): a build with a broken
/// template file still detects.
pub fn shipped() -> &'static [Template] {
    static CELL: OnceLock<Vec<Template>> = OnceLock::new();
    CELL.get_or_init(|| {
        let mut out = Vec::new();
        for spec in SPECS {
            for kind in TemplateKind::ALL {
                let stem = spec.file_stem(kind);
                if let Some((_, bytes)) = EMBEDDED.iter().find(|(s, _)| *s == stem) {
                    out.extend(decode(bytes, spec, kind));
                }
            }
        }
        out
    })
}

/// Which template, if any, refines a point.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Use {
    /// The cue-based estimate stands.
    Off,
    /// Matched with the template of this kind.
    On(TemplateKind),
}

/// Tunables of template refinement.
#[derive(Clone, Debug, PartialEq)]
pub struct TemplateConfig {
    /// Outer eye corner.
    pub exocanthion: Use,
    /// Inner eye corner.
    pub endocanthion: Use,
    /// Nose wing.
    pub alare: Use,
    /// Mouth corner.
    pub cheilion: Use,
    /// How far from the cue-based estimate the template's peak is sought (iod).
    pub reach: f64,
    /// Correlation at or above which the template's peak is taken outright.
    pub strong: f64,
    /// Correlation at or below which the template is ignored; between the two the point
    /// moves part of the way, in proportion.
    pub weak: f64,
}

impl Default for TemplateConfig {
    /// Every point matched with gradient templates; a reach of 0.08 iod (~7 mm), twice the
    /// cues' typical error at these points; the peak taken outright at a correlation of
    /// 0.7 (a clear match of a 32 x 32 patch) and ignored at 0.3 (what unrelated skin
    /// texture reaches).
    fn default() -> Self {
        Self {
            exocanthion: Use::On(TemplateKind::Gradient),
            endocanthion: Use::On(TemplateKind::Gradient),
            alare: Use::On(TemplateKind::Gradient),
            cheilion: Use::On(TemplateKind::Gradient),
            reach: 0.08,
            strong: 0.7,
            weak: 0.3,
        }
    }
}

impl TemplateConfig {
    /// Every point left to its cues (the defaults' thresholds kept).
    pub fn off() -> Self {
        Self {
            exocanthion: Use::Off,
            endocanthion: Use::Off,
            alare: Use::Off,
            cheilion: Use::Off,
            ..Self::default()
        }
    }

    /// The setting for `point` (`Off` for points without a template).
    pub fn use_for(&self, point: Lateral) -> Use {
        match point {
            Lateral::Exocanthion => self.exocanthion,
            Lateral::Endocanthion => self.endocanthion,
            Lateral::Alare => self.alare,
            Lateral::Cheilion => self.cheilion,
            _ => Use::Off,
        }
    }
}

/// The best match of `template` anywhere in `window` (sampled to cover the template plus
/// the search reach on every side): (offset of the match's centre from the window's centre
/// in template pixels, sub-pixel; correlation).
///
/// # Errors
/// OpenCV failures.
fn best_match(window: &Plane, template: &Plane) -> opencv::Result<Option<((f64, f64), f64)>> {
    use opencv::core::{Mat, MatTraitConst, MatTraitConstManual};
    let img =
        Mat::new_rows_cols_with_data(window.height as i32, window.width as i32, &window.data)?;
    let tpl = Mat::new_rows_cols_with_data(
        template.height as i32,
        template.width as i32,
        &template.data,
    )?;
    let mut result = Mat::default();
    opencv::imgproc::match_template(
        &img,
        &tpl,
        &mut result,
        opencv::imgproc::TM_CCOEFF_NORMED,
        &opencv::core::no_array(),
    )?;
    let (rw, rh) = (result.cols() as usize, result.rows() as usize);
    let r = result.data_typed::<f32>()?;
    if r.len() != rw * rh || rw == 0 || rh == 0 {
        return Ok(None);
    }
    let at = |x: usize, y: usize| f64::from(r[y * rw + x]);
    let mut best = (0usize, 0usize, f64::MIN);
    for y in 0..rh {
        for x in 0..rw {
            let v = at(x, y);
            // NaN (a flat window) never wins.
            if v > best.2 {
                best = (x, y, v);
            }
        }
    }
    let (bx, by, score) = best;
    if score == f64::MIN {
        return Ok(None);
    }
    // Sub-pixel peak: a parabola through the peak and its neighbours on each axis.
    let refine = |l: f64, c: f64, h: f64| {
        let d = l - 2.0 * c + h;
        if d < 0.0 {
            (0.5 * (l - h) / d).clamp(-0.5, 0.5)
        } else {
            0.0
        }
    };
    let dx = if bx > 0 && bx + 1 < rw {
        refine(at(bx - 1, by), score, at(bx + 1, by))
    } else {
        0.0
    };
    let dy = if by > 0 && by + 1 < rh {
        refine(at(bx, by - 1), score, at(bx, by + 1))
    } else {
        0.0
    };
    // Result (0, 0) puts the template's centre `reach` pixels up-left of the window's.
    let cx = bx as f64 + dx - (rw as f64 - 1.0) / 2.0;
    let cy = by as f64 + dy - (rh as f64 - 1.0) / 2.0;
    Ok(Some(((cx, cy), score)))
}

/// The face's scale and orientation in a photo.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FaceFrame {
    /// Outer-eye-corner distance, pixels.
    pub iod: f64,
    /// Unit vector towards the subject's left (image +x when upright).
    pub axis: (f64, f64),
    /// Unit vector down the face.
    pub down: (f64, f64),
}

/// A template's peak within `reach_iod` of `estimate`: (position, correlation), or `None`
/// when the window is flat or OpenCV refuses the match.
///
/// # Errors
/// [`Plane::blurred`]'s.
pub fn peak(
    rgb: &RgbImage,
    template: &Template,
    side: Side,
    estimate: PixelPoint,
    frame: FaceFrame,
    reach_iod: f64,
) -> Result<Option<(PixelPoint, f64)>> {
    let FaceFrame { iod, axis, down } = frame;
    let spec = template.spec;
    let step = spec.step(iod);
    if !(step.is_finite() && step > 0.0) {
        return Ok(None);
    }
    let reach = (reach_iod * iod / step).ceil().max(1.0) as usize;
    let s = side.x_sign();
    let grid = Grid {
        centre: estimate,
        u: (s * axis.0, s * axis.1),
        v: down,
        step,
        cols: spec.pixels + 2 * reach,
        rows: spec.pixels + 2 * reach,
    };
    let window = in_kind(grid.sample(rgb)?, template.kind);
    let Some(((cx, cy), score)) = best_match(&window, &template.plane).ok().flatten() else {
        return Ok(None);
    };
    let c = (grid.cols as f64 - 1.0) / 2.0;
    Ok(Some((grid.at(c + cx, c + cy), score)))
}

/// Refines the template points of `found` (each side's canthi, alare, cheilion, whichever
/// are there and enabled) that the operator did not place: the template's peak within
/// [`TemplateConfig::reach`] of the cue-based estimate is taken outright when its
/// correlation is at least [`TemplateConfig::strong`], partly between that and
/// [`TemplateConfig::weak`], not at all below; the confidence moves the same share of the
/// way towards the correlation.
///
/// # Errors
/// [`Plane::blurred`]'s.
pub fn refine(ctx: &FrontCtx<'_>, found: &mut Found, points: &[Lateral]) -> Result<()> {
    let cfg = &ctx.cfg.templates;
    let frame = FaceFrame {
        iod: ctx.iod,
        axis: ctx.axis,
        down: ctx.down,
    };
    for &point in points {
        let Use::On(kind) = cfg.use_for(point) else {
            continue;
        };
        let Some(template) = shipped()
            .iter()
            .find(|t| t.spec.point == point && t.kind == kind)
        else {
            continue;
        };
        for side in Side::ALL {
            let id = LandmarkId::Lateral(side, point);
            if ctx.fixed(id).is_some() {
                continue;
            }
            let Some(&(estimate, conf)) = found.get(&id) else {
                continue;
            };
            let Some((p, score)) = peak(ctx.rgb, template, side, estimate, frame, cfg.reach)?
            else {
                continue;
            };
            let w = ((score - cfg.weak) / (cfg.strong - cfg.weak)).clamp(0.0, 1.0);
            if w <= 0.0 {
                continue;
            }
            let moved = PixelPoint::new(
                estimate.x + w * (p.x - estimate.x),
                estimate.y + w * (p.y - estimate.y),
            );
            found.insert(id, (moved, conf + w * (score.clamp(0.0, 1.0) - conf)));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_shipped_template_decodes_at_its_spec_size() {
        let t = shipped();
        assert_eq!(t.len(), SPECS.len() * TemplateKind::ALL.len());
        for t in t {
            assert_eq!(
                (t.plane.width, t.plane.height),
                (t.spec.pixels, t.spec.pixels)
            );
            assert!(normalised(&t.plane).is_some(), "{:?} is flat", t.spec);
        }
    }

    /// A grey image with a dark square whose top-left corner is at (cx, cy).
    fn corner_image(cx: u32, cy: u32) -> RgbImage {
        RgbImage::from_fn(200, 200, |x, y| {
            if x >= cx && y >= cy {
                image::Rgb([40, 40, 40])
            } else {
                image::Rgb([200, 180, 160])
            }
        })
    }

    /// The sampling grid of a right-side template cut at the corner (100, 90) of
    /// [`corner_image`] (columns run to image -x, rows down).
    fn cut_at_corner(spec: TemplateSpec, iod: f64) -> Grid {
        Grid {
            centre: PixelPoint::new(100.0, 90.0),
            u: (-1.0, 0.0),
            v: (0.0, 1.0),
            step: spec.step(iod),
            cols: spec.pixels,
            rows: spec.pixels,
        }
    }

    /// An upright, unrolled face of eye-corner distance `iod`.
    fn upright(iod: f64) -> FaceFrame {
        FaceFrame {
            iod,
            axis: (1.0, 0.0),
            down: (0.0, 1.0),
        }
    }

    #[test]
    fn a_template_cut_from_an_image_is_found_where_it_was_cut_from_a_nearby_start() {
        let img = corner_image(100, 90);
        let spec = TemplateSpec {
            point: Lateral::Exocanthion,
            size_iod: 0.25,
            pixels: 16,
        };
        let iod = 120.0;
        for kind in TemplateKind::ALL {
            let grid = cut_at_corner(spec, iod);
            let plane = in_kind(grid.sample(&img).unwrap(), kind);
            let template = Template { spec, kind, plane };
            // Right side: columns run to image -x, as the grid above.
            let (p, score) = peak(
                &img,
                &template,
                Side::Right,
                PixelPoint::new(106.0, 86.0),
                upright(iod),
                0.1,
            )
            .unwrap()
            .unwrap();
            assert!(score > 0.95, "{kind:?} {score}");
            assert!(
                p.distance(PixelPoint::new(100.0, 90.0)) < 1.5,
                "{kind:?} {p:?}"
            );
        }
    }

    #[test]
    fn the_left_side_is_matched_mirrored() {
        // A corner opening to image -x, found with the template of one opening to +x
        // when it is matched as the left side (columns mirrored).
        let img = RgbImage::from_fn(200, 200, |x, y| {
            if x < 100 && y >= 90 {
                image::Rgb([40, 40, 40])
            } else {
                image::Rgb([200, 180, 160])
            }
        });
        let spec = TemplateSpec {
            point: Lateral::Exocanthion,
            size_iod: 0.25,
            pixels: 16,
        };
        let iod = 120.0;
        let grid = cut_at_corner(spec, iod);
        let plane = grid.sample(&corner_image(100, 90)).unwrap();
        let template = Template {
            spec,
            kind: TemplateKind::Intensity,
            plane,
        };
        let (p, score) = peak(
            &img,
            &template,
            Side::Left,
            PixelPoint::new(95.0, 94.0),
            upright(iod),
            0.1,
        )
        .unwrap()
        .unwrap();
        assert!(score > 0.95, "{score}");
        assert!(p.distance(PixelPoint::new(100.0, 90.0)) < 1.5, "{p:?}");
    }

    #[test]
    fn an_operators_eye_corner_is_never_moved_by_its_template() {
        use crate::detect::{detect_front_photo, DetectConfig, Finding};
        let generic = crate::model::generic::bundled_generic().unwrap();
        let photo = crate::sample::sample_dir().join("front.png");
        let img = crate::photo::load_photo(&photo).unwrap();
        let cfg = DetectConfig::default();
        let seen = |d: &crate::detect::ViewDetection, id| match d.points.get(&id) {
            Some(Finding::Seen {
                position,
                confidence,
            }) => (*position, *confidence),
            other => panic!("{id}: {other:?}"),
        };
        let free = detect_front_photo(&img, &photo, &Default::default(), &generic, &cfg).unwrap();
        let exo = LandmarkId::Lateral(Side::Right, Lateral::Exocanthion);
        let other = LandmarkId::Lateral(Side::Left, Lateral::Exocanthion);
        let (found, _) = seen(&free, exo);
        let iod = found.distance(seen(&free, other).0);
        // 0.04 iod off the corner the template found: well inside its reach, so a template
        // applied to it would pull it back.
        let placed = PixelPoint::new(found.x + 0.03 * iod, found.y + 0.03 * iod);
        let manual = [(exo, placed)].into_iter().collect();
        let d = detect_front_photo(&img, &photo, &manual, &generic, &cfg).unwrap();
        let (p, c) = seen(&d, exo);
        assert!(p.distance(placed) < 1e-6, "{p:?} != {placed:?}");
        assert_eq!(c, 1.0);
    }

    #[test]
    fn a_flat_patch_has_no_normalised_form() {
        assert!(normalised(&Plane::filled(8, 8, 3.0)).is_none());
        let mut p = Plane::filled(2, 1, 0.0);
        p.set(1, 0, 2.0);
        let n = normalised(&p).unwrap();
        assert_eq!(n.data, vec![-1.0, 1.0]);
    }
}
