//! glTF 2.0 binary (`.glb`) export: one self-contained file with the textured facemask,
//! its morph targets and expression animations, and the two eyeballs, that any glTF viewer
//! or engine can load and play.
//!
//! Conventions: glTF's axes are ours (right-handed, +y up, +z towards the viewer), so no
//! axis is changed; glTF's unit is the metre, so every length is the model's millimetres
//! times [`MM_TO_M`]. Texture coordinates keep their top-left origin, which is glTF's.
//! The JSON is built as a `serde_json::Value`, whose maps are sorted, and the PNGs use fixed
//! encoder settings, so the same input always gives the same bytes.
//!
//! Layout: node `head` (the scene's root) holds `face` (mesh `face`, morph targets, its
//! landmark vertices in `extras.landmarks`), on a model with a speech rig `mouth` (the
//! mouth's inside: cavity, teeth, tongue), and `left_eye` and `right_eye` (each a sphere
//! around its own origin, placed by the node's translation, so that gaze can be animated
//! by rotating the node). The face mesh has the morph targets of [`Targets`] (muscles,
//! expressions, then jaw, lips, blink and visemes), named in `mesh.extras.targetNames`,
//! each with POSITION and NORMAL deltas; the mouth mesh has the same targets in the same
//! order. Each expression has an animation of the face's and the mouth's weights from
//! neutral into the expression, holding, and back, with the keyframe times of
//! [`Sequence::for_expression`]; a pose track given in the input becomes one more animation,
//! its frames baked into weights ([`bake_track`]).

use super::bake::{bake_track, BakedTrack};
use super::targets::Targets;
use super::{expression_order, named_eyes, png_bytes, ExportConfig, ExportInput, Interpolation};
use crate::anim::expression::Sequence;
use crate::anim::interior::{InteriorKind, BAG_COLOUR, TEETH_COLOUR, TONGUE_COLOUR};
use crate::error::{Error, Result};
use crate::model::eyeball::{eye_texture, eyeball_mesh};
use crate::model::{Eye, FaceModel};
use nalgebra::Vector3;
use serde_json::{json, Map, Value};
use std::path::Path;

/// glTF lengths are metres, the model's are millimetres.
pub const MM_TO_M: f64 = 1e-3;

/// `glTF` in little-endian ASCII: the GLB header's magic (glTF 2.0 spec, "Binary glTF").
const GLB_MAGIC: u32 = 0x4654_6C67;
/// The GLB container version.
const GLB_VERSION: u32 = 2;
/// Chunk type `JSON`.
const CHUNK_JSON: u32 = 0x4E4F_534A;
/// Chunk type `BIN\0`.
const CHUNK_BIN: u32 = 0x004E_4942;
/// GLB header: magic, version, length.
const GLB_HEADER_BYTES: usize = 12;
/// Chunk header: length, type.
const CHUNK_HEADER_BYTES: usize = 8;
/// Chunks and, here, every bufferView start on 4-byte boundaries (the spec requires it
/// for chunks and for accessors of 4-byte components).
const ALIGNMENT: usize = 4;

/// bufferView target for vertex attributes (WebGL `ARRAY_BUFFER`).
const ARRAY_BUFFER: u32 = 34962;
/// bufferView target for indices (WebGL `ELEMENT_ARRAY_BUFFER`).
const ELEMENT_ARRAY_BUFFER: u32 = 34963;
/// componentType `FLOAT`.
const FLOAT: u32 = 5126;
/// componentType `UNSIGNED_INT`.
const UNSIGNED_INT: u32 = 5125;
/// Sampler filter `LINEAR`.
const FILTER_LINEAR: u32 = 9729;
/// Sampler filter `LINEAR_MIPMAP_LINEAR` (trilinear).
const FILTER_LINEAR_MIPMAP_LINEAR: u32 = 9987;
/// Sampler wrap `CLAMP_TO_EDGE`: the atlas' borders must not bleed into each other.
const CLAMP_TO_EDGE: u32 = 33071;

/// Index of the root node and of the face node in `nodes`.
const ROOT_NODE: usize = 0;
/// The face node, the animations' target.
const FACE_NODE: usize = 1;
/// Texture (and image) indices.
const FACE_TEXTURE: usize = 0;
/// The eyes' shared texture.
const EYE_TEXTURE: usize = 1;
/// Material indices.
const SKIN_MATERIAL: usize = 0;
/// The eyes' shared material.
const EYE_MATERIAL: usize = 1;

/// Writes the glTF binary of `input` to `path`, atomically, with the default
/// [`ExportConfig`].
///
/// # Errors
/// As [`glb_bytes`], and [`Error::Io`] naming `path` when it cannot be written.
pub fn write_glb(path: &Path, input: &ExportInput) -> Result<()> {
    write_glb_with(path, input, &ExportConfig::default())
}

