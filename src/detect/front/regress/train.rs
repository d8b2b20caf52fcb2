//! Learning the cascade: each training photo is started from its detected eye corners and
//! from seeded perturbations of that start (shift, scale, roll), as the detector's own
//! errors would start it; each stage is the ridge regression from the current points'
//! descriptors to the steps that reach the reference points, and moves every sample on
//! before the next stage is learnt. Ridge (not plain least squares) because the
//! descriptors outnumber the photos.

use super::features::{eye_centres, Field, Frame};
use super::{describe, Regressor, POINTS};

use crate::error::{Error, Result};
use crate::synth::rng::Rng;
use nalgebra::DMatrix;

/// One photo to learn from: its gradient field (as [`super::working_field`] makes it), the
/// reference points in [`POINTS`] order and the detected eye corners (first four of
/// [`POINTS`]), all in that field's pixels.
pub struct TrainingPhoto {
    /// The photo's gradients.
    pub field: Field,
    /// Where the points are.
    pub reference: Vec<(f64, f64)>,
    /// Where the detector put the eye corners.
    pub corners: Vec<(f64, f64)>,
}

impl TrainingPhoto {
    /// The photo mirrored left to right, its points renamed to the other side.
    pub fn mirrored(&self) -> TrainingPhoto {
        let w = self.field.width();
        let flip = |p: &(f64, f64)| (w as f64 - p.0, p.1);
        let swapped = |pts: &[(f64, f64)], ids: &[crate::landmarks::scheme::LandmarkId]| {
            ids.iter()
                .map(|id| {
                    let j = ids.iter().position(|o| *o == id.mirrored()).unwrap_or(0);
                    flip(&pts[j])
                })
                .collect::<Vec<_>>()
        };
        TrainingPhoto {
            field: self.field.mirrored(),
            reference: swapped(&self.reference, &POINTS),
            corners: swapped(&self.corners, &POINTS[..4]),
        }
    }
}

/// How the cascade is learnt.
#[derive(Clone, Debug, PartialEq)]
pub struct TrainConfig {
    /// Stages: the error stops falling after about four.
    pub stages: usize,
    /// Starts per photo: the detected one and perturbations of it.
    pub starts: usize,
    /// Ridge penalty on the maps: large enough that ~2000 samples of ~2000 descriptor
    /// values give a stable map, small enough to follow the data.
    pub ridge: f64,
    /// Spread of a start's roll, radians (about 2 degrees).
    pub roll_sd: f64,
    /// Spread of a start's scale (5%).
    pub scale_sd: f64,
    /// Spread of a start's shift, in eye-corner distances.
    pub shift_sd: f64,
    /// Seed of the perturbations.
    pub seed: u64,
}

impl Default for TrainConfig {
    fn default() -> Self {
        Self {
            stages: 4,
            starts: 20,
            ridge: 10.0,
            roll_sd: 0.04,
            scale_sd: 0.05,
            shift_sd: 0.04,
            seed: 1,
        }
    }
}

/// The cascade learnt from `photos`.
///
/// # Errors
/// [`Error::Setting`] when there are no photos, a photo's points are not [`POINTS`] long,
/// or the ridge system cannot be solved.
pub fn train(photos: &[TrainingPhoto], cfg: &TrainConfig) -> Result<Regressor> {
    if photos.is_empty()
        || photos
            .iter()
            .any(|p| p.reference.len() != POINTS.len() || p.corners.len() != 4)
    {
        return Err(Error::Setting(format!(
            "training needs photos with {} reference points and 4 eye corners each",
            POINTS.len()
        )));
    }
    let mean = mean_shape(photos)?;
    let model = Regressor {
        mean,
        stages: Vec::new(),
    };
    let mut samples = starts(photos, &model, cfg)?;
    let mut stages = Vec::new();
    for _ in 0..cfg.stages {
        let map = learn_stage(photos, &samples, cfg.ridge)?;
        let one = Regressor {
            mean: model.mean.clone(),
            stages: vec![map.clone()],
        };
        for s in &mut samples {
            let fixed = vec![None; POINTS.len()];
            if let Some(moved) = one.run(&photos[s.photo].field, s.shape.clone(), &fixed) {
                s.shape = moved;
            }
        }
        stages.push(map);
    }
    Ok(Regressor {
        mean: model.mean,
        stages,
    })
}

/// The mean of the reference shapes in the canonical frame.
fn mean_shape(photos: &[TrainingPhoto]) -> Result<Vec<(f64, f64)>> {
    let mut sum = vec![(0.0, 0.0); POINTS.len()];
    for p in photos {
        let (r, l) = eye_centres(&p.reference);
        let f = Frame::from_eyes(r, l)
            .ok_or_else(|| Error::Setting("a training photo's eye centres coincide".into()))?;
        for (s, q) in sum.iter_mut().zip(&p.reference) {
            let c = f.apply(*q);
            s.0 += c.0;
            s.1 += c.1;
        }
    }
    let n = photos.len() as f64;
    Ok(sum.into_iter().map(|(x, y)| (x / n, y / n)).collect())
}

/// A training sample: which photo and the shape it has reached.
struct Sample {
    photo: usize,
    shape: Vec<(f64, f64)>,
}

