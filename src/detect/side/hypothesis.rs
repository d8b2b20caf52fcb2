//! Competing readings of one side photo: each facing, each of its few best nose-tip
//! candidates and each nasion offered for it is read through to a whole midline chain, and
//! scored by how well the generic profile fitted through the chain keeps a face's
//! proportions (and lies inside the photo) times the points' mean confidence. A bun of
//! hair or the back of the head can make a bigger bump than the nose, but not a profile.

use super::backdrop::BackdropBorder;
use super::chain::{chin_front, lower_chain, nasion_options, nose_of_box, LowerScale};
use super::config::ProfileConfig;
use super::curve::{
    deepest_between, detrended, foremost_between, nose_tips, outwardness, smooth, RowDepth,
};
use super::facing::{skin_smoothness, skin_weight, Evidence, ProfileBox, ProfileBoxes};
use super::menton::{menton_by_slope, menton_corner};
use super::silhouette::{silhouette, Foreground, Outline};
use crate::detect::prior::{Rotation, ShapePrior, Similarity};
use crate::error::Result;
use crate::geometry::{Facing, PixelPoint, View};
use crate::landmarks::scheme::{LandmarkId, Midline};
use crate::model::FaceModel;
use image::RgbImage;
use std::collections::BTreeMap;

/// Nose-tip candidates read through per facing: the true tip is nearly always among the
/// three most prominent bumps (the others being the brow, the lips, the chin or hair).
pub(super) const NOSE_CANDIDATES: usize = 3;

/// One reading of the side photo: a facing and a nose tip, and the midline chain, the
/// generic profile's fit and the plausibility that follow from them.
pub(super) struct Hypothesis {
    pub(super) facing: Facing,
    pub(super) prn_y: usize,
    pub(super) found: BTreeMap<LandmarkId, (f64, f64)>,
    pub(super) points: BTreeMap<LandmarkId, (PixelPoint, f64)>,
    pub(super) prior: ShapePrior,
    pub(super) sim: Similarity,
    pub(super) plausibility: f64,
    /// Per lower-chain point, the factor its reported confidence takes for the chain's
    /// ambiguity (not used as a weight: the fit and the hypotheses' scores keep the
    /// evidence of each point alone).
    pub(super) ambiguity: BTreeMap<LandmarkId, f64>,
    /// The evidence for this reading's face beyond its shape, as a weight in (0, 1]: the
    /// profile cascade's support of its nose tip ([`ProfileBoxes::weight`]) times its
    /// facing's skin weight ([`skin_weights`]); 1 when neither tells the facings apart.
    pub(super) support: f64,
}

impl Hypothesis {
    /// How much the reading is believed: its fit to a face's proportions times the mean
    /// confidence of the midline points it found.
    pub(super) fn score(&self) -> f64 {
        let c: Vec<f64> = self.found.values().map(|(_, c)| *c).collect();
        self.plausibility * c.iter().sum::<f64>() / c.len().max(1) as f64
    }

    /// The score weighed by the profile cascade's support: what readings are ranked by.
    pub(super) fn weighed(&self) -> f64 {
        self.score() * self.support
    }
}

/// What every reading of one segmentation shares: its outline and foreground, the walk's
/// hysteresis (pixels), the manual points, the generic face and the tunables.
struct Reader<'a> {
    outline: &'a Outline,
    fg: &'a Foreground,
    hyst: f64,
    manual: &'a BTreeMap<LandmarkId, PixelPoint>,
    boxes: &'a ProfileBoxes,
    generic: &'a FaceModel,
    cfg: &'a ProfileConfig,
}

/// Where a reading's chain below the nasion starts: the nose tip's row, the nasion (row,
/// depth, glabella) and the height of the profile box framing that nose tip, if any.
struct Below {
    prn_y: usize,
    nasion: (usize, f64, Option<RowDepth>),
    box_h: Option<f64>,
}

/// A midline point's row and confidence, per landmark.
type Rows = BTreeMap<LandmarkId, (f64, f64)>;

fn mid(m: Midline) -> LandmarkId {
    LandmarkId::Midline(m)
}

