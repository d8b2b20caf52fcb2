//! One subject assembled: identity, expression, appearance, the head's skull, neck, ears
//! and hair around the face mask, the two shots rendered with their lights and backdrops,
//! and the landmark truth projected and checked for visibility.

use super::*;
use crate::model::eyeball::EyeballMesh;
use crate::render::shapes::Shape;
use crate::synth::appearance::HairCut;
use crate::synth::extras::Extras;
use crate::synth::shot::ViewChoice;

pub(super) fn sample_expression(
    rng: &mut Rng,
    config: &SynthConfig,
    library: &ExpressionSet,
) -> Result<Option<(ExpressionChoice, Contractions)>> {
    if !rng.chance(config.expression_probability) {
        return Ok(None);
    }
    let name = SIX_EXPRESSIONS[rng.below(SIX_EXPRESSIONS.len())];
    let [lo, hi] = config.expression_strength;
    let strength = rng.uniform(lo, hi);
    let full = library.get(name)?;
    let contractions = full
        .iter()
        .map(|(k, v)| (k.clone(), v * strength))
        .collect();
    Ok(Some((
        ExpressionChoice {
            name: name.to_owned(),
            strength,
        },
        contractions,
    )))
}

/// The head around the facemask, in the generic model's frame (mm): ellipsoids as
/// (centre, radii). The cranium's front meets the mask's top edge (y 95, z 76) from just
/// behind and stays behind the forehead, the eye openings and the brows; the occiput fills
/// the back of the head down to the nape; the two are one smooth braincase
/// ([`head::Skull`]). A test checks that no head surface covers a landmark in the ideal
/// views.
/// The radii are x, y, z in front of the centre and z behind it: the cranium's front must
/// be long to follow the forehead, its back short for a head length (glabella to
/// opisthocranion) of ~190 mm.
pub(super) const CRANIUM: head::Ellipsoid = ([0.0, 65.0, -35.0], [74.0, 80.0, 118.0, 64.0]);
pub(super) const OCCIPUT: head::Ellipsoid = ([0.0, 20.0, -40.0], [68.0, 75.0, 75.0, 58.0]);
/// The braincase's centre (inside both) and the width of the band where cranium and
/// occiput are rounded into each other, mm (wide enough that the meeting reads as one
/// curve at portrait scale; at most a quarter of it, 4 mm, of bulge, which would bury the
/// ears' roots if larger).
pub(super) const SKULL: head::Skull = head::Skull {
    centre: [0.0, 40.0, -38.0],
    parts: [CRANIUM, OCCIPUT],
    blend_mm: 16.0,
};
/// The neck: ~110 mm wide and ~125 mm deep at mid-height (a ~38 cm circumference), its
/// top far up inside the head so the visible part is nearly a cylinder, leaning forward
/// by [`NECK_TILT`]: its front leaves the throat ~55 mm behind the pogonion, its back
/// meets the occiput at the nape ~20 mm ahead of the head's back.
pub(super) const NECK: head::Ellipsoid = ([0.0, -200.0, -20.0], [55.0, 260.0, 60.0, 78.0]);
/// The neck's forward lean, mm of depth per mm of height (~9 degrees from the vertical:
/// the cervical spine carries the head ahead of the shoulders; with the ellipsoid's
/// widening downwards the front stays nearly upright and the back slopes to the
/// shoulders). 0.3 drew a swan's neck.
pub(super) const NECK_TILT: f64 = 0.15;
/// The height about which the neck leans, mm (mid-neck, under the jaw).
pub(super) const NECK_PIVOT_Y: f64 = -100.0;
/// The throat and the skin under the jaw: fills the profile between the chin and the neck
/// (the facemask stops at the jaw line), just behind the menton, and in the front view
/// only shows below the chin.
pub(super) const THROAT: head::Ellipsoid = ([0.0, -68.0, 10.0], [36.0, 24.0, 60.0, 40.0]);
/// Every head surface the skirt may land on.
pub(super) const SURFACES: [head::Surface; 3] = [
    head::Surface::Skull(SKULL),
    head::Surface::Ellipsoid {
        shape: NECK,
        tilt: NECK_TILT,
        pivot_y: NECK_PIVOT_Y,
    },
    head::Surface::ellipsoid(THROAT),
];
/// The neck's colour relative to the face's skin below the jaw (under the chin it is in
/// shadow; the front view's chin outline needs that contrast), reached from full skin
/// over the heights below (generic y, mm: from the jaw's angle to below the menton).
pub(super) const NECK_SHADE: f64 = 0.85;
pub(super) const NECK_SHADE_Y: [f64; 2] = [-50.0, -85.0];
/// The ear's colour relative to the skin: a little darker and redder (thin, vascular skin).
pub(super) const EAR_TINT: [f64; 3] = [0.95, 0.85, 0.85];
/// Rings and segments of each head surface's mesh, in [`SURFACES`]' order: the braincase
/// 32 x 48, a vertex every ~8 mm up the cranium, fine enough for a smooth silhouette and
/// for the hairline's colour to be interpolated across; the neck, seen only between the
/// jaw and the photo's edge and nearly straight there, and the small throat need fewer
/// (their silhouettes stay within a pixel of the finer meshes' at portrait scale).
pub(super) const SURFACE_RESOLUTION: [(u32, u32); 3] = [(32, 48), (24, 32), (16, 24)];

