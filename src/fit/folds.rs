//! Fold checks on a fitted mesh: is it still a face, or did wrong points tear it?
//!
//! The fitter moves every vertex by a smooth field through the landmarks, and any set of
//! points gives some mesh. Points that contradict each other (a side view read as facing the
//! wrong way, a point dragged onto the wrong feature) give a mesh that folds over itself, and
//! nothing in the numbers of the fit says so. Three checks look for what such a mesh looks
//! like, each against the same place on the (scaled) generic face, since the two share one
//! topology:
//! - a triangle **turned over** (its normal more than a right angle from the generic
//!   triangle's) or **collapsed** (its area a small fraction of the generic one's);
//! - the **lips through each other**: vertices just below the lip line on the generic face
//!   that end up above their neighbour just above it;
//! - an **eye out of its socket**: the eyeball's centre far from where the lid vertices
//!   around it put it, relative to the face's height.
//!
//! Each fold is traced to the landmarks nearest it (on the generic face) among those the
//! photos placed, which are the points an operator can check; a mirrored point is named by
//! the point it was mirrored from.

use crate::geometry::Side;
use crate::landmarks::scheme::{LandmarkId, Lateral, Midline};
use crate::model::{FaceModel, Region};
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// What the fitter does with a mesh that folds.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FoldPolicy {
    /// Refuse the fit, naming the landmarks that caused the folds (the default: a torn face
    /// written without a word is worse than no face).
    #[default]
    Refuse,
    /// Keep the mesh with a loud warning and the folds in the report: the operator asked.
    Allow,
}

/// One kind of fold.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FoldKind {
    /// Triangles whose normal turned more than a right angle from the generic one's.
    TurnedTriangles,
    /// Triangles whose area shrank below a small fraction of the generic one's.
    CollapsedTriangles,
    /// Vertex pairs across the lip line whose order reversed.
    CrossedLips,
    /// Eyes whose centre left their socket.
    EyesOutOfSocket,
}

impl FoldKind {
    /// How the kind reads in a message, given its count.
    fn describe(self, count: usize) -> String {
        match self {
            FoldKind::TurnedTriangles => format!("{count} triangles turned over"),
            FoldKind::CollapsedTriangles => format!("{count} triangles collapsed"),
            FoldKind::CrossedLips => format!("the lips through each other at {count} places"),
            FoldKind::EyesOutOfSocket => format!("{count} eyes out of their sockets"),
        }
    }
}

/// Thresholds of the fold checks.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct FoldConfig {
    /// Refuse or allow a folded mesh.
    pub policy: FoldPolicy,
    /// A triangle is turned over when the cosine between its normal and the generic
    /// triangle's is below this. 0 (a right angle): a face's surface bends smoothly, and a
    /// fitted triangle that faces away from where the generic one faced is inside out.
    pub min_normal_cosine: f64,
    /// A triangle is collapsed when its area is below this fraction of the generic one's.
    /// 0.05: faces differ in size by well under a factor of 2 in each direction (a quarter
    /// of the area at the extreme), so a twentieth is a crushed triangle, not a small face.
    pub min_area_ratio: f64,
    /// Turned or collapsed triangles are a fold only beyond this fraction of the mesh's
    /// triangles. 0.02 (53 of the generic mesh's 2656): a point a few pixels off at the chin
    /// or a lid turns a handful of triangles there, which the operator sees and the face
    /// survives (up to 19 on automatically read real front photos), while a side view read
    /// the wrong way turns hundreds.
    pub max_folded_triangles: f64,
    /// Lip vertices this far (mm, on the generic face) from the lip line or nearer belong to
    /// both lips and are not paired: the line's own vertices.
    pub lip_line_margin_mm: f64,
    /// An eye is out of its socket when its centre is this fraction of the face height
    /// (nasion to menton) away from where the socket puts it. 0.15, about the eyeball's
    /// radius on the generic face (18 mm of 117): the eyeball then lies wholly outside its
    /// lid shell. A front photo alone moves it up to 0.09 (the eye's width scales the
    /// eyeball, while the socket keeps the generic depth).
    pub max_eye_offset: f64,
    /// Socket vertices are those within this many millimetres outside the eyeball's surface
    /// on the generic face: the lid shell around it.
    pub socket_shell_mm: f64,
    /// Most landmarks named per fold kind: enough to point at the culprit, few enough to
    /// read in one line.
    pub named_landmarks: usize,
}

