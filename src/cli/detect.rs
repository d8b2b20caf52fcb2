//! `facefit detect --front F --side S -o landmarks.json [--overlay DIR]`.

use crate::detect::{detect_images_with, existing_landmarks, overlay, DetectConfig, Photos};
use crate::error::{Error, Result};
use crate::geometry::View;
use crate::model::generic::bundled_generic;
use clap::Args;
use image::DynamicImage;
use std::path::PathBuf;

/// Flags of `facefit detect`.
#[derive(Debug, Args)]
#[command(
    after_help = "Example:\n  facefit detect --front s001/front.jpg --side s001/side.jpg -o s001/landmarks.json --overlay s001/review\n\nEither photo alone also works. Running again on an existing landmark file keeps every\npoint an operator placed (source manual) exactly and uses them to guide the rest."
)]
pub struct DetectArgs {
    /// The front photo (JPEG or PNG).
    #[arg(long)]
    front: Option<PathBuf>,
    /// The side (profile) photo (JPEG or PNG), facing either way.
    #[arg(long)]
    side: Option<PathBuf>,
    /// The landmark file to write (merged with it when it exists).
    #[arg(short, long)]
    out: PathBuf,
    /// Folder for review pictures: each photo with every point drawn and labelled, named
    /// after the photo (`front.jpg` -> `front.overlay.png`).
    #[arg(long)]
    overlay: Option<PathBuf>,
    /// Subject id recorded in the file (default: the landmark file's folder name).
    #[arg(long)]
    subject: Option<String>,
}

/// Validated settings of `facefit detect`.
#[derive(Debug)]
pub struct DetectSettings {
    /// The photos.
    pub photos: Photos,
    /// The landmark file.
    pub out: PathBuf,
    /// Review-picture folder.
    pub overlay: Option<PathBuf>,
    /// The review picture of each given photo, in [`DetectSettings::overlay`] (see
    /// [`overlay_names`]).
    pub overlay_files: Vec<(View, PathBuf)>,
    /// Subject id.
    pub subject: String,
}

impl DetectArgs {
    /// Checks the flags before any work.
    ///
    /// # Errors
    /// [`Error::Setting`] when no photo is given, the output is a folder, the overlay
    /// folder is a file, or a review picture would overwrite a photo or the landmark file.
    pub fn settings(self) -> Result<DetectSettings> {
        crate::detect::require_a_photo(self.front.is_some() || self.side.is_some())?;
        if self.out.is_dir() {
            return Err(Error::Setting(format!(
                "-o {}: is a folder; give the landmark file's path",
                self.out.display()
            )));
        }
        if let Some(o) = &self.overlay {
            super::fit::check_out_dir(o)?;
        }
        let given: Vec<(View, PathBuf)> = [(View::Front, &self.front), (View::Side, &self.side)]
            .into_iter()
            .filter_map(|(v, p)| p.clone().map(|p| (v, p)))
            .collect();
        let mut overlay_files = Vec::new();
        if let Some(dir) = &self.overlay {
            // Never draw over an input: `--overlay .` in a subject's folder used to
            // replace its front.png with the picture.
            let inputs: Vec<&PathBuf> = given.iter().map(|(_, p)| p).chain([&self.out]).collect();
            for (view, name) in overlay_names(&given) {
                let pic = dir.join(name);
                if let Some(input) = inputs.iter().find(|i| same_file(&pic, i)) {
                    return Err(Error::Setting(format!(
                        "--overlay {}: its review picture {} would overwrite {}; give another folder",
                        dir.display(),
                        pic.display(),
                        input.display()
                    )));
                }
                overlay_files.push((view, pic));
            }
        }
        let subject = self.subject.unwrap_or_else(|| {
            std::fs::canonicalize(
                self.out
                    .parent()
                    .filter(|p| !p.as_os_str().is_empty())
                    .unwrap_or(std::path::Path::new(".")),
            )
            .ok()
            .and_then(|d| d.file_name().map(|n| n.to_string_lossy().into_owned()))
            .unwrap_or_else(|| "subject".into())
        });
        Ok(DetectSettings {
            photos: Photos {
                front: self.front,
                side: self.side,
            },
            out: self.out,
            overlay: self.overlay,
            overlay_files,
            subject,
        })
    }
}

/// The review pictures' file names: each photo's stem with `.overlay.png`, and the view
/// too when both photos have the same stem (`a/face.jpg`, `b/face.jpg`).
pub fn overlay_names(photos: &[(View, PathBuf)]) -> Vec<(View, String)> {
    let stem = |p: &PathBuf| {
        p.file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default()
    };
    let shared = photos.len() > 1 && photos.iter().all(|(_, p)| stem(p) == stem(&photos[0].1));
    photos
        .iter()
        .map(|(v, p)| {
            let name = if shared || stem(p).is_empty() {
                format!("{}.{v}.overlay.png", stem(p))
            } else {
                format!("{}.overlay.png", stem(p))
            };
            (*v, name)
        })
        .collect()
}

/// Whether `a` and `b` name the same file: both exist and resolve to one path, or
/// (neither resolving) they are equal as written.
fn same_file(a: &std::path::Path, b: &std::path::Path) -> bool {
    match (std::fs::canonicalize(a), std::fs::canonicalize(b)) {
        (Ok(a), Ok(b)) => a == b,
        (Err(_), Err(_)) => a == b,
        _ => false,
    }
}