/// `colour` scaled per channel by `factor`, rounded to 8 bits.
pub(crate) fn tint(colour: [u8; 3], factor: [f64; 3]) -> [u8; 3] {
    [0, 1, 2].map(|k| (f64::from(colour[k]) * factor[k]).round().clamp(0.0, 255.0) as u8)
}

/// The scalp's hairline on the head ellipsoids, generic frame (mm): in front of the ear
/// at the sideburns' lowest point (the face texture's [`appearance::SIDEBURN_Y_MM`]), so
/// the temple and the cheek behind the mask are skin as in a real profile; behind the ear
/// it falls to the nape.
pub(super) const HAIRLINE_FRONT_Y: f64 = appearance::SIDEBURN_Y_MM;
pub(super) const HAIRLINE_NAPE_Y: f64 = -40.0;
/// Depth (z) where the hairline starts to fall towards the nape (the ear's back) and how
/// far behind it reaches the nape, mm.
pub(super) const HAIRLINE_FALL_Z: f64 = -25.0;
pub(super) const HAIRLINE_FALL_MM: f64 = 35.0;
/// Width of the hairline's soft edge, mm: two vertex spacings or more, or the colour's
/// interpolation over the ellipsoid's triangles draws a sawtooth along the nape's line
/// (seen at 6 mm).
pub(super) const HAIRLINE_SOFT_MM: f64 = 16.0;

/// How much hair covers the head ellipsoids at `p` (generic frame): 0 skin, 1 hair.
pub(super) fn scalp_hair(p: &Vector3<f64>) -> f64 {
    let fall = ((HAIRLINE_FALL_Z - p.z) / HAIRLINE_FALL_MM).clamp(0.0, 1.0);
    let line = HAIRLINE_FRONT_Y + (HAIRLINE_NAPE_Y - HAIRLINE_FRONT_Y) * fall;
    ((p.y - line) / HAIRLINE_SOFT_MM + 0.5).clamp(0.0, 1.0)
}

/// The colour a fraction `t` of the way from `a` to `b`, rounded to 8 bits.
pub(crate) fn mix_colour(a: [u8; 3], b: [u8; 3], t: f64) -> [u8; 3] {
    [0, 1, 2].map(|k| {
        (f64::from(a[k]) + t * (f64::from(b[k]) - f64::from(a[k])))
            .round()
            .clamp(0.0, 255.0) as u8
    })
}

/// Noise backdrops are painted at 1 / this of the photo's size and stretched by the
/// renderer: they are smooth, and painting them at full size cost as much as a third of a
/// render.
pub(super) const BACKDROP_REDUCTION: u32 = 2;

/// Gradient backdrops are painted at 1 / this of the photo's size: a linear ramp
/// stretched bilinearly is the ramp again, up to the half level each painted texel was
/// rounded by (and a ramp of ~100 levels over the frame flattening by a fraction of a
/// level in the outermost 4 pixels, where the stretch clamps to the edge texel).
pub(super) const GRADIENT_REDUCTION: u32 = 8;

