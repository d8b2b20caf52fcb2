//! The speech rig in the glTF: its targets on the face and the mouth's inside, and a
//! baked pose track played back from the file.

use super::tests::{read_floats, split_glb};
use super::*;
use crate::anim::expression::ExpressionSet;
use crate::anim::pose::Pose;
use crate::anim::speech::visemes::VisemeSet;
use crate::export::PoseTrack;
use crate::model::generic::bundled_generic;
use image::RgbImage;

/// The generic face's glb with the rig's targets and, when given, a baked track.
fn rigged_glb(track: Option<&PoseTrack>) -> (FaceModel, Value, Vec<u8>) {
    let model = bundled_generic().unwrap();
    let tex = RgbImage::from_pixel(4, 4, image::Rgb([200, 170, 150]));
    let set = ExpressionSet::bundled().unwrap();
    let visemes = VisemeSet::bundled().unwrap();
    let mut input = ExportInput::new(&model, &tex, &set, [70, 110, 150]).with_visemes(&visemes);
    if let Some(t) = track {
        input = input.with_track(t);
    }
    let (json, bin) = split_glb(&glb_bytes(&input).unwrap());
    (model, json, bin)
}

fn names(json: &Value, mesh: usize) -> Vec<String> {
    json["meshes"][mesh]["extras"]["targetNames"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_str().unwrap().to_string())
        .collect()
}

/// The animation named `name` of the glTF document `json`.
fn animation<'a>(json: &'a Value, name: &str) -> &'a Value {
    json["animations"]
        .as_array()
        .unwrap()
        .iter()
        .find(|a| a["name"] == name)
        .unwrap()
}

fn node(json: &Value, name: &str) -> usize {
    json["nodes"]
        .as_array()
        .unwrap()
        .iter()
        .position(|n| n["name"] == name)
        .unwrap()
}

#[test]
fn a_rigged_face_has_jaw_lips_blink_and_viseme_targets_and_a_mouth_with_the_same_ones() {
    let (model, json, _) = rigged_glb(None);
    let face = names(&json, 0);
    assert_eq!(face.len(), model.muscles.len() + 6 + 3 + 9, "{face:?}");
    for n in [
        "jaw",
        "lips_part",
        "blink",
        "viseme.A",
        "viseme.D",
        "viseme.X",
    ] {
        assert!(face.iter().any(|f| f == n), "{n} in {face:?}");
    }
    let mouth = json["nodes"][node(&json, "mouth")]["mesh"]
        .as_u64()
        .unwrap() as usize;
    assert_eq!(names(&json, mouth), face);
    let prims = json["meshes"][mouth]["primitives"].as_array().unwrap();
    assert_eq!(prims.len(), 4, "bag, upper teeth, lower teeth, tongue");
    for p in prims {
        assert_eq!(p["targets"].as_array().unwrap().len(), face.len());
    }
    // Every expression animation drives the face and the mouth together.
    for a in json["animations"].as_array().unwrap() {
        assert_eq!(a["channels"].as_array().unwrap().len(), 2, "{a}");
    }
}

/// The stomion's upper and lower vertices in the file at the weights `w`.
fn stomion_gap(model: &FaceModel, json: &Value, bin: &[u8], w: &[f32]) -> f64 {
    let [u, l] = model.stomion_pair().unwrap();
    let prim = &json["meshes"][0]["primitives"][0];
    let at = |v: usize| -> Vector3<f64> {
        let acc = prim["attributes"]["POSITION"].as_u64().unwrap() as usize;
        let base = read_floats(json, bin, acc);
        let mut p = Vector3::new(base[3 * v], base[3 * v + 1], base[3 * v + 2]).cast::<f64>();
        for (t, &wt) in prim["targets"].as_array().unwrap().iter().zip(w) {
            let d = read_floats(json, bin, t["POSITION"].as_u64().unwrap() as usize);
            p += Vector3::new(d[3 * v], d[3 * v + 1], d[3 * v + 2]).cast::<f64>() * f64::from(wt);
        }
        p / MM_TO_M
    };
    (at(u) - at(l)).norm()
}

#[test]
fn a_baked_track_opens_the_mouth_in_the_file_as_the_posed_face_does() {
    let visemes = VisemeSet::bundled().unwrap();
    let d = visemes.shape("D").unwrap().clone();
    let blink = Pose {
        blink: 1.0,
        ..Pose::neutral()
    };
    let track = PoseTrack {
        name: "speech".into(),
        fps: 25.0,
        poses: vec![
            Pose::neutral(),
            d.clone(),
            visemes.shape("A").unwrap().clone(),
            blink,
        ],
    };
    let (model, json, bin) = rigged_glb(Some(&track));
    let anim = animation(&json, "speech");
    let sampler = &anim["samplers"][0];
    let times = read_floats(&json, &bin, sampler["input"].as_u64().unwrap() as usize);
    assert_eq!(times, vec![0.0, 0.04, 0.08, 0.12]);
    let weights = read_floats(&json, &bin, sampler["output"].as_u64().unwrap() as usize);
    let k = names(&json, 0).len();
    assert_eq!(weights.len(), 4 * k);
    let exact = crate::anim::deform_pose(&model, &d);
    let [u, l] = model.stomion_pair().unwrap();
    let want = (exact.positions[u] - exact.positions[l]).norm();
    let got = stomion_gap(&model, &json, &bin, &weights[k..2 * k]);
    assert!(
        want > 12.0 && (got - want).abs() < 1.5,
        "file {got:.2} mm, posed {want:.2} mm"
    );
    assert!(stomion_gap(&model, &json, &bin, &weights[..k]) < 1e-3);
    assert!(
        stomion_gap(&model, &json, &bin, &weights[2 * k..3 * k]) < 0.5,
        "A closes the lips"
    );
    let residual = &anim["extras"]["bakeResidualMm"];
    assert!(residual["max"].as_f64().unwrap() < 1.0, "{residual}");
}

#[test]
fn a_model_without_a_speech_rig_bakes_a_muscle_track_into_the_face_alone() {
    use crate::export::testing;
    let model = testing::curved_patch_model();
    let tex = testing::patch_texture();
    let set = testing::patch_expressions();
    let track = PoseTrack {
        name: "speech".into(),
        fps: 25.0,
        poses: vec![
            Pose::neutral(),
            Pose::from_contractions(set.expressions["happiness"].clone()),
        ],
    };
    let input = ExportInput::new(&model, &tex, &set, [70, 110, 150]).with_track(&track);
    let (json, _) = split_glb(&glb_bytes(&input).unwrap());
    let speech = animation(&json, "speech");
    assert_eq!(
        speech["channels"].as_array().unwrap().len(),
        1,
        "no mouth node"
    );
    let residual = speech["extras"]["bakeResidualMm"]["max"].as_f64().unwrap();
    // Muscles compose non-linearly, so their targets' blend only comes close to the
    // expression: 0.08 mm on this sheet.
    assert!(residual < 0.2, "{residual}");
}
