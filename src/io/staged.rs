//! An output set that lands whole or not at all: each file of the set is written and
//! fsynced under a temporary name beside its target, and only when every one is written
//! are they renamed into place. A failure while writing (a full disk, an unwritable
//! folder, an encoder error) removes the temporaries and leaves the previous set, or none,
//! untouched; what a later command reads is never a mix of a new file and a missing one.
//!
//! Why files and not a folder renamed as a whole: an output folder also holds files the
//! command does not own (the operator's landmarks, a batch's photos and marker), which a
//! folder swap would drop. The renames themselves are quick but not one atomic step: a
//! crash between two of them can leave part of a new set over an old one, which is why
//! readers also check the set is complete ([`crate::pipeline::check_fit_set`]).

use super::write_temporary;
use crate::error::{Error, Result};
use serde::Serialize;
use std::path::{Path, PathBuf};

/// Files written under temporary names, waiting to be renamed into place by
/// [`StagedSet::commit`]; dropped uncommitted, it removes them.
#[derive(Debug, Default)]
pub struct StagedSet {
    /// (temporary, target), in the order they were staged and will be renamed.
    staged: Vec<(PathBuf, PathBuf)>,
}

impl StagedSet {
    /// An empty set.
    pub fn new() -> StagedSet {
        StagedSet::default()
    }

    /// Writes `bytes` as the future `path`.
    ///
    /// # Errors
    /// [`Error::Invalid`] naming `path` when it is an existing folder; [`Error::Io`] naming
    /// it when the temporary cannot be written (then nothing of this file is left).
    pub fn write(&mut self, path: &Path, bytes: &[u8]) -> Result<()> {
        if path.is_dir() {
            return Err(Error::invalid(
                path,
                "is a folder; the output file cannot be written there",
            ));
        }
        let tmp = write_temporary(path, bytes)?;
        self.staged.push((tmp, path.to_path_buf()));
        Ok(())
    }

    /// Stages a file that `produce` writes itself (another program's output): it is given
    /// the temporary path to create; the file is then fsynced and staged.
    ///
    /// # Errors
    /// As [`StagedSet::write`], or what `produce` returns; then nothing of this file is
    /// left.
    pub fn write_with(
        &mut self,
        path: &Path,
        produce: impl FnOnce(&Path) -> Result<()>,
    ) -> Result<()> {
        if path.is_dir() {
            return Err(Error::invalid(
                path,
                "is a folder; the output file cannot be written there",
            ));
        }
        let tmp = super::temporary_name(path);
        let synced = produce(&tmp).and_then(|()| {
            std::fs::File::open(&tmp)
                .and_then(|f| f.sync_all())
                .map_err(|e| Error::io(path, e))
        });
        if let Err(e) = synced {
            let _ = std::fs::remove_file(&tmp);
            return Err(e);
        }
        self.staged.push((tmp, path.to_path_buf()));
        Ok(())
    }

    /// Serialises `value` as pretty JSON with a trailing newline and stages it.
    ///
    /// # Errors
    /// As [`StagedSet::write`].
    pub fn write_json<T: Serialize>(&mut self, path: &Path, value: &T) -> Result<()> {
        self.write(path, &super::json_bytes(path, value)?)
    }

    /// Encodes an image as PNG and stages it.
    ///
    /// # Errors
    /// [`Error::Image`] when encoding fails, else as [`StagedSet::write`].
    pub fn write_png(&mut self, path: &Path, image: &image::DynamicImage) -> Result<()> {
        self.write(path, &super::png_bytes(path, image)?)
    }

    /// Renames every staged file into place, in the order staged; the targets.
    ///
    /// # Errors
    /// [`Error::Io`] naming the target a rename failed for; the files not yet renamed are
    /// removed.
    pub fn commit(mut self) -> Result<Vec<PathBuf>> {
        let mut done = Vec::with_capacity(self.staged.len());
        let staged = std::mem::take(&mut self.staged);
        let mut rest = staged.into_iter();
        for (tmp, target) in rest.by_ref() {
            if let Err(e) = std::fs::rename(&tmp, &target) {
                let _ = std::fs::remove_file(&tmp);
                self.staged = rest.collect();
                return Err(Error::io(&target, e));
            }
            done.push(target);
        }
        Ok(done)
    }
}

impl Drop for StagedSet {
    fn drop(&mut self) {
        for (tmp, _) in &self.staged {
            // A temporary that cannot be removed is harmless: it is never read, and a
            // batch removes stale ones when it next processes the folder.
            let _ = std::fs::remove_file(tmp);
        }
    }
}

/// The temporary name of `path` while staged (for tests that look for leftovers).
#[cfg(test)]
pub(crate) fn staged_name(path: &Path) -> PathBuf {
    super::temporary_name(path)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_file_another_writer_makes_is_staged_and_a_failed_one_leaves_nothing() {
        let dir = tempfile::tempdir().unwrap();
        let (a, b) = (dir.path().join("a.mp4"), dir.path().join("b.mp4"));
        let mut set = StagedSet::new();
        set.write_with(&a, |tmp| {
            std::fs::write(tmp, b"movie").map_err(|e| Error::io(tmp, e))
        })
        .unwrap();
        let err = set.write_with(&b, |tmp| {
            std::fs::write(tmp, b"half").unwrap();
            Err(Error::invalid(tmp, "encoder failed"))
        });
        assert!(err.is_err());
        assert!(!staged_name(&b).exists() && !a.exists());
        set.commit().unwrap();
        assert_eq!(std::fs::read(&a).unwrap(), b"movie");
        assert!(!b.exists());
    }

    #[test]
    fn nothing_lands_until_the_set_is_committed() {
        let dir = tempfile::tempdir().unwrap();
        let (a, b) = (dir.path().join("a.json"), dir.path().join("b.png"));
        let mut set = StagedSet::new();
        set.write(&a, b"new a").unwrap();
        set.write(&b, b"new b").unwrap();
        assert!(!a.exists() && !b.exists());
        assert!(staged_name(&a).is_file());
        assert_eq!(set.commit().unwrap(), [a.clone(), b.clone()]);
        assert_eq!(std::fs::read(&a).unwrap(), b"new a");
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 2);
    }

    #[test]
    fn a_failure_mid_set_leaves_the_previous_set_and_no_temporaries() {
        let dir = tempfile::tempdir().unwrap();
        let (a, b, c) = (
            dir.path().join("model.json"),
            dir.path().join("face.glb"),
            dir.path().join("face.obj"),
        );
        std::fs::write(&a, b"old model").unwrap();
        std::fs::write(&b, b"old glb").unwrap();
        // The third target is a folder: its write fails after two were staged.
        std::fs::create_dir(&c).unwrap();
        let result = (|| {
            let mut set = StagedSet::new();
            set.write(&a, b"new model")?;
            set.write(&b, b"new glb")?;
            set.write(&c, b"new obj")?;
            set.commit()
        })();
        let err = result.unwrap_err().to_string();
        assert!(err.contains("face.obj: is a folder"), "{err}");
        assert_eq!(std::fs::read(&a).unwrap(), b"old model");
        assert_eq!(std::fs::read(&b).unwrap(), b"old glb");
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 3);
    }

    #[test]
    fn a_dropped_set_removes_its_temporaries() {
        let dir = tempfile::tempdir().unwrap();
        let a = dir.path().join("frame_0000.png");
        {
            let mut set = StagedSet::new();
            set.write(&a, b"x").unwrap();
        }
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0);
    }
}
