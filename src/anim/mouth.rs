//! The jaw and the lips' parting, the mouth's two controls beyond the muscles.
//!
//! **Jaw.** The mandible rotates about the axis through both temporomandibular joints (the
//! condyles) and slides a little forward and down as it opens, as the condyle rides onto
//! the articular eminence. There is no ear landmark, so each condyle is placed in the
//! face's own frame ([`FaceFrame`]) from the zygions (the joint lies just below and behind
//! the zygomatic arch, about three quarters of the bizygomatic width apart) and the face
//! height, all in proportion to the face: a face fitted 10% larger turns about an axis 10%
//! further from its chin, so the same degrees open it 10% wider. A vertex of jaw weight `w`
//! turns by `w` times the angle and slides `w` times the slide, so the weights' smooth fade
//! into the cheeks stretches the skin rather than tearing it.
//!
//! **Lips.** The upper lip's side of the seam moves up and the lower lip's down, by the
//! lip weights times [`LIP_PARTING_MM`] scaled to the face, in the face's frame, before
//! the jaw turns (so the lower lip's parting turns with the jaw).

use crate::anim::frame::FaceFrame;
use crate::model::FaceModel;
use nalgebra::{Rotation3, Unit, Vector3};

/// Each condyle's distance from the midline, as a fraction of half the bizygomatic width:
/// the intercondylar distance (about 100 mm) is about three quarters of zy-zy (135 mm).
pub const CONDYLE_LATERAL: f64 = 0.74;
/// How far the condyles lie below the zygions, as a fraction of the face height n-me
/// (about 8 mm on the generic face: the joint sits under the arch's root).
pub const CONDYLE_BELOW_ZYGION: f64 = 0.07;
/// How far the condyles lie behind the zygions, as a fraction of the face height (about
/// 8 mm on the generic face, just in front of the ear).
pub const CONDYLE_BEHIND_ZYGION: f64 = 0.07;
/// The condyle's forward slide per degree of opening on the generic face, mm: about 4 mm
/// at the widest opening of 30 degrees, a small share of the translation of a real jaw,
/// which a mask without a skull cannot show much of.
pub const JAW_SLIDE_MM_PER_DEGREE: f64 = 0.13;
/// How much the slide also descends, per unit forward: the articular eminence's slope.
pub const JAW_SLIDE_DESCENT: f64 = 0.35;
/// How far each lip moves at full parting (`lips` = 1) on the generic face, mm.
pub const LIP_PARTING_MM: f64 = 3.5;

/// A face's jaw: its axis and how it slides.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Jaw {
    /// The midpoint of the two condyles.
    pub pivot: Vector3<f64>,
    /// Unit axis, from the right condyle to the left: a positive turn lowers the chin.
    pub axis: Vector3<f64>,
    /// The slide per degree of opening, model space, mm.
    pub slide_per_degree: Vector3<f64>,
}

impl Jaw {
    /// The jaw of a face with frame `frame`.
    pub fn of(frame: &FaceFrame) -> Jaw {
        let half_width = frame.width / 2.0;
        let condyle = |sign: f64| {
            frame.zygion_mid
                + frame.world(&Vector3::new(
                    sign * CONDYLE_LATERAL * half_width,
                    -CONDYLE_BELOW_ZYGION * frame.height,
                    -CONDYLE_BEHIND_ZYGION * frame.height,
                ))
        };
        let (left, right) = (condyle(1.0), condyle(-1.0));
        let slide = (frame.forward - frame.up * JAW_SLIDE_DESCENT).normalize();
        Jaw {
            pivot: (left + right) / 2.0,
            axis: (left - right)
                .try_normalize(f64::EPSILON)
                .unwrap_or(frame.lateral),
            slide_per_degree: slide * JAW_SLIDE_MM_PER_DEGREE * frame.scale,
        }
    }

    /// Where `p` goes when the jaw opens by `degrees` at weight `w`.
    pub fn moved(&self, p: &Vector3<f64>, degrees: f64, w: f64) -> Vector3<f64> {
        let turn =
            Rotation3::from_axis_angle(&Unit::new_unchecked(self.axis), (w * degrees).to_radians());
        self.pivot + turn * (p - self.pivot) + self.slide_per_degree * (w * degrees)
    }
}

/// Parts the lips by `lips` (0..=1): every vertex moves along the face's up by its lip
/// weight times [`LIP_PARTING_MM`] times the face's scale.
pub fn part_lips(model: &FaceModel, frame: &FaceFrame, lips: f64, positions: &mut [Vector3<f64>]) {
    if lips == 0.0 {
        return;
    }
    let step = frame.up * (lips * LIP_PARTING_MM * frame.scale);
    for (p, &w) in positions.iter_mut().zip(&model.rig.lips) {
        if w != 0.0 {
            *p += step * w;
        }
    }
}

/// Opens the jaw by `degrees`: every vertex follows it by its jaw weight.
pub fn open_jaw(model: &FaceModel, jaw: &Jaw, degrees: f64, positions: &mut [Vector3<f64>]) {
    if degrees == 0.0 {
        return;
    }
    for (p, &w) in positions.iter_mut().zip(&model.rig.jaw) {
        if w != 0.0 {
            *p = jaw.moved(p, degrees, w);
        }
    }
}
