//! The generated model against its anatomy (landmarks, symmetry, orientation, regions,
//! muscles, texture atlas) and byte for byte against the shipped `data/generic_model.json`.

use super::anatomy::{self, Anatomy};
use super::assembly::UV_MARGIN;
use super::*;
use crate::anim::muscle::apply_muscle;
use crate::geometry::{ModelPoint, Side};
use crate::landmarks::scheme::{LandmarkId, Lateral, Midline};
use crate::model::{FaceModel, Region};
use nalgebra::Vector3;
use std::collections::{BTreeSet, HashMap};
use std::path::Path;

fn model() -> FaceModel {
    generic_model()
}

fn id(s: &str) -> LandmarkId {
    LandmarkId::parse(s).unwrap()
}

fn pos(m: &FaceModel, s: &str) -> ModelPoint {
    m.landmark_position(id(s))
}

fn normal(m: &FaceModel, t: &[u32; 3]) -> Vector3<f64> {
    let [a, b, c] = t.map(|i| m.vertices[i as usize].0);
    (b - a).cross(&(c - a))
}

/// Boundary edges (directed as in their one triangle) and the loops they form.
fn boundary_loops(m: &FaceModel) -> Vec<Vec<u32>> {
    let mut count: HashMap<(u32, u32), usize> = HashMap::new();
    for t in &m.triangles {
        for k in 0..3 {
            let (a, b) = (t[k], t[(k + 1) % 3]);
            *count.entry((a.min(b), a.max(b))).or_default() += 1;
        }
    }
    let mut next: HashMap<u32, u32> = HashMap::new();
    for t in &m.triangles {
        for k in 0..3 {
            let (a, b) = (t[k], t[(k + 1) % 3]);
            if count[&(a.min(b), a.max(b))] == 1 {
                assert!(next.insert(a, b).is_none(), "vertex {a} is pinched");
            }
        }
    }
    let mut seen = BTreeSet::new();
    let mut loops = Vec::new();
    let mut starts: Vec<u32> = next.keys().copied().collect();
    starts.sort();
    for s in starts {
        if seen.contains(&s) {
            continue;
        }
        let mut l = vec![s];
        seen.insert(s);
        let mut v = next[&s];
        while v != s {
            assert!(seen.insert(v), "boundary revisits vertex {v}");
            l.push(v);
            v = next[&v];
        }
        loops.push(l);
    }
    loops
}

fn uv_area(m: &FaceModel, a: u32, b: u32, c: u32) -> f64 {
    // Signed area with v flipped up, so a counter-clockwise-from-outside triangle is
    // positive.
    let p = |i: u32| [m.uvs[i as usize][0], 1.0 - m.uvs[i as usize][1]];
    let (a, b, c) = (p(a), p(b), p(c));
    ((b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])) / 2.0
}

#[test]
fn the_generated_model_passes_validation() {
    model().validate(Path::new("generated")).unwrap();
}

#[test]
fn the_model_is_exactly_symmetric_about_x_zero() {
    let m = model();
    for (i, &j) in m.mirror.iter().enumerate() {
        let (p, q) = (m.vertices[i], m.vertices[j as usize]);
        assert_eq!(m.mirror[j as usize] as usize, i);
        assert!((p.x() + q.x()).abs() < 1e-12 && (p.y() - q.y()).abs() < 1e-12);
        assert!((p.z() - q.z()).abs() < 1e-12, "vertex {i}");
        if j as usize == i {
            assert_eq!(p.x(), 0.0, "midline vertex {i}");
        }
        assert_eq!(m.regions[i], m.regions[j as usize]);
    }
    let tris: BTreeSet<[u32; 3]> = m.triangles.iter().map(|t| canonical(*t)).collect();
    for t in &m.triangles {
        let mt = [
            m.mirror[t[0] as usize],
            m.mirror[t[2] as usize],
            m.mirror[t[1] as usize],
        ];
        assert!(tris.contains(&canonical(mt)), "mirror of {t:?}");
    }
}

