//! Pupils, corners and lids on drawn planes, the bundled sample and glasses frames.

use super::super::FrontConfig;
use super::glasses::*;
use super::mirror::*;
use super::pupils::*;
use super::*;
use crate::detect::plane::{Plane, Window};
use crate::geometry::Side;

/// A light plane with dark discs of radius 6 px at (x, y) of the given grey values.
fn discs(w: usize, h: usize, centres: &[(f64, f64, f32)]) -> Plane {
    let mut gray = Plane::filled(w, h, 200.0);
    for &(cx, cy, v) in centres {
        for y in 0..h {
            for x in 0..w {
                if (x as f64 + 0.5 - cx).hypot(y as f64 + 0.5 - cy) < 6.0 {
                    gray.set(x, y, v);
                }
            }
        }
    }
    gray
}

/// The skin's mean luma in the synthetic planes: the planes' light background.
const SKIN: f64 = 200.0;

/// The pupils with the default settings, no manual points and no eye boxes.
fn default_pupils(gray: &Plane, face: &FaceBox) -> [(PixelPoint, f64); 2] {
    pupils(gray, face, &FrontConfig::default(), [None, None], &[], SKIN)
        .unwrap()
        .unwrap()
}

fn test_face() -> FaceBox {
    FaceBox {
        x: 20.0,
        y: 20.0,
        w: 160.0,
        h: 160.0,
    }
}

#[test]
fn two_dark_discs_are_found_as_the_pupils_in_image_order() {
    let (w, h) = (200usize, 200usize);
    let gray = discs(w, h, &[(70.0, 80.0, 30.0), (130.0, 82.0, 30.0)]);
    let face = test_face();
    let [r, l] = default_pupils(&gray, &face);
    assert!(r.0.distance(PixelPoint::new(70.0, 80.0)) < 2.0, "{r:?}");
    assert!(l.0.distance(PixelPoint::new(130.0, 82.0)) < 2.0, "{l:?}");
    assert!(r.1 > 0.5 && l.1 > 0.5);
}

#[test]
fn a_dark_shadow_beside_the_nose_loses_to_a_faint_eye_at_the_right_distance() {
    // A pale (blue) right iris at the expected distance, a black shadow between it and
    // the nose: the shadow is the stronger blob but makes an implausibly narrow pair.
    // Bare discs without whites or lids are no face, so the mirror cost is off: this
    // checks the spacing cost alone.
    let (w, h) = (200usize, 200usize);
    let gray = discs(
        w,
        h,
        &[(66.0, 80.0, 110.0), (82.0, 80.0, 0.0), (134.0, 80.0, 30.0)],
    );
    let face = test_face();
    let cfg = FrontConfig {
        mirror_cost: 0.0,
        ..FrontConfig::default()
    };
    let [r, l] = pupils(&gray, &face, &cfg, [None, None], &[], SKIN)
        .unwrap()
        .unwrap();
    assert!(r.0.distance(PixelPoint::new(66.0, 80.0)) < 2.0, "{r:?}");
    assert!(l.0.distance(PixelPoint::new(134.0, 80.0)) < 2.0, "{l:?}");
}

#[test]
fn a_stronger_blob_beyond_the_eye_box_loses_to_the_faint_iris_at_its_centre() {
    // A faint left iris (a shaded eye) and a black shadow just beyond its eye box:
    // without the box's distance cost the shadow wins even though the iris is in the
    // box (and gets its bonus); with it, the iris at the box's centre wins. The pair's
    // other costs are off, so only the eye boxes tell the two apart.
    let (w, h) = (200usize, 200usize);
    let (right, left, shadow) = ((66.0, 80.0), (134.0, 80.0), (155.0, 80.0));
    let gray = discs(
        w,
        h,
        &[
            (right.0, right.1, 30.0),
            (left.0, left.1, 180.0),
            (shadow.0, shadow.1, 0.0),
        ],
    );
    let face = test_face();
    let eye_box = |(x, y): (f64, f64)| FaceBox {
        x: x - 18.0,
        y: y - 18.0,
        w: 36.0,
        h: 36.0,
    };
    let boxes = [eye_box(right), eye_box(left)];
    let cfg = FrontConfig {
        mirror_cost: 0.0,
        gap_cost: 0.0,
        centre_cost: 0.0,
        ..FrontConfig::default()
    };
    let no_cost = FrontConfig {
        eye_box_cost: 0.0,
        ..cfg.clone()
    };
    let at = |c: &FrontConfig| {
        pupils(&gray, &face, c, [None, None], &boxes, SKIN)
            .unwrap()
            .unwrap()
    };
    let [_, l] = at(&no_cost);
    assert!(
        l.0.distance(PixelPoint::new(shadow.0, shadow.1)) < 2.0,
        "{l:?}"
    );
    let [r, l] = at(&cfg);
    assert!(
        r.0.distance(PixelPoint::new(right.0, right.1)) < 2.0,
        "{r:?}"
    );
    assert!(l.0.distance(PixelPoint::new(left.0, left.1)) < 2.0, "{l:?}");
}

