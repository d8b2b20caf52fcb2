//! Detection speed: one 1-megapixel view (the bundled sample's photos scaled to
//! 900 x 1120), front and side separately. Detection is single-threaded and OpenCV's own
//! worker threads are switched off here, so this is one core's time.

use criterion::{criterion_group, criterion_main, Criterion};
use facefit::detect::{detect_front_photo, detect_side_photo, DetectConfig};
use facefit::model::generic::bundled_generic;
use std::collections::BTreeMap;
use std::path::Path;

/// A 1-megapixel frame of the sample's 4:5 aspect.
const MEGAPIXEL_VIEW: (u32, u32) = (900, 1120);

fn bench(c: &mut Criterion) {
    // OpenCV parallelises the cascades over its own threads by default; one core means one.
    opencv::core::set_num_threads(1).expect("OpenCV takes a thread count");
    let generic = bundled_generic().expect("the bundled generic model loads");
    let dir = facefit::sample::sample_dir();
    let load = |name: &str| {
        let img = facefit::photo::load_photo(&dir.join(name)).expect("sample photo");
        image::imageops::resize(
            &img,
            MEGAPIXEL_VIEW.0,
            MEGAPIXEL_VIEW.1,
            image::imageops::FilterType::Triangle,
        )
    };
    let (front, side) = (load("front.png"), load("side.png"));
    let cfg = DetectConfig::default();
    let none = BTreeMap::new();
    c.bench_function("detect front 1 MP", |b| {
        b.iter(|| detect_front_photo(&front, Path::new("front.png"), &none, &generic, &cfg))
    });
    c.bench_function("detect side 1 MP", |b| {
        b.iter(|| detect_side_photo(&side, Path::new("side.png"), &none, &generic, &cfg))
    });
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(10);
    targets = bench
}
criterion_main!(benches);