fn canonical(t: [u32; 3]) -> [u32; 3] {
    let k = (0..3).min_by_key(|&k| t[k]).unwrap();
    [t[k], t[(k + 1) % 3], t[(k + 2) % 3]]
}

#[test]
fn each_half_has_between_256_and_1000_vertices() {
    let m = model();
    let half = m.vertices.iter().filter(|v| v.x() >= 0.0).count();
    assert!((256..=1000).contains(&half), "{half}");
    assert!(m.triangles.len() > 2 * half, "{}", m.triangles.len());
}

#[test]
fn every_landmark_has_a_vertex_and_the_right_side() {
    let m = model();
    for lid in LandmarkId::all() {
        let p = m.landmark_position(lid);
        match lid.side() {
            None => assert_eq!(p.x(), 0.0, "{lid}"),
            Some(side) => assert!(p.x() * side.x_sign() > 0.0, "{lid}"),
        }
        assert_eq!(m.landmarks[&lid].position, p);
    }
}

#[test]
fn midline_landmarks_run_from_glabella_down_to_menton() {
    let m = model();
    let ys: Vec<f64> = Midline::ALL
        .iter()
        .map(|&l| m.landmark_position(LandmarkId::Midline(l)).y())
        .collect();
    assert!(ys.windows(2).all(|w| w[0] > w[1]), "{ys:?}");
    let midline: Vec<&ModelPoint> = m
        .vertices
        .iter()
        .enumerate()
        .filter(|(i, _)| m.mirror[*i] as usize == *i)
        .map(|(_, v)| v)
        .collect();
    let prn = pos(&m, "pronasale");
    assert!(midline.iter().all(|v| v.z() <= prn.z()));
    let me = pos(&m, "menton");
    assert!(midline.iter().all(|v| v.y() >= me.y()));
    // Pronasale is the most anterior vertex of the whole face.
    assert!(m.vertices.iter().all(|v| v.z() <= prn.z()));
}

#[test]
fn the_profile_alternates_convexities_and_concavities_from_brow_to_chin() {
    let m = model();
    let z = |s: &str| pos(&m, s).z();
    assert!(z("glabella") > z("nasion") + 2.0);
    assert!(z("pronasale") > z("nasion") + 15.0);
    assert!(z("pronasale") > z("subnasale") + 12.0);
    assert!(z("labrale_superius") > z("subnasale"));
    assert!(z("labrale_superius") > z("stomion"));
    assert!(z("labrale_inferius") > z("stomion"));
    let a = Anatomy::new();
    let sublabiale = a.point(0.0, anatomy::Y_LABRALE_INFERIUS - 8.0).z();
    assert!(z("labrale_inferius") > sublabiale + 3.0 && z("pogonion") > sublabiale + 1.0);
}

#[test]
fn eye_and_face_widths_equal_the_anthropometric_constants() {
    let m = model();
    let d = |a: &str, b: &str| pos(&m, a).distance(pos(&m, b));
    assert!((d("left.endocanthion", "right.endocanthion") - anatomy::EN_EN).abs() < 1e-3);
    assert!((d("left.exocanthion", "right.exocanthion") - anatomy::EX_EX).abs() < 1e-3);
    assert!((d("left.alare", "right.alare") - anatomy::AL_AL).abs() < 1e-3);
    assert!((d("left.cheilion", "right.cheilion") - anatomy::CH_CH).abs() < 1e-3);
    assert!((d("left.zygion", "right.zygion") - anatomy::ZY_ZY).abs() < 1e-3);
    assert!((d("left.gonion", "right.gonion") - anatomy::GO_GO).abs() < 1e-3);
    // Heights are met along y; the 3D distances differ by the points' depth offsets.
    let dy = |a: &str, b: &str| pos(&m, a).y() - pos(&m, b).y();
    assert!((dy("nasion", "menton") - anatomy::N_GN).abs() < 2.0);
    assert!((dy("nasion", "subnasale") - anatomy::N_SN).abs() < 2.0);
    assert!((dy("nasion", "stomion") - anatomy::N_STO).abs() < 2.0);
    assert!((d("subnasale", "pronasale") - anatomy::SN_PRN).abs() < 2.0);
}

