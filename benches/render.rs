//! Speed of one portrait-sized frame: an 800x1000 render of a ~2000-triangle textured,
//! lit sphere filling the frame, at the default supersampling (2), as `facefit animate`
//! renders each frame.

use criterion::{criterion_group, criterion_main, Criterion};
use facefit::geometry::Side;
use facefit::render::shapes::uv_sphere;
use facefit::render::{render, three_quarter_camera, Material, Mesh, RenderSettings, Shading};
use image::{Rgb, RgbImage};
use nalgebra::Vector3;

/// 32 rings x 32 segments: 1984 triangles, the size of the generic facemask.
const RINGS: u32 = 32;
const SEGMENTS: u32 = 32;

fn bench_frame(c: &mut Criterion) {
    let ball = uv_sphere(Vector3::zeros(), 80.0, RINGS, SEGMENTS);
    let texture = RgbImage::from_fn(1024, 1024, |x, y| {
        Rgb([(x / 4) as u8, (y / 4) as u8, ((x ^ y) & 0xff) as u8])
    });
    let mesh = Mesh {
        positions: &ball.positions,
        triangles: &ball.triangles,
        material: Material::Textured {
            texture: &texture,
            uvs: &ball.uvs,
        },
        shading: Shading::Lit,
    };
    let camera = match three_quarter_camera(&ball.positions, Side::Left, 800, 1000) {
        Ok(c) => c,
        Err(e) => panic!("{e}"),
    };
    let settings = RenderSettings::default();
    c.bench_function(
        "render 800x1000, 1984 textured triangles, supersample 2",
        |b| b.iter(|| render(&[mesh], &camera, &settings)),
    );
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(10);
    targets = bench_frame
}
criterion_main!(benches);
