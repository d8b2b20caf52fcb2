//! Random, plausible people: smooth deformations of the generic model that keep its
//! topology, drawn as z-scores of published adult anthropometric measures.
//!
//! Each measure is a z-score (standard normal, clamped to the population's plausible
//! range) times the measure's standard deviation as a fraction or in millimetres, from
//! Farkas' head-and-face norms for North American adults (Farkas 1994, "Anthropometry of
//! the Head and Face"; men and women pooled, rounded). The five measures that
//! [`crate::sample::known::KnownDeformation`] already models (eye spacing, nose length and
//! projection, jaw width, mouth-corner asymmetry) are drawn into it and reused; the rest
//! are Gaussian-windowed stretches about their feature, so every change fades out before
//! the next feature and the mesh never folds. A global scale spans the size difference
//! between small and large adults.

use super::rng::Rng;
use crate::geometry::{ModelPoint, Side};
use crate::landmarks::scheme::{LandmarkId, Lateral, Midline};
use crate::model::{Eye, FaceModel};
use crate::sample::known::KnownDeformation;
use nalgebra::Vector3;
use serde::Serialize;

/// Relative SD of the bizygomatic face width (zy-zy 137 +- 7 mm, ~5%).
const FACE_WIDTH_SD: f64 = 0.05;
/// Relative SD of the lower face height below the nasion (n-gn 121 +- 7 mm, ~6%).
const FACE_HEIGHT_SD: f64 = 0.06;
/// Relative SD of the interpupillary distance (~63 +- 3.5 mm, ~5.5%).
const EYE_SPACING_SD: f64 = 0.055;
/// Relative SD of the palpebral fissure length (ex-en 30 +- 1.5 mm, 5%).
const EYE_WIDTH_SD: f64 = 0.05;
/// Relative SD of the palpebral fissure height (~10 +- 1.2 mm, 12%).
const EYE_HEIGHT_SD: f64 = 0.12;
/// SD of the nose length (n-sn 53 +- 4 mm), mm.
const NOSE_LENGTH_SD_MM: f64 = 4.0;
/// Relative SD of the nose width (al-al 35 +- 3 mm, ~9%).
const NOSE_WIDTH_SD: f64 = 0.09;
/// SD of the nasal tip projection (sn-prn 20 +- 2.5 mm), mm.
const NOSE_PROJECTION_SD_MM: f64 = 2.5;
/// Relative SD of the vermilion heights (upper 8 +- 1.5, lower 9 +- 1.7 mm, ~18%).
const LIP_THICKNESS_SD: f64 = 0.18;
/// Relative SD of the mouth width (ch-ch 52 +- 4 mm, ~8%).
const MOUTH_WIDTH_SD: f64 = 0.08;
/// SD of the chin's projection (soft-tissue pogonion ahead of the lips), mm.
const CHIN_PROJECTION_SD_MM: f64 = 3.0;
/// Relative SD of the bigonial jaw width (go-go 100 +- 7 mm, 7%).
const JAW_WIDTH_SD: f64 = 0.07;
/// Relative SD of overall head size (head height 230 +- 11 mm, ~5%).
const GLOBAL_SCALE_SD: f64 = 0.05;
/// SD of the left-right height difference of the mouth corners and of the eyes, mm: the
/// visible asymmetry of ordinary faces is one or two millimetres.
const ASYMMETRY_SD_MM: f64 = 0.8;
/// z-scores are clamped here: +-2 SD covers 95% of adults, the brief's span.
const Z_LIMIT: f64 = 2.0;

/// Reach of the eye-shape stretch, mm: the eye opening's half-width, so lids and canthi
/// move but the brow and cheek hardly do.
const EYE_SIGMA_MM: f64 = 14.0;
/// Reach of the nose-width stretch, mm: about the alare's distance from the midline, where
/// the stretch is then largest.
const NOSE_WIDTH_SIGMA_MM: f64 = 16.0;
/// Reach of the mouth-width stretch, mm: about the cheilion's distance from the midline.
const MOUTH_WIDTH_SIGMA_MM: f64 = 24.0;
/// Reach of the lip-thickness stretch, mm: the lips' height.
const LIP_SIGMA_MM: f64 = 14.0;
/// Reach of the chin push, mm.
const CHIN_SIGMA_MM: f64 = 16.0;
/// Reach of the eye-height asymmetry, mm (the whole orbit moves).
const ORBIT_SIGMA_MM: f64 = 20.0;

