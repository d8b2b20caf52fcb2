//! Review pictures for the operator: each photo with every proposed point drawn as a cross,
//! coloured by confidence (green high, through yellow, to red low; manual points blue) and
//! labelled with the short anthropometric code of Farkas' notation (`prn`, `sn`, `ex`, ...,
//! prefixed `l.`/`r.` for the subject's side). The labels use a built-in 3x5 pixel font,
//! scaled with the photo, so no font file is needed.

use crate::error::Result;
use crate::geometry::{PixelPoint, View};
use crate::landmarks::file::{LandmarkFile, Observation, Source};
use crate::landmarks::scheme::{LandmarkId, Lateral, Midline};
use crate::render::draw::{draw_cross, draw_line};
use image::RgbImage;

/// Colour of operator-placed points.
const MANUAL_COLOUR: [u8; 3] = [40, 120, 255];

/// Face size (the points' extent) per font pixel: a face 500 px tall gets 2-pixel font
/// pixels, labels ~10 px tall, readable without hiding the features.
const FACE_PIXELS_PER_FONT_PIXEL: f64 = 250.0;

/// Farkas' short code of a landmark (with `l.` / `r.` for lateral ones).
pub fn short_label(id: LandmarkId) -> String {
    match id {
        LandmarkId::Midline(m) => match m {
            Midline::Glabella => "g",
            Midline::Nasion => "n",
            Midline::Pronasale => "prn",
            Midline::Subnasale => "sn",
            Midline::LabraleSuperius => "ls",
            Midline::Stomion => "sto",
            Midline::LabraleInferius => "li",
            Midline::Pogonion => "pg",
            Midline::Menton => "me",
        }
        .to_string(),
        LandmarkId::Lateral(side, l) => {
            let code = match l {
                Lateral::Endocanthion => "en",
                Lateral::Exocanthion => "ex",
                Lateral::PalpebraleSuperius => "ps",
                Lateral::PalpebraleInferius => "pi",
                Lateral::Pupil => "p",
                Lateral::BrowInner => "bi",
                Lateral::BrowPeak => "bp",
                Lateral::BrowOuter => "bo",
                Lateral::Alare => "al",
                Lateral::Cheilion => "ch",
                Lateral::Zygion => "zy",
                Lateral::Gonion => "go",
                Lateral::JawMid => "jm",
            };
            format!("{}.{code}", &side.name()[..1])
        }
    }
}

/// Red (0) through yellow (0.5) to green (1).
pub fn confidence_colour(c: f64) -> [u8; 3] {
    let c = c.clamp(0.0, 1.0);
    let (r, g) = if c < 0.5 {
        (1.0, 2.0 * c)
    } else {
        (2.0 * (1.0 - c), 1.0)
    };
    [(r * 230.0) as u8, (g * 200.0) as u8, 30]
}

/// 3x5 glyphs, rows top to bottom, 3 bits each (MSB left).
fn glyph(c: char) -> [u8; 5] {
    match c {
        'a' => [2, 5, 7, 5, 5],
        'b' => [6, 5, 6, 5, 6],
        'c' => [3, 4, 4, 4, 3],
        'e' => [7, 4, 6, 4, 7],
        'g' => [3, 4, 5, 5, 3],
        'h' => [5, 5, 7, 5, 5],
        'i' => [7, 2, 2, 2, 7],
        'j' => [1, 1, 1, 5, 2],
        'l' => [4, 4, 4, 4, 7],
        'm' => [5, 7, 7, 5, 5],
        'n' => [6, 5, 5, 5, 5],
        'o' => [2, 5, 5, 5, 2],
        'p' => [6, 5, 6, 4, 4],
        'r' => [6, 5, 6, 5, 5],
        's' => [3, 4, 2, 1, 6],
        't' => [7, 2, 2, 2, 2],
        'x' => [5, 5, 2, 5, 5],
        'y' => [5, 5, 2, 2, 2],
        'z' => [7, 1, 2, 4, 7],
        '.' => [0, 0, 0, 0, 2],
        _ => [0; 5],
    }
}

