//! Tag localization from wrist-antenna reads: `rfid.csv` → `tags.json`.
//!
//! Two localizers, chosen per tag by the kind of reads it has:
//! - [`range_solver`]: time-of-flight ranges (the paper's software radios), trilaterated by
//!   robust Levenberg-Marquardt with an outlier-rejection pass.
//! - [`phase_hologram`]: a commercial reader's wrapped phases, located by a hologram over a
//!   coarse grid of the workspace and refined by local optimization.
//!
//! Both resolve the mirror ambiguity of a planar scan with the workspace (the tag lies inside
//! it, below the antenna), and both fail honestly: a tag with too few reads, a degenerate
//! antenna geometry (one point or one line), a residual too large or a solution outside the
//! workspace is reported in [`TagDocument::unlocalized`] with the reason.
//!
//! Frames and units: positions in the world frame (z up, table at z = 0), metres;
//! covariances m²; phases radians; frequencies hertz.
//!
//! ```
//! use fusebot_core::catalog::Epc;
//! use fusebot_core::grid::GridSpec;
//! use fusebot_core::rf::localize::{LocalizeParams, localize_all};
//! use fusebot_core::rf::{Measurement, RfidRead};
//! use nalgebra::Point3;
//!
//! let tag = Point3::new(0.05, -0.02, 0.08);
//! let reads: Vec<RfidRead> = (0..16)
//!     .map(|i| {
//!         let a = Point3::new(0.1 * (i % 4) as f64 - 0.15, 0.1 * (i / 4) as f64 - 0.15, 0.35);
//!         RfidRead {
//!             epc: Epc("E1".into()),
//!             antenna_world: a,
//!             measurement: Measurement::Range { range_m: (a - tag).norm() },
//!             rssi_dbm: None,
//!             timestamp_s: None,
//!         }
//!     })
//!     .collect();
//! let ws = GridSpec::from_bounds([-0.5, -0.5, 0.0], [0.5, 0.5, 0.3], 0.025).unwrap();
//! let doc = localize_all(&reads, &ws, &LocalizeParams::default());
//! assert_eq!(doc.tags.len(), 1);
//! assert!((doc.tags[0].estimate.position - tag).norm() < 1e-6);
//! ```

pub mod geometry;
pub mod loss;
pub mod phase_hologram;
pub mod range_solver;

mod lm;

pub use geometry::{AntennaGeometry, Shape};
pub use loss::RobustLoss;
pub use phase_hologram::PhaseParams;
pub use range_solver::RangeParams;

use super::TagEstimate;
use super::reads::{Measurement, RfidRead};
use crate::catalog::Epc;
use crate::geometry::PointWorld;
use crate::grid::GridSpec;
use crate::io::tags::{TagDocument, TagRecord, UnlocalizedTag};
use nalgebra::Matrix3;
use rayon::prelude::*;
use std::collections::BTreeMap;

/// Settings of both localizers. Every default is stated on its field.
///
/// The `[localize]` table of a run configuration ([`crate::config`]), with `[localize.range]`
/// and `[localize.phase]`; every key is optional.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LocalizeParams {
    /// An antenna set whose RMS spread along an axis is below this counts as flat along it:
    /// flat along all three axes is "one point", along two "one line", both degenerate.
    /// Metres; default 0.02.
    pub min_spread_m: f64,
    /// A solution may lie this far outside the workspace box and still be reported (tags sit
    /// on item surfaces, which may overhang the box). Metres; default 0.05.
    pub workspace_margin_m: f64,
    /// Range-path settings.
    pub range: RangeParams,
    /// Phase-path settings.
    pub phase: PhaseParams,
}

impl Default for LocalizeParams {
    fn default() -> Self {
        Self {
            min_spread_m: 0.02,
            workspace_margin_m: 0.05,
            range: RangeParams::default(),
            phase: PhaseParams::default(),
        }
    }
}

/// Which localizer produced a position.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Method {
    /// Time-of-flight ranges, robust trilateration.
    Range,
    /// Wrapped phases, hologram + refinement.
    Phase,
}

impl Method {
    /// The name written to `tags.json` (`"range"` or `"phase"`).
    pub fn as_str(&self) -> &'static str {
        match self {
            Self::Range => "range",
            Self::Phase => "phase",
        }
    }
}

