//! Phase-based localization: a hologram over the workspace, then local refinement.
//!
//! A read `k` on carrier `f_k` reports `φ_k = 4π f_k d_k / c + θ_c + noise (mod 2π)` with
//! `d_k` the antenna-to-tag distance and `θ_c` an unknown offset of the tag on channel `c`.
//! For a candidate position `x`, let `ψ_k(x) = φ_k − 4π f_k ‖x − a_k‖ / c`. The hologram
//!
//! `H(x) = Σ_c |Σ_{k∈c} exp(i ψ_k(x))|²  /  Σ_c n_c²`
//!
//! is 1 at the true position without noise. Expanding the square gives
//! `Σ_{k,l∈c} cos(ψ_k − ψ_l)`: only phase *differences* within a channel enter, so the offset
//! `θ_c` cancels, and wrapping does not matter because only `exp(iψ)` is used. Channels with a
//! single read carry no difference and are ignored; all channels add up (multiple
//! frequencies).
//!
//! 1. `H` is evaluated on a coarse grid over the workspace box (cell centres, step
//!    [`PhaseParams::coarse_step_m`]); the strongest well-separated peaks are kept.
//! 2. Each peak is refined by Levenberg-Marquardt on the wrapped residuals
//!    `r_k = wrap(ψ_k − θ̂_c)`, where `θ̂_c = arg Σ_{k∈c} exp(iψ_k)` is the offset that best
//!    fits at `x` (variable projection: the Jacobian rows are centred per channel).
//! 3. Among equally good minima the one inside the workspace and below the antennas wins;
//!    then the residual and workspace checks.

use super::lm::{self, minimize};
use super::{
    Candidate, LocalizeError, LocalizeParams, Method, RobustLoss, Solution, choose_candidate,
    covariance, degenerate, geometry::AntennaGeometry, in_workspace,
};
use crate::geometry::PointWorld;
use crate::grid::GridSpec;
use crate::rf::model::SPEED_OF_LIGHT;
use crate::rf::reads::{Measurement, RfidRead};
use nalgebra::Vector3;
use std::collections::BTreeMap;
use std::f64::consts::{PI, TAU};

/// Settings of the phase path. Every default is stated on its field.
#[derive(Debug, Clone, PartialEq)]
pub struct PhaseParams {
    /// Step of the coarse hologram grid, metres; smaller than the hologram's main lobe
    /// (about a quarter wavelength across, ~8 cm at 915 MHz). Default 0.04.
    pub coarse_step_m: f64,
    /// How many coarse peaks are refined. Default 4.
    pub candidates: usize,
    /// Loss of the refinement, on radians. Default Huber with scale 0.3 rad (3σ).
    pub loss: RobustLoss,
    /// Fewest usable phase differences (reads minus one per channel, over channels with at
    /// least two reads) to attempt a fit. Default 8.
    pub min_differences: usize,
    /// Largest RMS wrapped residual for a reported position, radians. Default 0.5.
    pub max_residual_rms_rad: f64,
    /// Levenberg-Marquardt iterations per refinement. Default 50.
    pub max_iterations: usize,
}

impl Default for PhaseParams {
    fn default() -> Self {
        Self {
            coarse_step_m: 0.04,
            candidates: 4,
            loss: RobustLoss::Huber { scale: 0.3 },
            min_differences: 8,
            max_residual_rms_rad: 0.5,
            max_iterations: 50,
        }
    }
}

/// Reads of one tag grouped by channel, as flat arrays (channel `c` owns
/// `starts[c]..starts[c + 1]`).
#[derive(Debug, Clone)]
pub struct PhaseSet {
    antennas: Vec<Vector3<f64>>,
    /// `4π f / c` per read, rad/m.
    wavenumber: Vec<f64>,
    phase: Vec<f64>,
    starts: Vec<usize>,
}

