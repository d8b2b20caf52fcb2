//! Tests of the side detector: backdrop and silhouette on drawn photos, the curve's walk,
//! the midline chain on synthetic profile curves, the menton on a drawn chin, and the whole
//! detector on a plain wall and the bundled sample.

use super::backdrop::{backdrop_spread, head_on_border, BackdropBorder, BackgroundModel};
use super::chain::{
    brow_tested, chin_front, hollows_above_tip, lower_chain, nasion_options, LowerScale,
};
use super::curve::{deepest_between, foremost_between, walk, Extremum};
use super::facing::{skin_smoothness, ProfileBoxes};
use super::menton::menton_corner;
use super::silhouette::{edge_at, silhouette, Foreground};
use super::{detect_side, FacingConfig, ProfileConfig};
use crate::detect::plane::Plane;
use crate::detect::prior::ShapePrior;
use crate::detect::{Finding, ViewDetection};
use crate::geometry::{Facing, PixelPoint, View};
use crate::landmarks::scheme::{LandmarkId, Midline};
use image::RgbImage;
use std::collections::BTreeMap;
use std::path::Path;

/// A head-like disc on a backdrop mottled between two colours (as a textured
/// studio backdrop is), in the disc's own third colour.
fn disc_on_mottled_backdrop() -> RgbImage {
    RgbImage::from_fn(200, 240, |x, y| {
        let (dx, dy) = (x as f64 - 100.0, y as f64 - 150.0);
        if dx.hypot(dy) < 60.0 {
            return image::Rgb([200, 150, 120]);
        }
        // A deterministic mottle in 8-pixel cells between dark green and light grey.
        let cell = ((x / 8) * 7 + (y / 8) * 13) % 11;
        let t = cell as f64 / 10.0;
        let mix = |a: f64, b: f64| (a + t * (b - a)) as u8;
        image::Rgb([mix(60.0, 190.0), mix(90.0, 195.0), mix(60.0, 185.0)])
    })
}

#[test]
fn the_backdrop_distances_made_by_rows_and_columns_are_the_pixels_own_bit_for_bit() {
    // The sample's profile and the mottled disc, each with the backdrop's segment
    // model on and off: every pixel as `pixel_distance` gives it alone.
    let side = crate::photo::load_photo(&crate::sample::sample_dir().join("side.png")).unwrap();
    let cfg = ProfileConfig::default();
    for img in [side, disc_on_mottled_backdrop()] {
        let fitted = BackgroundModel::fit(&img, BackdropBorder::Whole, &cfg);
        let segment = BackgroundModel {
            span: (-40.0, 55.0),
            axis: [0.6, 0.0, 0.8],
            ..fitted
        };
        let smooth = BackgroundModel {
            span: (f64::INFINITY, f64::INFINITY),
            ..fitted
        };
        for bg in [segment, smooth] {
            let all = bg.distances(&img);
            let (w, h) = (img.width() as usize, img.height() as usize);
            assert_eq!(all.len(), w * h);
            for y in 0..h {
                for x in 0..w {
                    let one = bg.pixel_distance(&img, x, y) as f32;
                    assert_eq!(all[y * w + x].to_bits(), one.to_bits(), "({x}, {y})");
                }
            }
        }
    }
}

#[test]
fn a_disc_on_a_mottled_two_colour_backdrop_is_segmented_whole() {
    let img = disc_on_mottled_backdrop();
    let (o, _, _) = silhouette(&img, BackdropBorder::Whole, &ProfileConfig::default()).unwrap();
    // Row 150 crosses the disc's centre: its edges are at 40 and 160.
    let (l, r) = (o.left[150].unwrap(), o.right[150].unwrap());
    assert!((l - 40.0).abs() < 2.0 && (r - 160.0).abs() < 2.0, "{l} {r}");
    // Above the disc only backdrop: no outline at all, the mottle is not a head.
    assert!(o.left[50].is_none(), "{:?}", o.left[50]);
    let disc = std::f64::consts::PI * 60.0 * 60.0;
    assert!((o.area as f64 - disc).abs() < 0.05 * disc, "{}", o.area);
}

/// A large head facing left on a lilac backdrop that grows greyer upwards: dark hair
/// runs off the top behind its middle and off the back edge (over two fifths of the
/// border), the light face below it reaches to column 45 on row 150.
fn head_running_off_the_top_and_back() -> RgbImage {
    RgbImage::from_fn(200, 240, |x, y| {
        let (fx, fy) = (f64::from(x), f64::from(y));
        let hair = ((fx - 185.0) / 95.0).powi(2) + ((fy - 60.0) / 140.0).powi(2) < 1.0;
        let face = ((fx - 105.0) / 60.0).powi(2) + ((fy - 150.0) / 70.0).powi(2) < 1.0;
        let t = fy / 239.0;
        let mix = |a: f64, b: f64| a + t * (b - a);
        let colour = if face {
            [205.0, 170.0, 150.0]
        } else if hair {
            [70.0, 50.0, 40.0]
        } else {
            [mix(150.0, 150.0), mix(155.0, 125.0), mix(165.0, 175.0)]
        };
        // A camera's few grey levels of noise (deterministic).
        let mut k = 0u32;
        image::Rgb(colour.map(|v| {
            k += 1;
            let n = (x * 7919 + y * 104_729 + k * 15_485_863) % 5;
            (v + f64::from(n) - 2.0) as u8
        }))
    })
}