#[test]
fn zygion_is_the_most_lateral_vertex_and_gonion_lies_on_the_outline() {
    let m = model();
    let zy = pos(&m, "left.zygion");
    assert!(m.vertices.iter().all(|v| v.x() <= zy.x() + 1e-9));
    let outer = boundary_loops(&m)
        .into_iter()
        .max_by_key(|l| l.len())
        .unwrap();
    for s in ["left.gonion", "left.jaw_mid", "right.gonion", "menton"] {
        assert!(outer.contains(&(m.landmark_vertex(id(s)) as u32)), "{s}");
    }
}

#[test]
fn the_mesh_is_a_sheet_with_one_outline_two_eye_openings_and_a_mouth() {
    let m = model();
    let loops = boundary_loops(&m);
    assert_eq!(loops.len(), 4);
    for side in ["left", "right"] {
        let en = m.landmark_vertex(id(&format!("{side}.endocanthion"))) as u32;
        let ex = m.landmark_vertex(id(&format!("{side}.exocanthion"))) as u32;
        let ps = m.landmark_vertex(id(&format!("{side}.palpebrale_superius"))) as u32;
        let pi = m.landmark_vertex(id(&format!("{side}.palpebrale_inferius"))) as u32;
        let eye = loops.iter().find(|l| l.contains(&en)).unwrap();
        assert!(eye.contains(&ex) && eye.contains(&ps) && eye.contains(&pi));
        // The lid extremes are the opening's highest and lowest vertices.
        let ys: Vec<f64> = eye.iter().map(|&v| m.vertices[v as usize].y()).collect();
        let top = ys.iter().cloned().fold(f64::MIN, f64::max);
        let bottom = ys.iter().cloned().fold(f64::MAX, f64::min);
        assert_eq!(m.vertices[ps as usize].y(), top);
        assert_eq!(m.vertices[pi as usize].y(), bottom);
    }
}

#[test]
fn the_mouth_opening_runs_from_corner_to_corner_along_both_lips_of_the_seam() {
    let m = model();
    let loops = boundary_loops(&m);
    let sto = m.landmark_vertex(id("stomion")) as u32;
    let mouth = loops.iter().find(|l| l.contains(&sto)).unwrap();
    let mut expected: BTreeSet<u32> = m.rig.lip_seam.iter().flatten().copied().collect();
    for s in ["left.cheilion", "right.cheilion"] {
        expected.insert(m.landmark_vertex(id(s)) as u32);
    }
    let found: BTreeSet<u32> = mouth.iter().copied().collect();
    assert_eq!(found, expected);
    assert!(m.rig.lip_seam.len() >= 15, "{}", m.rig.lip_seam.len());
}

#[test]
fn seam_twins_coincide_mirror_each_other_and_the_old_vertices_keep_their_indices() {
    let m = model();
    let first_twin = m.rig.lip_seam.iter().map(|p| p[1]).min().unwrap() as usize;
    assert_eq!(first_twin, m.vertices.len() - m.rig.lip_seam.len());
    for &[u, l] in &m.rig.lip_seam {
        let (u, l) = (u as usize, l as usize);
        assert_eq!(m.vertices[u], m.vertices[l]);
        assert_eq!(m.uvs[u], m.uvs[l]);
        let (mu, ml) = (m.mirror[u], m.mirror[l]);
        assert!(m.rig.lip_seam.contains(&[mu, ml]), "{u} {l}");
    }
    // Welded, the triangles use no twin: the closed mouth is the unsplit sheet.
    let welded = m.welded_triangles(&m.positions());
    assert!(welded.iter().flatten().all(|&i| (i as usize) < first_twin));
}