/// The renderer's background for `backdrop` behind a `width` x `height` photo, painted
/// into `reuse`'s memory where it is an image. A plain backdrop is the renderer's one
/// colour: a plain image stretched is that colour exactly, so the bytes are the same
/// without painting or stretching anything.
pub(super) fn background_for(
    backdrop: &Backdrop,
    width: u32,
    height: u32,
    reuse: Vec<u8>,
) -> Background {
    let reduction = match backdrop {
        Backdrop::Plain { colour } => return Background::Colour(*colour),
        Backdrop::Gradient { .. } => GRADIENT_REDUCTION,
        Backdrop::Noise { .. } => BACKDROP_REDUCTION,
    };
    Background::Image(backdrop_image_into(
        &backdrop.scaled(1.0 / f64::from(reduction)),
        width.div_ceil(reduction),
        height.div_ceil(reduction),
        reuse,
    ))
}

/// Blinn-Phong highlight of skin: faint and broad (the renderer's default).
pub(super) const SKIN_SPECULAR: f64 = 0.08;
pub(super) const SKIN_SHININESS: f64 = 24.0;

pub(super) fn subject(maker: &Synthesiser, seed: u64, index: u64) -> Result<SynthSubject> {
    let (generic, library, config) = (maker.generic, maker.library, &maker.config);
    let id = subject_id(index);
    let mut id_rng = Rng::for_subject(seed, index, Stream::Identity);
    let identity = Identity::sample(&mut id_rng);
    let model = identity.apply(generic);
    let expression = sample_expression(&mut id_rng, config, library)?;
    let posed = posed_face(&model, &expression);
    let mesh = posed.positions();

    let mut look_rng = Rng::for_subject(seed, index, Stream::Appearance);
    let look = Appearance::sample(&mut look_rng, &config.appearance);
    let mut extras_rng = Rng::for_subject(seed, index, Stream::Extras);
    let full_hair = look.has_hair && look.hair_cut == HairCut::Full;
    let extras = Extras::sample(&mut extras_rng, &config.extras, full_hair);
    let texture = maker
        .plan
        .paint_into(&look, Spares::take(&maker.spares.textures));
    let eye_tex = eye_texture(config.eye_texture_size, look.iris);
    let eyes: Vec<_> = posed.eyes.values().map(eyeball_mesh).collect();
    let head = HeadParts::build(maker, &identity, (&look, &extras), &posed, &mesh, &texture);
    let triangles = posed.welded_triangles(&mesh);
    let face = FaceParts {
        mesh: &mesh,
        triangles: &triangles,
        posed: &posed,
        texture: &texture,
        eyes: &eyes,
        eye_texture: &eye_tex,
    };
    let (meshes, closed) = scene_meshes(&face, &head);
    let shots = shoot_views(maker, seed, index, &id, &look, &meshes, closed)?;

    let under_hair = |lid: LandmarkId| maker.plan.under_fringe(&look, lid);
    let photos = &shots.photos;
    let mut truth = truth_file(&id, &posed, photos, &meshes, shots.facing, &under_hair)?;
    let mesh_json: Vec<[f64; 3]> = mesh.iter().map(|p| [p.x, p.y, p.z]).collect();
    truth.set_extra("mesh", json!({ "vertices": mesh_json }))?;
    truth.set_extra(
        "cameras",
        json!({ "front": photos[0].camera, "side": photos[1].camera }),
    )?;
    let record = SubjectRecord {
        config,
        seed,
        index,
        facing: shots.facing,
        identity: &identity,
        expression: expression.as_ref().map(|(e, _)| e),
        look: &look,
        extras: &extras,
        views: &shots.records,
    };
    truth.set_extra("synth", record.json())?;
    // The texture's memory goes to the next subject once nothing draws with it.
    drop(meshes);
    Spares::keep(&maker.spares.textures, texture.into_raw());
    let [front, side] = match <[SynthPhoto; 2]>::try_from(shots.photos) {
        Ok(p) => p,
        Err(_) => return Err(Error::Setting("synth: expected two photos".into())),
    };
    Ok(SynthSubject {
        id,
        photos: [front, side],
        truth,
        mesh,
        model,
    })
}

