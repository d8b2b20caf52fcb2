//! The paper's vector displacement fit (eqs. 6 to 9): where does a non-feature point go?
//!
//! For a point P0 of the generic model and features Q0,i whose new positions Qi are known,
//! with u = Q0,i - P0 and v = Qi - P, the paper's error is d(u, v) = |u/|u| - v/|v|| / |u|:
//! each feature wants P to see it in the same direction as before, nearer features more
//! strongly. We minimise the sum of squares of the residual vectors
//! r_i = (u/|u| - v/|v|) / |u| (three components each) over P by Levenberg-Marquardt.
//!
//! The problem has only three unknowns, so the normal equations are a fixed 3x3 system
//! solved on the stack: a general LM crate would allocate per vertex, and the fitter runs
//! this once for every vertex and muscle end.

use nalgebra::{Matrix3, Vector3};
use serde::{Deserialize, Serialize};

/// Tunables of the per-point Levenberg-Marquardt solve.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct LmConfig {
    /// Most iterations per point. 50 is far beyond what a good initial guess needs (3 to 10).
    pub max_iterations: usize,
    /// Stop when a step moves P by less than this many millimetres (a micron: far below
    /// any photo's resolution).
    pub step_tolerance_mm: f64,
    /// Stop when the gradient's largest component falls below this.
    pub gradient_tolerance: f64,
    /// Initial damping, relative to the diagonal of J^T J (Marquardt's scaling).
    pub initial_lambda: f64,
    /// Features nearer than this to P0 (mm) are skipped: a feature at P0 itself has no
    /// direction, and the paper's 1/|u| weight would be unbounded.
    pub min_feature_distance_mm: f64,
}

impl Default for LmConfig {
    fn default() -> Self {
        Self {
            max_iterations: 50,
            step_tolerance_mm: 1e-3,
            gradient_tolerance: 1e-12,
            initial_lambda: 1e-3,
            min_feature_distance_mm: 1e-6,
        }
    }
}

/// Why a solve stopped.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Termination {
    /// The last step was below the step tolerance.
    SmallStep,
    /// The gradient vanished.
    SmallGradient,
    /// The iteration limit was reached.
    MaxIterations,
    /// Damping grew without finding a better point: P is at a (numerical) minimum.
    NoImprovement,
    /// No usable features; P stays at the initial guess.
    NoFeatures,
    /// Not refined: the configuration keeps the initial guess.
    NotRefined,
}

/// The outcome of one point's solve.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Solved {
    /// The fitted position.
    pub position: Vector3<f64>,
    /// Sum of squared residuals at the end.
    pub cost: f64,
    /// Iterations taken.
    pub iterations: usize,
    /// Why it stopped.
    pub termination: Termination,
}

/// One feature: its generic position and its new position.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Feature {
    /// Q0, on the generic model.
    pub generic: Vector3<f64>,
    /// Q, on the new face.
    pub fitted: Vector3<f64>,
}

/// The fixed part of feature i's residual for point P0: u/|u|^2 and 1/|u|.
#[derive(Clone, Copy, Debug)]
struct Term {
    fitted: Vector3<f64>,
    u_hat_over_len: Vector3<f64>,
    inv_len: f64,
}

fn terms(p0: &Vector3<f64>, features: &[Feature], cfg: &LmConfig) -> Vec<Term> {
    features
        .iter()
        .filter_map(|f| {
            let u = f.generic - p0;
            let len = u.norm();
            (len > cfg.min_feature_distance_mm).then(|| Term {
                fitted: f.fitted,
                u_hat_over_len: u / (len * len),
                inv_len: 1.0 / len,
            })
        })
        .collect()
}

/// Residual of one term at P: (u/|u| - v/|v|)/|u|, and its Jacobian with respect to P,
/// (I - v^ v^T) / (|v| |u|). `None` when P sits on the feature (v = 0).
fn residual_and_jacobian(t: &Term, p: &Vector3<f64>) -> Option<(Vector3<f64>, Matrix3<f64>)> {
    let v = t.fitted - p;
    let len = v.norm();
    if len <= 0.0 {
        return None;
    }
    let v_hat = v / len;
    let r = t.u_hat_over_len - v_hat * t.inv_len;
    let j = (Matrix3::identity() - v_hat * v_hat.transpose()) * (t.inv_len / len);
    Some((r, j))
}