fn draw_text(img: &mut RgbImage, at: PixelPoint, text: &str, px: u32, colour: [u8; 3]) {
    let (w, h) = img.dimensions();
    for (k, ch) in text.chars().enumerate() {
        let g = glyph(ch);
        for (row, bits) in g.iter().enumerate() {
            for col in 0..3u32 {
                if bits & (4 >> col) == 0 {
                    continue;
                }
                let x0 = at.x as i64 + ((k as u32 * 4 + col) * px) as i64;
                let y0 = at.y as i64 + (row as u32 * px) as i64;
                for dy in 0..px as i64 {
                    for dx in 0..px as i64 {
                        let (x, y) = (x0 + dx, y0 + dy);
                        if x >= 0 && y >= 0 && (x as u32) < w && (y as u32) < h {
                            img.put_pixel(x as u32, y as u32, image::Rgb(colour));
                        }
                    }
                }
            }
        }
    }
}

/// The photo with every point of `view` drawn and labelled.
///
/// # Errors
/// None at present; fallible for future formats.
pub fn draw_overlay(photo: &RgbImage, file: &LandmarkFile, view: View) -> Result<RgbImage> {
    let mut img = photo.clone();
    // Sized by the face, not the photo: a small face in a large photo keeps its labels
    // apart.
    let seen: Vec<PixelPoint> = file
        .observations_in(view)
        .filter_map(|(_, o)| o.position())
        .collect();
    let (x0, x1) = seen
        .iter()
        .fold((f64::MAX, f64::MIN), |(a, b), p| (a.min(p.x), b.max(p.x)));
    let (y0, y1) = seen
        .iter()
        .fold((f64::MAX, f64::MIN), |(a, b), p| (a.min(p.y), b.max(p.y)));
    let face = if seen.len() >= 2 {
        (x1 - x0).max(y1 - y0)
    } else {
        f64::from(img.width().max(img.height()))
    };
    let px = ((face / FACE_PIXELS_PER_FONT_PIXEL).round() as u32).max(1);
    let arm = 3.0 * f64::from(px);
    for (id, obs) in file.observations_in(view) {
        let Observation::Seen(s) = obs else { continue };
        let colour = match s.source {
            Source::Manual | Source::Truth => MANUAL_COLOUR,
            _ => confidence_colour(s.confidence.unwrap_or(0.0)),
        };
        // A dark outline under the cross keeps it visible on light skin and backgrounds.
        let p = s.position;
        draw_line(
            &mut img,
            PixelPoint::new(p.x - arm, p.y),
            PixelPoint::new(p.x + arm, p.y),
            f64::from(px) + 2.0,
            [0, 0, 0],
        );
        draw_line(
            &mut img,
            PixelPoint::new(p.x, p.y - arm),
            PixelPoint::new(p.x, p.y + arm),
            f64::from(px) + 2.0,
            [0, 0, 0],
        );
        draw_cross(&mut img, p, arm, f64::from(px), colour);
        let label = PixelPoint::new(p.x + arm + f64::from(px), p.y - 2.5 * f64::from(px));
        draw_text(
            &mut img,
            PixelPoint::new(label.x + 1.0, label.y + 1.0),
            &short_label(id),
            px,
            [0, 0, 0],
        );
        draw_text(&mut img, label, &short_label(id), px, colour);
    }
    Ok(img)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_label_character_has_a_glyph() {
        for id in LandmarkId::all() {
            for ch in short_label(id).chars() {
                assert!(glyph(ch) != [0; 5], "{ch} in {}", short_label(id));
            }
        }
    }

    #[test]
    fn confidence_colours_run_from_red_to_green() {
        assert_eq!(confidence_colour(0.0), [230, 0, 30]);
        assert_eq!(confidence_colour(1.0), [0, 200, 30]);
        let mid = confidence_colour(0.5);
        assert!(mid[0] > 200 && mid[1] > 180);
    }
}
