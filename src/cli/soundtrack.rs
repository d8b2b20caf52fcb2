//! The sound of a speech animation (`facefit animate --audio FILE.wav`): the WAV is copied
//! beside the frames as `audio.wav`, and when `ffmpeg` is on the PATH the frames and the
//! sound are muxed into `animation.mp4` (H.264 and AAC, which every player plays). ffmpeg is
//! an optional tool rather than a dependency: without it the frames, GIF and WAV are still
//! written and one line says the MP4 was not.

use crate::error::{Error, Result};
use crate::io::StagedSet;
use image::RgbImage;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

/// The copy of the sound beside the frames.
pub const AUDIO_FILE: &str = "audio.wav";
/// The video with sound.
pub const MP4_FILE: &str = "animation.mp4";

/// A WAV file read whole, checked by its RIFF/WAVE header.
#[derive(Debug)]
pub struct Soundtrack {
    /// Where it was read from (ffmpeg reads it there too).
    pub source: PathBuf,
    /// Its bytes.
    pub bytes: Vec<u8>,
}

impl Soundtrack {
    /// Reads `path` under the audio size limit and checks it is a WAV file.
    ///
    /// # Errors
    /// As [`crate::io::read`]; [`Error::Invalid`] naming `path` when it is not RIFF/WAVE.
    pub fn load(path: &Path) -> Result<Soundtrack> {
        let bytes = crate::io::read(path, crate::io::ReadKind::Audio)?;
        let wav = bytes.len() >= 12 && &bytes[..4] == b"RIFF" && &bytes[8..12] == b"WAVE";
        if !wav {
            return Err(Error::invalid(
                path,
                "is not a WAV file (no RIFF/WAVE header)",
            ));
        }
        Ok(Soundtrack {
            source: path.to_path_buf(),
            bytes,
        })
    }
}

/// What became of the MP4.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Mp4 {
    /// Staged with the other outputs.
    Staged,
    /// Not written: ffmpeg is not on the PATH.
    NoFfmpeg,
}

/// Stages `audio.wav` in `out` and, when ffmpeg is found, `animation.mp4` of `frames` at
/// `fps` with the sound.
///
/// # Errors
/// As [`StagedSet::write`]; [`Error::Invalid`] naming the MP4 when ffmpeg fails, with its
/// last line of complaint.
pub fn stage_sound(
    set: &mut StagedSet,
    out: &Path,
    sound: &Soundtrack,
    frames: &[RgbImage],
    fps: f64,
) -> Result<Mp4> {
    set.write(&out.join(AUDIO_FILE), &sound.bytes)?;
    let Some(ffmpeg) = find_on_path("ffmpeg") else {
        return Ok(Mp4::NoFfmpeg);
    };
    let mp4 = out.join(MP4_FILE);
    set.write_with(&mp4, |tmp| {
        encode_mp4(&ffmpeg, tmp, &mp4, &sound.source, frames, fps)
    })?;
    Ok(Mp4::Staged)
}

/// The first executable file called `name` in the directories of `PATH`.
pub fn find_on_path(name: &str) -> Option<PathBuf> {
    let path = std::env::var_os("PATH")?;
    std::env::split_paths(&path)
        .map(|dir| dir.join(name))
        .find(|p| is_executable(p))
}

fn is_executable(p: &Path) -> bool {
    let Ok(meta) = std::fs::metadata(p) else {
        return false;
    };
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        meta.is_file() && meta.permissions().mode() & 0o111 != 0
    }
    #[cfg(not(unix))]
    {
        meta.is_file()
    }
}

/// Runs ffmpeg on the raw frames (piped, RGB) and the WAV, writing an MP4 to `tmp`: H.264
/// in yuv420p (the frame padded to even sides, which yuv420p needs) and AAC, as long as
/// the shorter of the two.
fn encode_mp4(
    ffmpeg: &Path,
    tmp: &Path,
    target: &Path,
    audio: &Path,
    frames: &[RgbImage],
    fps: f64,
) -> Result<()> {
    let Some(first) = frames.first() else {
        return Err(Error::invalid(target, "no frames to encode"));
    };
    let size = format!("{}x{}", first.width(), first.height());
    let fail = |m: String| Error::invalid(target, format!("ffmpeg failed: {m}"));
    let mut child = Command::new(ffmpeg)
        .args(["-hide_banner", "-loglevel", "error", "-nostdin", "-y"])
        .args(["-f", "rawvideo", "-pix_fmt", "rgb24", "-s", &size])
        .args(["-r", &fps.to_string(), "-i", "pipe:0"])
        .arg("-i")
        .arg(audio)
        .args(["-map", "0:v:0", "-map", "1:a:0"])
        .args(["-vf", "pad=ceil(iw/2)*2:ceil(ih/2)*2"])
        .args(["-c:v", "libx264", "-pix_fmt", "yuv420p", "-c:a", "aac"])
        .args(["-shortest", "-f", "mp4"])
        .arg(tmp)
        .stdin(Stdio::piped())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .map_err(|e| fail(format!("cannot start {}: {e}", ffmpeg.display())))?;
    // A write error means ffmpeg stopped reading; its own message says why.
    if let Some(mut stdin) = child.stdin.take() {
        for f in frames {
            if stdin.write_all(f.as_raw()).is_err() {
                break;
            }
        }
    }
    let out = child.wait_with_output().map_err(|e| fail(e.to_string()))?;
    if !out.status.success() {
        let err = String::from_utf8_lossy(&out.stderr);
        let last = err
            .lines()
            .rev()
            .find(|l| !l.trim().is_empty())
            .unwrap_or("");
        return Err(fail(format!("{} ({})", last.trim(), out.status)));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_file_without_the_riff_wave_header_is_refused_naming_it() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("speech.wav");
        std::fs::write(&p, b"ID3\x03not a wav at all").unwrap();
        let err = Soundtrack::load(&p).unwrap_err().to_string();
        assert!(
            err.ends_with("speech.wav: is not a WAV file (no RIFF/WAVE header)"),
            "{err}"
        );
        std::fs::write(&p, b"RIFF\x24\0\0\0WAVEfmt ").unwrap();
        assert_eq!(Soundtrack::load(&p).unwrap().bytes.len(), 16);
    }

    #[test]
    fn a_program_is_found_only_where_it_is_executable() {
        assert!(find_on_path("sh").is_some());
        assert!(find_on_path("no-such-program-facefit").is_none());
    }
}
