//! The spoken clip: the bundled greeting ([`crate::anim::speech::hello`]) played on the
//! subject's latest fitted face, from the front, as a GIF that plays once, so an operator
//! sees the mouth move on the person's own face before accepting the points.
//!
//! Why lazily: the page refits after every drop and a refit must stay fast, while most
//! fits are never spoken. So a refit only hands over its fitted face (model, texture and
//! iris, moved, not copied) and the clip is rendered when the page asks for it, kept for
//! that fit and dropped with the next one.
//!
//! Why on the asking request's thread, one frame at a time: the refit worker never waits
//! for a clip, and the clip waits between frames while a refit runs, so a refit shares the
//! cores with at most one frame of a clip. Memory stays bounded: faces and clips are kept
//! for the latest [`CLIP_SUBJECTS`] subjects only, and one clip is rendered at a time.

use super::lock;
use crate::anim::deform_pose;
use crate::anim::pose::Pose;
use crate::anim::speech::hello::hello_poses;
use crate::cli::animate::GIF_SPEED;
use crate::error::{Error, Result};
use crate::model::FaceModel;
use crate::render::camera::ViewPreset;
use crate::render::raster::RenderSettings;
use crate::render::{preset_camera, FaceScene, FaceStyle};
use image::codecs::gif::GifEncoder;
use image::{Delay, DynamicImage, Frame as GifFrame, RgbImage};
use std::collections::VecDeque;
use std::path::PathBuf;
use std::sync::{Arc, Mutex};
use std::time::Instant;

/// Frame rate of the clip: 25 fps is `facefit animate`'s default, smooth enough for the
/// lips' quick closures (an M/B/P lasts 60-100 ms), and a whole number of the GIF's
/// centisecond delays (4).
pub const CLIP_FPS: f64 = 25.0;

/// Subjects whose fitted face (and clip, once asked for) is kept: the one being edited and
/// the one before it, as the photo cache does. A face is about 1 MB (a 512-texel atlas and
/// a 1446-vertex model), a clip about 2 MB (64 frames at 240 x 300, each with its own
/// palette), so the cache is small whatever the queue's length.
pub const CLIP_SUBJECTS: usize = 2;

/// The name the GIF encoder's messages give the clip.
const CLIP_NAME: &str = "speech.gif";

/// What a refit hands over for a clip: the fitted model, its texture and iris colour.
#[derive(Debug)]
pub struct SpeakingFace {
    /// The fitted model at rest.
    pub model: FaceModel,
    /// Its texture atlas.
    pub texture: RgbImage,
    /// The iris colour of its eyes.
    pub iris: [u8; 3],
}

/// A rendered clip.
#[derive(Debug)]
pub struct Clip {
    /// The GIF, played once per load.
    pub gif: Vec<u8>,
    /// Frames in it.
    pub frames: usize,
    /// Milliseconds its rendering and encoding took, pauses for refits included.
    pub render_ms: f64,
}

/// How a clip asked for was had.
#[derive(Debug)]
pub enum Spoken {
    /// Kept from an earlier request for the same fit.
    Cached(Arc<Clip>),
    /// Rendered for this request.
    Rendered(Arc<Clip>),
}

impl Spoken {
    /// The clip, however had.
    pub fn clip(&self) -> &Arc<Clip> {
        match self {
            Spoken::Cached(c) | Spoken::Rendered(c) => c,
        }
    }
}

/// One subject's latest fitted face and, once asked for, its clip.
#[derive(Debug)]
struct Entry {
    subject: usize,
    face: Arc<SpeakingFace>,
    clip: Option<Arc<Clip>>,
}

/// The fitted faces and clips of the latest subjects; see the module documentation.
#[derive(Debug)]
pub struct ClipCache {
    /// The clip's poses, sampled once.
    poses: Vec<Pose>,
    /// Most recently fitted first.
    entries: Mutex<VecDeque<Entry>>,
    /// Held while a clip renders: one at a time, and a second request for the same clip
    /// waits for the first's instead of rendering it again.
    rendering: Mutex<()>,
}

impl ClipCache {
    /// An empty cache with the bundled clip's poses at [`CLIP_FPS`].
    ///
    /// # Errors
    /// Only if the bundled track or visemes are broken.
    pub fn new() -> Result<ClipCache> {
        Ok(ClipCache {
            poses: hello_poses(CLIP_FPS)?,
            entries: Mutex::new(VecDeque::new()),
            rendering: Mutex::new(()),
        })
    }

    /// Frames of the clip.
    pub fn frame_count(&self) -> usize {
        self.poses.len()
    }

    /// Takes `subject`'s newly fitted face, dropping its previous face and clip, and lets
    /// go of the least recently fitted subject beyond [`CLIP_SUBJECTS`]. Renders nothing.
    pub fn offer(&self, subject: usize, face: Arc<SpeakingFace>) {
        let mut entries = lock(&self.entries);
        entries.retain(|e| e.subject != subject);
        entries.push_front(Entry {
            subject,
            face,
            clip: None,
        });
        entries.truncate(CLIP_SUBJECTS);
    }

