//! Which side of the head is the face: evidence beyond the silhouette's relief. A ponytail,
//! a bun or the back of the head can make a bigger bump than the nose, and a chain of bumps
//! read along hair can keep a face's proportions well enough to win on its shape alone. So
//! each reading's shape score is weighed by two cues a hair mass does not mimic:
//! - OpenCV's profile-face cascades, run on the photo and on its mirror (they were trained
//!   on faces looking one way only): a reading is believed in proportion to the support of
//!   the boxes of its facing around its nose tip, relative to the best-supported box's;
//! - skin against hair along the reading's own front outline from brow to chin: a face's
//!   front is skin, brighter and smoother than hair, whose strands and their shadows make
//!   it darker and textured ([`skin_smoothness`]). Skin weighs one facing against the
//!   other, not one facing's readings against each other: the nose row stays the shape's.
//!
//! Where neither tells the readings apart (no box either way, both fronts alike) every
//! reading keeps its shape score and the decision is the silhouette's, as before. The
//! decision's margin is the chosen facing's share of its and the other facing's best
//! weighed scores, times the cascade's agreement with it: near one half, or against the
//! cascade, the photo is reported as doubtful (a warning, every point's confidence times
//! the share, the landmark file's `facing_confidence`) rather than silently taken one way.

use crate::detect::front::face::cascade::{equalised, to_mat8, with_cascade};
use crate::detect::front::face::FaceConfig;
use crate::detect::plane::Plane;
use crate::error::Result;
use crate::geometry::{Facing, PixelPoint};
use image::RgbImage;
use opencv::core::{flip, Mat, Rect, Size, Vector};
use opencv::prelude::CascadeClassifierTrait;
use std::path::PathBuf;

/// The way OpenCV's profile cascades (`lbpcascade_profileface.xml`,
/// `haarcascade_profileface.xml`) face: they find profiles whose nose points to the photo's
/// left, and right-facing ones only on the mirrored photo.
const CASCADE_FACING: Facing = Facing::Left;

/// Tunables of the facing evidence.
#[derive(Clone, Debug, PartialEq)]
pub struct FacingConfig {
    /// The profile cascade files, found in [`FacingConfig::cascade_dirs`] (Debian's
    /// `opencv-data`), tried in order until one finds a profile either way; none turns the
    /// evidence off (the silhouette alone decides). The LBP cascade first: a fifth of the
    /// Haar one's cost (its XML parses in ~2 ms against ~30). The two miss different faces
    /// (on the real profiles seen, each found faces the other did not), so the Haar one
    /// runs when the LBP one found nothing.
    pub cascades: Vec<String>,
    /// Folders searched for the cascade, in order (the front's face search's).
    pub cascade_dirs: Vec<PathBuf>,
    /// Height (pixels) of the copy the cascade searches: its window is 20 by 34 px, so a
    /// head filling a third of a 240 px copy is over two windows tall, and the two searches
    /// cost a few milliseconds.
    pub search_height: f64,
    /// Smallest profile box, as a fraction of the copy's height: a profile photo's face
    /// spans a quarter to two thirds of it.
    pub min_face: f64,
    /// Scale step of the cascade's pyramid; OpenCV's documented default.
    pub scale_factor: f64,
    /// Raw detections that must overlap for a box to count (OpenCV's grouping): one keeps
    /// weak evidence, which the support's ratio then weighs.
    pub min_neighbors: i32,
    /// How far around a box a reading's nose tip may lie and still be that box's face, in
    /// box sizes: the cascade's box frames the face from brow to chin and the nose near
    /// its front edge, a little outside it on a prominent nose.
    pub box_margin: f64,
    /// A profile box's height over its face's nose-tip-to-menton height: 2.15, the median
    /// on 20 synthetic renders (1.6 to 2.5; on the development set's 5 real profiles 1.9
    /// to 2.3). The box frames brow to chin, so it measures the lower face, which the
    /// silhouette's nasion (hidden behind a lens, or moved by a hump) does not always.
    pub box_per_lower_face: f64,
    /// Log spread of the face's true lower-face height about what its box implies: 0.12,
    /// the synthetic renders' spread of [`Self::box_per_lower_face`] (about 10%) widened a
    /// little for real photos.
    pub box_scale_sigma: f64,
    /// Exponent on the support ratio ((1 + n) / (1 + n_best), n the box's detections): one
    /// takes the cascade's count as a likelihood ratio as it stands.
    pub weight: f64,
    /// The chosen facing's share of the two facings' best scores below which the facing is
    /// reported as uncertain (0.6: the other facing scores two thirds of the chosen one).
    pub doubt_share: f64,
    /// The band whose skin is measured, inside the outline from the nasion's row to the
    /// pogonion's, in nasion-to-pogonion lengths from the outline: 0.05 to 0.25 (about 4 to
    /// 18 mm), past the edge's blur and short of the ear.
    pub band: (f64, f64),
    /// Luma step (grey levels) added to the band's mean step, so a flat band's smoothness
    /// stays finite: about JPEG's and the sensor's noise.
    pub step_floor: f64,
    /// Exponent on the skin smoothness ratio between the two facings' bands (one: the
    /// ratio taken as a likelihood ratio as it stands).
    pub skin_weight: f64,
}

