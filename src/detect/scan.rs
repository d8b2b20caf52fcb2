//! One-dimensional searches along a ray, the common tool of the front detectors: "where,
//! between here and there, does this measurement change most sharply" (an edge: lid margin,
//! brow edge, skin boundary) or "where is it lowest" (a dark line: the lips' meeting line).
//! Each returns the best position and a strength, and is pulled gently towards the shape
//! prior's expectation so that a stronger but implausible edge far away (hair, a collar)
//! loses to the right one near where anatomy puts it.

use crate::geometry::PixelPoint;

/// A ray: start point and unit direction, in working pixels.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Ray {
    /// Where t = 0 is.
    pub origin: PixelPoint,
    /// Unit direction.
    pub dir: (f64, f64),
}

impl Ray {
    /// A ray from `origin` along (dx, dy), normalised (a zero direction points right).
    pub fn new(origin: PixelPoint, dx: f64, dy: f64) -> Self {
        let n = dx.hypot(dy);
        let dir = if n > 0.0 {
            (dx / n, dy / n)
        } else {
            (1.0, 0.0)
        };
        Self { origin, dir }
    }

    /// The point at distance `t`.
    pub fn at(&self, t: f64) -> PixelPoint {
        PixelPoint::new(
            self.origin.x + t * self.dir.0,
            self.origin.y + t * self.dir.1,
        )
    }
}

/// What a search found.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Hit {
    /// Distance along the ray.
    pub t: f64,
    /// The point.
    pub point: PixelPoint,
    /// The size of the change (edge) or the depth below the surroundings (line), in the
    /// measurement's units; always >= 0.
    pub strength: f64,
}

/// The search range and the prior's pull.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Range {
    /// Nearest t searched.
    pub t_min: f64,
    /// Farthest t searched.
    pub t_max: f64,
    /// Where the prior expects the answer.
    pub t_prior: f64,
    /// Standard deviation of the prior's pull, in the same units; the score is the
    /// strength times a Gaussian of (t - t_prior) with this width.
    pub spread: f64,
}

/// Number of samples per search: enough for sub-pixel steps on an 800-px working image's
/// facial features, few enough to be negligible in time.
const SAMPLES: usize = 96;

fn samples(ray: &Ray, r: &Range, f: &impl Fn(PixelPoint) -> f64) -> Vec<(f64, f64)> {
    (0..SAMPLES)
        .map(|i| {
            let t = r.t_min + (r.t_max - r.t_min) * i as f64 / (SAMPLES - 1) as f64;
            (t, f(ray.at(t)))
        })
        .collect()
}

fn pull(r: &Range, t: f64) -> f64 {
    if r.spread > 0.0 {
        (-0.5 * ((t - r.t_prior) / r.spread).powi(2)).exp()
    } else {
        1.0
    }
}

/// The strongest fall of `f` along the ray (high before, low after), measured over a step
/// of `half` either side.
pub fn strongest_fall(
    ray: &Ray,
    r: &Range,
    half: f64,
    f: impl Fn(PixelPoint) -> f64,
) -> Option<Hit> {
    let s = samples(ray, r, &|p| f(p));
    let mut best: Option<(f64, Hit)> = None;
    for &(t, _) in &s {
        let before = f(ray.at(t - half));
        let after = f(ray.at(t + half));
        let strength = before - after;
        if strength <= 0.0 {
            continue;
        }
        let score = strength * pull(r, t);
        if best.is_none_or(|(b, _)| score > b) {
            best = Some((
                score,
                Hit {
                    t,
                    point: ray.at(t),
                    strength,
                },
            ));
        }
    }
    best.map(|(_, h)| h)
}

/// The lowest point of `f` along the ray; strength is how far below the mean of the two
/// ends of the range it lies.
pub fn lowest(ray: &Ray, r: &Range, f: impl Fn(PixelPoint) -> f64) -> Option<Hit> {
    let s = samples(ray, r, &|p| f(p));
    let (first, last) = (s.first()?.1, s.last()?.1);
    let base = 0.5 * (first + last);
    let mut best: Option<(f64, Hit)> = None;
    for &(t, v) in &s {
        let strength = (base - v).max(0.0);
        let score = strength * pull(r, t);
        if best.is_none_or(|(b, _)| score > b) {
            best = Some((
                score,
                Hit {
                    t,
                    point: ray.at(t),
                    strength,
                },
            ));
        }
    }
    best.map(|(_, h)| h)
}

