//! `facefit animate --speech` through the real binary: each track format on the fitted
//! bundled sample, the frame count each track's length gives, the WAV copy and the MP4
//! with and without ffmpeg on the PATH, and refusals that name the file and line and leave
//! nothing behind.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

mod common;
use common::{facefit, stderr};

/// The bundled sample fitted from its truth points into `dir/fit`; the model's path.
fn fitted_sample(dir: &Path) -> PathBuf {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("data/samples/s001");
    let s = dir.join("s001");
    std::fs::create_dir_all(&s).unwrap();
    for f in ["front.png", "side.png", "truth.json"] {
        std::fs::copy(src.join(f), s.join(f)).unwrap();
    }
    let out = dir.join("fit");
    let o = facefit(
        &[
            "fit",
            s.join("truth.json").to_str().unwrap(),
            "-o",
            out.to_str().unwrap(),
        ],
        dir,
    );
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    out.join("model.json")
}

/// `animate MODEL --speech TRACK -o OUT` at 64 x 80 and 10 fps, plus `extra` flags.
fn speak(dir: &Path, model: &Path, track: &Path, out: &Path, extra: &[&str]) -> Output {
    let mut args = vec![
        "animate",
        model.to_str().unwrap(),
        "--speech",
        track.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
        "--width",
        "64",
        "--height",
        "80",
        "--fps",
        "10",
    ];
    args.extend_from_slice(extra);
    facefit(&args, dir)
}

fn frames_in(out: &Path) -> usize {
    std::fs::read_dir(out)
        .unwrap()
        .filter(|e| {
            let n = e.as_ref().unwrap().file_name();
            let n = n.to_string_lossy();
            n.starts_with("frame_") && n.ends_with(".png")
        })
        .count()
}

const TEXTGRID: &str = "File type = \"ooTextFile\"
Object class = \"TextGrid\"

xmin = 0
xmax = 0.8
tiers? <exists>
size = 1
item []:
    item [1]:
        class = \"IntervalTier\"
        name = \"phones\"
        xmin = 0
        xmax = 0.8
        intervals: size = 4
        intervals [1]:
            xmin = 0
            xmax = 0.2
            text = \"\"
        intervals [2]:
            xmin = 0.2
            xmax = 0.35
            text = \"M\"
        intervals [3]:
            xmin = 0.35
            xmax = 0.6
            text = \"AA1\"
        intervals [4]:
            xmin = 0.6
            xmax = 0.8
            text = \"P\"
";

#[test]
fn every_track_format_renders_one_frame_per_tenth_of_a_second_of_its_length() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    let model = fitted_sample(dir);
    // (file, content, seconds the track lasts)
    let tracks = [
        (
            "hello.tsv",
            "0.00\tX\n0.20\tA\n0.35\tD\n0.60\tX\n".to_string(),
            0.9,
        ),
        (
            "hello.json",
            r#"{"metadata": {"soundFile": "hello.wav", "duration": 0.8},
               "mouthCues": [{"start": 0.0, "end": 0.2, "value": "X"},
                             {"start": 0.2, "end": 0.35, "value": "A"},
                             {"start": 0.35, "end": 0.8, "value": "D"}]}"#
                .to_string(),
            0.8,
        ),
        (
            "hello.phones",
            "0.0\t0.2\tsil\n0.2\t0.35\tM\n0.35\t0.7\tAA1\n".to_string(),
            0.7,
        ),
        ("hello.TextGrid", TEXTGRID.to_string(), 0.8),
    ];
    for (name, text, seconds) in tracks {
        let track = dir.join(name);
        std::fs::write(&track, text).unwrap();
        let out = dir.join(format!("out-{name}"));
        let o = speak(dir, &model, &track, &out, &[]);
        assert_eq!(o.status.code(), Some(0), "{name}: {}", stderr(&o));
        let expected = (seconds * 10.0_f64 + 1e-9).floor() as usize + 1;
        assert_eq!(frames_in(&out), expected, "{name}");
        assert_eq!(
            &std::fs::read(out.join("animation.gif")).unwrap()[..6],
            b"GIF89a"
        );
        assert_eq!(&std::fs::read(out.join("face.glb")).unwrap()[..4], b"glTF");
        assert!(
            !out.join("audio.wav").exists(),
            "{name}: no audio asked for"
        );
    }
}