/// [`write_glb`] with explicit settings.
///
/// # Errors
/// As [`glb_bytes_with`], and [`Error::Io`] naming `path` when it cannot be written.
pub fn write_glb_with(path: &Path, input: &ExportInput, config: &ExportConfig) -> Result<()> {
    let bytes = glb_bytes_with(input, config)?;
    crate::io::write_atomic(path, &bytes)
}

/// The glTF binary (`.glb`) of `input` with the default [`ExportConfig`], deterministic.
///
/// # Errors
/// As [`glb_bytes_with`].
pub fn glb_bytes(input: &ExportInput) -> Result<Vec<u8>> {
    glb_bytes_with(input, &ExportConfig::default())
}

/// The glTF binary (`.glb`) of `input` with the given settings, deterministic.
///
/// # Errors
/// [`Error::Invalid`] or [`Error::Setting`] from [`ExportInput::check`] and
/// [`ExportConfig::check`], [`Error::Image`] when a texture cannot be encoded,
/// [`Error::Setting`] when the result would exceed the 4 GiB a GLB can hold.
pub fn glb_bytes_with(input: &ExportInput, config: &ExportConfig) -> Result<Vec<u8>> {
    input.check()?;
    config.check()?;
    let doc = Document::build(input, config)?;
    let json = serde_json::to_vec(&doc.json)
        .map_err(|e| Error::Setting(format!("cannot serialise the glTF JSON: {e}")))?;
    assemble_glb(json, doc.bin)
}

/// Whether an accessor records its per-component min and max (required for POSITION and
/// animation inputs, pointless elsewhere).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Bounds {
    /// Write `min` and `max`.
    Recorded,
    /// Leave them out.
    Omitted,
}

/// An accessor's element type.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Element {
    /// One float.
    Scalar,
    /// Two floats.
    Vec2,
    /// Three floats.
    Vec3,
}

impl Element {
    fn components(self) -> usize {
        match self {
            Element::Scalar => 1,
            Element::Vec2 => 2,
            Element::Vec3 => 3,
        }
    }

    fn name(self) -> &'static str {
        match self {
            Element::Scalar => "SCALAR",
            Element::Vec2 => "VEC2",
            Element::Vec3 => "VEC3",
        }
    }
}

/// The binary buffer under construction with its bufferViews and accessors.
#[derive(Default)]
struct Buffer {
    bin: Vec<u8>,
    views: Vec<Value>,
    accessors: Vec<Value>,
}

impl Buffer {
    fn align(&mut self) {
        while !self.bin.len().is_multiple_of(ALIGNMENT) {
            self.bin.push(0);
        }
    }

    /// Appends `bytes` as a new bufferView; returns its index.
    fn view(&mut self, bytes: &[u8], target: Option<u32>) -> usize {
        self.align();
        let mut v = json!({
            "buffer": 0,
            "byteOffset": self.bin.len(),
            "byteLength": bytes.len(),
        });
        if let Some(t) = target {
            v["target"] = json!(t);
        }
        self.bin.extend_from_slice(bytes);
        self.views.push(v);
        self.views.len() - 1
    }

    /// Appends a float accessor over `data` (flattened elements); returns its index.
    fn floats(
        &mut self,
        data: &[f32],
        element: Element,
        bounds: Bounds,
        target: Option<u32>,
    ) -> usize {
        let k = element.components();
        let bytes: Vec<u8> = data.iter().flat_map(|f| f.to_le_bytes()).collect();
        let view = self.view(&bytes, target);
        let mut a = json!({
            "bufferView": view,
            "componentType": FLOAT,
            "count": data.len() / k,
            "type": element.name(),
        });
        if bounds == Bounds::Recorded {
            let mut min = vec![f32::INFINITY; k];
            let mut max = vec![f32::NEG_INFINITY; k];
            for e in data.chunks_exact(k) {
                for c in 0..k {
                    min[c] = min[c].min(e[c]);
                    max[c] = max[c].max(e[c]);
                }
            }
            // f32 -> f64 is exact, so the JSON bounds equal the stored values bit for bit.
            let wide = |v: Vec<f32>| v.into_iter().map(f64::from).collect::<Vec<f64>>();
            a["min"] = json!(wide(min));
            a["max"] = json!(wide(max));
        }
        self.accessors.push(a);
        self.accessors.len() - 1
    }

    /// Appends a vertex-attribute accessor of 3-vectors scaled by `scale` (positions and
    /// deltas by [`MM_TO_M`], normals by 1); returns its index.
    fn vec3(&mut self, v: &[Vector3<f64>], scale: f64, bounds: Bounds) -> usize {
        self.floats(&flat(v, scale), Element::Vec3, bounds, Some(ARRAY_BUFFER))
    }

    /// Appends a triangle index accessor; returns its index.
    fn indices(&mut self, triangles: &[[u32; 3]]) -> usize {
        let bytes: Vec<u8> = triangles
            .iter()
            .flatten()
            .flat_map(|i| i.to_le_bytes())
            .collect();
        let view = self.view(&bytes, Some(ELEMENT_ARRAY_BUFFER));
        self.accessors.push(json!({
            "bufferView": view,
            "componentType": UNSIGNED_INT,
            "count": triangles.len() * 3,
            "type": "SCALAR",
        }));
        self.accessors.len() - 1
    }
}

