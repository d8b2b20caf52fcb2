//! Tests of the appearance draw, the colours, the noise, the backdrops and the painter.

use super::colour::to_byte;
use super::*;
use crate::geometry::Side;
use crate::landmarks::scheme::{LandmarkId, Lateral, Midline};
use crate::model::generic::bundled_generic;
use image::{Rgb, RgbImage};

#[test]
fn the_painted_spans_hold_every_texel_a_render_or_the_skirt_reads() {
    let generic = bundled_generic().unwrap();
    for size in [64, 512] {
        let plan = TexturePlan::new(&generic, size);
        let n = size as i64;
        let inside = |x: i64, y: i64| {
            let (lo, hi) = plan.spans[y.clamp(0, n - 1) as usize];
            (lo as i64..hi as i64).contains(&x.clamp(0, n - 1))
        };
        let mut checked = 0;
        for t in &generic.triangles {
            let c = t.map(|i| generic.uvs[i as usize]);
            // Points over the triangle (corners, edges, inside) and the bilinear taps
            // either side of each, and the skirt's colour box round each corner.
            for (a, b) in [
                (0.0, 0.0),
                (1.0, 0.0),
                (0.0, 1.0),
                (0.5, 0.5),
                (0.2, 0.3),
                (0.5, 0.0),
            ] {
                let uv =
                    [0, 1].map(|k| c[0][k] + a * (c[1][k] - c[0][k]) + b * (c[2][k] - c[0][k]));
                let (x, y) = (uv[0] * n as f64 - 0.5, uv[1] * n as f64 - 0.5);
                let (x0, y0) = (x.floor() as i64, y.floor() as i64);
                for (dx, dy) in [(0, 0), (1, 0), (0, 1), (1, 1)] {
                    assert!(inside(x0 + dx, y0 + dy), "size {size} uv {uv:?}");
                    checked += 1;
                }
            }
            for corner in c {
                let (cx, cy) = (
                    (corner[0] * n as f64).floor() as i64,
                    (corner[1] * n as f64).floor() as i64,
                );
                let r = super::super::head::EDGE_COLOUR_RADIUS;
                for y in cy - r..=cy + r {
                    for x in cx - r..=cx + r {
                        assert!(inside(x, y), "size {size} box at {corner:?}");
                    }
                }
            }
        }
        assert!(checked > 1000);
        // And it is worth having: a good part of the atlas is never painted.
        let painted: usize = plan.spans.iter().map(|(lo, hi)| hi - lo).sum();
        assert!(painted < (size * size) as usize * 3 / 4, "{painted}");
    }
}

#[test]
fn lab_white_and_black_convert_to_srgb_white_and_black() {
    assert_eq!(lab_to_srgb([100.0, 0.0, 0.0]), [255, 255, 255]);
    assert_eq!(lab_to_srgb([0.0, 0.0, 0.0]), [0, 0, 0]);
    // A mid skin tone is reddish: R > G > B.
    let [r, g, b] = lab_to_srgb([59.0, 12.0, 20.0]);
    assert!(r > g && g > b, "{r} {g} {b}");
}

#[test]
fn the_skin_ramp_runs_from_light_to_dark() {
    let light = lab_to_srgb(ramp(0.0));
    let dark = lab_to_srgb(ramp(1.0));
    assert!(light[0] > 200 && dark[0] < 110, "{light:?} {dark:?}");
}

#[test]
fn the_texture_has_dark_brows_and_red_lips_where_the_landmarks_are() {
    let g = bundled_generic().unwrap();
    let mut rng = Rng::from_seed(5);
    let mut look = Appearance::sample(&mut rng, &AppearanceRanges::default());
    look.has_hair = false;
    look.skin = [200, 150, 120];
    look.lips = [170, 80, 80];
    look.hair = [30, 25, 20];
    look.brow_density = 0.9;
    let size = 512;
    let tex = face_texture(&g, &look, size);
    let at = |id: LandmarkId, dv: f64| {
        let [u, v] = g.uvs[g.landmark_vertex(id)];
        let p = tex.get_pixel(
            (u * f64::from(size)) as u32,
            ((v + dv) * f64::from(size)) as u32,
        );
        p.0
    };
    // Just below the brow peak's upper edge: brow colour.
    let brow = at(LandmarkId::Lateral(Side::Left, Lateral::BrowPeak), 0.006);
    assert!(brow[0] < 90, "{brow:?}");
    // Between labrale superius and stomion: lip colour, redder than skin.
    let lip = at(LandmarkId::Midline(Midline::LabraleSuperius), 0.012);
    assert!(lip[0] > lip[1] + 50, "{lip:?}");
    // The forehead between the brows and the top: plain skin.
    let forehead = at(LandmarkId::Midline(Midline::Glabella), -0.06);
    assert!((i32::from(forehead[0]) - 200).abs() < 25, "{forehead:?}");
}