#[test]
fn jaw_weights_are_one_on_the_chin_and_lower_lip_and_zero_on_the_upper_lip_and_above() {
    let m = model();
    let w = |s: &str| m.rig.jaw[m.landmark_vertex(id(s))];
    for s in ["menton", "pogonion", "labrale_inferius"] {
        assert!(w(s) > 0.999, "{s} {}", w(s));
    }
    for s in [
        "labrale_superius",
        "subnasale",
        "left.alare",
        "left.zygion",
        "nasion",
    ] {
        assert_eq!(w(s), 0.0, "{s}");
    }
    let mid = m.rig.lip_seam[m.rig.lip_seam.len() / 2];
    assert_eq!(
        (m.rig.jaw[mid[0] as usize], m.rig.jaw[mid[1] as usize]),
        (0.0, 1.0)
    );
    // Smooth: neighbours across any edge off the seam differ by well under the whole range.
    let seam: BTreeSet<u32> = m.rig.lip_seam.iter().flatten().copied().collect();
    for t in m.triangles.iter() {
        for k in 0..3 {
            let (a, b) = (t[k] as usize, t[(k + 1) % 3] as usize);
            if seam.contains(&(a as u32)) && seam.contains(&(b as u32)) {
                continue;
            }
            let step = (m.rig.jaw[a] - m.rig.jaw[b]).abs();
            assert!(step < 0.75, "edge {a}-{b}: {step}");
        }
    }
}

#[test]
fn lid_margins_run_from_canthus_to_canthus_and_carry_full_lid_weights() {
    let m = model();
    for side in Side::ALL {
        let lm = &m.rig.lid_margins[&side];
        let en = m.landmark_vertex(LandmarkId::Lateral(side, Lateral::Endocanthion)) as u32;
        let ex = m.landmark_vertex(LandmarkId::Lateral(side, Lateral::Exocanthion)) as u32;
        for chain in [&lm.upper, &lm.lower] {
            assert_eq!((chain[0], chain[chain.len() - 1]), (en, ex));
        }
        let ps = m.landmark_vertex(LandmarkId::Lateral(side, Lateral::PalpebraleSuperius));
        let pi = m.landmark_vertex(LandmarkId::Lateral(side, Lateral::PalpebraleInferius));
        assert_eq!((m.rig.lids[ps], m.rig.lids[pi]), (1.0, -1.0));
    }
    assert_eq!(m.rig.lids[m.landmark_vertex(id("left.brow_peak"))], 0.0);
}

#[test]
fn pupils_are_isolated_vertices_at_the_eyeballs_front_poles() {
    let m = model();
    let used: BTreeSet<u32> = m.triangles.iter().flatten().copied().collect();
    for side in Side::ALL {
        let v = m.landmark_vertex(LandmarkId::Lateral(side, Lateral::Pupil));
        assert!(!used.contains(&(v as u32)));
        let eye = m.eyes[&side];
        let p = m.vertices[v].0 - eye.centre.0;
        assert!(
            (p - Vector3::new(0.0, 0.0, eye.radius)).norm() < 1e-3,
            "{p:?}"
        );
    }
    let isolated = (0..m.vertices.len() as u32)
        .filter(|v| !used.contains(v))
        .count();
    assert_eq!(isolated, 2);
}

#[test]
fn the_eyeballs_fill_the_openings_just_behind_the_lid_margins() {
    let m = model();
    let loops = boundary_loops(&m);
    for side in Side::ALL {
        let eye = m.eyes[&side];
        let en = m.landmark_vertex(LandmarkId::Lateral(side, Lateral::Endocanthion)) as u32;
        let rim = loops.iter().find(|l| l.contains(&en)).unwrap();
        for &v in rim {
            let p = m.vertices[v as usize].0 - eye.centre.0;
            let r_xy = p.x.hypot(p.y);
            // Inside the sphere's frontal silhouette, so the sphere covers the hole ...
            assert!(r_xy < eye.radius, "rim vertex {v} at {r_xy}");
            // ... and in front of it, by at most a few millimetres.
            let gap = p.z - (eye.radius * eye.radius - r_xy * r_xy).sqrt();
            assert!(gap > 0.5 && gap < 4.0, "rim vertex {v}: gap {gap}");
        }
    }
}

