//! `facefit demo [-o DIR]`: the whole pipeline on the bundled sample subject.

use crate::anim::expression::{ExpressionSet, Sequence, SIX_EXPRESSIONS};
use crate::anim::pose::Pose;
use crate::anim::speech::hello::{hello_poses, HELLO_PATH};
use crate::error::Result;
use crate::geometry::{Facing, Side};
use crate::model::generic::bundled_generic;
use crate::photo::SubjectPhotos;
use crate::pipeline::{fit_subject_with_photos, write_outputs, FitOptions, SubjectFit};
use crate::render::camera::ViewPreset;
use crate::render::raster::RenderSettings;
use crate::render::{preset_camera, render_face, FaceStyle};
use clap::Args;
use image::DynamicImage;
use std::path::PathBuf;

use super::animate::{render_frames, sequence_poses, speech_glb, write_animation, CameraView};

/// Flags of `facefit demo`.
#[derive(Debug, Args)]
#[command(
    after_help = "Example:\n  facefit demo -o out/demo\n\nFits the bundled sample (data/samples/s001), writes the model, renders and one\nanimation per expression and a spoken clip (data/speech/hello.tsv) into DIR, and prints\nwhere everything went."
)]
pub struct DemoArgs {
    /// Output folder.
    #[arg(short, long, default_value = "out/demo")]
    out: PathBuf,
    /// Frames per second of the expression animations and the spoken clip.
    #[arg(long, default_value_t = 12.0)]
    fps: f64,
}

/// Validated settings of `facefit demo`.
#[derive(Debug)]
pub struct DemoSettings {
    /// Output folder.
    pub out: PathBuf,
    /// Animation frame rate.
    pub fps: f64,
}

impl DemoArgs {
    /// Checks the flags.
    ///
    /// # Errors
    /// [`crate::Error::Setting`] for a bad output path or frame rate.
    pub fn settings(self) -> Result<DemoSettings> {
        super::fit::check_out_dir(&self.out)?;
        if !(self.fps > 0.0 && self.fps <= crate::anim::expression::MAX_FPS) {
            return Err(crate::Error::Setting(format!(
                "--fps {} is out of range",
                self.fps
            )));
        }
        Ok(DemoSettings {
            out: self.out,
            fps: self.fps,
        })
    }
}

/// Size of the demo's stills and animation frames.
const DEMO_FRAME: (u32, u32) = (400, 500);

/// The overview picture in `DIR/renders/`: the sample's two photos, then the three stills
/// (the README's docs/demo.png, remade by scripts/make_sample.sh).
pub const OVERVIEW_FILE: &str = "overview.png";
/// Background of the overview behind the photos: white, so the photos' own backdrops show
/// as photos.
const OVERVIEW_PAPER: [u8; 3] = [255, 255, 255];

/// The photos, each scaled to fit [`DEMO_FRAME`] at 80 % (so they read as pictures within
/// the page), side by side and centred, then the stills at their own size.
fn overview(photos: &[&image::RgbImage], stills: &[image::RgbImage]) -> image::RgbImage {
    /// Share of a frame a photo takes: a margin of paper round each.
    const PHOTO_SHARE: f64 = 0.8;
    let (fw, fh) = DEMO_FRAME;
    let cells = u32::try_from(photos.len() + stills.len()).unwrap_or(u32::MAX);
    let mut page = image::RgbImage::from_pixel(fw * cells, fh, image::Rgb(OVERVIEW_PAPER));
    let mut x = 0;
    for p in photos {
        let f = (f64::from(fw) / f64::from(p.width())).min(f64::from(fh) / f64::from(p.height()))
            * PHOTO_SHARE;
        let (w, h) = (
            ((f64::from(p.width()) * f).round() as u32).max(1),
            ((f64::from(p.height()) * f).round() as u32).max(1),
        );
        let small = image::imageops::resize(*p, w, h, image::imageops::FilterType::Triangle);
        image::imageops::replace(
            &mut page,
            &small,
            i64::from(x + (fw - w) / 2),
            i64::from((fh - h) / 2),
        );
        x += fw;
    }
    for s in stills {
        image::imageops::replace(&mut page, s, i64::from(x), 0);
        x += fw;
    }
    page
}