/// Why a tag was not localized. The `Display` text is the `reason` of `tags.json`.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum LocalizeError {
    /// Not enough usable reads (finite values) for a redundant fit.
    #[error(
        "too few reads: {usable} usable {what} (need at least {needed}; {dropped} reads dropped as non-finite or invalid)"
    )]
    TooFewReads {
        /// What was counted ("range reads", "phase differences").
        what: &'static str,
        /// How many were usable.
        usable: usize,
        /// How many the solver needs.
        needed: usize,
        /// Reads dropped before counting.
        dropped: usize,
    },
    /// The antenna positions do not constrain a 3D position.
    #[error(
        "degenerate antenna geometry: all reads from {kind} (RMS spread {:.4} m, {:.4} m, {:.4} m along the principal axes)",
        .spread_m[0], .spread_m[1], .spread_m[2]
    )]
    DegenerateGeometry {
        /// "one point" or "one line".
        kind: &'static str,
        /// RMS spread along the principal axes, metres.
        spread_m: [f64; 3],
    },
    /// The fit does not explain the reads.
    #[error("residual too large: RMS {rms:.4} {unit} > limit {limit:.4} {unit}")]
    ResidualTooLarge {
        /// RMS residual of the inliers.
        rms: f64,
        /// The limit.
        limit: f64,
        /// "m" or "rad".
        unit: &'static str,
    },
    /// Too many reads disagreed with the best fit.
    #[error("too many outliers: {inliers} of {reads} reads agree with the fit (need {needed})")]
    TooManyOutliers {
        /// Reads within the outlier threshold.
        inliers: usize,
        /// Usable reads.
        reads: usize,
        /// Inliers needed.
        needed: usize,
    },
    /// The best solution lies outside the workspace.
    #[error(
        "solution ({:.3}, {:.3}, {:.3}) m lies outside the workspace (margin {margin_m} m)",
        .position[0], .position[1], .position[2]
    )]
    OutsideWorkspace {
        /// The rejected position, world frame, metres.
        position: [f64; 3],
        /// The margin allowed, metres.
        margin_m: f64,
    },
    /// The fit's normal matrix is (nearly) singular: a direction is unconstrained.
    #[error("ill-conditioned fit: normal-matrix condition number {condition:.3e}")]
    IllConditioned {
        /// Ratio of the largest to the smallest eigenvalue.
        condition: f64,
    },
    /// The settings cannot be used.
    #[error("invalid localization parameter `{name}` = {value}")]
    InvalidParams {
        /// The field.
        name: &'static str,
        /// Its value.
        value: String,
    },
}

impl LocalizeError {
    /// A short name of the failure, without its numbers (`"too few reads"`,
    /// `"degenerate geometry"`, `"residual too large"`, `"too many outliers"`,
    /// `"outside workspace"`, `"ill-conditioned"`, `"invalid parameters"`).
    pub fn kind(&self) -> &'static str {
        match self {
            Self::TooFewReads { .. } => "too few reads",
            Self::DegenerateGeometry { .. } => "degenerate geometry",
            Self::ResidualTooLarge { .. } => "residual too large",
            Self::TooManyOutliers { .. } => "too many outliers",
            Self::OutsideWorkspace { .. } => "outside workspace",
            Self::IllConditioned { .. } => "ill-conditioned",
            Self::InvalidParams { .. } => "invalid parameters",
        }
    }
}

/// One tag's fit: what `tags.json` reports for it.
#[derive(Debug, Clone, PartialEq)]
pub struct Solution {
    /// Position, world frame, metres.
    pub position: PointWorld,
    /// Position covariance, world frame, m² (from the Jacobian at the solution, scaled by the
    /// residual variance).
    pub covariance: Matrix3<f64>,
    /// Reads used by the final fit (inliers).
    pub reads_used: usize,
    /// RMS residual of the reads used, metres (phase residuals are converted to range with
    /// `λ / 4π` at the mean carrier).
    pub residual_rms_m: f64,
    /// Which localizer.
    pub method: Method,
}

impl Solution {
    /// The `tags.json` record of this fit.
    pub fn into_record(self, epc: Epc) -> TagRecord {
        TagRecord {
            estimate: TagEstimate {
                epc,
                position: self.position,
                covariance: Some(self.covariance),
            },
            reads: Some(self.reads_used),
            residual_rms_m: Some(self.residual_rms_m),
            method: Some(self.method.as_str().to_owned()),
        }
    }
}

/// Localizes one tag from its reads (their EPCs are not looked at). Tags with any range read
/// use the range path (phase reads are then ignored); others the phase path.
pub fn localize_tag(
    reads: &[RfidRead],
    workspace: &GridSpec,
    params: &LocalizeParams,
) -> Result<Solution, LocalizeError> {
    check_params(params)?;
    let has_range = reads
        .iter()
        .any(|r| matches!(r.measurement, Measurement::Range { .. }));
    if has_range {
        range_solver::solve(reads, workspace, params)
    } else {
        phase_hologram::solve(reads, workspace, params)
    }
}

/// Localizes every tag in `reads`: groups them by EPC and runs [`localize_tag`] on each (in
/// parallel). Localized tags and unlocalized tags are both listed in EPC order. Never panics.
pub fn localize_all(
    reads: &[RfidRead],
    workspace: &GridSpec,
    params: &LocalizeParams,
) -> TagDocument {
    let mut groups: BTreeMap<&Epc, Vec<RfidRead>> = BTreeMap::new();
    for r in reads {
        groups.entry(&r.epc).or_default().push(r.clone());
    }
    let groups: Vec<(&Epc, Vec<RfidRead>)> = groups.into_iter().collect();
    let results: Vec<(Epc, Result<Solution, LocalizeError>)> = groups
        .par_iter()
        .map(|(epc, rs)| ((*epc).clone(), localize_tag(rs, workspace, params)))
        .collect();
    let mut doc = TagDocument::default();
    for (epc, result) in results {
        match result {
            Ok(s) => doc.tags.push(s.into_record(epc)),
            Err(e) => doc.unlocalized.push(UnlocalizedTag {
                epc,
                reason: e.to_string(),
            }),
        }
    }
    doc
}

