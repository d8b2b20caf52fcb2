//! Tests of the rasterizer: coverage and projection rules, depth order, perspective
//! correctness, culling, determinism over bands, the two shading paths, lighting.

use super::round::{ceil_fast, ceil_to_int, floor_fast, floor_to_int};
use super::setup::{edge_bounds, row_span, EdgeBound, SPAN_MARGIN};
use super::*;
use crate::geometry::{ModelPoint, PixelPoint};
use crate::render::camera::{Orientation, Projection};
use crate::render::shapes::{plane, uv_sphere};

const WHITE: [u8; 3] = [255, 255, 255];
const RED: [u8; 3] = [255, 0, 0];
const BLUE: [u8; 3] = [0, 0, 255];

fn exact(supersample: u32) -> RenderSettings {
    RenderSettings {
        supersample,
        background: Background::Colour([0, 0, 0]),
        ..RenderSettings::default()
    }
}

fn flat<'a>(shape: &'a crate::render::shapes::Shape, colour: [u8; 3]) -> Mesh<'a> {
    Mesh {
        positions: &shape.positions,
        triangles: &shape.triangles,
        material: Material::Flat(colour),
        shading: Shading::Unlit,
    }
}

fn oblique_cameras() -> Vec<Camera> {
    let o = Orientation::new(27.0, -11.0, 6.0);
    let t = ModelPoint::new(1.0, 2.0, 3.0);
    let c = PixelPoint::new(40.3, 37.8);
    vec![
        Camera::new(80, 70, o, t, c, Projection::Orthographic { scale: 1.7 }),
        Camera::new(
            80,
            70,
            o,
            t,
            c,
            Projection::Perspective {
                focal: 120.0,
                distance: 90.0,
            },
        ),
    ]
}

#[test]
fn a_pixel_is_filled_exactly_when_its_centre_projects_inside_the_triangle() {
    let positions = vec![
        Vector3::new(-15.0, -10.0, 4.0),
        Vector3::new(14.0, -6.0, -9.0),
        Vector3::new(2.0, 17.0, 6.0),
    ];
    let triangles = vec![[0, 1, 2]];
    let mesh = Mesh {
        positions: &positions,
        triangles: &triangles,
        material: Material::Flat(WHITE),
        shading: Shading::Unlit,
    };
    for cam in oblique_cameras() {
        let frame = render(&[mesh], &cam, &exact(1)).unwrap();
        let q = positions
            .iter()
            .map(|p| cam.project(p).pixel)
            .collect::<Vec<_>>();
        let mut filled = 0;
        for (x, y, px) in frame.color.enumerate_pixels() {
            let (cx, cy) = (f64::from(x) + 0.5, f64::from(y) + 0.5);
            // Signed distances (px) of the centre to the three edges, positive inside.
            let side = |a: PixelPoint, b: PixelPoint| {
                let cross = (b.x - a.x) * (cy - a.y) - (b.y - a.y) * (cx - a.x);
                cross / a.distance(b)
            };
            let d = [side(q[0], q[1]), side(q[1], q[2]), side(q[2], q[0])];
            let orientation = if d.iter().sum::<f64>() < 0.0 {
                -1.0
            } else {
                1.0
            };
            let inside = d
                .iter()
                .map(|x| x * orientation)
                .fold(f64::INFINITY, f64::min);
            if inside > 1e-6 {
                assert_eq!(px.0, WHITE, "{x} {y} inside by {inside}");
                filled += 1;
            } else if inside < -1e-6 {
                assert_eq!(px.0, [0, 0, 0], "{x} {y} outside by {inside}");
            }
        }
        assert!(filled > 100, "{filled}");
    }
}

#[test]
fn a_vertex_projected_by_project_lands_on_the_pixel_the_rasterizer_fills_for_it() {
    // A fine grid whose one marked vertex is red and all others black: the reddest pixel
    // is the one whose centre is nearest the vertex, i.e. the pixel containing it.
    let grid = plane([-20.0, 20.0], [-20.0, 20.0], 5.0, 10, 10);
    for cam in oblique_cameras() {
        // An interior vertex well inside its pixel, so that "nearest centre" is unique.
        let away = |x: f64| (0.2..0.8).contains(&x.fract());
        let marked = (0..grid.positions.len())
            .filter(|i| (1..10).contains(&(i % 11)) && (1..10).contains(&(i / 11)))
            .find(|&i| {
                let q = cam.project(&grid.positions[i]).pixel;
                away(q.x) && away(q.y)
            })
            .unwrap();
        let mut colours = vec![[0u8; 3]; grid.positions.len()];
        colours[marked] = RED;
        let mesh = Mesh {
            positions: &grid.positions,
            triangles: &grid.triangles,
            material: Material::VertexColours(&colours),
            shading: Shading::Unlit,
        };
        let frame = render(&[mesh], &cam, &exact(1)).unwrap();
        let q = cam.project(&grid.positions[marked]).pixel;
        let (best, _) = frame
            .color
            .enumerate_pixels()
            .map(|(x, y, p)| ((x, y), p.0[0]))
            .max_by_key(|&(_, r)| r)
            .unwrap();
        assert_eq!(best, (q.x.floor() as u32, q.y.floor() as u32), "{q:?}");
    }
}