/// Detects the landmarks on the sample's photos into `out/landmarks.json` and returns its
/// path.
///
/// # Errors
/// Whatever detection refuses.
fn detect_sample(
    generic: &crate::model::FaceModel,
    photos: &SubjectPhotos,
    out: &std::path::Path,
) -> Result<PathBuf> {
    let path = out.join("landmarks.json");
    let outcome = crate::detect::detect_images(
        photos,
        &path,
        crate::sample::SAMPLE_ID,
        generic,
        &crate::detect::DetectConfig::default(),
    )?;
    if let Some(photo) = outcome.no_face {
        return Err(crate::error::Error::NoFace(photo));
    }
    outcome.file.save(&path)?;
    println!(
        "  landmarks: detected on the sample photos: {}",
        path.display()
    );
    for w in &outcome.warnings {
        println!("    warning: {w}");
    }
    Ok(path)
}

/// The fit of the sample's exact truth points (its truth.json is a landmark file).
///
/// # Errors
/// Whatever the fit refuses.
fn bundled_fit(
    generic: &crate::model::FaceModel,
    sample: &std::path::Path,
    photos: &SubjectPhotos,
) -> Result<SampleFit> {
    let path = sample.join(crate::synth::TRUTH_FILE);
    let (file, result) = fit_subject_with_photos(generic, &path, photos, &FitOptions::default())?;
    Ok((path, file, result))
}

/// The landmark file fitted, as loaded, and the fit.
type SampleFit = (
    PathBuf,
    crate::landmarks::file::LandmarkFile,
    crate::pipeline::SubjectFit,
);

/// Fits the sample in `sample` from its detected landmarks (written to `out`), or from its
/// truth points when detection or that fit fails; returns the fit and the sample's photos,
/// read and decoded once for detection, the texture and the overview picture.
///
/// # Errors
/// An unreadable sample photo; whatever the truth points' fit refuses.
fn fit_sample(
    generic: &crate::model::FaceModel,
    sample: &std::path::Path,
    out: &std::path::Path,
) -> Result<(SampleFit, SubjectPhotos)> {
    let photos = SubjectPhotos::load(
        Some(&sample.join("front.png")),
        Some(&sample.join("side.png")),
    )?;
    let fitted = match detect_sample(generic, &photos, out) {
        Ok(detected) => {
            match fit_subject_with_photos(generic, &detected, &photos, &FitOptions::default()) {
                Ok((file, result)) => (detected, file, result),
                Err(e) => {
                    println!("  the detected landmarks do not fit ({e}); using the sample's truth points");
                    bundled_fit(generic, sample, &photos)?
                }
            }
        }
        Err(e) => {
            println!("  detection failed ({e}); using the sample's truth points");
            bundled_fit(generic, sample, &photos)?
        }
    };
    Ok((fitted, photos))
}

/// Runs the demo.
///
/// # Errors
/// Whatever a stage refuses.
pub fn run(s: &DemoSettings) -> Result<()> {
    let generic = bundled_generic()?;
    let expressions = ExpressionSet::bundled()?;
    let sample = crate::sample::sample_dir();
    println!("facefit demo: sample subject {}", sample.display());
    crate::io::create_dir(&s.out)?;
    let ((landmarks, file, result), photos) = fit_sample(&generic, &sample, &s.out)?;
    let written = write_outputs(&s.out, &landmarks, &file, &result, &expressions)?;
    println!(
        "  fitted in {:.1} ms; model and exports:",
        result.fitted.report.total_ms()
    );
    for p in &written {
        println!("    {}", p.display());
    }
    write_stills(s, &result, &photos)?;
    write_animations(s, &result, &expressions)
}

/// The three renders and the overview of photos and renders, in `renders/`.
fn write_stills(s: &DemoSettings, result: &SubjectFit, photos: &SubjectPhotos) -> Result<()> {
    let model = &result.fitted.model;
    let renders = s.out.join("renders");
    crate::io::create_dir(&renders)?;
    let style = FaceStyle {
        iris: result.iris,
        ..FaceStyle::default()
    };
    let positions = model.positions();
    let (w, h) = DEMO_FRAME;
    let mut stills = Vec::new();
    for (name, preset) in [
        ("front", ViewPreset::Front),
        ("side", ViewPreset::Side(Facing::Left)),
        ("three_quarter", ViewPreset::ThreeQuarter(Side::Left)),
    ] {
        let camera = preset_camera(&positions, preset, w, h)?;
        let frame = render_face(
            model,
            &positions,
            Some(&result.texture.atlas),
            &style,
            &camera,
            &RenderSettings::default(),
        )?;
        let p = renders.join(format!("{name}.png"));
        crate::io::write_png_atomic(&p, &DynamicImage::ImageRgb8(frame.color.clone()))?;
        println!("  render: {}", p.display());
        stills.push(frame.color);
    }
    // The photos decoded for detection and the texture, not read again.
    let pictures: Vec<&image::RgbImage> = [&photos.front, &photos.side]
        .into_iter()
        .flatten()
        .map(|p| &p.image)
        .collect();
    let p = renders.join(OVERVIEW_FILE);
    crate::io::write_png_atomic(&p, &DynamicImage::ImageRgb8(overview(&pictures, &stills)))?;
    println!("  overview (photos and renders): {}", p.display());
    Ok(())
}