impl Default for FacingConfig {
    fn default() -> Self {
        Self {
            cascades: vec![
                "lbpcascade_profileface.xml".into(),
                "haarcascade_profileface.xml".into(),
            ],
            cascade_dirs: FaceConfig::default().cascade_dirs,
            search_height: 240.0,
            min_face: 0.2,
            scale_factor: 1.1,
            min_neighbors: 1,
            box_margin: 0.25,
            box_per_lower_face: 2.15,
            box_scale_sigma: 0.12,
            weight: 1.0,
            doubt_share: 0.6,
            band: (0.05, 0.25),
            step_floor: 1.0,
            skin_weight: 1.0,
        }
    }
}

/// A profile box found by the cascade, in working-image pixels, with the way its face
/// looks and the number of raw detections grouped into it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct ProfileBox {
    pub(super) facing: Facing,
    pub(super) x: f64,
    pub(super) y: f64,
    pub(super) w: f64,
    pub(super) h: f64,
    pub(super) detections: u32,
}

/// What readings are weighed against beyond their shape: the profile boxes and the photo's
/// luma (for the skin bands), found once per photo.
pub(super) struct Evidence {
    pub(super) boxes: ProfileBoxes,
    pub(super) luma: Plane,
}

impl Evidence {
    /// The evidence of `img`.
    ///
    /// # Errors
    /// As [`ProfileBoxes::find`].
    pub(super) fn of(img: &RgbImage, cfg: &FacingConfig) -> Result<Self> {
        let luma = Plane::luma(img);
        Ok(Self {
            boxes: ProfileBoxes::find(&luma, cfg)?,
            luma,
        })
    }
}

/// Every profile box of the photo, both ways.
#[derive(Clone, Debug, Default, PartialEq)]
pub(super) struct ProfileBoxes {
    pub(super) boxes: Vec<ProfileBox>,
}

impl ProfileBoxes {
    /// The boxes of the first of the profile cascades that finds any on the photo of luma
    /// `luma` or on its mirror; none when every cascade is off or finds none.
    ///
    /// # Errors
    /// An OpenCV failure, or [`crate::error::Error::OpenCv`] when a cascade file named is
    /// in none of the folders (`scripts/setup.sh` installs it).
    pub(super) fn find(luma: &Plane, cfg: &FacingConfig) -> Result<Self> {
        for name in &cfg.cascades {
            let found = Self::find_with(luma, name, cfg)?;
            if !found.boxes.is_empty() {
                return Ok(found);
            }
        }
        Ok(Self::default())
    }

