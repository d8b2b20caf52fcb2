//! The posed face on the generic model: the neutral pose is today's face, the jaw and lips
//! open the mouth in proportion to the face, the lower lip stays below the upper, the
//! mouth's inside shows only through parted lips, and a full blink hides the eyeballs.

use super::*;
use crate::anim::muscle::Contractions;
use crate::geometry::{ModelPoint, Side};
use crate::landmarks::scheme::LandmarkId;
use crate::model::eyeball::eyeball_mesh;
use crate::model::generic::generic_model;
use crate::render::{
    preset_camera, render, Background, FaceScene, FaceStyle, Frame, Material, Mesh, RenderSettings,
    Shading, ViewPreset,
};
use std::sync::OnceLock;

/// The jaw opening, degrees, that the "wide open" is measured at (the generic
/// face's stomion parts by about 1.9 mm per degree: 15 mm here).
const WIDE_JAW: f64 = 8.0;

fn face() -> &'static FaceModel {
    static FACE: OnceLock<FaceModel> = OnceLock::new();
    FACE.get_or_init(generic_model)
}

fn pose(jaw: f64, lips: f64, blink: f64) -> Pose {
    Pose {
        jaw,
        lips,
        blink,
        ..Pose::neutral()
    }
}

/// The stomion's twins' distance apart.
fn stomion_gap(model: &FaceModel, posed: &PosedFace) -> f64 {
    let [u, l] = model.stomion_pair().unwrap();
    (posed.positions[u] - posed.positions[l]).norm()
}

/// `model` scaled by `k` about the origin: every point, eye and muscle.
fn scaled(model: &FaceModel, k: f64) -> FaceModel {
    let mut m = model.clone();
    let s = |p: &mut ModelPoint| p.0 *= k;
    m.vertices.iter_mut().for_each(s);
    for mu in &mut m.muscles {
        s(&mut mu.head);
        s(&mut mu.tail);
        mu.fs *= k;
        mu.fe *= k;
    }
    for e in m.eyes.values_mut() {
        s(&mut e.centre);
        e.radius *= k;
    }
    m.sync_landmark_positions();
    m
}

fn small_settings(background: [u8; 3]) -> RenderSettings {
    RenderSettings {
        supersample: 1,
        background: Background::Colour(background),
        ..RenderSettings::default()
    }
}

#[test]
fn the_neutral_pose_is_exactly_the_muscle_only_face() {
    let m = face();
    assert_eq!(deform_pose(m, &Pose::neutral()).positions, m.positions());
    let smile: Contractions = [("left.zygomatic_major".to_string(), 1.2)].into();
    let posed = deform_pose(m, &Pose::from_contractions(smile.clone()));
    assert_eq!(posed.positions, crate::anim::muscle::deform(m, &smile));
}

#[test]
fn opening_the_jaw_8_degrees_parts_the_lips_at_least_12_mm_and_rest_keeps_them_shut() {
    let m = face();
    let rest = stomion_gap(m, &deform_pose(m, &Pose::neutral()));
    assert!(rest < 0.5, "{rest}");
    let open = stomion_gap(m, &deform_pose(m, &pose(WIDE_JAW, 0.0, 0.0)));
    assert!(open >= 12.0, "{open}");
    // The lips' parting alone opens a few millimetres.
    let lips = stomion_gap(m, &deform_pose(m, &pose(0.0, 1.0, 0.0)));
    assert!((5.0..10.0).contains(&lips), "{lips}");
}

#[test]
fn the_lower_lip_never_rises_through_the_upper_one_at_any_jaw_or_lips() {
    let m = face();
    let up = crate::anim::frame::FaceFrame::of(m).up;
    for j in 0..=12 {
        for l in 0..=4 {
            let p = deform_pose(m, &pose(j as f64 * 2.5, l as f64 * 0.25, 0.0));
            for &[u, lo] in &m.rig.lip_seam {
                let gap = (p.positions[u as usize] - p.positions[lo as usize]).dot(&up);
                assert!(gap >= -1e-9, "jaw {} lips {}: pair {u} {lo}: {gap}", j, l);
            }
        }
    }
}

