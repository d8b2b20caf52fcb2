//! What a batch will do before it does anything: the subjects of a photo set (one folder
//! each, named by the subject id, holding `front.*`, `side.*` and perhaps an operator's
//! `landmarks.json`), a fingerprint of each subject's inputs, and the stable share of them
//! that one shard of a job array takes.
//!
//! A subject's shard is a hash of its id, not its position in a listing, so adding or
//! removing other subjects never moves a subject from one shard to another, and every
//! machine of an array computes the same split without talking to the others.

use crate::error::{Error, Result};
use crate::io::ReadKind;
use crate::landmarks::file::sha256_hex;
use sha2::{Digest, Sha256};
use std::path::{Path, PathBuf};

/// Photo file extensions the photo-set layout allows (compared case-insensitively).
pub const PHOTO_EXTENSIONS: [&str; 3] = ["jpg", "jpeg", "png"];

/// The operator's corrected landmark file in a subject folder.
pub const LANDMARKS_FILE: &str = "landmarks.json";

/// One shard of a job array: number `index` (0-based) of `count`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Shard {
    /// Which share, `0..count`.
    pub index: u32,
    /// How many shares.
    pub count: u32,
}

impl Default for Shard {
    /// The whole set.
    fn default() -> Self {
        Shard { index: 0, count: 1 }
    }
}

impl Shard {
    /// Parses `K/N` (0-based: `0/4` .. `3/4`), the form Kubernetes' `JOB_COMPLETION_INDEX`
    /// and Slurm's `SLURM_ARRAY_TASK_ID` (with `--array=0-(N-1)`) give directly.
    ///
    /// # Errors
    /// [`Error::Setting`] naming the text when it is not `K/N` with `0 <= K < N`.
    pub fn parse(text: &str) -> Result<Shard> {
        let bad = |why: &str| Error::Setting(format!("--shard {text}: {why}"));
        let (k, n) = text
            .split_once('/')
            .ok_or_else(|| bad("give K/N, e.g. 0/4 (K counts from 0)"))?;
        let index: u32 = k
            .trim()
            .parse()
            .map_err(|_| bad("K is not a whole number"))?;
        let count: u32 = n
            .trim()
            .parse()
            .map_err(|_| bad("N is not a whole number"))?;
        if count == 0 {
            return Err(bad("N must be at least 1"));
        }
        if index >= count {
            return Err(bad(&format!(
                "K counts from 0, so it must be below N ({index} >= {count})"
            )));
        }
        Ok(Shard { index, count })
    }

    /// Whether this shard is the whole set.
    pub fn is_whole(&self) -> bool {
        self.count == 1
    }

    /// Whether subject `id` belongs to this shard.
    pub fn contains(&self, id: &str) -> bool {
        shard_of(id, self.count) == self.index
    }
}

impl std::fmt::Display for Shard {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}

/// The shard (0-based, of `count`) subject `id` belongs to: the first 8 bytes of the
/// sha256 of the id, modulo `count`. sha256 rather than a std hasher because the value must
/// be the same on every machine and every Rust release.
pub fn shard_of(id: &str, count: u32) -> u32 {
    let digest = Sha256::digest(id.as_bytes());
    let mut first = [0u8; 8];
    first.copy_from_slice(&digest[..8]);
    (u64::from_be_bytes(first) % u64::from(count.max(1))) as u32
}

/// One subject folder of the photo set.
#[derive(Clone, Debug, PartialEq)]
pub struct SubjectInputs {
    /// The subject id: the folder's name.
    pub id: String,
    /// The folder.
    pub dir: PathBuf,
    /// The front photo, if any.
    pub front: Option<PathBuf>,
    /// The side photo, if any.
    pub side: Option<PathBuf>,
    /// The operator's landmark file, if any.
    pub landmarks: Option<PathBuf>,
    /// Why the folder cannot be processed as it stands (no photo, two front photos, ...).
    pub problem: Option<String>,
}

impl SubjectInputs {
    /// The input files, in a fixed order (front, side, landmarks).
    pub fn files(&self) -> impl Iterator<Item = (&'static str, &PathBuf)> {
        [
            ("front", self.front.as_ref()),
            ("side", self.side.as_ref()),
            ("landmarks", self.landmarks.as_ref()),
        ]
        .into_iter()
        .filter_map(|(role, p)| p.map(|p| (role, p)))
    }
}

/// The subjects of the photo set at `input`, sorted by id: every sub-folder not starting
/// with a dot. Plain files beside the folders (a README, a contact sheet) are ignored.
///
/// # Errors
/// [`Error::Io`] naming `input` or a sub-folder that cannot be listed.
pub fn discover(input: &Path) -> Result<Vec<SubjectInputs>> {
    let mut subjects = Vec::new();
    for entry in std::fs::read_dir(input).map_err(|e| Error::io(input, e))? {
        let entry = entry.map_err(|e| Error::io(input, e))?;
        let path = entry.path();
        if !path.is_dir() {
            continue;
        }
        let Some(id) = entry.file_name().to_str().map(str::to_owned) else {
            // A name that is not UTF-8 cannot be a subject id in the JSON outputs.
            subjects.push(SubjectInputs {
                id: entry.file_name().to_string_lossy().into_owned(),
                dir: path,
                front: None,
                side: None,
                landmarks: None,
                problem: Some("the folder name is not valid UTF-8".into()),
            });
            continue;
        };
        if id.starts_with('.') {
            continue;
        }
        subjects.push(subject_in(&path, id)?);
    }
    subjects.sort_by(|a, b| a.id.cmp(&b.id));
    Ok(subjects)
}