/// A Gaussian window about `centre`, normalised to 1 at `anchor`: a stretch by k times
/// this window changes the anchor's distance from the centre by exactly k, so a z-score
/// maps to the measure's SD at the landmark that defines it. (The sigmas above are at least
/// the anchor's distance, so the window never exceeds 1 / e^(1/2) / its anchor value and
/// the stretch stays monotonic: no fold.)
struct Window {
    centre: Vector3<f64>,
    sigma: f64,
    scale: f64,
}

impl Window {
    fn new(centre: Vector3<f64>, sigma: f64, anchor: Vector3<f64>) -> Window {
        Window {
            centre,
            sigma,
            scale: 1.0 / gaussian(&anchor, &centre, sigma),
        }
    }

    fn at(&self, p: &Vector3<f64>) -> f64 {
        self.scale * gaussian(p, &self.centre, self.sigma)
    }
}

/// One person's shape: z-scores of each measure (recorded in truth.json's `synth`).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Identity {
    /// Face width.
    pub face_width: f64,
    /// Lower face height.
    pub face_height: f64,
    /// Interpupillary distance.
    pub eye_spacing: f64,
    /// Eye opening width.
    pub eye_width: f64,
    /// Eye opening height.
    pub eye_height: f64,
    /// Nose length.
    pub nose_length: f64,
    /// Nose width.
    pub nose_width: f64,
    /// Nose projection.
    pub nose_projection: f64,
    /// Lip thickness.
    pub lip_thickness: f64,
    /// Mouth width.
    pub mouth_width: f64,
    /// Chin projection.
    pub chin_projection: f64,
    /// Jaw width.
    pub jaw_width: f64,
    /// Overall size.
    pub scale: f64,
    /// Mouth-corner asymmetry (left up when positive).
    pub mouth_asymmetry: f64,
    /// Eye-height asymmetry (left eye up when positive).
    pub eye_asymmetry: f64,
}

impl Identity {
    /// The generic face itself (every z-score zero).
    pub fn average() -> Identity {
        Identity {
            face_width: 0.0,
            face_height: 0.0,
            eye_spacing: 0.0,
            eye_width: 0.0,
            eye_height: 0.0,
            nose_length: 0.0,
            nose_width: 0.0,
            nose_projection: 0.0,
            lip_thickness: 0.0,
            mouth_width: 0.0,
            chin_projection: 0.0,
            jaw_width: 0.0,
            scale: 0.0,
            mouth_asymmetry: 0.0,
            eye_asymmetry: 0.0,
        }
    }

    /// A random person, every z-score standard normal clamped to +-2 SD.
    pub fn sample(rng: &mut Rng) -> Identity {
        let mut z = || rng.clamped_normal(Z_LIMIT);
        Identity {
            face_width: z(),
            face_height: z(),
            eye_spacing: z(),
            eye_width: z(),
            eye_height: z(),
            nose_length: z(),
            nose_width: z(),
            nose_projection: z(),
            lip_thickness: z(),
            mouth_width: z(),
            chin_projection: z(),
            jaw_width: z(),
            scale: z(),
            mouth_asymmetry: z(),
            eye_asymmetry: z(),
        }
    }

    /// The part of the deformation [`KnownDeformation`] already models.
    fn known(&self) -> KnownDeformation {
        KnownDeformation {
            eye_spacing: self.eye_spacing * EYE_SPACING_SD,
            nose_longer_mm: self.nose_length * NOSE_LENGTH_SD_MM,
            nose_projection_mm: self.nose_projection * NOSE_PROJECTION_SD_MM,
            jaw_narrower: -self.jaw_width * JAW_WIDTH_SD,
            left_mouth_corner_up_mm: self.mouth_asymmetry * ASYMMETRY_SD_MM,
        }
    }

