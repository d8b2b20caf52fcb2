//! Speed of a speech animation as `facefit animate --speech` makes it: a 10-second track
//! (the demo's `data/speech/hello.tsv` repeated end to end) on the fitted bundled sample
//! with its texture, coarticulated, blinked and rendered at 400 x 500, all frames at
//! 25 fps. Frames per second of output is the frame count over the measured time. The
//! second case is the glTF of the same track (its frames baked into morph weights).

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use facefit::anim::speech::animation::SpeechAnimation;
use facefit::anim::speech::blink::{BlinkConfig, Blinking};
use facefit::anim::speech::timeline::CoarticulationConfig;
use facefit::anim::speech::visemes::VisemeSet;
use facefit::anim::speech::{Cue, SpeechFormat, SpeechTrack};
use facefit::cli::animate::{render_frames, speech_glb, CameraView};
use facefit::model::generic::bundled_generic;
use facefit::photo::SubjectPhotos;
use facefit::pipeline::{fit_subject_with_photos, FitOptions};
use facefit::sample::sample_dir;
use std::path::Path;

/// Seconds of speech rendered per iteration.
const TRACK_S: f64 = 10.0;
/// Output frame rate.
const FPS: f64 = 25.0;
/// Frame size, as the demo renders.
const SIZE: (u32, u32) = (400, 500);

/// The demo's track repeated until it lasts [`TRACK_S`].
fn ten_seconds(set: &VisemeSet) -> SpeechTrack {
    let hello = Path::new(env!("CARGO_MANIFEST_DIR")).join("data/speech/hello.tsv");
    let one = SpeechTrack::load(&hello, Some(SpeechFormat::RhubarbTsv), set).expect("hello.tsv");
    let mut cues: Vec<Cue> = Vec::new();
    let mut offset = 0.0;
    while offset < TRACK_S {
        for c in &one.cues {
            if c.start + offset < TRACK_S {
                cues.push(Cue {
                    start: c.start + offset,
                    end: (c.end + offset).min(TRACK_S),
                    shape: c.shape.clone(),
                });
            }
        }
        offset += one.duration();
    }
    SpeechTrack { cues }
}

fn bench_speech(c: &mut Criterion) {
    let generic = bundled_generic().expect("the bundled generic model");
    let dir = sample_dir();
    let photos = SubjectPhotos::load(Some(&dir.join("front.png")), Some(&dir.join("side.png")))
        .expect("the sample photos");
    let truth = facefit::sample::sample_truth_path();
    let (_, fitted) = fit_subject_with_photos(&generic, &truth, &photos, &FitOptions::default())
        .expect("the sample fits");
    let model = &fitted.fitted.model;
    let set = VisemeSet::bundled().expect("the bundled visemes");
    let track = ten_seconds(&set);
    let animation = SpeechAnimation::new(
        &track,
        &set,
        &Default::default(),
        Blinking::Automatic,
        &CoarticulationConfig::default(),
        &BlinkConfig::default(),
    )
    .expect("the animation");
    let frames = animation.frame_poses(FPS).len() as u64;
    let mut group = c.benchmark_group("speech");
    group.sample_size(10);
    group.throughput(Throughput::Elements(frames));
    group.bench_function(
        format!("{TRACK_S}s track, {frames} frames at 400x500"),
        |b| {
            b.iter(|| {
                let poses = animation.frame_poses(FPS);
                render_frames(
                    model,
                    Some(&fitted.texture.atlas),
                    fitted.iris,
                    &poses,
                    CameraView::ThreeQuarter,
                    SIZE,
                )
                .expect("frames")
            })
        },
    );
    // The glTF `animate --speech` writes beside the frames: every target, the mouth's
    // inside and the track baked into weights.
    let poses = animation.frame_poses(FPS);
    group.bench_function(format!("{TRACK_S}s track baked into face.glb"), |b| {
        b.iter(|| {
            speech_glb(model, Some(&fitted.texture.atlas), fitted.iris, &poses, FPS).expect("glb")
        })
    });
    group.finish();
}

criterion_group!(benches, bench_speech);
criterion_main!(benches);
