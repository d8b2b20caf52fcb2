//! Files in and out, bounded and whole.
//!
//! Output never leaves a half-written result: everything is written to a temporary name in
//! the target's directory and renamed into place, which is atomic on the same file system.
//! A crash leaves at worst a stray `.tmp` file, never a truncated result.
//!
//! Input is read only from regular files and only up to a size limit per kind of file
//! ([`ReadKind`]), checked before allocating: a FIFO, a device or a folder given by mistake
//! is refused by name at once instead of blocking or filling memory.

mod staged;

pub use staged::StagedSet;

use crate::error::{Error, Result};
use serde::Serialize;
use std::io::Write;
use std::path::{Path, PathBuf};

/// The temporary name beside `path` that [`write_atomic`] writes first.
fn temporary_name(path: &Path) -> PathBuf {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    path.with_file_name(format!(".{name}.{}.tmp", std::process::id()))
}

/// Writes `bytes` under [`temporary_name`] of `path`, fsynced; the temporary's name.
///
/// # Errors
/// [`Error::Io`] naming `path` when the directory is not writable or the disk is full; the
/// temporary file is removed again in that case.
fn write_temporary(path: &Path, bytes: &[u8]) -> Result<PathBuf> {
    let tmp = temporary_name(path);
    let result = (|| {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()
    })();
    if let Err(e) = result {
        let _ = std::fs::remove_file(&tmp);
        return Err(Error::io(path, e));
    }
    Ok(tmp)
}

/// Writes `bytes` to `path` atomically (temporary file, fsync, rename).
///
/// # Errors
/// [`Error::Io`] naming `path` when the directory is not writable or the disk is full; the
/// temporary file is removed again in that case.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    let tmp = write_temporary(path, bytes)?;
    if let Err(e) = std::fs::rename(&tmp, path) {
        let _ = std::fs::remove_file(&tmp);
        return Err(Error::io(path, e));
    }
    Ok(())
}

/// `value` as pretty JSON with a trailing newline.
fn json_bytes<T: Serialize>(path: &Path, value: &T) -> Result<Vec<u8>> {
    let mut bytes = serde_json::to_vec_pretty(value)
        .map_err(|e| Error::invalid(path, format!("cannot serialise: {e}")))?;
    bytes.push(b'\n');
    Ok(bytes)
}

/// Serialises `value` as pretty JSON with a trailing newline and writes it atomically.
///
/// # Errors
/// As [`write_atomic`].
pub fn write_json_atomic<T: Serialize>(path: &Path, value: &T) -> Result<()> {
    write_atomic(path, &json_bytes(path, value)?)
}

/// What a file is read as. Each kind has its own size limit ([`ReadKind::limit`]),
/// checked before anything is allocated, so a mistyped path (`/dev/zero`, a 20 GB video
/// given as a photo) is refused at once rather than read until memory runs out.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ReadKind {
    /// A photo (JPEG or PNG); also the texture beside a model and the photos the review
    /// page serves.
    Photo,
    /// A JSON file: landmarks, `model.json`, a reference file, a batch summary or marker.
    Json,
    /// A sequence file of keyframes (`facefit animate --sequence`), or a speech track
    /// (`--speech`).
    Sequence,
    /// A sound file (`facefit animate --audio`).
    Audio,
}

/// Largest photo file read, bytes: 256 MiB holds a 100-megapixel PNG (the decoder's own
/// limit, [`crate::photo::MAX_PIXELS`]) at the compression photos get, and any JPEG.
pub const MAX_PHOTO_BYTES: u64 = 256 << 20;
/// Largest JSON file read, bytes: a `model.json` is ~350 KB and a reference file of 100
/// photos ~180 KB, so 64 MiB leaves room for a reference of tens of thousands of photos
/// while a parse (a few times the text in memory) stays well under a gigabyte.
pub const MAX_JSON_BYTES: u64 = 64 << 20;
/// Largest sequence file read, bytes: the bundled one is under 1 KB; 4 MiB is thousands
/// of keyframes, more than any animation of a few minutes needs.
pub const MAX_SEQUENCE_BYTES: u64 = 4 << 20;
/// Largest sound file read, bytes: the longest track (600 s) as 48 kHz stereo 32-bit WAV
/// is 230 MB, so 512 MiB holds any ordinary recording of it.
pub const MAX_AUDIO_BYTES: u64 = 512 << 20;

