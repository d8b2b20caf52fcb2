//! The front photo's 35 points: face box (cascade), pupils (dark blobs), then every other
//! feature searched locally around where the generic face's proportions put it once the
//! pupils fix position, scale and roll (`prior`). The pupils come first because they are the
//! most distinctive feature of a frontal face; everything else is measured along short rays
//! (`scan`) so one detector's failure cannot drag the others far. Points that a frontal photo
//! shows too weakly to measure (glabella, nasion, pogonion, the nose tip) are placed by the
//! prior re-fitted through all measured points, with a low confidence. The whole photo's
//! reading then has its canthi, nose, mouth and menton placed again, jointly, by the
//! regressor learnt from real photos ([`regress`]).

pub mod brows;
pub mod config;
pub mod eyes;
pub mod face;
pub mod mouth;
pub mod nose;
pub mod outline;
pub mod photo;
pub mod regress;
pub mod roll;

pub use config::{FrontConfig, NostrilPull};

use crate::detect::plane::{Plane, Window};
use crate::detect::prior::{Rotation, ShapePrior, Similarity};
use crate::detect::{Finding, ViewDetection};
use crate::error::{Error, Result};
use crate::geometry::{PixelPoint, Side};
use crate::landmarks::scheme::{LandmarkId, Lateral, Midline};
use face::{FaceBox, SkinModel};
use image::RgbImage;
use std::collections::BTreeMap;
use std::path::Path;

/// Points found so far, in working pixels, with confidences.
pub type Found = BTreeMap<LandmarkId, (PixelPoint, f64)>;

/// What the front detectors share: the working image, its measurements and the prior.
pub struct FrontCtx<'a> {
    /// Tunables.
    pub cfg: &'a FrontConfig,
    /// The working (downscaled) photo.
    pub rgb: &'a RgbImage,
    /// Its luma.
    pub gray: Plane,
    /// The face's skin colours.
    pub skin: SkinModel,
    /// Smoothed skin mask (1 skin, 0 not) around the face.
    pub skin_mask: Window,
    /// The generic face's front view.
    pub prior: &'a ShapePrior,
    /// Generic (mm) to working pixels.
    pub sim: Similarity,
    /// Expected outer-eye-corner distance in working pixels.
    pub iod: f64,
    /// Unit vector towards the subject's left (image +x when upright).
    pub axis: (f64, f64),
    /// Unit vector down the face.
    pub down: (f64, f64),
    /// Operator-placed points of this view, in working pixels.
    pub manual: &'a BTreeMap<LandmarkId, PixelPoint>,
    /// The face's vertical proportion relative to the generic one (paper eq. 3's h/w
    /// ratio), measured as eyes-to-nose height once the nose is found; 1 before.
    pub vertical: f64,
}

impl FrontCtx<'_> {
    /// Where the prior puts `id`.
    pub fn expect(&self, id: LandmarkId) -> PixelPoint {
        self.sim.apply(self.prior.get(id))
    }

    /// Where the prior puts `id` relative to `anchor` found at `at`.
    pub fn expect_from(&self, id: LandmarkId, anchor: LandmarkId, at: PixelPoint) -> PixelPoint {
        let (a, b) = (self.expect(id), self.expect(anchor));
        let (ox, oy) = (a.x - b.x, a.y - b.y);
        // The offset's component down the face is scaled by the measured proportion.
        let along = ox * self.down.0 + oy * self.down.1;
        let extra = (self.vertical - 1.0) * along;
        PixelPoint::new(
            at.x + ox + extra * self.down.0,
            at.y + oy + extra * self.down.1,
        )
    }

    /// An operator's placement of `id`, if any.
    pub fn fixed(&self, id: LandmarkId) -> Option<PixelPoint> {
        self.manual.get(&id).copied()
    }

    /// The midline point level with `p` (its projection on the prior's symmetry axis).
    pub fn midline_at(&self, p: PixelPoint) -> PixelPoint {
        let o = self.sim.apply((0.0, 0.0));
        let t = (p.x - o.x) * self.down.0 + (p.y - o.y) * self.down.1;
        PixelPoint::new(o.x + t * self.down.0, o.y + t * self.down.1)
    }
}

