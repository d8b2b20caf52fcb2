//! One full fit (every vertex, every muscle end, the eyes; no texture) of the known
//! subject on one core, the figure the core issue asks for; and the texture atlas.

use criterion::{criterion_group, criterion_main, Criterion};
use facefit::fit::{fit, FitConfig, VertexFit};
use facefit::geometry::Facing;
use facefit::model::generic::bundled_generic;
use facefit::sample::known::{project_landmarks, typical_projections, KnownDeformation};

fn one_core() -> rayon::ThreadPool {
    rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .expect("a one-thread pool")
}

fn bench_fit(c: &mut Criterion) {
    let generic = bundled_generic().expect("the bundled generic model");
    let truth = KnownDeformation::default().apply(&generic);
    let (pf, ps) = typical_projections(Facing::Left);
    let input = project_landmarks(&truth, &pf, &ps);
    let pool = one_core();
    for (name, vertex_fit) in [
        ("fit_smooth_field_one_core", VertexFit::SmoothField),
        (
            "fit_vector_displacement_one_core",
            VertexFit::VectorDisplacement,
        ),
    ] {
        let cfg = FitConfig {
            vertex_fit,
            ..FitConfig::default()
        };
        c.bench_function(name, |b| {
            b.iter(|| pool.install(|| fit(&generic, &input, &cfg).expect("fit")))
        });
    }
}

criterion_group!(benches, bench_fit);
criterion_main!(benches);
