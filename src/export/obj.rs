//! Wavefront OBJ export: `face.obj`, its material library `face.mtl`, and the textures
//! `face_texture.png` and `eye_texture.png`, for tools that do not read glTF. OBJ has no animation, so
//! this is the neutral face only.
//!
//! Positions stay in millimetres, as in `model.json` (OBJ has no unit; most tools take the
//! numbers as they are). OBJ's texture origin is bottom-left, so v is written as `1 - v`.
//! Numbers are printed with Rust's shortest round-trip formatting, so a reader gets back
//! exactly the model's f64 coordinates, and the same model always gives the same text.

use super::{named_eyes, png_bytes, ExportConfig, ExportInput};
use crate::error::Result;
use crate::model::eyeball::{eye_texture, eyeball_mesh};
use nalgebra::Vector3;
use std::fmt::Write as _;
use std::path::Path;

/// The geometry file.
pub const OBJ_FILE: &str = "face.obj";
/// The material library.
pub const MTL_FILE: &str = "face.mtl";
/// The face texture.
pub const FACE_TEXTURE_FILE: &str = "face_texture.png";
/// The eye texture, shared by both eyes.
pub const EYE_TEXTURE_FILE: &str = "eye_texture.png";

/// Writes `face.obj`, `face.mtl`, `face_texture.png` and `eye_texture.png` into `dir`
/// (created if missing), each atomically, with the default [`ExportConfig`]. The textures
/// and material library are written before the OBJ that refers to them, so a finished
/// `face.obj` always has its companions.
///
/// # Errors
/// As [`write_obj_bundle_with`].
pub fn write_obj_bundle(dir: &Path, input: &ExportInput) -> Result<()> {
    write_obj_bundle_with(dir, input, &ExportConfig::default())
}

/// [`write_obj_bundle`] with explicit settings.
///
/// # Errors
/// As [`ExportInput::check`] and [`ExportConfig::check`]; [`crate::Error::Image`] when a
/// texture cannot be encoded; [`crate::Error::Io`] naming the file that cannot be written.
pub fn write_obj_bundle_with(dir: &Path, input: &ExportInput, config: &ExportConfig) -> Result<()> {
    let files = obj_bundle_files(input, config)?;
    crate::io::create_dir(dir)?;
    for (name, bytes) in files {
        crate::io::write_atomic(&dir.join(name), &bytes)?;
    }
    Ok(())
}

/// The OBJ bundle's files, name and bytes, companions before the OBJ that refers to them
/// (the order they are written in), for a caller that stages a whole output set.
///
/// # Errors
/// As [`ExportInput::check`] and [`ExportConfig::check`]; [`crate::Error::Image`] when a
/// texture cannot be encoded.
pub fn obj_bundle_files(
    input: &ExportInput,
    config: &ExportConfig,
) -> Result<Vec<(&'static str, Vec<u8>)>> {
    input.check()?;
    config.check()?;
    let face_png = png_bytes(input.texture, FACE_TEXTURE_FILE)?;
    let eye_png = png_bytes(
        &eye_texture(config.eye_texture_size, input.iris),
        EYE_TEXTURE_FILE,
    )?;
    Ok(vec![
        (FACE_TEXTURE_FILE, face_png),
        (EYE_TEXTURE_FILE, eye_png),
        (MTL_FILE, mtl_text().into_bytes()),
        (OBJ_FILE, obj_text(input).into_bytes()),
    ])
}

/// The material library: skin and eye, both diffuse-textured with no specular colour
/// (illumination model 1), since OBJ viewers' specular models vary too much to tune.
pub fn mtl_text() -> String {
    format!(
        "# facefit {version}\n\
         newmtl skin\nKa 0 0 0\nKd 1 1 1\nKs 0 0 0\nd 1\nillum 1\nmap_Kd {FACE_TEXTURE_FILE}\n\n\
         newmtl eye\nKa 0 0 0\nKd 1 1 1\nKs 0 0 0\nd 1\nillum 1\nmap_Kd {EYE_TEXTURE_FILE}\n",
        version = env!("CARGO_PKG_VERSION"),
    )
}

/// The OBJ text: object `face`, then `left_eye` and `right_eye`, each with its own
/// vertices, texture coordinates, normals and material. OBJ indices are 1-based and global
/// over the file, so each object's faces are offset by the vertices before it.
pub fn obj_text(input: &ExportInput) -> String {
    let model = input.model;
    let mut out = String::new();
    // Writing to a String cannot fail; the results are ignored for that reason.
    let _ = writeln!(
        out,
        "# facefit {}: neutral face, millimetres, +y up, +z towards the viewer",
        env!("CARGO_PKG_VERSION")
    );
    let _ = writeln!(out, "mtllib {MTL_FILE}");
    let positions = model.positions();
    let normals = model.smooth_normals_at(&positions);
    let mut offset = 0usize;
    write_object(
        &mut out,
        "face",
        "skin",
        &Object {
            positions: &positions,
            uvs: &model.uvs,
            normals: &normals,
            triangles: &model.triangles,
        },
        &mut offset,
    );
    for (name, eye) in named_eyes(model) {
        let mesh = eyeball_mesh(&eye);
        let normals: Vec<Vector3<f64>> = mesh
            .positions
            .iter()
            .map(|p| (p - eye.centre.0) / eye.radius)
            .collect();
        write_object(
            &mut out,
            name,
            "eye",
            &Object {
                positions: &mesh.positions,
                uvs: &mesh.uvs,
                normals: &normals,
                triangles: &mesh.triangles,
            },
            &mut offset,
        );
    }
    out
}

