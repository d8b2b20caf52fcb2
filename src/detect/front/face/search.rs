//! The face search: each cascade in turn, portrait-sized faces first, on a copy reduced to
//! the cascade's training size, every coarse box searched again finely on a crop around it,
//! until a box the eyes confirm; a fast cascade's seeds are tried first.

use super::cascade::{cascade_boxes, equalised, find_cascade, reduced, to_mat8, window_width};
use super::confirm::find_eyes;
use super::{FaceBox, FaceConfig, Faces};
use crate::detect::plane::Plane;
use crate::error::{Error, Result};
use opencv::core::{Mat, MatTraitConst, Rect};
use std::path::Path;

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
    let mut search = Search {
        gray,
        full: to_mat8(gray)?,
        cfg,
        any_cascade: false,
        fallback: None,
        portrait_boxes: Vec::new(),
        searches: 0,
    };
    let short = gray.width.min(gray.height) as f64;
    for (index, ((fraction, step), name)) in passes(cfg)
        .iter()
        .flat_map(|p| cfg.cascades.iter().map(move |n| (*p, n)))
        .enumerate()
    {
        if index == cfg.cascades.len() {
            if let Some(f) = search.agreed_fallback() {
                return Ok(f);
            }
        }
        let min = (short * fraction).max(1.0);
        if let Some(f) = search.with_cascade(index, name, (min, step))? {
            return Ok(f);
        }
    }
    search.finish(photo)
}

/// The passes of [`find_faces`], (smallest face as a fraction of the photo's short side,
/// pyramid step): portrait-sized faces, then any, in coarse steps; then any in fine
/// steps, which finds the odd face that falls between the coarse steps (only when nothing
/// was confirmed, so only photos without a clear face pay for it).
fn passes(cfg: &FaceConfig) -> [(f64, f64); 3] {
    [
        (cfg.portrait_face_fraction, cfg.coarse_scale_factor),
        (cfg.min_face_fraction, cfg.coarse_scale_factor),
        (cfg.min_face_fraction, cfg.scale_factor),
    ]
}

/// What [`find_faces`] carries from one cascade's search to the next.
struct Search<'a> {
    /// The working copy.
    gray: &'a Plane,
    /// The working copy as an 8-bit matrix, for the cascades.
    full: Mat,
    /// The settings.
    cfg: &'a FaceConfig,
    /// Whether any cascade file was found.
    any_cascade: bool,
    /// The first cascade's unconfirmed boxes, returned when no box is confirmed.
    fallback: Option<Faces>,
    /// The first box of each cascade in the portrait-sized pass, to tell when they agree.
    portrait_boxes: Vec<FaceBox>,
    /// Cascade searches run so far.
    searches: usize,
}

impl Search<'_> {
    /// The unconfirmed fallback when the portrait-sized pass's cascades agree on it
    /// ([`agreed`]), ending the search before the smaller faces' passes.
    fn agreed_fallback(&self) -> Option<Faces> {
        self.fallback
            .as_ref()
            .filter(|f| agreed(f, &self.portrait_boxes, self.cfg))
            .map(|f| Faces {
                searches: self.searches,
                ..f.clone()
            })
    }

    /// One search (the `index`-th of all passes' cascades) by the cascade `name` for faces
    /// of at least `min` pixels in pyramid steps of `step`: the faces the eyes confirm,
    /// which end the search, or `None` (the first unconfirmed boxes kept as the fallback).
    ///
    /// # Errors
    /// [`Error::OpenCv`] when OpenCV fails.
    fn with_cascade(
        &mut self,
        index: usize,
        name: &str,
        (min, step): (f64, f64),
    ) -> Result<Option<Faces>> {
        let cfg = self.cfg;
        let Some(path) = find_cascade(cfg, name) else {
            return Ok(None);
        };
        self.any_cascade = true;
        if index == 0 {
            if let Some(f) = self.seeded_search(name, &path, (min, step))? {
                return Ok(Some(f));
            }
        }
        self.searches += 1;
        let distinct = coarse_boxes(&self.full, (&path, &path), (min, step), Coarse::Own, cfg)?;
        if distinct.is_empty() {
            return Ok(None);
        }
        if index < cfg.cascades.len() {
            self.portrait_boxes.push(distinct[0]);
        }
        let (confirmed, eyes) = confirmed_boxes(self.gray, &distinct, cfg)?;
        if !confirmed.is_empty() {
            return Ok(Some(self.found(name, confirmed, eyes)));
        }
        if self.fallback.is_none() {
            self.fallback = Some(Faces {
                eyes: vec![Vec::new(); distinct.len()],
                boxes: distinct,
                cascade: name.to_string(),
                searches: self.searches,
            });
        }
        Ok(None)
    }

    /// The first search: seeded by the fast cascade, kept only when it saw one face, the
    /// first cascade (at `path`, named `name`) found it again and the eyes confirm it.
    /// Beside a second face the whole photo is searched as before, and both faces are
    /// reported; a smaller second face the seed cascade misses altogether is missed (the
    /// sample beside a copy at 0.6 of its size on a 1400 x 1000 canvas, which alt2's own
    /// search finds). `None` when there is no seed cascade or it found no such face.
    ///
    /// # Errors
    /// [`Error::OpenCv`] when OpenCV fails.
    fn seeded_search(
        &mut self,
        name: &str,
        path: &Path,
        (min, step): (f64, f64),
    ) -> Result<Option<Faces>> {
        let cfg = self.cfg;
        let Some(seed) = cfg.seed_cascade.as_ref().and_then(|n| find_cascade(cfg, n)) else {
            return Ok(None);
        };
        self.searches += 1;
        let (confirmed, eyes) = seeded(self.gray, &self.full, (&seed, path), (min, step), cfg)?;
        Ok((!confirmed.is_empty()).then(|| self.found(name, confirmed, eyes)))
    }

    /// Faces the eyes confirmed, found by the cascade `name`: the search ends with them.
    fn found(&self, name: &str, boxes: Vec<FaceBox>, eyes: Vec<Vec<FaceBox>>) -> Faces {
        Faces {
            boxes,
            eyes,
            cascade: name.to_string(),
            searches: self.searches,
        }
    }

    /// The search's end with no face confirmed: the first cascade's boxes, or none.
    ///
    /// # Errors
    /// [`Error::Invalid`] naming `photo` when no cascade file is installed.
    fn finish(self, photo: &Path) -> Result<Faces> {
        if let Some(f) = self.fallback {
            return Ok(Faces {
                searches: self.searches,
                ..f
            });
        }
        if !self.any_cascade {
            return Err(no_cascade(photo, self.cfg));
        }
        Ok(Faces {
            boxes: Vec::new(),
            eyes: Vec::new(),
            cascade: String::new(),
            searches: self.searches,
        })
    }
}