impl Default for FoldConfig {
    fn default() -> Self {
        Self {
            policy: FoldPolicy::Refuse,
            min_normal_cosine: 0.0,
            min_area_ratio: 0.05,
            max_folded_triangles: 0.02,
            lip_line_margin_mm: 0.5,
            max_eye_offset: 0.15,
            socket_shell_mm: 2.5,
            named_landmarks: 3,
        }
    }
}

/// The folds of one kind.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct FoldCount {
    /// How many.
    pub count: usize,
    /// True when `count` is beyond what the configuration tolerates: the mesh is folded.
    pub beyond_limit: bool,
    /// The landmarks nearest them, most implicated first.
    pub landmarks: Vec<LandmarkId>,
}

/// The fold checks' findings: the report's `folds` section.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct FoldReport {
    /// The policy the fit ran with.
    pub policy: FoldPolicy,
    /// Folds per kind (every kind, zero when none).
    pub kinds: BTreeMap<FoldKind, FoldCount>,
    /// The landmarks named by the kinds beyond their limit, most implicated first.
    pub landmarks: Vec<LandmarkId>,
    /// The smallest cosine between a fitted triangle's normal and the generic one's.
    pub min_normal_cosine: f64,
    /// The smallest ratio of a fitted triangle's area to the generic one's.
    pub min_area_ratio: f64,
    /// The largest eye centre offset from its socket, as a fraction of the face height.
    pub max_eye_offset: f64,
}

impl FoldReport {
    /// True when any kind is beyond its limit.
    pub fn folded(&self) -> bool {
        self.kinds.values().any(|k| k.beyond_limit)
    }

    /// One line: what folds and which landmarks caused it.
    pub fn summary(&self) -> String {
        let kinds: Vec<String> = self
            .kinds
            .iter()
            .filter(|(_, c)| c.beyond_limit)
            .map(|(k, c)| k.describe(c.count))
            .collect();
        let names: Vec<String> = self.landmarks.iter().map(|id| id.to_string()).collect();
        format!(
            "the fitted mesh folds ({}), caused by the points {}",
            kinds.join(", "),
            names.join(", ")
        )
    }
}

/// Counts landmark votes and returns the `n` with most, ties in the scheme's order.
fn most_named(votes: &BTreeMap<LandmarkId, usize>, n: usize) -> Vec<LandmarkId> {
    let mut v: Vec<(LandmarkId, usize)> = votes.iter().map(|(k, c)| (*k, *c)).collect();
    v.sort_by(|a, b| b.1.cmp(&a.1).then(a.0.cmp(&b.0)));
    v.into_iter().take(n).map(|(id, _)| id).collect()
}

/// The landmarks folds can be traced to: those the photos placed (`placed`), each with its
/// position on the scaled generic face.
struct Suspects(Vec<(LandmarkId, Vector3<f64>)>);

impl Suspects {
    fn new(scaled: &FaceModel, placed: &[LandmarkId]) -> Suspects {
        Suspects(
            placed
                .iter()
                .map(|id| (*id, scaled.landmark_position(*id).0))
                .collect(),
        )
    }

    /// The placed landmark nearest `p` on the generic face, if any was placed.
    fn nearest(&self, p: &Vector3<f64>) -> Option<LandmarkId> {
        self.0
            .iter()
            .min_by(|a, b| (a.1 - p).norm().total_cmp(&(b.1 - p).norm()))
            .map(|(id, _)| *id)
    }
}

