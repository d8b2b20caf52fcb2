//! The texture atlas and the glTF binary of the fitted bundled sample: the two stages of a
//! subject's run after the fit (`pipeline::fit_subject` builds the texture,
//! `pipeline::write_outputs` the GLB).

use criterion::{criterion_group, criterion_main, Criterion};
use facefit::anim::expression::ExpressionSet;
use facefit::anim::speech::visemes::VisemeSet;
use facefit::export::{glb_bytes, ExportInput};
use facefit::fit::texture::{build_texture, Photo, TextureConfig};
use facefit::geometry::View;
use facefit::model::generic::bundled_generic;
use facefit::pipeline::{fit_subject, FitOptions};
use facefit::sample::sample_dir;

/// Criterion's samples per bench: each run is tens to hundreds of milliseconds, and ten
/// keep a bench under a minute on the loaded 2-core machine.
const SAMPLES: usize = 10;

fn bench_export(c: &mut Criterion) {
    let generic = bundled_generic().expect("the bundled generic model");
    let landmarks = facefit::sample::sample_truth_path();
    let opts = FitOptions::default();
    let (_, fitted) = fit_subject(&generic, &landmarks, &opts).expect("the sample fits");
    let load = |name: &str| {
        image::open(sample_dir().join(name))
            .expect("the sample photo")
            .to_rgb8()
    };
    let (front, side) = (load("front.png"), load("side.png"));
    let proj = &fitted.fitted.report.projections;
    let photo = |img, v: View| Photo {
        image: img,
        projection: proj[&v],
    };
    let cfg = TextureConfig::default();
    let mut group = c.benchmark_group("export");
    group.sample_size(SAMPLES);
    group.bench_function(format!("texture_{}px_sample", cfg.size), |b| {
        b.iter(|| {
            build_texture(
                &fitted.fitted.model,
                Some(photo(&front, View::Front)),
                Some(photo(&side, View::Side)),
                &cfg,
            )
            .expect("texture")
        })
    });
    let expressions = ExpressionSet::bundled().expect("the bundled expressions");
    let visemes = VisemeSet::bundled().expect("the bundled visemes");
    // As `facefit fit` exports it: the speech rig's targets and the mouth's inside included.
    let input = ExportInput::new(
        &fitted.fitted.model,
        &fitted.texture.atlas,
        &expressions,
        fitted.iris,
    )
    .with_visemes(&visemes);
    group.bench_function("glb_bytes_sample", |b| {
        b.iter(|| glb_bytes(&input).expect("glb"))
    });
    group.finish();
}

criterion_group!(benches, bench_export);
criterion_main!(benches);
