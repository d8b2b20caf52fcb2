//! Known subjects for tests, benchmarks and the bundled sample: a smooth, known deformation
//! of the generic model, and its landmarks projected into two photos with known
//! projections. Because the truth is exact, the fitter's error against it is pure method
//! error.

use crate::fit::projection::ViewProjection;
use crate::fit::{FitInput, ViewObservations};
use crate::geometry::{Facing, ModelPoint, Side, View};
use crate::landmarks::scheme::{visible_in, LandmarkId, Lateral, Midline};
use crate::model::FaceModel;
use crate::numeric::smoothstep;
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

/// A smooth deformation built from the differences between faces that matter most.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct KnownDeformation {
    /// Relative change of the distance between the eyes (0.08: 8% wider apart).
    pub eye_spacing: f64,
    /// Nose tip moved down, mm (a longer nose).
    pub nose_longer_mm: f64,
    /// Nose tip moved forward, mm (a more projecting nose).
    pub nose_projection_mm: f64,
    /// Relative narrowing of the jaw at the chin's height (0.06: 6% narrower).
    pub jaw_narrower: f64,
    /// The subject's left mouth corner raised, mm (an asymmetric face).
    pub left_mouth_corner_up_mm: f64,
}

impl Default for KnownDeformation {
    /// The deformation of the core issue's acceptance test.
    fn default() -> Self {
        Self {
            eye_spacing: 0.08,
            nose_longer_mm: 3.0,
            nose_projection_mm: 4.0,
            jaw_narrower: 0.06,
            left_mouth_corner_up_mm: 3.0,
        }
    }
}

/// Reach of the eye and nose bumps, mm: about an eye socket's radius, so the change fades
/// out before the next feature.
const EYE_SIGMA_MM: f64 = 18.0;
/// Reach of the nose bump, mm: the nose's half-length.
const NOSE_SIGMA_MM: f64 = 14.0;
/// Reach of the mouth-corner bump, mm.
const MOUTH_SIGMA_MM: f64 = 9.0;

fn gaussian(p: &Vector3<f64>, centre: &Vector3<f64>, sigma: f64) -> f64 {
    (-(p - centre).norm_squared() / (2.0 * sigma * sigma)).exp()
}

impl KnownDeformation {
    /// The displacement field, defined on the generic model's anatomy.
    pub fn field(&self, generic: &FaceModel) -> impl Fn(&Vector3<f64>) -> Vector3<f64> + '_ {
        let d = *self;
        let lm = move |id| generic.landmark_position(id).0;
        let pupils = Side::ALL.map(|s| (s, lm(LandmarkId::Lateral(s, Lateral::Pupil))));
        let nose = lm(LandmarkId::Midline(Midline::Pronasale));
        let mouth = lm(LandmarkId::Lateral(Side::Left, Lateral::Cheilion));
        let stomion_y = lm(LandmarkId::Midline(Midline::Stomion)).y;
        let menton_y = lm(LandmarkId::Midline(Midline::Menton)).y;
        move |p: &Vector3<f64>| {
            let mut out = *p;
            for (side, pupil) in &pupils {
                let shift = side.x_sign() * 0.5 * d.eye_spacing * 2.0 * pupil.x.abs();
                out.x += shift * gaussian(p, pupil, EYE_SIGMA_MM);
            }
            let g = gaussian(p, &nose, NOSE_SIGMA_MM);
            out.y -= d.nose_longer_mm * g;
            out.z += d.nose_projection_mm * g;
            let chin = smoothstep((stomion_y - p.y) / (stomion_y - menton_y));
            out.x -= d.jaw_narrower * p.x * chin;
            out.y += d.left_mouth_corner_up_mm * gaussian(p, &mouth, MOUTH_SIGMA_MM);
            out
        }
    }

    /// The generic model deformed: facemask, muscle ends and eye centres.
    pub fn apply(&self, generic: &FaceModel) -> FaceModel {
        let f = self.field(generic);
        let mut out = generic.clone();
        for v in &mut out.vertices {
            *v = ModelPoint(f(&v.0));
        }
        for m in &mut out.muscles {
            m.head = ModelPoint(f(&m.head.0));
            m.tail = ModelPoint(f(&m.tail.0));
        }
        for e in out.eyes.values_mut() {
            e.centre = ModelPoint(f(&e.centre.0));
        }
        out.sync_landmark_positions();
        out
    }
}

/// Typical projections of 1-megapixel photos of a face: ~4 px/mm, face centred.
pub fn typical_projections(facing: Facing) -> (ViewProjection, ViewProjection) {
    (
        ViewProjection {
            view: View::Front,
            scale: 4.0,
            tu: 400.0,
            tv: 500.0,
            facing: Facing::Left,
        },
        ViewProjection {
            view: View::Side,
            scale: 3.6,
            tu: 420.0,
            tv: 480.0,
            facing,
        },
    )
}

/// The landmarks of `model` as the two photos would show them.
pub fn project_landmarks(
    model: &FaceModel,
    front: &ViewProjection,
    side: &ViewProjection,
) -> FitInput {
    let view = |p: &ViewProjection| ViewObservations {
        points: LandmarkId::all()
            .filter(|id| visible_in(p.view, p.facing, *id))
            .map(|id| (id, p.project(&model.landmark_position(id).0)))
            .collect(),
        facing: p.facing,
    };
    FitInput {
        front: Some(view(front)),
        side: Some(view(side)),
    }
}
