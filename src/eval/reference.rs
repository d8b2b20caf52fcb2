//! Reference points on real photos, the input of `facefit eval --reference`: either one
//! reference file listing many photos (the format of the team's `realdev` set,
//! `facefit-realdev-reference`, docs/formats.md), or a folder of subject folders each with a
//! `reference.json` in the landmarks format. Either way every photo becomes one
//! [`ReferencePhoto`]: the photo, its view, the person it shows, and its reference points as
//! a one-view [`LandmarkFile`], so that it is scored by the same [`super::metrics`] code as a
//! synthetic truth file and drawn by the same sheet code.
//!
//! A photo is one view detected alone: a real set seldom has a front and a profile of one
//! sitting, and reading each photo alone measures each detector without the cross-check's
//! help. An `oblique` photo is read as a side view (its visible points are a profile's).

use crate::error::{Error, Result};
use crate::geometry::{Facing, PixelPoint, View};
use crate::landmarks::file::{LandmarkFile, Observation, PointObservations, Source, Views};
use crate::landmarks::scheme::LandmarkId;
use serde_json::Value;
use std::collections::BTreeMap;
use std::path::{Component, Path, PathBuf};

/// The reference file's format name.
pub const REFERENCE_FORMAT: &str = "facefit-realdev-reference";
/// The reference file's format version.
pub const REFERENCE_VERSION: u64 = 1;
/// A subject folder's reference landmarks, in the landmarks format.
pub const SUBJECT_REFERENCE_FILE: &str = "reference.json";
/// Digits after the `S` of a person id in a file name (`S001`): the NIST set's subjects.
const PERSON_DIGITS: usize = 3;

/// How a reference names a photo's view: a front, a strict profile, or a near-profile.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum ReferenceView {
    /// A frontal photo, read by the front detector.
    Front,
    /// A profile, read by the side detector.
    Side,
    /// A near-profile (about 80 degrees), read by the side detector.
    Oblique,
}

impl ReferenceView {
    fn parse(s: &str) -> Option<Self> {
        match s {
            "front" => Some(Self::Front),
            "side" => Some(Self::Side),
            "oblique" => Some(Self::Oblique),
            _ => None,
        }
    }

    /// The detector that reads it.
    pub fn view(self) -> View {
        match self {
            Self::Front => View::Front,
            Self::Side | Self::Oblique => View::Side,
        }
    }
}

/// One photo with its reference points.
#[derive(Clone, Debug, PartialEq)]
pub struct ReferencePhoto {
    /// The photo as the reference names it (relative to `dir`): the photo's id in reports.
    pub id: String,
    /// The folder the photo's name is relative to.
    pub dir: PathBuf,
    /// Where its detected landmarks go, relative to the output folder.
    pub out_key: PathBuf,
    /// The view as the reference names it.
    pub reference_view: ReferenceView,
    /// The person shown: several photos of one person are not independent.
    pub person: String,
    /// The reference points, a landmark file with the one view (its image is `id`).
    pub truth: LandmarkFile,
}

impl ReferencePhoto {
    /// The view its detector reads.
    pub fn view(&self) -> View {
        self.reference_view.view()
    }

    /// The photo's path.
    pub fn photo(&self) -> PathBuf {
        self.dir.join(&self.id)
    }
}

/// The person of a photo named `file`: the first `S` followed by three digits in its file
/// name (`images/S001-08-t10_01.jpg` -> `S001`, the NIST set's subject id), else the file
/// name itself (a photo without one is its own person).
pub fn person_of(file: &str) -> String {
    let name = Path::new(file)
        .file_name()
        .map_or_else(|| file.to_string(), |n| n.to_string_lossy().into_owned());
    let b = name.as_bytes();
    (0..b.len())
        .find(|&i| {
            b[i] == b'S'
                && b.len() > i + PERSON_DIGITS
                && b[i + 1..=i + PERSON_DIGITS].iter().all(u8::is_ascii_digit)
        })
        .map_or_else(|| name.clone(), |i| name[i..=i + PERSON_DIGITS].to_string())
}