    /// The boxes of the cascade file `name` on the photo and its mirror.
    fn find_with(luma: &Plane, name: &str, cfg: &FacingConfig) -> Result<Self> {
        let Some(path) = cfg
            .cascade_dirs
            .iter()
            .map(|d| d.join(name))
            .find(|p| p.is_file())
        else {
            return Err(crate::error::Error::OpenCv(format!(
                "profile cascade {name} not found (scripts/setup.sh installs opencv-data)"
            )));
        };
        let h = luma.height as f64;
        let shrink = (h / cfg.search_height).max(1.0);
        let small = if shrink > 1.0 {
            luma.resampled(shrink)?
        } else {
            luma.clone()
        };
        let shrink = h / small.height as f64;
        let mat = equalised(&to_mat8(&small)?)?;
        let mut mirrored = Mat::default();
        flip(&mat, &mut mirrored, 1)?;
        let min = (cfg.min_face * small.height as f64).round().max(1.0) as i32;
        let width = small.width as f64;
        let mut boxes = Vec::new();
        for (m, mirror) in [(&mat, false), (&mirrored, true)] {
            let (mut rects, mut counts) = (Vector::<Rect>::new(), Vector::<i32>::new());
            with_cascade(&path, |cc| {
                cc.detect_multi_scale2(
                    m,
                    &mut rects,
                    &mut counts,
                    cfg.scale_factor,
                    cfg.min_neighbors,
                    0,
                    Size::new(min, min),
                    Size::new(0, 0),
                )?;
                Ok(())
            })?;
            for (r, n) in rects.iter().zip(counts.iter()) {
                let x = if mirror {
                    width - f64::from(r.x) - f64::from(r.width)
                } else {
                    f64::from(r.x)
                };
                boxes.push(ProfileBox {
                    facing: match (mirror, CASCADE_FACING) {
                        (false, f) => f,
                        (true, Facing::Left) => Facing::Right,
                        (true, Facing::Right) => Facing::Left,
                    },
                    x: x * shrink,
                    y: f64::from(r.y) * shrink,
                    w: f64::from(r.width) * shrink,
                    h: f64::from(r.height) * shrink,
                    detections: n.max(0) as u32,
                });
            }
        }
        Ok(Self { boxes })
    }

    /// The detections of the best box looking `facing` whose face holds the nose tip
    /// `nose` (see [`Self::holding`]); 0 without one.
    pub(super) fn support(&self, facing: Facing, nose: PixelPoint, cfg: &FacingConfig) -> u32 {
        self.holding(facing, nose, cfg).map_or(0, |b| b.detections)
    }

    /// The box with the most detections looking `facing` whose face holds the nose tip
    /// `nose` (the box grown by [`FacingConfig::box_margin`] each way).
    pub(super) fn holding(
        &self,
        facing: Facing,
        nose: PixelPoint,
        cfg: &FacingConfig,
    ) -> Option<&ProfileBox> {
        self.boxes
            .iter()
            .filter(|b| b.facing == facing)
            .filter(|b| {
                let (mx, my) = (cfg.box_margin * b.w, cfg.box_margin * b.h);
                nose.x >= b.x - mx
                    && nose.x <= b.x + b.w + mx
                    && nose.y >= b.y - my
                    && nose.y <= b.y + b.h + my
            })
            .max_by_key(|b| b.detections)
    }

    /// The way the box with the most detections looks; `None` without a box.
    pub(super) fn best_facing(&self) -> Option<Facing> {
        self.boxes
            .iter()
            .max_by_key(|b| b.detections)
            .map(|b| b.facing)
    }