#[test]
fn a_head_covering_much_of_the_border_is_segmented_from_the_backdrop_ahead_of_it() {
    let img = head_running_off_the_top_and_back();
    let cfg = ProfileConfig::default();
    let (o, _, _) = silhouette(&img, BackdropBorder::Ahead(Facing::Left), &cfg).unwrap();
    // Row 150: the face's front; row 60: the hair's.
    let (face, hair) = (o.left[150].unwrap(), o.left[60].unwrap());
    assert!((face - 45.0).abs() < 2.0, "{face}");
    assert!((hair - 90.0).abs() < 2.0, "{hair}");
    // From the whole border, over two fifths of it hair, the hair is taken for
    // backdrop: nothing of the head's outline is left at the hair's edge.
    let (whole, _, _) = silhouette(&img, BackdropBorder::Whole, &cfg).unwrap();
    assert!(
        whole.left[60].is_none_or(|x| (x - 90.0).abs() > 10.0),
        "{:?}",
        whole.left[60]
    );
}

#[test]
fn a_head_running_off_the_border_shows_as_a_large_share_of_it_and_a_clear_one_does_not() {
    let cfg = ProfileConfig::default();
    // Hair on over two fifths of the border: the backdrop ahead of the face explains
    // none of it.
    let on = head_on_border(&head_running_off_the_top_and_back(), Facing::Left, &cfg);
    assert!(on > 0.3 && on < 0.6, "{on}");
    // A disc clear of the border on a mottled backdrop: the backdrop explains it all.
    let clear = head_on_border(&disc_on_mottled_backdrop(), Facing::Left, &cfg);
    assert!(clear < 0.02, "{clear}");
    assert!(on > cfg.head_on_border && clear < cfg.head_on_border);
}

#[test]
fn a_face_coloured_like_the_middle_of_a_gradient_backdrop_is_not_taken_for_backdrop() {
    // The backdrop runs from a light pink on the left to a dark brown on the right;
    // the disc on the left has the brown-pink of the backdrop's right half, so it lies
    // on the segment between the border's colours but far from the backdrop beside it.
    // A camera's few grey levels of noise on each channel (deterministic): without it
    // the rounding of a noise-free gradient falls along the colour axis and looks like
    // a mottle the segment explains.
    let colour = |x: f64| {
        let t = x / 199.0;
        [230.0 - 110.0 * t, 200.0 - 120.0 * t, 190.0 - 130.0 * t]
    };
    let noisy = |c: [f64; 3], x: u32, y: u32| {
        let mut k = 0u32;
        c.map(|v| {
            k += 1;
            let n = (x * 7919 + y * 104_729 + k * 15_485_863) % 5;
            (v + f64::from(n) - 2.0) as u8
        })
    };
    let disc = colour(170.0);
    let img = RgbImage::from_fn(200, 240, |x, y| {
        let (dx, dy) = (x as f64 - 70.0, y as f64 - 150.0);
        if dx.hypot(dy) < 45.0 {
            image::Rgb(noisy(disc, x, y))
        } else {
            image::Rgb(noisy(colour(x as f64), x, y))
        }
    });
    let (o, _, _) = silhouette(&img, BackdropBorder::Whole, &ProfileConfig::default()).unwrap();
    let (l, r) = (o.left[150].unwrap(), o.right[150].unwrap());
    assert!((l - 25.0).abs() < 2.0 && (r - 115.0).abs() < 2.0, "{l} {r}");
    // Within 10%: the noise widens the smoothing, and the blur a pixel-wide ring.
    let area = std::f64::consts::PI * 45.0 * 45.0;
    assert!((o.area as f64 - area).abs() < 0.1 * area, "{}", o.area);
}

/// The generic face's side prior, facing left.
fn side_prior() -> ShapePrior {
    let generic = crate::model::generic::bundled_generic().unwrap();
    ShapePrior::new(&generic, View::Side, Facing::Left)
}

/// The row of each midline point for a nose of `nose` rows ending at row `prn`, the
/// face below the nose tip `ratio` times as tall as that nose predicts.
fn prior_rows(
    prior: &ShapePrior,
    prn: usize,
    nose: f64,
    ratio: f64,
) -> impl Fn(Midline) -> usize + '_ {
    let my = |m| prior.get(LandmarkId::Midline(m)).1;
    let s = ratio * nose / (my(Midline::Pronasale) - my(Midline::Nasion));
    move |m| (prn as f64 + s * (my(m) - my(Midline::Pronasale))).round() as usize
}

/// A profile of `len` rows: Gaussian bumps (row, amplitude; negative is a hollow) of
/// width `sigma` rows.
fn bumps(feats: &[(usize, f64)], sigma: f64, len: usize) -> Vec<Option<f64>> {
    (0..len)
        .map(|y| {
            let v: f64 = feats
                .iter()
                .map(|(r, a)| a * (-0.5 * ((y as f64 - *r as f64) / sigma).powi(2)).exp())
                .sum();
            Some(v)
        })
        .collect()
}

#[test]
fn a_long_chin_is_the_pogonion_and_a_bump_on_the_throat_below_it_is_not() {
    let prior = side_prior();
    let (prn, nose) = (100usize, 100.0);
    // The lower face is 1.4 of what the nose predicts; below the chin the outline
    // recedes by 0.6 of the nose to the throat, which has a bump of its own.
    let row = prior_rows(&prior, prn, nose, 1.4);
    let pog = row(Midline::Pogonion);
    let sulcus = (row(Midline::LabraleInferius) + pog) / 2;
    let feats = [
        (row(Midline::Subnasale), -4.0),
        (row(Midline::LabraleSuperius), 4.0),
        (row(Midline::Stomion), -4.0),
        (row(Midline::LabraleInferius), 4.0),
        (sulcus, -6.0),
        (pog, 8.0),
        (pog + 70, 6.0),
    ];
    let o: Vec<Option<f64>> = bumps(&feats, 5.0, 500)
        .into_iter()
        .enumerate()
        .map(|(y, v)| {
            // The chin's underside: a smooth step back over ~20 rows below the chin.
            let t = ((y as f64 - pog as f64 - 8.0) / 20.0).clamp(0.0, 1.0);
            v.map(|v| v - 60.0 * t * t * (3.0 - 2.0 * t))
        })
        .collect();
    let cfg = ProfileConfig::default();
    assert!(chin_front(&o, prn, nose, 1.0, &cfg).is_some_and(|f| f.abs_diff(pog) <= 3));
    let chain = lower_chain(&o, prn, LowerScale::of_nose(nose, &cfg), 1.0, &prior, &cfg);
    for (m, r, c, _) in &chain {
        assert!(r.abs_diff(row(*m)) <= 2, "{m:?}: {r} vs {}", row(*m));
        assert!(*c > cfg.prior_confidence, "{m:?}: {c}");
    }
    assert_eq!(chain.len(), 5);
}