/// `model` with the expression's contractions applied; the eyes stay where they are.
fn posed_face(
    model: &FaceModel,
    expression: &Option<(ExpressionChoice, Contractions)>,
) -> FaceModel {
    let mut posed = model.clone();
    if let Some((_, k)) = expression {
        for (v, p) in posed.vertices.iter_mut().zip(deform(model, k)) {
            v.0 = p;
        }
        // The eyes do not move with the face's muscles.
        place_pupils(&mut posed);
        posed.sync_landmark_positions();
    }
    posed
}

/// The head around the face mask: the skull, neck and throat surfaces with their vertex
/// colours (then the extras' surfaces: ponytail, clothes), the two ears, and the skirt that
/// joins the mask's border to them.
struct HeadParts {
    surfaces: Vec<(Shape, Vec<[u8; 3]>)>,
    ears: [head::HeadPart; 2],
    skirt: head::HeadPart,
}

impl HeadParts {
    fn build(
        maker: &Synthesiser,
        identity: &Identity,
        (look, extras): (&Appearance, &Extras),
        posed: &FaceModel,
        mesh: &[Vector3<f64>],
        texture: &RgbImage,
    ) -> HeadParts {
        let generic = maker.generic;
        let warp = identity.head_warp(generic);
        // One colour field for every head surface (and the skirt that lands on them), so
        // surfaces meet without a change of paint.
        let scalp = |p: &Vector3<f64>| {
            let [top, bottom] = NECK_SHADE_Y;
            let below = ((top - p.y) / (top - bottom)).clamp(0.0, 1.0);
            let skin = tint(look.skin, [1.0 - below * (1.0 - NECK_SHADE); 3]);
            if look.has_hair {
                mix_colour(skin, look.hair_colour_at(p), scalp_hair(p))
            } else {
                skin
            }
        };
        // The hair stands off the scalp over the crown and the back ([`head::hair_lift`]).
        let lift = |p: &Vector3<f64>| {
            if look.has_hair {
                head::hair_lift(p, scalp_hair(p)) * look.hair_volume_at(p)
            } else {
                0.0
            }
        };
        let flat = |_: &Vector3<f64>| 0.0;
        let mut surfaces: Vec<_> = SURFACES
            .iter()
            .zip(SURFACE_RESOLUTION)
            .map(|(s, (rings, segments))| {
                let lifted: &dyn Fn(&Vector3<f64>) -> f64 = match s {
                    head::Surface::Skull(_) => &lift,
                    head::Surface::Ellipsoid { .. } => &flat,
                };
                s.mesh(rings, segments, &warp, &scalp, lifted)
            })
            .collect();
        for (s, colour, (rings, segments)) in extras.surfaces(look.hair) {
            surfaces.push(s.mesh(rings, segments, &warp, &|_| colour, &flat));
        }
        let ear_colour = tint(look.skin, EAR_TINT);
        let ears = [head::EarSide::Left, head::EarSide::Right].map(|side| {
            let mut e = head::ear(side, ear_colour);
            for p in &mut e.positions {
                *p = warp(p);
            }
            e
        });
        let generic_positions = generic.positions();
        let land = |g: &Vector3<f64>| {
            let (q, n) = head::landing(g, &SURFACES);
            (q, (warp(&q), n))
        };
        let mask = head::Mask {
            posed: mesh,
            generic: &generic_positions,
            triangles: &posed.triangles,
            uvs: &posed.uvs,
            border: &maker.border,
        };
        let skirt = head::skirt(&mask, texture, &land, &scalp);
        HeadParts {
            surfaces,
            ears,
            skirt,
        }
    }
}

/// The posed face's own parts: its mesh, texture and eyes.
struct FaceParts<'a> {
    mesh: &'a [Vector3<f64>],
    /// The mask's triangles to draw: the closed lip seam welded, as the face renderer
    /// draws it.
    triangles: &'a [[u32; 3]],
    posed: &'a FaceModel,
    texture: &'a RgbImage,
    eyes: &'a [EyeballMesh],
    eye_texture: &'a RgbImage,
}

