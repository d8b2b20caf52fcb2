//! `facefit animate DIR/model.json (--expression NAME | --sequence SEQ.json | --speech
//! TRACK [--expression NAME]) -o OUT`: every motion becomes one [`Pose`] per frame, and the
//! frames are rendered from the poses.

use crate::anim::deform_pose;
use crate::anim::expression::{ExpressionSet, Sequence};
use crate::anim::muscle::Contractions;
use crate::anim::pose::Pose;
use crate::anim::speech::animation::SpeechAnimation;
use crate::anim::speech::blink::{BlinkConfig, Blinking};
use crate::anim::speech::timeline::CoarticulationConfig;
use crate::anim::speech::visemes::VisemeSet;
use crate::anim::speech::{SpeechFormat, SpeechTrack};
use crate::error::{Error, Result};
use crate::export::{ExportInput, PoseTrack};
use crate::geometry::{Facing, Side};
use crate::model::FaceModel;
use crate::render::camera::ViewPreset;
use crate::render::raster::RenderSettings;
use crate::render::{preset_camera, Camera, FaceScene, FaceStyle};
use clap::{Args, ValueEnum};
use image::codecs::gif::{GifEncoder, Repeat};
use image::{Delay, DynamicImage, Frame as GifFrame, RgbImage};
use rayon::prelude::*;
use std::path::{Path, PathBuf};

use super::soundtrack::{stage_sound, Mp4, Soundtrack, AUDIO_FILE, MP4_FILE};

/// Flags of `facefit animate`.
#[derive(Debug, Args)]
#[command(
    after_help = "Examples:\n  facefit animate out/s001/model.json --expression happiness -o out/s001/happy\n  facefit animate out/s001/model.json --sequence data/sequences/greeting.json -o out/s001/greeting --view three-quarter\n  facefit animate out/s001/model.json --speech hello.tsv --audio hello.wav -o out/s001/hello\n  facefit animate out/s001/model.json --speech hello.TextGrid --expression happiness -o out/s001/smiling\n\nWrites frame_0000.png ... and animation.gif into OUT; with --speech also face.glb, the face\nwith the speech as a glTF animation. The texture face_texture.png beside\nmodel.json is used when present. With --audio, the WAV is copied to OUT/audio.wav and,\nwhen ffmpeg is on the PATH, OUT/animation.mp4 is written with the sound."
)]
#[command(group(clap::ArgGroup::new("what").required(true).multiple(true).args(["expression", "sequence", "speech"])))]
pub struct AnimateArgs {
    /// The fitted model (model.json from `facefit fit`).
    model: PathBuf,
    /// An expression from the bundled library (happiness, anger, surprise, sadness, fear,
    /// disgust): eases in, holds, eases out. With --speech, held under the speech.
    #[arg(long, conflicts_with = "sequence")]
    expression: Option<String>,
    /// A sequence file (facefit-sequence JSON) of keyframes.
    #[arg(long, conflicts_with = "speech")]
    sequence: Option<PathBuf>,
    /// A speech track: Rhubarb Lip Sync TSV or JSON, a start/end/phoneme table, or a Praat
    /// TextGrid with a phones tier.
    #[arg(long)]
    speech: Option<PathBuf>,
    /// The track's format, when its content does not tell.
    #[arg(long, value_enum, requires = "speech")]
    speech_format: Option<TrackFormat>,
    /// A WAV file of the speech: copied beside the frames, and muxed into animation.mp4
    /// when ffmpeg is on the PATH.
    #[arg(long, requires = "speech")]
    audio: Option<PathBuf>,
    /// Keep the eyes open (a speech animation blinks every few seconds by default).
    #[arg(long, requires = "speech")]
    no_blink: bool,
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
    /// Frames per second with --expression or --speech (a sequence file has its own).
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

/// The formats of `--speech-format`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum TrackFormat {
    /// Rhubarb Lip Sync's `time<TAB>shape` lines.
    RhubarbTsv,
    /// Rhubarb Lip Sync's JSON (`mouthCues`).
    RhubarbJson,
    /// `start<TAB>end<TAB>phoneme` lines (ARPAbet).
    Phones,
    /// A Praat TextGrid with a tier named phones or phone.
    Textgrid,
}