impl Reader<'_> {
    /// Confidence of a bump or hollow `d` pixels deep.
    fn depth_conf(&self, d: f64) -> f64 {
        d / (d + self.cfg.depth_half * self.hyst)
    }

    /// The midline chain for the nose tip at `prn_y` (its bump `nose_score` deep) and the
    /// `nasion` (row, depth, glabella; `None`: no nasion, the nose tip alone) on the curve
    /// `o` of `facing`; `None` when the generic profile cannot be placed through it.
    fn hypothesis(
        &self,
        o: &[Option<f64>],
        facing: Facing,
        prn_y: usize,
        nose_score: f64,
        nasion: Option<(usize, f64, Option<RowDepth>)>,
    ) -> Option<Hypothesis> {
        let prior = ShapePrior::new(self.generic, View::Side, facing);
        let mut found: Rows = BTreeMap::new();
        let mut ambiguity: BTreeMap<LandmarkId, f64> = BTreeMap::new();
        found.insert(
            mid(Midline::Pronasale),
            (prn_y as f64, self.depth_conf(nose_score)),
        );
        if let Some(nasion) = nasion {
            let box_h = self.box_framing(facing, prn_y).map(|b| b.h);
            let below = Below {
                prn_y,
                nasion,
                box_h,
            };
            self.midline_below_nasion(o, below, &prior, &mut found, &mut ambiguity);
        }
        let mut points = self.on_outline(&found, facing);
        self.menton_at_corner(&found, prn_y, facing, &mut points);
        for (id, p) in self.manual {
            points.insert(*id, (*p, 1.0));
        }
        let anchors: Vec<_> = points.iter().map(|(id, (p, c))| (*id, *p, *c)).collect();
        let sim = prior.align(&anchors, Rotation::Fitted)?;
        let plausibility = self.plausibility(&anchors, &prior, &sim);
        Some(Hypothesis {
            facing,
            prn_y,
            found,
            points,
            prior,
            sim,
            plausibility,
            ambiguity,
            support: 1.0,
        })
    }

    /// The profile box of `facing` framing the nose tip at `prn_y` (on the raw outline, at
    /// the row's centre), if any ([`ProfileBoxes::holding`]).
    fn box_framing(&self, facing: Facing, prn_y: usize) -> Option<&ProfileBox> {
        let edge = match facing {
            Facing::Left => &self.outline.left,
            Facing::Right => &self.outline.right,
        };
        let x = edge.get(prn_y).copied().flatten()?;
        let tip = PixelPoint::new(x, prn_y as f64 + 0.5);
        self.boxes.holding(facing, tip, &self.cfg.facing)
    }

    /// The nasion where the profile box framing the nose tip at `prn_y` puts it
    /// ([`nose_of_box`]), as a hollow of no depth, for a profile without a hollow above
    /// its nose (a forehead sloping straight back from the nose's root); `None` without
    /// such a box.
    fn nasion_of_box(
        &self,
        facing: Facing,
        prn_y: usize,
    ) -> Option<(usize, f64, Option<RowDepth>)> {
        let b = self.box_framing(facing, prn_y)?;
        let prior = ShapePrior::new(self.generic, View::Side, facing);
        let nose = nose_of_box(b.h, &prior, self.cfg)?.round() as usize;
        (nose >= 1 && nose <= prn_y).then(|| (prn_y - nose, 0.0, None))
    }

    /// The nasion and glabella, the lower chain and the menton's row by the slope rule,
    /// into `found` (rows and confidences) and `ambiguity` (the chain's). The lower face's
    /// rows are predicted from the nose and, when the profile cascade framed this face,
    /// from its box ([`LowerScale::with_box`]).
    fn midline_below_nasion(
        &self,
        o: &[Option<f64>],
        below: Below,
        prior: &ShapePrior,
        found: &mut Rows,
        ambiguity: &mut BTreeMap<LandmarkId, f64>,
    ) {
        let cfg = self.cfg;
        let Below {
            prn_y,
            nasion: (n_y, d, glabella),
            box_h,
        } = below;
        found.insert(mid(Midline::Nasion), (n_y as f64, self.depth_conf(d)));
        if let Some((g_y, d)) = glabella {
            found.insert(mid(Midline::Glabella), (g_y as f64, self.depth_conf(d)));
        }
        let chin = ((prn_y - n_y) as f64 * cfg.chin_reach) as usize;
        // The lower face's bumps are measured against the face's own axis (nasion to the
        // chin's front) rather than the image vertical, so a head tipped forwards or back
        // keeps its lips as bumps and hollows.
        let scale = LowerScale::of_nose((prn_y - n_y) as f64, cfg);
        let scale = box_h.map_or(scale, |h| scale.with_box(h, prior, cfg));
        let front = chin_front(o, prn_y, scale.unit, self.hyst, cfg);
        let o = detrended(o, n_y, prn_y, front, cfg);
        let chain = lower_chain(&o, prn_y, scale, self.hyst, prior, cfg);
        for (m, row, c, a) in &chain {
            found.insert(mid(*m), (*row as f64, *c));
            ambiguity.insert(mid(*m), *a);
        }
        self.fill_left_hollows(&o, found);
        if let Some((_, py, pc, _)) = chain
            .iter()
            .find(|(m, _, c, _)| *m == Midline::Pogonion && *c > cfg.prior_confidence)
        {
            if let Some(my) = menton_by_slope(&o, *py, chin, cfg.menton_slope) {
                found.insert(mid(Midline::Menton), (my as f64 + 0.5, *pc));
            }
        }
    }

    /// A hollow the chain left to the prior, between two bumps it found: the deepest
    /// point between them, where the hollow is whatever its row. The prior's row falls
    /// on the columella's underside when the subnasale lies lower than the generic
    /// face's, and the outline there runs far ahead of the hollow. The subnasale is
    /// sought down to the stomion's row (found or the prior's) when the upper lip was not
    /// found: it is the deepest point between the nose and the mouth.
    fn fill_left_hollows(&self, o: &[Option<f64>], found: &mut Rows) {
        let cfg = self.cfg;
        let row_of = |found: &Rows, m| {
            found
                .get(&mid(m))
                .filter(|(_, c)| *c > cfg.prior_confidence)
                .map(|(r, _)| *r as usize)
        };
        for (hollow, above, below) in [
            (
                Midline::Subnasale,
                Midline::Pronasale,
                Midline::LabraleSuperius,
            ),
            (
                Midline::Stomion,
                Midline::LabraleSuperius,
                Midline::LabraleInferius,
            ),
        ] {
            let left = found
                .get(&mid(hollow))
                .is_some_and(|(_, c)| *c <= cfg.prior_confidence);
            let below = row_of(found, below).or_else(|| match hollow {
                Midline::Subnasale => found.get(&mid(Midline::Stomion)).map(|(r, _)| *r as usize),
                _ => None,
            });
            if let (true, Some(a), Some(b)) = (left, row_of(found, above), below) {
                if let Some((row, depth)) = deepest_between(o, a, b) {
                    found.insert(mid(hollow), (row as f64, self.depth_conf(depth)));
                }
            }
        }
        self.keep_upper_lip_below_subnasale(o, found);
    }

    /// An upper lip left to the prior that a filled subnasale now lies below goes to the
    /// most anterior point between the subnasale and the stomion (the lip is the bump
    /// between them), so the chain keeps its order.
    fn keep_upper_lip_below_subnasale(&self, o: &[Option<f64>], found: &mut Rows) {
        let row = |m| found.get(&mid(m)).map(|(r, c)| (*r as usize, *c));
        let (Some((sn, _)), Some((ls, lc)), Some((st, _))) = (
            row(Midline::Subnasale),
            row(Midline::LabraleSuperius),
            row(Midline::Stomion),
        ) else {
            return;
        };
        if lc > self.cfg.prior_confidence || ls > sn || st <= sn + 1 {
            return;
        }
        let (r, c) = foremost_between(o, sn, st)
            .map(|(r, d)| (r, self.depth_conf(d)))
            .unwrap_or(((sn + st) / 2, self.cfg.prior_confidence));
        found.insert(mid(Midline::LabraleSuperius), (r as f64, c));
    }

    /// Each found row's point on the raw (unsmoothed) outline of `facing`, at the row's
    /// centre when the row is whole.
    fn on_outline(&self, found: &Rows, facing: Facing) -> BTreeMap<LandmarkId, (PixelPoint, f64)> {
        let raw = outwardness(self.outline, facing);
        let x_at = |row: f64| -> Option<f64> {
            let r = (row as usize).min(raw.len() - 1);
            let v = raw[r]?;
            Some(match facing {
                Facing::Left => -v,
                Facing::Right => v,
            })
        };
        let mut points: BTreeMap<LandmarkId, (PixelPoint, f64)> = BTreeMap::new();
        for (id, (row, c)) in found {
            if let Some(x) = x_at(*row) {
                points.insert(
                    *id,
                    (
                        PixelPoint::new(x, row + if *row == row.floor() { 0.5 } else { 0.0 }),
                        *c,
                    ),
                );
            }
        }
        points
    }

    /// The menton at the corner of the chin's lower contour, when the pogonion was found:
    /// the row-wise outline cannot follow the chin's underside, which runs nearly level.
    fn menton_at_corner(
        &self,
        found: &Rows,
        prn_y: usize,
        facing: Facing,
        points: &mut BTreeMap<LandmarkId, (PixelPoint, f64)>,
    ) {
        let cfg = self.cfg;
        let (pog_id, men_id) = (mid(Midline::Pogonion), mid(Midline::Menton));
        if let (Some((pog, _)), Some((_, mc))) = (points.get(&pog_id).copied(), found.get(&men_id))
        {
            let nose = found
                .get(&mid(Midline::Nasion))
                .map_or(0.0, |(n, _)| prn_y as f64 - n);
            let reach = (nose * cfg.chin_reach).round() as usize;
            if let Some((p, depth)) = menton_corner(
                self.fg,
                pog,
                facing,
                reach,
                (cfg.underside_slope, cfg.neck_slope),
            ) {
                points.insert(men_id, (p, mc * self.depth_conf(depth)));
            }
        }
    }

    /// How well the found midline points keep a face's proportions: the RMS distance, in
    /// model millimetres, between them and the generic profile fitted through them. A chain
    /// of bumps taken from hair, a collar or the wrong side fits badly, and every point of
    /// the view loses confidence with it. A profile photo shows the whole face: a reading
    /// that puts part of the generic profile outside the photo (a "nose" on the shoulder,
    /// the chin below the frame) is believed only as far as its face lies inside. Profile
    /// photos are upright: a chain the fit must turn far on its side to match the generic
    /// profile is believed less ([`ProfileConfig::free_roll_deg`]).
    fn plausibility(
        &self,
        anchors: &[(LandmarkId, PixelPoint, f64)],
        prior: &ShapePrior,
        sim: &Similarity,
    ) -> f64 {
        let rms_mm = {
            let (mut sum, mut n) = (0.0, 0.0);
            for (id, p, c) in anchors {
                let q = sim.apply(prior.get(*id));
                sum += c * (q.x - p.x).powi(2) + c * (q.y - p.y).powi(2);
                n += c;
            }
            if n > 0.0 {
                (sum / n).sqrt() / sim.scale()
            } else {
                0.0
            }
        };
        let (w, h) = (self.fg.dist.width as f64, self.fg.dist.height as f64);
        let inside = Midline::ALL
            .iter()
            .filter(|m| {
                let q = sim.apply(prior.get(LandmarkId::Midline(**m)));
                q.x >= 0.0 && q.y >= 0.0 && q.x < w && q.y < h
            })
            .count() as f64
            / Midline::ALL.len() as f64;
        let excess_roll = (sim.angle().to_degrees().abs() - self.cfg.free_roll_deg).max(0.0);
        let upright = (-0.5 * (excess_roll / self.cfg.roll_tolerance_deg).powi(2)).exp();
        (-0.5 * (rms_mm / self.cfg.shape_tolerance_mm).powi(2)).exp() * inside * upright
    }
}