/// Flattens vectors to f32 after scaling (positions and deltas by [`MM_TO_M`], normals by 1).
fn flat(v: &[Vector3<f64>], scale: f64) -> Vec<f32> {
    v.iter()
        .flat_map(|p| [p.x, p.y, p.z].map(|c| (c * scale) as f32))
        .collect()
}

fn flat_uv(uv: &[[f64; 2]]) -> Vec<f32> {
    uv.iter().flat_map(|t| t.map(|c| c as f32)).collect()
}

/// The glTF JSON and its binary chunk.
struct Document {
    json: Value,
    bin: Vec<u8>,
}

impl Document {
    fn build(input: &ExportInput, config: &ExportConfig) -> Result<Document> {
        let model = input.model;
        let mut buf = Buffer::default();
        let targets = Targets::of(model, input.expressions, input.visemes);
        let target_count = targets.targets.len();
        let mut meshes = vec![face_mesh(&mut buf, model, &targets)];
        let mouth = mouth_mesh(&mut buf, &targets);
        let has_mouth = mouth.is_some();
        let (nodes, weighted) = nodes(&mut buf, model, &mut meshes, mouth);

        // Textures.
        let face_png = png_bytes(input.texture, "face texture")?;
        let eye_png = png_bytes(
            &eye_texture(config.eye_texture_size, input.iris),
            "eye texture",
        )?;
        let face_image = buf.view(&face_png, None);
        let eye_image = buf.view(&eye_png, None);

        let mut animations = animations(
            &mut buf,
            input,
            config,
            (model.muscles.len(), target_count),
            &weighted,
        );
        if let Some(track) = input.track.filter(|t| !t.poses.is_empty()) {
            let baked = bake_track(model, &targets, track);
            animations.push(track_animation(&mut buf, &track.name, &baked, &weighted));
        }

        buf.align();
        let images = json!([
            {"name": "face_texture", "mimeType": "image/png", "bufferView": face_image},
            {"name": "eye_texture", "mimeType": "image/png", "bufferView": eye_image},
        ]);
        let mut materials = materials(config).to_vec();
        if has_mouth {
            materials.extend(mouth_materials());
        }
        let json = json!({
            "asset": {
                "version": "2.0",
                "generator": format!("facefit {}", env!("CARGO_PKG_VERSION")),
                "extras": {"lengthUnit": "metre (facefit's millimetres x 0.001)"},
            },
            "scene": 0,
            "scenes": [{"name": "facefit", "nodes": [ROOT_NODE]}],
            "nodes": nodes,
            "meshes": meshes,
            "materials": materials,
            "textures": [
                {"name": "face_texture", "sampler": 0, "source": FACE_TEXTURE},
                {"name": "eye_texture", "sampler": 0, "source": EYE_TEXTURE},
            ],
            "images": images,
            "samplers": [{
                "magFilter": FILTER_LINEAR,
                "minFilter": FILTER_LINEAR_MIPMAP_LINEAR,
                "wrapS": CLAMP_TO_EDGE,
                "wrapT": CLAMP_TO_EDGE,
            }],
            "animations": animations,
            "accessors": buf.accessors,
            "bufferViews": buf.views,
            "buffers": [{"byteLength": buf.bin.len()}],
        });
        let mut json = json;
        if json["animations"].as_array().is_some_and(Vec::is_empty) {
            // glTF forbids empty top-level arrays.
            if let Some(obj) = json.as_object_mut() {
                obj.remove("animations");
            }
        }
        Ok(Document { json, bin: buf.bin })
    }
}

/// The face mesh: positions, normals, texture coordinates and indices, then one morph
/// target (position and normal deltas) per target of `targets`.
fn face_mesh(buf: &mut Buffer, model: &FaceModel, targets: &Targets) -> Value {
    let base = model.positions();
    let base_normals = model.smooth_normals_at(&base);
    let position = buf.vec3(&base, MM_TO_M, Bounds::Recorded);
    let normal = buf.vec3(&base_normals, 1.0, Bounds::Omitted);
    let texcoord = buf.floats(
        &flat_uv(&model.uvs),
        Element::Vec2,
        Bounds::Omitted,
        Some(ARRAY_BUFFER),
    );
    let indices = buf.indices(&model.triangles);

    let mut target_json = Vec::with_capacity(targets.targets.len());
    for delta in targets.targets.iter().map(|t| &t.face) {
        let moved: Vec<Vector3<f64>> = base.iter().zip(delta).map(|(p, d)| p + d).collect();
        let normal_delta: Vec<Vector3<f64>> = model
            .smooth_normals_at(&moved)
            .iter()
            .zip(&base_normals)
            .map(|(n, m)| n - m)
            .collect();
        let p = buf.vec3(delta, MM_TO_M, Bounds::Recorded);
        let n = buf.vec3(&normal_delta, 1.0, Bounds::Omitted);
        target_json.push(json!({"POSITION": p, "NORMAL": n}));
    }
    let mut primitive = json!({
        "attributes": {"POSITION": position, "NORMAL": normal, "TEXCOORD_0": texcoord},
        "indices": indices,
        "material": SKIN_MATERIAL,
    });
    let mut face_mesh = json!({"name": "face", "primitives": []});
    if !targets.targets.is_empty() {
        primitive["targets"] = json!(target_json);
        face_mesh["weights"] = json!(vec![0.0; targets.targets.len()]);
        face_mesh["extras"] = json!({"targetNames": targets.names()});
    }
    face_mesh["primitives"] = json!([primitive]);
    face_mesh
}