impl TrackFormat {
    fn format(self) -> SpeechFormat {
        match self {
            TrackFormat::RhubarbTsv => SpeechFormat::RhubarbTsv,
            TrackFormat::RhubarbJson => SpeechFormat::RhubarbJson,
            TrackFormat::Phones => SpeechFormat::Phones,
            TrackFormat::Textgrid => SpeechFormat::TextGrid,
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
    /// A speech track.
    Speech(SpeechMotion),
}

/// A speech track and what goes with it.
#[derive(Debug)]
pub struct SpeechMotion {
    /// The track file.
    pub track: PathBuf,
    /// Its format, or `None` to sniff it.
    pub format: Option<SpeechFormat>,
    /// A library expression held under the speech.
    pub under: Option<String>,
    /// Whether the eyes blink.
    pub blinking: Blinking,
    /// A WAV file to copy beside the frames and mux into an MP4.
    pub audio: Option<PathBuf>,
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
        let set = ExpressionSet::bundled()?;
        if let Some(e) = &self.expression {
            set.get(e)?;
        }
        let motion = match (self.expression, self.sequence, self.speech) {
            (under, None, Some(track)) => Motion::Speech(SpeechMotion {
                track,
                format: self.speech_format.map(TrackFormat::format),
                under,
                blinking: if self.no_blink {
                    Blinking::Off
                } else {
                    Blinking::Automatic
                },
                audio: self.audio,
            }),
            (Some(e), None, None) => Motion::Expression(e),
            (None, Some(s), None) => Motion::Sequence(s),
            _ => {
                return Err(Error::Setting(
                    "give one of --expression, --sequence and --speech (--expression may go with --speech)".into(),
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

/// The frames of an animation of `model`, one per pose, rendered in parallel.
///
/// # Errors
/// As [`FaceScene::render`].
pub fn render_frames(
    model: &FaceModel,
    texture: Option<&RgbImage>,
    iris: [u8; 3],
    poses: &[Pose],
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
    let scene = FaceScene::new(model, &style);
    let settings = RenderSettings::default();
    poses
        .par_iter()
        .map(|pose| render_pose(&scene, model, pose, texture, &camera, &settings))
        .collect()
}

/// One frame of `pose`: the face deformed by its muscles, jaw, lips and lids
/// ([`deform_pose`]), drawn with the mouth's inside ([`FaceScene::render_posed`]).
fn render_pose(
    scene: &FaceScene,
    model: &FaceModel,
    pose: &Pose,
    texture: Option<&RgbImage>,
    camera: &Camera,
    settings: &RenderSettings,
) -> Result<RgbImage> {
    let posed = deform_pose(model, pose);
    Ok(scene.render_posed(&posed, texture, camera, settings)?.color)
}

/// The poses of a sequence (or an expression's): its contractions at every frame.
pub fn sequence_poses(sequence: &Sequence, set: &ExpressionSet) -> Vec<Pose> {
    (0..sequence.frame_count())
        .map(|i| Pose::from_contractions(sequence.contractions_at(i as f64 / sequence.fps, set)))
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
pub const GIF_SPEED: i32 = 10;

/// Reads a PNG next to the model if it is there.
fn optional_png(path: &Path) -> Result<Option<RgbImage>> {
    if path.exists() {
        Ok(Some(crate::photo::load_photo(path)?))
    } else {
        Ok(None)
    }
}

/// What an animation wrote.
#[derive(Debug)]
pub struct Written {
    /// Every file, frames first, the GIF after them.
    pub files: Vec<PathBuf>,
    /// The GIF.
    pub gif: PathBuf,
    /// What became of the MP4, when there was a soundtrack.
    pub mp4: Option<Mp4>,
}

/// The glTF of a speech animation, beside its frames.
pub const SPEECH_GLB_FILE: &str = "face.glb";

/// The texture of a glTF exported without the fit's `face_texture.png`: one texel of a
/// light skin tone, so the face still shows its shape and mouth.
const PLAIN_TEXTURE: [u8; 3] = [214, 176, 150];

/// `model` as glTF (every target of [`crate::export::Targets`], the expressions'
/// animations) with `poses` at `fps` baked into an animation named `speech`.
///
/// # Errors
/// As [`crate::export::glb_bytes`].
pub fn speech_glb(
    model: &FaceModel,
    texture: Option<&RgbImage>,
    iris: [u8; 3],
    poses: &[Pose],
    fps: f64,
) -> Result<Vec<u8>> {
    let plain = RgbImage::from_pixel(1, 1, image::Rgb(PLAIN_TEXTURE));
    let expressions = ExpressionSet::bundled()?;
    let visemes = VisemeSet::bundled()?;
    let track = PoseTrack {
        name: "speech".into(),
        fps,
        poses: poses.to_vec(),
    };
    let input = ExportInput::new(model, texture.unwrap_or(&plain), &expressions, iris)
        .with_visemes(&visemes)
        .with_track(&track);
    crate::export::glb_bytes(&input)
}

/// Writes the frames, the GIF, `face.glb` when given, and, with a soundtrack, `audio.wav` and (when ffmpeg is on
/// the PATH) `animation.mp4` into `out`, all landing together or not at all.
///
/// # Errors
/// [`Error::Io`] or [`Error::Image`] naming the file; as [`stage_sound`].
pub fn write_animation(
    out: &Path,
    frames: &[RgbImage],
    fps: f64,
    sound: Option<&Soundtrack>,
    glb: Option<&[u8]>,
) -> Result<Written> {
    crate::io::create_dir(out)?;
    let gif_path = out.join("animation.gif");
    let gif = gif_bytes(frames, fps, &gif_path)?;
    let mut set = crate::io::StagedSet::new();
    for (i, f) in frames.iter().enumerate() {
        let p = out.join(format!("frame_{i:04}.png"));
        set.write_png(&p, &DynamicImage::ImageRgb8(f.clone()))?;
    }
    set.write(&gif_path, &gif)?;
    if let Some(bytes) = glb {
        set.write(&out.join(SPEECH_GLB_FILE), bytes)?;
    }
    let mp4 = match sound {
        Some(s) => Some(stage_sound(&mut set, out, s, frames, fps)?),
        None => None,
    };
    Ok(Written {
        files: set.commit()?,
        gif: gif_path,
        mp4,
    })
}

/// The poses to render, one per frame, and the frame rate.
struct MotionPlan {
    poses: Vec<Pose>,
    fps: f64,
    sound: Option<Soundtrack>,
}

/// Reads what `motion` needs (sequence, track, audio) and samples its poses: everything
/// that can be refused is refused here, before a frame is rendered.
///
/// # Errors
/// An unreadable or invalid sequence, track or audio file, naming it.
fn plan(motion: &Motion, model: &FaceModel, fps: f64) -> Result<MotionPlan> {
    let set = ExpressionSet::bundled()?;
    let names: Vec<String> = model.muscles.iter().map(|m| m.name.clone()).collect();
    let sequence = match motion {
        Motion::Expression(e) => Sequence::for_expression(e, fps),
        Motion::Sequence(p) => Sequence::load(p, &set, &names)?,
        Motion::Speech(speech) => return plan_speech(speech, &set, &names, fps),
    };
    Ok(MotionPlan {
        poses: sequence_poses(&sequence, &set),
        fps: sequence.fps,
        sound: None,
    })
}

/// The poses of a speech track, with its expression under it and its blinks.
fn plan_speech(
    speech: &SpeechMotion,
    set: &ExpressionSet,
    names: &[String],
    fps: f64,
) -> Result<MotionPlan> {
    let visemes = VisemeSet::bundled()?;
    visemes.validate(Path::new("data/visemes.json"), Some(names))?;
    let track = SpeechTrack::load(&speech.track, speech.format, &visemes)?;
    let under = match &speech.under {
        Some(e) => set.get(e)?.clone(),
        None => Contractions::new(),
    };
    let sound = speech.audio.as_deref().map(Soundtrack::load).transpose()?;
    let animation = SpeechAnimation::new(
        &track,
        &visemes,
        &under,
        speech.blinking,
        &CoarticulationConfig::default(),
        &BlinkConfig::default(),
    )?;
    Ok(MotionPlan {
        poses: animation.frame_poses(fps),
        fps,
        sound,
    })
}

/// Runs `facefit animate`.
///
/// # Errors
/// A fit folder without its complete set, an unreadable model, sequence, track, audio or
/// texture, naming the file.
pub fn run(s: &AnimateSettings) -> Result<()> {
    let dir = s.model.parent().unwrap_or(Path::new("."));
    crate::pipeline::check_fit_set(dir)?;
    let model = FaceModel::load(&s.model)?;
    let plan = plan(&s.motion, &model, s.fps)?;
    let texture = optional_png(&dir.join("face_texture.png"))?;
    let iris = read_iris(dir).unwrap_or(crate::pipeline::DEFAULT_IRIS);
    let frames = render_frames(&model, texture.as_ref(), iris, &plan.poses, s.view, s.size)?;
    let glb = match s.motion {
        Motion::Speech(_) => Some(speech_glb(
            &model,
            texture.as_ref(),
            iris,
            &plan.poses,
            plan.fps,
        )?),
        _ => None,
    };
    let written = write_animation(
        &s.out,
        &frames,
        plan.fps,
        plan.sound.as_ref(),
        glb.as_deref(),
    )?;
    let seconds = frames.len().saturating_sub(1) as f64 / plan.fps;
    println!(
        "rendered {} frames ({seconds:.1} s at {} fps) into {}; animation: {}",
        frames.len(),
        plan.fps,
        s.out.display(),
        written.gif.display()
    );
    if glb.is_some() {
        println!(
            "  glTF with the speech: {}",
            s.out.join(SPEECH_GLB_FILE).display()
        );
    }
    match written.mp4 {
        Some(Mp4::Staged) => println!("  with sound: {}", s.out.join(MP4_FILE).display()),
        Some(Mp4::NoFfmpeg) => eprintln!(
            "notice: ffmpeg is not on the PATH, so {MP4_FILE} was not written (the frames, GIF and {AUDIO_FILE} were)"
        ),
        None => {}
    }
    Ok(())
}

/// The iris colour recorded in `fit-report.json` beside the model, if any.
fn read_iris(dir: &Path) -> Option<[u8; 3]> {
    let v: serde_json::Value = crate::io::read_json(&dir.join("fit-report.json")).ok()?;
    let a = v.get("iris")?.as_array()?;
    let c = |i: usize| a.get(i)?.as_u64().and_then(|x| u8::try_from(x).ok());
    Some([c(0)?, c(1)?, c(2)?])
}