#[test]
fn the_near_triangle_hides_the_far_one_whatever_the_drawing_order() {
    let near = plane([-10.0, 10.0], [-10.0, 10.0], 10.0, 1, 1);
    let far = plane([-20.0, 20.0], [-20.0, 20.0], 0.0, 1, 1);
    let cam = Camera::front(60, 60, 1.0, PixelPoint::new(30.0, 30.0));
    for order in [
        [flat(&near, RED), flat(&far, BLUE)],
        [flat(&far, BLUE), flat(&near, RED)],
    ] {
        let frame = render(&order, &cam, &exact(2)).unwrap();
        assert_eq!(frame.color.get_pixel(30, 30).0, RED);
        assert_eq!(frame.color.get_pixel(15, 30).0, BLUE);
        assert_eq!(frame.color.get_pixel(2, 2).0, [0, 0, 0]);
        assert!((frame.depth_at(30, 30) + 10.0).abs() < 1e-9);
        assert!(frame.depth_at(15, 30).abs() < 1e-9);
        assert_eq!(frame.depth_at(2, 2), f64::INFINITY);
    }
}

#[test]
fn a_perspective_depth_is_the_perspective_correct_depth_of_the_surface() {
    // A tilted plane under the oblique perspective camera: every filled pixel's depth
    // (from the stepped inverse depth) is the general path's depth at its centre.
    let mut shape = plane([-12.0, 12.0], [-10.0, 10.0], 0.0, 3, 2);
    for p in &mut shape.positions {
        p.z = 0.6 * p.x - 0.4 * p.y;
    }
    let cam = &oblique_cameras()[1];
    let frame = render(&[flat(&shape, WHITE)], cam, &exact(1)).unwrap();
    let screen: Vec<[f64; 4]> = shape
        .positions
        .iter()
        .map(|p| {
            let q = cam.project(p);
            [q.pixel.x, q.pixel.y, q.depth, q.depth]
        })
        .collect();
    let mut filled = 0;
    for row in 0..cam.height {
        for col in 0..cam.width {
            let got = frame.depth_at(col, row);
            if got == f64::INFINITY {
                continue;
            }
            filled += 1;
            let (px, py) = (f64::from(col) + 0.5, f64::from(row) + 0.5);
            let want = shape
                .triangles
                .iter()
                .filter_map(|t| Setup::new(t.map(|i| screen[i as usize])))
                .map(|s| (s.barycentrics(px, py), s))
                .filter(|(b, _)| b.iter().all(|&w| w >= -1e-9))
                .map(|(b, s)| s.depth(s.perspective(b)))
                .fold(f64::INFINITY, f64::min);
            assert!(
                (got - want).abs() < 1e-9 * want.abs().max(1.0),
                "pixel ({col}, {row}): depth {got}, the surface is at {want}"
            );
        }
    }
    assert!(filled > 300, "only {filled} pixels filled");
}

#[test]
fn under_perspective_the_near_surface_hides_the_far_one_whatever_the_order() {
    // Two tilted planes a millimetre apart, the far one the smaller so that none of it
    // lies outside the near one's silhouette: the inverse-depth test keeps the near.
    let cam = &oblique_cameras()[1];
    // +1 or -1: the side of z = 0 the camera sees the planes from.
    let toward = -cam.view_direction().z.signum();
    let tilted = |offset: f64, half: f64| {
        let mut shape = plane([-half, half], [-half, half], 0.0, 4, 4);
        for p in &mut shape.positions {
            p.z = 0.3 * p.x + 0.2 * p.y + toward * offset;
        }
        shape
    };
    let (front, back) = (tilted(1.0, 12.0), tilted(0.0, 6.0));
    let mut seen = Vec::new();
    for order in [
        [flat(&front, RED), flat(&back, BLUE)],
        [flat(&back, BLUE), flat(&front, RED)],
    ] {
        let frame = render(&order, cam, &exact(1)).unwrap();
        let mut red = 0;
        for px in frame.color.pixels() {
            assert_ne!(px.0, BLUE, "the far plane showed through");
            red += usize::from(px.0 == RED);
        }
        seen.push((red, frame.depth));
    }
    assert!(
        seen[0].0 > 300,
        "only {} pixels of the near plane",
        seen[0].0
    );
    assert_eq!(seen[0], seen[1]);
}