    /// Whether `subject`'s latest fit has its clip rendered already.
    pub fn is_cached(&self, subject: usize) -> bool {
        lock(&self.entries)
            .iter()
            .any(|e| e.subject == subject && e.clip.is_some())
    }

    /// The face and clip kept for `subject`.
    fn lookup(&self, subject: usize) -> Option<(Arc<SpeakingFace>, Option<Arc<Clip>>)> {
        let entries = lock(&self.entries);
        let e = entries.iter().find(|e| e.subject == subject)?;
        Some((Arc::clone(&e.face), e.clip.clone()))
    }

    /// `subject`'s clip at `size`, once `pause` returns (a refit running now finishes
    /// first, so the clip is of its fit): kept, or rendered now (calling `pause` before
    /// every frame) and kept while the face it was rendered from is still the latest.
    /// `None` when no face is kept for `subject` (never fitted, or let go for later ones).
    ///
    /// # Errors
    /// As [`render_clip`].
    pub fn clip(
        &self,
        subject: usize,
        size: (u32, u32),
        pause: &dyn Fn(),
    ) -> Option<Result<Spoken>> {
        pause();
        if let (_, Some(clip)) = self.lookup(subject)? {
            return Some(Ok(Spoken::Cached(clip)));
        }
        let _one_at_a_time = lock(&self.rendering);
        // Another request may have rendered it, or a refit replaced the face, meanwhile.
        let (face, kept) = self.lookup(subject)?;
        if let Some(clip) = kept {
            return Some(Ok(Spoken::Cached(clip)));
        }
        let clip = match render_clip(&face, &self.poses, size, pause) {
            Ok(c) => Arc::new(c),
            Err(e) => return Some(Err(e)),
        };
        let mut entries = lock(&self.entries);
        if let Some(e) = entries
            .iter_mut()
            .find(|e| e.subject == subject && Arc::ptr_eq(&e.face, &face))
        {
            e.clip = Some(Arc::clone(&clip));
        }
        Some(Ok(Spoken::Rendered(clip)))
    }
}

