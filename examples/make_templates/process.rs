//! The process that makes the shipped templates (`templates/detect/`): renders synthetic
//! subjects with the project's own generator (`facefit::synth`, the clean preset: people of
//! every sampled skin tone, hair and portrait light), cuts from each front photo a patch
//! around each truth landmark at the face's own scale and roll (a fixed fraction of that
//! subject's outer-eye-corner distance, rows down the face), left-side patches mirrored so
//! both sides share one template, converts to grey (and to gradient magnitude), normalises
//! every patch to zero mean and unit variance, and averages them.
//!
//! Averaging many normalised renders keeps what every face has at that point (the eye
//! opening's wedge at a canthus, the wing's crease, the lips' meeting line) and washes out
//! what varies (skin tone, light direction, texture noise). The process is deterministic:
//! a fixed seed, subjects in index order, sums in that order; rerunning it reproduces the
//! shipped files, which a test checks (`REGENERATE=1` rewrites them after a deliberate
//! change to the renderer or to this process).
//!
//! `cargo run --release --example make_templates [-- DIR]` writes DIR (default
//! `templates/detect`).

use facefit::anim::expression::ExpressionSet;
use facefit::detect::template::{
    in_kind, normalised, Grid, TemplateKind, TemplateSpec, SPECS, STORED_SCALE, STORED_ZERO,
};
use facefit::error::{Error, Result};
use facefit::geometry::{PixelPoint, Side, View};
use facefit::landmarks::scheme::{LandmarkId, Lateral};
use facefit::model::FaceModel;
use facefit::synth::{Preset, SynthConfig, Synthesiser};
use image::GrayImage;
use rayon::prelude::*;
use serde::Serialize;
use std::path::{Path, PathBuf};

/// The manifest's file name in the templates folder.
pub const MANIFEST_FILE: &str = "templates.json";

/// Where the shipped templates live in the crate.
pub fn shipped_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("templates")
        .join("detect")
}

/// Settings of the process.
#[derive(Clone, Debug, PartialEq)]
pub struct MakeConfig {
    /// Seed of the synthetic set the patches are cut from.
    pub seed: u64,
    /// Subjects rendered (indices 0..renders).
    pub renders: u64,
    /// The synthetic preset.
    pub preset: Preset,
}

impl Default for MakeConfig {
    /// 24 clean subjects of seed 3 (48 patches per template, both sides): the mean of 48
    /// unit-variance patches has a noise of 1/sqrt(48), ~0.14 standard deviations, below
    /// the 8-bit file's clipping range and small beside the features' contrast, and the
    /// renders take seconds. Seed 3 is none of the tuning seeds (1, 7, 42), so the
    /// templates are never cut from the subjects the detector is measured on.
    fn default() -> Self {
        Self {
            seed: 3,
            renders: 24,
            preset: Preset::Clean,
        }
    }
}

/// One template's entry in the manifest.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ManifestEntry {
    /// The PNG's file name.
    pub file: String,
    /// The landmark (both sides; the left mirrored).
    pub point: String,
    /// What it records.
    pub kind: TemplateKind,
    /// Side of the square patch, in outer-eye-corner distances of the subject.
    pub size_iod: f64,
    /// Pixels per side.
    pub pixels: usize,
    /// Where the landmark sits in the template, pixels from its top-left corner (the
    /// centre).
    pub anchor: [f64; 2],
    /// Patches averaged.
    pub patches: usize,
}

/// The manifest (`templates.json`): how the templates were made.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Manifest {
    /// The command that remakes them.
    pub command: String,
    /// The synthetic set: preset, seed and subjects rendered.
    pub preset: Preset,
    /// Seed of the set.
    pub seed: u64,
    /// Subjects rendered.
    pub renders: u64,
    /// Photo size of the renders, pixels.
    pub photo_size: [u32; 2],
    /// Orientation of the patches.
    pub orientation: String,
    /// Grey level of a normalised 0.
    pub stored_zero: f64,
    /// Grey levels per standard deviation.
    pub stored_scale: f64,
    /// The templates.
    pub templates: Vec<ManifestEntry>,
}

/// Templates made by the process, not yet written.
#[derive(Clone, Debug, PartialEq)]
pub struct MadeTemplates {
    /// (file name, image), in [`SPECS`] x [`TemplateKind::ALL`] order.
    pub images: Vec<(String, GrayImage)>,
    /// Their manifest.
    pub manifest: Manifest,
}

/// The command users run to remake the shipped templates.
pub const COMMAND: &str = "cargo run --release --example make_templates";

/// Every (spec, kind) pair in file order.
fn entries() -> Vec<(TemplateSpec, TemplateKind)> {
    SPECS
        .iter()
        .flat_map(|s| TemplateKind::ALL.map(|k| (*s, k)))
        .collect()
}