    /// How far the cascade agrees with reading the photo `facing`: its best box's
    /// detections that way over its best the other way ((1 + n) / (1 + n_other)), at most
    /// one. A reading the cascade contradicts (no face found its way, a clear one the
    /// other) is reported as doubtful even when no reading of the other facing held up.
    pub(super) fn agreement(&self, facing: Facing) -> f64 {
        let best = |f: Facing| {
            self.boxes
                .iter()
                .filter(|b| b.facing == f)
                .map(|b| b.detections)
                .max()
                .unwrap_or(0)
        };
        let other = match facing {
            Facing::Left => Facing::Right,
            Facing::Right => Facing::Left,
        };
        ((1.0 + f64::from(best(facing))) / (1.0 + f64::from(best(other)))).min(1.0)
    }

    /// The most detections of any box: the support a reading's is measured against.
    pub(super) fn best(&self) -> u32 {
        self.boxes.iter().map(|b| b.detections).max().unwrap_or(0)
    }

    /// A reading's weight for the cascade's support `n` of its nose tip: one for the
    /// best-supported face, less the fewer detections back it, one for every reading when
    /// the cascade found nothing.
    pub(super) fn weight(&self, n: u32, cfg: &FacingConfig) -> f64 {
        ((1.0 + f64::from(n)) / (1.0 + f64::from(self.best()))).powf(cfg.weight)
    }
}

/// The chosen facing's share of its best score `chosen` and the other facing's best
/// `other`: 1 when the other has none, 1/2 when level.
pub(super) fn facing_share(chosen: f64, other: f64) -> f64 {
    let (c, o) = (chosen.max(0.0), other.max(0.0));
    if c + o > 0.0 {
        c / (c + o)
    } else {
        0.5
    }
}

/// How face-like the band just inside one facing's outline is between `rows`: its mean
/// luma over its mean luma step between neighbouring pixels. A face's front from the brow
/// to the chin is skin, brighter and smoother than hair, whose strands and the shadows
/// between them make it both darker and textured; a ponytail or the back of the head read
/// as a face shows as a low value. `None` without a band (no outline on those rows).
pub(super) fn skin_smoothness(
    luma: &Plane,
    edge: &[Option<f64>],
    facing: Facing,
    rows: (f64, f64),
    cfg: &FacingConfig,
) -> Option<f64> {
    let (r0, r1) = (rows.0.min(rows.1), rows.0.max(rows.1));
    let length = r1 - r0;
    let (near, far) = (cfg.band.0 * length, cfg.band.1 * length);
    // Inwards is away from the nose: rightwards for a face looking left.
    let inward = match facing {
        Facing::Left => 1.0,
        Facing::Right => -1.0,
    };
    let (mut sum, mut step, mut n) = (0.0, 0.0, 0.0);
    let first = r0.max(1.0) as usize;
    let last = (r1 as usize)
        .min(edge.len().saturating_sub(2))
        .min(luma.height.saturating_sub(2));
    for (y, x_edge) in edge.iter().enumerate().take(last + 1).skip(first) {
        let Some(x_edge) = *x_edge else { continue };
        let (a, b) = (x_edge + inward * near, x_edge + inward * far);
        let (lo, hi) = (a.min(b).round() as i64, a.max(b).round() as i64);
        for x in lo.max(1)..=hi.min(luma.width as i64 - 2) {
            let (yi, v) = (y as i64, luma.at(x, y as i64));
            sum += f64::from(v);
            step +=
                0.5 * f64::from((luma.at(x + 1, yi) - v).abs() + (luma.at(x, yi + 1) - v).abs());
            n += 1.0;
        }
    }
    (n > 0.0).then(|| (sum / n) / (step / n + cfg.step_floor))
}

/// A reading's weight for the skin evidence: the smoothness `own` of its facing's most
/// face-like band over the most face-like band `best` of either facing, to the power
/// [`FacingConfig::skin_weight`]; 1 without a band.
pub(super) fn skin_weight(own: Option<f64>, best: f64, cfg: &FacingConfig) -> f64 {
    match own {
        Some(s) if s > 0.0 && best > 0.0 => (s / best).min(1.0).powf(cfg.skin_weight),
        _ => 1.0,
    }
}