/// Bounds of the measured vertical proportion: adult faces' eye-to-nose height varies by
/// about +-20% at a given eye spacing; beyond +-35% the measurement is the error.
const VERTICAL_BOUNDS: (f64, f64) = (0.65, 1.35);

/// Eyes-to-subnasale height found over the prior's (1 when either is missing).
fn vertical_proportion(ctx: &FrontCtx<'_>, found: &Found) -> f64 {
    let sn = LandmarkId::Midline(Midline::Subnasale);
    let (Some(a), Some(b), Some(s)) = (
        found.get(&pupil_id(Side::Right)),
        found.get(&pupil_id(Side::Left)),
        found.get(&sn),
    ) else {
        return 1.0;
    };
    let eye_mid = PixelPoint::new((a.0.x + b.0.x) / 2.0, (a.0.y + b.0.y) / 2.0);
    let measured = (s.0.x - eye_mid.x) * ctx.down.0 + (s.0.y - eye_mid.y) * ctx.down.1;
    let (pa, pb, ps) = (
        ctx.expect(pupil_id(Side::Right)),
        ctx.expect(pupil_id(Side::Left)),
        ctx.expect(sn),
    );
    let prior =
        (ps.x - (pa.x + pb.x) / 2.0) * ctx.down.0 + (ps.y - (pa.y + pb.y) / 2.0) * ctx.down.1;
    if prior <= 0.0 {
        return 1.0;
    }
    (measured / prior).clamp(VERTICAL_BOUNDS.0, VERTICAL_BOUNDS.1)
}

fn pupil_id(side: Side) -> LandmarkId {
    LandmarkId::Lateral(side, Lateral::Pupil)
}

/// The face the cascades found, in a crop's pixels.
#[derive(Clone, Copy, Debug)]
pub struct FaceFound<'a> {
    /// The face box.
    pub face: FaceBox,
    /// The eye cascade's boxes that confirmed it; empty to search for them in the crop.
    pub eyes: &'a [FaceBox],
}

/// Detects the 35 front points on a photo crop in which `found.face` is the face box.
/// Positions are in the crop's pixels.
///
/// # Errors
/// [`Error::NoFace`] naming `photo` when no pair of eyes is found in the box;
/// [`Error::Blur`] when OpenCV refuses a blur.
pub fn detect_front(
    rgb: &RgbImage,
    found_face: &FaceFound<'_>,
    photo: &Path,
    manual: &BTreeMap<LandmarkId, PixelPoint>,
    prior: &ShapePrior,
    cfg: &FrontConfig,
) -> Result<ViewDetection> {
    let gray = Plane::luma(rgb);
    let warnings = Vec::new();
    let face = found_face.face;
    let (mut found, skin) = find_pupils(rgb, &gray, found_face, photo, manual, cfg)?;
    let anchors: Vec<_> = found
        .iter()
        .map(|(id, (p, _))| (*id, *p, 1.0))
        .chain(manual.iter().map(|(id, p)| (*id, *p, 1.0)))
        .collect();
    let sim = prior
        .align(&anchors, Rotation::Fitted)
        .ok_or_else(|| Error::NoFace(photo.to_path_buf()))?;
    let exo = |s| prior.get(LandmarkId::Lateral(s, Lateral::Exocanthion));
    let (a, b) = (exo(Side::Left), exo(Side::Right));
    let iod = sim.scale() * (a.0 - b.0).hypot(a.1 - b.1);
    let angle = sim.angle();
    let ctx = FrontCtx {
        cfg,
        rgb,
        skin,
        skin_mask: skin.mask(
            rgb,
            cfg.skin_sigma * iod,
            (
                face.x - cfg.mask_margin * face.w,
                face.y - cfg.mask_margin * face.h,
                face.x + (1.0 + cfg.mask_margin) * face.w,
                face.y + (1.0 + cfg.mask_margin) * face.h,
            ),
        )?,
        gray: gray.blurred(cfg.edge_half * iod / 4.0)?,
        prior,
        sim,
        iod,
        axis: (angle.cos(), angle.sin()),
        down: (-angle.sin(), angle.cos()),
        manual,
        vertical: 1.0,
    };
    let mut ctx = ctx;
    eyes::eye_corners_and_lids(&ctx, &mut found)?;
    brows::brows(&ctx, &mut found);
    nose::nose(&ctx, &mut found)?;
    ctx.vertical = vertical_proportion(&ctx, &found);
    let open = mouth::mouth(&ctx, &mut found)?;
    outline::outline(&ctx, &mut found);
    let mut d = placed_by_prior(ctx, found, warnings);
    if open {
        d.anchored = [
            Midline::Stomion,
            Midline::LabraleSuperius,
            Midline::LabraleInferius,
        ]
        .into_iter()
        .map(LandmarkId::Midline)
        .collect();
    }
    Ok(d)
}