fn check_params(p: &LocalizeParams) -> Result<(), LocalizeError> {
    let bad = |name: &'static str, value: f64| LocalizeError::InvalidParams {
        name,
        value: value.to_string(),
    };
    let positive = |name, v: f64| {
        if v.is_finite() && v > 0.0 {
            Ok(())
        } else {
            Err(bad(name, v))
        }
    };
    positive("min_spread_m", p.min_spread_m)?;
    if !(p.workspace_margin_m.is_finite() && p.workspace_margin_m >= 0.0) {
        return Err(bad("workspace_margin_m", p.workspace_margin_m));
    }
    positive("range.sigma_m", p.range.sigma_m)?;
    positive("range.outlier_k", p.range.outlier_k)?;
    positive("range.max_residual_rms_m", p.range.max_residual_rms_m)?;
    if !(0.0..=1.0).contains(&p.range.min_inlier_fraction) {
        return Err(bad(
            "range.min_inlier_fraction",
            p.range.min_inlier_fraction,
        ));
    }
    if !p.range.loss.is_valid() {
        return Err(LocalizeError::InvalidParams {
            name: "range.loss",
            value: format!("{:?}", p.range.loss),
        });
    }
    positive("phase.coarse_step_m", p.phase.coarse_step_m)?;
    positive("phase.max_residual_rms_rad", p.phase.max_residual_rms_rad)?;
    if !p.phase.loss.is_valid() {
        return Err(LocalizeError::InvalidParams {
            name: "phase.loss",
            value: format!("{:?}", p.phase.loss),
        });
    }
    Ok(())
}

/// Whether `p` lies in the workspace box grown by `margin` metres.
pub(crate) fn in_workspace(ws: &GridSpec, p: &PointWorld, margin: f64) -> bool {
    let (lo, hi) = (ws.min(), ws.max());
    (0..3).all(|k| p[k] >= lo[k] - margin && p[k] <= hi[k] + margin)
}

/// A local minimum found from one start.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Candidate {
    /// Position, world frame, metres.
    pub position: PointWorld,
    /// Robust cost of the fit there.
    pub cost: f64,
}

/// Picks among local minima: those whose cost is within `rel_tol` of the best are equally good
/// fits (a planar scan's mirror pair has equal cost); among them a position inside the
/// workspace wins, then the lowest (below the antenna plane).
pub(crate) fn choose_candidate(
    candidates: &[Candidate],
    ws: &GridSpec,
    margin: f64,
    rel_tol: f64,
) -> Option<Candidate> {
    let best = candidates
        .iter()
        .filter(|c| c.cost.is_finite() && c.position.coords.iter().all(|x| x.is_finite()))
        .map(|c| c.cost)
        .fold(f64::INFINITY, f64::min);
    if !best.is_finite() {
        return None;
    }
    let limit = best * (1.0 + rel_tol) + 1e-12;
    candidates
        .iter()
        .filter(|c| c.cost <= limit && c.position.coords.iter().all(|x| x.is_finite()))
        .min_by(|a, b| {
            let ia = in_workspace(ws, &a.position, margin);
            let ib = in_workspace(ws, &b.position, margin);
            ib.cmp(&ia)
                .then(a.position.z.total_cmp(&b.position.z))
                .then(a.cost.total_cmp(&b.cost))
        })
        .copied()
}

/// The degenerate-geometry error for a shape, if it is one.
pub(crate) fn degenerate(g: &AntennaGeometry, min_spread_m: f64) -> Option<LocalizeError> {
    let kind = match g.shape(min_spread_m) {
        Shape::OnePoint => "one point",
        Shape::OneLine => "one line",
        Shape::Plane | Shape::Volume => return None,
    };
    Some(LocalizeError::DegenerateGeometry {
        kind,
        spread_m: g.spread_m,
    })
}

/// Covariance `s² H⁻¹` from a normal matrix, or `IllConditioned` when `H` is near singular.
pub(crate) fn covariance(h: &Matrix3<f64>, s2: f64) -> Result<Matrix3<f64>, LocalizeError> {
    let eig = h.symmetric_eigen().eigenvalues;
    let (lo, hi) = (eig.min(), eig.max());
    let condition = if lo > 0.0 { hi / lo } else { f64::INFINITY };
    if !(condition.is_finite() && condition < 1e12) {
        return Err(LocalizeError::IllConditioned { condition });
    }
    let inv = h
        .try_inverse()
        .ok_or(LocalizeError::IllConditioned { condition })?;
    let c = inv * s2;
    let c = (c + c.transpose()) * 0.5;
    if c.iter().all(|x| x.is_finite()) {
        Ok(c)
    } else {
        Err(LocalizeError::IllConditioned { condition })
    }
}

#[cfg(test)]
mod tests;