#[test]
fn the_lower_chain_keeps_its_order_when_a_lip_is_too_weak_to_show() {
    let prior = side_prior();
    let (prn, nose) = (100usize, 100.0);
    let row = prior_rows(&prior, prn, nose, 1.0);
    // A profile with a hollow at the subnasale and the stomion and a bump at the
    // upper lip and the chin, but no lower-lip bump; a curve falling away elsewhere.
    let feats = [
        (row(Midline::Subnasale), -6.0),
        (row(Midline::LabraleSuperius), 6.0),
        (row(Midline::Stomion), -6.0),
        (row(Midline::Pogonion), 8.0),
    ];
    let o = bumps(&feats, 6.0, 400);
    let cfg = ProfileConfig::default();
    let chain = lower_chain(&o, prn, LowerScale::of_nose(nose, &cfg), 1.0, &prior, &cfg);
    let got: BTreeMap<Midline, (usize, f64)> =
        chain.iter().map(|(m, r, c, _)| (*m, (*r, *c))).collect();
    for m in [
        Midline::Subnasale,
        Midline::LabraleSuperius,
        Midline::Stomion,
        Midline::Pogonion,
    ] {
        let (r, c) = got[&m];
        assert!(r.abs_diff(row(m)) <= 1, "{m:?}: {r} vs {}", row(m));
        assert!(c > cfg.prior_confidence, "{m:?}: {c}");
    }
    // The missing lower lip sits between the stomion and the chin at prior confidence.
    let (r, c) = got[&Midline::LabraleInferius];
    assert!(
        r > got[&Midline::Stomion].0 && r < got[&Midline::Pogonion].0,
        "{r}"
    );
    assert_eq!(c, cfg.prior_confidence);
}

#[test]
fn a_short_lower_face_under_a_long_nose_keeps_its_chain_in_place() {
    let prior = side_prior();
    let (prn, nose) = (100usize, 100.0);
    // The lower face is 0.6 of what the nose predicts, and the labiomental sulcus is
    // the deepest hollow: unscaled, the lips' priors fall on the sulcus and the chin.
    let row = prior_rows(&prior, prn, nose, 0.6);
    let sulcus = (row(Midline::LabraleInferius) + row(Midline::Pogonion)) / 2;
    let feats = [
        (row(Midline::Subnasale), -4.0),
        (row(Midline::LabraleSuperius), 5.0),
        (row(Midline::Stomion), -4.0),
        (row(Midline::LabraleInferius), 5.0),
        (sulcus, -10.0),
        (row(Midline::Pogonion), 8.0),
    ];
    let o = bumps(&feats, 4.0, 400);
    let cfg = ProfileConfig::default();
    let chain = lower_chain(&o, prn, LowerScale::of_nose(nose, &cfg), 1.0, &prior, &cfg);
    for (m, r, c, _) in &chain {
        assert!(r.abs_diff(row(*m)) <= 1, "{m:?}: {r} vs {}", row(*m));
        assert!(*c > cfg.prior_confidence, "{m:?}: {c}");
    }
    assert_eq!(chain.len(), 5);
}

#[test]
fn a_walk_finds_the_next_hollow() {
    let o: Vec<Option<f64>> = (0..50).map(|y| Some(((y as f64) - 20.0).abs())).collect();
    // From row 0 going down, the curve falls to 0 at row 20, then rises.
    let (y, d) = walk(&o, 0, 1, Extremum::Hollow, 1.0, 50).unwrap();
    assert_eq!(y, 20);
    assert!((d - 20.0).abs() < 1e-9);
}

#[test]
fn a_plain_image_has_no_profile() {
    let img = RgbImage::from_pixel(300, 400, image::Rgb([120, 130, 140]));
    let generic = crate::model::generic::bundled_generic().unwrap();
    let err = detect_side(
        &img,
        Path::new("wall.png"),
        &BTreeMap::new(),
        None,
        &generic,
        &ProfileConfig::default(),
    )
    .unwrap_err()
    .to_string();
    assert_eq!(err, "no face found in wall.png");
}

/// A foreground plane of a chin: a face filling x >= 50 above row 100, its lower
/// contour a quarter circle from the chin's front (50, 60) round to (90, 100), the
/// underside level from there back to a neck at x >= 140 reaching the bottom.
fn chin_plane() -> Foreground {
    chin_plane_with_neck(0.0)
}

/// [`chin_plane`] with the neck's front receding `lean` columns per row below the jaw
/// (0: upright), so that walking back under the chin runs down the neck's front.
fn chin_plane_with_neck(lean: f64) -> Foreground {
    let mut dist = Plane::filled(200, 200, 0.0);
    for y in 0..200usize {
        for x in 0..200usize {
            let (fx, fy) = (x as f64 + 0.5, y as f64 + 0.5);
            let face = fx >= 50.0
                && (fy < 60.0 || (fx >= 90.0 && fy < 100.0) || (fx - 90.0).hypot(fy - 60.0) < 40.0);
            let neck = fx >= 140.0 + lean * (fy - 100.0).max(0.0);
            if face || neck {
                dist.set(x, y, 100.0);
            }
        }
    }
    Foreground { dist, thr: 50.0 }
}

/// [`menton_corner`] from a pogonion at (`x`, 60), reaching 100 rows, with a flat
/// underside (1 row per column) and the neck's front beyond `neck_slope` rows.
fn corner(fg: &Foreground, x: f64, facing: Facing, neck_slope: f64) -> (PixelPoint, f64) {
    menton_corner(fg, PixelPoint::new(x, 60.0), facing, 100, (1.0, neck_slope)).unwrap()
}