fn haired(cut: HairCut) -> Appearance {
    let mut rng = Rng::from_seed(9);
    let mut look = Appearance::sample(&mut rng, &AppearanceRanges::default());
    look.has_hair = true;
    look.hair_cut = cut;
    look.fringe_above_brow_mm = None;
    look.skin = [200, 200, 200];
    look.hair = [40, 40, 40];
    look
}

/// Points over the crown and the back of the head, generic frame (mm).
fn head_points() -> Vec<nalgebra::Vector3<f64>> {
    (0..60)
        .map(|k| {
            let a = f64::from(k) * 0.1;
            nalgebra::Vector3::new(
                60.0 * a.cos(),
                60.0 + 20.0 * (3.0 * a).sin(),
                -40.0 * a.sin(),
            )
        })
        .collect()
}

#[test]
fn full_hair_varies_in_colour_and_volume_over_the_head() {
    let look = haired(HairCut::Full);
    let pts = head_points();
    let grey: Vec<u8> = pts.iter().map(|p| look.hair_colour_at(p)[0]).collect();
    let (lo, hi) = (grey.iter().min().unwrap(), grey.iter().max().unwrap());
    assert!(hi - lo >= 8, "hair from {lo} to {hi}");
    let vol: Vec<f64> = pts.iter().map(|p| look.hair_volume_at(p)).collect();
    let lo = vol.iter().cloned().fold(f64::MAX, f64::min);
    let hi = vol.iter().cloned().fold(f64::MIN, f64::max);
    assert!(hi - lo > 0.3 && lo > 0.3, "volume from {lo} to {hi}");
}

#[test]
fn cropped_hair_shows_the_skin_through_and_lies_close() {
    let full = haired(HairCut::Full);
    let cropped = haired(HairCut::Cropped);
    for p in head_points() {
        let c = cropped.hair_colour_at(&p)[0];
        assert!(c > 80 && c < 140, "{c}");
        assert!(cropped.hair_volume_at(&p) < full.hair_volume_at(&p));
    }
    // No fringe on cropped hair, whatever the draw.
    let mut rng = Rng::from_seed(3);
    let ranges = AppearanceRanges {
        cropped_probability: 1.0,
        fringe_probability: 1.0,
        hair_probability: 1.0,
        ..AppearanceRanges::default()
    };
    let look = Appearance::sample(&mut rng, &ranges);
    assert_eq!(look.hair_cut, HairCut::Cropped);
    assert_eq!(look.fringe_above_brow_mm, None);
}

#[test]
fn the_sideburn_edge_is_ragged_not_a_straight_cut() {
    let g = bundled_generic().unwrap();
    let plan = TexturePlan::new(&g, 256);
    let look = haired(HairCut::Full);
    let tex = plan.paint(&look);
    // Texels on the sideburn's smooth outline: a straight soft edge would paint them
    // all half way (neither skin nor hair); the ragged one leaves some skin and covers
    // some with hair.
    let on_edge: Vec<u8> = plan
        .texels
        .iter()
        .zip(tex.pixels())
        .filter(|(t, _)| t.sideburn.abs() < 0.5)
        .map(|(_, p)| p.0[0])
        .collect();
    assert!(on_edge.len() > 50, "{}", on_edge.len());
    let share = |f: &dyn Fn(u8) -> bool| {
        on_edge.iter().filter(|&&v| f(v)).count() as f64 / on_edge.len() as f64
    };
    let skin = share(&|v| v > 170);
    let hair = share(&|v| v < 110);
    assert!(skin > 0.1 && hair > 0.1, "skin {skin} hair {hair}");
}