/// Everything the two shots draw: the textured face mask, the eyes, the head's surfaces,
/// the ears and the skirt; and which meshes are closed (the head's ellipsoids, seen from
/// outside: the renderer skips their back faces, half their raster work, without changing
/// a pixel).
fn scene_meshes<'a>(face: &FaceParts<'a>, head: &'a HeadParts) -> (Vec<Mesh<'a>>, Vec<usize>) {
    let mut meshes = vec![Mesh {
        positions: face.mesh,
        triangles: face.triangles,
        material: Material::Textured {
            texture: face.texture,
            uvs: &face.posed.uvs,
        },
        shading: Shading::Lit,
    }];
    for e in face.eyes {
        meshes.push(Mesh {
            positions: &e.positions,
            triangles: &e.triangles,
            material: Material::Textured {
                texture: face.eye_texture,
                uvs: &e.uvs,
            },
            shading: Shading::Lit,
        });
    }
    let first_ellipsoid = meshes.len();
    for (shape, colours) in &head.surfaces {
        meshes.push(Mesh {
            positions: &shape.positions,
            triangles: &shape.triangles,
            material: Material::VertexColours(colours),
            shading: Shading::Lit,
        });
    }
    for part in head.ears.iter().chain(std::iter::once(&head.skirt)) {
        meshes.push(Mesh {
            positions: &part.positions,
            triangles: &part.triangles,
            material: Material::VertexColours(&part.colours),
            shading: Shading::Lit,
        });
    }
    let closed = (first_ellipsoid..first_ellipsoid + head.surfaces.len()).collect();
    (meshes, closed)
}

/// The subject's key and fill light before each view turns them ([`light_for`]).
fn base_lighting(look: &Appearance) -> Lighting {
    Lighting {
        ambient: look.ambient,
        sky: look.sky,
        lights: vec![
            DirectionalLight {
                direction: Vector3::from(look.light_direction),
                intensity: look.light_intensity,
            },
            DirectionalLight {
                direction: Vector3::from(look.light_direction),
                intensity: look.light_intensity * look.fill_ratio,
            },
        ],
        frame: LightFrame::Camera,
        specular: SKIN_SPECULAR,
        shininess: SKIN_SHININESS,
    }
}

/// What one view's shot sampled: the camera, the flaws and the key light's direction.
type ViewRecord = (ViewChoice, Effects, [f64; 3]);

/// The two photos of a subject and what was sampled for them.
struct Shots {
    facing: Facing,
    photos: Vec<SynthPhoto>,
    records: Vec<ViewRecord>,
}

/// Both views rendered, flawed and encoded, each with its own camera, lights and backdrop.
fn shoot_views(
    maker: &Synthesiser,
    seed: u64,
    index: u64,
    id: &str,
    look: &Appearance,
    meshes: &[Mesh],
    closed: Vec<usize>,
) -> Result<Shots> {
    let config = &maker.config;
    let lighting = base_lighting(look);
    let mut cam_rng = Rng::for_subject(seed, index, Stream::Cameras);
    let facing = sample_facing(&mut cam_rng, &config.cameras);
    let mut fx_rng = Rng::for_subject(seed, index, Stream::Effects);
    let mut records = Vec::new();
    let mut photos = Vec::new();
    for (k, view) in View::ALL.into_iter().enumerate() {
        let (camera, choice) = sample_camera(
            &mut cam_rng,
            &config.cameras,
            view,
            facing,
            config.width,
            config.height,
        );
        let effects = Effects::sample(&mut fx_rng, &config.effects);
        let mut settings = RenderSettings {
            supersample: config.supersample,
            lighting: lighting.clone(),
            background: background_for(
                &look.backdrops[k],
                config.width,
                config.height,
                Spares::take(&maker.spares.backdrops),
            ),
            closed_meshes: closed.clone(),
            ..RenderSettings::default()
        };
        let light = light_for(view, facing, look, &config.appearance);
        let fill = fill_for(&light);
        if let [key, fill_light] = settings.lighting.lights.as_mut_slice() {
            key.direction = light;
            fill_light.direction = fill;
        }
        let frame = render_reusing(meshes, &camera, &settings, maker.spares.frame())?;
        if let Background::Image(backdrop) = settings.background {
            Spares::keep(&maker.spares.backdrops, backdrop.into_raw());
        }
        let bytes = flawed_photo(maker, &frame, &effects, id)?;
        records.push((choice, effects, [light.x, light.y, light.z]));
        photos.push(SynthPhoto {
            view,
            file_name: format!("{}.{}", view.name(), config.format.extension()),
            camera,
            frame,
            bytes,
        });
    }
    Ok(Shots {
        facing,
        photos,
        records,
    })
}