/// The clip of `poses` on `face` from the front at `size`, framed on the face at rest as
/// the page's front render is, encoded as a GIF at [`CLIP_FPS`] that plays once and ends
/// at rest (no loop: the page's Speak replays it). Each frame is encoded as soon as it is
/// drawn, so one frame is held at a time; `pause` is called before every frame.
///
/// # Errors
/// A render or GIF encoding failure.
pub fn render_clip(
    face: &SpeakingFace,
    poses: &[Pose],
    size: (u32, u32),
    pause: &dyn Fn(),
) -> Result<Clip> {
    let start = Instant::now();
    let camera = preset_camera(&face.model.positions(), ViewPreset::Front, size.0, size.1)?;
    let style = FaceStyle {
        iris: face.iris,
        ..FaceStyle::default()
    };
    let scene = FaceScene::new(&face.model, &style);
    let settings = RenderSettings::default();
    let fail = |e: image::ImageError| Error::Image {
        path: PathBuf::from(CLIP_NAME),
        message: format!("cannot encode GIF: {e}"),
    };
    let delay = Delay::from_numer_denom_ms((1000.0 / CLIP_FPS).round() as u32, 1);
    let mut gif = Vec::new();
    {
        // No repeat set: the encoder writes no looping extension.
        let mut encoder = GifEncoder::new_with_speed(&mut gif, GIF_SPEED);
        for pose in poses {
            pause();
            let posed = deform_pose(&face.model, pose);
            let frame = scene.render_posed(&posed, Some(&face.texture), &camera, &settings)?;
            let rgba = DynamicImage::ImageRgb8(frame.color).to_rgba8();
            encoder
                .encode_frame(GifFrame::from_parts(rgba, 0, 0, delay))
                .map_err(fail)?;
        }
    }
    Ok(Clip {
        gif,
        frames: poses.len(),
        render_ms: start.elapsed().as_secs_f64() * 1e3,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::anim::expression::ExpressionSet;
    use crate::landmarks::scheme::{LandmarkId, Midline};
    use crate::model::generic::bundled_generic;
    use crate::review::live::{refit, LiveConfig};
    use crate::review::photos::PhotoCache;
    use image::codecs::gif::GifDecoder;
    use image::AnimationDecoder;
    use std::cell::Cell;

    /// A small clip size for the tests that only count renders.
    const SMALL: (u32, u32) = (48, 60);

    /// The bundled sample fitted from its truth points, as the page's refit fits it.
    fn sample_face() -> SpeakingFace {
        let landmarks = crate::sample::sample_dir().join(crate::synth::TRUTH_FILE);
        let (_, face) = refit(
            &bundled_generic().unwrap(),
            &ExpressionSet::bundled().unwrap(),
            &landmarks,
            &LiveConfig::default(),
            &PhotoCache::new(),
        )
        .unwrap();
        face
    }

    /// The GIF's frames, composed, as RGBA images.
    fn frames_of(gif: &[u8]) -> Vec<image::RgbaImage> {
        GifDecoder::new(std::io::Cursor::new(gif))
            .unwrap()
            .into_frames()
            .collect_frames()
            .unwrap()
            .into_iter()
            .map(|f| f.into_buffer())
            .collect()
    }

    /// Mean absolute difference of two frames over a square of `half` pixels round `at`.
    fn difference_round(
        a: &image::RgbaImage,
        b: &image::RgbaImage,
        at: (f64, f64),
        half: i64,
    ) -> f64 {
        let (mut sum, mut n) = (0.0, 0.0);
        for y in (at.1 as i64 - half)..=(at.1 as i64 + half) {
            for x in (at.0 as i64 - half)..=(at.0 as i64 + half) {
                let (Ok(x), Ok(y)) = (u32::try_from(x), u32::try_from(y)) else {
                    continue;
                };
                if x < a.width() && y < a.height() {
                    let (p, q) = (a.get_pixel(x, y).0, b.get_pixel(x, y).0);
                    sum += (0..3).map(|c| f64::from(p[c].abs_diff(q[c]))).sum::<f64>() / 3.0;
                    n += 1.0;
                }
            }
        }
        sum / n
    }

    #[test]
    fn the_clip_is_a_gif_of_every_pose_whose_mouth_moves_and_whose_brow_stays() {
        let face = sample_face();
        let poses = hello_poses(CLIP_FPS).unwrap();
        let size = LiveConfig::default().render_size;
        let clip = render_clip(&face, &poses, size, &|| {}).unwrap();
        let frames = frames_of(&clip.gif);
        assert_eq!((clip.frames, frames.len()), (poses.len(), poses.len()));
        assert!(frames.iter().all(|f| f.dimensions() == size));
        let looping = clip.gif.windows(11).any(|w| w == b"NETSCAPE2.0");
        assert!(!looping, "the clip plays once per load");
        // Where the lips meet and the glabella, in the clip's picture.
        let camera =
            preset_camera(&face.model.positions(), ViewPreset::Front, size.0, size.1).unwrap();
        let at = |m: Midline| {
            let p = camera.project_point(face.model.landmark_position(LandmarkId::Midline(m)));
            (p.pixel.x, p.pixel.y)
        };
        let (mouth, brow) = (at(Midline::Stomion), at(Midline::Glabella));
        let widest = (0..poses.len())
            .max_by(|&a, &b| poses[a].jaw.total_cmp(&poses[b].jaw))
            .unwrap();
        let moved = difference_round(&frames[0], &frames[widest], mouth, 6);
        let still = difference_round(&frames[0], &frames[widest], brow, 6);
        assert!(moved > 15.0, "the mouth changed by {moved:.1} levels");
        assert!(still < 2.0, "the brow changed by {still:.1} levels");
        println!(
            "clip: {} frames at {}x{} in {:.0} ms, {} KiB",
            clip.frames,
            size.0,
            size.1,
            clip.render_ms,
            clip.gif.len() / 1024
        );
    }

    #[test]
    fn a_fit_renders_no_clip_and_the_first_request_renders_the_one_the_second_gets() {
        let cache = ClipCache::new().unwrap();
        cache.offer(0, Arc::new(sample_face()));
        assert!(!cache.is_cached(0), "an offered face is not spoken yet");
        let pauses = Cell::new(0);
        let count = || pauses.set(pauses.get() + 1);
        let first = cache.clip(0, SMALL, &count).unwrap().unwrap();
        // Once before looking, then once before each frame.
        assert_eq!(pauses.get(), cache.frame_count() + 1);
        assert!(matches!(first, Spoken::Rendered(_)) && cache.is_cached(0));
        let second = cache.clip(0, SMALL, &|| {}).unwrap().unwrap();
        assert!(matches!(second, Spoken::Cached(_)));
        assert!(Arc::ptr_eq(first.clip(), second.clip()));
    }

    #[test]
    fn a_new_fit_drops_the_clip_of_the_previous_one() {
        let cache = ClipCache::new().unwrap();
        let face = Arc::new(sample_face());
        cache.offer(0, Arc::clone(&face));
        let old = cache.clip(0, SMALL, &|| {}).unwrap().unwrap();
        cache.offer(0, face);
        assert!(!cache.is_cached(0));
        let new = cache.clip(0, SMALL, &|| {}).unwrap().unwrap();
        assert!(matches!(new, Spoken::Rendered(_)));
        assert!(!Arc::ptr_eq(old.clip(), new.clip()));
    }

    #[test]
    fn only_the_latest_subjects_faces_are_kept() {
        let cache = ClipCache::new().unwrap();
        let face = Arc::new(sample_face());
        for subject in 0..=CLIP_SUBJECTS {
            cache.offer(subject, Arc::clone(&face));
        }
        assert!(
            cache.clip(0, SMALL, &|| {}).is_none(),
            "the oldest was let go"
        );
        assert!(cache.clip(CLIP_SUBJECTS, SMALL, &|| {}).is_some());
        assert!(cache.clip(7, SMALL, &|| {}).is_none(), "never fitted");
    }
}
