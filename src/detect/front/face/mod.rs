//! Finding the face in a front photo: OpenCV's frontal-face cascades (Viola-Jones Haar and
//! LBP, trained on real photographs and shipped with OpenCV), then a skin model adapted to
//! that face's own colours. Cascades are the classical, dependable way to get a face box on
//! real photos of any skin tone and lighting; the skin model is learnt per photo from the
//! centre of the box (cheeks and nose) rather than fixed colour ranges, so it follows the
//! person, the light and the camera, and it degrades to a luminance model on grey photos.

use super::plane::{ycrcb, Plane, Window};
use crate::error::{Error, Result};
use image::RgbImage;
use opencv::core::{Mat, MatTraitConst, MatTraitManual, Rect, Scalar, Size, Vector, CV_8UC1};
use opencv::objdetect::CascadeClassifier;
use opencv::prelude::{CascadeClassifierTrait, CascadeClassifierTraitConst};
use std::path::{Path, PathBuf};

/// A face box in working-image pixels (continuous coordinates).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FaceBox {
    /// Left edge.
    pub x: f64,
    /// Top edge.
    pub y: f64,
    /// Width.
    pub w: f64,
    /// Height.
    pub h: f64,
}

impl FaceBox {
    /// The point at fractions (fx, fy) of the box.
    pub fn at(&self, fx: f64, fy: f64) -> (f64, f64) {
        (self.x + fx * self.w, self.y + fy * self.h)
    }

    fn area(&self) -> f64 {
        self.w * self.h
    }

    fn overlaps(&self, o: &FaceBox) -> bool {
        self.x < o.x + o.w && o.x < self.x + self.w && self.y < o.y + o.h && o.y < self.y + self.h
    }
}

/// Tunables of face finding.
#[derive(Clone, Debug, PartialEq)]
pub struct FaceConfig {
    /// The folders searched for OpenCV's cascade files, in order.
    pub cascade_dirs: Vec<PathBuf>,
    /// Cascade files tried in order until one finds a face: Haar `alt2` (the most precise
    /// of OpenCV's frontal cascades), Haar `default` (more tolerant), LBP `improved`.
    pub cascades: Vec<String>,
    /// A fast cascade whose boxes seed the first cascade's portrait-sized search (`None`:
    /// that search runs on the whole photo). OpenCV's original LBP frontal cascade frames
    /// a face as Haar `alt2` does (on the sample's 480 px copy 63 px at (30, 45) against
    /// alt2's 61 px at (31, 45); the `improved` LBP cascade's box is tighter and lower)
    /// and searched the sample's copy in 1.1 ms against alt2's 4.6 ms, a sixth of the
    /// front's time. Each seed is searched again by the first cascade around itself
    /// ([`FaceConfig::refine_width`]), so the box kept is that cascade's own; unless
    /// exactly one refined seed is left and the eyes confirm it, the first cascade
    /// searches the whole photo, as without a seed.
    pub seed_cascade: Option<String>,
    /// Scale step of the cascade's image pyramid; OpenCV's documented default 1.1.
    pub scale_factor: f64,
    /// Scale step of the first, whole-photo face search: coarser, since every box it
    /// finds is searched again at [`FaceConfig::scale_factor`] around itself
    /// ([`FaceConfig::refine_width`]); 1.2 needs about half the pyramid's levels.
    pub coarse_scale_factor: f64,
    /// Neighbouring detections needed to accept a face; OpenCV's default 3.
    pub min_neighbors: i32,
    /// Smallest face, as a fraction of the image's shorter side: a portrait's face fills
    /// far more; 10% still accepts a group photo's largest face.
    pub min_face_fraction: f64,
    /// Smallest face of the first, cheaper search, as a fraction of the image's shorter
    /// side: the photos facefit takes are portraits whose face spans 30-60% of the frame,
    /// and the search costs as the inverse square of this. Only when no face this large is
    /// found is the search repeated down to [`FaceConfig::min_face_fraction`]; so beside a
    /// face this large, smaller ones are not counted.
    pub portrait_face_fraction: f64,
    /// When the portrait-sized search found no confirmed face but at least this many of
    /// its cascades put their first box on the same face, that face is taken without
    /// searching for smaller ones (0: always search them). Independent detectors agreeing
    /// on one portrait-sized face is as much as the smaller-face passes could add; they
    /// exist for a false box on the backdrop beside a smaller real face. On real photos
    /// the eye cascade confirms few faces (neither of `shared/photos`' two), and those
    /// passes were two thirds of their detection time (1.0 -> 0.33 s and 1.8 -> 0.6 s,
    /// same points). On the 3 600 synthetic tuning fronts, 77 were unconfirmed at portrait
    /// size and changed, by +0.0003 NME on average (three worse, one better by > 0.005).
    pub agreeing_cascades: usize,
    /// The eye cascade (OpenCV's, trained with and without glasses).
    pub eye_cascade: String,
    /// Scale step of the eye cascade's pyramid: coarser than the faces'
    /// [`FaceConfig::scale_factor`], since an eye box only confirms a face and ranks the
    /// pupil candidates, whose positions come from the blobs themselves. Its cost is
    /// about a quarter of a front's, and falls with the number of scales: on the sample's
    /// 1 MP front the search took 5.9 ms at 1.1 and 4.1 ms at 1.15 with the same two eyes
    /// (at 1.2 it found none). On the synthetic tuning sets (seeds 1, 5, 7, clean and
    /// hard, 1 200 fronts) 1.15 moved 216 fronts, the sets' mean errors by -0.0005 to 0,
    /// and the failures from 5 to 4.
    pub eye_scale_factor: f64,
    /// Smallest eye box, as a fraction of the face box width: the cascade's box around an
    /// eye is ~0.3 of it (~0.2 the eye itself).
    pub min_eye_fraction: f64,
    /// Face width (pixels) the eye cascade works at: the smallest eye box searched
    /// ([`FaceConfig::min_eye_fraction`], 0.2) is then the cascade's own 20 px window, the
    /// size it was trained at, and the usual boxes (~0.3 of the face) 1.5 windows. Its
    /// cost grows with the square of this; at 120 it was a quarter of the front's time,
    /// and on the synthetic sets (seeds 1 and 7) 100 picked the same pupils.
    pub eye_face_width: f64,
    /// The smallest face each face cascade accepts is searched at this many of the
    /// cascade's training windows wide (alt2's window is 20 px): 1.25 leaves a quarter
    /// window of detail above the size it was trained at.
    pub min_face_windows: f64,
    /// Width (pixels) every face the coarse search found is searched again at, on a crop
    /// of the working copy around it (never enlarged): ~100 px resolves the box to ~1% of
    /// the face.
    pub refine_width: f64,
    /// Skin: the Mahalanobis distance (in the face's own colour statistics) below which a
    /// pixel counts as skin; 3 keeps ~97% of a Gaussian's mass in 3D.
    pub skin_distance: f64,
    /// Skin: how many times its own standard deviation luminance may vary, since light
    /// falls off across a face far more than its chroma changes.
    pub skin_luma_slack: f64,
}

