//! File output that never leaves a half-written result: everything is written to a
//! temporary name in the target's directory and renamed into place, which is atomic on the
//! same file system. A crash leaves at worst a stray `.tmp` file, never a truncated result.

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

/// Writes `bytes` to `path` atomically (temporary file, fsync, rename).
///
/// # Errors
/// [`Error::Io`] naming `path` when the directory is not writable or the disk is full; the
/// temporary file is removed again in that case.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    let tmp = temporary_name(path);
    let result = (|| {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
        std::fs::rename(&tmp, path)
    })();
    if let Err(e) = result {
        let _ = std::fs::remove_file(&tmp);
        return Err(Error::io(path, e));
    }
    Ok(())
}

/// Serialises `value` as pretty JSON with a trailing newline and writes it atomically.
///
/// # Errors
/// As [`write_atomic`].
pub fn write_json_atomic<T: Serialize>(path: &Path, value: &T) -> Result<()> {
    let mut bytes = serde_json::to_vec_pretty(value)
        .map_err(|e| Error::invalid(path, format!("cannot serialise: {e}")))?;
    bytes.push(b'\n');
    write_atomic(path, &bytes)
}

/// Reads a whole file.
///
/// # Errors
/// [`Error::Io`] naming `path`.
pub fn read(path: &Path) -> Result<Vec<u8>> {
    #[cfg(test)]
    counted::READS.note(path);
    std::fs::read(path).map_err(|e| Error::io(path, e))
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

/// Reads and parses a JSON file.
///
/// # Errors
/// [`Error::Io`] when unreadable, [`Error::Json`] with line and column when malformed or of
/// the wrong shape.
pub fn read_json<T: serde::de::DeserializeOwned>(path: &Path) -> Result<T> {
    let bytes = read(path)?;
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
    write_atomic(path, &bytes)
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
    fn atomic_write_into_a_missing_directory_names_the_file() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("missing").join("out.json");
        let err = write_atomic(&path, b"x").unwrap_err().to_string();
        assert!(err.contains("out.json"), "{err}");
    }
}