impl PhaseSet {
    /// Groups the usable phase reads of one tag (finite values, positive frequency) by
    /// carrier (rounded to 1 Hz); channels with one read are left out. Also returns how many
    /// reads were dropped as invalid.
    pub fn new(reads: &[RfidRead]) -> (Self, usize) {
        let mut by_channel: BTreeMap<i64, Vec<(Vector3<f64>, f64, f64)>> = BTreeMap::new();
        let mut dropped = 0;
        for r in reads {
            if let Measurement::Phase {
                phase_rad,
                frequency_hz,
            } = r.measurement
            {
                let a = r.antenna_world.coords;
                let ok = phase_rad.is_finite()
                    && frequency_hz.is_finite()
                    && frequency_hz > 0.0
                    && frequency_hz < 1e15
                    && a.iter().all(|x| x.is_finite());
                if ok {
                    let key = frequency_hz.round() as i64;
                    let k = 4.0 * PI * frequency_hz / SPEED_OF_LIGHT;
                    by_channel
                        .entry(key)
                        .or_default()
                        .push((a, k, phase_rad.rem_euclid(TAU)));
                } else {
                    dropped += 1;
                }
            }
        }
        let mut set = Self {
            antennas: Vec::new(),
            wavenumber: Vec::new(),
            phase: Vec::new(),
            starts: vec![0],
        };
        for (_, list) in by_channel {
            if list.len() < 2 {
                continue;
            }
            for (a, k, p) in list {
                set.antennas.push(a);
                set.wavenumber.push(k);
                set.phase.push(p);
            }
            set.starts.push(set.antennas.len());
        }
        (set, dropped)
    }

    /// Number of reads kept.
    pub fn len(&self) -> usize {
        self.antennas.len()
    }

    /// Whether no channel has two reads.
    pub fn is_empty(&self) -> bool {
        self.antennas.is_empty()
    }

    /// Number of channels kept.
    pub fn channels(&self) -> usize {
        self.starts.len() - 1
    }

    /// The normalized hologram `H(x)` in `[0, 1]` at a world point (metres).
    pub fn hologram(&self, x: &Vector3<f64>) -> f64 {
        let mut total = 0.0;
        let mut norm = 0.0;
        for c in 0..self.channels() {
            let (s, e) = (self.starts[c], self.starts[c + 1]);
            let (mut re, mut im) = (0.0, 0.0);
            for k in s..e {
                let d = (x - self.antennas[k]).norm();
                let (sn, cs) = (self.phase[k] - self.wavenumber[k] * d).sin_cos();
                re += cs;
                im += sn;
            }
            total += re * re + im * im;
            norm += ((e - s) * (e - s)) as f64;
        }
        if norm > 0.0 { total / norm } else { 0.0 }
    }

    /// Wrapped residuals `wrap(ψ_k − θ̂_c)` (radians) and their channel-centred gradients.
    fn residuals(&self, x: &Vector3<f64>, r: &mut Vec<f64>, j: &mut Vec<Vector3<f64>>) {
        r.clear();
        j.clear();
        for c in 0..self.channels() {
            let (s, e) = (self.starts[c], self.starts[c + 1]);
            let (mut re, mut im) = (0.0, 0.0);
            let mut mean_grad = Vector3::zeros();
            for k in s..e {
                let diff = x - self.antennas[k];
                let d = diff.norm();
                let psi = self.phase[k] - self.wavenumber[k] * d;
                let (sn, cs) = psi.sin_cos();
                re += cs;
                im += sn;
                r.push(psi);
                let g = if d > 1e-12 {
                    -self.wavenumber[k] * diff / d
                } else {
                    Vector3::zeros()
                };
                j.push(g);
                mean_grad += g;
            }
            let theta = im.atan2(re);
            mean_grad /= (e - s) as f64;
            for k in s..e {
                r[k] = (r[k] - theta + PI).rem_euclid(TAU) - PI;
                j[k] -= mean_grad;
            }
        }
    }

    fn mean_wavelength(&self) -> f64 {
        let mean_k = self.wavenumber.iter().sum::<f64>() / self.wavenumber.len().max(1) as f64;
        if mean_k > 0.0 {
            4.0 * PI / mean_k
        } else {
            f64::NAN
        }
    }
}