/// The output folder of a photo's landmarks: its name without the extension, with only
/// the plain components kept, so that `../x.jpg` cannot write outside the output folder.
fn out_key(file: &str) -> PathBuf {
    Path::new(file)
        .with_extension("")
        .components()
        .filter_map(|c| match c {
            Component::Normal(n) => Some(n),
            _ => None,
        })
        .collect()
}

/// Reads `path`: a reference file, or a folder of subject folders with `reference.json`.
///
/// # Errors
/// [`Error::Invalid`] naming the file and the entry when anything is malformed; the
/// folder form's landmark-file refusals.
pub fn load(path: &Path) -> Result<Vec<ReferencePhoto>> {
    let photos = if path.is_dir() {
        load_subject_folders(path)?
    } else {
        load_reference_file(path)?
    };
    check_distinct(path, &photos)?;
    Ok(photos)
}

/// Refuses two photos whose landmarks would go to one output folder.
fn check_distinct(path: &Path, photos: &[ReferencePhoto]) -> Result<()> {
    let mut seen: BTreeMap<&Path, &str> = BTreeMap::new();
    for p in photos {
        if let Some(first) = seen.insert(&p.out_key, &p.id) {
            return Err(Error::invalid(
                path,
                format!(
                    "photos '{first}' and '{}' are listed twice or differ only by extension",
                    p.id
                ),
            ));
        }
    }
    if photos.is_empty() {
        return Err(Error::invalid(path, "lists no photo"));
    }
    Ok(())
}

/// The photos of a `facefit-realdev-reference` file.
///
/// # Errors
/// [`Error::Io`], [`Error::Json`] or [`Error::Invalid`] naming the file and the entry.
pub fn load_reference_file(path: &Path) -> Result<Vec<ReferencePhoto>> {
    let bytes = crate::io::read(path, crate::io::ReadKind::Json)?;
    let root: Value = serde_json::from_slice(&bytes).map_err(|e| Error::Json {
        path: path.to_path_buf(),
        message: e.to_string(),
    })?;
    let bad = |m: String| Error::invalid(path, m);
    if let Some(f) = root.get("format") {
        if f.as_str() != Some(REFERENCE_FORMAT) {
            return Err(bad(format!(
                "format is {f}, expected \"{REFERENCE_FORMAT}\""
            )));
        }
    }
    if let Some(v) = root.get("version") {
        if v.as_u64() != Some(REFERENCE_VERSION) {
            return Err(bad(format!(
                "version is {v}, this facefit reads {REFERENCE_VERSION}"
            )));
        }
    }
    let images = root
        .get("images")
        .and_then(Value::as_array)
        .ok_or_else(|| bad("no 'images' list: not a reference file".into()))?;
    let dir = path
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    images
        .iter()
        .enumerate()
        .map(|(i, image)| parse_image(image, dir).map_err(|m| bad(format!("images[{i}]: {m}"))))
        .collect()
}