#[test]
fn the_menton_is_the_corner_where_the_chin_turns_under() {
    let fg = chin_plane();
    let (p, depth) = corner(&fg, 50.0, Facing::Left, 2.0);
    // Farthest below the chord from the chin's front to the last column before the
    // neck (139.5, 100): on the arc, where its normal is perpendicular to the chord.
    let (cx, cy) = (89.5f64, 40.0f64);
    let len = cx.hypot(cy);
    let (ex, ey) = (90.0 - 40.0 * cy / len, 60.0 + 40.0 * cx / len);
    assert!(
        (p.x - ex).abs() < 3.0 && (p.y - ey).abs() < 3.0,
        "{p:?} vs ({ex:.1}, {ey:.1})"
    );
    assert!(depth > 5.0, "{depth}");
}

#[test]
fn the_menton_chord_stops_where_the_contour_turns_down_a_receding_neck() {
    // The neck's front recedes a quarter column per row: past the underside each
    // column meets it four rows lower, a contour that would lead the chord down the
    // neck and the corner up onto the chin's front.
    let fg = chin_plane_with_neck(0.25);
    let (p, _) = corner(&fg, 50.0, Facing::Left, 2.0);
    let (q, _) = corner(&chin_plane(), 50.0, Facing::Left, 2.0);
    assert!(p.distance(q) < 2.0, "{p:?} vs upright neck {q:?}");
    // With no limit on the fall the chord follows the neck and the corner moves.
    let (r, _) = corner(&fg, 50.0, Facing::Left, f64::INFINITY);
    assert!(r.distance(q) > 5.0, "{r:?} vs {q:?}");
}

#[test]
fn a_chin_mirrored_for_the_other_facing_gives_the_mirrored_menton() {
    let fg = chin_plane();
    let mut mirrored = Plane::filled(200, 200, 0.0);
    for y in 0..200 {
        for x in 0..200 {
            mirrored.set(199 - x, y, fg.dist.at(x as i64, y as i64));
        }
    }
    let fg2 = Foreground {
        dist: mirrored,
        thr: fg.thr,
    };
    let (a, _) = corner(&fg, 50.0, Facing::Left, 2.0);
    // Column 149 of the mirror is column 50 of the original.
    let (b, _) = corner(&fg2, 149.99, Facing::Right, 2.0);
    assert!(
        (a.x - (200.0 - b.x)).abs() < 1.5 && (a.y - b.y).abs() < 1.5,
        "{a:?} {b:?}"
    );
}
/// A mottle between two colours as in [`disc_on_mottled_backdrop`], its shade at
/// `t` (0..1) of the way between them.
fn mottle_colour(t: f64) -> [f64; 3] {
    let mix = |a: f64, b: f64| a + t * (b - a);
    [mix(60.0, 190.0), mix(90.0, 195.0), mix(60.0, 185.0)]
}

#[test]
fn a_patch_of_the_mottle_a_little_darker_than_the_border_shows_does_not_join_the_head() {
    // The border's cells span shades 0.1 to 0.9; a patch touching the disc's left side
    // is shade 0.0, a tenth of the range darker than any border pixel.
    let img = RgbImage::from_fn(200, 240, |x, y| {
        let (dx, dy) = (x as f64 - 100.0, y as f64 - 150.0);
        if dx.hypot(dy) < 60.0 {
            return image::Rgb([200, 150, 120]);
        }
        let t = if (20..45).contains(&x) && (140..160).contains(&y) {
            0.0
        } else {
            0.1 + 0.8 * f64::from(((x / 8) * 7 + (y / 8) * 13) % 11) / 10.0
        };
        image::Rgb(mottle_colour(t).map(|v| v as u8))
    });
    let cfg = ProfileConfig::default();
    let (o, _, _) = silhouette(&img, BackdropBorder::Whole, &cfg).unwrap();
    let l = o.left[150].unwrap();
    assert!((l - 40.0).abs() < 2.0, "{l}");
    // Without the margin the patch is the head's and the outline juts out to it.
    let tight = ProfileConfig {
        span_margin: 0.0,
        ..cfg
    };
    let (o, _, _) = silhouette(&img, BackdropBorder::Whole, &tight).unwrap();
    let l = o.left[150].unwrap();
    assert!(l < 25.0, "{l}");
}

#[test]
fn a_disc_a_few_levels_off_a_clean_mottles_colours_is_still_segmented() {
    // The mottle's mid shade moved 8 levels across its colour axis (towards red, away
    // from green): as close as some skin tones come to a mottled backdrop.
    let mid = mottle_colour(0.5);
    let disc = [mid[0] + 6.0, mid[1] - 5.0, mid[2]].map(|v| v as u8);
    let img = RgbImage::from_fn(200, 240, |x, y| {
        let (dx, dy) = (x as f64 - 100.0, y as f64 - 150.0);
        if dx.hypot(dy) < 60.0 {
            return image::Rgb(disc);
        }
        let t = f64::from(((x / 8) * 7 + (y / 8) * 13) % 11) / 10.0;
        image::Rgb(mottle_colour(t).map(|v| v as u8))
    });
    let (o, _, _) = silhouette(&img, BackdropBorder::Whole, &ProfileConfig::default()).unwrap();
    let (l, r) = (o.left[150].unwrap(), o.right[150].unwrap());
    assert!((l - 40.0).abs() < 2.0 && (r - 160.0).abs() < 2.0, "{l} {r}");
}

/// One row of a step from 0 to `contrast` at x = `at`, blurred by a Gaussian of
/// `sigma` (the logistic approximation of its integral).
fn blurred_step(n: usize, at: f64, sigma: f64, contrast: f32) -> Vec<f32> {
    (0..n)
        .map(|i| {
            let z = (i as f64 + 0.5 - at) / sigma;
            contrast / (1.0 + (-1.702 * z).exp()) as f32
        })
        .collect()
}