    /// The generic model turned into this person: facemask, muscle ends (their falloff
    /// radii scaled with the head) and eyes. Each eyeball is moved with the face and
    /// scaled with the head, and shrunk about its front pole when the eye (endocanthion to
    /// exocanthion) is narrower than the head's scale makes it: a ball kept at the head's
    /// scale in an eye 2 SD narrower stood out past the lids' corners as a block of white
    /// and hid the exocanthia from the truth.
    pub fn apply(&self, generic: &FaceModel) -> FaceModel {
        let known = self.known();
        let first = known.field(generic);
        let second = self.extra_field(generic);
        let scale = 1.0 + self.scale * GLOBAL_SCALE_SD;
        let f = |p: &Vector3<f64>| second(&first(p)) * scale;
        let mut out = generic.clone();
        for v in &mut out.vertices {
            *v = ModelPoint(f(&v.0));
        }
        for m in &mut out.muscles {
            m.head = ModelPoint(f(&m.head.0));
            m.tail = ModelPoint(f(&m.tail.0));
            m.fs *= scale;
            m.fe *= scale;
        }
        out.sync_landmark_positions();
        let eyes: Vec<_> = generic
            .eyes
            .iter()
            .map(|(side, eye)| {
                let l = |p| LandmarkId::Lateral(*side, p);
                let width = |m: &FaceModel| {
                    m.landmark_position(l(Lateral::Exocanthion))
                        .distance(m.landmark_position(l(Lateral::Endocanthion)))
                };
                // The ball at the head's scale, unless the eye is narrower than that
                // scale makes it: a wide eye shows more of the same ball (irises vary
                // little between adults), a narrow one needs a smaller ball to hold its
                // corners. A smaller ball shrinks behind its front pole, so the pupil
                // stays where the face put it.
                let ratio = (width(&out) / width(generic).max(f64::EPSILON)).min(scale);
                let pole = f(&eye.centre.0) + Vector3::new(0.0, 0.0, eye.radius * scale);
                let radius = eye.radius * ratio;
                let ball = Eye {
                    centre: ModelPoint(pole - Vector3::new(0.0, 0.0, radius)),
                    radius,
                };
                (*side, ball)
            })
            .collect();
        out.eyes.extend(eyes);
        place_pupils(&mut out);
        out.sync_landmark_positions();
        out
    }

    /// The bulk of the deformation (face width, lower-face height, overall size) for the
    /// meshes around the face (back of the head, hair, neck), which have no landmarks of
    /// their own but must keep fitting the face.
    pub fn head_warp(&self, generic: &FaceModel) -> impl Fn(&Vector3<f64>) -> Vector3<f64> {
        let nasion_y = generic
            .landmark_position(LandmarkId::Midline(Midline::Nasion))
            .y();
        let width = self.face_width * FACE_WIDTH_SD;
        let height = self.face_height * FACE_HEIGHT_SD;
        let scale = 1.0 + self.scale * GLOBAL_SCALE_SD;
        move |p: &Vector3<f64>| {
            let mut out = *p;
            out.x += width * p.x;
            if p.y < nasion_y {
                out.y += height * (p.y - nasion_y);
            }
            out * scale
        }
    }