#[test]
fn a_side_without_an_eye_box_costs_nothing_and_the_nearest_box_counts() {
    let cfg = FrontConfig::default();
    let p = PixelPoint::new(100.0, 50.0);
    assert_eq!(eye_box_cost(p, &[], &cfg), 0.0);
    let near = (PixelPoint::new(100.0, 52.0), 40.0);
    let far = (PixelPoint::new(160.0, 50.0), 40.0);
    assert_eq!(eye_box_cost(p, &[far, near], &cfg), 0.0);
    // 1.5 box widths away, counted only up to the cap.
    let capped = eye_box_cost(p, &[far], &cfg);
    assert!(
        (capped - cfg.eye_box_cap * cfg.eye_box_cost).abs() < 1e-12,
        "{capped}"
    );
    let face = test_face();
    let boxes = [
        FaceBox {
            x: 40.0,
            y: 60.0,
            w: 40.0,
            h: 40.0,
        },
        FaceBox {
            x: 120.0,
            y: 60.0,
            w: 40.0,
            h: 40.0,
        },
    ];
    let right = eye_centres(&boxes, &face, Side::Right);
    let left = eye_centres(&boxes, &face, Side::Left);
    assert_eq!(right, vec![(PixelPoint::new(60.0, 80.0), 40.0)]);
    assert_eq!(left, vec![(PixelPoint::new(140.0, 80.0), 40.0)]);
}

/// A grey plane with an eye at each of `irises`: a white opening 2 x 20 by 2 x 8 px
/// around a dark iris of radius 6 px, and a darker lid line above it.
fn eyes_plane(irises: &[(f64, f64)]) -> Plane {
    let (w, h) = (200usize, 200usize);
    let mut gray = Plane::filled(w, h, 140.0);
    for y in 0..h {
        for x in 0..w {
            let (px, py) = (x as f64 + 0.5, y as f64 + 0.5);
            for &(cx, cy) in irises {
                let (dx, dy) = (px - cx, py - cy);
                if (dx / 20.0).powi(2) + (dy / 8.0).powi(2) < 1.0 {
                    gray.set(x, y, if dx.hypot(dy) < 6.0 { 40.0 } else { 230.0 });
                } else if dy > -11.0 && dy < -8.0 && dx.abs() < 20.0 {
                    gray.set(x, y, 70.0);
                }
            }
        }
    }
    gray
}

/// The whole plane as a window.
fn whole(plane: Plane) -> Window {
    Window {
        plane,
        off: (0.0, 0.0),
    }
}

#[test]
fn two_irises_are_mirror_images_and_an_iris_with_the_other_eyes_corner_is_not() {
    let gray = eyes_plane(&[(70.0, 80.0), (130.0, 80.0)]);
    let (face, cfg) = (test_face(), FrontConfig::default());
    let plane = whole(gray.blurred(1.0).unwrap());
    let (r, l) = (PixelPoint::new(70.0, 80.0), PixelPoint::new(130.0, 80.0));
    let pair = mirror_similarity(&plane, &face, r, l, &cfg);
    assert!(pair > 0.95, "{pair}");
    // The right iris with the left eye's outer corner, 20 px beyond its iris.
    let corner = PixelPoint::new(150.0, 80.0);
    let wrong = mirror_similarity(&plane, &face, r, corner, &cfg);
    assert!(wrong < 0.5, "{wrong}");
}