#[test]
fn the_outline_sits_where_the_blurred_step_was_whatever_the_threshold() {
    let row = blurred_step(100, 50.3, 1.5, 80.0);
    for thr in [6.0f32, 12.0, 30.0] {
        let xf = row.iter().position(|v| *v >= thr).unwrap();
        let x = edge_at(&row, xf - 1, xf, 4, 0.5);
        assert!((x - 50.3).abs() < 0.1, "threshold {thr}: {x}");
    }
    // The same edge met from the other side (a right-hand outline).
    let mirrored: Vec<f32> = row.iter().rev().copied().collect();
    let xf = mirrored.iter().rposition(|v| *v >= 6.0).unwrap();
    let x = edge_at(&mirrored, xf + 1, xf, 4, 0.5);
    assert!((x - (100.0 - 50.3)).abs() < 0.1, "{x}");
}
#[test]
fn every_hollow_up_the_dorsum_is_offered_as_a_nasion_the_brow_tests_first() {
    // Nose tip at row 200; a dorsal hump makes a hollow at 170 with a bump at 160 that
    // rises enough to pass the brow test; the true nasion at 100 has the brow at 70.
    let knots = [
        (0.0, 40.0),
        (70.0, 75.0),
        (100.0, 60.0),
        (160.0, 84.0),
        (170.0, 80.0),
        (200.0, 100.0),
        (240.0, 60.0),
    ];
    let o: Vec<Option<f64>> = (0..240)
        .map(|y| {
            let y = f64::from(y);
            let k = knots.windows(2).find(|w| y >= w[0].0 && y <= w[1].0)?;
            let t = (y - k[0].0) / (k[1].0 - k[0].0);
            Some(k[0].1 + t * (k[1].1 - k[0].1))
        })
        .collect();
    let cfg = ProfileConfig::default();
    let hollows = hollows_above_tip(&o, 200, 1.0, o.len(), &cfg);
    let first = brow_tested(&hollows, &o, 200, &cfg).unwrap();
    assert_eq!(first.0, 170);
    let rows: Vec<usize> = nasion_options(&o, 200, 1.0, o.len(), &cfg)
        .iter()
        .map(|n| n.0)
        .collect();
    assert_eq!(rows[0], 170);
    assert!(rows.contains(&100), "{rows:?}");
}
#[test]
fn the_deepest_point_between_two_bumps_is_the_hollow_whatever_its_row() {
    // A nose tip at row 10 (value 30) falling steeply along the columella to a hollow at
    // row 24 (value 2), then the upper lip rising slowly to its bump at row 40 (value 12).
    let o: Vec<Option<f64>> = (0..50)
        .map(|y| {
            let y = f64::from(y);
            Some(if y <= 24.0 {
                30.0 - 2.0 * (y - 10.0).max(0.0)
            } else {
                2.0 + 10.0 * ((y - 24.0) / 16.0).min(1.0)
            })
        })
        .collect();
    assert_eq!(deepest_between(&o, 10, 40), Some((24, 10.0)));
    // No row between lies below both ends: no hollow.
    let rising: Vec<Option<f64>> = (0..50).map(|y| Some(f64::from(y))).collect();
    assert_eq!(deepest_between(&rising, 10, 40), None);
    // The same curve turned inside out: its hollow is a bump.
    let flipped: Vec<Option<f64>> = o.iter().map(|v| v.map(|v| -v)).collect();
    assert_eq!(foremost_between(&flipped, 10, 40), Some((24, 10.0)));
}

#[test]
fn hair_on_a_seventh_of_the_border_does_not_raise_the_backdrops_spread() {
    // 860 backdrop pixels spread evenly over 0..5 levels, 140 of hair 100 levels off:
    // the plain 90% quantile is hair.
    let mut border: Vec<f64> = (0..860).map(|i| f64::from(i) * 5.0 / 860.0).collect();
    border.extend(std::iter::repeat_n(100.0, 140));
    let spread = backdrop_spread(&mut border, 2.0);
    assert!((spread - 4.5).abs() < 0.1, "{spread}");
}

#[test]
fn a_flat_backdrops_spread_stays_zero_with_a_head_on_its_border() {
    let mut border = vec![0.0; 900];
    border.extend(std::iter::repeat_n(80.0, 100));
    assert_eq!(backdrop_spread(&mut border, 2.0), 0.0);
}

#[test]
fn a_grainy_backdrop_keeps_its_whole_spread() {
    // Every pixel backdrop (0..12 levels, median 6): nothing is left out, so the
    // spread is the plain 90% quantile.
    let mut border: Vec<f64> = (0..1000).map(|i| f64::from(i) * 12.0 / 1000.0).collect();
    let spread = backdrop_spread(&mut border, 2.0);
    assert!((spread - 10.8).abs() < 0.05, "{spread}");
}

#[test]
fn a_photo_whose_first_segmentation_loses_the_face_is_read_again_at_the_retry_floor() {
    // The bundled sample's side photo at working size (800 px long side), segmented
    // first with a floor no colour distance reaches, so that no head is found.
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("data/samples/s001/side.png");
    let img = crate::photo::load_photo(&path).unwrap();
    let (small, factor) = crate::detect::working_copy(&img, 800);
    let generic = crate::model::generic::bundled_generic().unwrap();
    let cfg = ProfileConfig {
        min_contrast: 450.0,
        retry_contrast: 6.0,
        ..ProfileConfig::default()
    };
    let d = detect_side(&small, &path, &BTreeMap::new(), None, &generic, &cfg).unwrap();
    let Some(Finding::Seen { position, .. }) =
        d.points.get(&LandmarkId::Midline(Midline::Pronasale))
    else {
        panic!("no pronasale");
    };
    // The truth's nose tip, at working size.
    let truth: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(path.with_file_name("truth.json")).unwrap())
            .unwrap();
    let tip = &truth["points"]["pronasale"]["side"];
    let (tx, ty) = (
        tip["x"].as_f64().unwrap() / factor,
        tip["y"].as_f64().unwrap() / factor,
    );
    assert!(
        (position.x - tx).hypot(position.y - ty) < 4.0,
        "{position:?} vs ({tx:.1}, {ty:.1})"
    );
    // Without the retry there is no head at all.
    let no_retry = ProfileConfig {
        retry_below: 0.0,
        ..cfg
    };
    assert!(detect_side(&small, &path, &BTreeMap::new(), None, &generic, &no_retry).is_err());
}