fn cost(terms: &[Term], p: &Vector3<f64>) -> f64 {
    terms
        .iter()
        .map(|t| {
            let v = t.fitted - p;
            let len = v.norm();
            if len <= 0.0 {
                // On the feature: the direction is undefined; count the worst case so LM
                // steps away from it rather than onto it.
                4.0 * t.inv_len * t.inv_len
            } else {
                (t.u_hat_over_len - v * (t.inv_len / len)).norm_squared()
            }
        })
        .sum()
}

/// The residual vector stacked over all features, for tests and diagnostics.
pub fn residuals(p0: &Vector3<f64>, p: &Vector3<f64>, features: &[Feature]) -> Vec<f64> {
    terms(p0, features, &LmConfig::default())
        .iter()
        .flat_map(|t| {
            let v = t.fitted - p;
            let r = t.u_hat_over_len - v * (t.inv_len / v.norm());
            [r.x, r.y, r.z]
        })
        .collect()
}

/// The analytic Jacobian stacked over all features (3 rows per feature), for tests.
pub fn jacobian(p0: &Vector3<f64>, p: &Vector3<f64>, features: &[Feature]) -> Vec<[f64; 3]> {
    terms(p0, features, &LmConfig::default())
        .iter()
        .filter_map(|t| residual_and_jacobian(t, p))
        .flat_map(|(_, j)| (0..3).map(move |r| [j[(r, 0)], j[(r, 1)], j[(r, 2)]]))
        .collect()
}

/// Damping this large means the step is ~1e-10 of the gradient step: nothing left to gain.
const MAX_LAMBDA: f64 = 1e12;

/// Finds the new position of the point `p0` from the features by minimising the paper's
/// summed vector displacement, starting from `initial`.
pub fn solve_point(
    p0: &Vector3<f64>,
    initial: &Vector3<f64>,
    features: &[Feature],
    cfg: &LmConfig,
) -> Solved {
    let terms = terms(p0, features, cfg);
    let mut p = *initial;
    if terms.is_empty() {
        return solved(p, 0.0, 0, Termination::NoFeatures);
    }
    let mut current = cost(&terms, &p);
    let mut lambda = cfg.initial_lambda;
    for iteration in 0..cfg.max_iterations {
        let (jtj, jtr) = normal_equations(&terms, &p);
        if jtr.amax() < cfg.gradient_tolerance {
            return solved(p, current, iteration, Termination::SmallGradient);
        }
        match damped_step(&terms, &jtj, &jtr, &mut p, &mut current, &mut lambda) {
            Search::Moved(norm) if norm < cfg.step_tolerance_mm => {
                return solved(p, current, iteration + 1, Termination::SmallStep);
            }
            Search::Moved(_) => {}
            Search::Singular => {
                return solved(p, current, iteration, Termination::NoImprovement);
            }
            Search::Stuck => {
                return solved(p, current, iteration + 1, Termination::NoImprovement);
            }
        }
    }
    solved(p, current, cfg.max_iterations, Termination::MaxIterations)
}

fn solved(
    position: Vector3<f64>,
    cost: f64,
    iterations: usize,
    termination: Termination,
) -> Solved {
    Solved {
        position,
        cost,
        iterations,
        termination,
    }
}

/// Gauss-Newton's JᵀJ and Jᵀr at `p`, summed over the terms in order.
fn normal_equations(terms: &[Term], p: &Vector3<f64>) -> (Matrix3<f64>, Vector3<f64>) {
    let mut jtj = Matrix3::zeros();
    let mut jtr = Vector3::zeros();
    for t in terms {
        if let Some((r, j)) = residual_and_jacobian(t, p) {
            jtj += j.transpose() * j;
            jtr += j.transpose() * r;
        }
    }
    (jtj, jtr)
}

/// How one iteration's search for a damping that lowers the cost ended.
enum Search {
    /// The point moved by a step of this length (mm).
    Moved(f64),
    /// The damped system had no finite solution up to [`MAX_LAMBDA`].
    Singular,
    /// No damping up to [`MAX_LAMBDA`] lowered the cost.
    Stuck,
}

