//! Every morph target an export carries, each as the [`Pose`] it stands for and the exact
//! displacement of the facemask and of the mouth's inside at that pose
//! ([`crate::anim::deform_pose`]).
//!
//! Targets, in file order: one per muscle at unit contraction, one per expression (see
//! [`super::expression_order`]), then, on a model with a speech rig, the jaw opened by
//! [`JAW_TARGET_DEGREES`], the lips parted fully, both eyes closed, and one per viseme of
//! the viseme set (`viseme.A` ...). Computing each from its pose, rather than adding
//! muscle targets, keeps every target exact: Waters' muscles and a turning jaw do not add
//! up linearly. The mouth's inside has a fixed topology for a given model, so its
//! displacement at each target's pose is a morph target of its own mesh, driven by the
//! same weights as the face.

use super::expression_order;
use crate::anim::expression::ExpressionSet;
use crate::anim::interior::MouthInterior;
use crate::anim::pose::Pose;
use crate::anim::speech::visemes::VisemeSet;
use crate::anim::{deform_pose, PosedFace};
use crate::model::FaceModel;
use nalgebra::Vector3;

/// The jaw target's opening, degrees. The bundled visemes open the jaw 0.5 to 8 degrees,
/// and a weight of 1 on this target is 10 degrees, so speech stays within weights 0 to 1,
/// where a straight blend of a rotation is closest to the arc.
pub const JAW_TARGET_DEGREES: f64 = 10.0;
/// Name of the jaw target.
pub const JAW_TARGET: &str = "jaw";
/// Name of the lips-parting target.
pub const LIPS_TARGET: &str = "lips_part";
/// Name of the blink target (both eyes).
pub const BLINK_TARGET: &str = "blink";
/// Prefix of the viseme targets' names: `viseme.A` ... `viseme.X`.
pub const VISEME_PREFIX: &str = "viseme.";

/// What a target is; the speech bake uses the independent controls (muscles, jaw, lips,
/// blink) as its basis.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TargetKind {
    /// One muscle at unit contraction.
    Muscle,
    /// A library expression.
    Expression,
    /// The jaw, the lips' parting or the blink alone.
    Control,
    /// A viseme's whole pose.
    Viseme,
}

/// One morph target.
#[derive(Clone, Debug, PartialEq)]
pub struct Target {
    /// Its name in `extras.targetNames`.
    pub name: String,
    /// What it is.
    pub kind: TargetKind,
    /// The pose it stands for.
    pub pose: Pose,
    /// Facemask displacement per vertex from the neutral face, mm.
    pub face: Vec<Vector3<f64>>,
    /// Per part of the mouth's inside, displacement per vertex from its neutral, mm.
    pub interior: Vec<Vec<Vector3<f64>>>,
}

/// The targets of a model and the neutral face they displace.
#[derive(Clone, Debug, PartialEq)]
pub struct Targets {
    /// The face at rest: the neutral facemask (mm) and the mouth's inside (no parts on a
    /// model without a lip seam).
    pub rest: PosedFace,
    /// The targets in file order.
    pub targets: Vec<Target>,
}

/// The named poses of every target of `model`, in file order (see the module's doc).
/// `visemes` adds the rig's targets on a model that has a lip seam.
pub fn target_poses(
    model: &FaceModel,
    expressions: &ExpressionSet,
    visemes: Option<&VisemeSet>,
) -> Vec<(String, TargetKind, Pose)> {
    let mut out: Vec<(String, TargetKind, Pose)> = model
        .muscles
        .iter()
        .map(|m| {
            let unit = [(m.name.clone(), 1.0)].into_iter().collect();
            (
                m.name.clone(),
                TargetKind::Muscle,
                Pose::from_contractions(unit),
            )
        })
        .collect();
    for (name, c) in expression_order(expressions) {
        let pose = Pose::from_contractions(c.clone());
        out.push((name.to_string(), TargetKind::Expression, pose));
    }
    let Some(visemes) = visemes.filter(|_| !model.rig.lip_seam.is_empty()) else {
        return out;
    };
    let control = |name: &str, pose: Pose| (name.to_string(), TargetKind::Control, pose);
    out.push(control(
        JAW_TARGET,
        Pose {
            jaw: JAW_TARGET_DEGREES,
            ..Pose::neutral()
        },
    ));
    out.push(control(
        LIPS_TARGET,
        Pose {
            lips: 1.0,
            ..Pose::neutral()
        },
    ));
    out.push(control(
        BLINK_TARGET,
        Pose {
            blink: 1.0,
            ..Pose::neutral()
        },
    ));
    for (shape, pose) in &visemes.shapes {
        let name = format!("{VISEME_PREFIX}{shape}");
        out.push((name, TargetKind::Viseme, pose.clone()));
    }
    out
}

impl Targets {
    /// Every target of `model` (see [`target_poses`]), each deformed exactly.
    pub fn of(model: &FaceModel, expressions: &ExpressionSet, visemes: Option<&VisemeSet>) -> Self {
        let rest = posed(model, &Pose::neutral());
        let targets = target_poses(model, expressions, visemes)
            .into_iter()
            .map(|(name, kind, pose)| {
                let posed = posed(model, &pose);
                let (face, interior) = displacement(&rest, &posed);
                Target {
                    name,
                    kind,
                    pose,
                    face,
                    interior,
                }
            })
            .collect();
        Targets { rest, targets }
    }