/// The mouth's inside (bag, upper and lower teeth, tongue) as one mesh of a primitive per
/// part, each with a position-only morph target per target of `targets`, in the same
/// order as the face's, so that one set of weights moves both; `None` for a model without
/// a mouth.
fn mouth_mesh(buf: &mut Buffer, targets: &Targets) -> Option<Value> {
    let parts = &targets.rest.interior.parts;
    if parts.is_empty() {
        return None;
    }
    let primitives: Vec<Value> = parts
        .iter()
        .enumerate()
        .map(|(k, part)| {
            let normals = crate::model::smooth_normals(&part.positions, &part.triangles);
            let position = buf.vec3(&part.positions, MM_TO_M, Bounds::Recorded);
            let normal = buf.vec3(&normals, 1.0, Bounds::Omitted);
            let indices = buf.indices(&part.triangles);
            let deltas: Vec<Value> = targets
                .targets
                .iter()
                .map(|t| {
                    let delta = t.interior.get(k).map_or(&[][..], Vec::as_slice);
                    let a = buf.vec3(delta, MM_TO_M, Bounds::Recorded);
                    json!({"POSITION": a})
                })
                .collect();
            let mut p = json!({
                "attributes": {"POSITION": position, "NORMAL": normal},
                "indices": indices,
                "material": mouth_material(part.kind),
            });
            if !deltas.is_empty() {
                p["targets"] = json!(deltas);
            }
            p
        })
        .collect();
    let mut mesh = json!({"name": "mouth", "primitives": primitives});
    if !targets.targets.is_empty() {
        mesh["weights"] = json!(vec![0.0; targets.targets.len()]);
        mesh["extras"] = json!({"targetNames": targets.names()});
    }
    Some(mesh)
}

/// The nodes: the root, the face (with its landmark vertices), the mouth's inside when
/// there is one, and one per eye, whose meshes are appended to `meshes`. Also returns the
/// nodes whose morph weights the animations drive (the face, then the mouth).
fn nodes(
    buf: &mut Buffer,
    model: &FaceModel,
    meshes: &mut Vec<Value>,
    mouth: Option<Value>,
) -> (Vec<Value>, Vec<usize>) {
    let landmarks: Map<String, Value> = model
        .landmarks
        .iter()
        .map(|(id, lv)| (id.to_string(), json!(lv.vertex)))
        .collect();
    let mut nodes = vec![
        json!({"name": "head", "children": []}),
        json!({"name": "face", "mesh": 0, "extras": {"landmarks": landmarks}}),
    ];
    let mut weighted = vec![FACE_NODE];
    if let Some(mouth) = mouth {
        meshes.push(mouth);
        nodes.push(json!({"name": "mouth", "mesh": meshes.len() - 1}));
        weighted.push(nodes.len() - 1);
    }
    for (name, eye) in named_eyes(model) {
        meshes.push(eye_mesh(buf, name, &eye));
        let c = eye.centre.0 * MM_TO_M;
        nodes.push(json!({
            "name": name,
            "mesh": meshes.len() - 1,
            "translation": [c.x, c.y, c.z],
        }));
    }
    let children: Vec<usize> = (FACE_NODE..nodes.len()).collect();
    nodes[ROOT_NODE]["children"] = json!(children);
    (nodes, weighted)
}

/// The skin and eye materials. Skin and eyes are dielectrics: metallic 0.
fn materials(config: &ExportConfig) -> [Value; 2] {
    let material = |name: &str, texture: usize, roughness: f64| {
        json!({
            "name": name,
            "pbrMetallicRoughness": {
                "baseColorTexture": {"index": texture},
                "metallicFactor": 0.0,
                "roughnessFactor": roughness,
            },
        })
    };
    let mut skin = material("skin", FACE_TEXTURE, config.skin_roughness);
    // The facemask is an open sheet, seen from behind through the eye openings and at
    // the edges, so it is double-sided; the eyeballs are closed and keep the default.
    skin["doubleSided"] = json!(true);
    [skin, material("eye", EYE_TEXTURE, config.eye_roughness)]
}

/// First material index of the mouth's parts (bag, teeth, tongue), after skin and eye.
const MOUTH_MATERIALS: usize = 2;

