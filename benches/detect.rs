//! Detection speed: one 1-megapixel view (the bundled sample's photos scaled to
//! 900 x 1120, and a real front photo of `tests/data/realdev` scaled to the same size),
//! front and side separately, and the front regressor alone. Detection is single-threaded and OpenCV's own
//! worker threads are switched off here, so this is one core's time.

use criterion::{criterion_group, criterion_main, Criterion};
use facefit::detect::front::regress;
use facefit::detect::{detect_front_photo, detect_side_photo, template, DetectConfig, Finding};
use facefit::geometry::Side;
use facefit::landmarks::scheme::{LandmarkId, Lateral};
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
    // The same without template refinement: the difference is the templates' cost.
    let mut plain = cfg.clone();
    plain.front.templates = facefit::detect::template::TemplateConfig::off();
    c.bench_function("detect front 1 MP without templates", |b| {
        b.iter(|| detect_front_photo(&front, Path::new("front.png"), &none, &generic, &plain))
    });
    // One template match alone (the detector makes eight): where the detector put the
    // right outer eye corner, at the detected eyes' scale.
    let d = detect_front_photo(&front, Path::new("front.png"), &none, &generic, &plain)
        .expect("the sample's front is detected");
    let seen = |side| match d
        .points
        .get(&LandmarkId::Lateral(side, Lateral::Exocanthion))
    {
        Some(Finding::Seen { position, .. }) => *position,
        _ => panic!("no exocanthion on the sample"),
    };
    let (r, l) = (seen(Side::Right), seen(Side::Left));
    let iod = r.distance(l);
    let frame = template::FaceFrame {
        iod,
        axis: ((l.x - r.x) / iod, (l.y - r.y) / iod),
        down: (-(l.y - r.y) / iod, (l.x - r.x) / iod),
    };
    let t = template::shipped()
        .iter()
        .find(|t| {
            t.spec.point == Lateral::Exocanthion && t.kind == template::TemplateKind::Gradient
        })
        .expect("the shipped exocanthion template");
    let reach = template::TemplateConfig::default().reach;
    c.bench_function("template peak, one point", |b| {
        b.iter(|| template::peak(&front, t, Side::Right, r, frame, reach))
    });
    // A real photo: real skin and light take paths renders do not.
    let real_path =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/realdev/images/S001-01-t10_01.jpg");
    let real = image::imageops::resize(
        &facefit::photo::load_photo(&real_path).expect("the real test photo"),
        MEGAPIXEL_VIEW.0,
        MEGAPIXEL_VIEW.1,
        image::imageops::FilterType::Triangle,
    );
    c.bench_function("detect real front 1 MP", |b| {
        b.iter(|| detect_front_photo(&real, &real_path, &none, &generic, &cfg))
    });
    // The regressor alone, on the real photo's reading without it.
    let mut unrefined = cfg.clone();
    unrefined.front.regression = regress::Regression::Off;
    let reading = detect_front_photo(&real, &real_path, &none, &generic, &unrefined)
        .expect("the real front is detected");
    let model = regress::Regressor::bundled().expect("the bundled regressor loads");
    c.bench_function("front regressor, one real 1 MP reading", |b| {
        b.iter(|| {
            let mut d = reading.clone();
            regress::refine(&real, &mut d, &none, model).expect("refined");
            d
        })
    });
    c.bench_function("detect side 1 MP", |b| {
        b.iter(|| detect_side_photo(&side, Path::new("side.png"), &none, None, &generic, &cfg))
    });
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(10);
    targets = bench
}
criterion_main!(benches);
