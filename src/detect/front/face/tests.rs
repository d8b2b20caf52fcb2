//! Face search on synthetic renders and the bundled sample: cascades, seeds, eye
//! confirmation, recentring and the skin model.

use super::cascade::*;
use super::confirm::*;

use super::search::*;
use super::skin::*;
use super::*;
use crate::detect::plane::Plane;
use image::RgbImage;
use opencv::core::MatTraitConst;
use std::path::{Path, PathBuf};

#[test]
fn an_eye_the_whole_face_search_misses_is_found_by_searching_its_half_alone() {
    // The sample's front with the image's right half in shade: equalised together, the
    // cascade finds the eye of one half only (here the shaded one); searched on its
    // own, the other half gives its eye back.
    let img = image::open(crate::sample::sample_dir().join("front.png"))
        .unwrap()
        .to_rgb8();
    let mut gray = Plane::luma(&img);
    let cfg = FaceConfig::default();
    let faces = find_faces(&gray, Path::new("front.png"), &cfg).unwrap();
    let face = faces.boxes[0];
    let mid = face.x + face.w / 2.0;
    for y in 0..gray.height {
        for x in 0..gray.width {
            if x as f64 > mid {
                let v = gray.at(x as i64, y as i64);
                gray.set(x, y, v * SHADE);
            }
        }
    }
    let path = find_cascade(&cfg, &cfg.eye_cascade).unwrap();
    let halves = |boxes: &[FaceBox]| {
        let right = boxes.iter().filter(|b| b.x + b.w / 2.0 > mid).count();
        (boxes.len() - right, right)
    };
    let whole = eyes_between(&gray, &face, &cfg, &path, (face.x, face.x + face.w)).unwrap();
    let (l, r) = halves(&whole);
    assert!((l == 0) != (r == 0), "one half without an eye: {whole:?}");
    let eyes = find_eyes(&gray, &face, &cfg).unwrap();
    let (l, r) = halves(&eyes);
    assert!(l > 0 && r > 0, "{eyes:?}");
}

/// The shaded half's share of the light in the test above: at 0.25 the sample's whole
/// upper face, equalised as one, gives the cascade one eye only, and the half searched
/// alone gives the other back. The test hangs on the face box and the eye pyramid's
/// step: with the whole-photo alt2 box and steps of 1.1 it was 0.4 (0.15 and 0.25 gave
/// both eyes at once); with the seeded box and steps of 1.15, 0.3 to 0.4 leave the
/// half alone without its eye and 0.45 to 0.5 give no eye at all.
const SHADE: f32 = 0.25;

#[test]
fn a_plain_wall_has_no_face() {
    let gray = Plane::filled(400, 300, 128.0);
    let faces = find_faces(&gray, Path::new("wall.png"), &FaceConfig::default()).unwrap();
    assert!(faces.boxes.is_empty());
}

#[test]
fn the_skin_model_accepts_the_face_colour_and_rejects_the_background() {
    let img = RgbImage::from_fn(100, 100, |x, _| {
        if (20..80).contains(&x) {
            image::Rgb([200, 150, 118])
        } else {
            image::Rgb([214, 219, 224])
        }
    });
    let face = FaceBox {
        x: 20.0,
        y: 10.0,
        w: 60.0,
        h: 80.0,
    };
    let skin = SkinModel::learn(&img, &face, &FaceConfig::default());
    assert!(skin.distance([200, 150, 118]) < 0.1);
    assert!(skin.distance([214, 219, 224]) > 1.0);
}

#[test]
fn the_reduced_skin_mask_matches_the_full_size_one() {
    // Skin in a disc on a grey backdrop, with a dark eye-sized hole.
    let img = RgbImage::from_fn(240, 200, |x, y| {
        let r = (f64::from(x) - 120.0).hypot(f64::from(y) - 100.0);
        let eye = (f64::from(x) - 100.0).hypot(f64::from(y) - 80.0);
        if r < 70.0 && eye > 8.0 {
            image::Rgb([200, 150, 118])
        } else {
            image::Rgb([120, 124, 128])
        }
    });
    let face = FaceBox {
        x: 60.0,
        y: 40.0,
        w: 120.0,
        h: 120.0,
    };
    let skin = SkinModel::learn(&img, &face, &FaceConfig::default());
    let sigma = 5.0;
    let area = (10.0, 5.0, 231.0, 197.0);
    let fast = skin.mask(&img, sigma, area).unwrap();
    let exact = skin
        .classified(&img, (10, 5, 231, 197))
        .blurred(sigma)
        .unwrap();
    assert_eq!(fast.off, (10.0, 5.0));
    // Away from the area's border (three blurs in), where the two treat the border
    // differently; the detectors search well inside the mask's margin.
    let mut worst = 0.0f32;
    for y in 20..182 {
        for x in 25..216 {
            let e = exact.at(x - 10, y - 5);
            worst = worst.max((fast.at(x, y) - e).abs());
        }
    }
    // Classifying 2 x 2 blocks moves an edge by up to half a block (1 px), where the
    // blurred mask's slope is 1 / (sqrt(2 pi) sigma), 0.08 per pixel: the bound is that
    // plus the enlargement's error (the measured worst is 0.082).
    let slope = 1.0 / ((2.0 * std::f32::consts::PI).sqrt() * sigma as f32);
    assert!(worst < 1.25 * slope, "{worst}");
    // Inside the skin, on the backdrop and at the edge.
    assert!(fast.sample(150.0, 130.0) > 0.95);
    assert!(fast.sample(15.0, 10.0) < 0.05);
    let edge = fast.sample(190.5, 100.5);
    assert!((edge - 0.5).abs() < 0.15, "{edge}");
}