#[test]
fn speech_over_an_expression_without_blinks_is_accepted_and_sequence_with_speech_is_not() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    let model = fitted_sample(dir);
    let track = Path::new(env!("CARGO_MANIFEST_DIR")).join("data/speech/hello.tsv");
    let out = dir.join("smiling");
    let o = speak(
        dir,
        &model,
        &track,
        &out,
        &["--expression", "happiness", "--no-blink"],
    );
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    // hello.tsv's last cue at 2.22 s is held 0.3 s: 2.52 s at 10 fps.
    assert_eq!(frames_in(&out), 26);
    let seq = Path::new(env!("CARGO_MANIFEST_DIR")).join("data/sequences/greeting.json");
    let o = speak(
        dir,
        &model,
        &track,
        &dir.join("x"),
        &["--sequence", seq.to_str().unwrap()],
    );
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    let o = facefit(
        &[
            "animate",
            model.to_str().unwrap(),
            "--expression",
            "happiness",
            "--no-blink",
            "-o",
            "y",
        ],
        dir,
    );
    assert_eq!(
        o.status.code(),
        Some(2),
        "--no-blink needs --speech: {}",
        stderr(&o)
    );
}

#[test]
fn a_bad_track_is_refused_in_one_line_naming_file_line_and_value_with_nothing_written() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    let model = fitted_sample(dir);
    for (name, text, needle) in [
        (
            "shape.tsv",
            "0.0\tX\n0.1\tQ\n",
            "line 2: unknown mouth shape 'Q'",
        ),
        (
            "order.tsv",
            "0.0\tX\n0.5\tA\n0.3\tB\n",
            "line 3: time 0.3 is not after",
        ),
        (
            "nan.phones",
            "0.0\t0.1\tM\nNaN\t0.3\tAA\n",
            "line 2: start time NaN",
        ),
        (
            "overlap.phones",
            "0.0\t0.3\tM\n0.2\t0.4\tAA\n",
            "line 2: interval 0.2..0.4 overlaps",
        ),
        (
            "phone.phones",
            "0.0\t0.1\tM\n0.1\t0.3\tXYZ1\n",
            "line 2: unknown phoneme 'XYZ1'",
        ),
    ] {
        let track = dir.join(name);
        std::fs::write(&track, text).unwrap();
        let out = dir.join("out");
        let o = speak(dir, &model, &track, &out, &[]);
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(1), "{name}: {err}");
        assert_eq!(err.trim_end().lines().count(), 1, "{name}: {err}");
        assert!(err.contains(name) && err.contains(needle), "{name}: {err}");
        assert!(!out.exists(), "{name}: nothing written");
    }
}

/// A mono 16-bit PCM WAV of `seconds` of a quiet 220 Hz tone at 8 kHz.
fn wav(seconds: f64) -> Vec<u8> {
    const RATE: u32 = 8000;
    let n = (seconds * f64::from(RATE)) as u32;
    let mut b = Vec::new();
    b.extend_from_slice(b"RIFF");
    b.extend_from_slice(&(36 + 2 * n).to_le_bytes());
    b.extend_from_slice(b"WAVEfmt ");
    b.extend_from_slice(&16u32.to_le_bytes());
    b.extend_from_slice(&1u16.to_le_bytes()); // PCM
    b.extend_from_slice(&1u16.to_le_bytes()); // mono
    b.extend_from_slice(&RATE.to_le_bytes());
    b.extend_from_slice(&(2 * RATE).to_le_bytes());
    b.extend_from_slice(&2u16.to_le_bytes());
    b.extend_from_slice(&16u16.to_le_bytes());
    b.extend_from_slice(b"data");
    b.extend_from_slice(&(2 * n).to_le_bytes());
    for i in 0..n {
        let s = (2000.0 * (std::f64::consts::TAU * 220.0 * f64::from(i) / f64::from(RATE)).sin())
            as i16;
        b.extend_from_slice(&s.to_le_bytes());
    }
    b
}