/// The silhouette's outline and every reading of it (facing, only `fixed` when the
/// operator fixed it; nose tip; nasion), each
/// weighed by the `evidence` beyond its shape, best first; `None` when the silhouette is too
/// small to be a head.
///
/// # Errors
/// [`crate::detect::plane::Plane::blurred`]'s.
pub(super) fn readings(
    img: &RgbImage,
    border: BackdropBorder,
    evidence: &Evidence,
    manual: &BTreeMap<LandmarkId, PixelPoint>,
    fixed: Option<Facing>,
    generic: &FaceModel,
    cfg: &ProfileConfig,
) -> Result<Option<(Outline, Vec<Hypothesis>)>> {
    let h = img.height() as f64;
    let (outline, dist, thr) = silhouette(img, border, cfg)?;
    let fg = Foreground { dist, thr };
    if (outline.area as f64) < cfg.min_area * h * f64::from(img.width()) {
        return Ok(None);
    }
    let sigma = (cfg.smooth * h).max(1.0);
    let up = (cfg.nose_up * h).round() as usize;
    let down = (cfg.nose_down * h).round().max(1.0) as usize;
    let mut candidates = Vec::new();
    // A backdrop learnt ahead of one facing is read only that way round.
    let mut facings = match border {
        BackdropBorder::Whole => vec![Facing::Left, Facing::Right],
        BackdropBorder::Ahead(facing) => vec![facing],
    };
    // A facing the operator fixed is the only one read.
    facings.retain(|f| fixed.is_none_or(|x| x == *f));
    for facing in facings {
        let o = smooth(&outwardness(&outline, facing), sigma);
        for (y, s) in nose_tips(&o, up, down, NOSE_CANDIDATES) {
            candidates.push((s, facing, y, o.clone()));
        }
    }
    let hyst = (cfg.hysteresis * h).max(0.75);
    let reader = Reader {
        outline: &outline,
        fg: &fg,
        hyst,
        manual,
        boxes: &evidence.boxes,
        generic,
        cfg,
    };
    // Every facing and each of its few best nose-tip candidates is read through; the
    // reading whose chain best keeps a face's proportions wins.
    let mut hyps: Vec<Hypothesis> = candidates
        .iter()
        .filter(|(s, ..)| *s >= 2.0 * hyst)
        .flat_map(|(s, facing, y, o)| {
            let mut nasia: Vec<Option<_>> = nasion_options(o, *y, hyst, o.len(), cfg)
                .into_iter()
                .map(Some)
                .collect();
            if nasia.is_empty() {
                nasia.push(reader.nasion_of_box(*facing, *y));
            }
            nasia
                .into_iter()
                .filter_map(|n| reader.hypothesis(o, *facing, *y, *s, n))
                .collect::<Vec<_>>()
        })
        .collect();
    weigh_by_evidence(&outline, evidence, &mut hyps, cfg);
    Ok(Some((outline, hyps)))
}