/// One entry of `images[]`; the error message names the field.
fn parse_image(image: &Value, dir: &Path) -> std::result::Result<ReferencePhoto, String> {
    let text = |k: &str| image.get(k).and_then(Value::as_str);
    let file = text("file").ok_or("'file' is missing or not a string")?;
    if file.is_empty() {
        return Err("'file' is empty".into());
    }
    let at = |m: String| format!("{file}: {m}");
    let reference_view = text("view")
        .and_then(ReferenceView::parse)
        .ok_or_else(|| at("'view' must be \"front\", \"side\" or \"oblique\"".into()))?;
    let facing = match (reference_view.view(), image.get("facing")) {
        (View::Front, _) => None,
        (View::Side, Some(Value::String(s))) if s == "left" => Some(Facing::Left),
        (View::Side, Some(Value::String(s))) if s == "right" => Some(Facing::Right),
        (View::Side, _) => return Err(at(
            "a side or oblique photo needs 'facing': \"left\" or \"right\" (where the nose points)"
                .into(),
        )),
    };
    let size = |k: &str| {
        image
            .get(k)
            .and_then(Value::as_u64)
            .and_then(|v| u32::try_from(v).ok())
            .filter(|v| *v > 0)
            .ok_or_else(|| at(format!("'{k}' must be a positive whole number of pixels")))
    };
    let (width, height) = (size("width")?, size("height")?);
    let points = parse_points(image.get("points")).map_err(at)?;
    let person = match image.get("person") {
        None | Some(Value::Null) => person_of(file),
        Some(Value::String(p)) if !p.is_empty() => p.clone(),
        Some(_) => return Err(at("'person' must be a non-empty string".into())),
    };
    let view = reference_view.view();
    let info = crate::landmarks::file::ViewInfo::new(file, width, height, None, facing);
    let views = match view {
        View::Front => Views::new(Some(info), None),
        View::Side => Views::new(None, Some(info)),
    };
    let observations = points
        .into_iter()
        .map(|(id, p)| {
            let mut o = PointObservations::default();
            o.set(view, Some(Observation::seen(p, Source::Manual)));
            (id, o)
        })
        .collect();
    let truth = LandmarkFile::new(person.clone(), views, observations).map_err(|e| match e {
        Error::Invalid { message, .. } => at(message),
        other => at(other.to_string()),
    })?;
    check_normalisable(&truth, view).map_err(at)?;
    Ok(ReferencePhoto {
        id: file.to_string(),
        dir: dir.to_path_buf(),
        out_key: out_key(file),
        reference_view,
        person,
        truth,
    })
}

/// `points: {id: [x, y]}` in full-image pixels.
fn parse_points(
    points: Option<&Value>,
) -> std::result::Result<BTreeMap<LandmarkId, PixelPoint>, String> {
    let map = points
        .and_then(Value::as_object)
        .ok_or("'points' is missing or not an object of id: [x, y]")?;
    let mut out = BTreeMap::new();
    for (k, v) in map {
        let id = LandmarkId::parse(k).ok_or_else(|| {
            format!("points: unknown landmark id '{k}' (ids as in docs/landmarks.md)")
        })?;
        let xy: Option<Vec<f64>> = v
            .as_array()
            .map(|a| a.iter().filter_map(Value::as_f64).collect());
        match xy.as_deref() {
            Some([x, y]) if v.as_array().is_some_and(|a| a.len() == 2) => {
                out.insert(id, PixelPoint::new(*x, *y));
            }
            _ => return Err(format!("points.{k}: expected [x, y], two numbers")),
        }
    }
    if out.is_empty() {
        return Err("'points' is empty".into());
    }
    Ok(out)
}

/// Refuses reference points that cannot normalise their view's error (no outer eye
/// corners on a front, a degenerate box on a side), naming what is missing.
fn check_normalisable(truth: &LandmarkFile, view: View) -> std::result::Result<(), String> {
    if super::metrics::normaliser(truth, view).is_some() {
        return Ok(());
    }
    Err(match view {
        View::Front => "a front needs both 'right.exocanthion' and 'left.exocanthion', apart (they normalise its error)".into(),
        View::Side => "a side needs at least two points spanning a box (sqrt of its area normalises the error)".into(),
    })
}