/// One animation per expression and the spoken clip (with its glTF), in `animations/`.
fn write_animations(
    s: &DemoSettings,
    result: &SubjectFit,
    expressions: &ExpressionSet,
) -> Result<()> {
    let model = &result.fitted.model;
    let texture = Some(&result.texture.atlas);
    let frames_of = |poses: &[Pose]| {
        render_frames(
            model,
            texture,
            result.iris,
            poses,
            CameraView::ThreeQuarter,
            DEMO_FRAME,
        )
    };
    for name in SIX_EXPRESSIONS {
        let seq = Sequence::for_expression(name, s.fps);
        let frames = frames_of(&sequence_poses(&seq, expressions))?;
        let out = s.out.join("animations").join(name);
        let written = write_animation(&out, &frames, s.fps, None, None)?;
        println!(
            "  {name}: {} ({} frames)",
            written.gif.display(),
            frames.len()
        );
    }
    let poses = hello_poses(s.fps)?;
    let frames = frames_of(&poses)?;
    let glb = speech_glb(model, texture, result.iris, &poses, s.fps)?;
    let out = s.out.join("animations").join("speech");
    let written = write_animation(&out, &frames, s.fps, None, Some(&glb))?;
    println!(
        "  speech ({HELLO_PATH}): {} ({} frames)",
        written.gif.display(),
        frames.len()
    );
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_demo_reads_and_decodes_each_sample_photo_once_for_detection_fit_and_overview() {
        use crate::io::counted::{DECODES, READS};
        let dir = tempfile::tempdir().unwrap();
        let sample = dir.path().join("sample");
        std::fs::create_dir_all(&sample).unwrap();
        for f in ["front.png", "side.png", crate::synth::TRUTH_FILE] {
            std::fs::copy(crate::sample::sample_dir().join(f), sample.join(f)).unwrap();
        }
        let generic = bundled_generic().unwrap();
        let out = dir.path().join("out");
        std::fs::create_dir_all(&out).unwrap();
        let ((landmarks, _, result), photos) = fit_sample(&generic, &sample, &out).unwrap();
        assert_eq!(
            landmarks,
            out.join("landmarks.json"),
            "fitted from the detection"
        );
        assert!(
            result.texture.side_colour_transform.is_some(),
            "both photos textured"
        );
        // The photos handed back are the ones the overview draws.
        assert!(photos.front.is_some() && photos.side.is_some());
        for f in ["front.png", "side.png"] {
            let p = sample.join(f);
            assert_eq!((READS.of(&p), DECODES.of(&p)), (1, 1), "{f}");
        }
    }

    #[test]
    fn the_overview_puts_the_scaled_photos_then_the_stills_side_by_side() {
        let (fw, fh) = DEMO_FRAME;
        let photo = image::RgbImage::from_pixel(800, 1000, image::Rgb([10, 20, 30]));
        let still = image::RgbImage::from_pixel(fw, fh, image::Rgb([200, 100, 50]));
        let page = overview(&[&photo, &photo], &[still.clone(), still.clone(), still]);
        assert_eq!((page.width(), page.height()), (5 * fw, fh));
        // Each photo is centred in its cell with paper round it.
        assert_eq!(page.get_pixel(fw / 2, fh / 2).0, [10, 20, 30]);
        assert_eq!(page.get_pixel(fw + fw / 2, fh / 2).0, [10, 20, 30]);
        assert_eq!(page.get_pixel(2, 2).0, OVERVIEW_PAPER);
        // The stills fill their cells.
        assert_eq!(page.get_pixel(2 * fw + 1, 1).0, [200, 100, 50]);
        assert_eq!(page.get_pixel(5 * fw - 1, fh - 1).0, [200, 100, 50]);
    }
}