impl Default for FaceConfig {
    fn default() -> Self {
        Self {
            cascade_dirs: vec![
                PathBuf::from("/usr/share/opencv4/haarcascades"),
                PathBuf::from("/usr/share/opencv4/lbpcascades"),
                PathBuf::from("/usr/local/share/opencv4/haarcascades"),
                PathBuf::from("/usr/local/share/opencv4/lbpcascades"),
                PathBuf::from("/usr/share/opencv/haarcascades"),
                PathBuf::from("/usr/share/opencv/lbpcascades"),
            ],
            cascades: vec![
                "haarcascade_frontalface_alt2.xml".into(),
                "haarcascade_frontalface_default.xml".into(),
                "lbpcascade_frontalface_improved.xml".into(),
            ],
            seed_cascade: Some("lbpcascade_frontalface.xml".into()),
            agreeing_cascades: 2,
            eye_cascade: "haarcascade_eye_tree_eyeglasses.xml".into(),
            eye_scale_factor: 1.15,
            min_eye_fraction: 0.2,
            eye_face_width: 100.0,
            min_face_windows: 1.25,
            refine_width: 100.0,
            scale_factor: 1.1,
            coarse_scale_factor: 1.2,
            min_neighbors: 3,
            min_face_fraction: 0.1,
            portrait_face_fraction: 0.2,
            skin_distance: 3.0,
            skin_luma_slack: 2.5,
        }
    }
}

/// The faces a photo shows, largest first.
#[derive(Clone, Debug)]
pub struct Faces {
    /// Distinct (non-overlapping) faces, largest first.
    pub boxes: Vec<FaceBox>,
    /// Per box, the eye cascade's boxes that confirmed it (same pixels as the boxes);
    /// empty for a box no eye confirmed.
    pub eyes: Vec<Vec<FaceBox>>,
    /// The cascade that found them.
    pub cascade: String,
    /// How many cascade searches of the photo were run to find them (each cascade at each
    /// size setting is one), for diagnostics: 1 for a face the first cascade confirmed.
    pub searches: usize,
}

thread_local! {
    /// Cascades already parsed on this thread: parsing OpenCV's XML costs more than a
    /// detection, and a batch detects many photos.
    static CASCADES: std::cell::RefCell<std::collections::BTreeMap<PathBuf, CascadeClassifier>> =
        const { std::cell::RefCell::new(std::collections::BTreeMap::new()) };
}

/// Runs `f` with the cascade at `path`, loading it on first use.
fn with_cascade<T>(path: &Path, f: impl FnOnce(&mut CascadeClassifier) -> Result<T>) -> Result<T> {
    CASCADES.with(|c| {
        let mut map = c.borrow_mut();
        if !map.contains_key(path) {
            let cc = CascadeClassifier::new(path.to_string_lossy().as_ref())?;
            map.insert(path.to_path_buf(), cc);
        }
        match map.get_mut(path) {
            Some(cc) => f(cc),
            None => Err(Error::OpenCv(format!(
                "cascade {} did not load",
                path.display()
            ))),
        }
    })
}

fn find_cascade(cfg: &FaceConfig, name: &str) -> Option<PathBuf> {
    cfg.cascade_dirs
        .iter()
        .map(|d| d.join(name))
        .find(|p| p.is_file())
}

/// An 8-bit OpenCV matrix of a plane.
fn to_mat8(gray: &Plane) -> Result<Mat> {
    let mut m = Mat::new_rows_cols_with_default(
        gray.height as i32,
        gray.width as i32,
        CV_8UC1,
        Scalar::all(0.0),
    )?;
    let bytes = m.data_bytes_mut()?;
    for (b, v) in bytes.iter_mut().zip(&gray.data) {
        *b = round_to_u8(*v);
    }
    Ok(m)
}

/// `v` rounded half away from zero and clamped to 0..=255, as `v.round().clamp(0.0,
/// 255.0) as u8` (NaN gives 0) without the call to the C library's `roundf` that
/// `round` compiles to on baseline x86-64: three fifths of the conversion's instructions
/// (callgrind, the bench's 1 MP front).
fn round_to_u8(v: f32) -> u8 {
    // The saturating cast truncates towards zero and sends NaN to 0; the fraction left,
    // `v - whole`, is exact for any float in 0..=255.
    let v = v.clamp(0.0, 255.0);
    let whole = v as u8;
    if v - f32::from(whole) >= 0.5 {
        whole + 1
    } else {
        whole
    }
}

/// `m` histogram-equalised so the cascades see the same contrast under dim or bright
/// light.
fn equalised(m: &Mat) -> Result<Mat> {
    let mut eq = Mat::default();
    opencv::imgproc::equalize_hist(m, &mut eq)?;
    Ok(eq)
}

/// `m` reduced by `shrink` (>= 1) with pixel-area averaging; a copy when 1.
fn reduced(m: &Mat, shrink: f64) -> Result<Mat> {
    if shrink <= 1.0 {
        return Ok(m.clone());
    }
    let w = ((f64::from(m.cols()) / shrink).round() as i32).max(1);
    let h = ((f64::from(m.rows()) / shrink).round() as i32).max(1);
    let mut out = Mat::default();
    opencv::imgproc::resize(
        m,
        &mut out,
        Size::new(w, h),
        0.0,
        0.0,
        opencv::imgproc::INTER_AREA,
    )?;
    Ok(out)
}

/// The cascade's detections on `mat` between `min` and `max` pixels (0 = no limit), as
/// boxes scaled by `back` into the caller's pixels and shifted by `off`.
fn cascade_boxes(
    path: &Path,
    mat: &Mat,
    cfg: &FaceConfig,
    step: f64,
    (min, max): (f64, f64),
    back: f64,
    off: (f64, f64),
) -> Result<Vec<FaceBox>> {
    let mut found = Vector::<Rect>::new();
    let size = |v: f64| v.round().max(0.0) as i32;
    with_cascade(path, |cc| {
        cc.detect_multi_scale(
            mat,
            &mut found,
            step,
            cfg.min_neighbors,
            0,
            Size::new(size(min).max(1), size(min).max(1)),
            Size::new(size(max), size(max)),
        )?;
        Ok(())
    })?;
    Ok(found
        .iter()
        .map(|r| FaceBox {
            x: off.0 + f64::from(r.x) * back,
            y: off.1 + f64::from(r.y) * back,
            w: f64::from(r.width) * back,
            h: f64::from(r.height) * back,
        })
        .collect())
}

/// The cascade's own window width (pixels): the face size it was trained at.
fn window_width(path: &Path) -> Result<f64> {
    with_cascade(path, |cc| {
        Ok(f64::from(cc.get_original_window_size()?.width).max(1.0))
    })
}

