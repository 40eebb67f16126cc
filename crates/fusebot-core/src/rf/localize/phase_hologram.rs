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
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PhaseParams {
    /// Step of the coarse hologram grid, metres; it must be finer than the hologram's main
    /// lobe (4 cm works on the accuracy protocol's geometry at 902–928 MHz). The step grows
    /// when the workspace would need more than [`MAX_COARSE_CELLS`] cells. Default 0.04.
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

/// The most cells the coarse grid may have (about 100 ms of hologram on one core); a larger
/// workspace gets a proportionally coarser grid.
pub const MAX_COARSE_CELLS: usize = 100_000;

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

/// The reads in single precision for the coarse grid: coordinates relative to an origin,
/// wavenumbers and phases in turns.
struct CoarseReads {
    origin: Vector3<f64>,
    ax: Vec<f32>,
    ay: Vec<f32>,
    az: Vec<f32>,
    /// `2 f / c`, turns per metre of antenna-to-tag distance.
    k_turns: Vec<f32>,
    /// `φ / 2π`, turns.
    phase_turns: Vec<f32>,
    starts: Vec<usize>,
    re: Vec<f32>,
    im: Vec<f32>,
}

/// Adding and subtracting 1.5 · 2²³ rounds an `f32` of magnitude below 2²² to the nearest
/// integer with plain arithmetic (which vectorizes, unlike `round`).
const ROUND_MAGIC: f32 = 12_582_912.0;

impl CoarseReads {
    fn new(set: &PhaseSet, origin: Vector3<f64>) -> Self {
        let rel: Vec<Vector3<f64>> = set.antennas.iter().map(|a| a - origin).collect();
        let n = set.len();
        Self {
            origin,
            ax: rel.iter().map(|a| a.x as f32).collect(),
            ay: rel.iter().map(|a| a.y as f32).collect(),
            az: rel.iter().map(|a| a.z as f32).collect(),
            k_turns: set.wavenumber.iter().map(|k| (k / TAU) as f32).collect(),
            phase_turns: set.phase.iter().map(|p| (p / TAU) as f32).collect(),
            starts: set.starts.clone(),
            re: vec![0.0; n],
            im: vec![0.0; n],
        }
    }

    /// [`PhaseSet::hologram`] in single precision with a polynomial sine and cosine (absolute
    /// error below 1e-4 per term): for ranking grid points only.
    fn hologram(&mut self, x: &Vector3<f64>) -> f64 {
        let p = x - self.origin;
        let (px, py, pz) = (p.x as f32, p.y as f32, p.z as f32);
        let reads = self
            .ax
            .iter()
            .zip(&self.ay)
            .zip(&self.az)
            .zip(&self.k_turns)
            .zip(&self.phase_turns);
        for ((re, im), ((((ax, ay), az), k), ph)) in
            self.re.iter_mut().zip(self.im.iter_mut()).zip(reads)
        {
            let (dx, dy, dz) = (px - ax, py - ay, pz - az);
            let d = (dx * dx + dy * dy + dz * dz).sqrt();
            let t = ph - k * d;
            let t = t - ((t + ROUND_MAGIC) - ROUND_MAGIC);
            // Half angle h = π t in [−π/2, π/2]; Taylor polynomials, then double angle.
            let h = std::f32::consts::PI * t;
            let h2 = h * h;
            let sh = h
                * (1.0
                    + h2 * (-1.0 / 6.0
                        + h2 * (1.0 / 120.0 + h2 * (-1.0 / 5040.0 + h2 * (1.0 / 362_880.0)))));
            let ch =
                1.0 + h2 * (-0.5 + h2 * (1.0 / 24.0 + h2 * (-1.0 / 720.0 + h2 * (1.0 / 40_320.0))));
            *re = 1.0 - 2.0 * sh * sh;
            *im = 2.0 * sh * ch;
        }
        let mut total = 0.0f64;
        let mut norm = 0.0f64;
        for w in self.starts.windows(2) {
            let re: f32 = self.re[w[0]..w[1]].iter().sum();
            let im: f32 = self.im[w[0]..w[1]].iter().sum();
            total += f64::from(re * re + im * im);
            norm += ((w[1] - w[0]) * (w[1] - w[0])) as f64;
        }
        if norm > 0.0 { total / norm } else { 0.0 }
    }
}

/// The coarse grid's peaks: positions of the `n` largest hologram values at least
/// 1.5 grid steps apart, strongest first. The grid covers the workspace box with cell
/// centres at most `step` apart.
fn coarse_peaks(set: &PhaseSet, ws: &GridSpec, step: f64, n: usize) -> Vec<(Vector3<f64>, f64)> {
    let (lo, hi) = (ws.min(), ws.max());
    let volume: f64 = (0..3).map(|k| (hi[k] - lo[k]).max(step)).product();
    let step = step.max((volume / MAX_COARSE_CELLS as f64).cbrt());
    let counts: Vec<usize> = (0..3)
        .map(|k| (((hi[k] - lo[k]) / step).ceil() as usize).clamp(1, MAX_COARSE_CELLS))
        .collect();
    let centre = Vector3::from_fn(|k, _| 0.5 * (lo[k] + hi[k]));
    let mut fast = CoarseReads::new(set, centre);
    let mut values = Vec::with_capacity(counts[0] * counts[1] * counts[2]);
    for ix in 0..counts[0] {
        for iy in 0..counts[1] {
            for iz in 0..counts[2] {
                let idx = [ix, iy, iz];
                let x = Vector3::from_fn(|k, _| {
                    lo[k] + (idx[k] as f64 + 0.5) * (hi[k] - lo[k]) / counts[k] as f64
                });
                values.push((x, fast.hologram(&x)));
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::catalog::Epc;
    use crate::rf::accuracy::square_scan;
    use crate::rf::model::ReaderModel;
    use nalgebra::Point3;
    use rand::SeedableRng;

    #[test]
    fn fast_hologram_agrees_with_the_exact_one() {
        let model = ReaderModel::default();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(4);
        let offsets = model.draw_phase_offsets(&mut rng);
        let tag = Point3::new(0.1, -0.05, 0.1);
        let stops = square_scan([0.0, 0.0], 0.4, 0.35, 50);
        let reads = model.phase_reads(&Epc("P".into()), &tag, &stops, 8, &offsets, 0.1, &mut rng);
        let (set, dropped) = PhaseSet::new(&reads);
        assert_eq!((set.len(), set.channels(), dropped), (400, 50, 0));
        let mut fast = CoarseReads::new(&set, Vector3::new(0.0, 0.0, 0.1));
        let mut max_err: f64 = 0.0;
        for i in 0..200 {
            let x = Vector3::new(
                -0.5 + 0.005 * i as f64,
                0.3 - 0.003 * i as f64,
                0.001 * i as f64,
            );
            max_err = max_err.max((fast.hologram(&x) - set.hologram(&x)).abs());
        }
        assert!(max_err < 1e-3, "{max_err}");
        assert!(set.hologram(&tag.coords) > 0.9);
    }
}
