//! One batch at a time on an output folder: the run holds an exclusive `flock` on a lock
//! file in `OUT` holding its pid, so a second batch on the same folder (or the same shard
//! of it) refuses with the holder's pid instead of redoing every subject beside it.
//!
//! Why `flock` and a pid both: the kernel drops the lock when its holder dies, however it
//! dies, so a lock left by a killed run is never mistaken for a live one; the pid is only
//! for the messages. The file is emptied, not removed, when the run ends: removing a
//! locked file lets a third run lock a new file of the same name while a second still
//! holds the old one. A lock file that still names a pid when it is taken was left by a
//! run that was killed; that is said in a warning.

use crate::error::{Error, Result};
use std::io::{Read, Seek, Write};
use std::path::{Path, PathBuf};

/// The lock file of `OUT` for a whole run, or for one shard of it (shards of one folder
/// run at once on several machines, each on its own subjects).
pub fn lock_name(shard: &super::plan::Shard) -> String {
    if shard.is_whole() {
        ".facefit-batch.lock".to_owned()
    } else {
        format!(
            ".facefit-batch-shard-{}-of-{}.lock",
            shard.index, shard.count
        )
    }
}

/// A held lock; dropping it empties the file and releases the lock.
#[derive(Debug)]
pub struct BatchLock {
    file: std::fs::File,
    path: PathBuf,
}

/// What taking the lock found.
#[derive(Debug, PartialEq, Eq)]
pub enum Taken {
    /// The lock was free.
    Free,
    /// The lock file named this pid, which no longer holds it (a killed run).
    Stale(String),
}

impl BatchLock {
    /// Takes the lock `name` in `out`.
    ///
    /// # Errors
    /// [`Error::Invalid`] naming the lock file when another live batch holds it (with its
    /// pid); [`Error::Io`] when the file cannot be opened or written.
    pub fn take(out: &Path, name: &str) -> Result<(BatchLock, Taken)> {
        let path = out.join(name);
        let io = |e| Error::io(&path, e);
        let mut file = std::fs::OpenOptions::new()
            .read(true)
            .write(true)
            .create(true)
            .truncate(false)
            .open(&path)
            .map_err(io)?;
        let mut holder = String::new();
        // A lock file is a pid and a newline; more is not ours to read.
        (&file).take(64).read_to_string(&mut holder).map_err(io)?;
        let holder = holder.trim().to_owned();
        if !try_lock(&file) {
            let who = if holder.is_empty() {
                "another batch".to_owned()
            } else {
                format!("another batch (pid {holder})")
            };
            return Err(Error::invalid(
                &path,
                format!(
                    "{who} is running on {}; wait for it to finish (two batches on one folder would both redo every subject)",
                    out.display()
                ),
            ));
        }
        let taken = if holder.is_empty() {
            Taken::Free
        } else {
            Taken::Stale(holder)
        };
        file.set_len(0).map_err(io)?;
        file.rewind().map_err(io)?;
        writeln!(file, "{}", std::process::id()).map_err(io)?;
        file.sync_all().map_err(io)?;
        Ok((BatchLock { file, path }, taken))
    }

    /// The lock file.
    pub fn path(&self) -> &Path {
        &self.path
    }
}

impl Drop for BatchLock {
    fn drop(&mut self) {
        // Emptied so the next run does not report a stale lock; the flock goes with the
        // file handle. A failure only costs that warning.
        let _ = self.file.set_len(0);
    }
}

/// Takes an exclusive `flock` without waiting; whether it was taken.
#[cfg(unix)]
fn try_lock(file: &std::fs::File) -> bool {
    use std::os::unix::io::AsRawFd;
    // SAFETY: flock on a file descriptor this handle owns for its lifetime.
    unsafe { libc::flock(file.as_raw_fd(), libc::LOCK_EX | libc::LOCK_NB) == 0 }
}

/// Without `flock` the lock is advisory only through the pid in the file.
#[cfg(not(unix))]
fn try_lock(_file: &std::fs::File) -> bool {
    true
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_second_batch_on_the_folder_is_refused_naming_the_holders_pid() {
        let dir = tempfile::tempdir().unwrap();
        let (first, taken) = BatchLock::take(dir.path(), ".facefit-batch.lock").unwrap();
        assert_eq!(taken, Taken::Free);
        let err = BatchLock::take(dir.path(), ".facefit-batch.lock")
            .unwrap_err()
            .to_string();
        let pid = std::process::id().to_string();
        assert!(
            err.contains(".facefit-batch.lock") && err.contains(&format!("pid {pid}")),
            "{err}"
        );
        drop(first);
        let (_again, taken) = BatchLock::take(dir.path(), ".facefit-batch.lock").unwrap();
        assert_eq!(taken, Taken::Free, "a finished run leaves no stale lock");
    }

    #[test]
    fn a_lock_left_by_a_killed_run_is_taken_over_as_stale() {
        let dir = tempfile::tempdir().unwrap();
        std::fs::write(dir.path().join(".facefit-batch.lock"), "4242\n").unwrap();
        let (lock, taken) = BatchLock::take(dir.path(), ".facefit-batch.lock").unwrap();
        assert_eq!(taken, Taken::Stale("4242".into()));
        let now = std::fs::read_to_string(lock.path()).unwrap();
        assert_eq!(now.trim(), std::process::id().to_string());
    }

    #[test]
    fn shards_of_one_folder_have_locks_of_their_own() {
        use super::super::plan::Shard;
        let whole = lock_name(&Shard { index: 0, count: 1 });
        let one = lock_name(&Shard { index: 1, count: 4 });
        assert_eq!(whole, ".facefit-batch.lock");
        assert_eq!(one, ".facefit-batch-shard-1-of-4.lock");
    }
}