/// The material index of an interior part.
fn mouth_material(kind: InteriorKind) -> usize {
    MOUTH_MATERIALS
        + match kind {
            InteriorKind::Bag => 0,
            InteriorKind::Teeth => 1,
            InteriorKind::Tongue => 2,
        }
}

/// The mouth's materials, in [`mouth_material`]'s order: the bag dark and matt and
/// double-sided (it is seen from inside), enamel fairly glossy, the tongue moist. Colours
/// are the renderer's, converted from sRGB to the linear factors glTF wants.
fn mouth_materials() -> [Value; 3] {
    let linear = |c: [u8; 3]| c.map(|v| srgb_to_linear(f64::from(v) / 255.0));
    let material = |name: &str, colour: [u8; 3], roughness: f64| {
        let [r, g, b] = linear(colour);
        json!({
            "name": name,
            "pbrMetallicRoughness": {
                "baseColorFactor": [r, g, b, 1.0],
                "metallicFactor": 0.0,
                "roughnessFactor": roughness,
            },
        })
    };
    let mut bag = material("mouth_cavity", BAG_COLOUR, 1.0);
    bag["doubleSided"] = json!(true);
    [
        bag,
        material("teeth", TEETH_COLOUR, 0.3),
        material("tongue", TONGUE_COLOUR, 0.5),
    ]
}

/// The sRGB transfer function's inverse (IEC 61966-2-1), for a channel in 0..=1.
fn srgb_to_linear(c: f64) -> f64 {
    if c <= 0.04045 {
        c / 12.92
    } else {
        ((c + 0.055) / 1.055).powf(2.4)
    }
}

/// An eyeball mesh around its own centre (the node carries the translation).
fn eye_mesh(buf: &mut Buffer, name: &str, eye: &Eye) -> Value {
    let mesh = eyeball_mesh(eye);
    let centre = eye.centre.0;
    let local: Vec<Vector3<f64>> = mesh.positions.iter().map(|p| p - centre).collect();
    let normals: Vec<Vector3<f64>> = local.iter().map(|p| p / eye.radius).collect();
    let position = buf.vec3(&local, MM_TO_M, Bounds::Recorded);
    let normal = buf.vec3(&normals, 1.0, Bounds::Omitted);
    let texcoord = buf.floats(
        &flat_uv(&mesh.uvs),
        Element::Vec2,
        Bounds::Omitted,
        Some(ARRAY_BUFFER),
    );
    let indices = buf.indices(&mesh.triangles);
    json!({
        "name": name,
        "primitives": [{
            "attributes": {"POSITION": position, "NORMAL": normal, "TEXCOORD_0": texcoord},
            "indices": indices,
            "material": EYE_MATERIAL,
        }],
    })
}

/// One animation per expression on the face node's weights: at each keyframe of
/// [`Sequence::for_expression`] the expression's own target has the keyframe's weight
/// (0 at neutral keys) and every other target 0.
fn animations(
    buf: &mut Buffer,
    input: &ExportInput,
    config: &ExportConfig,
    (first_expression_target, target_count): (usize, usize),
    weighted: &[usize],
) -> Vec<Value> {
    let mut out = Vec::new();
    // The keyframe times are the same for every expression; one input accessor serves all.
    let mut shared_input: Option<(Vec<f32>, usize)> = None;
    for (i, (name, _)) in expression_order(input.expressions).into_iter().enumerate() {
        let seq = Sequence::for_expression(name, config.fps);
        let times: Vec<f32> = seq.keyframes.iter().map(|k| k.time as f32).collect();
        let input_accessor = match &shared_input {
            Some((t, a)) if *t == times => *a,
            _ => {
                let a = buf.floats(&times, Element::Scalar, Bounds::Recorded, None);
                shared_input = Some((times.clone(), a));
                a
            }
        };
        let target = first_expression_target + i;
        let mut values = Vec::new();
        for key in &seq.keyframes {
            let w = if key.expression.as_deref() == Some(name) {
                key.weight.unwrap_or(1.0) as f32
            } else {
                0.0
            };
            let weights = (0..target_count).map(|t| if t == target { w } else { 0.0 });
            match config.interpolation {
                Interpolation::Linear => values.extend(weights),
                Interpolation::SmoothStep => {
                    // In-tangents, values, out-tangents; zero tangents make the cubic
                    // Hermite segment exactly 3s^2 - 2s^3.
                    values.extend(std::iter::repeat_n(0.0, target_count));
                    values.extend(weights);
                    values.extend(std::iter::repeat_n(0.0, target_count));
                }
            }
        }
        let output = buf.floats(&values, Element::Scalar, Bounds::Omitted, None);
        let interpolation = match config.interpolation {
            Interpolation::Linear => "LINEAR",
            Interpolation::SmoothStep => "CUBICSPLINE",
        };
        out.push(json!({
            "name": name,
            "samplers": [{"input": input_accessor, "output": output, "interpolation": interpolation}],
            "channels": weight_channels(weighted),
        }));
    }
    out
}