/// Finds the faces of a front photo's working copy with the first cascade that finds a
/// face the eye cascade confirms, first among faces of a portrait's size
/// ([`FaceConfig::portrait_face_fraction`]), then among any down to
/// [`FaceConfig::min_face_fraction`] (at least one eye in its upper part): a harshly lit or
/// turned face can be missed by one cascade while it fires on a patch of backdrop or
/// clothing, and the next cascade may find the real one. When no cascade's box is
/// confirmed (the eye cascade is not installed, or misses small or grey faces), the first
/// cascade's boxes are returned as before; when the portrait-sized pass's cascades agree
/// on that unconfirmed face ([`FaceConfig::agreeing_cascades`]), without searching for
/// smaller faces.
///
/// Each cascade searches a copy reduced so the smallest face accepted is
/// [`FaceConfig::min_face_windows`] of its training windows wide: the search costs in
/// proportion to the positions tried at the smallest scales, and a larger face gains
/// nothing from more pixels than the cascade was trained on. That search steps coarsely
/// through sizes; each box it finds is searched again on a crop of the working copy around
/// it at [`FaceConfig::refine_width`], finely, for a precise box. Before the first
/// cascade's portrait-sized search, the boxes of [`FaceConfig::seed_cascade`] are searched
/// again that way by the first cascade; when that leaves one box and the eyes confirm
/// it, it ends the search.
///
/// # Errors
/// [`Error::Invalid`] naming `photo` when no cascade file is installed; [`Error::OpenCv`]
/// when OpenCV fails. Finding no face is not an error here: `boxes` is empty.
pub fn find_faces(gray: &Plane, photo: &Path, cfg: &FaceConfig) -> Result<Faces> {
    let full = to_mat8(gray)?;
    let short = gray.width.min(gray.height) as f64;
    let mut any_cascade = false;
    let mut fallback: Option<Faces> = None;
    // Portrait-sized faces, then any, in coarse steps; then any in fine steps, which finds
    // the odd face that falls between the coarse steps (only when nothing was confirmed,
    // so only photos without a clear face pay for it).
    let passes = [
        (cfg.portrait_face_fraction, cfg.coarse_scale_factor),
        (cfg.min_face_fraction, cfg.coarse_scale_factor),
        (cfg.min_face_fraction, cfg.scale_factor),
    ];
    // The first box of each cascade in the portrait-sized pass, to tell when they agree.
    let mut portrait_boxes: Vec<FaceBox> = Vec::new();
    let mut searches = 0;
    for (index, ((fraction, step), name)) in passes
        .iter()
        .flat_map(|p| cfg.cascades.iter().map(move |n| (*p, n)))
        .enumerate()
    {
        if index == cfg.cascades.len() {
            if let Some(f) = fallback
                .as_ref()
                .filter(|f| agreed(f, &portrait_boxes, cfg))
            {
                return Ok(Faces {
                    searches,
                    ..f.clone()
                });
            }
        }
        let min = (short * fraction).max(1.0);
        let Some(path) = find_cascade(cfg, name) else {
            continue;
        };
        any_cascade = true;
        // The first search: seeded by the fast cascade, kept only when it saw one face,
        // the first cascade found it again and the eyes confirm it. Beside a second face
        // the whole photo is searched as before, and both faces are reported; a smaller
        // second face the seed cascade misses altogether is missed (the sample beside a
        // copy at 0.6 of its size on a 1400 x 1000 canvas, which alt2's own search finds).
        // The eyes confirmed these faces: the search ends with them.
        let found = |boxes, eyes, searches| Faces {
            boxes,
            eyes,
            cascade: name.clone(),
            searches,
        };
        let seed = || cfg.seed_cascade.as_ref().and_then(|n| find_cascade(cfg, n));
        if let Some(seed) = (index == 0).then(seed).flatten() {
            searches += 1;
            let seeds = coarse_boxes(&full, (&seed, &path), (min, step), Coarse::Seed, cfg)?;
            let (confirmed, eyes) = match seeds.as_slice() {
                [_] => confirmed_boxes(gray, &seeds, cfg)?,
                _ => (Vec::new(), Vec::new()),
            };
            if !confirmed.is_empty() {
                return Ok(found(confirmed, eyes, searches));
            }
        }
        searches += 1;
        let distinct = coarse_boxes(&full, (&path, &path), (min, step), Coarse::Own, cfg)?;
        if distinct.is_empty() {
            continue;
        }
        if index < cfg.cascades.len() {
            portrait_boxes.push(distinct[0]);
        }
        let (confirmed, eyes) = confirmed_boxes(gray, &distinct, cfg)?;
        if !confirmed.is_empty() {
            return Ok(found(confirmed, eyes, searches));
        }
        if fallback.is_none() {
            fallback = Some(Faces {
                eyes: vec![Vec::new(); distinct.len()],
                boxes: distinct,
                cascade: name.clone(),
                searches,
            });
        }
    }
    if let Some(f) = fallback {
        return Ok(Faces { searches, ..f });
    }
    if !any_cascade {
        return Err(Error::invalid(
            photo,
            format!(
                "no OpenCV face cascade found (looked for {} in {}); install opencv-data",
                cfg.cascades.join(", "),
                cfg.cascade_dirs
                    .iter()
                    .map(|d| d.display().to_string())
                    .collect::<Vec<_>>()
                    .join(", ")
            ),
        ));
    }
    Ok(Faces {
        boxes: Vec::new(),
        eyes: Vec::new(),
        cascade: String::new(),
        searches,
    })
}

/// Where a search's coarse boxes come from, which sets how the refining search treats
/// them.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Coarse {
    /// The refining cascade's own search: a box it does not find again is kept as it is,
    /// and it is searched again within [`OWN_REACH`].
    Own,
    /// Another cascade's seeds, each searched again within [`SEED_REACH`]: when the
    /// refining cascade does not find one of them again, none is kept (the caller then
    /// searches the whole photo), since a face the two cascades do not agree on may be
    /// one the refining cascade's own search confirms differently.
    Seed,
}

impl Coarse {
    fn reach(self) -> RefineReach {
        match self {
            Coarse::Own => OWN_REACH,
            Coarse::Seed => SEED_REACH,
        }
    }
}