    /// How far `pose` moves `model` from [`Targets::rest`]: the facemask's displacement and
    /// each interior part's, posed as the targets are.
    pub fn displacement_at(
        &self,
        model: &FaceModel,
        pose: &Pose,
    ) -> (Vec<Vector3<f64>>, Vec<Vec<Vector3<f64>>>) {
        displacement(&self.rest, &posed(model, pose))
    }

    /// The targets' names in file order.
    pub fn names(&self) -> Vec<&str> {
        self.targets.iter().map(|t| t.name.as_str()).collect()
    }
}

/// `model` at `pose`: the whole rig on a model with a lip seam, the muscles alone on one
/// without (a test sheet, which may lack the landmarks the rig places itself from).
fn posed(model: &FaceModel, pose: &Pose) -> PosedFace {
    if model.rig.lip_seam.is_empty() {
        PosedFace {
            positions: crate::anim::muscle::deform(model, &pose.contractions),
            interior: MouthInterior::default(),
        }
    } else {
        deform_pose(model, pose)
    }
}

/// `posed` less `rest`: the facemask's displacement and each interior part's.
fn displacement(
    rest: &PosedFace,
    posed: &PosedFace,
) -> (Vec<Vector3<f64>>, Vec<Vec<Vector3<f64>>>) {
    let minus = |a: &[Vector3<f64>], b: &[Vector3<f64>]| -> Vec<Vector3<f64>> {
        a.iter().zip(b).map(|(p, q)| p - q).collect()
    };
    let face = minus(&posed.positions, &rest.positions);
    let interior = posed
        .interior
        .parts
        .iter()
        .zip(&rest.interior.parts)
        .map(|(p, q)| minus(&p.positions, &q.positions))
        .collect();
    (face, interior)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::generic::bundled_generic;

    fn generic_targets() -> (FaceModel, Targets) {
        let model = bundled_generic().unwrap();
        let set = ExpressionSet::bundled().unwrap();
        let visemes = VisemeSet::bundled().unwrap();
        let t = Targets::of(&model, &set, Some(&visemes));
        (model, t)
    }

    #[test]
    fn the_rig_adds_jaw_lips_blink_and_every_rhubarb_viseme_after_the_expressions() {
        let (model, t) = generic_targets();
        let names = t.names();
        let first_rig = model.muscles.len() + 6;
        assert_eq!(
            &names[first_rig..first_rig + 3],
            &[JAW_TARGET, LIPS_TARGET, BLINK_TARGET]
        );
        for shape in crate::anim::speech::visemes::RHUBARB_SHAPES {
            assert!(
                names.contains(&format!("{VISEME_PREFIX}{shape}").as_str()),
                "{shape}"
            );
        }
        assert_eq!(names.len(), first_rig + 3 + 9);
    }

    #[test]
    fn a_model_without_a_lip_seam_gets_only_muscle_and_expression_targets() {
        let model = super::super::testing::curved_patch_model();
        let set = super::super::testing::patch_expressions();
        let visemes = VisemeSet::bundled().unwrap();
        let t = Targets::of(&model, &set, Some(&visemes));
        assert!(t
            .targets
            .iter()
            .all(|x| matches!(x.kind, TargetKind::Muscle | TargetKind::Expression)));
        assert!(t.rest.interior.parts.is_empty());
        assert!(model.stomion_pair().is_none());
    }

    #[test]
    fn the_viseme_d_target_opens_the_mouth_and_moves_the_lower_teeth_with_it() {
        let (model, t) = generic_targets();
        let d = t.targets.iter().find(|x| x.name == "viseme.D").unwrap();
        let [u, l] = model.stomion_pair().unwrap();
        let gap = (t.rest.positions[u] + d.face[u]) - (t.rest.positions[l] + d.face[l]);
        assert!(gap.norm() > 12.0, "{}", gap.norm());
        // Parts: bag, upper teeth, lower teeth, tongue; the lower teeth drop with the jaw.
        let lower_drop: f64 =
            d.interior[2].iter().map(|v| -v.y).sum::<f64>() / d.interior[2].len() as f64;
        let upper_move: f64 = d.interior[1].iter().map(|v| v.norm()).fold(0.0, f64::max);
        assert!(lower_drop > 3.0, "{lower_drop}");
        assert!(upper_move < 1e-9, "{upper_move}");
    }

    #[test]
    fn a_muscle_target_here_is_the_muscle_deformer_s_own_displacement() {
        let (model, t) = generic_targets();
        let m = &model.muscles[0];
        let unit = [(m.name.clone(), 1.0)].into_iter().collect();
        let moved = crate::anim::muscle::deform(&model, &unit);
        for ((d, p), q) in t.targets[0].face.iter().zip(&moved).zip(&t.rest.positions) {
            assert!((q + d - p).norm() < 1e-12);
        }
    }
}
