//! The side photo: the head's silhouette against the background, which way it faces, and
//! the profile curve's ordered bumps and hollows from brow to chin, which are the nine
//! midline points (glabella bump, nasion hollow, nose tip, subnasale hollow, upper lip,
//! stomion, lower lip, the chin's bump, and the menton where the outline turns under the
//! chin). Then the near side's lateral points from the generic face's proportions fitted
//! through those nine (the pupil too: in profile the iris is a sliver, see [`SidePupil`]); the
//! endocanthion, the zygion and the far side's points are recorded hidden.
//!
//! Why a silhouette: profile photos are taken against a plain backdrop far more often than
//! not, and the outline is the one thing a profile shows unambiguously; the background is
//! learnt from the image border (so any backdrop colour works), the threshold from the
//! backdrop's own spread along the border (so contrast and exposure do not matter; Otsu's
//! method split skin from hair instead), and the edge is located to a fraction of a pixel
//! by interpolating where the distance crosses it. A reading that keeps a face's
//! proportions poorly is tried again at a lower threshold, then with the backdrop learnt
//! only from the border ahead of the face ([`BackdropBorder::Ahead`]), for heads whose hair
//! covers much of the border.
//!
//! One step per file, in pipeline order: `backdrop` (the border's colour model and the
//! threshold), `silhouette` (the flood and the outline), `despike` (thin things stuck to the outline
//! taken off it), `curve` (the profile curve and its
//! extrema), `chain` (nasion, glabella and the lower chain), `menton`, `hypothesis` (the
//! competing readings and their scores), `facing` (the profile cascade and the skin along
//! each front, which weigh the readings, and the facing's confidence), `pupil`; the
//! tunables are in `config`.

mod backdrop;
mod carry;
mod chain;
mod config;
mod curve;
mod despike;
mod facing;
mod hypothesis;
mod menton;
mod pupil;
mod silhouette;
#[cfg(test)]
mod tests;

pub use backdrop::BackdropBorder;
pub use config::{ProfileConfig, SidePupil};
pub use facing::FacingConfig;
pub use silhouette::{silhouette, Outline};

use super::{Finding, ViewDetection};
use crate::error::{Error, Result};
use crate::geometry::{Facing, PixelPoint, Side};
use crate::landmarks::scheme::{LandmarkId, Lateral};
use crate::model::FaceModel;
use backdrop::head_on_border;
use carry::Carry;
use curve::outwardness;
use facing::{facing_share, Evidence};
use hypothesis::{readings, Hypothesis};
use image::RgbImage;
use pupil::{place_pupil, Pupil};
use std::collections::BTreeMap;
use std::path::Path;

/// Detects the side view's points on a working-size photo. `facing` is the facing an
/// operator fixed (the profile is then read that way round only), `None` to choose it.
///
/// # Errors
/// [`Error::NoFace`] naming `photo` when there is no silhouette with a nose;
/// [`Error::Blur`] when OpenCV refuses a blur; an OpenCV failure or a missing profile
/// cascade.
pub fn detect_side(
    img: &RgbImage,
    photo: &Path,
    manual: &BTreeMap<LandmarkId, PixelPoint>,
    facing: Option<Facing>,
    generic: &FaceModel,
    cfg: &ProfileConfig,
) -> Result<ViewDetection> {
    let h = img.height() as f64;
    let no_face = || Error::NoFace(photo.to_path_buf());
    let down = (cfg.nose_down * h).round().max(1.0) as usize;
    let evidence = Evidence::of(img, &cfg.facing)?;
    let Some(Chosen {
        outline,
        hyps,
        other_facing,
        strength,
    }) = best_readings(img, &evidence, manual, facing, generic, cfg)?
    else {
        return Err(no_face());
    };
    let mut hyps = hyps.into_iter();
    let Some(mut best) = hyps.next() else {
        return Err(no_face());
    };
    let rest: Vec<Hypothesis> = hyps.collect();
    let facing = best.facing;
    let share = facing_share(best.weighed(), other_facing) * evidence.boxes.agreement(facing);
    let mut warnings = Vec::new();
    if share < cfg.facing.doubt_share {
        warnings.push(format!(
            "{}: facing uncertain (confidence {:.2}: a reading the other way or the profile \
             cascade argues for the other facing); took {}, every point's confidence lowered",
            photo.display(),
            share,
            match facing {
                Facing::Left => "left",
                Facing::Right => "right",
            }
        ));
    }
    if strength == Strength::LastResort {
        warnings.push(format!(
            "{}: the head fills the frame and no reading keeps a face's proportions well \
             (score {:.2}); took the best weak one, check every side point",
            photo.display(),
            best.weighed()
        ));
    }
    let rival = share.min(row_share(&best, &rest, down));
    let raw = outwardness(&outline, facing);
    let near = match facing {
        Facing::Left => Side::Left,
        Facing::Right => Side::Right,
    };
    let pupil = place_pupil(img, &best, &raw, near, manual, cfg)?;
    best.points.insert(pupil.id, (pupil.at, pupil.confidence));
    Ok(ViewDetection {
        points: findings(&best, &pupil, near, rival, manual, cfg),
        facing: Some(facing),
        facing_confidence: Some(share),
        warnings,
        ..ViewDetection::default()
    })
}

