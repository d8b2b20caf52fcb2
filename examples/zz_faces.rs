use facefit::detect::{face, plane};
fn main() {
    let p = std::env::args().nth(1).unwrap();
    let img = facefit::photo::load_photo(std::path::Path::new(&p)).unwrap();
    for long in [480u32, 800] {
        let f = long as f64 / img.width().max(img.height()) as f64;
        let small = image::imageops::resize(
            &img,
            (img.width() as f64 * f) as u32,
            (img.height() as f64 * f) as u32,
            image::imageops::FilterType::Triangle,
        );
        let g = plane::Plane::luma(&small);
        let cfg = face::FaceConfig::default();
        let faces = face::find_faces(&g, std::path::Path::new(&p), &cfg).unwrap();
        println!(
            "long {long} cascade {} boxes {:?} eyes {:?}",
            faces.cascade,
            faces
                .boxes
                .iter()
                .map(|b| (b.x as i32, b.y as i32, b.w as i32))
                .collect::<Vec<_>>(),
            faces.eyes.iter().map(|e| e.len()).collect::<Vec<_>>()
        );
        if let Some(b) = faces.boxes.first() {
            let r = face::recentre(&g, b, &cfg).unwrap();
            println!(
                "  recentre {:?}",
                r.map(|(b, e)| (
                    (b.x as i32, b.y as i32, b.w as i32),
                    e.iter()
                        .map(|e| (e.x as i32, e.y as i32, e.w as i32))
                        .collect::<Vec<_>>()
                ))
            );
        }
    }
}