    /// The measures `KnownDeformation` lacks, as one smooth field on the generic anatomy.
    fn extra_field(&self, generic: &FaceModel) -> impl Fn(&Vector3<f64>) -> Vector3<f64> {
        let lm = |id| generic.landmark_position(id).0;
        let left = |l| lm(LandmarkId::Lateral(Side::Left, l));
        let nasion = lm(LandmarkId::Midline(Midline::Nasion));
        let subnasale = lm(LandmarkId::Midline(Midline::Subnasale));
        let stomion = lm(LandmarkId::Midline(Midline::Stomion));
        let pogonion = lm(LandmarkId::Midline(Midline::Pogonion));
        let alare = left(Lateral::Alare);
        let nose_base = Vector3::new(0.0, alare.y, subnasale.z);
        let eyes = Side::ALL.map(|s| {
            let pupil = lm(LandmarkId::Lateral(s, Lateral::Pupil));
            let exo = lm(LandmarkId::Lateral(s, Lateral::Exocanthion));
            let upper = lm(LandmarkId::Lateral(s, Lateral::PalpebraleSuperius));
            (
                s,
                pupil,
                Window::new(pupil, EYE_SIGMA_MM, exo),
                Window::new(pupil, EYE_SIGMA_MM, upper),
            )
        });
        let nose = Window::new(nose_base, NOSE_WIDTH_SIGMA_MM, alare);
        let mouth = Window::new(stomion, MOUTH_WIDTH_SIGMA_MM, left(Lateral::Cheilion));
        let lip = Window::new(
            stomion,
            LIP_SIGMA_MM,
            lm(LandmarkId::Midline(Midline::LabraleSuperius)),
        );
        let width = self.face_width * FACE_WIDTH_SD;
        let height = self.face_height * FACE_HEIGHT_SD;
        let eye_w = self.eye_width * EYE_WIDTH_SD;
        let eye_h = self.eye_height * EYE_HEIGHT_SD;
        let nose_w = self.nose_width * NOSE_WIDTH_SD;
        let lips = self.lip_thickness * LIP_THICKNESS_SD;
        let mouth_w = self.mouth_width * MOUTH_WIDTH_SD;
        let chin = self.chin_projection * CHIN_PROJECTION_SD_MM;
        let eye_up = self.eye_asymmetry * ASYMMETRY_SD_MM * 0.5;
        move |p: &Vector3<f64>| {
            let mut out = *p;
            // Whole-face width, then the lower face's height below the nasion.
            out.x += width * p.x;
            if p.y < nasion.y {
                out.y += height * (p.y - nasion.y);
            }
            for (side, pupil, across, up) in &eyes {
                out.x += eye_w * (p.x - pupil.x) * across.at(p);
                out.y += eye_h * (p.y - pupil.y) * up.at(p);
                out.y += side.x_sign() * eye_up * gaussian(p, pupil, ORBIT_SIGMA_MM);
            }
            out.x += nose_w * p.x * nose.at(p);
            out.x += mouth_w * p.x * mouth.at(p);
            out.y += lips * (p.y - stomion.y) * lip.at(p);
            out.z += chin * gaussian(p, &pogonion, CHIN_SIGMA_MM);
            out
        }
    }
}

/// Puts each `*.pupil` vertex at its eyeball's front pole (+z), as the generic model does.
pub fn place_pupils(model: &mut FaceModel) {
    for side in Side::ALL {
        if let Some(eye) = model.eyes.get(&side).copied() {
            let v = model.landmark_vertex(LandmarkId::Lateral(side, Lateral::Pupil));
            model.vertices[v] = ModelPoint(eye.centre.0 + Vector3::new(0.0, 0.0, eye.radius));
        }
    }
}