#[test]
fn triangles_are_counter_clockwise_from_outside_and_not_degenerate() {
    let m = model();
    let mut min_angle = f64::MAX;
    for t in &m.triangles {
        let n = normal(&m, t);
        assert!(n.norm() / 2.0 > 0.01, "degenerate {t:?}");
        let [a, b, c] = t.map(|i| m.vertices[i as usize]);
        if [a, b, c].iter().all(|v| v.x().abs() < 45.0) {
            assert!(n.z > 0.0, "{t:?} faces {n:?}");
        }
        // The outward side: away from the head's vertical axis behind the face.
        let centroid = (a.0 + b.0 + c.0) / 3.0;
        let radial = Vector3::new(centroid.x, 0.0, centroid.z);
        assert!(n.dot(&radial) > 0.0, "{t:?} faces inwards");
        for k in 0..3 {
            let p = [a.0, b.0, c.0];
            let (u, w) = (p[(k + 1) % 3] - p[k], p[(k + 2) % 3] - p[k]);
            min_angle = min_angle.min(u.angle(&w).to_degrees());
        }
    }
    assert!(min_angle > 5.0, "smallest angle {min_angle} degrees");
}

#[test]
fn the_sides_turn_back_so_a_profile_camera_sees_cheek_and_jaw() {
    let m = model();
    // Triangles on the subject's left whose normal points mostly along +x (towards the
    // side camera), at cheek and at jaw height.
    let facing_side = |lo: f64, hi: f64| {
        m.triangles
            .iter()
            .filter(|t| {
                let n = normal(&m, t).normalize();
                let y = m.vertices[t[0] as usize].y();
                n.x > 0.9 && (lo..hi).contains(&y)
            })
            .count()
    };
    assert!(facing_side(anatomy::Y_ALARE, anatomy::Y_ZYGION) > 10);
    assert!(facing_side(anatomy::Y_GONION, anatomy::Y_STOMION) > 5);
    // And the mask reaches well behind the eyes, towards the ears.
    let back = m.vertices.iter().map(|v| v.z()).fold(f64::MAX, f64::min);
    assert!(pos(&m, "left.exocanthion").z() - back > 70.0);
}

#[test]
fn texture_coordinates_stay_inside_the_atlas_and_do_not_overlap() {
    let m = model();
    for uv in &m.uvs {
        assert!(uv
            .iter()
            .all(|&c| (UV_MARGIN - 1e-6..=1.0 - UV_MARGIN + 1e-6).contains(&c)));
    }
    let mut total = 0.0;
    for t in &m.triangles {
        let a = uv_area(&m, t[0], t[1], t[2]);
        assert!(a > 0.0, "{t:?} folds over in uv");
        total += a;
    }
    // No overlaps: the triangles' areas add up to the area their boundary encloses.
    let enclosed: f64 = boundary_loops(&m)
        .iter()
        .map(|l| {
            (0..l.len())
                .map(|k| {
                    let (p, q) = (m.uvs[l[k] as usize], m.uvs[l[(k + 1) % l.len()] as usize]);
                    (p[0] * (1.0 - q[1]) - q[0] * (1.0 - p[1])) / 2.0
                })
                .sum::<f64>()
        })
        .sum();
    assert!((total - enclosed).abs() < 1e-9, "{total} vs {enclosed}");
}

#[test]
fn every_region_is_used_and_key_landmarks_fall_in_theirs() {
    let m = model();
    let used: BTreeSet<Region> = m.regions.iter().copied().collect();
    assert_eq!(used.len(), 5);
    for (s, r) in [
        ("pronasale", Region::Nose),
        ("left.alare", Region::Nose),
        ("left.cheilion", Region::Mouth),
        ("stomion", Region::Mouth),
        ("left.exocanthion", Region::Eyes),
        ("left.gonion", Region::Outline),
        ("left.zygion", Region::Outline),
    ] {
        assert_eq!(m.regions[m.landmark_vertex(id(s))], r, "{s}");
    }
}