/// Unnormalised normal (twice the area along the unit normal) of triangle `t`.
fn triangle_normal(p: &[Vector3<f64>], t: &[u32; 3]) -> Vector3<f64> {
    let [a, b, c] = t.map(|i| p[i as usize]);
    (b - a).cross(&(c - a))
}

/// Below this generic area (mm², doubled) a triangle has no direction to turn from.
const DEGENERATE_AREA: f64 = 1e-9;

/// Turned and collapsed triangles, with the worst cosine and area ratio seen.
fn triangle_folds(
    g: &[Vector3<f64>],
    f: &[Vector3<f64>],
    triangles: &[[u32; 3]],
    suspects: &Suspects,
    cfg: &FoldConfig,
    report: &mut FoldReport,
) {
    let (mut turned, mut collapsed) = (BTreeMap::new(), BTreeMap::new());
    let (mut n_turned, mut n_collapsed) = (0, 0);
    let (mut min_cos, mut min_ratio) = (1.0f64, f64::INFINITY);
    for t in triangles {
        let (ng, nf) = (triangle_normal(g, t), triangle_normal(f, t));
        let (ag, af) = (ng.norm(), nf.norm());
        if ag < DEGENERATE_AREA {
            continue;
        }
        let ratio = af / ag;
        let cos = if af > 0.0 {
            ng.dot(&nf) / (ag * af)
        } else {
            -1.0
        };
        min_cos = min_cos.min(cos);
        min_ratio = min_ratio.min(ratio);
        let centroid = t.iter().map(|i| g[*i as usize]).sum::<Vector3<f64>>() / 3.0;
        let votes = if cos < cfg.min_normal_cosine {
            n_turned += 1;
            &mut turned
        } else if ratio < cfg.min_area_ratio {
            n_collapsed += 1;
            &mut collapsed
        } else {
            continue;
        };
        if let Some(id) = suspects.nearest(&centroid) {
            *votes.entry(id).or_insert(0) += 1;
        }
    }
    report.min_normal_cosine = min_cos;
    report.min_area_ratio = if min_ratio.is_finite() {
        min_ratio
    } else {
        1.0
    };
    let n = cfg.named_landmarks;
    let limit = cfg.max_folded_triangles * triangles.len() as f64;
    for (kind, count, votes) in [
        (FoldKind::TurnedTriangles, n_turned, turned),
        (FoldKind::CollapsedTriangles, n_collapsed, collapsed),
    ] {
        report.kinds.insert(
            kind,
            FoldCount {
                count,
                beyond_limit: count as f64 > limit,
                landmarks: most_named(&votes, n),
            },
        );
    }
}

/// The generic face's lip vertex pairs across the lip line: each vertex just below it with
/// its nearest vertex just above it. The lip line runs from each cheilion to the stomion.
fn lip_pairs(scaled: &FaceModel, margin: f64) -> Vec<(usize, usize)> {
    let sto = scaled
        .landmark_position(LandmarkId::Midline(Midline::Stomion))
        .0;
    let ch = |s| {
        scaled
            .landmark_position(LandmarkId::Lateral(s, Lateral::Cheilion))
            .0
    };
    let (cl, cr) = (ch(Side::Left), ch(Side::Right));
    let line_y = |x: f64| {
        let c = if x >= sto.x { cl } else { cr };
        let span = (c.x - sto.x).abs().max(f64::EPSILON);
        sto.y + (c.y - sto.y) * ((x - sto.x).abs() / span).min(1.0)
    };
    let (xmin, xmax) = (cl.x.min(cr.x), cl.x.max(cr.x));
    let mut upper = Vec::new();
    let mut lower = Vec::new();
    for (i, (v, r)) in scaled.vertices.iter().zip(&scaled.regions).enumerate() {
        let p = v.0;
        if *r != Region::Mouth || p.x < xmin || p.x > xmax {
            continue;
        }
        let d = p.y - line_y(p.x);
        if d > margin {
            upper.push(i);
        } else if d < -margin {
            lower.push(i);
        }
    }
    let g = |i: usize| scaled.vertices[i].0;
    lower
        .iter()
        .filter_map(|&l| {
            upper
                .iter()
                .min_by(|a, b| (g(**a) - g(l)).norm().total_cmp(&(g(**b) - g(l)).norm()))
                .map(|&u| (l, u))
        })
        .collect()
}