/// One subject's normalised patches, per entry and side (`None` where the point is hidden
/// or the patch flat).
fn subject_patches(
    maker: &Synthesiser<'_>,
    cfg: &MakeConfig,
    index: u64,
) -> Result<Vec<Vec<Option<Vec<f32>>>>> {
    let subject = maker.subject(cfg.seed, index)?;
    let photo = subject
        .photos
        .iter()
        .find(|p| p.view == View::Front)
        .ok_or_else(|| Error::Setting(format!("synthetic subject {index} has no front")))?;
    let rgb = facefit::photo::decode_photo(Path::new(&photo.file_name), &photo.bytes)?;
    let at = |side, l| {
        subject
            .truth
            .seen(LandmarkId::Lateral(side, l), View::Front)
    };
    let (Some(left), Some(right)) = (
        at(Side::Left, Lateral::Exocanthion),
        at(Side::Right, Lateral::Exocanthion),
    ) else {
        return Ok(vec![vec![None; 2]; entries().len()]);
    };
    let iod = left.distance(right);
    let axis = ((left.x - right.x) / iod, (left.y - right.y) / iod);
    let down = (-axis.1, axis.0);
    entries()
        .into_iter()
        .map(|(spec, kind)| {
            Side::ALL
                .iter()
                .map(|&side| {
                    let Some(p): Option<PixelPoint> = at(side, spec.point) else {
                        return Ok(None);
                    };
                    let s = side.x_sign();
                    let grid = Grid {
                        centre: p,
                        u: (s * axis.0, s * axis.1),
                        v: down,
                        step: spec.step(iod),
                        cols: spec.pixels,
                        rows: spec.pixels,
                    };
                    Ok(normalised(&in_kind(grid.sample(&rgb)?, kind)).map(|n| n.data))
                })
                .collect()
        })
        .collect()
}

/// Runs the process: renders `cfg.renders` subjects and averages their patches.
///
/// # Errors
/// The synthesiser's errors; [`Error::Setting`] when a template gets no patch at all.
pub fn make_templates(
    generic: &FaceModel,
    library: &ExpressionSet,
    cfg: &MakeConfig,
) -> Result<MadeTemplates> {
    let synth = SynthConfig::preset(cfg.preset);
    let maker = Synthesiser::new(generic, library, &synth)?;
    let per_subject: Vec<_> = (0..cfg.renders)
        .into_par_iter()
        .map(|i| subject_patches(&maker, cfg, i))
        .collect::<Result<_>>()?;
    let mut images = Vec::new();
    let mut templates = Vec::new();
    for (k, (spec, kind)) in entries().into_iter().enumerate() {
        let n = spec.pixels * spec.pixels;
        let mut sum = vec![0.0f64; n];
        let mut count = 0usize;
        // Index order, right side first: the same sum on every machine and thread count.
        for subject in &per_subject {
            for patch in subject[k].iter().flatten() {
                for (s, v) in sum.iter_mut().zip(patch) {
                    *s += f64::from(*v);
                }
                count += 1;
            }
        }
        let stem = spec.file_stem(kind);
        if count == 0 {
            return Err(Error::Setting(format!(
                "template {stem}: no visible patch in {} renders",
                cfg.renders
            )));
        }
        let mean = facefit::detect::plane::Plane {
            width: spec.pixels,
            height: spec.pixels,
            data: sum.iter().map(|s| (s / count as f64) as f32).collect(),
        };
        let z = normalised(&mean)
            .ok_or_else(|| Error::Setting(format!("template {stem}: the average is flat")))?;
        let img = GrayImage::from_fn(spec.pixels as u32, spec.pixels as u32, |x, y| {
            let v = f64::from(z.data[y as usize * spec.pixels + x as usize]);
            image::Luma([(STORED_ZERO + STORED_SCALE * v).round().clamp(0.0, 255.0) as u8])
        });
        let file = format!("{stem}.png");
        templates.push(ManifestEntry {
            file: file.clone(),
            point: spec.point.name().to_owned(),
            kind,
            size_iod: spec.size_iod,
            pixels: spec.pixels,
            anchor: [spec.pixels as f64 / 2.0; 2],
            patches: count,
        });
        images.push((file, img));
    }
    Ok(MadeTemplates {
        images,
        manifest: Manifest {
            command: COMMAND.to_owned(),
            preset: cfg.preset,
            seed: cfg.seed,
            renders: cfg.renders,
            photo_size: [synth.width, synth.height],
            orientation: "columns run outwards from the face's midline (the left side is \
                          mirrored), rows down the face; the scale is the subject's \
                          outer-eye-corner distance"
                .to_owned(),
            stored_zero: STORED_ZERO,
            stored_scale: STORED_SCALE,
            templates,
        },
    })
}

