//! `facefit fit landmarks.json -o DIR`.

use crate::anim::expression::ExpressionSet;
use crate::error::{Error, Result};
use crate::fit::folds::FoldPolicy;
use crate::fit::VertexFit;
use crate::model::generic::bundled_generic;
use crate::pipeline::{fit_subject, write_outputs, FitOptions};
use clap::Args;
use std::path::PathBuf;

/// Flags of `facefit fit`.
#[derive(Debug, Args)]
#[command(
    after_help = "Example:\n  facefit fit photos/s001/landmarks.json -o out/s001\n\nWrites model.json, face.glb, face.obj (+ face.mtl and textures) and fit-report.json.\nThe photos named in the landmark file are read from the file's folder for the texture.\nA fitted mesh that folds is refused naming the landmarks that caused it (--allow-folds\nwrites it with a warning; fit-report.json's fit.folds section has the counts)."
)]
pub struct FitArgs {
    /// The landmark file (facefit-landmarks JSON).
    landmarks: PathBuf,
    /// Output folder (created if missing).
    #[arg(short, long)]
    out: PathBuf,
    /// Texture atlas size in texels (width = height), 64 to 8192; refused when the fit's
    /// estimated memory (about 150 bytes a texel) is above the budget, half the machine's
    /// memory (FACEFIT_MEMORY_BUDGET, bytes, changes it).
    #[arg(long, default_value_t = 1024)]
    texture_size: u32,
    /// How vertices other than the landmarks, and the muscle ends, are placed:
    /// smooth-field (default, the more accurate) or vector-displacement (the paper's LM).
    #[arg(long, value_enum, default_value_t = VertexFitArg::SmoothField)]
    vertex_fit: VertexFitArg,
    /// Write a mesh that folds (triangles turned over, the lips through each other, an eye
    /// out of its socket) with a loud warning and a `folds` section in fit-report.json,
    /// instead of refusing it. Without it, such a fit is refused naming the landmarks that
    /// caused the folds.
    #[arg(long)]
    allow_folds: bool,
}

/// `--vertex-fit` values.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum VertexFitArg {
    /// The smooth displacement field through the landmarks.
    SmoothField,
    /// The paper's Levenberg-Marquardt on the vector displacement.
    VectorDisplacement,
}

impl From<VertexFitArg> for VertexFit {
    fn from(a: VertexFitArg) -> Self {
        match a {
            VertexFitArg::SmoothField => VertexFit::SmoothField,
            VertexFitArg::VectorDisplacement => VertexFit::VectorDisplacement,
        }
    }
}

/// Validated settings of `facefit fit`.
#[derive(Debug)]
pub struct FitSettings {
    /// The landmark file.
    pub landmarks: PathBuf,
    /// Output folder.
    pub out: PathBuf,
    /// Fitter and texture tunables.
    pub options: FitOptions,
}

impl FitArgs {
    /// Checks the flags before any work.
    ///
    /// # Errors
    /// [`Error::Setting`] for an out-of-range texture size, one above the memory budget, or an
    /// output path that is a file.
    pub fn settings(self) -> Result<FitSettings> {
        let mut options = FitOptions::default();
        options.texture.size = checked_texture_size(self.texture_size)?;
        crate::budget::check_memory(options.texture.size, 1)?;
        options.fit.vertex_fit = self.vertex_fit.into();
        options.fit.folds.policy = if self.allow_folds {
            FoldPolicy::Allow
        } else {
            FoldPolicy::Refuse
        };
        check_out_dir(&self.out)?;
        Ok(FitSettings {
            landmarks: self.landmarks,
            out: self.out,
            options,
        })
    }
}

/// Largest atlas the command line accepts: 8192 texels is ~200 MB of RGB.
const MAX_TEXTURE_SIZE: u32 = 8192;
/// Smallest useful atlas: below this the eyes and lips blur into one another.
const MIN_TEXTURE_SIZE: u32 = 64;

/// # Errors
/// [`Error::Setting`] outside [`MIN_TEXTURE_SIZE`]..=[`MAX_TEXTURE_SIZE`].
pub(crate) fn checked_texture_size(size: u32) -> Result<u32> {
    if !(MIN_TEXTURE_SIZE..=MAX_TEXTURE_SIZE).contains(&size) {
        return Err(Error::Setting(format!(
            "--texture-size {size} is not in {MIN_TEXTURE_SIZE}..={MAX_TEXTURE_SIZE}"
        )));
    }
    Ok(size)
}

/// # Errors
/// [`Error::Setting`] when `out` exists and is not a folder.
pub(crate) fn check_out_dir(out: &std::path::Path) -> Result<()> {
    if out.exists() && !out.is_dir() {
        return Err(Error::Setting(format!(
            "-o {}: exists and is not a folder",
            out.display()
        )));
    }
    Ok(())
}

/// Runs `facefit fit`.
///
/// # Errors
/// Whatever the pipeline refuses, naming the file and problem.
pub fn run(s: &FitSettings) -> Result<()> {
    let generic = bundled_generic()?;
    let expressions = ExpressionSet::bundled()?;
    let (file, result) = fit_subject(&generic, &s.landmarks, &s.options)?;
    let written = write_outputs(&s.out, &s.landmarks, &file, &result, &expressions)?;
    for w in result.fitted.report.warnings.iter().chain(&result.warnings) {
        eprintln!("facefit: warning: {w}");
    }
    println!(
        "fitted {} in {:.1} ms ({} landmarks, {} vertices); wrote:",
        file.subject,
        result.fitted.report.total_ms(),
        result.fitted.report.landmarks.len(),
        result.fitted.model.vertices.len()
    );
    for p in written {
        println!("  {}", p.display());
    }
    Ok(())
}