#[test]
fn backdrops_are_deterministic_and_gradients_span_their_colours() {
    let b = Backdrop::Gradient {
        from: [0, 0, 0],
        to: [200, 100, 50],
        angle_deg: 90.0,
    };
    let img = backdrop_image(&b, 20, 100);
    assert!(img.get_pixel(10, 0).0[0] < 5);
    assert!(img.get_pixel(10, 99).0[0] > 195);
    let n = Backdrop::Noise {
        from: [0, 0, 0],
        to: [255, 255, 255],
        cell_px: 10.0,
        seed: 3,
    };
    assert_eq!(backdrop_image(&n, 50, 50), backdrop_image(&n, 50, 50));
}

#[test]
fn painting_into_used_memory_gives_what_fresh_memory_gives() {
    let generic = bundled_generic().unwrap();
    let plan = TexturePlan::new(&generic, 64);
    let mut rng = Rng::from_seed(4);
    let look = Appearance::sample(&mut rng, &AppearanceRanges::hard());
    // Too long, too short and of the right length, all full of another picture.
    for len in [64 * 64 * 3 + 99, 10, 64 * 64 * 3] {
        assert_eq!(plan.paint_into(&look, vec![77; len]), plan.paint(&look));
    }
    let backdrops = [
        Backdrop::Plain { colour: [1, 2, 3] },
        Backdrop::Gradient {
            from: [0, 0, 0],
            to: [200, 100, 50],
            angle_deg: 30.0,
        },
        Backdrop::Noise {
            from: [0, 9, 0],
            to: [255, 255, 255],
            cell_px: 7.0,
            seed: 5,
        },
    ];
    for b in &backdrops {
        for len in [0, 5, 31 * 17 * 3, 5000] {
            let fresh = backdrop_image(b, 31, 17);
            assert_eq!(backdrop_image_into(b, 31, 17, vec![200; len]), fresh);
        }
    }
    // The row-by-row fill matches a pixel-by-pixel construction.
    let n = backdrops[2];
    let by_pixel = RgbImage::from_fn(31, 17, |x, y| {
        let Backdrop::Noise { cell_px, seed, .. } = n else {
            unreachable!()
        };
        let (u, v) = (f64::from(x) / cell_px, f64::from(y) / cell_px);
        let t = 0.75 * value_noise(seed, u, v) + 0.25 * value_noise(seed ^ 1, 4.0 * u, 4.0 * v);
        Rgb([0, 1, 2].map(|k| {
            let (a, b) = (f64::from([0u8, 9, 0][k]), 255.0);
            to_byte(a + t * (b - a))
        }))
    });
    assert_eq!(backdrop_image(&n, 31, 17), by_pixel);
}

/// The HSL lightness of every colour in `b`.
fn lightnesses(b: &Backdrop) -> Vec<f64> {
    let colours = match *b {
        Backdrop::Plain { colour } => vec![colour],
        Backdrop::Gradient { from, to, .. } | Backdrop::Noise { from, to, .. } => {
            vec![from, to]
        }
    };
    colours
        .iter()
        .map(|c| {
            let max = c.iter().copied().max().map_or(0.0, f64::from);
            let min = c.iter().copied().min().map_or(0.0, f64::from);
            (max + min) / 2.0 / 255.0
        })
        .collect()
}

#[test]
fn clean_backdrops_are_light_and_hard_ones_run_from_dark_to_light() {
    // A byte's rounding moves the lightness by at most half a level.
    let slack = 1.0 / 255.0;
    let mut rng = Rng::from_seed(4);
    let clean = AppearanceRanges::default();
    let hard = AppearanceRanges::hard();
    let (mut clean_l, mut hard_l) = (Vec::new(), Vec::new());
    for _ in 0..100 {
        for b in Appearance::sample(&mut rng, &clean).backdrops.iter() {
            clean_l.extend(lightnesses(b));
        }
        for b in Appearance::sample(&mut rng, &hard).backdrops.iter() {
            hard_l.extend(lightnesses(b));
        }
    }
    let [lo, hi] = CLEAN_BACKDROP_LIGHTNESS;
    assert!(clean_l.iter().all(|&l| l >= lo - slack && l <= hi + slack));
    assert!(hard_l.iter().any(|&l| l < 0.3), "no dark hard backdrop");
    assert!(hard_l.iter().any(|&l| l > 0.8), "no light hard backdrop");
}
