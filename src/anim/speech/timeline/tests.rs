use super::*;
use crate::anim::speech::Cue;

fn set() -> VisemeSet {
    VisemeSet::bundled().unwrap()
}

/// A track of (shape, seconds) cues laid end to end from 0.
fn track(cues: &[(&str, f64)]) -> SpeechTrack {
    let mut t = 0.0;
    let cues = cues
        .iter()
        .map(|&(shape, d)| {
            let c = Cue {
                start: t,
                end: t + d,
                shape: shape.to_string(),
            };
            t += d;
            c
        })
        .collect();
    SpeechTrack { cues }
}

fn timeline(t: &SpeechTrack) -> SpeechTimeline {
    SpeechTimeline::new(t, &set(), &CoarticulationConfig::default()).unwrap()
}

/// Bilabials between wide-open vowels at Rhubarb's shortest cue lengths and longer: the
/// hardest case for both continuity and closure.
fn mama() -> SpeechTrack {
    track(&[
        ("X", 0.3),
        ("A", 0.06),
        ("D", 0.12),
        ("A", 0.08),
        ("D", 0.25),
        ("A", 0.05),
        ("C", 0.1),
        ("A", 0.12),
        ("D", 0.4),
        ("X", 0.3),
    ])
}

#[test]
fn the_jaw_moves_between_frames_by_at_most_half_the_widest_opening() {
    let wide = set().shape("D").unwrap().jaw;
    for fps in [25.0, 30.0, 60.0] {
        let poses = timeline(&mama()).frame_poses(fps);
        let steps = poses.windows(2).map(|p| (p[1].jaw - p[0].jaw).abs());
        let worst = steps.fold(0.0, f64::max);
        assert!(
            worst <= 0.5 * wide,
            "{worst} degrees in one frame at {fps} fps"
        );
        let lips = poses.windows(2).map(|p| (p[1].lips - p[0].lips).abs());
        assert!(lips.fold(0.0, f64::max) <= 0.5, "lips at {fps} fps");
    }
}

#[test]
fn a_hard_cut_would_jump_the_whole_opening_in_one_frame() {
    // The bound above means something: cutting from shape to shape breaks it.
    let t = mama();
    let s = set();
    let cut = |time: f64| {
        let c = t.cues.iter().find(|c| time < c.end).unwrap_or(&t.cues[0]);
        s.shape(&c.shape).unwrap().jaw
    };
    let worst = (0..40)
        .map(|i| (cut((i + 1) as f64 / 25.0) - cut(i as f64 / 25.0)).abs())
        .fold(0.0, f64::max);
    assert!(worst > 0.5 * s.shape("D").unwrap().jaw);
}

#[test]
fn every_closure_shuts_jaw_and_lips_at_its_centre_however_short() {
    let t = mama();
    let line = timeline(&t);
    for c in t.cues.iter().filter(|c| c.shape == "A") {
        let p = line.pose_at(c.centre());
        assert!(p.jaw.abs() < 1e-9 && p.lips.abs() < 1e-9, "{c:?}: {p:?}");
    }
}

#[test]
fn a_tracks_frames_show_each_closure_and_each_opening_within_one_frame_of_its_cue() {
    let t = mama();
    for fps in [12.0, 25.0, 30.0] {
        let poses = timeline(&t).frame_poses(fps);
        let frame = 1.0 / fps;
        let time = |i: usize| i as f64 / fps;
        for c in t.cues.iter().filter(|c| c.shape == "A") {
            let shut = (0..poses.len()).any(|i| {
                (time(i) - c.centre()).abs() <= frame && poses[i].jaw < 1e-9 && poses[i].lips < 1e-9
            });
            assert!(shut, "no shut frame within a frame of {c:?} at {fps} fps");
        }
        // Each opening's widest frame, between the closures either side, lies within a
        // frame of the opening's cue.
        let closures: Vec<f64> = t
            .cues
            .iter()
            .filter(|c| c.shape == "A")
            .map(Cue::centre)
            .collect();
        for c in t
            .cues
            .iter()
            .filter(|c| matches!(c.shape.as_str(), "C" | "D"))
        {
            let from = closures
                .iter()
                .copied()
                .filter(|&x| x < c.start)
                .fold(0.0, f64::max);
            let to = closures
                .iter()
                .copied()
                .find(|&x| x > c.end)
                .unwrap_or(t.duration());
            let peak = (0..poses.len())
                .filter(|&i| (from..=to).contains(&time(i)))
                .max_by(|&a, &b| poses[a].jaw.total_cmp(&poses[b].jaw))
                .unwrap();
            assert!(
                time(peak) >= c.start - frame && time(peak) <= c.end + frame,
                "{c:?} peaks at {} at {fps} fps",
                time(peak)
            );
        }
    }
}

#[test]
fn a_long_vowel_reaches_its_target_and_a_short_one_undershoots() {
    let s = set();
    let wide = s.shape("D").unwrap().jaw;
    let long = track(&[("X", 0.3), ("D", 0.5), ("X", 0.3)]);
    let p = timeline(&long).pose_at(0.55);
    assert!((p.jaw - wide).abs() < 0.02 * wide, "{}", p.jaw);
    let short = track(&[("B", 0.2), ("D", 0.05), ("B", 0.2)]);
    let q = timeline(&short).pose_at(0.225);
    assert!(
        q.jaw < 0.9 * wide && q.jaw > s.shape("B").unwrap().jaw,
        "{}",
        q.jaw
    );
}

#[test]
fn neighbours_shape_each_other_before_and_after_the_boundary() {
    // Anticipation: the jaw starts opening for D before D's cue begins.
    let t = track(&[("B", 0.3), ("D", 0.3)]);
    let line = timeline(&t);
    let before = line.pose_at(0.25).jaw;
    assert!(before > set().shape("B").unwrap().jaw + 0.5, "{before}");
    // Contractions blend too: rounding reaches into the preceding consonant.
    let r = track(&[("B", 0.2), ("F", 0.2)]);
    let k = timeline(&r).pose_at(0.17).contractions["left.zygomatic_major"];
    assert!(k < 0.3 && k > -0.8, "{k}");
}

#[test]
fn a_long_silence_stays_at_rest_without_numerical_trouble() {
    let t = track(&[("C", 0.1), ("X", 300.0), ("C", 0.1)]);
    let line = timeline(&t);
    for time in [0.0, 50.0, 150.0, 299.0, 300.2] {
        let p = line.pose_at(time);
        assert!(p.jaw.is_finite() && p.lips.is_finite(), "{time}: {p:?}");
    }
    assert!(line.pose_at(150.0).jaw < 1e-6);
}

#[test]
fn frames_run_from_zero_to_the_end_at_the_rate() {
    let t = track(&[("X", 0.5), ("D", 0.7), ("X", 1.0)]);
    let line = timeline(&t);
    assert_eq!(line.frame_poses(25.0).len(), 56);
    assert_eq!(frame_count(2.2, 25.0), 56);
    assert_eq!(frame_count(0.0, 25.0), 1);
}