/// One channel per node in `weighted`, all driving its morph weights from sampler 0.
fn weight_channels(weighted: &[usize]) -> Vec<Value> {
    weighted
        .iter()
        .map(|&node| json!({"sampler": 0, "target": {"node": node, "path": "weights"}}))
        .collect()
}

/// A baked pose track as an animation of the weighted nodes, linear between its frames.
fn track_animation(buf: &mut Buffer, name: &str, baked: &BakedTrack, weighted: &[usize]) -> Value {
    let times: Vec<f32> = baked.times.iter().map(|&t| t as f32).collect();
    let values: Vec<f32> = baked.weights.iter().flatten().map(|&w| w as f32).collect();
    let input = buf.floats(&times, Element::Scalar, Bounds::Recorded, None);
    let output = buf.floats(&values, Element::Scalar, Bounds::Omitted, None);
    json!({
        "name": name,
        "samplers": [{"input": input, "output": output, "interpolation": "LINEAR"}],
        "channels": weight_channels(weighted),
        "extras": {"bakeResidualMm": {
            "mean": mean(&baked.residual_mm),
            "max": baked.residual_mm.iter().copied().fold(0.0, f64::max),
        }},
    })
}

/// The mean of `v` (0 for none).
fn mean(v: &[f64]) -> f64 {
    if v.is_empty() {
        0.0
    } else {
        v.iter().sum::<f64>() / v.len() as f64
    }
}

/// The GLB container: header, JSON chunk padded with spaces, BIN chunk padded with zeros.
fn assemble_glb(mut json: Vec<u8>, mut bin: Vec<u8>) -> Result<Vec<u8>> {
    while !json.len().is_multiple_of(ALIGNMENT) {
        json.push(b' ');
    }
    while !bin.len().is_multiple_of(ALIGNMENT) {
        bin.push(0);
    }
    let total = GLB_HEADER_BYTES + 2 * CHUNK_HEADER_BYTES + json.len() + bin.len();
    let as_u32 = |n: usize| {
        u32::try_from(n).map_err(|_| {
            Error::Setting(format!(
                "the glTF would be {total} bytes, beyond the 4 GiB a GLB can hold"
            ))
        })
    };
    let mut out = Vec::with_capacity(total);
    for word in [GLB_MAGIC, GLB_VERSION, as_u32(total)?] {
        out.extend_from_slice(&word.to_le_bytes());
    }
    out.extend_from_slice(&as_u32(json.len())?.to_le_bytes());
    out.extend_from_slice(&CHUNK_JSON.to_le_bytes());
    out.extend_from_slice(&json);
    out.extend_from_slice(&as_u32(bin.len())?.to_le_bytes());
    out.extend_from_slice(&CHUNK_BIN.to_le_bytes());
    out.extend_from_slice(&bin);
    Ok(out)
}

#[cfg(test)]
#[path = "gltf_rig_tests.rs"]
mod rig_tests;

#[cfg(test)]
mod tests {
    use super::*;
    use crate::anim::expression::ExpressionSet;
    use crate::export::testing;

    /// The JSON and BIN chunks of a GLB.
    pub(super) fn split_glb(bytes: &[u8]) -> (Value, Vec<u8>) {
        let word = |at: usize| u32::from_le_bytes(bytes[at..at + 4].try_into().unwrap());
        assert_eq!(word(0), GLB_MAGIC);
        assert_eq!(word(4), 2);
        assert_eq!(word(8) as usize, bytes.len());
        let json_len = word(12) as usize;
        assert_eq!(word(16), CHUNK_JSON);
        let json: Value = serde_json::from_slice(&bytes[20..20 + json_len]).unwrap();
        let bin_at = 20 + json_len;
        assert_eq!(word(bin_at + 4), CHUNK_BIN);
        let bin_len = word(bin_at) as usize;
        (json, bytes[bin_at + 8..bin_at + 8 + bin_len].to_vec())
    }

    /// The floats of a float accessor (tightly packed, as this writer makes them).
    pub(super) fn read_floats(json: &Value, bin: &[u8], accessor: usize) -> Vec<f32> {
        let a = &json["accessors"][accessor];
        let v = &json["bufferViews"][a["bufferView"].as_u64().unwrap() as usize];
        let off = v["byteOffset"].as_u64().unwrap() as usize;
        let len = v["byteLength"].as_u64().unwrap() as usize;
        bin[off..off + len]
            .chunks_exact(4)
            .map(|c| f32::from_le_bytes(c.try_into().unwrap()))
            .collect()
    }

    fn fixture_glb(set: &ExpressionSet) -> (Value, Vec<u8>) {
        let model = testing::curved_patch_model();
        let tex = testing::patch_texture();
        let bytes = glb_bytes(&ExportInput::new(&model, &tex, set, [70, 110, 150])).unwrap();
        split_glb(&bytes)
    }