/// Confidence of a measurement: `strength / (strength + half)` (0.5 at `half`), times a
/// Gaussian of its distance from the prior in units of `tolerance`.
pub fn confidence(strength: f64, half: f64, deviation: f64, tolerance: f64) -> f64 {
    let s = if strength > 0.0 {
        strength / (strength + half)
    } else {
        0.0
    };
    let p = if tolerance > 0.0 {
        (-0.5 * (deviation / tolerance).powi(2)).exp()
    } else {
        1.0
    };
    (s * p).clamp(0.0, 1.0)
}

/// A searched point and its confidence: the hit, scored by [`confidence`] against where
/// the prior put it (`target`), or `target` itself at `prior_confidence` when the search
/// found nothing.
pub fn hit_or_prior(
    hit: Option<Hit>,
    target: PixelPoint,
    half: f64,
    tolerance: f64,
    prior_confidence: f64,
) -> (PixelPoint, f64) {
    match hit {
        Some(h) => {
            let conf = confidence(h.strength, half, h.point.distance(target), tolerance);
            (h.point, conf)
        }
        None => (target, prior_confidence),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn step_at(x0: f64) -> impl Fn(PixelPoint) -> f64 {
        move |p: PixelPoint| if p.x < x0 { 100.0 } else { 20.0 }
    }

    #[test]
    fn the_strongest_fall_is_found_at_a_step_edge() {
        let ray = Ray::new(PixelPoint::new(0.0, 5.0), 1.0, 0.0);
        let r = Range {
            t_min: 0.0,
            t_max: 50.0,
            t_prior: 25.0,
            spread: 0.0,
        };
        let h = strongest_fall(&ray, &r, 1.0, step_at(30.0)).unwrap();
        assert!((h.t - 30.0).abs() < 1.1, "{h:?}");
        assert!((h.strength - 80.0).abs() < 1e-9);
    }

    #[test]
    fn a_flat_profile_has_no_edge() {
        let ray = Ray::new(PixelPoint::new(0.0, 0.0), 0.0, 1.0);
        let r = Range {
            t_min: 0.0,
            t_max: 10.0,
            t_prior: 5.0,
            spread: 2.0,
        };
        assert!(strongest_fall(&ray, &r, 1.0, |_| 3.0).is_none());
    }

    #[test]
    fn the_lowest_point_of_a_dip_is_found() {
        let ray = Ray::new(PixelPoint::new(0.0, 0.0), 0.0, 1.0);
        let r = Range {
            t_min: 0.0,
            t_max: 40.0,
            t_prior: 20.0,
            spread: 0.0,
        };
        let h = lowest(&ray, &r, |p| (p.y - 12.0).abs()).unwrap();
        assert!((h.t - 12.0).abs() < 0.5, "{h:?}");
    }

    #[test]
    fn confidence_falls_with_distance_from_the_prior() {
        assert!(confidence(10.0, 10.0, 0.0, 1.0) > confidence(10.0, 10.0, 2.0, 1.0));
        assert!((confidence(10.0, 10.0, 0.0, 1.0) - 0.5).abs() < 1e-12);
    }

    #[test]
    fn a_hit_is_scored_against_the_prior_and_a_miss_keeps_the_prior() {
        let target = PixelPoint::new(10.0, 10.0);
        let point = PixelPoint::new(12.0, 10.0);
        let hit = Hit {
            t: 2.0,
            point,
            strength: 10.0,
        };
        let (p, c) = hit_or_prior(Some(hit), target, 10.0, 1.0, 0.2);
        assert_eq!(p, point);
        assert_eq!(c, confidence(10.0, 10.0, 2.0, 1.0));
        assert_eq!(hit_or_prior(None, target, 10.0, 1.0, 0.2), (target, 0.2));
    }
}