/// The photos of a folder of subject folders, each with `reference.json` in the
/// landmarks format: one photo per view it declares. The person is the file's `person`
/// field when it has one, else as [`person_of`] reads the subject folder's name.
///
/// # Errors
/// [`Error::Io`] when the folder cannot be listed; a reference file's refusal, naming it.
pub fn load_subject_folders(set: &Path) -> Result<Vec<ReferencePhoto>> {
    let (dirs, _) = super::list_subjects_with(set, None, SUBJECT_REFERENCE_FILE)?;
    let mut photos = Vec::new();
    for dir in dirs {
        let file = dir.join(SUBJECT_REFERENCE_FILE);
        let truth = LandmarkFile::load(&file)?;
        let name = dir
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        let person = match truth.extra().get("person") {
            Some(Value::String(p)) if !p.is_empty() => p.clone(),
            None => person_of(&name),
            Some(_) => {
                return Err(Error::invalid(&file, "'person' must be a non-empty string"));
            }
        };
        for view in View::ALL {
            let Some(one) = one_view(&truth, view) else {
                continue;
            };
            check_normalisable(&one, view).map_err(|m| Error::invalid(&file, m))?;
            let image = one.view(view).map(|i| i.image.clone()).unwrap_or_default();
            let id = format!("{name}/{image}");
            photos.push(ReferencePhoto {
                out_key: out_key(&format!("{name}/{view}")),
                id,
                dir: set.to_path_buf(),
                reference_view: match view {
                    View::Front => ReferenceView::Front,
                    View::Side => ReferenceView::Side,
                },
                person: person.clone(),
                truth: renamed(one, &name)?,
            });
        }
    }
    Ok(photos)
}

/// `truth` restricted to `view`'s photo and points; `None` when it has no such view or
/// shows no point in it.
fn one_view(truth: &LandmarkFile, view: View) -> Option<LandmarkFile> {
    let info = truth.view(view)?.clone();
    let points: BTreeMap<LandmarkId, PointObservations> = truth
        .observations_in(view)
        .filter(|(_, o)| o.position().is_some())
        .map(|(id, o)| {
            let mut p = PointObservations::default();
            p.set(view, Some(*o));
            (id, p)
        })
        .collect();
    if points.is_empty() {
        return None;
    }
    let views = match view {
        View::Front => Views::new(Some(info), None),
        View::Side => Views::new(None, Some(info)),
    };
    LandmarkFile::new(truth.subject.clone(), views, points).ok()
}