/// Each reading's [`Hypothesis::support`]: the profile cascade's support of its nose tip
/// times its skin weight, its own band (along its facing's outline, from its nasion's row to
/// its pogonion's) against the most face-like band of all the readings; best first.
fn weigh_by_evidence(
    outline: &Outline,
    evidence: &Evidence,
    hyps: &mut [Hypothesis],
    cfg: &ProfileConfig,
) {
    let (fc, boxes, luma) = (&cfg.facing, &evidence.boxes, &evidence.luma);
    let skin: Vec<Option<f64>> = hyps
        .iter()
        .map(|h| {
            let row = |m| h.sim.apply(h.prior.get(mid(m))).y;
            let edge = match h.facing {
                Facing::Left => &outline.left,
                Facing::Right => &outline.right,
            };
            skin_smoothness(
                luma,
                edge,
                h.facing,
                (row(Midline::Nasion), row(Midline::Pogonion)),
                fc,
            )
        })
        .collect();
    // Skin tells the facings apart, not one facing's nose rows: each reading takes its
    // facing's most face-like band, so readings of one facing keep their shape order.
    let facing_skin = |f: Facing| {
        hyps.iter()
            .zip(&skin)
            .filter(|(h, _)| h.facing == f)
            .filter_map(|(_, s)| *s)
            .reduce(f64::max)
    };
    let per_facing = [facing_skin(Facing::Left), facing_skin(Facing::Right)];
    let best_skin = per_facing.iter().flatten().copied().fold(0.0, f64::max);
    for h in hyps.iter_mut() {
        let s = &per_facing[usize::from(h.facing == Facing::Right)];
        let cascade = h
            .points
            .get(&mid(Midline::Pronasale))
            .map_or(1.0, |(nose, _)| {
                boxes.weight(boxes.support(h.facing, *nose, fc), fc)
            });
        h.support = cascade * skin_weight(*s, best_skin, fc);
    }
    hyps.sort_by(|a, b| b.weighed().total_cmp(&a.weighed()));
}
