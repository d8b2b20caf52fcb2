//! `facefit animate DIR/model.json (--expression NAME | --sequence SEQ.json) -o OUT`.

use crate::anim::expression::{ExpressionSet, Sequence};
use crate::anim::muscle::deform;
use crate::error::{Error, Result};
use crate::geometry::{Facing, Side};
use crate::model::FaceModel;
use crate::render::camera::ViewPreset;
use crate::render::raster::RenderSettings;
use crate::render::{preset_camera, render_face, FaceStyle};
use clap::{Args, ValueEnum};
use image::codecs::gif::{GifEncoder, Repeat};
use image::{Delay, DynamicImage, Frame as GifFrame, RgbImage};
use rayon::prelude::*;
use std::path::{Path, PathBuf};

/// Flags of `facefit animate`.
#[derive(Debug, Args)]
#[command(
    after_help = "Examples:\n  facefit animate out/s001/model.json --expression happiness -o out/s001/happy\n  facefit animate out/s001/model.json --sequence data/sequences/greeting.json -o out/s001/greeting --view three-quarter\n\nWrites frame_0000.png ... and animation.gif into OUT. The texture face_texture.png beside\nmodel.json is used when present."
)]
#[command(group(clap::ArgGroup::new("what").required(true).args(["expression", "sequence"])))]
pub struct AnimateArgs {
    /// The fitted model (model.json from `facefit fit`).
    model: PathBuf,
    /// An expression from the bundled library (happiness, anger, surprise, sadness, fear,
    /// disgust): eases in, holds, eases out.
    #[arg(long)]
    expression: Option<String>,
    /// A sequence file (facefit-sequence JSON) of keyframes.
    #[arg(long)]
    sequence: Option<PathBuf>,
    /// Output folder for the frames and the GIF.
    #[arg(short, long)]
    out: PathBuf,
    /// Camera.
    #[arg(long, value_enum, default_value_t = CameraView::ThreeQuarter)]
    view: CameraView,
    /// Frame width in pixels.
    #[arg(long, default_value_t = 480)]
    width: u32,
    /// Frame height in pixels.
    #[arg(long, default_value_t = 600)]
    height: u32,
    /// Frames per second with --expression (a sequence file has its own).
    #[arg(long, default_value_t = 25.0)]
    fps: f64,
}

/// Where the animation is seen from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum CameraView {
    /// Straight on.
    Front,
    /// From the subject's left, halfway to a profile.
    ThreeQuarter,
    /// The left profile.
    Side,
}

impl CameraView {
    fn preset(self) -> ViewPreset {
        match self {
            CameraView::Front => ViewPreset::Front,
            CameraView::ThreeQuarter => ViewPreset::ThreeQuarter(Side::Left),
            CameraView::Side => ViewPreset::Side(Facing::Left),
        }
    }
}

/// What to animate.
#[derive(Debug)]
pub enum Motion {
    /// A library expression.
    Expression(String),
    /// A sequence file.
    Sequence(PathBuf),
}

/// Validated settings of `facefit animate`.
#[derive(Debug)]
pub struct AnimateSettings {
    /// The model file.
    pub model: PathBuf,
    /// What to animate.
    pub motion: Motion,
    /// Output folder.
    pub out: PathBuf,
    /// Camera.
    pub view: CameraView,
    /// Frame size.
    pub size: (u32, u32),
    /// Frame rate for an expression.
    pub fps: f64,
}

/// Frame sides accepted: below 32 px nothing is recognisable, above 4096 a GIF of a few
/// seconds runs into gigabytes.
const FRAME_SIDE: std::ops::RangeInclusive<u32> = 32..=4096;

impl AnimateArgs {
    /// Checks the flags before any work.
    ///
    /// # Errors
    /// [`Error::Setting`] for an unknown expression, a frame size or rate out of range, or
    /// an output path that is a file.
    pub fn settings(self) -> Result<AnimateSettings> {
        for (name, v) in [("--width", self.width), ("--height", self.height)] {
            if !FRAME_SIDE.contains(&v) {
                return Err(Error::Setting(format!(
                    "{name} {v} is not in {}..={}",
                    FRAME_SIDE.start(),
                    FRAME_SIDE.end()
                )));
            }
        }
        if !(self.fps > 0.0 && self.fps <= crate::anim::expression::MAX_FPS) {
            return Err(Error::Setting(format!(
                "--fps {} is not in (0, {}]",
                self.fps,
                crate::anim::expression::MAX_FPS
            )));
        }
        let motion = match (self.expression, self.sequence) {
            (Some(e), None) => {
                ExpressionSet::bundled()?.get(&e)?;
                Motion::Expression(e)
            }
            (None, Some(s)) => Motion::Sequence(s),
            _ => {
                return Err(Error::Setting(
                    "give exactly one of --expression and --sequence".into(),
                ))
            }
        };
        super::fit::check_out_dir(&self.out)?;
        Ok(AnimateSettings {
            model: self.model,
            motion,
            out: self.out,
            view: self.view,
            size: (self.width, self.height),
            fps: self.fps,
        })
    }
}