/// Width in pixels of the non-black run along row `row`.
fn run_width(frame: &Frame, row: u32) -> u32 {
    (0..frame.color.width())
        .filter(|&x| frame.color.get_pixel(x, row).0 != [0, 0, 0])
        .count() as u32
}

#[test]
fn rendering_into_a_used_frame_gives_the_fresh_render() {
    let ball = uv_sphere(Vector3::new(0.0, 0.0, 0.0), 20.0, 12, 16);
    let wall = plane([-30.0, 30.0], [-30.0, 30.0], -5.0, 2, 2);
    let cam = Camera::front(70, 50, 1.0, PixelPoint::new(35.0, 25.0));
    let scene = [flat(&ball, RED), flat(&wall, BLUE)];
    let fresh = render(&scene, &cam, &exact(1)).unwrap();
    // A used frame of the same size (other pixels) and one of another size.
    let other = Camera::front(70, 50, 2.0, PixelPoint::new(10.0, 10.0));
    let same_size = render(&[flat(&wall, WHITE)], &other, &exact(1)).unwrap();
    let bigger = render(
        &scene,
        &Camera::front(90, 90, 1.0, PixelPoint::default()),
        &exact(1),
    )
    .unwrap();
    for used in [same_size, bigger, Frame::empty()] {
        let again = render_reusing(&scene, &cam, &exact(1), used).unwrap();
        assert_eq!(again.color, fresh.color);
        assert!(again
            .depth
            .iter()
            .zip(&fresh.depth)
            .all(|(a, b)| a.to_bits() == b.to_bits()));
        assert_eq!(again.depth.len(), fresh.depth.len());
    }
}

#[test]
fn renders_on_one_thread_do_not_see_each_others_set_ups() {
    // The set-up buffers are kept per thread between renders: scenes of more, fewer and
    // differently sized meshes in turn still render as they do alone.
    let ball = uv_sphere(Vector3::new(0.0, 0.0, 0.0), 20.0, 12, 16);
    let fine = uv_sphere(Vector3::new(4.0, -3.0, 10.0), 9.0, 30, 40);
    let wall = plane([-30.0, 30.0], [-30.0, 30.0], -5.0, 2, 2);
    let cam = Camera::front(70, 50, 1.0, PixelPoint::new(35.0, 25.0));
    let scenes = [
        vec![flat(&ball, RED), flat(&wall, BLUE)],
        vec![flat(&fine, WHITE)],
        vec![flat(&wall, BLUE), flat(&fine, RED), flat(&ball, WHITE)],
    ];
    let alone: Vec<Frame> = scenes
        .iter()
        .map(|scene| {
            std::thread::scope(|t| {
                t.spawn(|| render(scene, &cam, &exact(1)).unwrap())
                    .join()
                    .unwrap()
            })
        })
        .collect();
    for round in 0..2 {
        for (scene, want) in scenes.iter().zip(&alone).rev() {
            let got = render(scene, &cam, &exact(1)).unwrap();
            assert_eq!(&got, want, "round {round}");
        }
    }
}

#[test]
fn perspective_shrinks_the_far_square_and_orthographic_does_not() {
    let near = plane([-10.0, 10.0], [-10.0, 10.0], 10.0, 1, 1);
    let far = plane([-10.0, 10.0], [-10.0, 10.0], -10.0, 1, 1);
    let (f, d) = (400.0, 100.0);
    let persp = Camera::new(
        200,
        200,
        Orientation::default(),
        ModelPoint::default(),
        PixelPoint::new(100.0, 100.0),
        Projection::Perspective {
            focal: f,
            distance: d,
        },
    );
    let ortho = Camera::front(200, 200, f / d, PixelPoint::new(100.0, 100.0));
    let w = |shape, cam: &Camera| {
        run_width(&render(&[flat(shape, WHITE)], cam, &exact(1)).unwrap(), 100)
    };
    // Pixel centres k + 0.5 within half the projected width of the image centre.
    let centres = |half: f64| {
        (0..200u32)
            .filter(|&k| (f64::from(k) + 0.5 - 100.0).abs() <= half)
            .count() as u32
    };
    assert_eq!(w(&near, &persp), centres(f * 10.0 / (d - 10.0)));
    assert_eq!(w(&far, &persp), centres(f * 10.0 / (d + 10.0)));
    assert!(w(&near, &persp) > w(&far, &persp) + 15);
    assert_eq!(w(&near, &ortho), 80);
    assert_eq!(w(&far, &ortho), 80);
}

