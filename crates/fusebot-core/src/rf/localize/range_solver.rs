//! Range-based localization: robust trilateration of time-of-flight ranges.
//!
//! 1. A linear start in the antennas' principal frame: subtracting the mean of
//!    `‖a_i − p‖² = ρ_i²` leaves equations linear in `p` along the directions the antenna
//!    moved; for a planar scan the height over the plane follows from the mean range, with
//!    both signs (the mirror pair). The mirrored starts and the workspace centre are tried
//!    too.
//! 2. Levenberg-Marquardt with a robust loss (Cauchy by default) from every start; among
//!    equally good minima the one inside the workspace and below the antennas wins.
//! 3. Outlier rejection: reads with `|r| > k · max(σ̂, σ)` (σ̂ the MAD scale of the residuals)
//!    are dropped and the inliers refit with a Huber loss, until the inlier set is stable.
//! 4. Covariance `s² (Jᵀ W J)⁻¹` with `s²` the weighted residual variance, RMS residual of the
//!    inliers, and the honest-failure checks.
//!
//! Residuals are `r_i = ‖p − a_i‖ − ρ_i`, metres; NLOS reads (too long) give negative ones.

use super::lm::{self, minimize};
use super::{
    Candidate, LocalizeError, LocalizeParams, Method, RobustLoss, Solution, choose_candidate,
    covariance, degenerate, geometry::AntennaGeometry, geometry::Shape, in_workspace,
};
use crate::geometry::PointWorld;
use crate::grid::GridSpec;
use crate::rf::reads::{Measurement, RfidRead};
use nalgebra::{Matrix3, Vector3};

/// Settings of the range path. Every default is stated on its field.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RangeParams {
    /// Loss of the first, outlier-laden fit. Default Cauchy with scale 0.03 m (2σ).
    pub loss: RobustLoss,
    /// Expected standard deviation of line-of-sight ranges, metres; the floor of the robust
    /// residual scale. Default 0.015 (the reader model's).
    pub sigma_m: f64,
    /// Reads with `|r| > outlier_k · max(σ̂, sigma_m)` are outliers (a multiple of the scale).
    /// Default 3.
    pub outlier_k: f64,
    /// Fewest usable reads to attempt a fit (at least 4 are always required: 3 unknowns plus
    /// one for the residual), reads. Default 5.
    pub min_reads: usize,
    /// Fewest inliers, as a fraction of the usable reads (0–1). Default 0.5.
    pub min_inlier_fraction: f64,
    /// Largest RMS residual of the inliers for a reported position, metres. Default 0.05.
    pub max_residual_rms_m: f64,
    /// Levenberg-Marquardt iterations per fit. Default 100.
    pub max_iterations: usize,
}

impl Default for RangeParams {
    fn default() -> Self {
        Self {
            loss: RobustLoss::Cauchy { scale: 0.03 },
            sigma_m: 0.015,
            outlier_k: 3.0,
            min_reads: 5,
            min_inlier_fraction: 0.5,
            max_residual_rms_m: 0.05,
            max_iterations: 100,
        }
    }
}

/// Residuals `‖p − a_i‖ − ρ_i` and their gradients.
fn residuals(
    antennas: &[Vector3<f64>],
    ranges: &[f64],
    p: &Vector3<f64>,
    r: &mut Vec<f64>,
    j: &mut Vec<Vector3<f64>>,
) {
    r.clear();
    j.clear();
    for (a, rho) in antennas.iter().zip(ranges) {
        let d = p - a;
        let n = d.norm();
        r.push(n - rho);
        j.push(if n > 1e-12 { d / n } else { Vector3::zeros() });
    }
}

/// Linear starts in the antennas' principal frame (see the module docs).
fn linear_starts(
    g: &AntennaGeometry,
    antennas: &[Vector3<f64>],
    ranges: &[f64],
) -> Vec<Vector3<f64>> {
    let c = g.centroid.coords;
    let local: Vec<Vector3<f64>> = antennas
        .iter()
        .map(|a| g.axes.transpose() * (a - c))
        .collect();
    let n = local.len() as f64;
    let mean_r2 = ranges.iter().map(|r| r * r).sum::<f64>() / n;
    let mean_u2 = local.iter().map(|u| u.norm_squared()).sum::<f64>() / n;
    let dims = if g.shape(1e-9) == Shape::Volume { 3 } else { 2 };
    // −2 u_i · q = (ρ_i² − mean ρ²) − (|u_i|² − mean |u|²), least squares over `dims` axes.
    let mut a = Matrix3::zeros();
    let mut b = Vector3::zeros();
    for (u, rho) in local.iter().zip(ranges) {
        let mut row = Vector3::zeros();
        for k in 0..dims {
            row[k] = -2.0 * u[k];
        }
        let rhs = (rho * rho - mean_r2) - (u.norm_squared() - mean_u2);
        a += row * row.transpose();
        b += row * rhs;
    }
    for k in dims..3 {
        a[(k, k)] = 1.0;
    }
    let mut q = a
        .cholesky()
        .map(|ch| ch.solve(&b))
        .unwrap_or_else(Vector3::zeros);
    if dims == 2 {
        let h2 = mean_r2 - mean_u2 - q[0] * q[0] - q[1] * q[1];
        q[2] = h2.max((0.5 * g.spread_m[0]).powi(2)).sqrt();
    }
    let to_world = |q: Vector3<f64>| g.axes * q + c;
    let mirrored = Vector3::new(q[0], q[1], -q[2]);
    [to_world(q), to_world(mirrored)]
        .into_iter()
        .filter(|p| p.iter().all(|x| x.is_finite()))
        .collect()
}