/// Each photo's detected start and `cfg.starts - 1` perturbations of it.
fn starts(photos: &[TrainingPhoto], model: &Regressor, cfg: &TrainConfig) -> Result<Vec<Sample>> {
    let mut rng = Rng::from_seed(cfg.seed);
    let mut out = Vec::new();
    for (i, p) in photos.iter().enumerate() {
        let base = model
            .start(&p.corners)
            .ok_or_else(|| Error::Setting("a training photo's eye corners coincide".into()))?;
        let (a, b) = (base[0], base[3]);
        let span = (b.0 - a.0).hypot(b.1 - a.1);
        let n = base.len() as f64;
        let c = base
            .iter()
            .fold((0.0, 0.0), |s, q| (s.0 + q.0 / n, s.1 + q.1 / n));
        for k in 0..cfg.starts {
            if k == 0 {
                out.push(Sample {
                    photo: i,
                    shape: base.clone(),
                });
                continue;
            }
            let angle = cfg.roll_sd * rng.normal();
            let scale = 1.0 + cfg.scale_sd * rng.normal();
            let shift = (
                cfg.shift_sd * rng.normal() * span,
                cfg.shift_sd * rng.normal() * span,
            );
            let (cs, sn) = (angle.cos() * scale, angle.sin() * scale);
            let shape = base
                .iter()
                .map(|q| {
                    let (x, y) = (q.0 - c.0, q.1 - c.1);
                    (
                        c.0 + cs * x - sn * y + shift.0,
                        c.1 + sn * x + cs * y + shift.1,
                    )
                })
                .collect();
            out.push(Sample { photo: i, shape });
        }
    }
    Ok(out)
}

/// One stage's map: ridge regression from the samples' descriptors to their steps.
fn learn_stage(photos: &[TrainingPhoto], samples: &[Sample], ridge: f64) -> Result<Vec<f32>> {
    let rows: Vec<(Vec<f32>, Vec<f64>)> = samples
        .iter()
        .filter_map(|s| {
            let p = &photos[s.photo];
            let (r, l) = eye_centres(&s.shape);
            let f = Frame::from_eyes(r, l)?;
            let canonical: Vec<_> = s.shape.iter().map(|&q| f.apply(q)).collect();
            let phi = describe(&p.field, &f, &canonical);
            let target = canonical
                .iter()
                .zip(&p.reference)
                .flat_map(|(c, q)| {
                    let t = f.apply(*q);
                    [t.0 - c.0, t.1 - c.1]
                })
                .collect();
            Some((phi, target))
        })
        .collect();
    let Some((first_phi, first_target)) = rows.first() else {
        return Err(Error::Setting(
            "no training sample has a usable eye-corner frame".into(),
        ));
    };
    let (n, dim, out) = (rows.len(), first_phi.len(), first_target.len());
    let x = DMatrix::from_fn(n, dim, |i, j| f64::from(rows[i].0[j]));
    let y = DMatrix::from_fn(n, out, |i, j| rows[i].1[j]);
    let xt = x.transpose();
    let gram = &xt * &x + DMatrix::<f64>::identity(dim, dim) * ridge;
    let chol = gram
        .cholesky()
        .ok_or_else(|| Error::Setting("the ridge system is not positive definite".into()))?;
    let map = chol.solve(&(&xt * &y));
    Ok((0..dim)
        .flat_map(|i| (0..out).map(move |j| (i, j)))
        .map(|(i, j)| map[(i, j)] as f32)
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::detect::plane::Plane;

    /// A photo of dark dots on grey at `points`, with the eye corners detected `off` px off.
    fn dots(points: &[(f64, f64)], off: f64) -> TrainingPhoto {
        let mut gray = Plane::filled(200, 240, 128.0);
        for &(px, py) in points {
            for y in (py as i64 - 3)..=(py as i64 + 3) {
                for x in (px as i64 - 3)..=(px as i64 + 3) {
                    gray.set(x as usize, y as usize, 20.0);
                }
            }
        }
        TrainingPhoto {
            field: Field::of(&gray, 1.0).unwrap(),
            reference: points.to_vec(),
            corners: points[..4].iter().map(|p| (p.0 + off, p.1)).collect(),
        }
    }

    fn layout(dy: f64) -> Vec<(f64, f64)> {
        (0..POINTS.len())
            .map(|i| match i {
                0..=3 => (60.0 + 25.0 * i as f64, 80.0),
                _ => (70.0 + 6.0 * (i % 5) as f64, 100.0 + dy + 6.0 * i as f64),
            })
            .collect()
    }

    #[test]
    fn training_moves_points_towards_their_references() {
        let photos: Vec<_> = (0..6).map(|k| dots(&layout(k as f64 * 2.0), 2.0)).collect();
        let cfg = TrainConfig {
            starts: 4,
            stages: 2,
            ..TrainConfig::default()
        };
        let model = train(&photos, &cfg).unwrap();
        let test = dots(&layout(5.0), 2.0);
        let start = model.start(&test.corners).unwrap();
        let err = |s: &[(f64, f64)]| {
            s.iter()
                .zip(&test.reference)
                .map(|(a, b)| (a.0 - b.0).hypot(a.1 - b.1))
                .sum::<f64>()
        };
        let end = model
            .run(&test.field, start.clone(), &vec![None; POINTS.len()])
            .unwrap();
        assert!(
            err(&end) < 0.7 * err(&start),
            "{} -> {}",
            err(&start),
            err(&end)
        );
    }

    #[test]
    fn a_mirrored_photo_keeps_each_point_on_its_named_side() {
        let p = dots(&layout(0.0), 0.0);
        let m = p.mirrored();
        // The right exocanthion (image left) becomes the left one's mirror image.
        assert_eq!(m.reference[3], (200.0 - p.reference[0].0, p.reference[0].1));
        assert_eq!(m.corners[0], (200.0 - p.corners[3].0, p.corners[3].1));
    }

    #[test]
    fn no_photos_is_refused() {
        assert!(train(&[], &TrainConfig::default()).is_err());
    }
}
