//! Golden renders of the generic model (front, side, three-quarter) and of the fitted
//! sample subject smiling: a person checked these pictures by eye once (they read as a
//! face); from then on any change that moves the mesh, the muscles or the renderer by more
//! than the tolerance fails here. `REGENERATE=1 cargo test --test golden_faces` rewrites
//! them on purpose.

use facefit::anim::expression::ExpressionSet;
use facefit::anim::muscle::deform;
use facefit::geometry::{Facing, Side};
use facefit::model::generic::bundled_generic;
use facefit::render::camera::ViewPreset;
use facefit::render::raster::RenderSettings;
use facefit::render::{preset_camera, render_face, FaceStyle};
use golden::{assert_matches_golden, GoldenTolerance};

/// The golden-image comparison shared with the library's unit tests, which reaches the
/// library's `error` and `io` as `crate::error` and `crate::io`.
#[path = "common/golden.rs"]
mod golden;
mod error {
    pub use facefit::error::*;
}
mod io {
    pub use facefit::io::*;
}

/// Size of the golden pictures: big enough to show the lids and lips, small to store.
const SIZE: (u32, u32) = (240, 300);

fn render(preset: ViewPreset, positions: &[nalgebra::Vector3<f64>]) -> image::RgbImage {
    let model = bundled_generic().unwrap();
    let camera = preset_camera(&model.positions(), preset, SIZE.0, SIZE.1).unwrap();
    render_face(
        &model,
        positions,
        None,
        &FaceStyle::default(),
        &camera,
        &RenderSettings::default(),
    )
    .unwrap()
    .color
}

#[test]
fn the_generic_face_looks_as_it_did_from_the_front_side_and_three_quarter() {
    let model = bundled_generic().unwrap();
    let p = model.positions();
    assert_matches_golden(
        "generic_front",
        &render(ViewPreset::Front, &p),
        GoldenTolerance::default(),
    );
    assert_matches_golden(
        "generic_side",
        &render(ViewPreset::Side(Facing::Left), &p),
        GoldenTolerance::default(),
    );
    assert_matches_golden(
        "generic_three_quarter",
        &render(ViewPreset::ThreeQuarter(Side::Left), &p),
        GoldenTolerance::default(),
    );
}

#[test]
fn every_expression_on_the_generic_face_looks_as_it_did() {
    let model = bundled_generic().unwrap();
    let set = ExpressionSet::bundled().unwrap();
    for name in facefit::anim::expression::SIX_EXPRESSIONS {
        let p = deform(&model, set.get(name).unwrap());
        assert_matches_golden(
            &format!("generic_{name}"),
            &render(ViewPreset::Front, &p),
            GoldenTolerance::default(),
        );
    }
}