fn median(mut v: Vec<f64>) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(f64::total_cmp);
    let m = v.len() / 2;
    if v.len() % 2 == 1 {
        v[m]
    } else {
        0.5 * (v[m - 1] + v[m])
    }
}

/// Localizes one tag from its range reads (other reads are ignored).
pub fn solve(
    reads: &[RfidRead],
    workspace: &GridSpec,
    params: &LocalizeParams,
) -> Result<Solution, LocalizeError> {
    let rp = &params.range;
    let mut antennas = Vec::new();
    let mut ranges = Vec::new();
    let mut dropped = 0;
    for r in reads {
        if let Measurement::Range { range_m } = r.measurement {
            let a = r.antenna_world.coords;
            if range_m.is_finite() && range_m >= 0.0 && a.iter().all(|x| x.is_finite()) {
                antennas.push(a);
                ranges.push(range_m);
            } else {
                dropped += 1;
            }
        }
    }
    let needed = rp.min_reads.max(4);
    if antennas.len() < needed {
        return Err(LocalizeError::TooFewReads {
            what: "range reads",
            usable: antennas.len(),
            needed,
            dropped,
        });
    }
    let points: Vec<PointWorld> = antennas.iter().map(|a| PointWorld::from(*a)).collect();
    let g = AntennaGeometry::of(&points).expect("finite, non-empty antenna list");
    if let Some(e) = degenerate(&g, params.min_spread_m) {
        return Err(e);
    }

    // Starts: the linear solution and its mirror, the workspace centre and its mirror.
    let (lo, hi) = (workspace.min(), workspace.max());
    let centre = PointWorld::new(
        0.5 * (lo[0] + hi[0]),
        0.5 * (lo[1] + hi[1]),
        0.5 * (lo[2] + hi[2]),
    );
    let mut starts = linear_starts(&g, &antennas, &ranges);
    starts.push(centre.coords);
    starts.push(g.mirror(&centre).coords);

    let all: Vec<usize> = (0..antennas.len()).collect();
    let fit = |idx: &[usize], x0: Vector3<f64>, loss: &RobustLoss| {
        let a: Vec<Vector3<f64>> = idx.iter().map(|&i| antennas[i]).collect();
        let rho: Vec<f64> = idx.iter().map(|&i| ranges[i]).collect();
        let mut eval = |p: &Vector3<f64>, r: &mut Vec<f64>, j: &mut Vec<Vector3<f64>>| {
            residuals(&a, &rho, p, r, j)
        };
        minimize(x0, loss, rp.max_iterations, 1e-10, &mut eval)
    };
    let candidates: Vec<Candidate> = starts
        .iter()
        .map(|s| {
            let out = fit(&all, *s, &rp.loss);
            Candidate {
                position: PointWorld::from(out.x),
                cost: out.cost,
            }
        })
        .collect();
    let chosen = choose_candidate(&candidates, workspace, params.workspace_margin_m, 0.05).ok_or(
        LocalizeError::IllConditioned {
            condition: f64::INFINITY,
        },
    )?;

    // Outlier rejection and refit with Huber on the inliers, until the set is stable.
    let huber = RobustLoss::Huber {
        scale: 1.345 * rp.sigma_m,
    };
    let mut p = chosen.position.coords;
    let mut inliers = all.clone();
    let (mut r, mut j) = (Vec::new(), Vec::new());
    for _ in 0..5 {
        residuals(&antennas, &ranges, &p, &mut r, &mut j);
        let scale = 1.4826 * median(r.iter().map(|x| x.abs()).collect());
        let threshold = rp.outlier_k * scale.max(rp.sigma_m);
        let next: Vec<usize> = all
            .iter()
            .copied()
            .filter(|&i| r[i].abs() <= threshold)
            .collect();
        let needed = needed.max((rp.min_inlier_fraction * antennas.len() as f64).ceil() as usize);
        if next.len() < needed {
            return Err(LocalizeError::TooManyOutliers {
                inliers: next.len(),
                reads: antennas.len(),
                needed,
            });
        }
        let stable = next == inliers;
        inliers = next;
        p = fit(&inliers, p, &huber).x;
        if stable {
            break;
        }
    }
    let position = PointWorld::from(p);
    if !in_workspace(workspace, &position, params.workspace_margin_m) {
        return Err(LocalizeError::OutsideWorkspace {
            position: [p.x, p.y, p.z],
            margin_m: params.workspace_margin_m,
        });
    }

    let a: Vec<Vector3<f64>> = inliers.iter().map(|&i| antennas[i]).collect();
    let rho: Vec<f64> = inliers.iter().map(|&i| ranges[i]).collect();
    residuals(&a, &rho, &p, &mut r, &mut j);
    let n = r.len();
    let rms = (r.iter().map(|x| x * x).sum::<f64>() / n as f64).sqrt();
    if rms.is_nan() || rms > rp.max_residual_rms_m {
        return Err(LocalizeError::ResidualTooLarge {
            rms,
            limit: rp.max_residual_rms_m,
            unit: "m",
        });
    }
    let (h, _) = lm::normal_equations(&huber, &r, &j);
    let weighted: f64 = r.iter().map(|x| huber.weight(*x) * x * x).sum();
    // The residual variance, floored at a tenth of the expected noise so that noiseless reads
    // still report a usable (small, positive definite) covariance.
    let s2 = (weighted / (n - 3) as f64).max((0.1 * rp.sigma_m).powi(2));
    let cov = covariance(&h, s2)?;
    Ok(Solution {
        position,
        covariance: cov,
        reads_used: n,
        residual_rms_m: rms,
        method: Method::Range,
    })
}