/// `speak` with `PATH` set to `path`.
fn speak_with_path(
    dir: &Path,
    model: &Path,
    track: &Path,
    out: &Path,
    audio: &Path,
    path: &Path,
) -> Output {
    Command::new(env!("CARGO_BIN_EXE_facefit"))
        .args([
            "animate",
            model.to_str().unwrap(),
            "--speech",
            track.to_str().unwrap(),
            "--audio",
            audio.to_str().unwrap(),
            "-o",
            out.to_str().unwrap(),
            "--width",
            "65",
            "--height",
            "81",
        ])
        .env("PATH", path)
        .current_dir(dir)
        .output()
        .unwrap()
}

#[test]
fn without_ffmpeg_on_the_path_the_wav_is_copied_and_one_notice_says_there_is_no_mp4() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    let model = fitted_sample(dir);
    let track = Path::new(env!("CARGO_MANIFEST_DIR")).join("data/speech/hello.tsv");
    let audio = dir.join("hello.wav");
    let sound = wav(2.5);
    std::fs::write(&audio, &sound).unwrap();
    let empty = dir.join("empty-path");
    std::fs::create_dir(&empty).unwrap();
    let out = dir.join("out");
    let o = speak_with_path(dir, &model, &track, &out, &audio, &empty);
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(0), "{err}");
    assert_eq!(err.trim_end().lines().count(), 1, "one notice: {err}");
    assert!(err.contains("ffmpeg is not on the PATH"), "{err}");
    assert_eq!(std::fs::read(out.join("audio.wav")).unwrap(), sound);
    assert!(!out.join("animation.mp4").exists());
    assert!(out.join("animation.gif").is_file());
    // Not a WAV: refused before anything is rendered.
    std::fs::write(&audio, b"ID3 not a wav").unwrap();
    let out2 = dir.join("out2");
    let o = speak_with_path(dir, &model, &track, &out2, &audio, &empty);
    assert_eq!(o.status.code(), Some(1));
    assert!(
        stderr(&o).contains("hello.wav: is not a WAV file"),
        "{}",
        stderr(&o)
    );
    assert!(!out2.exists());
}

#[test]
fn with_ffmpeg_the_frames_and_the_sound_are_muxed_into_an_mp4_of_the_tracks_length() {
    // scripts/setup.sh --tests installs ffmpeg; this test needs it and fails without it.
    let path = std::env::var_os("PATH").unwrap_or_default();
    let found = std::env::split_paths(&path)
        .any(|d| d.join("ffmpeg").is_file() && d.join("ffprobe").is_file());
    assert!(
        found,
        "ffmpeg and ffprobe are not on the PATH: run scripts/setup.sh --tests"
    );
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    let model = fitted_sample(dir);
    let track = Path::new(env!("CARGO_MANIFEST_DIR")).join("data/speech/hello.tsv");
    let audio = dir.join("hello.wav");
    std::fs::write(&audio, wav(2.52)).unwrap();
    let out = dir.join("out");
    let o = speak_with_path(dir, &model, &track, &out, &audio, Path::new(&path));
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert!(stderr(&o).is_empty(), "no notice: {}", stderr(&o));
    let mp4 = out.join("animation.mp4");
    let probe = Command::new("ffprobe")
        .args([
            "-v",
            "error",
            "-show_entries",
            "stream=codec_type,width,height:format=duration",
            "-of",
            "default=noprint_wrappers=1",
        ])
        .arg(&mp4)
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&probe.stdout);
    assert!(
        probe.status.success(),
        "{}",
        String::from_utf8_lossy(&probe.stderr)
    );
    assert!(
        text.contains("codec_type=video") && text.contains("codec_type=audio"),
        "{text}"
    );
    // 65 x 81 padded to even sides for yuv420p.
    assert!(
        text.contains("width=66") && text.contains("height=82"),
        "{text}"
    );
    let duration: f64 = text
        .lines()
        .find_map(|l| l.strip_prefix("duration="))
        .unwrap()
        .parse()
        .unwrap();
    // 64 frames at 25 fps is 2.56 s; the sound is 2.52 s; -shortest ends at the shorter,
    // to within a frame and an AAC frame.
    assert!((duration - 2.54).abs() < 0.1, "{duration}");
}