/// The bundled sample's side photo (facing left) at working size.
fn sample_side() -> (RgbImage, f64) {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("data/samples/s001/side.png");
    let img = crate::photo::load_photo(&path).unwrap();
    crate::detect::working_copy(&img, 800)
}

/// `img` mirrored left to right.
fn mirrored(img: &RgbImage) -> RgbImage {
    image::imageops::flip_horizontal(img)
}

#[test]
fn the_profile_cascade_finds_the_sample_looking_left_and_its_mirror_looking_right() {
    let (img, _) = sample_side();
    let cfg = FacingConfig::default();
    assert_eq!(
        ProfileBoxes::find(&Plane::luma(&img), &cfg)
            .unwrap()
            .best_facing(),
        Some(Facing::Left)
    );
    assert_eq!(
        ProfileBoxes::find(&Plane::luma(&mirrored(&img)), &cfg)
            .unwrap()
            .best_facing(),
        Some(Facing::Right)
    );
}

#[test]
fn a_smooth_bright_band_is_more_skin_like_than_a_dark_striped_one() {
    // One image, skin-grey and smooth left of x = 100, dark strands right of it; the
    // outline's edges at x = 10 (facing left) and x = 190 (facing right).
    let img = RgbImage::from_fn(200, 100, |x, _| {
        if x < 100 {
            image::Rgb([190, 150, 130])
        } else {
            let v = if (x / 2).is_multiple_of(2) { 35 } else { 75 };
            image::Rgb([v, v * 3 / 4, v / 2])
        }
    });
    let luma = Plane::luma(&img);
    let cfg = FacingConfig::default();
    let left = skin_smoothness(&luma, &[Some(10.0); 100], Facing::Left, (10.0, 90.0), &cfg);
    let right = skin_smoothness(
        &luma,
        &[Some(190.0); 100],
        Facing::Right,
        (10.0, 90.0),
        &cfg,
    );
    let (l, r) = (left.unwrap(), right.unwrap());
    assert!(l > 5.0 * r, "skin {l} hair {r}");
    // No outline on the rows: no band, no evidence.
    assert_eq!(
        skin_smoothness(&luma, &[None; 100], Facing::Left, (10.0, 90.0), &cfg),
        None
    );
}

/// The sample's side photo widened to the right, with a hair mass behind its head shaped
/// like the face's own profile (the face from brow to chin, mirrored, reaching a fifth farther),
/// dark and streaked as hair: behind the head the silhouette now shows a bigger "nose" and
/// "lips" than the face does.
fn sample_with_a_profile_shaped_ponytail() -> RgbImage {
    let (img, _) = sample_side();
    let (w, h) = (img.width(), img.height());
    let backdrop = *img.get_pixel(2, 2);
    let near = |p: &image::Rgb<u8>| {
        p.0.iter()
            .zip(backdrop.0)
            .map(|(a, b)| (f64::from(*a) - f64::from(b)).abs())
            .sum::<f64>()
            < 40.0
    };
    let extra = w / 2;
    let mut out = RgbImage::from_pixel(w + extra, h, backdrop);
    image::imageops::replace(&mut out, &img, 0, 0);
    let hair = |x: u32| {
        let v = if (x / 2).is_multiple_of(2) { 30 } else { 60 };
        image::Rgb([v, v * 2 / 3, v / 2])
    };
    // The face's band (working pixels of the 640 x 800 copy): brow to chin, front to the
    // cheek, drawn from `x0` behind the head's back outwards, 1.2 times as large.
    let (fx0, fx1, fy0, fy1) = (60u32, 260u32, 250u32, 640u32);
    let x0 = 560u32;
    for y in fy0..fy1 {
        // The head's back edge on this row, so the mass joins the head.
        let back = (0..w)
            .rev()
            .find(|&x| !near(img.get_pixel(x, y)))
            .unwrap_or(0);
        let mut reach = x0;
        for x in fx0..fx1 {
            if !near(img.get_pixel(x, y)) {
                reach = reach.max(x0 + ((fx1 - x) as f64 * 1.2) as u32);
            }
        }
        for x in back.min(x0)..reach.min(w + extra - 1) {
            out.put_pixel(x, y, hair(x));
        }
    }
    out
}