impl ReadKind {
    /// What the kind is called in messages.
    fn name(self) -> &'static str {
        match self {
            ReadKind::Photo => "photo",
            ReadKind::Json => "JSON",
            ReadKind::Sequence => "sequence",
            ReadKind::Audio => "audio",
        }
    }

    /// The environment variable that raises the kind's limit (a number of bytes).
    pub fn env_var(self) -> &'static str {
        match self {
            ReadKind::Photo => "FACEFIT_MAX_PHOTO_BYTES",
            ReadKind::Json => "FACEFIT_MAX_JSON_BYTES",
            ReadKind::Sequence => "FACEFIT_MAX_SEQUENCE_BYTES",
            ReadKind::Audio => "FACEFIT_MAX_AUDIO_BYTES",
        }
    }

    /// The built-in limit, bytes.
    pub fn default_limit(self) -> u64 {
        match self {
            ReadKind::Photo => MAX_PHOTO_BYTES,
            ReadKind::Json => MAX_JSON_BYTES,
            ReadKind::Sequence => MAX_SEQUENCE_BYTES,
            ReadKind::Audio => MAX_AUDIO_BYTES,
        }
    }

    /// The limit in force: [`ReadKind::env_var`] when set, else the built-in one.
    ///
    /// # Errors
    /// [`Error::Setting`] when the variable is set but not a positive whole number.
    pub fn limit(self) -> Result<u64> {
        self.limit_from(std::env::var(self.env_var()).ok().as_deref())
    }

    /// The limit given the variable's value, if set.
    fn limit_from(self, value: Option<&str>) -> Result<u64> {
        let Some(v) = value else {
            return Ok(self.default_limit());
        };
        match v.trim().parse::<u64>() {
            Ok(n) if n > 0 => Ok(n),
            _ => Err(Error::Setting(format!(
                "{}={v:?}: give a number of bytes above 0",
                self.env_var()
            ))),
        }
    }
}

/// A byte count for messages: whole units, so a limit reads as "256 MiB", not a long
/// number.
pub fn human_bytes(n: u64) -> String {
    const UNITS: [(&str, u64); 3] = [("GiB", 1 << 30), ("MiB", 1 << 20), ("KiB", 1 << 10)];
    for (unit, size) in UNITS {
        if n >= size {
            let v = n as f64 / size as f64;
            return if n.is_multiple_of(size) {
                format!("{} {unit}", n / size)
            } else {
                format!("{v:.1} {unit}")
            };
        }
    }
    format!("{n} bytes")
}

/// What a path that is not a regular file is, for the refusal.
fn file_type_name(t: std::fs::FileType) -> &'static str {
    #[cfg(unix)]
    {
        use std::os::unix::fs::FileTypeExt;
        if t.is_fifo() {
            return "a FIFO (named pipe)";
        }
        if t.is_char_device() || t.is_block_device() {
            return "a device";
        }
        if t.is_socket() {
            return "a socket";
        }
    }
    if t.is_dir() {
        "a folder"
    } else {
        "not a regular file"
    }
}

/// Opens `path` for reading only if it is a regular file.
///
/// The type is checked before opening, since opening a FIFO for reading blocks until a
/// writer comes; the open itself is non-blocking and the type checked again on the open
/// file, so a path swapped in between cannot block or slip through either.
fn open_regular(path: &Path) -> Result<std::fs::File> {
    let refuse = |t: std::fs::FileType| {
        Error::invalid(
            path,
            format!("is {}, not a regular file", file_type_name(t)),
        )
    };
    let meta = std::fs::metadata(path).map_err(|e| Error::io(path, e))?;
    if !meta.is_file() {
        return Err(refuse(meta.file_type()));
    }
    let mut options = std::fs::OpenOptions::new();
    options.read(true);
    #[cfg(unix)]
    {
        use std::os::unix::fs::OpenOptionsExt;
        options.custom_flags(libc::O_NONBLOCK);
    }
    let file = options.open(path).map_err(|e| Error::io(path, e))?;
    let meta = file.metadata().map_err(|e| Error::io(path, e))?;
    if !meta.is_file() {
        return Err(refuse(meta.file_type()));
    }
    Ok(file)
}