/// A square box with its top-left corner at (x, y).
fn square(x: f64, y: f64, side: f64) -> FaceBox {
    FaceBox {
        x,
        y,
        w: side,
        h: side,
    }
}

#[test]
fn rounding_to_bytes_matches_the_library_round_everywhere() {
    let mut v = -2.0f32;
    while v <= 258.0 {
        assert_eq!(round_to_u8(v), v.round().clamp(0.0, 255.0) as u8, "{v}");
        // Every float near the halves, where a rounding shortcut would differ.
        v = if (v.fract().abs() - 0.5).abs() < 1e-3 {
            v.next_up()
        } else {
            v + 1.0 / 1024.0
        };
    }
    for v in [
        f32::NAN,
        f32::INFINITY,
        f32::NEG_INFINITY,
        0.5,
        254.5,
        0.49999997,
    ] {
        assert_eq!(round_to_u8(v), v.round().clamp(0.0, 255.0) as u8, "{v}");
    }
}

#[test]
fn one_face_framed_by_the_three_cascades_is_the_same_face() {
    // The first boxes of alt2, default and LBP on Obama's photo (480 px copy).
    let alt2 = square(147.0, 42.0, 122.0);
    let default = square(144.0, 36.0, 131.0);
    let lbp = square(165.0, 69.0, 88.0);
    assert!(same_face(&alt2, &default) && same_face(&alt2, &lbp));
    assert!(same_face(&lbp, &default) && same_face(&default, &lbp));
}

#[test]
fn a_neighbouring_face_or_a_face_sized_part_of_one_is_not_the_same_face() {
    let face = square(100.0, 100.0, 100.0);
    let neighbour = square(190.0, 110.0, 90.0);
    let eye = square(110.0, 120.0, 40.0);
    assert!(!same_face(&face, &neighbour));
    assert!(!same_face(&face, &eye));
}

#[test]
fn cascades_agreeing_on_an_unconfirmed_face_end_the_search_with_the_same_box() {
    // At 100 px the sample's eyes are too small for the eye cascade: no face is
    // confirmed, and every pass finds the one face.
    let img = crate::photo::load_photo(&crate::sample::sample_dir().join("front.png")).unwrap();
    let (small, _) = crate::detect::working_copy(&img, 100);
    let gray = Plane::luma(&small);
    let search = |agreeing| {
        let cfg = FaceConfig {
            agreeing_cascades: agreeing,
            ..FaceConfig::default()
        };
        find_faces(&gray, Path::new("front.png"), &cfg).unwrap()
    };
    let (all, agreed) = (search(0), search(2));
    assert!(all.eyes.iter().all(Vec::is_empty), "{all:?}");
    assert_eq!(all.boxes.first(), agreed.boxes.first());
    assert_eq!(agreed.cascade, all.cascade);
    // Every pass of every cascade, and the seeded search before them.
    let cascades = FaceConfig::default().cascades.len();
    assert_eq!(all.searches, 3 * cascades + 1);
    assert_eq!(agreed.searches, cascades + 1);
}

#[test]
fn the_sample_face_is_found_once_with_its_eyes() {
    let img = crate::photo::load_photo(&crate::sample::sample_dir().join("front.png")).unwrap();
    let gray = Plane::luma(&img);
    let faces = find_faces(&gray, Path::new("front.png"), &FaceConfig::default()).unwrap();
    assert_eq!(faces.boxes.len(), 1, "{faces:?}");
    assert_eq!(faces.eyes.len(), 1);
    let b = faces.boxes[0];
    // A portrait: the face is a large part of the frame, and the eye boxes lie in the
    // upper half of the face box.
    assert!(b.w > 0.3 * f64::from(img.width()), "{b:?}");
    assert!(!faces.eyes[0].is_empty());
    for e in &faces.eyes[0] {
        assert!(e.x >= b.x && e.x + e.w <= b.x + b.w + 1.0, "{e:?} in {b:?}");
        assert!(e.y + e.h / 2.0 < b.y + 0.6 * b.h, "{e:?} in {b:?}");
    }
}

