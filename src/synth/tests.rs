//! Tests of the whole generator: exact truth, visibility, determinism, variety, goldens.

use super::*;
use crate::model::generic::bundled_generic;
use crate::render::{assert_matches_golden, GoldenTolerance};
use appearance::TexturePlan;

/// A small photo size: the truth checks do not depend on resolution, and it keeps the
/// tests fast.
fn small(preset: Preset) -> SynthConfig {
    SynthConfig {
        width: 240,
        height: 300,
        texture_size: 256,
        ..SynthConfig::preset(preset)
    }
}

fn make(config: &SynthConfig, seed: u64, index: u64) -> SynthSubject {
    let generic = bundled_generic().unwrap();
    let library = ExpressionSet::bundled().unwrap();
    synthesise(&generic, &library, config, seed, index).unwrap()
}

fn truth_text(s: &SynthSubject) -> String {
    serde_json::to_string_pretty(&s.truth).unwrap()
}

#[test]
fn reprojecting_the_truth_mesh_with_the_recorded_cameras_gives_the_recorded_pixels() {
    let generic = bundled_generic().unwrap();
    for preset in [Preset::Clean, Preset::Hard] {
        for index in 0..4 {
            let s = make(&small(preset), 9, index);
            // Everything from the file's text alone, as a reader of truth.json would.
            let text = truth_text(&s);
            let file = LandmarkFile::from_json_str(&text, Path::new("truth.json")).unwrap();
            let value: serde_json::Value = serde_json::from_str(&text).unwrap();
            let vertices: Vec<[f64; 3]> =
                serde_json::from_value(value["mesh"]["vertices"].clone()).unwrap();
            assert_eq!(vertices.len(), generic.vertices.len());
            let mut seen = 0;
            for view in View::ALL {
                let camera: Camera =
                    serde_json::from_value(value["cameras"][view.name()].clone()).unwrap();
                for (id, obs) in file.observations_in(view) {
                    let Some(recorded) = obs.position() else {
                        continue;
                    };
                    assert_eq!(obs.source(), Source::Truth);
                    let [x, y, z] = vertices[generic.landmark_vertex(id)];
                    let q = camera.project(&Vector3::new(x, y, z)).pixel;
                    assert!(
                        q.distance(recorded) < 1e-6,
                        "{preset:?} {index} {id} {view}: {q:?} vs {recorded:?}"
                    );
                    seen += 1;
                }
            }
            // At least the front's 31 points away from the outline and the profile's midline.
            assert!(seen >= 40, "{preset:?} {index}: only {seen} points seen");
        }
    }
}

#[test]
fn hidden_flags_agree_with_the_z_buffer_and_the_view_rules() {
    use crate::render::is_visible;
    use visibility::ZBUFFER_TOLERANCE_MM;
    let mut cleared_by_ray = 0;
    for preset in [Preset::Clean, Preset::Hard] {
        for index in 0..3 {
            let s = make(&small(preset), 21, index);
            let facing = s.truth.facing();
            for photo in &s.photos {
                for id in LandmarkId::all() {
                    let p = s.mesh[s.model.landmark_vertex(id)];
                    let allowed = crate::landmarks::scheme::visible_in(photo.view, facing, id);
                    let clear = is_visible(&photo.frame, &photo.camera, &p, ZBUFFER_TOLERANCE_MM);
                    let seen = s.truth.seen(id, photo.view).is_some();
                    let obs = s.truth.observation(id, photo.view).unwrap();
                    assert_eq!(obs.source(), Source::Truth);
                    // What the z-buffer clears is seen; what it covers is seen only when
                    // the exact ray test finds nothing in front (a silhouette point).
                    if allowed && clear {
                        assert!(
                            seen,
                            "{preset:?} {index} {id} {}: cleared but hidden",
                            photo.view
                        );
                    }
                    if !allowed {
                        assert!(
                            !seen,
                            "{preset:?} {index} {id} {}: ruled out but seen",
                            photo.view
                        );
                    }
                    cleared_by_ray += usize::from(seen && !clear);
                }
            }
        }
    }
    // Silhouette points exist in every profile, so the ray test is exercised.
    assert!(cleared_by_ray > 0);
}