/// The segmentation whose reading won: its outline, its readings best first, and the best
/// weighed score of the other facing than the winner's over every segmentation tried.
struct Chosen {
    outline: Outline,
    hyps: Vec<Hypothesis>,
    other_facing: f64,
    strength: Strength,
}

/// Whether the winning reading met the bar readings are kept by, or is the weak last
/// resort taken because no segmentation gave a better one.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Strength {
    Kept,
    LastResort,
}

/// One segmentation's outline and readings, best first; `None` when it found no head.
type Reading = Option<(Outline, Vec<Hypothesis>)>;

/// What every segmentation of one photo is read with.
struct Search<'a> {
    img: &'a RgbImage,
    evidence: &'a Evidence,
    manual: &'a BTreeMap<LandmarkId, PixelPoint>,
    fixed: Option<Facing>,
    generic: &'a FaceModel,
}

impl Search<'_> {
    /// The readings of the segmentation with the backdrop learnt from `border`.
    fn read(&self, border: BackdropBorder, cfg: &ProfileConfig) -> Result<Reading> {
        readings(
            self.img,
            border,
            self.evidence,
            self.manual,
            self.fixed,
            self.generic,
            cfg,
        )
    }
}

/// The best reading's weighed score; 0 without one.
fn best_score(r: &Reading) -> f64 {
    r.as_ref()
        .and_then(|(_, hy)| hy.first().map(Hypothesis::weighed))
        .unwrap_or(0.0)
}

/// Raises `per_facing` (the best weighed score of each facing) to the readings of `r`.
fn note(per_facing: &mut [f64; 2], r: &Reading) {
    for hy in r.iter().flat_map(|(_, hy)| hy) {
        let i = facing_index(hy.facing);
        per_facing[i] = per_facing[i].max(hy.weighed());
    }
}

/// The outline and readings of the best segmentation, best reading first: the whole
/// border's backdrop, then (for a weak reading) a lower threshold, then (for a weak
/// reading or a head covering much of the border) the backdrop ahead of each facing, and
/// as a last resort the best weak reading of those. Readings are ranked by their score
/// weighed by the `evidence` beyond their shape; `fixed` is a facing an operator set.
///
/// # Errors
/// [`crate::detect::plane::Plane::blurred`]'s.
fn best_readings(
    img: &RgbImage,
    evidence: &Evidence,
    manual: &BTreeMap<LandmarkId, PixelPoint>,
    fixed: Option<Facing>,
    generic: &FaceModel,
    cfg: &ProfileConfig,
) -> Result<Option<Chosen>> {
    let search = Search {
        img,
        evidence,
        manual,
        fixed,
        generic,
    };
    // The best weighed score of each facing over every segmentation read.
    let mut per_facing = [0.0_f64; 2];
    let mut reading = search.read(BackdropBorder::Whole, cfg)?;
    note(&mut per_facing, &reading);
    // A silhouette whose best reading keeps a face's proportions this poorly may have lost
    // the face's front to the backdrop (a skin tone a few levels off the backdrop's colours):
    // segmented again at the lower floor, the better of the two readings is kept.
    if best_score(&reading) < cfg.retry_below {
        let low = ProfileConfig {
            min_contrast: cfg.retry_contrast,
            border_margin: cfg.retry_margin,
            ..cfg.clone()
        };
        let again = search.read(BackdropBorder::Whole, &low)?;
        note(&mut per_facing, &again);
        if best_score(&again) > best_score(&reading) {
            reading = again;
        }
    }
    let last_resort = read_ahead(&search, &mut reading, &mut per_facing, cfg)?;
    // No segmentation gave a reading that keeps a face's proportions (a head filling the
    // frame leaves the whole border's backdrop no room): the best weak reading ahead of a
    // facing is taken rather than none, its low score carried into every confidence.
    let mut strength = Strength::Kept;
    if best_score(&reading) <= 0.0 && best_score(&last_resort) > 0.0 {
        note(&mut per_facing, &last_resort);
        reading = last_resort;
        strength = Strength::LastResort;
    }
    let Some((outline, hyps)) = reading else {
        return Ok(None);
    };
    let winner = hyps.first().map_or(0, |b| facing_index(b.facing));
    Ok(Some(Chosen {
        outline,
        hyps,
        other_facing: per_facing[1 - winner],
        strength,
    }))
}