/// The distinct boxes (largest first, none overlapping a larger one) of one search of
/// the working copy `full` by the cascade at `coarse` for faces of at least `min` pixels
/// in pyramid steps of `step`, each searched again by the cascade at `fine` on a crop
/// around it ([`refine`]), as `coarse_kind` says.
///
/// Each cascade searches a copy reduced so the smallest face accepted is
/// [`FaceConfig::min_face_windows`] of its training windows wide.
///
/// # Errors
/// [`Error::OpenCv`] when OpenCV fails.
fn coarse_boxes(
    full: &Mat,
    (coarse, fine): (&Path, &Path),
    (min, step): (f64, f64),
    coarse_kind: Coarse,
    cfg: &FaceConfig,
) -> Result<Vec<FaceBox>> {
    let window = window_width(coarse)?;
    let shrink = (min / (window * cfg.min_face_windows)).max(1.0);
    let mat = equalised(&reduced(full, shrink)?)?;
    let found = cascade_boxes(
        coarse,
        &mat,
        cfg,
        step,
        (min / shrink, 0.0),
        shrink,
        (0.0, 0.0),
    )?;
    let fine_window = window_width(fine)?;
    let reach = coarse_kind.reach();
    let mut boxes = Vec::with_capacity(found.len());
    for b in found {
        match (
            refine(fine, full, &b, fine_window, reach, cfg)?,
            coarse_kind,
        ) {
            (Some(r), _) => boxes.push(r),
            (None, Coarse::Own) => boxes.push(b),
            (None, Coarse::Seed) => return Ok(Vec::new()),
        }
    }
    // Largest first; ties (equal areas) by position so the order is deterministic.
    boxes.sort_by(|a, b| {
        b.area()
            .total_cmp(&a.area())
            .then(a.y.total_cmp(&b.y))
            .then(a.x.total_cmp(&b.x))
    });
    let mut distinct: Vec<FaceBox> = Vec::new();
    for b in boxes {
        if !distinct.iter().any(|d| d.overlaps(&b)) {
            distinct.push(b);
        }
    }
    Ok(distinct)
}

/// The boxes of `boxes` in which the eye cascade finds eyes ([`find_eyes`]), with those
/// eyes.
///
/// # Errors
/// [`Error::OpenCv`] when OpenCV fails.
fn confirmed_boxes(
    gray: &Plane,
    boxes: &[FaceBox],
    cfg: &FaceConfig,
) -> Result<(Vec<FaceBox>, Vec<Vec<FaceBox>>)> {
    let mut confirmed = Vec::new();
    let mut eyes = Vec::new();
    for b in boxes {
        let e = find_eyes(gray, b, cfg)?;
        if !e.is_empty() {
            confirmed.push(*b);
            eyes.push(e);
        }
    }
    Ok((confirmed, eyes))
}

/// Whether at least [`FaceConfig::agreeing_cascades`] of the portrait-sized pass's
/// cascades put their first box on the unconfirmed `fallback`'s first face (see
/// [`same_face`]).
fn agreed(fallback: &Faces, portrait_boxes: &[FaceBox], cfg: &FaceConfig) -> bool {
    let Some(first) = fallback.boxes.first() else {
        return false;
    };
    cfg.agreeing_cascades > 0
        && portrait_boxes
            .iter()
            .filter(|b| same_face(b, first))
            .count()
            >= cfg.agreeing_cascades
}

/// How far apart two boxes' centres may be to frame one face, in the larger box's widths:
/// the three cascades frame a face differently (LBP's box is tighter and lower, about a
/// tenth of the face off alt2's centre on real photos), a neighbouring face is a whole
/// face width away.
const SAME_FACE_SHIFT: f64 = 0.25;
/// How many times wider one box may be than the other to frame one face: LBP's box is
/// about 0.7 of the Haar cascades' on the same face.
const SAME_FACE_SIZE: f64 = 1.6;

/// Whether boxes `a` and `b` frame the same face: centres close and sizes alike.
fn same_face(a: &FaceBox, b: &FaceBox) -> bool {
    let (ax, ay) = a.at(0.5, 0.5);
    let (bx, by) = b.at(0.5, 0.5);
    let wide = a.w.max(b.w);
    let narrow = a.w.min(b.w).max(f64::MIN_POSITIVE);
    (ax - bx).hypot(ay - by) <= SAME_FACE_SHIFT * wide && wide / narrow <= SAME_FACE_SIZE
}

/// How far around a coarse box the refining search looks ([`refine`]).
#[derive(Clone, Copy, Debug, PartialEq)]
struct RefineReach {
    /// Margin of the crop around the box, in box sizes each way.
    margin: f64,
    /// The sizes accepted, relative to the box.
    sizes: (f64, f64),
}

/// Around a cascade's own coarse box: it is off by at most a pyramid step or two (~20%),
/// so one step of 1.1 or two either way, and the coarse box's own rounding.
const OWN_REACH: RefineReach = RefineReach {
    margin: 0.3,
    sizes: (0.75, 1.35),
};

/// Around a seed of [`FaceConfig::seed_cascade`]: alt2's refined boxes of the LBP seeds
/// on synthetic clean 7 and hard 1 and 7 (684 refined) were 0.90 to 1.19 of the seed's
/// size (1st to 99th percentile 0.92 to 1.12) with centres within 0.11 of its width
/// (99th percentile 0.036). The crop and the sizes searched are cut to that with some
/// room: the bench photo's front detection went from 22.4 to 21.0 ms.
const SEED_REACH: RefineReach = RefineReach {
    margin: 0.25,
    sizes: (0.85, 1.25),
};

/// The box `b` (working-copy pixels) searched again within `reach` on a crop of `full`
/// around it, scaled so the box is [`FaceConfig::refine_width`] wide (never enlarged);
/// the detection nearest in size to `b` that overlaps it, `None` when there is none.
fn refine(
    path: &Path,
    full: &Mat,
    b: &FaceBox,
    window: f64,
    RefineReach { margin, sizes }: RefineReach,
    cfg: &FaceConfig,
) -> Result<Option<FaceBox>> {
    let (cols, rows) = (f64::from(full.cols()), f64::from(full.rows()));
    let x0 = (b.x - margin * b.w).max(0.0).floor();
    let y0 = (b.y - margin * b.h).max(0.0).floor();
    let x1 = (b.x + (1.0 + margin) * b.w).min(cols).ceil();
    let y1 = (b.y + (1.0 + margin) * b.h).min(rows).ceil();
    if x1 - x0 < 1.0 || y1 - y0 < 1.0 {
        return Ok(None);
    }
    let roi = Mat::roi(
        full,
        Rect::new(x0 as i32, y0 as i32, (x1 - x0) as i32, (y1 - y0) as i32),
    )?
    .try_clone()?;
    let shrink = (b.w / cfg.refine_width).max(1.0);
    let mat = equalised(&reduced(&roi, shrink)?)?;
    let lo = (b.w * sizes.0 / shrink).max(window);
    let hi = b.w * sizes.1 / shrink;
    if hi < lo {
        return Ok(None);
    }
    let found = cascade_boxes(
        path,
        &mat,
        cfg,
        cfg.scale_factor,
        (lo, hi),
        shrink,
        (x0, y0),
    )?;
    Ok(found
        .into_iter()
        .filter(|f| f.overlaps(b))
        .min_by(|p, q| (p.w - b.w).abs().total_cmp(&(q.w - b.w).abs())))
}