fn gaussian(p: &Vector3<f64>, centre: &Vector3<f64>, sigma: f64) -> f64 {
    (-(p - centre).norm_squared() / (2.0 * sigma * sigma)).exp()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::generic::bundled_generic;

    fn distance(m: &FaceModel, a: LandmarkId, b: LandmarkId) -> f64 {
        m.landmark_position(a).distance(m.landmark_position(b))
    }

    #[test]
    fn the_average_identity_is_the_generic_face() {
        let g = bundled_generic().unwrap();
        let m = Identity::average().apply(&g);
        for (a, b) in m.vertices.iter().zip(&g.vertices) {
            assert!(a.distance(*b) < 1e-9);
        }
    }

    #[test]
    fn a_two_sd_nose_is_wider_and_the_mesh_does_not_fold() {
        let g = bundled_generic().unwrap();
        let wide = Identity {
            nose_width: 2.0,
            ..Identity::average()
        };
        let m = wide.apply(&g);
        let al = |m: &FaceModel| {
            distance(
                m,
                LandmarkId::Lateral(Side::Left, Lateral::Alare),
                LandmarkId::Lateral(Side::Right, Lateral::Alare),
            )
        };
        let ratio = al(&m) / al(&g);
        assert!(ratio > 1.1 && ratio < 1.2, "{ratio}");
        // No triangle turns over in the front view (its normal keeps the sign of its z).
        let flips = triangle_flips(&g, &m);
        assert_eq!(flips, 0);
    }

    fn triangle_flips(a: &FaceModel, b: &FaceModel) -> usize {
        let n = |m: &FaceModel, t: &[u32; 3]| {
            let [p, q, r] = t.map(|i| m.vertices[i as usize].0);
            (q - p).cross(&(r - p))
        };
        a.triangles
            .iter()
            .filter(|t| n(a, t).dot(&n(b, t)) <= 0.0)
            .count()
    }

    #[test]
    fn a_narrow_eyes_ball_stays_behind_its_corners_and_a_wide_eye_keeps_the_heads_ball() {
        let g = bundled_generic().unwrap();
        // How far a canthus lies outside its model's ball, mm (negative: inside it, so
        // the ball shows past the corner).
        let clearance = |m: &FaceModel, side: Side, point: Lateral| {
            let eye = m.eyes[&side];
            m.landmark_position(LandmarkId::Lateral(side, point))
                .distance(eye.centre)
                - eye.radius
        };
        let narrow = Identity {
            face_width: -Z_LIMIT,
            eye_width: -Z_LIMIT,
            ..Identity::average()
        };
        let m = narrow.apply(&g);
        for side in Side::ALL {
            for point in [Lateral::Exocanthion, Lateral::Endocanthion] {
                let c = clearance(&m, side, point);
                assert!(
                    c >= clearance(&g, side, point).min(0.0),
                    "{side:?} {point:?} {c}"
                );
            }
            assert!(m.eyes[&side].radius < g.eyes[&side].radius);
        }
        let wide = Identity {
            eye_width: Z_LIMIT,
            ..Identity::average()
        };
        let m = wide.apply(&g);
        for side in Side::ALL {
            assert_eq!(m.eyes[&side].radius, g.eyes[&side].radius);
        }
    }

    #[test]
    fn extreme_people_keep_a_valid_unfolded_mesh_and_pupils_on_their_eyes() {
        let g = bundled_generic().unwrap();
        let mut rng = Rng::from_seed(11);
        for _ in 0..20 {
            let mut id = Identity::sample(&mut rng);
            // Push every measure to the edge of the range.
            id.face_width = id.face_width.signum() * Z_LIMIT;
            id.eye_width = id.eye_width.signum() * Z_LIMIT;
            id.lip_thickness = id.lip_thickness.signum() * Z_LIMIT;
            let m = id.apply(&g);
            m.validate(std::path::Path::new("synthetic")).unwrap();
            assert_eq!(triangle_flips(&g, &m), 0, "{id:?}");
            for side in Side::ALL {
                let eye = m.eyes[&side];
                let pupil = m.landmark_position(LandmarkId::Lateral(side, Lateral::Pupil));
                assert!((pupil.distance(eye.centre) - eye.radius).abs() < 1e-9);
            }
        }
    }

    #[test]
    fn global_scale_scales_the_interocular_distance() {
        let g = bundled_generic().unwrap();
        let big = Identity {
            scale: 2.0,
            ..Identity::average()
        };
        let ex = |m: &FaceModel| {
            distance(
                m,
                LandmarkId::Lateral(Side::Left, Lateral::Exocanthion),
                LandmarkId::Lateral(Side::Right, Lateral::Exocanthion),
            )
        };
        let ratio = ex(&big.apply(&g)) / ex(&g);
        assert!(
            (ratio - (1.0 + 2.0 * GLOBAL_SCALE_SD)).abs() < 1e-9,
            "{ratio}"
        );
    }
}
