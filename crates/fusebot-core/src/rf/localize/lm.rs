//! A small Levenberg-Marquardt minimizer over a 3D position with a robust loss (IRLS): the
//! solver both localizers share.

use super::loss::RobustLoss;
use nalgebra::{Matrix3, Vector3};

/// Fills the residuals and their gradients (one row per residual) at a position.
pub(crate) type Evaluate<'a> = dyn FnMut(&Vector3<f64>, &mut Vec<f64>, &mut Vec<Vector3<f64>>) + 'a;

/// Where the minimizer stopped.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct LmOutcome {
    /// The position, in the caller's frame and unit.
    pub x: Vector3<f64>,
    /// The robust cost `Σ ρ(r_i)` there.
    pub cost: f64,
    /// Iterations taken.
    pub iterations: usize,
}

/// The robust cost of a residual vector (infinite if any residual is not finite).
pub(crate) fn robust_cost(loss: &RobustLoss, r: &[f64]) -> f64 {
    let c: f64 = r.iter().map(|&ri| loss.cost(ri)).sum();
    if c.is_finite() { c } else { f64::INFINITY }
}

/// The weighted normal matrix `Σ w_i J_i J_iᵀ` and gradient `Σ w_i J_i r_i`.
pub(crate) fn normal_equations(
    loss: &RobustLoss,
    r: &[f64],
    j: &[Vector3<f64>],
) -> (Matrix3<f64>, Vector3<f64>) {
    let mut h = Matrix3::zeros();
    let mut g = Vector3::zeros();
    for (ri, ji) in r.iter().zip(j) {
        let w = loss.weight(*ri);
        h += w * ji * ji.transpose();
        g += w * ji * *ri;
    }
    (h, g)
}

/// Minimizes `Σ ρ(r_i(x))` from `x0`. `step_tol` ends the search when a step is shorter
/// (caller's unit). Never panics: non-finite evaluations are rejected steps.
pub(crate) fn minimize(
    x0: Vector3<f64>,
    loss: &RobustLoss,
    max_iterations: usize,
    step_tol: f64,
    eval: &mut Evaluate<'_>,
) -> LmOutcome {
    let (mut r, mut j) = (Vec::new(), Vec::new());
    let (mut r_new, mut j_new) = (Vec::new(), Vec::new());
    let mut x = x0;
    eval(&x, &mut r, &mut j);
    let mut cost = robust_cost(loss, &r);
    let mut lambda = 1e-3;
    let mut iterations = 0;
    while iterations < max_iterations && cost.is_finite() {
        iterations += 1;
        let (h, g) = normal_equations(loss, &r, &j);
        let mut damped = h;
        for k in 0..3 {
            damped[(k, k)] += lambda * h[(k, k)] + lambda * 1e-9;
        }
        let Some(chol) = damped.cholesky() else {
            lambda *= 10.0;
            if lambda > 1e12 {
                break;
            }
            continue;
        };
        let delta = -chol.solve(&g);
        if !delta.iter().all(|d| d.is_finite()) {
            break;
        }
        let candidate = x + delta;
        eval(&candidate, &mut r_new, &mut j_new);
        let cost_new = robust_cost(loss, &r_new);
        if cost_new < cost {
            let gain = cost - cost_new;
            x = candidate;
            cost = cost_new;
            std::mem::swap(&mut r, &mut r_new);
            std::mem::swap(&mut j, &mut j_new);
            lambda = (lambda / 3.0).max(1e-12);
            if delta.norm() < step_tol || gain <= 1e-15 * (1.0 + cost) {
                break;
            }
        } else {
            lambda *= 4.0;
            if lambda > 1e12 || delta.norm() < step_tol * 1e-3 {
                break;
            }
        }
    }
    LmOutcome {
        x,
        cost,
        iterations,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn finds_the_minimum_of_a_quadratic_bowl() {
        let target = Vector3::new(0.3, -0.2, 0.1);
        let mut eval = |x: &Vector3<f64>, r: &mut Vec<f64>, j: &mut Vec<Vector3<f64>>| {
            r.clear();
            j.clear();
            for k in 0..3 {
                r.push(x[k] - target[k]);
                j.push(Vector3::ith(k, 1.0));
            }
        };
        let out = minimize(Vector3::zeros(), &RobustLoss::Squared, 50, 1e-12, &mut eval);
        assert!((out.x - target).norm() < 1e-9, "{:?}", out);
    }

    #[test]
    fn non_finite_residuals_do_not_panic() {
        let mut eval = |_: &Vector3<f64>, r: &mut Vec<f64>, j: &mut Vec<Vector3<f64>>| {
            r.clear();
            j.clear();
            r.push(f64::NAN);
            j.push(Vector3::new(f64::NAN, 0.0, 0.0));
        };
        let out = minimize(Vector3::zeros(), &RobustLoss::Squared, 10, 1e-9, &mut eval);
        assert_eq!(out.x, Vector3::zeros());
        assert!(out.cost.is_infinite());
    }
}