#[test]
fn a_hair_mass_behind_the_head_shaped_like_a_bigger_profile_loses_to_the_face() {
    let generic = crate::model::generic::bundled_generic().unwrap();
    let path = Path::new("ponytail.png");
    let cfg = ProfileConfig::default();
    // The silhouette alone (no cascade, no skin weight) cannot tell the two apart.
    let shape_only = ProfileConfig {
        facing: FacingConfig {
            cascades: Vec::new(),
            skin_weight: 0.0,
            ..FacingConfig::default()
        },
        ..ProfileConfig::default()
    };
    let img = sample_with_a_profile_shaped_ponytail();
    let width = f64::from(img.width());
    // The photo as drawn and mirrored: the face is found whichever way it looks.
    for (img, facing) in [(mirrored(&img), Facing::Right), (img, Facing::Left)] {
        let d = detect_side(&img, path, &BTreeMap::new(), None, &generic, &cfg).unwrap();
        assert_eq!(d.facing, Some(facing));
        let sure = d.facing_confidence.unwrap();
        assert!(sure > cfg.facing.doubt_share, "{sure}");
        assert!(d.warnings.is_empty(), "{:?}", d.warnings);
        let Some(Finding::Seen { position, .. }) =
            d.points.get(&LandmarkId::Midline(Midline::Pronasale))
        else {
            panic!("no pronasale");
        };
        // The sample's nose tip is near the photo's left, ~x 95 of the 640 px copy.
        let x = match facing {
            Facing::Left => position.x,
            Facing::Right => width - position.x,
        };
        assert!(x < 150.0, "{position:?}");
        let blind = detect_side(&img, path, &BTreeMap::new(), None, &generic, &shape_only).unwrap();
        let unsure = blind.facing_confidence.unwrap();
        assert!(unsure < cfg.facing.doubt_share, "{unsure}");
        assert!(blind
            .warnings
            .iter()
            .any(|w| w.contains("facing uncertain")));
    }
}

/// A bundled real side photo (`tests/data/realdev`) read with `manual` points, and its
/// hand-placed reference point `id` (the `entry`-th image of side-reference.json).
fn real_side_read(
    file: &str,
    entry: usize,
    manual: &[&str],
) -> (ViewDetection, impl Fn(&str) -> PixelPoint) {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/realdev");
    let path = dir.join(file);
    let img = crate::photo::load_photo(&path).unwrap();
    let generic = crate::model::generic::bundled_generic().unwrap();
    let cfg = crate::detect::DetectConfig::default();
    let reference: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("side-reference.json")).unwrap())
            .unwrap();
    let points = reference["images"][entry]["points"].clone();
    let at = move |id: &str| {
        PixelPoint::new(
            points[id][0].as_f64().unwrap(),
            points[id][1].as_f64().unwrap(),
        )
    };
    let manual: BTreeMap<LandmarkId, PixelPoint> = manual
        .iter()
        .map(|id| (LandmarkId::parse(id).unwrap(), at(id)))
        .collect();
    let d = crate::detect::detect_side_photo(&img, &path, &manual, None, &generic, &cfg).unwrap();
    (d, at)
}

#[test]
fn the_real_ponytailed_profile_is_read_facing_left_with_its_nose_on_the_nose() {
    // Within 10 px of the hand-placed tip (the reference points' box is ~160 px).
    real_read_near(
        "S001-08-t10_02-side.jpg",
        0,
        Facing::Left,
        "pronasale",
        10.0,
    );
}

#[test]
fn a_grout_line_of_the_cinder_block_wall_is_not_taken_for_the_nose() {
    // The wall's grout line meets the face under the brow and stood 18 px out of the
    // outline for five rows, the most prominent bump of the profile.
    real_read_near(
        "S045-01-t10_02-oblique.jpg",
        1,
        Facing::Left,
        "pronasale",
        10.0,
    );
}

#[test]
fn a_real_profile_without_a_hollow_above_its_nose_is_read_where_its_box_puts_the_nasion() {
    // The nose tip is 4 px from the photo's edge and the forehead slopes straight back
    // from the nose's root: the outline has no nasion hollow.
    real_read_near(
        "S001-08-t10_03-side.jpg",
        2,
        Facing::Right,
        "pronasale",
        12.0,
    );
}

#[test]
fn a_subnasale_the_chain_left_to_the_prior_goes_to_the_hollow_under_the_nose() {
    // The upper lip shows no bump of its own on this profile, so the subnasale is left to
    // the prior, whose row lay on the columella's underside 19 px from the reference.
    real_read_near(
        "S001-08-t10_03-side.jpg",
        2,
        Facing::Right,
        "subnasale",
        12.0,
    );
}

#[test]
fn the_real_profiles_midline_keeps_its_order_from_the_nose_down() {
    // The subnasale, filled into the hollow under the nose, lay below the upper lip the
    // prior had placed.
    let (d, _) = real_side_read("S001-08-t10_02-side.jpg", 0, &[]);
    // Pronasale to pogonion.
    let rows: Vec<f64> = Midline::ALL[2..8]
        .iter()
        .map(|m| midline_of(&d, *m).y)
        .collect();
    assert!(rows.windows(2).all(|w| w[0] < w[1]), "{rows:?}");
}

#[test]
fn a_real_profile_with_glasses_is_read_facing_the_way_its_nose_points() {
    // The lens stands ahead of the nose just above it, so the outline offers no hollow
    // between nose and brow on the face's side. The lens's front still takes the nose
    // tip's place, about 24 px above it (the box is ~260 px high): a guard against the
    // wrong facing, not yet a nose on the nose.
    real_read_near(
        "S027-01-t10_03-side.jpg",
        3,
        Facing::Right,
        "pronasale",
        30.0,
    );
}

#[test]
fn a_manual_eye_corner_on_the_real_oblique_profile_keeps_the_nose_on_the_nose() {
    // The operator placed the eye corner, which lies below the chain misread on the brow:
    // the fit through it must not turn that chain on its side.
    let (d, at) = real_side_read("S045-01-t10_02-oblique.jpg", 1, &["left.exocanthion"]);
    assert_eq!(d.facing, Some(Facing::Left));
    let (nose, tip) = (nose_of(&d), at("pronasale"));
    // Within 10 px of the hand-placed tip (the reference points' box is ~230 px high).
    assert!(
        (nose.x - tip.x).hypot(nose.y - tip.y) < 10.0,
        "{nose:?} vs {tip:?}"
    );
}