/// The backdrop learnt ahead of each facing alone, when the whole border's reading is
/// weak or the head covers much of the border (hair across the top, the back of the head
/// cut off by the far side): the whole border's backdrop may have taken in the head. A
/// tightly framed head can be read wrongly with a good score (its hairline taken for a
/// profile facing the back), so the border's share of head, not only a weak score, calls
/// for it. So does a facing that the profile cascade's best box looks towards when no
/// reading found a face that way: the whole border's backdrop may have merged its front
/// with the backdrop's texture.
///
/// A reading ahead replaces `reading` only when it scores as right readings do (at least
/// `retry_below`), not merely better than a weak one: from half the border, a mottled
/// backdrop's patches pass for relief more easily. The best of the weaker ones that
/// still scored `last_resort_above` is returned.
fn read_ahead(
    search: &Search,
    reading: &mut Reading,
    per_facing: &mut [f64; 2],
    cfg: &ProfileConfig,
) -> Result<Reading> {
    let weak = best_score(reading) < cfg.retry_below;
    let mut last_resort = None;
    let cascade_facing = search.evidence.boxes.best_facing();
    for facing in [Facing::Left, Facing::Right] {
        if search.fixed.is_some_and(|f| f != facing) {
            continue;
        }
        let unread = cascade_facing == Some(facing) && per_facing[facing_index(facing)] <= 0.0;
        if !weak && !unread && head_on_border(search.img, facing, cfg) <= cfg.head_on_border {
            continue;
        }
        let again = search.read(BackdropBorder::Ahead(facing), cfg)?;
        let score = best_score(&again);
        if score >= cfg.retry_below {
            note(per_facing, &again);
            if score > best_score(reading) {
                *reading = again;
            }
        } else if score >= cfg.last_resort_above && score > best_score(&last_resort) {
            last_resort = again;
        }
    }
    Ok(last_resort)
}

fn facing_index(f: Facing) -> usize {
    match f {
        Facing::Left => 0,
        Facing::Right => 1,
    }
}

/// The best reading's share of its own and the best rival's weighed score, a rival being
/// a reading of the same facing that puts the nose more than `down` rows off. One that
/// scores nearly as well makes the nose a coin toss: every point's confidence takes this
/// share (or the facing's, the lower), 1 when the rival is far behind, 1/2 when level.
fn row_share(best: &Hypothesis, rest: &[Hypothesis], down: usize) -> f64 {
    rest.iter()
        .find(|o| o.facing == best.facing && o.prn_y.abs_diff(best.prn_y) > down)
        .map_or(1.0, |o| {
            let (sb, so) = (best.weighed(), o.weighed().max(0.0));
            if sb > 0.0 {
                sb / (sb + so)
            } else {
                1.0
            }
        })
}

/// Every landmark of the side view from the best reading: the near side's points and the
/// midline seen (manual, found, or the fitted generic face's, the lids and canthi moved
/// with the pupil), the endocanthion, the zygion and the far side hidden; each confidence
/// times the reading's plausibility, the rival share and its chain ambiguity.
fn findings(
    best: &Hypothesis,
    pupil: &Pupil,
    near: Side,
    rival: f64,
    manual: &BTreeMap<LandmarkId, PixelPoint>,
    cfg: &ProfileConfig,
) -> BTreeMap<LandmarkId, Finding> {
    let (prior, sim) = (&best.prior, &best.sim);
    let carry = Carry::of(prior, sim, manual, cfg);
    let eye_parts = [
        Lateral::Exocanthion,
        Lateral::PalpebraleSuperius,
        Lateral::PalpebraleInferius,
    ];
    let mut out = BTreeMap::new();
    for id in LandmarkId::all() {
        let visible = match id {
            LandmarkId::Midline(_) => true,
            LandmarkId::Lateral(side, l) => {
                side == near && !matches!(l, Lateral::Endocanthion | Lateral::Zygion)
            }
        };
        if !visible {
            out.insert(id, Finding::Hidden);
            continue;
        }
        let (position, confidence) = if let Some(p) = manual.get(&id) {
            (*p, 1.0)
        } else if let Some(pc) = best.points.get(&id) {
            *pc
        } else if let LandmarkId::Lateral(_, l) = id {
            if eye_parts.contains(&l) {
                let (a, b) = (sim.apply(prior.get(id)), pupil.prior);
                (
                    PixelPoint::new(a.x - b.x + pupil.at.x, a.y - b.y + pupil.at.y),
                    pupil.confidence * 0.8,
                )
            } else {
                (sim.apply(prior.get(id)), cfg.prior_confidence)
            }
        } else {
            (sim.apply(prior.get(id)), cfg.prior_confidence)
        };
        let position = match id {
            LandmarkId::Lateral(..) if !manual.contains_key(&id) => {
                let (dx, dy) = carry.at(prior.get(id));
                PixelPoint::new(position.x + dx, position.y + dy)
            }
            _ => position,
        };
        out.insert(
            id,
            Finding::Seen {
                position,
                confidence: confidence
                    * best.plausibility
                    * rival
                    * best.ambiguity.get(&id).copied().unwrap_or(1.0),
            },
        );
    }
    out
}