/// One object's arrays, all per vertex except `triangles`.
struct Object<'a> {
    positions: &'a [Vector3<f64>],
    uvs: &'a [[f64; 2]],
    normals: &'a [Vector3<f64>],
    triangles: &'a [[u32; 3]],
}

fn write_object(out: &mut String, name: &str, material: &str, o: &Object, offset: &mut usize) {
    let _ = writeln!(out, "o {name}");
    for p in o.positions {
        let _ = writeln!(out, "v {} {} {}", p.x, p.y, p.z);
    }
    for t in o.uvs {
        let _ = writeln!(out, "vt {} {}", t[0], 1.0 - t[1]);
    }
    for n in o.normals {
        let _ = writeln!(out, "vn {} {} {}", n.x, n.y, n.z);
    }
    let _ = writeln!(out, "usemtl {material}");
    let _ = writeln!(out, "s 1");
    for t in o.triangles {
        let [a, b, c] = t.map(|i| i as usize + 1 + *offset);
        let _ = writeln!(out, "f {a}/{a}/{a} {b}/{b}/{b} {c}/{c}/{c}");
    }
    *offset += o.positions.len();
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::export::testing;

    /// Per object: its name and its `v` lines' coordinates.
    fn objects(text: &str) -> Vec<(String, Vec<[f64; 3]>, usize)> {
        let mut out: Vec<(String, Vec<[f64; 3]>, usize)> = Vec::new();
        for line in text.lines() {
            let mut words = line.split_whitespace();
            match words.next() {
                Some("o") => out.push((words.next().unwrap().to_string(), Vec::new(), 0)),
                Some("v") => {
                    let c: Vec<f64> = words.map(|w| w.parse().unwrap()).collect();
                    out.last_mut().unwrap().1.push([c[0], c[1], c[2]]);
                }
                Some("f") => out.last_mut().unwrap().2 += 1,
                _ => {}
            }
        }
        out
    }

    #[test]
    fn the_obj_reads_back_to_the_model_s_exact_vertices_and_the_two_eyes() {
        let model = testing::curved_patch_model();
        let tex = testing::patch_texture();
        let set = testing::patch_expressions();
        let text = obj_text(&ExportInput::new(&model, &tex, &set, [70, 110, 150]));
        let objs = objects(&text);
        let names: Vec<&str> = objs.iter().map(|o| o.0.as_str()).collect();
        assert_eq!(names, ["face", "left_eye", "right_eye"]);
        let (_, face, faces) = &objs[0];
        assert_eq!(face.len(), model.vertices.len());
        assert_eq!(*faces, model.triangles.len());
        for (read, v) in face.iter().zip(&model.vertices) {
            assert_eq!(read, &[v.x(), v.y(), v.z()]);
        }
        let left = model.eyes[&crate::geometry::Side::Left];
        for p in &objs[1].1 {
            let d = (Vector3::from(*p) - left.centre.0).norm();
            assert!(
                (d - left.radius).abs() < 1e-9,
                "left eye vertex off its sphere"
            );
        }
        assert!(text.starts_with("# facefit"));
        assert!(text.contains("mtllib face.mtl\n"));
        assert!(text.contains("usemtl skin\n") && text.contains("usemtl eye\n"));
    }

    #[test]
    fn texture_v_is_flipped_and_face_indices_are_offset_per_object() {
        let model = testing::curved_patch_model();
        let tex = testing::patch_texture();
        let set = testing::patch_expressions();
        let text = obj_text(&ExportInput::new(&model, &tex, &set, [70, 110, 150]));
        let first_vt = text.lines().find(|l| l.starts_with("vt ")).unwrap();
        let v: f64 = first_vt.split_whitespace().nth(2).unwrap().parse().unwrap();
        assert_eq!(v, 1.0 - model.uvs[0][1]);
        // The left eye's first face refers to the vertex just after the face's last.
        let after_eye = text.split("o left_eye\n").nth(1).unwrap();
        let first_f = after_eye.lines().find(|l| l.starts_with("f ")).unwrap();
        let first_index: usize = first_f[2..].split('/').next().unwrap().parse().unwrap();
        assert!(first_index > model.vertices.len(), "{first_f}");
        let total: usize = objects(&text).iter().map(|o| o.1.len()).sum();
        for line in text.lines().filter(|l| l.starts_with("f ")) {
            for corner in line[2..].split_whitespace() {
                let i: usize = corner.split('/').next().unwrap().parse().unwrap();
                assert!((1..=total).contains(&i), "{line}");
            }
        }
    }

    #[test]
    fn the_bundle_writes_all_four_files_and_the_mtl_names_the_textures() {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("fit");
        let model = testing::curved_patch_model();
        let tex = testing::patch_texture();
        let set = testing::patch_expressions();
        let input = ExportInput::new(&model, &tex, &set, [70, 110, 150]);
        write_obj_bundle(&out, &input).unwrap();
        for f in [OBJ_FILE, MTL_FILE, FACE_TEXTURE_FILE, EYE_TEXTURE_FILE] {
            assert!(out.join(f).is_file(), "{f}");
        }
        let face = image::open(out.join(FACE_TEXTURE_FILE)).unwrap().to_rgb8();
        assert_eq!(face, tex);
        let mtl = std::fs::read_to_string(out.join(MTL_FILE)).unwrap();
        assert!(mtl.contains("map_Kd face_texture.png") && mtl.contains("map_Kd eye_texture.png"));
        let first = std::fs::read(out.join(OBJ_FILE)).unwrap();
        write_obj_bundle(&out, &input).unwrap();
        assert_eq!(
            std::fs::read(out.join(OBJ_FILE)).unwrap(),
            first,
            "deterministic"
        );
        let names = std::fs::read_dir(&out).unwrap().count();
        assert_eq!(names, 4, "no temporary files left behind");
    }
}