/// The bundled real profile cropped to the face (half its height above the reference
/// points, a third below, the nose a few pixels from the photo's edge), and its reference
/// nose tip in the crop's pixels. The whole border is mostly head, so no whole-border
/// segmentation finds one; only the backdrop ahead of the face is left to read.
fn tight_real_profile() -> (RgbImage, PixelPoint) {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/realdev");
    let full = crate::photo::load_photo(&dir.join("S001-08-t10_02-side.jpg")).unwrap();
    let reference: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("side-reference.json")).unwrap())
            .unwrap();
    let points = reference["images"][0]["points"].as_object().unwrap();
    let at = |axis: usize| points.values().map(move |p| p[axis].as_f64().unwrap());
    let (x0, y0) = (
        at(0).fold(f64::MAX, f64::min),
        at(1).fold(f64::MAX, f64::min),
    );
    let y1 = at(1).fold(f64::MIN, f64::max);
    let span = y1 - y0;
    let (left, top) = ((x0 - 0.15 * span).max(0.0), (y0 - 0.5 * span).max(0.0));
    let w = (x0 + 0.9 * span - left) as u32;
    let h = (y1 + 0.3 * span - top) as u32;
    let img = image::imageops::crop_imm(&full, left as u32, top as u32, w, h).to_image();
    let tip = &points["pronasale"];
    let tip = PixelPoint::new(
        tip[0].as_f64().unwrap() - left.floor(),
        tip[1].as_f64().unwrap() - top.floor(),
    );
    (img, tip)
}

/// Reads the real profile `file` (entry `entry` of its reference) without manual points
/// and asserts it faces `facing` with its point `id` within `px` of the reference.
fn real_read_near(file: &str, entry: usize, facing: Facing, id: &str, px: f64) {
    let (d, at) = real_side_read(file, entry, &[]);
    assert_eq!(d.facing, Some(facing), "{file}");
    let Some(Finding::Seen { position: p, .. }) = d.points.get(&LandmarkId::parse(id).unwrap())
    else {
        panic!("{file}: no {id}");
    };
    let truth = at(id);
    assert!(
        (p.x - truth.x).hypot(p.y - truth.y) < px,
        "{file}: {id} at {p:?}, reference {truth:?}"
    );
}

fn nose_of(d: &ViewDetection) -> PixelPoint {
    midline_of(d, Midline::Pronasale)
}

fn midline_of(d: &ViewDetection, m: Midline) -> PixelPoint {
    let Some(Finding::Seen { position, .. }) = d.points.get(&LandmarkId::Midline(m)) else {
        panic!("no {m:?}");
    };
    *position
}

/// The tight crop read with `cfg`.
fn read_tight(img: &RgbImage, cfg: &ProfileConfig) -> crate::error::Result<ViewDetection> {
    let generic = crate::model::generic::bundled_generic().unwrap();
    detect_side(
        img,
        Path::new("tight.png"),
        &BTreeMap::new(),
        None,
        &generic,
        cfg,
    )
}

/// Asserts the reading's nose tip lies within 6 px of `tip`.
fn assert_nose_near(d: &ViewDetection, tip: PixelPoint) {
    let nose = nose_of(d);
    assert!(
        (nose.x - tip.x).hypot(nose.y - tip.y) < 6.0,
        "{nose:?} vs {tip:?}"
    );
}

#[test]
fn a_head_filling_the_frame_is_read_with_its_nose_on_the_nose() {
    let (img, tip) = tight_real_profile();
    let d = read_tight(&img, &ProfileConfig::default()).unwrap();
    assert_eq!(d.facing, Some(Facing::Left));
    assert_nose_near(&d, tip);
}

#[test]
fn when_no_reading_is_kept_the_best_weak_one_is_taken_with_a_warning() {
    // No reading can reach a bar of one, so only the last resort can give one.
    let (img, tip) = tight_real_profile();
    let cfg = ProfileConfig {
        retry_below: 1.0,
        ..ProfileConfig::default()
    };
    let d = read_tight(&img, &cfg).unwrap();
    assert!(
        d.warnings.iter().any(|w| w.contains("fills the frame")),
        "{:?}",
        d.warnings
    );
    assert_nose_near(&d, tip);
    let never = ProfileConfig {
        last_resort_above: 1.0,
        ..cfg
    };
    assert!(read_tight(&img, &never).is_err());
}

#[test]
fn the_face_axis_runs_to_the_chins_front_not_to_a_more_anterior_upper_lip() {
    // Nasion at row 0 (x 0), the nose tip at row 50, an upper lip 10 px out at row 90 and
    // the chin's front 5 px out at row 130, both in the chin window (rows 85 to 150).
    let o: Vec<Option<f64>> = (0..160)
        .map(|y| {
            let y = y as f64;
            let lip = 10.0 * (-0.5 * ((y - 90.0) / 5.0).powi(2)).exp();
            let chin = 5.0 * (-0.5 * ((y - 130.0) / 8.0).powi(2)).exp();
            Some(lip.max(chin))
        })
        .collect();
    let cfg = ProfileConfig::default();
    let by_front = super::curve::detrended(&o, 0, 50, Some(130), &cfg);
    assert!(by_front[130].unwrap().abs() < 1e-9, "{:?}", by_front[130]);
    // Without the front, the upper lip is taken for the chin.
    let by_max = super::curve::detrended(&o, 0, 50, None, &cfg);
    assert!(by_max[90].unwrap().abs() < 1e-9, "{:?}", by_max[90]);
}

#[test]
fn a_profile_box_outweighs_the_nose_in_the_lower_faces_scale() {
    let prior = side_prior();
    let cfg = ProfileConfig::default();
    let nose = LowerScale::of_nose(30.0, &cfg);
    let by_box = super::chain::nose_of_box(200.0, &prior, &cfg).unwrap();
    let both = nose.with_box(200.0, &prior, &cfg);
    // Between the two, nearer the box's (the narrower spread), and surer than either.
    assert!(
        both.unit > 30.0 && both.unit < by_box,
        "{both:?} vs {by_box}"
    );
    assert!((both.unit.ln() - by_box.ln()).abs() < (both.unit.ln() - 30f64.ln()).abs());
    assert!(both.sigma < cfg.facing.box_scale_sigma && both.sigma < nose.sigma);
}