/// Writes the templates and their manifest into `dir` (created if needed), each file
/// atomically.
///
/// # Errors
/// [`Error::Io`] naming the file; PNG encoding failures as [`Error::Image`].
pub fn write_templates(dir: &Path, made: &MadeTemplates) -> Result<()> {
    std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
    for (file, img) in &made.images {
        let path = dir.join(file);
        let mut bytes = Vec::new();
        img.write_to(
            &mut std::io::Cursor::new(&mut bytes),
            image::ImageFormat::Png,
        )
        .map_err(|e| Error::Image {
            path: path.clone(),
            message: e.to_string(),
        })?;
        facefit::io::write_atomic(&path, &bytes)?;
    }
    facefit::io::write_json_atomic(&dir.join(MANIFEST_FILE), &made.manifest)
}

/// How far one made template is from the file in a folder.
#[cfg(test)]
#[derive(Clone, Debug, PartialEq)]
pub struct Drift {
    /// The file name.
    pub file: String,
    /// Largest absolute grey-level difference (255 when the file is missing or of
    /// another size).
    pub max_abs: u8,
    /// Mean absolute grey-level difference.
    pub mean_abs: f64,
}

/// Compares `made` with the templates in `dir`.
#[cfg(test)]
pub fn drift(dir: &Path, made: &MadeTemplates) -> Vec<Drift> {
    made.images
        .iter()
        .map(|(file, img)| {
            let old = image::open(dir.join(file)).ok().map(|i| i.to_luma8());
            match old {
                Some(old) if old.dimensions() == img.dimensions() => {
                    let d: Vec<u8> = old
                        .as_raw()
                        .iter()
                        .zip(img.as_raw())
                        .map(|(a, b)| a.abs_diff(*b))
                        .collect();
                    Drift {
                        file: file.clone(),
                        max_abs: d.iter().copied().max().unwrap_or(0),
                        mean_abs: d.iter().map(|&v| f64::from(v)).sum::<f64>()
                            / d.len().max(1) as f64,
                    }
                }
                _ => Drift {
                    file: file.clone(),
                    max_abs: u8::MAX,
                    mean_abs: f64::from(u8::MAX),
                },
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use facefit::model::generic::bundled_generic;

    /// The variable that asks the test to rewrite the shipped files instead of checking
    /// them (the golden images' one).
    const REGENERATE_VAR: &str = "REGENERATE";
    /// Largest grey-level difference allowed per template pixel: the process is
    /// deterministic, so only last-bit differences of another CPU's libm can move a value,
    /// and then by one level after rounding.
    const MAX_ABS_LEVELS: u8 = 2;
    /// Largest mean difference allowed, grey levels.
    const MAX_MEAN_LEVELS: f64 = 0.25;

    #[test]
    fn the_shipped_templates_are_what_the_process_makes() {
        let generic = bundled_generic().unwrap();
        let library = ExpressionSet::bundled().unwrap();
        let made = make_templates(&generic, &library, &MakeConfig::default()).unwrap();
        let dir = shipped_dir();
        if std::env::var_os(REGENERATE_VAR).is_some() {
            write_templates(&dir, &made).unwrap();
            return;
        }
        let bad: Vec<_> = drift(&dir, &made)
            .into_iter()
            .filter(|d| d.max_abs > MAX_ABS_LEVELS || d.mean_abs > MAX_MEAN_LEVELS)
            .collect();
        assert!(
            bad.is_empty(),
            "templates in {} differ from what the process makes now (max {} levels, mean \
             {} allowed): {bad:?}\nregenerate with `{COMMAND}` or `REGENERATE=1 cargo test \
             --example make_templates`, look at the new PNGs, and re-measure detection",
            dir.display(),
            MAX_ABS_LEVELS,
            MAX_MEAN_LEVELS
        );
        let manifest: serde_json::Value = facefit::io::read_json(&dir.join(MANIFEST_FILE)).unwrap();
        assert_eq!(manifest, serde_json::to_value(&made.manifest).unwrap());
    }

    #[test]
    fn the_average_patch_of_an_outer_eye_corner_is_darker_inside_the_eye_than_outside() {
        // The template's columns run outwards: 5-10 mm inwards of the outer corner lie the
        // iris's edge and the lashes, darker than the skin 5-10 mm beyond the corner in
        // any light. A process that mirrored the wrong side, or cut patches at the wrong
        // scale or place, loses that order.
        let t = facefit::detect::template::shipped()
            .iter()
            .find(|t| t.spec.point == Lateral::Exocanthion && t.kind == TemplateKind::Intensity)
            .unwrap();
        let n = t.spec.pixels;
        let mean = |cols: std::ops::Range<usize>| {
            let rows = n / 2 - 2..n / 2 + 2;
            let mut s = 0.0;
            let mut c = 0.0;
            for y in rows {
                for x in cols.clone() {
                    s += f64::from(t.plane.data[y * n + x]);
                    c += 1.0;
                }
            }
            s / c
        };
        assert!(mean(0..n / 4) < mean(3 * n / 4..n), "{:?}", t.plane.data);
    }
}