/// Lip pairs whose order across the lip line reversed.
fn lip_folds(
    scaled: &FaceModel,
    f: &[Vector3<f64>],
    suspects: &Suspects,
    cfg: &FoldConfig,
    report: &mut FoldReport,
) {
    let g = |i: usize| scaled.vertices[i].0;
    let mut votes = BTreeMap::new();
    let mut count = 0;
    for (l, u) in lip_pairs(scaled, cfg.lip_line_margin_mm) {
        let across = (g(u) - g(l)).normalize();
        if (f[u] - f[l]).dot(&across) <= 0.0 {
            count += 1;
            if let Some(id) = suspects.nearest(&((g(u) + g(l)) / 2.0)) {
                *votes.entry(id).or_insert(0) += 1;
            }
        }
    }
    report.kinds.insert(
        FoldKind::CrossedLips,
        FoldCount {
            count,
            beyond_limit: count > 0,
            landmarks: most_named(&votes, cfg.named_landmarks),
        },
    );
}

/// The eye landmarks of one side.
const EYE_POINTS: [Lateral; 5] = [
    Lateral::Pupil,
    Lateral::Endocanthion,
    Lateral::Exocanthion,
    Lateral::PalpebraleSuperius,
    Lateral::PalpebraleInferius,
];

/// Eyes whose centre moved away from its socket: the centre's offset from the mean of the
/// socket vertices, against the generic offset scaled with the eye, over the face height.
fn eye_folds(
    scaled: &FaceModel,
    fitted: &FaceModel,
    placed: &[LandmarkId],
    cfg: &FoldConfig,
    report: &mut FoldReport,
) {
    let height = (scaled
        .landmark_position(LandmarkId::Midline(Midline::Nasion))
        .y()
        - scaled
            .landmark_position(LandmarkId::Midline(Midline::Menton))
            .y())
    .abs()
    .max(f64::EPSILON);
    let mut named = Vec::new();
    let mut count = 0;
    let mut worst: f64 = 0.0;
    for (side, eye0) in &scaled.eyes {
        let Some(eye1) = fitted.eyes.get(side) else {
            continue;
        };
        let c0 = eye0.centre.0;
        let socket: Vec<usize> = (0..scaled.vertices.len())
            .filter(|i| {
                let d = (scaled.vertices[*i].0 - c0).norm();
                d > eye0.radius && d <= eye0.radius + cfg.socket_shell_mm
            })
            .collect();
        if socket.is_empty() {
            continue;
        }
        let mean = |m: &FaceModel| {
            socket
                .iter()
                .map(|i| m.vertices[*i].0)
                .sum::<Vector3<f64>>()
                / socket.len() as f64
        };
        let scale = eye1.radius / eye0.radius.max(f64::EPSILON);
        let expected = mean(fitted) + (c0 - mean(scaled)) * scale;
        let offset = (eye1.centre.0 - expected).norm() / height;
        worst = worst.max(offset);
        if offset > cfg.max_eye_offset {
            count += 1;
            named.extend(eye_outliers(scaled, fitted, *side, placed, cfg));
        }
    }
    report.max_eye_offset = worst;
    report.kinds.insert(
        FoldKind::EyesOutOfSocket,
        FoldCount {
            count,
            beyond_limit: count > 0,
            landmarks: named,
        },
    );
}