#[test]
fn the_18_muscles_come_in_simpleface_order_left_then_right() {
    let m = model();
    let names: Vec<&str> = m.muscles.iter().map(|mu| mu.name.as_str()).collect();
    assert_eq!(names.len(), 18);
    assert_eq!(names[0], "left.zygomatic_major");
    assert_eq!(names[1], "right.zygomatic_major");
    assert_eq!(names[17], "right.secondary_frontalis");
    for pair in m.muscles.chunks(2) {
        assert_eq!(pair[0].name.replace("left.", "right."), pair[1].name);
        assert!(pair[0].head.x() >= 0.0 && pair[0].tail.x() >= 0.0);
    }
}

#[test]
fn every_muscle_moves_some_skin_by_a_sane_amount_and_pairs_mirror_each_other() {
    let m = model();
    let base = m.positions();
    for pair in m.muscles.chunks(2) {
        let moves: Vec<Vec<f64>> = pair
            .iter()
            .map(|mu| {
                let mut p = base.clone();
                apply_muscle(mu, 1.0, &mut p);
                p.iter().zip(&base).map(|(a, b)| (a - b).norm()).collect()
            })
            .collect();
        let max = moves[0].iter().cloned().fold(0.0, f64::max);
        // Waters' on-axis factor is 1 - 1/cos(zone): -0.41 at 45 degrees but -1.37 at
        // SimpleFace's 65 degrees (angular depressor, frontalis major), whose skin then
        // moves up to about half of fe at unit contraction, as in the original; the
        // 15 mm sanity bound applies to the others.
        assert!(max >= 0.5, "{} moves at most {max} mm", pair[0].name);
        if pair[0].zone <= 45.0 {
            assert!(max <= 15.0, "{} moves up to {max} mm", pair[0].name);
        }
        for (i, &j) in m.mirror.iter().enumerate() {
            assert!(
                (moves[0][i] - moves[1][j as usize]).abs() < 1e-9,
                "{}",
                pair[0].name
            );
        }
    }
}

#[test]
fn muscle_heads_lie_just_under_the_skin_and_tails_deeper() {
    let m = model();
    let a = Anatomy::new();
    for mu in m.muscles.iter().filter(|mu| mu.name.starts_with("left.")) {
        let skin = |p: ModelPoint| a.point_xy(p.x(), p.y()).z() - p.z();
        let (head, tail) = (skin(mu.head), skin(mu.tail));
        assert!(
            (1.0..=3.0).contains(&head),
            "{} head {head} mm deep",
            mu.name
        );
        assert!(
            tail >= 3.9 && tail > head,
            "{} tail {tail} mm deep",
            mu.name
        );
    }
}

#[test]
fn the_shipped_generic_model_is_exactly_the_generators_output() {
    let text = generic_model_json(&model()).unwrap();
    if std::env::var_os("REGENERATE").is_some() {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join(BUNDLED_GENERIC_PATH);
        crate::io::write_atomic(&path, text.as_bytes()).unwrap();
        return;
    }
    assert!(
        text == BUNDLED_GENERIC_JSON,
        "run REGENERATE=1 cargo test --lib model::generic"
    );
    assert_eq!(bundled_generic().unwrap(), model());
}

#[test]
fn the_generator_is_deterministic() {
    assert_eq!(model(), model());
}

#[test]
fn a_version_1_model_without_a_rig_is_refused_in_one_line_asking_for_a_new_fit() {
    let text = generic_model_json(&model()).unwrap();
    let mut value: serde_json::Value = serde_json::from_str(&text).unwrap();
    value["version"] = 1.into();
    value.as_object_mut().unwrap().remove("rig");
    let old: FaceModel = serde_json::from_value(value).unwrap();
    let err = old
        .validate(Path::new("old/model.json"))
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("old/model.json") && err.contains("fit the photos again"),
        "{err}"
    );
    assert!(!err.contains('\n'), "{err}");
}

#[test]
fn a_lip_seam_apart_at_rest_is_refused() {
    let mut m = model();
    let [_, l] = m.rig.lip_seam[3];
    m.vertices[l as usize].0.y -= 1.0;
    let err = m.validate(Path::new("m.json")).unwrap_err().to_string();
    assert!(err.contains("apart at rest"), "{err}");
}