#[test]
fn a_pair_shifted_onto_an_inner_and_an_outer_corner_loses_to_the_mirror_image_irises() {
    // Pale irises, and dark blobs (shadows) just beyond the right eye's inner corner and the
    // left eye's outer corner: that pair has the irises' spacing and height, stronger
    // blobs, and a face box centred between the two pairs; only its looks differ.
    let mut gray = eyes_plane(&[(64.0, 80.0), (136.0, 80.0)]);
    for y in 0..gray.height {
        for x in 0..gray.width {
            let (px, py) = (x as f64 + 0.5, y as f64 + 0.5);
            if (px - 64.0).hypot(py - 80.0) < 6.0 || (px - 136.0).hypot(py - 80.0) < 6.0 {
                gray.set(x, y, 110.0);
            }
            if (px - 90.0).hypot(py - 80.0) < 6.0 || (px - 162.0).hypot(py - 80.0) < 6.0 {
                gray.set(x, y, 100.0);
            }
        }
    }
    let face = FaceBox {
        x: 33.0,
        y: 20.0,
        w: 160.0,
        h: 160.0,
    };
    // The whites' bonus off, so only the symmetry tells the pairs apart; the brow test
    // too, as the plane has no brows (the skin below each white would count as an eye
    // below a brow).
    let cfg = FrontConfig {
        sclera_bonus: 0.0,
        brow_penalty: 1.0,
        ..FrontConfig::default()
    };
    let [r, l] = pupils(&gray, &face, &cfg, [None, None], &[], SKIN)
        .unwrap()
        .unwrap();
    assert!(r.0.distance(PixelPoint::new(64.0, 80.0)) < 2.0, "{r:?}");
    assert!(l.0.distance(PixelPoint::new(136.0, 80.0)) < 2.0, "{l:?}");
    let blind = FrontConfig {
        mirror_cost: 0.0,
        ..cfg
    };
    let [r, _] = pupils(&gray, &face, &blind, [None, None], &[], SKIN)
        .unwrap()
        .unwrap();
    assert!(r.0.distance(PixelPoint::new(90.0, 80.0)) < 2.0, "{r:?}");
}

#[test]
fn the_shading_free_pattern_is_the_whole_windows_bit_for_bit_where_it_is_read() {
    // The sample's front: the pattern blurred on the local mean's whole window (as
    // before the fine blur was confined) against the confined one, inside the area
    // and the reads' margin; the area reaches the photo's top edge on purpose.
    let img = crate::photo::load_photo(&crate::sample::sample_dir().join("front.png")).unwrap();
    let gray = Plane::luma(&img);
    let (area, reads, sigma, shading) = ((150.0, -10.0, 420.0, 260.5), 6.3, 4.0, 40.0);
    let m = BLUR_REACH * shading;
    let (win, off) = gray.window(area.0 - m, area.1 - m, area.2 + m, area.3 + m);
    let (fine, wide) = (
        win.blurred(sigma).unwrap(),
        win.blurred_wide(shading).unwrap(),
    );
    let confined = shading_free(&gray, area, reads, sigma, shading).unwrap();
    assert!(confined.plane.data.len() < fine.data.len() / 2);
    let (mut compared, reach) = (0, reads + 1.0);
    for y in (area.1 - reach).floor().max(0.0) as i64..(area.3 + reach).ceil() as i64 {
        for x in (area.0 - reach).floor() as i64..(area.2 + reach).ceil() as i64 {
            let (wx, wy) = (x - off.0 as i64, y - off.1 as i64);
            let whole = fine.at(wx, wy) / wide.at(wx, wy).max(1.0);
            assert_eq!(confined.at(x, y).to_bits(), whole.to_bits(), "({x}, {y})");
            compared += 1;
        }
    }
    assert!(compared > 50_000, "{compared}");
}

#[test]
fn a_shading_gradient_across_the_face_does_not_break_the_mirror_match() {
    // Light from the image's left: brightness falls from 1.3x to 0.4x across the face.
    let mut gray = eyes_plane(&[(70.0, 80.0), (130.0, 80.0)]);
    for y in 0..gray.height {
        for x in 0..gray.width {
            let gain = 1.3 - 0.9 * x as f64 / gray.width as f64;
            let v = f64::from(gray.at(x as i64, y as i64)) * gain;
            gray.set(x, y, v as f32);
        }
    }
    let (face, cfg) = (test_face(), FrontConfig::default());
    let (r, l) = (PixelPoint::new(70.0, 80.0), PixelPoint::new(130.0, 80.0));
    let area = (0.0, 0.0, 200.0, 200.0);
    let flat = shading_free(&gray, area, 0.0, 1.0, cfg.mirror_shading * face.w).unwrap();
    let pair = mirror_similarity(&flat, &face, r, l, &cfg);
    assert!(pair > 0.9, "{pair}");
}