/// The rendered frame as the camera records it: the optical low pass, the sampled flaws,
/// then the photo file's bytes.
fn flawed_photo(
    maker: &Synthesiser,
    frame: &Frame,
    effects: &Effects,
    id: &str,
) -> Result<Vec<u8>> {
    let config = &maker.config;
    let flawed = match config.low_pass {
        LowPass::Off => effects.apply(frame.color.clone()),
        LowPass::Binomial => {
            effects.apply(optical_low_pass_into(&frame.color, maker.spares.image()))
        }
    };
    let bytes = encode(
        &flawed,
        config.format,
        effects.jpeg_quality,
        id,
        maker.spares.bytes(),
    )?;
    Spares::keep(&maker.spares.images, flawed.into_raw());
    Ok(bytes)
}

/// The generator's record of one subject in its truth file: how it was made, so that it
/// can be made again and its figures explained.
struct SubjectRecord<'a> {
    config: &'a SynthConfig,
    seed: u64,
    index: u64,
    facing: Facing,
    identity: &'a Identity,
    expression: Option<&'a ExpressionChoice>,
    look: &'a Appearance,
    extras: &'a Extras,
    views: &'a [ViewRecord],
}

impl SubjectRecord<'_> {
    fn json(&self) -> serde_json::Value {
        let config = self.config;
        let views: BTreeMap<&str, serde_json::Value> = View::ALL
            .iter()
            .zip(self.views)
            .map(|(v, (c, e, l))| {
                (
                    v.name(),
                    json!({ "camera": c, "effects": e, "light_direction": l }),
                )
            })
            .collect();
        json!({
            "generator": GENERATOR,
            "seed": self.seed,
            "index": self.index,
            "preset": config.preset,
            "size": [config.width, config.height],
            "format": config.format,
            "texture_size": config.texture_size,
            "supersample": config.supersample,
            "low_pass": config.low_pass,
            "zbuffer_tolerance_mm": visibility::ZBUFFER_TOLERANCE_MM,
            "facing": self.facing,
            "identity": self.identity,
            "expression": self.expression,
            "appearance": self.look,
            "extras": self.extras,
            "views": views,
        })
    }
}

/// The key light of `view` in camera axes: the sampled direction, except that in the
/// profile its sideways part points to where the nose points, by at least
/// [`AppearanceRanges::profile_key_lead`] (the face's front is lit, as portrait
/// photographers light a profile; a profile lit from behind the face loses its features).
pub fn light_for(
    view: View,
    facing: Facing,
    look: &Appearance,
    ranges: &AppearanceRanges,
) -> Vector3<f64> {
    let [x, y, z] = look.light_direction;
    match view {
        View::Front => Vector3::new(x, y, z),
        View::Side => {
            // The nose points to the image's left (-x in camera axes) when facing left.
            let towards_nose = match facing {
                Facing::Left => -1.0,
                Facing::Right => 1.0,
            };
            Vector3::new(towards_nose * (x.abs() + ranges.profile_key_lead), y, z)
        }
    }
}

/// The fill light's direction (camera axes) for the key light `key`: from the camera's
/// other side, `FILL_SIDE` aside and level, as a reflector or second lamp opposite the
/// key fills its shadows.
pub fn fill_for(key: &Vector3<f64>) -> Vector3<f64> {
    let side = if key.x > 0.0 { -1.0 } else { 1.0 };
    Vector3::new(side * FILL_SIDE, 0.0, 1.0)
}

/// The fill light's sideways component (the toward-camera one being 1): about 30 degrees.
pub(super) const FILL_SIDE: f64 = 0.6;