/// Eye boxes inside the upper part of `face` found by OpenCV's eye cascade (the variant
/// trained to work with and without glasses); empty when the cascade is not installed.
/// When the whole face gives boxes in one half only, the other half is searched again on
/// its own (see [`eyes_between`]): a face lit from one side keeps its shaded eye.
///
/// # Errors
/// [`Error::OpenCv`] when OpenCV fails.
pub fn find_eyes(gray: &Plane, face: &FaceBox, cfg: &FaceConfig) -> Result<Vec<FaceBox>> {
    let Some(path) = find_cascade(cfg, &cfg.eye_cascade) else {
        return Ok(Vec::new());
    };
    let mut boxes = eyes_between(gray, face, cfg, &path, (face.x, face.x + face.w))?;
    if boxes.is_empty() {
        return Ok(boxes);
    }
    // A face lit from one side: one histogram for the whole face leaves the shaded eye too
    // dark for the cascade. A half of the face without an eye box is searched again with
    // its own histogram, only once the face has one eye, so no new face is confirmed by
    // it. On synth hard seeds 1 and 7 the faces with one eye box fell from 90 to 67 of
    // 300, and hard seed 5 s0189 kept its shaded eye (front NME 0.19 -> 0.03).
    let mid = face.x + face.w / 2.0;
    for image_left in [true, false] {
        let in_half = |b: &FaceBox| (b.x + b.w / 2.0 < mid) == image_left;
        if boxes.iter().any(in_half) {
            continue;
        }
        let span = if image_left {
            (face.x, mid + HALF_OVERLAP * face.w)
        } else {
            (mid - HALF_OVERLAP * face.w, face.x + face.w)
        };
        let found = eyes_between(gray, face, cfg, &path, span)?;
        boxes.extend(found.into_iter().filter(|b| in_half(b)));
    }
    Ok(boxes)
}

/// Shifts tried around a face no eye confirmed, in box sizes, each way: a cascade's box on
/// a blurred or side-lit face can sit well off the face (synth hard seed 20261220 s0192:
/// the LBP cascade's only box, unconfirmed, put the pupils and the whole face beside the
/// real ones, front NME 0.22). A false face further away (hard 20261226 s0113, a box on
/// the neck) is beyond these shifts.
const RECENTRE_SHIFTS: [f64; 3] = [-0.25, 0.0, 0.25];
/// Sizes tried there, in box sizes: such a box is often smaller than the face too.
const RECENTRE_SIZES: [f64; 2] = [1.0, 1.4];
/// Where a face box's eyes lie, as box fractions (x, y) of their midpoint: centred, at
/// ~40% of the height (see [`EYE_ROWS`]).
const EYE_MIDPOINT: (f64, f64) = (0.5, 0.4);

/// A box near `face` in which the eye cascade finds an eye in each half, with those eye
/// boxes: `face` shifted by up to a quarter of its size or enlarged, the one whose eyes'
/// midpoint lies nearest where a face box has it. For a face that no eye confirmed;
/// `None` when no nearby box has two eyes either.
///
/// # Errors
/// [`Error::OpenCv`] when OpenCV fails.
pub fn recentre(
    gray: &Plane,
    face: &FaceBox,
    cfg: &FaceConfig,
) -> Result<Option<(FaceBox, Vec<FaceBox>)>> {
    let (cx, cy) = face.at(0.5, 0.5);
    let (iw, ih) = (gray.width as f64, gray.height as f64);
    let mut best: Option<(f64, FaceBox, Vec<FaceBox>)> = None;
    for size in RECENTRE_SIZES {
        for dy in RECENTRE_SHIFTS {
            for dx in RECENTRE_SHIFTS {
                let (w, h) = (face.w * size, face.h * size);
                let b = FaceBox {
                    x: cx + dx * face.w - w / 2.0,
                    y: cy + dy * face.h - h / 2.0,
                    w,
                    h,
                };
                if b.x < 0.0 || b.y < 0.0 || b.x + b.w > iw || b.y + b.h > ih {
                    continue;
                }
                let eyes = find_eyes(gray, &b, cfg)?;
                let mid = b.x + b.w / 2.0;
                let centre = |e: &FaceBox| e.at(0.5, 0.5);
                let left = eyes.iter().find(|e| centre(e).0 < mid);
                let right = eyes.iter().find(|e| centre(e).0 >= mid);
                let (Some(l), Some(r)) = (left, right) else {
                    continue;
                };
                let (lx, ly) = centre(l);
                let (rx, ry) = centre(r);
                let (ex, ey) = b.at(EYE_MIDPOINT.0, EYE_MIDPOINT.1);
                let cost = ((lx + rx) / 2.0 - ex).abs() / b.w + ((ly + ry) / 2.0 - ey).abs() / b.h;
                if best.as_ref().is_none_or(|(c, _, _)| cost < *c) {
                    best = Some((cost, b, eyes));
                }
            }
        }
    }
    Ok(best.map(|(_, b, e)| (b, e)))
}

/// The eye cascade's boxes in the columns `span` (x0, x1) of the upper part of `face`,
/// that part's histogram equalised on its own.
///
/// # Errors
/// [`Error::OpenCv`] when OpenCV fails.
fn eyes_between(
    gray: &Plane,
    face: &FaceBox,
    cfg: &FaceConfig,
    path: &Path,
    span: (f64, f64),
) -> Result<Vec<FaceBox>> {
    // Only the upper part of the face, scaled so the face is `eye_face_width` wide: the
    // cascade's cost grows with the area and the number of scales searched.
    let (win, off) = gray.window(
        span.0,
        face.y + face.h * EYE_ROWS.0,
        span.1,
        face.y + face.h * EYE_ROWS.1,
    );
    let shrink = (face.w / cfg.eye_face_width).max(1.0);
    let mat = equalised(&reduced(&to_mat8(&win)?, shrink)?)?;
    let width = face.w / shrink;
    let sizes = (width * cfg.min_eye_fraction, width * MAX_EYE_FRACTION);
    cascade_boxes(path, &mat, cfg, cfg.eye_scale_factor, sizes, shrink, off)
}

/// How far past the face box's middle a half searched on its own reaches, box widths: an
/// eye box is ~0.25 wide, so an inner eye corner near the middle still fits.
const HALF_OVERLAP: f64 = 0.1;

/// Largest eye box searched, as a fraction of the face box width: an eye cascade box is
/// ~0.25 of it; half the face is a brow-and-eye patch or a nose, never one eye.
const MAX_EYE_FRACTION: f64 = 0.5;

/// The rows of the face box the eye cascade searches (fractions of its height from the
/// top): the eyes lie at ~40% of it, and an eye box is ~25% tall; from 15% to 60% holds
/// both with room for a tilted head, and leaves out the forehead, which costs as much.
const EYE_ROWS: (f64, f64) = (0.15, 0.6);

/// The central part of a face box the skin statistics are learnt from, as box fractions
/// (x0, y0, x1, y1): the cheeks and nose between the eyes and the mouth, which are skin
/// on nearly every face (no hair, brows, eyes or lips, rarely a beard).
const SKIN_SAMPLE: (f64, f64, f64, f64) = (0.25, 0.5, 0.75, 0.68);

