//! Speaking while smiling: an expression under the speech. Muscles no viseme uses (the
//! brows, the forehead) keep the expression's contraction. A mouth muscle (one some viseme
//! contracts) gives way to the speech as far as the speech engages it: with the speech's
//! value `s`, the strongest value any viseme gives that muscle `r` and the expression's
//! `e`, the muscle is at `s + (1 - min(1, |s| / r)) e`. A rounded vowel that relaxes the
//! zygomatics therefore wins over a smile at its height, and the smile comes back between
//! the vowels; the hand-over is continuous because the speech's value is.

use crate::anim::muscle::Contractions;
use crate::anim::pose::Pose;
use std::collections::BTreeMap;

/// `speech` with `expression` layered under it; `mouth` maps each mouth muscle to the
/// strongest contraction any viseme gives it ([`super::visemes::VisemeSet::mouth_muscles`]).
pub fn under_speech(
    speech: &Pose,
    expression: &Contractions,
    mouth: &BTreeMap<String, f64>,
) -> Pose {
    let mut out = speech.clone();
    for (m, &e) in expression {
        let s = speech.contractions.get(m).copied().unwrap_or(0.0);
        let engaged = match mouth.get(m) {
            Some(&r) if r > 0.0 => (s.abs() / r).min(1.0),
            _ => 0.0,
        };
        out.contractions.insert(m.clone(), s + (1.0 - engaged) * e);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn smile() -> Contractions {
        [
            ("left.zygomatic_major".to_string(), 1.8),
            ("left.frontalis_inner".to_string(), 0.4),
        ]
        .into_iter()
        .collect()
    }

    fn mouth() -> BTreeMap<String, f64> {
        [("left.zygomatic_major".to_string(), 0.8)]
            .into_iter()
            .collect()
    }

    fn speech(zygomatic: f64) -> Pose {
        Pose {
            contractions: [("left.zygomatic_major".to_string(), zygomatic)]
                .into_iter()
                .collect(),
            jaw: 12.0,
            lips: 0.5,
            ..Pose::neutral()
        }
    }

    #[test]
    fn a_mouth_muscle_the_speech_engages_fully_takes_the_speechs_value() {
        let p = under_speech(&speech(-0.8), &smile(), &mouth());
        assert_eq!(p.contractions["left.zygomatic_major"], -0.8);
        assert_eq!((p.jaw, p.lips), (12.0, 0.5));
    }

    #[test]
    fn a_relaxed_mouth_muscle_keeps_the_expression_and_other_muscles_always_do() {
        let p = under_speech(&speech(0.0), &smile(), &mouth());
        assert_eq!(p.contractions["left.zygomatic_major"], 1.8);
        assert_eq!(p.contractions["left.frontalis_inner"], 0.4);
        let half = under_speech(&speech(-0.4), &smile(), &mouth());
        assert!((half.contractions["left.zygomatic_major"] - (-0.4 + 0.9)).abs() < 1e-12);
        assert_eq!(half.contractions["left.frontalis_inner"], 0.4);
    }
}
