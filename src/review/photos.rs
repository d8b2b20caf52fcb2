//! Decoded photos kept between requests. Every edit on the review page refits the subject
//! and every re-detection reads both photos; decoding a 1-MP pair again each time costs
//! more than the fit's own arithmetic, so the server keeps the last few subjects' photos,
//! each stamped with its path, size and modification time, and decodes again only when a
//! stamp changes (the operator replaced a photo) or the subject fell out of the cache.
//!
//! The fitter still checks each cached photo's size and hash against the landmark file, so
//! a stale entry can never fit points to the wrong photo.

use crate::error::Result;
use crate::geometry::View;
use crate::landmarks::file::LandmarkFile;
use crate::photo::{LoadedPhoto, SubjectPhotos};
use std::collections::VecDeque;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex, MutexGuard};
use std::time::SystemTime;

/// Subjects whose photos are kept: the one being edited and the one before it (an operator
/// going back and forth in the queue). Each holds two decoded photos, about 6 MB per
/// 1-MP pair, so the cache stays small whatever the queue's length.
pub const CACHED_SUBJECTS: usize = 2;

/// What a view whose named photo is missing gives.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Missing {
    /// The read's error, naming the photo (re-detection needs every named photo).
    Refuse,
    /// No photo for that view (the fit textures it with plain skin and warns).
    Skip,
}

/// One photo's identity on disk.
#[derive(Clone, Debug, PartialEq, Eq)]
struct Stamp {
    view: View,
    path: PathBuf,
    /// Size and modification time; `None` when the file is missing.
    state: Option<(u64, Option<SystemTime>)>,
}

/// A cache of decoded subject photos; see the module documentation.
#[derive(Debug, Default)]
pub struct PhotoCache {
    /// Most recently used first.
    entries: Mutex<VecDeque<(Vec<Stamp>, Arc<SubjectPhotos>)>>,
}

impl PhotoCache {
    /// An empty cache.
    pub fn new() -> PhotoCache {
        PhotoCache::default()
    }

    /// The photos `file` (saved at `landmarks`) names, read relative to its folder: from
    /// the cache when no photo changed on disk, else read, decoded and cached.
    ///
    /// # Errors
    /// The photo loader's, naming the photo; with [`Missing::Refuse`], also a named photo
    /// that is missing.
    pub fn photos(
        &self,
        file: &LandmarkFile,
        landmarks: &Path,
        missing: Missing,
    ) -> Result<Arc<SubjectPhotos>> {
        let key = stamps(file, landmarks);
        if let Some(hit) = self.lookup(&key) {
            return Ok(hit);
        }
        // Decoded outside the lock: two requests may both decode, neither waits on the other.
        let mut photos = SubjectPhotos::default();
        for stamp in &key {
            if stamp.state.is_none() && missing == Missing::Skip {
                continue;
            }
            let photo = Some(LoadedPhoto::load(&stamp.path)?);
            match stamp.view {
                View::Front => photos.front = photo,
                View::Side => photos.side = photo,
            }
        }
        let photos = Arc::new(photos);
        let mut entries = lock(&self.entries);
        entries.retain(|(k, _)| k != &key);
        entries.push_front((key, Arc::clone(&photos)));
        entries.truncate(CACHED_SUBJECTS);
        Ok(photos)
    }

    /// The cached photos stamped `key`, moved to the front.
    fn lookup(&self, key: &[Stamp]) -> Option<Arc<SubjectPhotos>> {
        let mut entries = lock(&self.entries);
        let at = entries.iter().position(|(k, _)| k == key)?;
        let entry = entries.remove(at)?;
        let photos = Arc::clone(&entry.1);
        entries.push_front(entry);
        Some(photos)
    }
}

/// Locks the cache, recovering it when another thread panicked while holding it (the list
/// is consistent between statements).
fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|p| p.into_inner())
}

/// The stamps of every photo `file` names, front first.
fn stamps(file: &LandmarkFile, landmarks: &Path) -> Vec<Stamp> {
    let dir = landmarks.parent().unwrap_or(Path::new("."));
    View::ALL
        .into_iter()
        .filter_map(|view| {
            let path = dir.join(&file.view(view)?.image);
            let state = std::fs::metadata(&path)
                .ok()
                .map(|m| (m.len(), m.modified().ok()));
            Some(Stamp { view, path, state })
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::detect::{detect_files, DetectConfig, Photos};
    use crate::model::generic::bundled_generic;

    /// A copy of the bundled sample with its landmark file, in a temporary folder.
    fn sample() -> (tempfile::TempDir, PathBuf, LandmarkFile) {
        let dir = tempfile::tempdir().unwrap();
        for f in ["front.png", "side.png"] {
            std::fs::copy(crate::sample::sample_dir().join(f), dir.path().join(f)).unwrap();
        }
        let path = dir.path().join("landmarks.json");
        let photos = Photos {
            front: Some(dir.path().join("front.png")),
            side: Some(dir.path().join("side.png")),
        };
        let generic = bundled_generic().unwrap();
        let file = detect_files(&photos, &path, "s", &generic, &DetectConfig::default())
            .unwrap()
            .file;
        (dir, path, file)
    }

    #[test]
    fn a_second_request_gets_the_same_decoded_photos() {
        let (_dir, path, file) = sample();
        let cache = PhotoCache::new();
        let a = cache.photos(&file, &path, Missing::Refuse).unwrap();
        let b = cache.photos(&file, &path, Missing::Refuse).unwrap();
        assert!(Arc::ptr_eq(&a, &b));
        assert!(a.front.is_some() && a.side.is_some());
    }

    #[test]
    fn a_photo_replaced_on_disk_is_decoded_again() {
        let (dir, path, file) = sample();
        let cache = PhotoCache::new();
        let a = cache.photos(&file, &path, Missing::Refuse).unwrap();
        let side = dir.path().join("side.png");
        let mut bytes = std::fs::read(&side).unwrap();
        bytes.extend_from_slice(b"trailing");
        std::fs::write(&side, bytes).unwrap();
        let b = cache.photos(&file, &path, Missing::Refuse).unwrap();
        assert!(!Arc::ptr_eq(&a, &b));
    }

    #[test]
    fn a_missing_photo_is_refused_or_skipped_as_asked() {
        let (dir, path, file) = sample();
        std::fs::remove_file(dir.path().join("front.png")).unwrap();
        let cache = PhotoCache::new();
        let err = cache
            .photos(&file, &path, Missing::Refuse)
            .unwrap_err()
            .to_string();
        assert!(err.contains("front.png"), "{err}");
        let skipped = cache.photos(&file, &path, Missing::Skip).unwrap();
        assert!(skipped.front.is_none() && skipped.side.is_some());
    }

    #[test]
    fn the_cache_keeps_only_the_latest_subjects() {
        let (_dir, path, file) = sample();
        let cache = PhotoCache::new();
        let first = cache.photos(&file, &path, Missing::Refuse).unwrap();
        for _ in 0..CACHED_SUBJECTS {
            let (_other_dir, other_path, other_file) = sample();
            cache
                .photos(&other_file, &other_path, Missing::Refuse)
                .unwrap();
        }
        let again = cache.photos(&file, &path, Missing::Refuse).unwrap();
        assert!(!Arc::ptr_eq(&first, &again));
        assert_eq!(lock(&cache.entries).len(), CACHED_SUBJECTS);
    }
}