/// Raises the damping tenfold until a step lowers the cost, then takes it (`p`, `current`)
/// and lowers the damping tenfold for the next iteration.
fn damped_step(
    terms: &[Term],
    jtj: &Matrix3<f64>,
    jtr: &Vector3<f64>,
    p: &mut Vector3<f64>,
    current: &mut f64,
    lambda: &mut f64,
) -> Search {
    loop {
        let mut damped = *jtj;
        for k in 0..3 {
            damped[(k, k)] += *lambda * jtj[(k, k)].max(f64::EPSILON);
        }
        let step = damped.lu().solve(&(-jtr));
        let Some(step) = step.filter(|s| s.iter().all(|c| c.is_finite())) else {
            *lambda *= 10.0;
            if *lambda > MAX_LAMBDA {
                return Search::Singular;
            }
            continue;
        };
        let candidate = *p + step;
        let c = cost(terms, &candidate);
        if c < *current {
            *p = candidate;
            *current = c;
            *lambda = (*lambda * 0.1).max(1e-12);
            return Search::Moved(step.norm());
        }
        *lambda *= 10.0;
        if *lambda > MAX_LAMBDA {
            return Search::Stuck;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn features(transform: impl Fn(Vector3<f64>) -> Vector3<f64>) -> Vec<Feature> {
        let generic = [
            Vector3::new(0.0, 0.0, 100.0),
            Vector3::new(40.0, 30.0, 60.0),
            Vector3::new(-40.0, 30.0, 60.0),
            Vector3::new(30.0, -60.0, 70.0),
            Vector3::new(-30.0, -60.0, 70.0),
            Vector3::new(0.0, 60.0, 80.0),
        ];
        generic
            .iter()
            .map(|g| Feature {
                generic: *g,
                fitted: transform(*g),
            })
            .collect()
    }

    #[test]
    fn the_analytic_jacobian_matches_central_differences() {
        let f = features(|g| g * 1.07 + Vector3::new(2.0, -1.0, 3.0));
        let p0 = Vector3::new(10.0, 5.0, 80.0);
        let p = Vector3::new(12.0, 4.0, 83.0);
        let analytic = jacobian(&p0, &p, &f);
        let h = 1e-6;
        for col in 0..3 {
            let mut plus = p;
            let mut minus = p;
            plus[col] += h;
            minus[col] -= h;
            let rp = residuals(&p0, &plus, &f);
            let rm = residuals(&p0, &minus, &f);
            for row in 0..rp.len() {
                let numeric = (rp[row] - rm[row]) / (2.0 * h);
                let a = analytic[row][col];
                assert!(
                    (numeric - a).abs() <= 1e-7 * (1.0 + a.abs()),
                    "row {row} col {col}: analytic {a} numeric {numeric}"
                );
            }
        }
    }

    #[test]
    fn a_translated_and_scaled_face_moves_the_point_the_same_way() {
        // Directions are preserved exactly by similarity transforms, so the minimum has zero
        // cost at the transformed point.
        let t = |g: Vector3<f64>| g * 1.1 + Vector3::new(3.0, -2.0, 5.0);
        let f = features(t);
        let p0 = Vector3::new(8.0, -10.0, 85.0);
        let solved = solve_point(&p0, &p0, &f, &LmConfig::default());
        assert!((solved.position - t(p0)).norm() < 1e-3, "{:?}", solved);
        assert!(solved.cost < 1e-12);
    }

    #[test]
    fn no_features_leaves_the_initial_guess_and_says_so() {
        let p0 = Vector3::new(1.0, 2.0, 3.0);
        let solved = solve_point(&p0, &p0, &[], &LmConfig::default());
        assert_eq!(solved.position, p0);
        assert_eq!(solved.termination, Termination::NoFeatures);
    }

    #[test]
    fn a_solve_never_increases_the_cost_of_its_initial_guess() {
        let f = features(|g| Vector3::new(g.x * 1.2, g.y * 0.9, g.z + 0.1 * g.x));
        let p0 = Vector3::new(-15.0, 20.0, 75.0);
        let start = p0 + Vector3::new(1.0, 1.0, 1.0);
        let solved = solve_point(&p0, &start, &f, &LmConfig::default());
        let terms = terms(&p0, &f, &LmConfig::default());
        assert!(solved.cost <= cost(&terms, &start));
    }
}