/// The placed eye landmarks of `side` that moved most unlike the others (their displacement
/// farthest from the mean displacement of the side's eye landmarks).
fn eye_outliers(
    scaled: &FaceModel,
    fitted: &FaceModel,
    side: Side,
    placed: &[LandmarkId],
    cfg: &FoldConfig,
) -> Vec<LandmarkId> {
    let ids: Vec<LandmarkId> = EYE_POINTS
        .iter()
        .map(|p| LandmarkId::Lateral(side, *p))
        .filter(|id| placed.contains(id))
        .collect();
    let moved = |id: LandmarkId| fitted.landmark_position(id).0 - scaled.landmark_position(id).0;
    if ids.is_empty() {
        return vec![LandmarkId::Lateral(side, Lateral::Pupil)];
    }
    let mean = ids.iter().map(|id| moved(*id)).sum::<Vector3<f64>>() / ids.len() as f64;
    let mut by_odd: Vec<(LandmarkId, f64)> = ids
        .iter()
        .map(|id| (*id, (moved(*id) - mean).norm()))
        .collect();
    by_odd.sort_by(|a, b| b.1.total_cmp(&a.1));
    let n = cfg.named_landmarks.max(1);
    by_odd.into_iter().take(n).map(|(id, _)| id).collect()
}