/// The coarse grid's peaks: positions of the `n` largest hologram values at least
/// `min_separation` apart, strongest first.
fn coarse_peaks(set: &PhaseSet, ws: &GridSpec, step: f64, n: usize) -> Vec<(Vector3<f64>, f64)> {
    let (lo, hi) = (ws.min(), ws.max());
    let counts: Vec<usize> = (0..3)
        .map(|k| (((hi[k] - lo[k]) / step).ceil() as usize).clamp(1, 400))
        .collect();
    let mut values = Vec::with_capacity(counts[0] * counts[1] * counts[2]);
    for ix in 0..counts[0] {
        for iy in 0..counts[1] {
            for iz in 0..counts[2] {
                let idx = [ix, iy, iz];
                let x = Vector3::from_fn(|k, _| {
                    lo[k] + (idx[k] as f64 + 0.5) * (hi[k] - lo[k]) / counts[k] as f64
                });
                values.push((x, set.hologram(&x)));
            }
        }
    }
    values.sort_by(|a, b| b.1.total_cmp(&a.1));
    let min_separation = 1.5 * step;
    let mut peaks: Vec<(Vector3<f64>, f64)> = Vec::new();
    for (x, v) in values {
        if peaks.len() >= n {
            break;
        }
        if peaks.iter().all(|(p, _)| (p - x).norm() >= min_separation) {
            peaks.push((x, v));
        }
    }
    peaks
}

/// Localizes one tag from its phase reads (other reads are ignored).
pub fn solve(
    reads: &[RfidRead],
    workspace: &GridSpec,
    params: &LocalizeParams,
) -> Result<Solution, LocalizeError> {
    let pp = &params.phase;
    let (set, dropped) = PhaseSet::new(reads);
    let differences = set.len() - set.channels();
    let needed = pp.min_differences.max(4);
    if set.is_empty() || differences < needed {
        return Err(LocalizeError::TooFewReads {
            what: "phase differences (reads beyond the first on each channel)",
            usable: differences,
            needed,
            dropped,
        });
    }
    let points: Vec<PointWorld> = set.antennas.iter().map(|a| PointWorld::from(*a)).collect();
    let g = AntennaGeometry::of(&points).expect("finite, non-empty antenna list");
    if let Some(e) = degenerate(&g, params.min_spread_m) {
        return Err(e);
    }

    let peaks = coarse_peaks(&set, workspace, pp.coarse_step_m, pp.candidates.max(1));
    let mut eval =
        |x: &Vector3<f64>, r: &mut Vec<f64>, j: &mut Vec<Vector3<f64>>| set.residuals(x, r, j);
    let candidates: Vec<Candidate> = peaks
        .iter()
        .map(|(x0, _)| {
            let out = minimize(*x0, &pp.loss, pp.max_iterations, 1e-9, &mut eval);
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
    let p = chosen.position.coords;
    if !in_workspace(workspace, &chosen.position, params.workspace_margin_m) {
        return Err(LocalizeError::OutsideWorkspace {
            position: [p.x, p.y, p.z],
            margin_m: params.workspace_margin_m,
        });
    }

    let (mut r, mut j) = (Vec::new(), Vec::new());
    set.residuals(&p, &mut r, &mut j);
    let rms_rad = (r.iter().map(|x| x * x).sum::<f64>() / r.len() as f64).sqrt();
    if rms_rad.is_nan() || rms_rad > pp.max_residual_rms_rad {
        return Err(LocalizeError::ResidualTooLarge {
            rms: rms_rad,
            limit: pp.max_residual_rms_rad,
            unit: "rad",
        });
    }
    let (h, _) = lm::normal_equations(&pp.loss, &r, &j);
    let weighted: f64 = r.iter().map(|x| pp.loss.weight(*x) * x * x).sum();
    let dof = (differences as f64 - 3.0).max(1.0);
    // Residual variance, floored at (0.01 rad)² so that noiseless reads still report a
    // positive definite covariance.
    let s2 = (weighted / dof).max(1e-4);
    let cov = covariance(&h, s2)?;
    Ok(Solution {
        position: chosen.position,
        covariance: cov,
        reads_used: set.len(),
        residual_rms_m: rms_rad * set.mean_wavelength() / (4.0 * PI),
        method: Method::Phase,
    })
}