/// Reads a whole regular file of `kind`, refusing one above the kind's limit before
/// allocating for it.
///
/// # Errors
/// [`Error::Io`] naming `path` when it cannot be read; [`Error::Invalid`] naming it when it
/// is a folder, FIFO, device or socket, or larger than the limit (with the sizes and the
/// variable that raises it); [`Error::Setting`] for a malformed limit variable.
pub fn read(path: &Path, kind: ReadKind) -> Result<Vec<u8>> {
    use std::io::Read;
    #[cfg(test)]
    counted::READS.note(path);
    let limit = kind.limit()?;
    let too_big = |size: String| {
        Error::invalid(
            path,
            format!(
                "{size} is above the {} limit of {} ({limit} bytes; set {} to raise it)",
                kind.name(),
                human_bytes(limit),
                kind.env_var()
            ),
        )
    };
    let file = open_regular(path)?;
    let len = file.metadata().map_err(|e| Error::io(path, e))?.len();
    if len > limit {
        return Err(too_big(format!("{len} bytes")));
    }
    // The length may have grown since: read at most one byte past the limit to notice.
    let mut bytes = Vec::with_capacity(usize::try_from(len).unwrap_or(0));
    file.take(limit.saturating_add(1))
        .read_to_end(&mut bytes)
        .map_err(|e| Error::io(path, e))?;
    if bytes.len() as u64 > limit {
        return Err(too_big(format!("more than {limit} bytes")));
    }
    Ok(bytes)
}

/// Test builds count how often each file is read ([`read`]) and each photo decoded
/// ([`crate::photo::decode_photo`]), so a test can show that a command reads and decodes
/// every photo once. The counts are per path, so tests running at once on their own temp
/// folders do not see each other's.
#[cfg(test)]
pub(crate) mod counted {
    use std::collections::BTreeMap;
    use std::path::{Path, PathBuf};
    use std::sync::Mutex;

    /// Per-path counts.
    pub(crate) struct Counter(Mutex<BTreeMap<PathBuf, usize>>);

    impl Counter {
        const fn new() -> Self {
            Counter(Mutex::new(BTreeMap::new()))
        }

        /// Counts one event on `path`.
        pub(crate) fn note(&self, path: &Path) {
            if let Ok(mut m) = self.0.lock() {
                *m.entry(path.to_path_buf()).or_default() += 1;
            }
        }

        /// The count of `path`.
        pub(crate) fn of(&self, path: &Path) -> usize {
            self.0
                .lock()
                .map(|m| m.get(path).copied().unwrap_or(0))
                .unwrap_or(0)
        }
    }

    /// Reads of whole files by [`super::read`].
    pub(crate) static READS: Counter = Counter::new();
    /// Photo decodes by [`crate::photo::decode_photo`].
    pub(crate) static DECODES: Counter = Counter::new();
}

/// Reads and parses a JSON file, under [`MAX_JSON_BYTES`] ([`ReadKind::Json`]).
///
/// # Errors
/// [`Error::Io`] when unreadable, [`Error::Json`] with line and column when malformed or of
/// the wrong shape.
pub fn read_json<T: serde::de::DeserializeOwned>(path: &Path) -> Result<T> {
    read_json_as(path, ReadKind::Json)
}

/// As [`read_json`], under the size limit of `kind` (a sequence file is JSON too).
///
/// # Errors
/// As [`read_json`].
pub fn read_json_as<T: serde::de::DeserializeOwned>(path: &Path, kind: ReadKind) -> Result<T> {
    let bytes = read(path, kind)?;
    serde_json::from_slice(&bytes).map_err(|e| Error::Json {
        path: path.to_path_buf(),
        message: e.to_string(),
    })
}

/// Creates a directory and its parents.
///
/// # Errors
/// [`Error::Io`] naming `dir`.
pub fn create_dir(dir: &Path) -> Result<()> {
    std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))
}

/// Encodes an RGB or RGBA image as PNG and writes it atomically.
///
/// # Errors
/// [`Error::Image`] when encoding fails, else as [`write_atomic`].
pub fn write_png_atomic(path: &Path, image: &image::DynamicImage) -> Result<()> {
    write_atomic(path, &png_bytes(path, image)?)
}