#[test]
fn texture_coordinates_are_interpolated_perspective_correctly() {
    // One quad (two triangles) seen steeply in perspective; the texture's black/white
    // boundary at u = 0.5 is the plane's x = 0 line, which affine interpolation would
    // put several pixels away.
    let quad = plane([-50.0, 50.0], [-20.0, 20.0], 0.0, 1, 1);
    let mut tex = RgbImage::from_pixel(64, 8, image::Rgb([0, 0, 0]));
    for y in 0..8 {
        for x in 32..64 {
            tex.put_pixel(x, y, image::Rgb(WHITE));
        }
    }
    let cam = Camera::new(
        200,
        100,
        Orientation::new(60.0, 0.0, 0.0),
        ModelPoint::default(),
        PixelPoint::new(100.0, 50.0),
        Projection::Perspective {
            focal: 150.0,
            distance: 70.0,
        },
    );
    let mesh = Mesh {
        positions: &quad.positions,
        triangles: &quad.triangles,
        material: Material::Textured {
            texture: &tex,
            uvs: &quad.uvs,
        },
        shading: Shading::Unlit,
    };
    let frame = render(&[mesh], &cam, &exact(1)).unwrap();
    let edge = cam.project(&Vector3::new(0.0, 0.0, 0.0)).pixel;
    let row = edge.y.floor() as u32;
    let probe = |dx: f64| frame.color.get_pixel((edge.x + dx).floor() as u32, row).0[0];
    assert!(
        probe(-2.0) < 40,
        "left of the boundary is black: {}",
        probe(-2.0)
    );
    assert!(
        probe(2.0) > 215,
        "right of the boundary is white: {}",
        probe(2.0)
    );
    // Affine interpolation would put the boundary at the projected quad's midpoint.
    let l = cam.project(&quad.positions[0]).pixel.x;
    let r = cam.project(&quad.positions[1]).pixel.x;
    assert!(
        ((l + r) / 2.0 - edge.x).abs() > 5.0,
        "the test must discriminate"
    );
}

#[test]
fn a_texture_corner_appears_at_the_same_corner_of_the_picture() {
    let quad = plane([-20.0, 20.0], [-20.0, 20.0], 0.0, 1, 1);
    let mut tex = RgbImage::from_pixel(8, 8, image::Rgb([100, 100, 100]));
    tex.put_pixel(0, 0, image::Rgb(RED));
    let cam = Camera::front(40, 40, 1.0, PixelPoint::new(20.0, 20.0));
    let mesh = Mesh {
        positions: &quad.positions,
        triangles: &quad.triangles,
        material: Material::Textured {
            texture: &tex,
            uvs: &quad.uvs,
        },
        shading: Shading::Unlit,
    };
    let frame = render(&[mesh], &cam, &exact(1)).unwrap();
    assert_eq!(frame.color.get_pixel(1, 1).0, RED);
    for (x, y) in [(38, 1), (1, 38), (38, 38), (20, 20)] {
        assert_eq!(frame.color.get_pixel(x, y).0, [100, 100, 100], "{x} {y}");
    }
}

#[test]
fn supersampling_averages_a_half_covered_pixel() {
    // The quad's left edge runs through the middle of column 10.
    let quad = plane([10.5, 30.0], [-30.0, 30.0], 0.0, 1, 1);
    let cam = Camera::front(40, 40, 1.0, PixelPoint::new(0.0, 20.0));
    let frame = render(&[flat(&quad, WHITE)], &cam, &exact(2)).unwrap();
    assert_eq!(frame.color.get_pixel(10, 20).0, [128, 128, 128]);
    assert_eq!(frame.color.get_pixel(9, 20).0, [0, 0, 0]);
    assert_eq!(frame.color.get_pixel(11, 20).0, WHITE);
}