/// The measured points with those left (glabella, nasion, pogonion and any missing) placed
/// by the prior re-fitted through everything measured.
fn placed_by_prior(ctx: FrontCtx<'_>, mut found: Found, warnings: Vec<String>) -> ViewDetection {
    let (cfg, prior, sim) = (ctx.cfg, ctx.prior, ctx.sim);
    // The prior re-fitted through everything measured, for the points left.
    let measured: Vec<_> = found.iter().map(|(id, (p, c))| (*id, *p, *c)).collect();
    let sim2 = prior.align(&measured, Rotation::Fitted).unwrap_or(sim);
    let ctx2 = FrontCtx { sim: sim2, ..ctx };
    let fit_conf = cfg.prior_confidence;
    for m in [Midline::Glabella, Midline::Nasion, Midline::Pogonion] {
        let id = LandmarkId::Midline(m);
        let p = ctx2.fixed(id).unwrap_or_else(|| ctx2.expect(id));
        found.insert(
            id,
            (
                p,
                if ctx2.fixed(id).is_some() {
                    1.0
                } else {
                    fit_conf
                },
            ),
        );
    }
    let points = LandmarkId::all()
        .map(|id| {
            let (p, c) = found
                .get(&id)
                .copied()
                .unwrap_or((ctx2.expect(id), fit_conf));
            (
                id,
                Finding::Seen {
                    position: p,
                    confidence: c,
                },
            )
        })
        .collect();
    ViewDetection {
        points,
        facing: None,
        facing_confidence: None,
        warnings,
        ..ViewDetection::default()
    }
}

/// The pupils (an operator's at confidence 1) and the skin model learnt from the face,
/// the eye boxes searched in the crop when the cascades gave none.
///
/// # Errors
/// [`Error::NoFace`] naming `photo` when no pair of eyes is found in the box;
/// [`Error::Blur`] when OpenCV refuses a blur.
fn find_pupils(
    rgb: &RgbImage,
    gray: &Plane,
    found_face: &FaceFound<'_>,
    photo: &Path,
    manual: &BTreeMap<LandmarkId, PixelPoint>,
    cfg: &FrontConfig,
) -> Result<(Found, SkinModel)> {
    let fixed = [
        manual.get(&pupil_id(Side::Right)).copied(),
        manual.get(&pupil_id(Side::Left)).copied(),
    ];
    let face = found_face.face;
    let eye_boxes = if found_face.eyes.is_empty() {
        face::find_eyes(gray, &face, &cfg.face)?
    } else {
        found_face.eyes.to_vec()
    };
    // The skin model comes first: the pupils' whites are judged against the skin.
    let skin = SkinModel::learn(rgb, &face, &cfg.face);
    let Some(eyes) = eyes::pupils(gray, &face, cfg, fixed, &eye_boxes, skin.mean_luma())? else {
        return Err(Error::NoFace(photo.to_path_buf()));
    };
    let mut found = Found::new();
    for (side, (p, c)) in [Side::Right, Side::Left].into_iter().zip(eyes) {
        let c = if manual.contains_key(&pupil_id(side)) {
            1.0
        } else {
            c
        };
        found.insert(pupil_id(side), (p, c));
    }
    Ok((found, skin))
}