#[test]
fn a_face_10_percent_larger_opens_10_percent_wider() {
    let m = face();
    let big = scaled(m, 1.1);
    for (jaw, lips) in [(WIDE_JAW, 0.0), (6.0, 0.5), (25.0, 1.0)] {
        let a = stomion_gap(m, &deform_pose(m, &pose(jaw, lips, 0.0)));
        let b = stomion_gap(&big, &deform_pose(&big, &pose(jaw, lips, 0.0)));
        assert!(
            (b / a - 1.1).abs() < 0.02,
            "jaw {jaw} lips {lips}: {a} -> {b}"
        );
    }
}

/// The front render of `posed` drawn with and without the mouth's inside.
fn with_and_without_interior(m: &FaceModel, posed: &PosedFace, view: ViewPreset) -> (Frame, Frame) {
    let cam = preset_camera(&m.positions(), view, 160, 200).unwrap();
    let scene = FaceScene::new(m, &FaceStyle::default());
    let settings = small_settings([0, 255, 0]);
    let with = scene.render_posed(posed, None, &cam, &settings).unwrap();
    let without = scene
        .render(&posed.positions, None, &cam, &settings)
        .unwrap();
    (with, without)
}

#[test]
fn no_mouth_interior_pixel_shows_when_the_lips_are_closed() {
    let m = face();
    let rest = deform_pose(m, &Pose::neutral());
    assert!(!rest.interior.parts.is_empty());
    for view in [ViewPreset::Front, ViewPreset::ThreeQuarter(Side::Left)] {
        let (with, without) = with_and_without_interior(m, &rest, view);
        assert!(with.color == without.color, "{view:?}");
    }
}

#[test]
fn no_mouth_interior_pixel_shows_under_any_of_the_six_expressions_with_the_jaw_closed() {
    let m = face();
    let set = crate::anim::expression::ExpressionSet::bundled().unwrap();
    for name in [
        "happiness",
        "sadness",
        "surprise",
        "anger",
        "fear",
        "disgust",
    ] {
        let posed = deform_pose(m, &Pose::from_contractions(set.get(name).unwrap().clone()));
        let (with, without) = with_and_without_interior(m, &posed, ViewPreset::Front);
        assert!(with.color == without.color, "{name}");
    }
}

#[test]
fn an_open_mouth_shows_its_inside_only_through_the_parted_lips_and_never_the_background() {
    let m = face();
    let open = deform_pose(m, &pose(WIDE_JAW, 0.5, 0.0));
    let (with, without) = with_and_without_interior(m, &open, ViewPreset::Front);
    let cam = preset_camera(&m.positions(), ViewPreset::Front, 160, 200).unwrap();
    // The opening's box on screen, from the posed seam and corners.
    let mut rim: Vec<usize> = m
        .rig
        .lip_seam
        .iter()
        .flatten()
        .map(|&i| i as usize)
        .collect();
    for s in Side::ALL {
        rim.push(m.landmark_vertex(LandmarkId::Lateral(
            s,
            crate::landmarks::scheme::Lateral::Cheilion,
        )));
    }
    let px: Vec<_> = rim
        .iter()
        .map(|&i| cam.project(&open.positions[i]).pixel)
        .collect();
    let (x0, x1) = px
        .iter()
        .fold((f64::MAX, f64::MIN), |a, p| (a.0.min(p.x), a.1.max(p.x)));
    let (y0, y1) = px
        .iter()
        .fold((f64::MAX, f64::MIN), |a, p| (a.0.min(p.y), a.1.max(p.y)));
    let mut changed = 0;
    for (x, y, c) in with.color.enumerate_pixels() {
        let inside = (x0 - 1.0..=x1 + 1.0).contains(&f64::from(x))
            && (y0 - 1.0..=y1 + 1.0).contains(&f64::from(y));
        if c != without.color.get_pixel(x, y) {
            assert!(inside, "interior at ({x}, {y}) outside the opening");
            changed += 1;
        }
        if inside {
            assert_ne!(
                c.0,
                [0, 255, 0],
                "background through the mouth at ({x}, {y})"
            );
        }
    }
    // Without the interior the background shows through the opening: the test can fail.
    let holes = without
        .color
        .pixels()
        .filter(|c| c.0 == [0, 255, 0])
        .count()
        - with.color.pixels().filter(|c| c.0 == [0, 255, 0]).count();
    assert!(changed > 30 && holes > 0, "{changed} {holes}");
}