    #[test]
    fn the_glb_has_a_target_per_muscle_and_expression_and_an_animation_per_expression() {
        let model = testing::curved_patch_model();
        let set = ExpressionSet::bundled().unwrap();
        let (json, _) = fixture_glb(&set);
        let mesh = &json["meshes"][0];
        let names: Vec<&str> = mesh["extras"]["targetNames"]
            .as_array()
            .unwrap()
            .iter()
            .map(|n| n.as_str().unwrap())
            .collect();
        let mut expected = vec!["left.zygomatic_major", "right.zygomatic_major"];
        expected.extend(crate::anim::expression::SIX_EXPRESSIONS);
        assert_eq!(names, expected);
        let targets = mesh["primitives"][0]["targets"].as_array().unwrap();
        assert_eq!(targets.len(), model.muscles.len() + 6);
        assert_eq!(mesh["weights"].as_array().unwrap().len(), targets.len());
        assert!(mesh["weights"]
            .as_array()
            .unwrap()
            .iter()
            .all(|w| w.as_f64() == Some(0.0)));
        let anims = json["animations"].as_array().unwrap();
        assert_eq!(anims.len(), 6);
        assert_eq!(anims[0]["name"], "happiness");
        let n = model.vertices.len() as u64;
        let attrs = &mesh["primitives"][0]["attributes"];
        for key in ["POSITION", "NORMAL", "TEXCOORD_0"] {
            let a = attrs[key].as_u64().unwrap() as usize;
            assert_eq!(json["accessors"][a]["count"].as_u64(), Some(n), "{key}");
        }
        for t in targets {
            let a = &json["accessors"][t["POSITION"].as_u64().unwrap() as usize];
            assert_eq!(a["count"].as_u64(), Some(n));
            assert!(a["min"].is_array() && a["max"].is_array());
        }
        let idx = mesh["primitives"][0]["indices"].as_u64().unwrap() as usize;
        assert_eq!(
            json["accessors"][idx]["count"].as_u64(),
            Some(3 * model.triangles.len() as u64)
        );
        assert_eq!(
            json["asset"]["generator"],
            format!("facefit {}", env!("CARGO_PKG_VERSION"))
        );
        let node_names: Vec<&str> = json["nodes"]
            .as_array()
            .unwrap()
            .iter()
            .map(|n| n["name"].as_str().unwrap())
            .collect();
        assert_eq!(node_names, ["head", "face", "left_eye", "right_eye"]);
    }

    #[test]
    fn positions_are_metres_and_a_muscle_target_is_its_displacement() {
        let model = testing::curved_patch_model();
        let set = testing::patch_expressions();
        let (json, bin) = fixture_glb(&set);
        let prim = &json["meshes"][0]["primitives"][0];
        let base = read_floats(
            &json,
            &bin,
            prim["attributes"]["POSITION"].as_u64().unwrap() as usize,
        );
        for (i, v) in model.vertices.iter().enumerate() {
            for c in 0..3 {
                // f32 keeps ~7 digits: 1e-7 m = 0.1 micrometre on a ~0.1 m face.
                assert!((f64::from(base[3 * i + c]) - v.0[c] * MM_TO_M).abs() < 1e-7);
            }
        }
        let mut moved = model.positions();
        crate::anim::muscle::apply_muscle(&model.muscles[1], 1.0, &mut moved);
        let delta = read_floats(
            &json,
            &bin,
            prim["targets"][1]["POSITION"].as_u64().unwrap() as usize,
        );
        for (i, (m, p)) in moved.iter().zip(model.positions()).enumerate() {
            for c in 0..3 {
                let expected = (m[c] - p[c]) * MM_TO_M;
                assert!((f64::from(delta[3 * i + c]) - expected).abs() < 1e-9);
            }
        }
    }

    #[test]
    fn an_expression_target_applied_to_the_base_in_the_file_gives_the_deformed_face() {
        let model = testing::curved_patch_model();
        let set = testing::patch_expressions();
        let (json, bin) = fixture_glb(&set);
        let prim = &json["meshes"][0]["primitives"][0];
        let accessor = |v: &Value| v.as_u64().unwrap() as usize;
        let base = read_floats(&json, &bin, accessor(&prim["attributes"]["POSITION"]));
        let smirk = model.muscles.len() + 1;
        assert_eq!(json["meshes"][0]["extras"]["targetNames"][smirk], "smirk");
        let delta = read_floats(&json, &bin, accessor(&prim["targets"][smirk]["POSITION"]));
        let deformed = crate::anim::muscle::deform(&model, &set.expressions["smirk"]);
        let mut largest = 0.0f64;
        for (i, q) in deformed.iter().enumerate() {
            for c in 0..3 {
                let got = f64::from(base[3 * i + c]) + f64::from(delta[3 * i + c]);
                // Two f32 roundings of values up to 0.1 m: ~1e-8 m, i.e. 0.01 micrometre.
                assert!((got - q[c] * MM_TO_M).abs() < 2e-8, "vertex {i}");
            }
            largest = largest.max((q - model.vertices[i].0).norm());
        }
        assert!(largest > 0.5, "the smirk moves the face: {largest} mm");
    }