/// The boxes of the seed cascade at `seed` refined by the cascade at `path` and confirmed
/// by the eyes, with those eyes; none unless the seeds were exactly one face.
///
/// # Errors
/// [`Error::OpenCv`] when OpenCV fails.
fn seeded(
    gray: &Plane,
    full: &Mat,
    (seed, path): (&Path, &Path),
    (min, step): (f64, f64),
    cfg: &FaceConfig,
) -> Result<(Vec<FaceBox>, Vec<Vec<FaceBox>>)> {
    let seeds = coarse_boxes(full, (seed, path), (min, step), Coarse::Seed, cfg)?;
    match seeds.as_slice() {
        [_] => confirmed_boxes(gray, &seeds, cfg),
        _ => Ok((Vec::new(), Vec::new())),
    }
}

/// The refusal when none of `cfg`'s face cascades is installed.
fn no_cascade(photo: &Path, cfg: &FaceConfig) -> Error {
    Error::invalid(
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
    )
}

/// Where a search's coarse boxes come from, which sets how the refining search treats
/// them.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum Coarse {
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
pub(super) fn coarse_boxes(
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
pub(super) fn confirmed_boxes(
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
pub(super) fn agreed(fallback: &Faces, portrait_boxes: &[FaceBox], cfg: &FaceConfig) -> bool {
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
pub(super) const SAME_FACE_SHIFT: f64 = 0.25;
/// How many times wider one box may be than the other to frame one face: LBP's box is
/// about 0.7 of the Haar cascades' on the same face.
pub(super) const SAME_FACE_SIZE: f64 = 1.6;

/// Whether boxes `a` and `b` frame the same face: centres close and sizes alike.
pub(super) fn same_face(a: &FaceBox, b: &FaceBox) -> bool {
    let (ax, ay) = a.at(0.5, 0.5);
    let (bx, by) = b.at(0.5, 0.5);
    let wide = a.w.max(b.w);
    let narrow = a.w.min(b.w).max(f64::MIN_POSITIVE);
    (ax - bx).hypot(ay - by) <= SAME_FACE_SHIFT * wide && wide / narrow <= SAME_FACE_SIZE
}

/// How far around a coarse box the refining search looks ([`refine`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct RefineReach {
    /// Margin of the crop around the box, in box sizes each way.
    margin: f64,
    /// The sizes accepted, relative to the box.
    sizes: (f64, f64),
}

/// Around a cascade's own coarse box: it is off by at most a pyramid step or two (~20%),
/// so one step of 1.1 or two either way, and the coarse box's own rounding.
pub(super) const OWN_REACH: RefineReach = RefineReach {
    margin: 0.3,
    sizes: (0.75, 1.35),
};

/// Around a seed of [`FaceConfig::seed_cascade`]: the first cascade's refined box lies
/// within about a tenth of the seed's size and width of it, so the crop and the sizes
/// searched are cut to that with some room (evidence: docs/tuning.md).
pub(super) const SEED_REACH: RefineReach = RefineReach {
    margin: 0.25,
    sizes: (0.85, 1.25),
};

/// The box `b` (working-copy pixels) searched again within `reach` on a crop of `full`
/// around it, scaled so the box is [`FaceConfig::refine_width`] wide (never enlarged);
/// the detection nearest in size to `b` that overlaps it, `None` when there is none.
pub(super) fn refine(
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