/// The front render of `positions` with and without the eyeballs.
fn eyes_or_not(m: &FaceModel, positions: &[nalgebra::Vector3<f64>]) -> (Frame, Frame) {
    let cam = preset_camera(&m.positions(), ViewPreset::Front, 160, 200).unwrap();
    let settings = small_settings([0, 255, 0]);
    let triangles = m.welded_triangles(positions);
    let face = Mesh {
        positions,
        triangles: &triangles,
        material: Material::Flat([224, 180, 150]),
        shading: Shading::Lit,
    };
    let eyes: Vec<_> = m.eyes.values().map(eyeball_mesh).collect();
    let mut meshes = vec![face];
    for e in &eyes {
        meshes.push(Mesh {
            positions: &e.positions,
            triangles: &e.triangles,
            material: Material::Flat([20, 20, 220]),
            shading: Shading::Unlit,
        });
    }
    let with = render(&meshes, &cam, &settings).unwrap();
    let without = render(&meshes[..1], &cam, &settings).unwrap();
    (with, without)
}

#[test]
fn a_full_blink_hides_both_eyeballs_in_a_front_render_and_no_blink_is_todays_face() {
    let m = face();
    let open = deform_pose(m, &pose(0.0, 0.0, 0.0));
    assert_eq!(open.positions, m.positions());
    let (with, without) = eyes_or_not(m, &open.positions);
    assert!(with.color != without.color, "open eyes must show");
    let shut = deform_pose(m, &pose(0.0, 0.0, 1.0));
    let (with, without) = eyes_or_not(m, &shut.positions);
    let showing = with
        .color
        .pixels()
        .zip(without.color.pixels())
        .filter(|(a, b)| a != b)
        .count();
    assert_eq!(showing, 0);
}

#[test]
fn a_half_blink_covers_part_of_each_eye() {
    let m = face();
    let count = |blink: f64| {
        let p = deform_pose(m, &pose(0.0, 0.0, blink));
        let (with, without) = eyes_or_not(m, &p.positions);
        with.color
            .pixels()
            .zip(without.color.pixels())
            .filter(|(a, b)| a != b)
            .count()
    };
    let (open, half) = (count(0.0), count(0.5));
    assert!(
        half > 0 && (half as f64) < 0.75 * open as f64,
        "{open} {half}"
    );
}

#[test]
fn the_bundled_visemes_open_the_generic_mouth_as_rhubarb_describes_them() {
    let m = face();
    let set = crate::anim::speech::visemes::VisemeSet::bundled().unwrap();
    let gap = |shape: &str| stomion_gap(m, &deform_pose(m, &set.shapes[shape]));
    let gaps: Vec<(&str, f64)> = crate::anim::speech::visemes::RHUBARB_SHAPES
        .iter()
        .map(|s| (*s, gap(s)))
        .collect();
    // A (M, B, P) and X (rest) close the lips; D is wide open; B, C, D open in that order.
    assert!(gap("A") < 0.5 && gap("X") < 0.5, "{gaps:?}");
    assert!(gap("D") >= 12.0, "{gaps:?}");
    assert!(gap("B") < gap("C") && gap("C") < gap("D"), "{gaps:?}");
    // Speech never opens as far as a yawn: 30 mm is a wide "ah".
    assert!(gaps.iter().all(|(_, g)| *g <= 30.0), "{gaps:?}");
}