/// Runs `facefit detect`.
///
/// # Errors
/// Whatever detection refuses (no face, unreadable photo, an existing file made for other
/// photos), naming the file.
pub fn run(s: &DetectSettings) -> Result<()> {
    let generic = bundled_generic()?;
    // An existing landmark file is checked first: it is quick, and a broken one is then
    // reported at once, not after the photos' decoding nor only once a broken photo is
    // fixed.
    let existing = existing_landmarks(&s.out)?;
    // Read and decoded once: for detection and for the overlays.
    let photos = s.photos.load()?;
    let outcome = detect_images_with(
        &photos,
        existing,
        &s.out,
        &s.subject,
        &generic,
        &DetectConfig::default(),
    )?;
    if let Some(dir) = s.out.parent().filter(|p| !p.as_os_str().is_empty()) {
        crate::io::create_dir(dir)?;
    }
    // The landmark file and its review pictures land together or not at all.
    let mut set = crate::io::StagedSet::new();
    outcome.file.stage(&mut set, &s.out)?;
    let mut overlays = Vec::new();
    if let Some(dir) = &s.overlay {
        crate::io::create_dir(dir)?;
        for (view, p) in &s.overlay_files {
            let Some(photo) = photos
                .get(*view)
                .filter(|p| outcome.no_face.as_ref() != Some(&p.path))
            else {
                continue;
            };
            let pic = overlay::draw_overlay(&photo.image, &outcome.file, *view)?;
            set.write_png(p, &DynamicImage::ImageRgb8(pic))?;
            overlays.push(p);
        }
    }
    set.commit()?;
    for w in &outcome.warnings {
        eprintln!("facefit: warning: {w}");
    }
    println!("wrote {}", s.out.display());
    for p in overlays {
        println!("  overlay: {}", p.display());
    }
    if let Some(photo) = outcome.no_face {
        // The good view's points are saved; the run still fails, so a script notices.
        return Err(Error::NoFaceInOne {
            photo,
            written: s.out.clone(),
        });
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn detect_with_overlays_reads_and_decodes_each_photo_once() {
        use crate::io::counted::{DECODES, READS};
        let dir = tempfile::tempdir().unwrap();
        let photos: Vec<PathBuf> = ["front.png", "side.png"]
            .iter()
            .map(|f| {
                let p = dir.path().join(f);
                std::fs::copy(crate::sample::sample_dir().join(f), &p).unwrap();
                p
            })
            .collect();
        let settings = DetectArgs {
            front: Some(photos[0].clone()),
            side: Some(photos[1].clone()),
            out: dir.path().join("landmarks.json"),
            overlay: Some(dir.path().join("review")),
            subject: None,
        }
        .settings()
        .unwrap();
        run(&settings).unwrap();
        for view in ["front", "side"] {
            assert!(dir
                .path()
                .join(format!("review/{view}.overlay.png"))
                .is_file());
        }
        for p in &photos {
            assert_eq!((READS.of(p), DECODES.of(p)), (1, 1), "{}", p.display());
        }
    }

    #[test]
    fn review_pictures_are_named_after_their_photos_and_apart_when_the_names_clash() {
        let names = |photos: &[(View, &str)]| {
            let photos: Vec<_> = photos.iter().map(|(v, p)| (*v, PathBuf::from(p))).collect();
            overlay_names(&photos)
                .into_iter()
                .map(|(_, n)| n)
                .collect::<Vec<_>>()
        };
        assert_eq!(
            names(&[(View::Front, "s/front.jpg"), (View::Side, "s/side.png")]),
            ["front.overlay.png", "side.overlay.png"]
        );
        assert_eq!(
            names(&[(View::Front, "a/face.jpg"), (View::Side, "b/face.jpg")]),
            ["face.front.overlay.png", "face.side.overlay.png"]
        );
        assert_eq!(names(&[(View::Side, "p.png")]), ["p.overlay.png"]);
    }

    #[test]
    fn a_review_picture_that_would_overwrite_an_input_is_refused_before_any_work() {
        let dir = tempfile::tempdir().unwrap();
        let photo = dir.path().join("front.png");
        std::fs::copy(crate::sample::sample_dir().join("front.png"), &photo).unwrap();
        // The landmark file named as the front photo's review picture will be.
        let out = dir.path().join("front.overlay.png");
        std::fs::write(&out, b"an operator's file").unwrap();
        let err = DetectArgs {
            front: Some(photo.clone()),
            side: None,
            out: out.clone(),
            overlay: Some(dir.path().to_path_buf()),
            subject: None,
        }
        .settings()
        .unwrap_err()
        .to_string();
        assert!(
            err.contains("would overwrite") && err.contains("front.overlay.png"),
            "{err}"
        );
        assert_eq!(std::fs::read(&out).unwrap(), b"an operator's file");
        // Photos and pictures apart, as `--overlay .` in a subject's folder gives.
        let fine = DetectArgs {
            front: Some(photo),
            side: None,
            out: dir.path().join("landmarks.json"),
            overlay: Some(dir.path().to_path_buf()),
            subject: None,
        }
        .settings()
        .unwrap();
        assert_eq!(
            fine.overlay_files,
            [(View::Front, dir.path().join("front.overlay.png"))]
        );
    }
}