#[test]
fn back_face_culling_drops_triangles_seen_from_behind() {
    let mut quad = plane([-10.0, 10.0], [-10.0, 10.0], 0.0, 1, 1);
    let cam = Camera::front(40, 40, 1.0, PixelPoint::new(20.0, 20.0));
    let culled = RenderSettings {
        culling: Culling::BackFaces,
        ..exact(1)
    };
    let drawn = |q: &crate::render::shapes::Shape, s: &RenderSettings| {
        render(&[flat(q, WHITE)], &cam, s)
            .unwrap()
            .color
            .get_pixel(20, 20)
            .0
            == WHITE
    };
    assert!(drawn(&quad, &culled), "front faces stay");
    for t in &mut quad.triangles {
        t.swap(1, 2);
    }
    assert!(!drawn(&quad, &culled), "back faces go");
    assert!(drawn(&quad, &exact(1)), "no culling by default");
}

#[test]
fn listing_a_closed_mesh_skips_only_back_faces_that_never_show() {
    let ball = uv_sphere(Vector3::new(0.0, 0.0, 0.0), 20.0, 16, 24);
    // A wall through the ball: only the ball's front half may cover it.
    let wall = plane([-40.0, 40.0], [-40.0, 40.0], -5.0, 2, 2);
    let cam = Camera::front(80, 80, 1.0, PixelPoint::new(40.0, 40.0));
    let meshes = [flat(&ball, RED), flat(&wall, BLUE)];
    let closed = RenderSettings {
        closed_meshes: vec![0],
        ..exact(1)
    };
    let plain = render(&meshes, &cam, &exact(1)).unwrap();
    let listed = render(&meshes, &cam, &closed).unwrap();
    assert_eq!(listed.color.as_raw(), plain.color.as_raw());
    assert!(listed
        .depth
        .iter()
        .zip(&plain.depth)
        .all(|(a, b)| a.to_bits() == b.to_bits()));
    // The culling is real: a bowl (the ball without its front half) shows its inside,
    // back faces, unless it is (wrongly) listed as closed.
    let mut bowl = ball.clone();
    bowl.triangles
        .retain(|t| t.iter().map(|&i| ball.positions[i as usize].z).sum::<f64>() < 0.0);
    let bowl_mesh = [flat(&bowl, RED)];
    let centre = |s: &RenderSettings| {
        render(&bowl_mesh, &cam, s)
            .unwrap()
            .color
            .get_pixel(40, 40)
            .0
    };
    assert_eq!(centre(&exact(1)), RED);
    assert_eq!(centre(&closed), [0, 0, 0]);
}

#[test]
fn is_visible_agrees_with_occlusion() {
    let ball = uv_sphere(Vector3::new(0.0, 0.0, 20.0), 10.0, 12, 16);
    let wall = plane([-40.0, 40.0], [-40.0, 40.0], 0.0, 4, 4);
    let cam = Camera::new(
        120,
        120,
        Orientation::new(20.0, 10.0, 0.0),
        ModelPoint::new(0.0, 0.0, 10.0),
        PixelPoint::new(60.0, 60.0),
        Projection::Orthographic { scale: 1.4 },
    );
    let frame = render(&[flat(&ball, RED), flat(&wall, BLUE)], &cam, &exact(2)).unwrap();
    let tol = 0.5;
    // The ball's nearest point to the camera is visible, its far side is not.
    let towards = -cam.view_direction();
    let centre = Vector3::new(0.0, 0.0, 20.0);
    assert!(is_visible(&frame, &cam, &(centre + 10.0 * towards), tol));
    assert!(!is_visible(&frame, &cam, &(centre - 10.0 * towards), tol));
    // The wall behind the ball is hidden, the wall's corner region is not.
    let behind = centre - 20.0 / towards.z * towards;
    assert!(behind.z.abs() < 1e-9);
    assert!(!is_visible(&frame, &cam, &behind, tol));
    assert!(is_visible(
        &frame,
        &cam,
        &Vector3::new(-30.0, 30.0, 0.0),
        tol
    ));
    // Off the image.
    assert!(!is_visible(
        &frame,
        &cam,
        &Vector3::new(500.0, 0.0, 0.0),
        tol
    ));
}