/// An image encoded as PNG, `path` named in the error.
fn png_bytes(path: &Path, image: &image::DynamicImage) -> Result<Vec<u8>> {
    let mut bytes = Vec::new();
    image
        .write_to(
            &mut std::io::Cursor::new(&mut bytes),
            image::ImageFormat::Png,
        )
        .map_err(|e| Error::Image {
            path: path.to_path_buf(),
            message: format!("cannot encode PNG: {e}"),
        })?;
    Ok(bytes)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn atomic_write_replaces_the_file_and_leaves_no_temporary() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("out.json");
        write_atomic(&path, b"first").unwrap();
        write_atomic(&path, b"second").unwrap();
        assert_eq!(std::fs::read(&path).unwrap(), b"second");
        let names: Vec<_> = std::fs::read_dir(dir.path()).unwrap().collect();
        assert_eq!(names.len(), 1);
    }

    #[test]
    fn a_device_is_refused_at_once_naming_it() {
        let err = read(Path::new("/dev/zero"), ReadKind::Photo)
            .unwrap_err()
            .to_string();
        assert_eq!(err, "/dev/zero: is a device, not a regular file");
    }

    #[test]
    fn a_fifo_is_refused_without_blocking() {
        let dir = tempfile::tempdir().unwrap();
        let fifo = dir.path().join("front.png");
        let c = std::ffi::CString::new(fifo.to_str().unwrap()).unwrap();
        // SAFETY: a valid NUL-terminated path.
        assert_eq!(unsafe { libc::mkfifo(c.as_ptr(), 0o600) }, 0);
        let err = read(&fifo, ReadKind::Photo).unwrap_err().to_string();
        assert!(err.contains("front.png: is a FIFO"), "{err}");
    }

    #[test]
    fn a_folder_is_refused_naming_it() {
        let dir = tempfile::tempdir().unwrap();
        let sub = dir.path().join("model.json");
        std::fs::create_dir(&sub).unwrap();
        let err = read(&sub, ReadKind::Json).unwrap_err().to_string();
        assert!(
            err.ends_with("model.json: is a folder, not a regular file"),
            "{err}"
        );
    }

    #[test]
    fn a_file_above_its_kinds_limit_is_refused_with_the_sizes_and_the_variable() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("seq.json");
        // Sparse: the size is there without the disk space.
        let f = std::fs::File::create(&path).unwrap();
        f.set_len(MAX_SEQUENCE_BYTES + 1).unwrap();
        let err = read(&path, ReadKind::Sequence).unwrap_err().to_string();
        assert!(
            err.contains("seq.json: 4194305 bytes is above the sequence limit of 4 MiB")
                && err.contains("FACEFIT_MAX_SEQUENCE_BYTES"),
            "{err}"
        );
        // The same file is well within the JSON limit.
        assert_eq!(
            read(&path, ReadKind::Json).unwrap().len() as u64,
            MAX_SEQUENCE_BYTES + 1
        );
    }

    #[test]
    fn a_limit_variable_raises_the_limit_and_a_malformed_one_is_a_bad_setting() {
        assert_eq!(ReadKind::Photo.limit_from(None).unwrap(), MAX_PHOTO_BYTES);
        assert_eq!(ReadKind::Photo.limit_from(Some("1000")).unwrap(), 1000);
        for bad in ["0", "-1", "lots", "1e9"] {
            let err = ReadKind::Json
                .limit_from(Some(bad))
                .unwrap_err()
                .to_string();
            assert!(
                err.contains("FACEFIT_MAX_JSON_BYTES") && err.contains(bad),
                "{err}"
            );
        }
    }

    #[test]
    fn byte_counts_read_in_whole_units() {
        assert_eq!(human_bytes(MAX_PHOTO_BYTES), "256 MiB");
        assert_eq!(human_bytes(1536), "1.5 KiB");
        assert_eq!(human_bytes(12), "12 bytes");
        assert_eq!(human_bytes(3 << 30), "3 GiB");
    }

    #[test]
    fn atomic_write_into_a_missing_directory_names_the_file() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("missing").join("out.json");
        let err = write_atomic(&path, b"x").unwrap_err().to_string();
        assert!(err.contains("out.json"), "{err}");
    }
}