#[test]
fn a_point_behind_the_nose_is_occluded_and_one_in_front_is_not() {
    let s = make(&small(Preset::Clean), 3, 0);
    let front = &s.photos[0];
    let nose = s.mesh[s.model.landmark_vertex(LandmarkId::Midline(
        crate::landmarks::scheme::Midline::Pronasale,
    ))];
    let face = [Mesh {
        positions: &s.mesh,
        triangles: &s.model.triangles,
        material: Material::Flat([0, 0, 0]),
        shading: Shading::Unlit,
    }];
    let behind = nose - Vector3::new(0.0, 0.0, 30.0);
    let before = nose + Vector3::new(0.0, 0.0, 5.0);
    use visibility::{verdict, Verdict};
    assert_eq!(
        verdict(&front.frame, &front.camera, &face, &behind),
        Verdict::Occluded
    );
    assert!(verdict(&front.frame, &front.camera, &face, &before).visible());
}

#[test]
fn a_clean_front_photo_shows_every_point_and_the_profile_its_midline() {
    for index in 0..4 {
        let s = make(&small(Preset::Clean), 4, index);
        let hidden_front: Vec<_> = s
            .truth
            .observations_in(View::Front)
            .filter(|(_, o)| o.position().is_none())
            .map(|(id, _)| id.to_string())
            .collect();
        assert!(
            hidden_front.is_empty(),
            "{index}: front hides {hidden_front:?}"
        );
        let hidden_mid: Vec<_> = s
            .truth
            .observations_in(View::Side)
            .filter(|(id, o)| id.side().is_none() && o.position().is_none())
            .map(|(id, _)| id.to_string())
            .collect();
        assert!(
            hidden_mid.is_empty(),
            "{index}: profile hides {hidden_mid:?}"
        );
    }
}

#[test]
fn the_same_seed_gives_the_same_bytes_and_another_seed_another_person() {
    let config = small(Preset::Hard);
    let a = make(&config, 77, 2);
    let b = make(&config, 77, 2);
    for (p, q) in a.photos.iter().zip(&b.photos) {
        assert!(p.bytes == q.bytes, "{} photo differs", p.view);
    }
    assert_eq!(truth_text(&a), truth_text(&b));
    let c = make(&config, 78, 2);
    let d = make(&config, 77, 3);
    for other in [&c, &d] {
        let largest = a
            .mesh
            .iter()
            .zip(&other.mesh)
            .map(|(p, q)| (p - q).norm())
            .fold(0.0, f64::max);
        assert!(largest > 1.0, "meshes differ by only {largest} mm");
    }
}

#[test]
fn a_subject_made_in_recycled_buffers_is_the_subject_made_fresh() {
    let generic = bundled_generic().unwrap();
    let library = ExpressionSet::bundled().unwrap();
    for preset in [Preset::Clean, Preset::Hard] {
        let config = small(preset);
        let maker = Synthesiser::new(&generic, &library, &config).unwrap();
        // Subject 4 after subject 2's frames and photo buffers were handed back.
        maker.recycle(maker.subject(77, 2).unwrap());
        let reused = maker.subject(77, 4).unwrap();
        let fresh = make(&config, 77, 4);
        for (p, q) in reused.photos.iter().zip(&fresh.photos) {
            assert!(p.bytes == q.bytes, "{preset:?} {} photo differs", p.view);
            assert_eq!(p.frame.color, q.frame.color);
            assert!(p
                .frame
                .depth
                .iter()
                .zip(&q.frame.depth)
                .all(|(a, b)| a.to_bits() == b.to_bits()));
        }
        assert_eq!(truth_text(&reused), truth_text(&fresh));
    }
}

#[test]
fn identities_vary_across_the_anthropometric_range() {
    let generic = bundled_generic().unwrap();
    let ex = |m: &FaceModel| {
        use crate::geometry::Side;
        use crate::landmarks::scheme::Lateral;
        m.landmark_position(LandmarkId::Lateral(Side::Left, Lateral::Exocanthion))
            .distance(m.landmark_position(LandmarkId::Lateral(Side::Right, Lateral::Exocanthion)))
    };
    let widths: Vec<f64> = (0..40)
        .map(|i| {
            let mut rng = Rng::for_subject(5, i, Stream::Identity);
            ex(&Identity::sample(&mut rng).apply(&generic)) / ex(&generic)
        })
        .collect();
    let lo = widths.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = widths.iter().copied().fold(0.0, f64::max);
    // Scale, face width and eye spacing together spread the outer-eye distance by +-10%
    // or so over 40 people.
    assert!(
        lo < 0.95 && hi > 1.05 && lo > 0.75 && hi < 1.25,
        "{lo} {hi}"
    );
}