#[test]
fn the_same_scene_gives_the_same_bytes_whatever_the_bands() {
    let ball = uv_sphere(Vector3::new(0.0, 0.0, 0.0), 30.0, 20, 32);
    let tex = RgbImage::from_fn(64, 32, |x, y| {
        image::Rgb([(x * 4) as u8, (y * 8) as u8, ((x ^ y) * 5) as u8])
    });
    let mesh = Mesh {
        positions: &ball.positions,
        triangles: &ball.triangles,
        material: Material::Textured {
            texture: &tex,
            uvs: &ball.uvs,
        },
        shading: Shading::Lit,
    };
    let cam = Camera::framing(
        &ball.positions,
        crate::render::ViewPreset::ThreeQuarter(crate::geometry::Side::Left),
        97,
        83,
        0.05,
    )
    .unwrap();
    let base = render(&[mesh], &cam, &RenderSettings::default()).unwrap();
    for band_rows in [16, 1, 7, 200] {
        let s = RenderSettings {
            band_rows,
            ..RenderSettings::default()
        };
        let again = render(&[mesh], &cam, &s).unwrap();
        assert_eq!(
            again.color.as_raw(),
            base.color.as_raw(),
            "bands of {band_rows}"
        );
        assert!(again
            .depth
            .iter()
            .zip(&base.depth)
            .all(|(a, b)| a.to_bits() == b.to_bits()));
    }
}

#[test]
fn shading_in_runs_agrees_with_the_general_path_to_a_level() {
    // Every material and shading, overlapping meshes, both backgrounds, an
    // orthographic and a perspective camera, one sample a pixel: the fast path (rows in
    // runs of one triangle, depths written in place) must match the general one (the
    // depths exactly, the colours to a level).
    let ball = uv_sphere(Vector3::new(0.0, 0.0, 0.0), 30.0, 20, 32);
    let small = uv_sphere(Vector3::new(12.0, 8.0, 25.0), 9.0, 10, 16);
    let sheet = plane([-40.0, 10.0], [-35.0, 5.0], 20.0, 6, 5);
    let tex = RgbImage::from_fn(64, 32, |x, y| {
        image::Rgb([(x * 4) as u8, (y * 8) as u8, ((x ^ y) * 5) as u8])
    });
    let colours: Vec<[u8; 3]> = (0..small.positions.len())
        .map(|i| [(i * 7 % 256) as u8, (i * 13 % 256) as u8, 90])
        .collect();
    let meshes = [
        Mesh {
            positions: &ball.positions,
            triangles: &ball.triangles,
            material: Material::Textured {
                texture: &tex,
                uvs: &ball.uvs,
            },
            shading: Shading::Lit,
        },
        Mesh {
            positions: &small.positions,
            triangles: &small.triangles,
            material: Material::VertexColours(&colours),
            shading: Shading::Lit,
        },
        Mesh {
            positions: &sheet.positions,
            triangles: &sheet.triangles,
            material: Material::Flat(RED),
            shading: Shading::Unlit,
        },
    ];
    let backdrop = RgbImage::from_fn(7, 5, |x, y| image::Rgb([(x * 30) as u8, (y * 50) as u8, 7]));
    for cam in oblique_cameras() {
        for background in [
            Background::Colour([9, 200, 31]),
            Background::Image(backdrop.clone()),
        ] {
            let settings = RenderSettings {
                supersample: 1,
                background,
                lighting: Lighting {
                    sky: 0.4,
                    ..Lighting::default()
                },
                band_rows: 9,
                ..RenderSettings::default()
            };
            assert_both_paths_agree(&meshes, &cam, &settings);
        }
    }
}

/// Renders `meshes` by runs and by sample and checks the two agree: the depths exactly,
/// the colours to a level, and something of the red sheet and the background shows.
fn assert_both_paths_agree(meshes: &[Mesh], cam: &Camera, settings: &RenderSettings) {
    let fast = render_with(meshes, cam, settings, Frame::empty(), Resolve::ByRuns).unwrap();
    let general = render_with(meshes, cam, settings, Frame::empty(), Resolve::BySample).unwrap();
    // The runs step the weights where the general path evaluates them: the
    // last bits may differ, so a channel may round the other way, by one level.
    let (a, b) = (fast.color.as_raw(), general.color.as_raw());
    let off = a.iter().zip(b).filter(|(x, y)| x != y).count();
    assert!(a.iter().zip(b).all(|(x, y)| x.abs_diff(*y) <= 1));
    assert!(off * 1000 <= a.len(), "{off} of {} values differ", a.len());
    assert!(fast
        .depth
        .iter()
        .zip(&general.depth)
        .all(|(a, b)| a.to_bits() == b.to_bits()));
    // Something of each mesh and of the background shows.
    let pixels: std::collections::HashSet<[u8; 3]> = fast.color.pixels().map(|p| p.0).collect();
    assert!(
        pixels.contains(&RED) && pixels.len() > 50,
        "{}",
        pixels.len()
    );
}