    #[test]
    fn the_eyes_sit_at_their_centres_in_metres_and_the_textures_decode_back() {
        let model = testing::curved_patch_model();
        let set = testing::patch_expressions();
        let (json, bin) = fixture_glb(&set);
        let left = model.eyes[&crate::geometry::Side::Left].centre.0 * MM_TO_M;
        let t = &json["nodes"][2]["translation"];
        for c in 0..3 {
            assert!((t[c].as_f64().unwrap() - left[c]).abs() < 1e-15);
        }
        let view = &json["bufferViews"][json["images"][0]["bufferView"].as_u64().unwrap() as usize];
        let off = view["byteOffset"].as_u64().unwrap() as usize;
        let len = view["byteLength"].as_u64().unwrap() as usize;
        let png = image::load_from_memory(&bin[off..off + len])
            .unwrap()
            .to_rgb8();
        assert_eq!(png, testing::patch_texture());
    }

    #[test]
    fn each_animation_rises_into_its_own_target_only_and_returns_to_neutral() {
        let model = testing::curved_patch_model();
        let set = testing::patch_expressions();
        let (json, bin) = fixture_glb(&set);
        let anims = json["animations"].as_array().unwrap();
        let names: Vec<&str> = anims.iter().map(|a| a["name"].as_str().unwrap()).collect();
        assert_eq!(names, ["happiness", "smirk"]);
        let targets = model.muscles.len() + 2;
        for (e, anim) in anims.iter().enumerate() {
            let s = &anim["samplers"][0];
            assert_eq!(s["interpolation"], "LINEAR");
            let times = read_floats(&json, &bin, s["input"].as_u64().unwrap() as usize);
            assert_eq!(times, [0.0, 0.8, 1.4, 2.2]);
            let w = read_floats(&json, &bin, s["output"].as_u64().unwrap() as usize);
            assert_eq!(w.len(), 4 * targets);
            for (k, key) in w.chunks_exact(targets).enumerate() {
                for (t, &v) in key.iter().enumerate() {
                    let on = (k == 1 || k == 2) && t == model.muscles.len() + e;
                    assert_eq!(v, if on { 1.0 } else { 0.0 }, "key {k} target {t}");
                }
            }
        }
    }

    #[test]
    fn smoothstep_animations_are_cubic_splines_with_zero_tangents() {
        let model = testing::curved_patch_model();
        let tex = testing::patch_texture();
        let set = testing::patch_expressions();
        let input = ExportInput::new(&model, &tex, &set, [70, 110, 150]);
        let config = ExportConfig {
            interpolation: Interpolation::SmoothStep,
            ..ExportConfig::default()
        };
        let (json, bin) = split_glb(&glb_bytes_with(&input, &config).unwrap());
        let s = &json["animations"][0]["samplers"][0];
        assert_eq!(s["interpolation"], "CUBICSPLINE");
        let w = read_floats(&json, &bin, s["output"].as_u64().unwrap() as usize);
        let targets = model.muscles.len() + 2;
        assert_eq!(w.len(), 3 * 4 * targets);
        // Key 1: in-tangents, values, out-tangents.
        let key1 = &w[3 * targets..6 * targets];
        assert!(key1[..targets].iter().all(|&v| v == 0.0));
        assert_eq!(key1[targets + model.muscles.len()], 1.0);
        assert!(key1[2 * targets..].iter().all(|&v| v == 0.0));
    }

    #[test]
    fn the_same_input_gives_the_same_bytes() {
        let model = testing::curved_patch_model();
        let tex = testing::patch_texture();
        let set = ExpressionSet::bundled().unwrap();
        let input = ExportInput::new(&model, &tex, &set, [70, 110, 150]);
        let a = glb_bytes(&input).unwrap();
        let b = glb_bytes(&input).unwrap();
        assert_eq!(a, b);
        let mut other = input;
        other.iris = [71, 110, 150];
        assert_ne!(
            glb_bytes(&other).unwrap(),
            a,
            "the iris colour reaches the file"
        );
    }

    #[test]
    fn chunks_and_buffer_views_are_four_byte_aligned() {
        let set = testing::patch_expressions();
        let (json, bin) = fixture_glb(&set);
        assert_eq!(bin.len() % 4, 0);
        assert_eq!(
            json["buffers"][0]["byteLength"].as_u64(),
            Some(bin.len() as u64)
        );
        for v in json["bufferViews"].as_array().unwrap() {
            assert_eq!(v["byteOffset"].as_u64().unwrap() % 4, 0);
        }
    }

    #[test]
    fn a_model_without_muscles_or_expressions_has_no_targets_or_animations() {
        let mut model = testing::curved_patch_model();
        model.muscles.clear();
        let tex = testing::patch_texture();
        let mut set = testing::patch_expressions();
        set.expressions.retain(|k, _| k == "neutral");
        let bytes = glb_bytes(&ExportInput::new(&model, &tex, &set, [70, 110, 150])).unwrap();
        let (json, _) = split_glb(&bytes);
        assert!(json.get("animations").is_none());
        assert!(json["meshes"][0]["primitives"][0].get("targets").is_none());
    }
}