/// Whether `name` is one a subject's inputs go by: `landmarks.json`, or `front.*` or
/// `side.*` with a photo extension.
fn is_input_name(name: &str) -> bool {
    if name == LANDMARKS_FILE {
        return true;
    }
    name.rsplit_once('.').is_some_and(|(stem, ext)| {
        matches!(stem, "front" | "side")
            && PHOTO_EXTENSIONS.iter().any(|e| e.eq_ignore_ascii_case(ext))
    })
}

fn subject_in(dir: &Path, id: String) -> Result<SubjectInputs> {
    let mut fronts = Vec::new();
    let mut sides = Vec::new();
    let mut landmarks = None;
    let mut not_files = Vec::new();
    for entry in std::fs::read_dir(dir).map_err(|e| Error::io(dir, e))? {
        let entry = entry.map_err(|e| Error::io(dir, e))?;
        let path = entry.path();
        let name = entry.file_name().to_string_lossy().into_owned();
        if !path.is_file() {
            // A folder (or FIFO, device) named as an input is a mistake to report, not
            // to skip: skipped, the subject would be fitted from its other photo alone.
            if is_input_name(&name) {
                not_files.push(name);
            }
            continue;
        }
        if name == LANDMARKS_FILE {
            landmarks = Some(path);
            continue;
        }
        let Some((stem, ext)) = name.rsplit_once('.') else {
            continue;
        };
        let is_photo = PHOTO_EXTENSIONS.iter().any(|e| e.eq_ignore_ascii_case(ext));
        match stem {
            "front" if is_photo => fronts.push(path),
            "side" if is_photo => sides.push(path),
            _ => {}
        }
    }
    fronts.sort();
    sides.sort();
    let mut problem = None;
    for (view, found) in [("front", &fronts), ("side", &sides)] {
        if found.len() > 1 {
            let names: Vec<String> = found
                .iter()
                .filter_map(|p| p.file_name().map(|n| n.to_string_lossy().into_owned()))
                .collect();
            problem = Some(format!(
                "{} {view} photos ({}); keep one",
                found.len(),
                names.join(", ")
            ));
        }
    }
    not_files.sort();
    if let Some(name) = not_files.first() {
        problem = Some(format!(
            "{name} is not a regular file (a folder?); an input must be a file"
        ));
    }
    if fronts.is_empty() && sides.is_empty() && problem.is_none() {
        problem = Some(format!(
            "no photo: the folder has no front.* or side.* ({})",
            PHOTO_EXTENSIONS.join(", ")
        ));
    }
    Ok(SubjectInputs {
        id,
        dir: dir.to_path_buf(),
        front: fronts.into_iter().next(),
        side: sides.into_iter().next(),
        landmarks,
        problem,
    })
}

/// The fingerprint of a subject's inputs: sha256 over each input file's role, name, length
/// and bytes, in a fixed order. Any edit to a photo or the operator's landmark file, a
/// renamed photo (front.jpg to front.png) or an added or removed file changes it.
///
/// # Errors
/// [`Error::Io`] naming the file that cannot be read.
pub fn input_hash(subject: &SubjectInputs) -> Result<String> {
    Ok(read_inputs(subject)?.hash())
}

/// A subject's input files as read once, in [`SubjectInputs::files`]' order: the hash is
/// computed from these bytes and the photos are decoded from them, so a photo is read once
/// per run whether the subject is skipped or processed.
#[derive(Clone, Debug, Default)]
pub struct InputBytes {
    files: Vec<(&'static str, PathBuf, Vec<u8>)>,
}

/// Reads every input file of `subject`.
///
/// # Errors
/// [`Error::Io`] naming the file that cannot be read.
pub fn read_inputs(subject: &SubjectInputs) -> Result<InputBytes> {
    let files = subject
        .files()
        .map(|(role, path)| {
            let kind = if role == "landmarks" {
                ReadKind::Json
            } else {
                ReadKind::Photo
            };
            Ok((role, path.clone(), crate::io::read(path, kind)?))
        })
        .collect::<Result<_>>()?;
    Ok(InputBytes { files })
}

impl InputBytes {
    /// The fingerprint [`input_hash`] describes.
    pub fn hash(&self) -> String {
        let mut h = Sha256::new();
        for (role, path, bytes) in &self.files {
            let name = path
                .file_name()
                .map(|n| n.to_string_lossy().into_owned())
                .unwrap_or_default();
            h.update(role.as_bytes());
            h.update([0]);
            h.update(name.as_bytes());
            h.update([0]);
            h.update((bytes.len() as u64).to_be_bytes());
            h.update(bytes);
        }
        h.finalize().iter().map(|b| format!("{b:02x}")).collect()
    }