/// A sphere of radius 30 at the origin, for the shading tests.
fn lit_ball() -> crate::render::shapes::Shape {
    uv_sphere(Vector3::new(0.0, 0.0, 0.0), 30.0, 24, 32)
}

fn white_lit(ball: &crate::render::shapes::Shape) -> Mesh<'_> {
    Mesh {
        positions: &ball.positions,
        triangles: &ball.triangles,
        material: Material::Flat(WHITE),
        shading: Shading::Lit,
    }
}

#[test]
fn lambert_shading_is_brightest_where_the_surface_faces_the_light() {
    let ball = lit_ball();
    let mesh = white_lit(&ball);
    let settings = RenderSettings {
        lighting: Lighting {
            ambient: 0.1,
            sky: 0.0,
            lights: vec![DirectionalLight {
                direction: Vector3::new(1.0, 0.0, 0.0),
                intensity: 0.8,
            }],
            frame: LightFrame::Model,
            specular: 0.0,
            shininess: 1.0,
        },
        ..exact(1)
    };
    let cam = Camera::front(80, 80, 1.0, PixelPoint::new(40.0, 40.0));
    let frame = render(&[mesh], &cam, &settings).unwrap();
    let at = |x: u32| frame.color.get_pixel(x, 40).0[0];
    // Lit from +x (image right): right limb bright, centre ambient + ~0, left ambient.
    assert!(at(68) > 200, "{}", at(68));
    let ambient = (0.1 * 255.0_f64).round() as u8;
    assert!(at(40).abs_diff(ambient) <= 3, "{}", at(40));
    assert!(at(12).abs_diff(ambient) <= 1, "{}", at(12));
}

#[test]
fn a_sky_ambient_lights_what_faces_up_and_leaves_what_faces_down_dark() {
    let ball = lit_ball();
    let mesh = white_lit(&ball);
    let lit = |sky: f64| {
        let settings = RenderSettings {
            lighting: Lighting {
                ambient: 0.5,
                sky,
                lights: Vec::new(),
                frame: LightFrame::Model,
                specular: 0.0,
                shininess: 1.0,
            },
            ..exact(1)
        };
        let cam = Camera::front(80, 80, 1.0, PixelPoint::new(40.0, 40.0));
        let frame = render(std::slice::from_ref(&mesh), &cam, &settings).unwrap();
        // Near the top (normal up), the centre (facing the camera), near the bottom.
        [14, 40, 66].map(|row| frame.color.get_pixel(40, row).0[0])
    };
    // Without the sky term the ambient is even.
    let even = lit(0.0);
    assert!(even.iter().all(|&v| v.abs_diff(128) <= 1), "{even:?}");
    // All from above: half the ambient facing sideways, little facing down.
    let [top, centre, bottom] = lit(1.0);
    assert!(top > 105, "{top}");
    assert!(centre.abs_diff(64) <= 3, "{centre}");
    assert!(bottom < 20, "{bottom}");
}

#[test]
fn smooth_normals_of_a_sphere_point_outwards() {
    let ball = uv_sphere(Vector3::new(1.0, 2.0, 3.0), 5.0, 16, 24);
    let n = smooth_normals(&ball.positions, &ball.triangles);
    for (p, n) in ball.positions.iter().zip(&n).skip(25).take(300) {
        let radial = (p - Vector3::new(1.0, 2.0, 3.0)) / 5.0;
        assert!(n.dot(&radial) > 0.98, "{n:?} {radial:?}");
    }
}

#[test]
fn a_background_image_is_stretched_to_the_frame() {
    let mut bg = RgbImage::new(2, 2);
    bg.put_pixel(0, 0, image::Rgb(RED));
    bg.put_pixel(1, 0, image::Rgb(BLUE));
    bg.put_pixel(0, 1, image::Rgb(WHITE));
    let cam = Camera::front(40, 20, 1.0, PixelPoint::default());
    let settings = RenderSettings {
        background: Background::Image(bg),
        ..RenderSettings::default()
    };
    let frame = render(&[], &cam, &settings).unwrap();
    assert_eq!(frame.color.get_pixel(0, 0).0, RED);
    assert_eq!(frame.color.get_pixel(39, 0).0, BLUE);
    assert_eq!(frame.color.get_pixel(0, 19).0, WHITE);
    assert_eq!(frame.color.get_pixel(39, 19).0, [0, 0, 0]);
    assert!(frame.depth.iter().all(|d| d.is_infinite()));
}