#[test]
fn a_blob_with_whites_on_both_sides_is_ranked_above_an_eye_corner_of_equal_response() {
    // A dark face (skin 90) with one eye: white sclera (220) either side of a grey iris
    // (110) at x = 100; its outer corner at x = 120 has white on one side only.
    let (w, h) = (200usize, 200usize);
    let mut gray = Plane::filled(w, h, 90.0);
    for y in 90..110 {
        for x in 80..120 {
            let v = if (94..106).contains(&x) { 110.0 } else { 220.0 };
            gray.set(x, y, v);
        }
    }
    let face = test_face();
    let iris = Blob {
        at: PixelPoint::new(100.0, 100.0),
        response: 10.0,
    };
    let corner = Blob {
        at: PixelPoint::new(120.0, 100.0),
        response: 10.0,
    };
    // Both blobs equally round, so only the whites tell them apart.
    let cfg = FrontConfig {
        bar_penalty: 1.0,
        ..FrontConfig::default()
    };
    let resp = Window {
        plane: gray.clone(),
        off: (0.0, 0.0),
    };
    let ranked = rank(&[iris, corner], &face, &[], &cfg, (&gray, &resp), 90.0);
    assert!(ranked[0].response > 2.0 * ranked[1].response, "{ranked:?}");
    assert!((ranked[1].response - 10.0).abs() < 1e-9, "{ranked:?}");
    let plain = FrontConfig {
        sclera_bonus: 0.0,
        ..cfg
    };
    let same = rank(&[iris, corner], &face, &[], &plain, (&gray, &resp), 90.0);
    assert_eq!(same[0].response, same[1].response);
}

/// A dark disc (an iris) and a dark bar as thick (a glasses rim) on skin, and the
/// blob response of the pupil search at the disc's scale.
fn disc_and_bar() -> (Window, PixelPoint, PixelPoint, f64) {
    let mut gray = Plane::filled(200, 200, 150.0);
    for y in 0..200 {
        for x in 0..200 {
            let (dx, dy) = (x as f64 - 60.0, y as f64 - 100.0);
            if dx.hypot(dy) < 8.0 || ((130..146).contains(&x) && (40..160).contains(&y)) {
                gray.set(x, y, 40.0);
            }
        }
    }
    let sigma = 5.0;
    let resp = gray
        .dark_blobs(sigma, 3.0, (0.0, 0.0, 200.0, 200.0))
        .unwrap();
    (
        resp,
        PixelPoint::new(60.5, 100.5),
        PixelPoint::new(138.5, 100.5),
        sigma,
    )
}

#[test]
fn an_iris_is_round_and_a_glasses_rim_is_a_bar() {
    let (resp, disc, bar, sigma) = disc_and_bar();
    let round = elongation(&resp, disc, sigma / 2.0);
    let long = elongation(&resp, bar, sigma / 2.0);
    assert!((round - 4.0).abs() < 0.5, "{round}");
    assert!(long > 3.0 * FrontConfig::default().bar_elongation, "{long}");
}

#[test]
fn a_bar_is_ranked_below_a_disc_of_equal_response_and_makes_no_brow_of_it() {
    let (resp, disc, bar, _) = disc_and_bar();
    let gray = Plane::filled(200, 200, 150.0);
    let face = test_face();
    let cfg = FrontConfig::default();
    let ranked = rank(
        &[
            Blob {
                at: disc,
                response: 10.0,
            },
            Blob {
                at: bar,
                response: 10.0,
            },
        ],
        &face,
        &[],
        &cfg,
        (&gray, &resp),
        150.0,
    );
    assert!((ranked[0].response - 10.0).abs() < 1e-9, "{ranked:?}");
    assert!(
        (ranked[1].response - 10.0 * cfg.bar_penalty).abs() < 1e-9,
        "{ranked:?}"
    );
    // A strong bar just below a blob (a rim's lower edge under an eye) does not make
    // that blob a brow. On a flat response every candidate counts as a bar, so the
    // upper one loses the bar's share only, not the brow's as well.
    let below = PixelPoint::new(disc.x, disc.y + 0.1 * face.w);
    let stacked = rank(
        &[
            Blob {
                at: disc,
                response: 10.0,
            },
            Blob {
                at: below,
                response: 10.0,
            },
        ],
        &face,
        &[],
        &cfg,
        (
            &gray,
            &Window {
                plane: Plane::filled(200, 200, 0.0),
                off: (0.0, 0.0),
            },
        ),
        150.0,
    );
    assert!(
        (stacked[0].response - 10.0 * cfg.bar_penalty).abs() < 1e-9,
        "{stacked:?}"
    );
}