#[test]
fn a_clean_subject_matches_its_golden_render() {
    let s = make(&small(Preset::Clean), 1, 0);
    // The photos as written (after the lens's low-pass), decoded.
    for (photo, name) in s
        .photos
        .iter()
        .zip(["synth_clean_front", "synth_clean_side"])
    {
        let img = image::load_from_memory(&photo.bytes).unwrap().to_rgb8();
        assert_matches_golden(name, &img, GoldenTolerance::default());
    }
}

#[test]
fn points_under_a_fringe_are_hidden_in_both_views_exactly_where_the_hair_is_painted() {
    /// Fringe coverage taken as the soft edge itself.
    const SOFT_EDGE: (f64, f64) = (0.2, 0.8);
    use crate::geometry::Side;
    use crate::landmarks::scheme::Lateral;
    let generic = bundled_generic().unwrap();
    let mut config = small(Preset::Clean);
    config.appearance.hair_probability = 1.0;
    config.appearance.fringe_probability = 1.0;
    // The fringe's edge 10 mm below the brow peak (it rises towards the temples).
    config.appearance.fringe_min_above_brow_mm = -10.0;
    config.appearance.fringe_max_above_brow_mm = -10.0;
    let plan = TexturePlan::new(&generic, config.texture_size);
    let size = config.texture_size;
    let mut compared = 0;
    for index in 0..2 {
        let s = make(&config, 6, index);
        let mut rng = Rng::for_subject(6, index, Stream::Appearance);
        let mut look = Appearance::sample(&mut rng, &config.appearance);
        // Blue hair on pale skin without brows, so hair is plain to see in the texture.
        (look.hair, look.skin, look.brow_density) = ([0, 0, 255], [230, 190, 170], 0.0);
        let texture = plan.paint(&look);
        for side in [Side::Left, Side::Right] {
            for l in [Lateral::BrowInner, Lateral::BrowPeak] {
                let id = LandmarkId::Lateral(side, l);
                assert!(
                    plan.under_fringe(&look, id),
                    "{index} {id} not under the fringe"
                );
            }
        }
        for id in LandmarkId::all() {
            let covered = plan.under_fringe(&look, id);
            if covered {
                for view in View::ALL {
                    assert!(s.truth.seen(id, view).is_none(), "{index} {id} {view} seen");
                }
            }
            let [u, v] = generic.uvs[generic.landmark_vertex(id)];
            let [r, _, b] = texture
                .get_pixel(
                    ((u * f64::from(size)) as u32).min(size - 1),
                    ((v * f64::from(size)) as u32).min(size - 1),
                )
                .0;
            let hair_painted = i32::from(b) > i32::from(r) + 100;
            // Compared where the fringe's soft edge is not under the point (the texel
            // read is up to half a texel from the point).
            let alpha = plan.fringe_cover(&look, id);
            if !(SOFT_EDGE.0..SOFT_EDGE.1).contains(&alpha) {
                // The sideburns also paint over the zygia, which stay marked: the zygion is
                // a point of the face's outline, drawn through the hair.
                let sideburn = matches!(id, LandmarkId::Lateral(_, Lateral::Zygion));
                if !sideburn {
                    assert_eq!(hair_painted, covered, "{index} {id}: alpha {alpha}");
                    compared += 1;
                }
            }
        }
    }
    assert!(compared > 60, "{compared}");
    // Without a fringe the brows show in the front photo.
    config.appearance.fringe_probability = 0.0;
    let s = make(&config, 6, 0);
    let peak = LandmarkId::Lateral(Side::Left, Lateral::BrowPeak);
    assert!(s.truth.seen(peak, View::Front).is_some());
}

#[test]
fn the_fill_light_comes_from_the_camera_s_other_side_than_the_key() {
    for key in [Vector3::new(-0.8, 0.3, 1.0), Vector3::new(1.2, -0.1, 1.0)] {
        let fill = fill_for(&key);
        assert!(fill.x * key.x < 0.0 && fill.z > 0.0, "{key:?} {fill:?}");
    }
}

#[test]
fn the_profile_key_light_comes_from_the_side_the_nose_points_to() {
    let mut rng = Rng::from_seed(8);
    let ranges = AppearanceRanges::default();
    for _ in 0..20 {
        let look = Appearance::sample(&mut rng, &ranges);
        let left = light_for(View::Side, Facing::Left, &look, &ranges);
        let right = light_for(View::Side, Facing::Right, &look, &ranges);
        assert!(left.x <= -ranges.profile_key_lead, "{left:?}");
        assert!(right.x >= ranges.profile_key_lead, "{right:?}");
        let front = light_for(View::Front, Facing::Left, &look, &ranges);
        assert_eq!([front.x, front.y, front.z], look.light_direction);
    }
}