#[test]
fn triangles_reaching_behind_a_perspective_camera_are_not_drawn() {
    let wall = plane([-10.0, 10.0], [-10.0, 10.0], 0.0, 1, 1);
    let mut through = wall.clone();
    through.positions[0].z = 200.0;
    let cam = Camera::new(
        40,
        40,
        Orientation::default(),
        ModelPoint::default(),
        PixelPoint::new(20.0, 20.0),
        Projection::Perspective {
            focal: 40.0,
            distance: 100.0,
        },
    );
    let frame = render(&[flat(&through, RED), flat(&wall, BLUE)], &cam, &exact(1)).unwrap();
    // Both triangles of the quad share vertex 0, behind the camera: neither is drawn,
    // and the wall behind shows.
    assert_eq!(frame.color.get_pixel(20, 20).0, BLUE);
    assert!(frame.color.pixels().all(|p| p.0 != RED));
}

#[test]
fn a_mesh_with_too_few_uvs_is_refused_naming_the_mesh() {
    let quad = plane([-1.0, 1.0], [-1.0, 1.0], 0.0, 1, 1);
    let tex = RgbImage::new(2, 2);
    let mesh = Mesh {
        positions: &quad.positions,
        triangles: &quad.triangles,
        material: Material::Textured {
            texture: &tex,
            uvs: &quad.uvs[..2],
        },
        shading: Shading::Unlit,
    };
    let cam = Camera::front(4, 4, 1.0, PixelPoint::default());
    let err = render(&[flat(&quad, RED), mesh], &cam, &exact(1))
        .unwrap_err()
        .to_string();
    assert!(err.contains("mesh 1") && err.contains("2 uvs"), "{err}");
    let bad = RenderSettings {
        supersample: 0,
        ..exact(1)
    };
    assert!(render(&[], &cam, &bad).is_err());
}

#[test]
fn the_whole_number_floor_and_ceiling_are_the_float_ones_and_saturate() {
    for x in [
        -3.5,
        -3.0,
        -0.0,
        0.0,
        0.2,
        2.0,
        2.5,
        1e15 + 0.5,
        -7e14 - 0.25,
    ] {
        assert_eq!(floor_to_int(x) as f64, floor_fast(x), "floor {x}");
        assert_eq!(ceil_to_int(x) as f64, ceil_fast(x), "ceil {x}");
    }
    assert_eq!(floor_to_int(f64::INFINITY), i64::MAX);
    assert_eq!(floor_to_int(f64::NEG_INFINITY), i64::MIN);
    assert_eq!(ceil_to_int(f64::NEG_INFINITY), i64::MIN + 1);
    assert_eq!(ceil_to_int(f64::INFINITY), i64::MAX);
    assert_eq!(floor_to_int(f64::NAN), 0);
}

#[test]
fn a_row_span_from_the_padded_lines_is_the_per_edge_one() {
    // The span as the edges give it one by one, each bounding the start or the end.
    let per_edge = |bounds: &[EdgeBound; 3], py: f64| {
        let (mut lo, mut hi) = (f64::NEG_INFINITY, f64::INFINITY);
        for bound in bounds {
            match *bound {
                EdgeBound::None => {}
                EdgeBound::Left { x0, y0, slope } => lo = lo.max(x0 + slope * (py - y0)),
                EdgeBound::Right { x0, y0, slope } => hi = hi.min(x0 + slope * (py - y0)),
            }
        }
        (lo <= hi + 2.0 * SPAN_MARGIN).then_some((lo, hi))
    };
    let mut state = 0x9e37_79b9_7f4a_7c15u64;
    let mut next = || {
        state = state
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1);
        (state >> 11) as f64 / (1u64 << 53) as f64 * 40.0 - 20.0
    };
    let mut spans = 0;
    for t in 0..500 {
        let mut v = [0.0; 3].map(|_| [next(), next(), 1.0, 1.0]);
        // Some triangles with a horizontal edge (a bound left to the exact test).
        if t % 5 == 0 {
            v[1][1] = v[0][1];
        }
        let Some(setup) = Setup::new(v) else {
            continue;
        };
        let bounds = edge_bounds(&v, setup.inv_area);
        for row in -25..25 {
            let py = f64::from(row) + 0.5;
            let (got, want) = (row_span(&setup.bounds, py), per_edge(&bounds, py));
            assert_eq!(
                got.map(|(a, b)| (a.to_bits(), b.to_bits())),
                want.map(|(a, b)| (a.to_bits(), b.to_bits())),
                "triangle {t} row {row}"
            );
            spans += usize::from(got.is_some());
        }
    }
    assert!(spans > 1000, "{spans}");
}