/// The frames of an animation of `model`, rendered in parallel.
///
/// # Errors
/// As [`render_face`].
pub fn render_frames(
    model: &FaceModel,
    texture: Option<&RgbImage>,
    iris: [u8; 3],
    sequence: &Sequence,
    set: &ExpressionSet,
    view: CameraView,
    size: (u32, u32),
) -> Result<Vec<RgbImage>> {
    // One camera for all frames, framed on the neutral face, so the picture does not jump.
    let neutral = model.positions();
    let camera = preset_camera(&neutral, view.preset(), size.0, size.1)?;
    let style = FaceStyle {
        iris,
        ..FaceStyle::default()
    };
    let settings = RenderSettings::default();
    (0..sequence.frame_count())
        .into_par_iter()
        .map(|i| {
            let t = i as f64 / sequence.fps;
            let positions = deform(model, &sequence.contractions_at(t, set));
            Ok(render_face(model, &positions, texture, &style, &camera, &settings)?.color)
        })
        .collect()
}

/// Encodes frames as a looping GIF at `fps`.
///
/// # Errors
/// [`Error::Image`] naming `path` when encoding fails.
pub fn gif_bytes(frames: &[RgbImage], fps: f64, path: &Path) -> Result<Vec<u8>> {
    let mut bytes = Vec::new();
    {
        let mut enc = GifEncoder::new_with_speed(&mut bytes, GIF_SPEED);
        let fail = |e: image::ImageError| Error::Image {
            path: path.to_path_buf(),
            message: format!("cannot encode GIF: {e}"),
        };
        enc.set_repeat(Repeat::Infinite).map_err(fail)?;
        let delay = Delay::from_numer_denom_ms((1000.0 / fps).round() as u32, 1);
        for f in frames {
            let rgba = DynamicImage::ImageRgb8(f.clone()).to_rgba8();
            enc.encode_frame(GifFrame::from_parts(rgba, 0, 0, delay))
                .map_err(fail)?;
        }
    }
    Ok(bytes)
}

/// NeuQuant sampling factor of the GIF palette (1 best .. 30 fastest): 10 is the encoder's
/// recommended balance, visually indistinguishable from 1 on skin tones.
const GIF_SPEED: i32 = 10;

/// Reads a PNG next to the model if it is there.
fn optional_png(path: &Path) -> Result<Option<RgbImage>> {
    if path.exists() {
        Ok(Some(crate::photo::load_photo(path)?))
    } else {
        Ok(None)
    }
}

/// Writes frames and the GIF into `out`.
///
/// # Errors
/// [`Error::Io`] or [`Error::Image`] naming the file.
pub fn write_animation(out: &Path, frames: &[RgbImage], fps: f64) -> Result<Vec<PathBuf>> {
    crate::io::create_dir(out)?;
    let gif_path = out.join("animation.gif");
    let gif = gif_bytes(frames, fps, &gif_path)?;
    // The frames and the GIF land together or not at all.
    let mut set = crate::io::StagedSet::new();
    for (i, f) in frames.iter().enumerate() {
        let p = out.join(format!("frame_{i:04}.png"));
        set.write_png(&p, &DynamicImage::ImageRgb8(f.clone()))?;
    }
    set.write(&gif_path, &gif)?;
    set.commit()
}

/// Runs `facefit animate`.
///
/// # Errors
/// A fit folder without its complete set, an unreadable model, sequence or texture,
/// naming the file.
pub fn run(s: &AnimateSettings) -> Result<()> {
    let dir = s.model.parent().unwrap_or(Path::new("."));
    crate::pipeline::check_fit_set(dir)?;
    let model = FaceModel::load(&s.model)?;
    let set = ExpressionSet::bundled()?;
    let names: Vec<String> = model.muscles.iter().map(|m| m.name.clone()).collect();
    let sequence = match &s.motion {
        Motion::Expression(e) => Sequence::for_expression(e, s.fps),
        Motion::Sequence(p) => Sequence::load(p, &set, &names)?,
    };
    let texture = optional_png(&dir.join("face_texture.png"))?;
    let iris = read_iris(dir).unwrap_or(crate::pipeline::DEFAULT_IRIS);
    let frames = render_frames(
        &model,
        texture.as_ref(),
        iris,
        &sequence,
        &set,
        s.view,
        s.size,
    )?;
    let written = write_animation(&s.out, &frames, sequence.fps)?;
    println!(
        "rendered {} frames ({:.1} s at {} fps) into {}; animation: {}",
        frames.len(),
        sequence.duration(),
        sequence.fps,
        s.out.display(),
        written
            .last()
            .map(|p| p.display().to_string())
            .unwrap_or_default()
    );
    Ok(())
}

/// The iris colour recorded in `fit-report.json` beside the model, if any.
fn read_iris(dir: &Path) -> Option<[u8; 3]> {
    let v: serde_json::Value = crate::io::read_json(&dir.join("fit-report.json")).ok()?;
    let a = v.get("iris")?.as_array()?;
    let c = |i: usize| a.get(i)?.as_u64().and_then(|x| u8::try_from(x).ok());
    Some([c(0)?, c(1)?, c(2)?])
}