/// The faces of `gray` found with the default seeded search and without a seed.
fn seeded_and_whole(gray: &Plane, photo: &Path) -> (Faces, Faces) {
    let whole = FaceConfig {
        seed_cascade: None,
        ..FaceConfig::default()
    };
    (
        find_faces(gray, photo, &FaceConfig::default()).unwrap(),
        find_faces(gray, photo, &whole).unwrap(),
    )
}

#[test]
fn the_seeded_search_finds_the_first_cascades_own_box_in_one_search() {
    // The sample's front on the 480 px working copy: the LBP seed, searched again by
    // alt2, gives the box alt2's own whole-photo search gives, to a few pixels (the
    // refining crops around the two coarse boxes differ), with its eyes, in one search.
    let img = crate::photo::load_photo(&crate::sample::sample_dir().join("front.png")).unwrap();
    let (small, _) = crate::detect::working_copy(&img, 480);
    let gray = Plane::luma(&small);
    let photo = Path::new("front.png");
    let (seeded, unseeded) = seeded_and_whole(&gray, photo);
    assert_eq!((seeded.searches, unseeded.searches), (1, 1));
    assert_eq!(seeded.cascade, unseeded.cascade);
    let (a, b) = (seeded.boxes[0], unseeded.boxes[0]);
    let off = (a.x - b.x)
        .abs()
        .max((a.y - b.y).abs())
        .max((a.w - b.w).abs());
    assert!(off < 0.03 * b.w, "{a:?} against {b:?}");
    assert_eq!(seeded.eyes[0].len(), 2, "{seeded:?}");
}

#[test]
fn a_seed_the_refining_cascade_does_not_find_again_is_dropped_and_its_own_box_kept() {
    // alt2's box on the sample, "refined" by the eye cascade, which finds nothing of a
    // face's size there: as a seed it is dropped, as the refining cascade's own box it
    // is kept as it was found.
    let img = crate::photo::load_photo(&crate::sample::sample_dir().join("front.png")).unwrap();
    let (small, _) = crate::detect::working_copy(&img, 480);
    let full = to_mat8(&Plane::luma(&small)).unwrap();
    let cfg = FaceConfig::default();
    let alt2 = find_cascade(&cfg, &cfg.cascades[0]).unwrap();
    let eye = find_cascade(&cfg, &cfg.eye_cascade).unwrap();
    let min = 0.2 * f64::from(full.cols());
    let sizes = (min, cfg.coarse_scale_factor);
    let boxes =
        |fine: &Path, coarse| coarse_boxes(&full, (&alt2, fine), sizes, coarse, &cfg).unwrap();
    let refined = boxes(&alt2, Coarse::Own);
    assert_eq!(refined.len(), 1, "{refined:?}");
    assert!(boxes(&eye, Coarse::Seed).is_empty());
    let kept = boxes(&eye, Coarse::Own);
    assert_eq!(kept.len(), 1, "{kept:?}");
    // The coarse box, on the coarse search's grid: not the refined one.
    assert_ne!(kept[0], refined[0]);
    assert!(kept[0].overlaps(&refined[0]));
}

#[test]
fn beside_a_second_face_the_whole_photo_is_searched_and_both_faces_are_found() {
    // The sample's face and a copy at 0.7 of its size beside it (as the CLI's two-face
    // test): the seeds do not stand for one face alone, so alt2 searches the whole
    // photo after them and both faces come out as without a seed, largest first.
    let face = crate::photo::load_photo(&crate::sample::sample_dir().join("front.png")).unwrap();
    let small = image::imageops::resize(&face, 560, 700, image::imageops::FilterType::Triangle);
    let mut both = RgbImage::from_pixel(1460, 1000, image::Rgb([214, 219, 224]));
    image::imageops::replace(&mut both, &face, 0, 0);
    image::imageops::replace(&mut both, &small, 880, 150);
    let (copy, _) = crate::detect::working_copy(&both, 480);
    let gray = Plane::luma(&copy);
    let photo = Path::new("two.png");
    let (seeded, unseeded) = seeded_and_whole(&gray, photo);
    assert_eq!((seeded.searches, unseeded.searches), (2, 1));
    assert_eq!(seeded.boxes.len(), 2, "{seeded:?}");
    assert_eq!(seeded.boxes, unseeded.boxes);
    assert!(seeded.boxes[0].w > seeded.boxes[1].w);
}

#[test]
fn a_missing_cascade_folder_is_named_in_the_error() {
    let cfg = FaceConfig {
        cascade_dirs: vec![PathBuf::from("/nonexistent/cascades")],
        ..FaceConfig::default()
    };
    let err = find_faces(&Plane::filled(50, 50, 0.0), Path::new("f.png"), &cfg)
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("/nonexistent/cascades") && err.starts_with("f.png"),
        "{err}"
    );
}
