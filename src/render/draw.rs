//! Overlay drawing on an [`RgbImage`]: dots, crosses and line segments at [`PixelPoint`]s,
//! for landmark review pictures and muscle diagrams.
//!
//! Written here rather than with imageproc's integer-coordinate drawing so that the
//! project's pixel convention (centres at +0.5) holds exactly: a pixel is painted when its
//! centre lies within the shape, so a dot at (10.5, 20.5) is centred on pixel (10, 20).

use crate::geometry::PixelPoint;
use image::{Rgb, RgbImage};

/// The pixel rows and columns whose centres may lie within `reach` of the box spanned by
/// `a` and `b`, clipped to the image; `None` when the box misses the image.
fn pixel_box(
    img: &RgbImage,
    a: PixelPoint,
    b: PixelPoint,
    reach: f64,
) -> Option<(u32, u32, u32, u32)> {
    if !a.is_finite() || !b.is_finite() || !reach.is_finite() {
        return None;
    }
    let x0 = (a.x.min(b.x) - reach - 0.5).ceil().max(0.0);
    let y0 = (a.y.min(b.y) - reach - 0.5).ceil().max(0.0);
    let x1 = (a.x.max(b.x) + reach - 0.5)
        .floor()
        .min(f64::from(img.width()) - 1.0);
    let y1 = (a.y.max(b.y) + reach - 0.5)
        .floor()
        .min(f64::from(img.height()) - 1.0);
    if x1 < x0 || y1 < y0 {
        return None;
    }
    Some((x0 as u32, y0 as u32, x1 as u32, y1 as u32))
}

/// Distance from point (px, py) to the segment a-b.
fn segment_distance(a: PixelPoint, b: PixelPoint, px: f64, py: f64) -> f64 {
    let (dx, dy) = (b.x - a.x, b.y - a.y);
    let len2 = dx * dx + dy * dy;
    let t = if len2 > 0.0 {
        (((px - a.x) * dx + (py - a.y) * dy) / len2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (px - (a.x + t * dx)).hypot(py - (a.y + t * dy))
}

/// Paints every pixel whose centre is within `width / 2` of the segment from `a` to `b`.
/// Nothing is drawn for non-finite points; parts off the image are clipped.
pub fn draw_line(img: &mut RgbImage, a: PixelPoint, b: PixelPoint, width: f64, colour: [u8; 3]) {
    // At least a pixel's half-diagonal, so a thin line has no gaps on the diagonal.
    let half = (width / 2.0).max(std::f64::consts::FRAC_1_SQRT_2 / 2.0);
    let Some((x0, y0, x1, y1)) = pixel_box(img, a, b, half) else {
        return;
    };
    for y in y0..=y1 {
        for x in x0..=x1 {
            if segment_distance(a, b, f64::from(x) + 0.5, f64::from(y) + 0.5) <= half {
                img.put_pixel(x, y, Rgb(colour));
            }
        }
    }
}

/// Paints a filled disc of `radius` pixels centred at `p`.
pub fn draw_dot(img: &mut RgbImage, p: PixelPoint, radius: f64, colour: [u8; 3]) {
    draw_line(img, p, p, 2.0 * radius, colour);
}

/// Paints an axis-aligned cross (+) with arms of `half_size` pixels and strokes of `width`.
pub fn draw_cross(img: &mut RgbImage, p: PixelPoint, half_size: f64, width: f64, colour: [u8; 3]) {
    let (h, v) = (
        PixelPoint::new(half_size, 0.0),
        PixelPoint::new(0.0, half_size),
    );
    draw_line(
        img,
        PixelPoint::new(p.x - h.x, p.y),
        PixelPoint::new(p.x + h.x, p.y),
        width,
        colour,
    );
    draw_line(
        img,
        PixelPoint::new(p.x, p.y - v.y),
        PixelPoint::new(p.x, p.y + v.y),
        width,
        colour,
    );
}

#[cfg(test)]
mod tests {
    use super::*;

    const RED: [u8; 3] = [255, 0, 0];

    fn painted(img: &RgbImage) -> Vec<(u32, u32)> {
        img.enumerate_pixels()
            .filter(|(_, _, p)| p.0 == RED)
            .map(|(x, y, _)| (x, y))
            .collect()
    }

    #[test]
    fn a_dot_on_a_pixel_centre_is_centred_on_that_pixel() {
        let mut img = RgbImage::new(20, 20);
        draw_dot(&mut img, PixelPoint::new(10.5, 7.5), 1.0, RED);
        let mut got = painted(&img);
        got.sort();
        assert_eq!(got, vec![(9, 7), (10, 6), (10, 7), (10, 8), (11, 7)]);
    }

    #[test]
    fn a_horizontal_line_paints_the_row_between_its_ends() {
        let mut img = RgbImage::new(20, 20);
        draw_line(
            &mut img,
            PixelPoint::new(2.5, 5.5),
            PixelPoint::new(12.5, 5.5),
            1.0,
            RED,
        );
        let got = painted(&img);
        assert_eq!(got.len(), 11);
        assert!(got.iter().all(|&(x, y)| y == 5 && (2..=12).contains(&x)));
    }

    #[test]
    fn a_diagonal_line_has_no_gaps() {
        let mut img = RgbImage::new(20, 20);
        draw_line(
            &mut img,
            PixelPoint::new(0.5, 0.5),
            PixelPoint::new(19.5, 19.5),
            0.0,
            RED,
        );
        for i in 0..20 {
            assert_eq!(img.get_pixel(i, i).0, RED, "{i}");
        }
    }

    #[test]
    fn shapes_off_the_image_are_clipped_without_panicking() {
        let mut img = RgbImage::new(10, 10);
        draw_cross(&mut img, PixelPoint::new(-50.0, 500.0), 3.0, 1.0, RED);
        draw_line(
            &mut img,
            PixelPoint::new(-5.0, 5.5),
            PixelPoint::new(f64::NAN, 5.0),
            1.0,
            RED,
        );
        assert!(painted(&img).is_empty());
        draw_cross(&mut img, PixelPoint::new(0.5, 0.5), 3.0, 1.0, RED);
        assert_eq!(painted(&img).len(), 7);
    }
}