/// `one` with its image named relative to the set folder (`<subject>/<image>`), as the
/// sheet and the detection read it.
fn renamed(one: LandmarkFile, subject: &str) -> Result<LandmarkFile> {
    let mut views = one.views.clone();
    for v in [&mut views.front, &mut views.side].into_iter().flatten() {
        *v = crate::landmarks::file::ViewInfo::new(
            format!("{subject}/{}", v.image),
            v.width,
            v.height,
            v.sha256.clone(),
            v.facing,
        );
    }
    LandmarkFile::new(one.subject.clone(), views, one.points.clone())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::landmarks::scheme::{Lateral, Midline};

    fn write(dir: &Path, json: &str) -> PathBuf {
        let p = dir.join("reference.json");
        std::fs::write(&p, json).unwrap();
        p
    }

    const FRONT: &str = r#"{"file": "images/S007-02-t10_01.jpg", "view": "front", "facing": null,
        "width": 480, "height": 600, "points": {"right.exocanthion": [180, 250],
        "left.exocanthion": [300, 250], "pronasale": [240, 330]}}"#;

    #[test]
    fn a_person_is_the_s_number_in_the_file_name_or_else_the_file_name() {
        assert_eq!(person_of("images/S001-08-t10_01.jpg"), "S001");
        assert_eq!(person_of("x/meds-af-S419-01.jpg"), "S419");
        assert_eq!(
            person_of("S0123.jpg"),
            "S012",
            "the first three digits, as S\\d{{3}}"
        );
        assert_eq!(person_of("photos/obama-front.jpg"), "obama-front.jpg");
        assert_eq!(person_of("S12.jpg"), "S12.jpg");
    }

    #[test]
    fn a_reference_file_gives_one_photo_per_entry_with_oblique_read_as_a_side() {
        let dir = tempfile::tempdir().unwrap();
        let side = r#"{"file": "../p/S009-01-t10_02.jpg", "view": "oblique", "facing": "left",
            "width": 480, "height": 600, "person": "someone",
            "points": {"pronasale": [100, 300], "menton": [150, 450], "left.cheilion": [160, 400]}}"#;
        let p = write(
            dir.path(),
            &format!(
                r#"{{"format": "{REFERENCE_FORMAT}", "version": 1, "images": [{FRONT}, {side}]}}"#
            ),
        );
        let photos = load(&p).unwrap();
        assert_eq!(photos.len(), 2);
        let (f, s) = (&photos[0], &photos[1]);
        assert_eq!((f.view(), f.person.as_str()), (View::Front, "S007"));
        assert_eq!(f.photo(), dir.path().join("images/S007-02-t10_01.jpg"));
        assert_eq!(f.out_key, PathBuf::from("images/S007-02-t10_01"));
        assert_eq!(
            f.truth
                .seen(LandmarkId::Midline(Midline::Pronasale), View::Front),
            Some(PixelPoint::new(240.0, 330.0))
        );
        assert_eq!(
            (s.view(), s.reference_view),
            (View::Side, ReferenceView::Oblique)
        );
        assert_eq!(
            s.person, "someone",
            "the reference's person wins over the S-number"
        );
        assert_eq!(s.truth.facing(), Facing::Left);
        assert_eq!(
            s.out_key,
            PathBuf::from("p/S009-01-t10_02"),
            "cannot leave OUT"
        );
        let cheilion = LandmarkId::Lateral(crate::geometry::Side::Left, Lateral::Cheilion);
        assert!(s.truth.seen(cheilion, View::Side).is_some());
    }

    #[test]
    fn a_bad_reference_is_refused_naming_the_file_the_entry_and_the_problem() {
        let dir = tempfile::tempdir().unwrap();
        let cases = [
            (r#"{"images": 3}"#.to_string(), "no 'images' list"),
            (
                r#"{"format": "x", "images": []}"#.to_string(),
                "format is \"x\"",
            ),
            (r#"{"images": []}"#.to_string(), "lists no photo"),
            (
                format!(
                    r#"{{"images": [{}]}}"#,
                    FRONT.replace("pronasale", "nose_tip")
                ),
                "images[0]: images/S007-02-t10_01.jpg: points: unknown landmark id 'nose_tip'",
            ),
            (
                format!(
                    r#"{{"images": [{}]}}"#,
                    FRONT.replace("\"front\"", "\"side\"")
                ),
                "needs 'facing'",
            ),
            (
                format!(
                    r#"{{"images": [{}]}}"#,
                    FRONT.replace("\"left.exocanthion\"", "\"left.endocanthion\"")
                ),
                "a front needs both 'right.exocanthion' and 'left.exocanthion'",
            ),
            (
                format!(
                    r#"{{"images": [{}]}}"#,
                    FRONT.replace("[240, 330]", "[240, 900]")
                ),
                "off the image",
            ),
            (
                format!(
                    r#"{{"images": [{}]}}"#,
                    FRONT.replace("[240, 330]", "[240]")
                ),
                "points.pronasale: expected [x, y]",
            ),
            (
                format!(
                    r#"{{"images": [{}]}}"#,
                    FRONT.replace("\"width\": 480", "\"width\": 0")
                ),
                "'width' must be a positive whole number",
            ),
            (
                format!(r#"{{"images": [{FRONT}, {FRONT}]}}"#),
                "listed twice",
            ),
            ("{ not json".to_string(), "not valid JSON"),
        ];
        for (json, needle) in cases {
            let p = write(dir.path(), &json);
            let e = load(&p).unwrap_err().to_string();
            assert!(e.starts_with(&p.display().to_string()), "{e}");
            assert!(e.contains(needle), "{needle}: {e}");
            assert!(!e.contains('\n'), "one line: {e}");
        }
    }
}