/// Smallest chroma standard deviation assumed (8-bit units): grey photos and flat
/// renders have almost none, and a zero would make every other pixel infinitely far.
const MIN_CHROMA_STD: f64 = 2.0;
/// Smallest luminance standard deviation assumed (8-bit units), for the same reason.
const MIN_LUMA_STD: f64 = 6.0;

/// The blur (reduced pixels) the skin mask's reduced copy is left to do: a binary map's
/// edges are of full height, and the ~3% error of enlarging a field blurred by 2 pixels
/// (see [`super::plane::COARSE_SIGMA`]) is far below the mask changes the detectors
/// measure (`mask_half`, 0.3); at 4 the mask's usual blur would not be reduced at all.
/// Classifying 2 x 2 blocks moves the mask's edges by at most a pixel (on synth seed 1
/// the upper lids' mean error rose by ~0.001 iod; no other point moved beyond noise).
const MASK_COARSE_SIGMA: f64 = 2.0;

/// A per-photo skin colour model: a Gaussian in (Y, Cr, Cb) with diagonal covariance.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SkinModel {
    mean: [f64; 3],
    std: [f64; 3],
    limit: f64,
}

impl SkinModel {
    /// Learns the model from the centre of `face`.
    pub fn learn(img: &RgbImage, face: &FaceBox, cfg: &FaceConfig) -> SkinModel {
        let (x0, y0) = face.at(SKIN_SAMPLE.0, SKIN_SAMPLE.1);
        let (x1, y1) = face.at(SKIN_SAMPLE.2, SKIN_SAMPLE.3);
        let mut samples = Vec::new();
        for y in (y0.max(0.0) as u32)..(y1.min(f64::from(img.height())) as u32) {
            for x in (x0.max(0.0) as u32)..(x1.min(f64::from(img.width())) as u32) {
                samples.push(ycrcb(img.get_pixel(x, y).0));
            }
        }
        let n = samples.len().max(1) as f64;
        let mut mean = [0.0; 3];
        for s in &samples {
            for c in 0..3 {
                mean[c] += f64::from(s[c]) / n;
            }
        }
        let mut var = [0.0; 3];
        for s in &samples {
            for c in 0..3 {
                var[c] += (f64::from(s[c]) - mean[c]).powi(2) / n;
            }
        }
        let std = [
            var[0].sqrt().max(MIN_LUMA_STD) * cfg.skin_luma_slack,
            var[1].sqrt().max(MIN_CHROMA_STD),
            var[2].sqrt().max(MIN_CHROMA_STD),
        ];
        SkinModel {
            mean,
            std,
            limit: cfg.skin_distance,
        }
    }

    /// The skin's mean Cr (redness), 8-bit units.
    pub fn mean_cr(&self) -> f64 {
        self.mean[1]
    }

    /// The skin's mean luma.
    pub fn mean_luma(&self) -> f64 {
        self.mean[0]
    }

    /// Normalised distance of a pixel from the skin colour (1 = at the skin limit).
    pub fn distance(&self, p: [u8; 3]) -> f64 {
        let v = ycrcb(p);
        let d2: f64 = (0..3)
            .map(|c| ((f64::from(v[c]) - self.mean[c]) / self.std[c]).powi(2))
            .sum();
        d2.sqrt() / self.limit
    }

    /// A plane of 1 for skin and 0 for not-skin over the part [x0, x1) x [y0, y1) of the
    /// image, smoothed by `sigma` pixels to close small gaps (pores, highlights).
    pub fn mask(&self, img: &RgbImage, sigma: f64, area: (f64, f64, f64, f64)) -> Window {
        let (w, h) = (img.width() as usize, img.height() as usize);
        // The area clipped to the image, at least one pixel (as `Plane::window` does).
        let x0 = (area.0.floor().max(0.0) as usize).min(w.saturating_sub(1));
        let y0 = (area.1.floor().max(0.0) as usize).min(h.saturating_sub(1));
        let x1 = (area.2.ceil().max(0.0) as usize).clamp(x0 + 1, w.max(1));
        let y1 = (area.3.ceil().max(0.0) as usize).clamp(y0 + 1, h.max(1));
        // The mask's blur is wide for its detail (a binary map): the pixels are classified
        // on a copy reduced by a whole factor ([`MASK_COARSE_SIGMA`]), blurred by
        // what is left there and enlarged back, which costs a k-th squared of the
        // full-size classification and blur. Classifying a block's mean colour differs from
        // averaging its pixels' classes only in blocks the skin's edge crosses, a pixel or
        // two that the blur spreads over ten.
        let k = super::plane::wide_factor(sigma, MASK_COARSE_SIGMA);
        let (cw, ch) = ((x1 - x0) / k, (y1 - y0) / k);
        if k >= 2 && cw >= 2 && ch >= 2 {
            let part = (x0 as u32, y0 as u32, (cw * k) as u32, (ch * k) as u32);
            let small = super::plane::shrink_part(img, part, cw as u32, ch as u32);
            let coarse = self.classified(&small, (0, 0, cw, ch));
            return Window {
                plane: coarse
                    .blurred(super::plane::coarse_rest(sigma, k))
                    .enlarged(k),
                off: (x0 as f64, y0 as f64),
            };
        }
        Window {
            plane: self.classified(img, (x0, y0, x1, y1)).blurred(sigma),
            off: (x0 as f64, y0 as f64),
        }
    }