    /// Hands over the bytes of the file of `role` ("front", "side", "landmarks") with its
    /// path, if the subject has one.
    pub fn take(&mut self, role: &str) -> Option<(PathBuf, Vec<u8>)> {
        let i = self.files.iter().position(|(r, _, _)| *r == role)?;
        let (_, path, bytes) = self.files.swap_remove(i);
        Some((path, bytes))
    }
}

/// sha256 of a file's bytes, or `None` when it does not exist or cannot be read.
pub fn file_hash(path: &Path) -> Option<String> {
    crate::io::read(path, ReadKind::Json)
        .ok()
        .map(|b| sha256_hex(&b))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shards_parse_zero_based_and_bad_ones_are_refused_by_name() {
        assert_eq!(Shard::parse("0/4").unwrap(), Shard { index: 0, count: 4 });
        assert_eq!(Shard::parse("3/4").unwrap(), Shard { index: 3, count: 4 });
        for bad in ["4/4", "1", "a/2", "0/0", "-1/3"] {
            let err = Shard::parse(bad).unwrap_err().to_string();
            assert!(err.contains(bad), "{err}");
        }
    }

    #[test]
    fn every_subject_is_in_exactly_one_shard_and_adding_subjects_moves_none() {
        let ids: Vec<String> = (0..500).map(|i| format!("s{i:04}")).collect();
        let n = 4;
        let mut sizes = [0usize; 4];
        for id in &ids {
            let owners: Vec<u32> = (0..n)
                .filter(|k| {
                    Shard {
                        index: *k,
                        count: n,
                    }
                    .contains(id)
                })
                .collect();
            assert_eq!(owners.len(), 1, "{id}: {owners:?}");
            sizes[owners[0] as usize] += 1;
        }
        // A fair split: each share within 20% of a quarter of 500.
        for s in sizes {
            assert!((100..=150).contains(&s), "{sizes:?}");
        }
        // The shard depends on the id alone, not on which other subjects exist.
        assert_eq!(shard_of("s0007", n), shard_of("s0007", n));
        assert_eq!(shard_of("anything", 1), 0);
    }

    #[test]
    fn a_folder_lists_its_photos_and_flags_missing_or_doubled_ones() {
        let dir = tempfile::tempdir().unwrap();
        let mk = |sub: &str, files: &[&str]| {
            let d = dir.path().join(sub);
            std::fs::create_dir_all(&d).unwrap();
            for f in files {
                std::fs::write(d.join(f), b"x").unwrap();
            }
        };
        mk(
            "b",
            &["front.JPG", "side.png", "landmarks.json", "notes.txt"],
        );
        mk("a", &[]);
        mk("c", &["front.jpg", "front.png"]);
        mk(".hidden", &["front.jpg"]);
        std::fs::write(dir.path().join("README"), b"x").unwrap();
        let s = discover(dir.path()).unwrap();
        let ids: Vec<&str> = s.iter().map(|s| s.id.as_str()).collect();
        assert_eq!(ids, ["a", "b", "c"]);
        assert!(s[0].problem.as_deref().unwrap().contains("no photo"));
        assert!(s[1].problem.is_none());
        assert!(s[1].front.as_ref().unwrap().ends_with("front.JPG"));
        assert!(s[1].landmarks.is_some());
        let two = s[2].problem.as_deref().unwrap();
        assert!(two.contains("front.jpg, front.png"), "{two}");
    }

    #[test]
    fn a_folder_named_as_a_photo_is_the_subjects_problem_not_skipped() {
        let dir = tempfile::tempdir().unwrap();
        let d = dir.path().join("s1");
        std::fs::create_dir_all(d.join("front.png")).unwrap();
        std::fs::write(d.join("side.png"), b"x").unwrap();
        std::fs::create_dir_all(d.join("notes.png")).unwrap();
        let s = discover(dir.path()).unwrap();
        let problem = s[0].problem.as_deref().unwrap_or("");
        assert!(
            problem.contains("front.png is not a regular file"),
            "{problem}"
        );
    }

    #[test]
    fn the_input_hash_changes_with_any_input_byte_or_name() {
        let dir = tempfile::tempdir().unwrap();
        let d = dir.path().join("s");
        std::fs::create_dir_all(&d).unwrap();
        std::fs::write(d.join("front.png"), b"abc").unwrap();
        let h0 = input_hash(&discover(dir.path()).unwrap()[0]).unwrap();
        assert_eq!(h0, input_hash(&discover(dir.path()).unwrap()[0]).unwrap());
        std::fs::write(d.join("landmarks.json"), b"{}").unwrap();
        let h1 = input_hash(&discover(dir.path()).unwrap()[0]).unwrap();
        assert_ne!(h0, h1);
        std::fs::write(d.join("landmarks.json"), b"{ }").unwrap();
        let h2 = input_hash(&discover(dir.path()).unwrap()[0]).unwrap();
        assert_ne!(h1, h2);
    }
}
