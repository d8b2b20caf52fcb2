//! The review page's re-detection, server side: the bundled sample pair (two 800 x 1000
//! photos, 0.8 MP each) after the operator dragged the side's nose tip, re-detected with
//! every manual point as a constraint and saved (both views detected, merged, written with
//! a backup), and the same followed by the live refit the page then shows (fit, 512-texel
//! texture, four renders). The server's photo cache is warm, as it is once the page has
//! shown the subject; the last case decodes the photos again for each step, as a cold
//! cache does. OpenCV's worker threads are switched off, so this is one core's time.

use criterion::{criterion_group, criterion_main, BatchSize, Criterion};
use facefit::anim::expression::ExpressionSet;
use facefit::detect::{detect_files, DetectConfig, Photos};
use facefit::geometry::{PixelPoint, View};
use facefit::landmarks::file::Observation;
use facefit::landmarks::scheme::LandmarkId;
use facefit::model::generic::bundled_generic;
use facefit::review::live::{refit, LiveConfig};
use facefit::review::photos::PhotoCache;
use facefit::review::redetect::{redetect, Turn};
use facefit::review::store;

/// How far the operator's drag moved the side's nose tip from the detector's reading,
/// photo pixels: a correction of a few millimetres.
const DRAG: (f64, f64) = (-8.0, 5.0);

fn bench(c: &mut Criterion) {
    opencv::core::set_num_threads(1).expect("OpenCV takes a thread count");
    let generic = bundled_generic().expect("the bundled generic model loads");
    let expressions = ExpressionSet::bundled().expect("the bundled expressions load");
    let dir = tempfile::tempdir().expect("a temporary folder");
    for f in ["front.png", "side.png"] {
        std::fs::copy(facefit::sample::sample_dir().join(f), dir.path().join(f))
            .expect("the sample photos copy");
    }
    let path = dir.path().join("landmarks.json");
    let photos = Photos {
        front: Some(dir.path().join("front.png")),
        side: Some(dir.path().join("side.png")),
    };
    let cfg = DetectConfig::default();
    let mut file = detect_files(&photos, &path, "s001", &generic, &cfg)
        .expect("the sample is detected")
        .file;
    let nose = LandmarkId::parse("pronasale").expect("a scheme id");
    let p = file.seen(nose, View::Side).expect("the side's nose tip");
    file.set(
        nose,
        View::Side,
        Observation::manual(PixelPoint::new(p.x + DRAG.0, p.y + DRAG.1)),
    );
    file.save(&path).expect("the landmark file saves");
    let start = std::fs::read(&path).expect("the landmark file reads");
    let reset = || {
        std::fs::write(&path, &start).expect("the landmark file resets");
        store::etag_of(&start)
    };
    let live = LiveConfig::default();
    // The server's cache, warm after the page's first refit, as it is when an operator drags.
    let cache = PhotoCache::new();
    let mut group = c.benchmark_group("review");
    group.sample_size(10);
    group.bench_function("re-detect 0.8 MP pair", |b| {
        b.iter_batched(
            reset,
            |etag| redetect(&path, &etag, Turn::Keep, &generic, &cfg, &cache).expect("re-detected"),
            BatchSize::PerIteration,
        )
    });
    group.bench_function("re-detect and refit 0.8 MP pair", |b| {
        b.iter_batched(
            reset,
            |etag| {
                redetect(&path, &etag, Turn::Keep, &generic, &cfg, &cache).expect("re-detected");
                refit(&generic, &expressions, &path, &live, &cache).expect("refitted")
            },
            BatchSize::PerIteration,
        )
    });
    group.bench_function(
        "re-detect and refit 0.8 MP pair, photos decoded again",
        |b| {
            b.iter_batched(
                reset,
                |etag| {
                    let cold = PhotoCache::new();
                    redetect(&path, &etag, Turn::Keep, &generic, &cfg, &cold).expect("re-detected");
                    refit(&generic, &expressions, &path, &live, &cold).expect("refitted")
                },
                BatchSize::PerIteration,
            )
        },
    );
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