    /// 1 for skin and 0 for not-skin over the pixels [x0, x1) x [y0, y1) of `img` (inside
    /// it).
    fn classified(&self, img: &RgbImage, (x0, y0, x1, y1): (usize, usize, usize, usize)) -> Plane {
        let w = img.width() as usize;
        let mut win = Plane::filled(x1 - x0, y1 - y0, 0.0);
        if x1 > x0 && y1 > y0 && x1 <= w && y1 <= img.height() as usize {
            // In f32 with the scales folded in: this runs on every pixel around the face.
            let scale = |c: usize| (1.0 / (self.std[c] * self.limit)) as f32;
            let inv = [scale(0), scale(1), scale(2)];
            let mean = self.mean.map(|m| m as f32);
            let raw = img.as_raw();
            for (yy, row) in win.data.chunks_mut(x1 - x0).enumerate() {
                let start = ((y0 + yy) * w + x0) * 3;
                let src = &raw[start..start + (x1 - x0) * 3];
                for (d, p) in row.iter_mut().zip(src.chunks_exact(3)) {
                    let v = ycrcb([p[0], p[1], p[2]]);
                    let d2: f32 = (0..3).map(|c| ((v[c] - mean[c]) * inv[c]).powi(2)).sum();
                    *d = if d2 <= 1.0 { 1.0 } else { 0.0 };
                }
            }
        }
        win
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_eye_the_whole_face_search_misses_is_found_by_searching_its_half_alone() {
        // The sample's front with the image's right half in shade: equalised together, the
        // cascade finds the eye of one half only (here the shaded one); searched on its
        // own, the other half gives its eye back.
        let img = image::open(crate::sample::sample_dir().join("front.png"))
            .unwrap()
            .to_rgb8();
        let mut gray = Plane::luma(&img);
        let cfg = FaceConfig::default();
        let faces = find_faces(&gray, Path::new("front.png"), &cfg).unwrap();
        let face = faces.boxes[0];
        let mid = face.x + face.w / 2.0;
        for y in 0..gray.height {
            for x in 0..gray.width {
                if x as f64 > mid {
                    let v = gray.at(x as i64, y as i64);
                    gray.set(x, y, v * SHADE);
                }
            }
        }
        let path = find_cascade(&cfg, &cfg.eye_cascade).unwrap();
        let halves = |boxes: &[FaceBox]| {
            let right = boxes.iter().filter(|b| b.x + b.w / 2.0 > mid).count();
            (boxes.len() - right, right)
        };
        let whole = eyes_between(&gray, &face, &cfg, &path, (face.x, face.x + face.w)).unwrap();
        let (l, r) = halves(&whole);
        assert!((l == 0) != (r == 0), "one half without an eye: {whole:?}");
        let eyes = find_eyes(&gray, &face, &cfg).unwrap();
        let (l, r) = halves(&eyes);
        assert!(l > 0 && r > 0, "{eyes:?}");
    }

    /// The shaded half's share of the light in the test above: at 0.25 the sample's whole
    /// upper face, equalised as one, gives the cascade one eye only, and the half searched
    /// alone gives the other back. The test hangs on the face box and the eye pyramid's
    /// step: with the whole-photo alt2 box and steps of 1.1 it was 0.4 (0.15 and 0.25 gave
    /// both eyes at once); with the seeded box and steps of 1.15, 0.3 to 0.4 leave the
    /// half alone without its eye and 0.45 to 0.5 give no eye at all.
    const SHADE: f32 = 0.25;

    #[test]
    fn a_plain_wall_has_no_face() {
        let gray = Plane::filled(400, 300, 128.0);
        let faces = find_faces(&gray, Path::new("wall.png"), &FaceConfig::default()).unwrap();
        assert!(faces.boxes.is_empty());
    }

    #[test]
    fn the_skin_model_accepts_the_face_colour_and_rejects_the_background() {
        let img = RgbImage::from_fn(100, 100, |x, _| {
            if (20..80).contains(&x) {
                image::Rgb([200, 150, 118])
            } else {
                image::Rgb([214, 219, 224])
            }
        });
        let face = FaceBox {
            x: 20.0,
            y: 10.0,
            w: 60.0,
            h: 80.0,
        };
        let skin = SkinModel::learn(&img, &face, &FaceConfig::default());
        assert!(skin.distance([200, 150, 118]) < 0.1);
        assert!(skin.distance([214, 219, 224]) > 1.0);
    }

    #[test]
    fn the_reduced_skin_mask_matches_the_full_size_one() {
        // Skin in a disc on a grey backdrop, with a dark eye-sized hole.
        let img = RgbImage::from_fn(240, 200, |x, y| {
            let r = (f64::from(x) - 120.0).hypot(f64::from(y) - 100.0);
            let eye = (f64::from(x) - 100.0).hypot(f64::from(y) - 80.0);
            if r < 70.0 && eye > 8.0 {
                image::Rgb([200, 150, 118])
            } else {
                image::Rgb([120, 124, 128])
            }
        });
        let face = FaceBox {
            x: 60.0,
            y: 40.0,
            w: 120.0,
            h: 120.0,
        };
        let skin = SkinModel::learn(&img, &face, &FaceConfig::default());
        let sigma = 5.0;
        let area = (10.0, 5.0, 231.0, 197.0);
        let fast = skin.mask(&img, sigma, area);
        let exact = skin.classified(&img, (10, 5, 231, 197)).blurred(sigma);
        assert_eq!(fast.off, (10.0, 5.0));
        // Away from the area's border (three blurs in), where the two treat the border
        // differently; the detectors search well inside the mask's margin.
        let mut worst = 0.0f32;
        for y in 20..182 {
            for x in 25..216 {
                let e = exact.at(x - 10, y - 5);
                worst = worst.max((fast.at(x, y) - e).abs());
            }
        }
        // Classifying 2 x 2 blocks moves an edge by up to half a block (1 px), where the
        // blurred mask's slope is 1 / (sqrt(2 pi) sigma), 0.08 per pixel: the bound is that
        // plus the enlargement's error (the measured worst is 0.082).
        let slope = 1.0 / ((2.0 * std::f32::consts::PI).sqrt() * sigma as f32);
        assert!(worst < 1.25 * slope, "{worst}");
        // Inside the skin, on the backdrop and at the edge.
        assert!(fast.sample(150.0, 130.0) > 0.95);
        assert!(fast.sample(15.0, 10.0) < 0.05);
        let edge = fast.sample(190.5, 100.5);
        assert!((edge - 0.5).abs() < 0.15, "{edge}");
    }

    /// A square box with its top-left corner at (x, y).
    fn square(x: f64, y: f64, side: f64) -> FaceBox {
        FaceBox {
            x,
            y,
            w: side,
            h: side,
        }
    }

    #[test]
    fn rounding_to_bytes_matches_the_library_round_everywhere() {
        let mut v = -2.0f32;
        while v <= 258.0 {
            assert_eq!(round_to_u8(v), v.round().clamp(0.0, 255.0) as u8, "{v}");
            // Every float near the halves, where a rounding shortcut would differ.
            v = if (v.fract().abs() - 0.5).abs() < 1e-3 {
                v.next_up()
            } else {
                v + 1.0 / 1024.0
            };
        }
        for v in [
            f32::NAN,
            f32::INFINITY,
            f32::NEG_INFINITY,
            0.5,
            254.5,
            0.49999997,
        ] {
            assert_eq!(round_to_u8(v), v.round().clamp(0.0, 255.0) as u8, "{v}");
        }
    }

    #[test]
    fn one_face_framed_by_the_three_cascades_is_the_same_face() {
        // The first boxes of alt2, default and LBP on Obama's photo (480 px copy).
        let alt2 = square(147.0, 42.0, 122.0);
        let default = square(144.0, 36.0, 131.0);
        let lbp = square(165.0, 69.0, 88.0);
        assert!(same_face(&alt2, &default) && same_face(&alt2, &lbp));
        assert!(same_face(&lbp, &default) && same_face(&default, &lbp));
    }

    #[test]
    fn a_neighbouring_face_or_a_face_sized_part_of_one_is_not_the_same_face() {
        let face = square(100.0, 100.0, 100.0);
        let neighbour = square(190.0, 110.0, 90.0);
        let eye = square(110.0, 120.0, 40.0);
        assert!(!same_face(&face, &neighbour));
        assert!(!same_face(&face, &eye));
    }

    #[test]
    fn cascades_agreeing_on_an_unconfirmed_face_end_the_search_with_the_same_box() {
        // At 100 px the sample's eyes are too small for the eye cascade: no face is
        // confirmed, and every pass finds the one face.
        let img = crate::photo::load_photo(&crate::sample::sample_dir().join("front.png")).unwrap();
        let (small, _) = super::super::working_copy(&img, 100);
        let gray = Plane::luma(&small);
        let search = |agreeing| {
            let cfg = FaceConfig {
                agreeing_cascades: agreeing,
                ..FaceConfig::default()
            };
            find_faces(&gray, Path::new("front.png"), &cfg).unwrap()
        };
        let (all, agreed) = (search(0), search(2));
        assert!(all.eyes.iter().all(Vec::is_empty), "{all:?}");
        assert_eq!(all.boxes.first(), agreed.boxes.first());
        assert_eq!(agreed.cascade, all.cascade);
        // Every pass of every cascade, and the seeded search before them.
        let cascades = FaceConfig::default().cascades.len();
        assert_eq!(all.searches, 3 * cascades + 1);
        assert_eq!(agreed.searches, cascades + 1);
    }

    #[test]
    fn the_sample_face_is_found_once_with_its_eyes() {
        let img = crate::photo::load_photo(&crate::sample::sample_dir().join("front.png")).unwrap();
        let gray = Plane::luma(&img);
        let faces = find_faces(&gray, Path::new("front.png"), &FaceConfig::default()).unwrap();
        assert_eq!(faces.boxes.len(), 1, "{faces:?}");
        assert_eq!(faces.eyes.len(), 1);
        let b = faces.boxes[0];
        // A portrait: the face is a large part of the frame, and the eye boxes lie in the
        // upper half of the face box.
        assert!(b.w > 0.3 * f64::from(img.width()), "{b:?}");
        assert!(!faces.eyes[0].is_empty());
        for e in &faces.eyes[0] {
            assert!(e.x >= b.x && e.x + e.w <= b.x + b.w + 1.0, "{e:?} in {b:?}");
            assert!(e.y + e.h / 2.0 < b.y + 0.6 * b.h, "{e:?} in {b:?}");
        }
    }

    /// The faces of `gray` found with the default seeded search and without a seed.
    fn seeded_and_whole(gray: &Plane, photo: &Path) -> (Faces, Faces) {
        let whole = FaceConfig {
            seed_cascade: None,
            ..FaceConfig::default()
        };
        (
            find_faces(gray, photo, &FaceConfig::default()).unwrap(),
            find_faces(gray, photo, &whole).unwrap(),
        )
    }

    #[test]
    fn the_seeded_search_finds_the_first_cascades_own_box_in_one_search() {
        // The sample's front on the 480 px working copy: the LBP seed, searched again by
        // alt2, gives the box alt2's own whole-photo search gives, to a few pixels (the
        // refining crops around the two coarse boxes differ), with its eyes, in one search.
        let img = crate::photo::load_photo(&crate::sample::sample_dir().join("front.png")).unwrap();
        let (small, _) = super::super::working_copy(&img, 480);
        let gray = Plane::luma(&small);
        let photo = Path::new("front.png");
        let (seeded, unseeded) = seeded_and_whole(&gray, photo);
        assert_eq!((seeded.searches, unseeded.searches), (1, 1));
        assert_eq!(seeded.cascade, unseeded.cascade);
        let (a, b) = (seeded.boxes[0], unseeded.boxes[0]);
        let off = (a.x - b.x)
            .abs()
            .max((a.y - b.y).abs())
            .max((a.w - b.w).abs());
        assert!(off < 0.03 * b.w, "{a:?} against {b:?}");
        assert_eq!(seeded.eyes[0].len(), 2, "{seeded:?}");
    }

    #[test]
    fn a_seed_the_refining_cascade_does_not_find_again_is_dropped_and_its_own_box_kept() {
        // alt2's box on the sample, "refined" by the eye cascade, which finds nothing of a
        // face's size there: as a seed it is dropped, as the refining cascade's own box it
        // is kept as it was found.
        let img = crate::photo::load_photo(&crate::sample::sample_dir().join("front.png")).unwrap();
        let (small, _) = super::super::working_copy(&img, 480);
        let full = to_mat8(&Plane::luma(&small)).unwrap();
        let cfg = FaceConfig::default();
        let alt2 = find_cascade(&cfg, &cfg.cascades[0]).unwrap();
        let eye = find_cascade(&cfg, &cfg.eye_cascade).unwrap();
        let min = 0.2 * f64::from(full.cols());
        let sizes = (min, cfg.coarse_scale_factor);
        let boxes =
            |fine: &Path, coarse| coarse_boxes(&full, (&alt2, fine), sizes, coarse, &cfg).unwrap();
        let refined = boxes(&alt2, Coarse::Own);
        assert_eq!(refined.len(), 1, "{refined:?}");
        assert!(boxes(&eye, Coarse::Seed).is_empty());
        let kept = boxes(&eye, Coarse::Own);
        assert_eq!(kept.len(), 1, "{kept:?}");
        // The coarse box, on the coarse search's grid: not the refined one.
        assert_ne!(kept[0], refined[0]);
        assert!(kept[0].overlaps(&refined[0]));
    }

    #[test]
    fn beside_a_second_face_the_whole_photo_is_searched_and_both_faces_are_found() {
        // The sample's face and a copy at 0.7 of its size beside it (as the CLI's two-face
        // test): the seeds do not stand for one face alone, so alt2 searches the whole
        // photo after them and both faces come out as without a seed, largest first.
        let face =
            crate::photo::load_photo(&crate::sample::sample_dir().join("front.png")).unwrap();
        let small = image::imageops::resize(&face, 560, 700, image::imageops::FilterType::Triangle);
        let mut both = RgbImage::from_pixel(1460, 1000, image::Rgb([214, 219, 224]));
        image::imageops::replace(&mut both, &face, 0, 0);
        image::imageops::replace(&mut both, &small, 880, 150);
        let (copy, _) = super::super::working_copy(&both, 480);
        let gray = Plane::luma(&copy);
        let photo = Path::new("two.png");
        let (seeded, unseeded) = seeded_and_whole(&gray, photo);
        assert_eq!((seeded.searches, unseeded.searches), (2, 1));
        assert_eq!(seeded.boxes.len(), 2, "{seeded:?}");
        assert_eq!(seeded.boxes, unseeded.boxes);
        assert!(seeded.boxes[0].w > seeded.boxes[1].w);
    }

    #[test]
    fn a_missing_cascade_folder_is_named_in_the_error() {
        let cfg = FaceConfig {
            cascade_dirs: vec![PathBuf::from("/nonexistent/cascades")],
            ..FaceConfig::default()
        };
        let err = find_faces(&Plane::filled(50, 50, 0.0), Path::new("f.png"), &cfg)
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("/nonexistent/cascades") && err.starts_with("f.png"),
            "{err}"
        );
    }
}