/// Runs every fold check on `fitted` against `scaled` (the generic face as scaled for this
/// fit, same topology). `placed` lists the landmarks the photos placed (a mirrored point
/// under the id of the point it came from): the ones folds are traced to.
pub fn find_folds(
    scaled: &FaceModel,
    fitted: &FaceModel,
    placed: &[LandmarkId],
    cfg: &FoldConfig,
) -> FoldReport {
    let g = scaled.positions();
    let f = fitted.positions();
    let suspects = Suspects::new(scaled, placed);
    let mut report = FoldReport {
        policy: cfg.policy,
        ..FoldReport::default()
    };
    triangle_folds(&g, &f, &scaled.triangles, &suspects, cfg, &mut report);
    lip_folds(scaled, &f, &suspects, cfg, &mut report);
    eye_folds(scaled, fitted, placed, cfg, &mut report);
    let mut all = Vec::new();
    for c in report.kinds.values().filter(|c| c.beyond_limit) {
        for id in &c.landmarks {
            if !all.contains(id) {
                all.push(*id);
            }
        }
    }
    report.landmarks = all;
    report
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::ModelPoint;
    use crate::model::generic::bundled_generic;

    fn all_placed(m: &FaceModel) -> Vec<LandmarkId> {
        m.landmarks.keys().copied().collect()
    }

    /// The generic face with every vertex within `radius` mm (in x, y) of the nose tip
    /// mirrored in depth through a plane behind it: the nose pokes into the head, its
    /// triangles inside out.
    fn nose_pushed_in(g: &FaceModel, radius: f64) -> FaceModel {
        let mut f = g.clone();
        let tip = g
            .landmark_position(LandmarkId::Midline(Midline::Pronasale))
            .0;
        for v in &mut f.vertices {
            let d = v.0 - tip;
            if d.x.hypot(d.y) < radius && d.z > -25.0 {
                v.0.z = tip.z - 30.0 - d.z;
            }
        }
        f.sync_landmark_positions();
        f
    }

    /// No tolerance for turned triangles: every one is a fold.
    fn strict() -> FoldConfig {
        FoldConfig {
            max_folded_triangles: 0.0,
            ..FoldConfig::default()
        }
    }

    #[test]
    fn the_generic_face_has_no_folds() {
        let g = bundled_generic().unwrap();
        let r = find_folds(&g, &g, &all_placed(&g), &FoldConfig::default());
        assert!(!r.folded(), "{r:?}");
        assert!((r.min_normal_cosine - 1.0).abs() < 1e-9);
        assert!((r.min_area_ratio - 1.0).abs() < 1e-9);
        assert!(r.max_eye_offset < 1e-9);
    }

    #[test]
    fn a_scaled_and_shifted_face_has_no_folds() {
        let g = bundled_generic().unwrap();
        let mut f = g.clone();
        let shift = Vector3::new(3.0, -2.0, 5.0);
        for v in &mut f.vertices {
            *v = ModelPoint(v.0 * 1.3 + shift);
        }
        for e in f.eyes.values_mut() {
            e.centre = ModelPoint(e.centre.0 * 1.3 + shift);
            e.radius *= 1.3;
        }
        f.sync_landmark_positions();
        let r = find_folds(&g, &f, &all_placed(&g), &FoldConfig::default());
        assert!(!r.folded(), "{r:?}");
    }

    #[test]
    fn a_nose_pushed_through_the_face_turns_triangles_and_names_the_nose() {
        let g = bundled_generic().unwrap();
        let f = nose_pushed_in(&g, 12.0);
        let r = find_folds(&g, &f, &all_placed(&g), &strict());
        let turned = &r.kinds[&FoldKind::TurnedTriangles];
        assert!(turned.count > 10, "{r:?}");
        assert!(
            turned
                .landmarks
                .contains(&LandmarkId::Midline(Midline::Pronasale)),
            "{r:?}"
        );
        assert!(r.summary().contains("pronasale"), "{}", r.summary());
    }

    #[test]
    fn a_lower_lip_lifted_above_the_upper_crosses_the_lips() {
        let g = bundled_generic().unwrap();
        let mut f = g.clone();
        let sto = g.landmark_position(LandmarkId::Midline(Midline::Stomion)).0;
        for (v, r) in f.vertices.iter_mut().zip(&g.regions) {
            if *r == Region::Mouth && v.0.y < sto.y - 0.5 {
                v.0.y += 12.0;
            }
        }
        f.sync_landmark_positions();
        let r = find_folds(&g, &f, &all_placed(&g), &FoldConfig::default());
        let lips = &r.kinds[&FoldKind::CrossedLips];
        assert!(lips.count > 5, "{r:?}");
        let lip_ids = [
            Midline::Stomion,
            Midline::LabraleInferius,
            Midline::LabraleSuperius,
        ];
        assert!(
            lips.landmarks
                .iter()
                .any(|id| lip_ids.iter().any(|m| *id == LandmarkId::Midline(*m))),
            "{r:?}"
        );
    }

    #[test]
    fn an_eyeball_moved_out_of_its_socket_is_found_and_names_that_eye() {
        let g = bundled_generic().unwrap();
        let mut f = g.clone();
        let pupil = LandmarkId::Lateral(Side::Left, Lateral::Pupil);
        let v = g.landmark_vertex(pupil);
        f.vertices[v].0.z += 20.0;
        if let Some(e) = f.eyes.get_mut(&Side::Left) {
            e.centre.0.z += 20.0;
        }
        f.sync_landmark_positions();
        let r = find_folds(&g, &f, &all_placed(&g), &FoldConfig::default());
        let eyes = &r.kinds[&FoldKind::EyesOutOfSocket];
        assert_eq!(eyes.count, 1, "{r:?}");
        assert_eq!(eyes.landmarks.first(), Some(&pupil), "{r:?}");
    }

    #[test]
    fn folds_are_traced_only_to_placed_landmarks() {
        let g = bundled_generic().unwrap();
        let f = nose_pushed_in(&g, 12.0);
        let placed = [LandmarkId::Midline(Midline::Menton)];
        let r = find_folds(&g, &f, &placed, &strict());
        assert_eq!(r.landmarks, placed.to_vec());
    }

    #[test]
    fn a_few_turned_triangles_are_counted_but_tolerated_and_many_are_a_fold() {
        let g = bundled_generic().unwrap();
        let cfg = FoldConfig::default();
        let few = find_folds(&g, &nose_pushed_in(&g, 6.0), &all_placed(&g), &cfg);
        let turned = &few.kinds[&FoldKind::TurnedTriangles];
        assert!(turned.count > 0 && !turned.beyond_limit, "{few:?}");
        assert!(!few.folded() && few.landmarks.is_empty(), "{few:?}");
        let many = find_folds(&g, &nose_pushed_in(&g, 30.0), &all_placed(&g), &cfg);
        assert!(many.folded(), "{many:?}");
    }
}
