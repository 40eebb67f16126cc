//! The 3D occupancy distribution of the target.

use super::convolution::{self, Method};
use super::rf_kernel::RfKernel;
use super::target_kernel::target_kernel;
use crate::catalog::{Catalog, Epc};
use crate::grid::{Grid, VoxelIndex};
use crate::io::TargetSpec;
use crate::rf::TagEstimate;

/// A probability distribution over the workspace voxels: non-negative, summing to 1, and 0 at
/// every voxel whose centre is below the table (z < 0).
#[derive(Debug, Clone, PartialEq)]
pub struct Distribution {
    grid: Grid<f32>,
}

/// Why no distribution could be formed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum DistributionError {
    /// Every voxel has zero weight: nothing is unobserved, or the RF kernels cancel all
    /// uncertainty, so the target has no candidate location in the workspace.
    #[error("no candidate voxel for the target: every voxel has zero weight ({0})")]
    NoCandidates(String),
}

impl Distribution {
    /// Normalizes non-negative weights; negative and non-finite weights count as 0, as do
    /// voxels below the table.
    pub fn from_weights(mut weights: Grid<f32>) -> Result<Self, DistributionError> {
        let spec = *weights.spec();
        let nz = spec.shape()[2];
        let below: Vec<bool> = (0..nz).map(|iz| spec.layer_below_table(iz)).collect();
        let data = weights.as_mut_slice();
        let mut sum = 0f64;
        for (i, w) in data.iter_mut().enumerate() {
            if !(w.is_finite() && *w > 0.0) || below[i % nz] {
                *w = 0.0;
            }
            sum += *w as f64;
        }
        if sum <= 0.0 || !sum.is_finite() {
            return Err(DistributionError::NoCandidates(
                "the weights sum to zero".into(),
            ));
        }
        let inv = 1.0 / sum;
        for w in data.iter_mut() {
            *w = (*w as f64 * inv) as f32;
        }
        Ok(Self { grid: weights })
    }

    /// The probabilities on the grid.
    pub fn grid(&self) -> &Grid<f32> {
        &self.grid
    }

    /// The probability of one voxel.
    pub fn probability(&self, v: VoxelIndex) -> f32 {
        *self.grid.get(v)
    }

    /// The most probable voxel and its probability (the first in C order on ties).
    pub fn argmax(&self) -> (VoxelIndex, f32) {
        let (i, p) = self.grid.as_slice().iter().enumerate().fold(
            (0, f32::NEG_INFINITY),
            |best, (i, &p)| {
                if p > best.1 { (i, p) } else { best }
            },
        );
        (self.grid.spec().unflat(i), p)
    }

    /// The distribution as a grid, consuming it.
    pub fn into_grid(self) -> Grid<f32> {
        self.grid
    }
}

/// Which case of the paper's mapping ran.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum DistributionMode {
    /// An untagged (or unlocalized) target: `P ∝ max(0, (C + Σ m_i) ⊛ k)`.
    Untagged,
    /// The target's own tag was localized: `P ∝ max(0, −m_target)`, visual uncertainty ignored.
    TaggedTarget(Epc),
}

/// A tag that did not contribute a kernel, and why.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SkippedTag {
    /// The tag.
    pub epc: Epc,
    /// Why it was skipped.
    pub reason: String,
}

/// What [`compute_distribution`] did.
#[derive(Debug, Clone, PartialEq)]
pub struct DistributionReport {
    /// Untagged or tagged-target case.
    pub mode: DistributionMode,
    /// Tags whose negative kernel was added to `U`.
    pub kernels: Vec<Epc>,
    /// Tags that were not used.
    pub skipped: Vec<SkippedTag>,
    /// The convolution used (`None` in the tagged-target case).
    pub method: Option<Method>,
}

/// Computes the target's occupancy distribution from the visual uncertainty `C` (see
/// [`crate::map::VisibilityMap::uncertainty`]), the localized tags, the catalog of tagged items
/// and the target's description. A tag whose EPC is the target's gives the tagged-target case;
/// a tag missing from the catalog is skipped and reported.
pub fn compute_distribution(
    uncertainty: &Grid<f32>,
    tags: &[TagEstimate],
    catalog: &Catalog,
    target: &TargetSpec,
) -> Result<(Distribution, DistributionReport), DistributionError> {
    let mut skipped = Vec::new();
    if let Some(epc) = &target.epc
        && let Some(tag) = tags.iter().find(|t| &t.epc == epc)
    {
        let kernel = RfKernel::new(tag.position, &target.dims);
        let mut w = Grid::filled(*uncertainty.spec(), 0f32);
        kernel.add_to(&mut w, -1.0);
        match Distribution::from_weights(w) {
            Ok(d) => {
                let others = tags.iter().filter(|t| &t.epc != epc).map(|t| SkippedTag {
                    epc: t.epc.clone(),
                    reason: "the target is tagged and localized: other tags are not needed".into(),
                });
                let report = DistributionReport {
                    mode: DistributionMode::TaggedTarget(epc.clone()),
                    kernels: Vec::new(),
                    skipped: others.collect(),
                    method: None,
                };
                return Ok((d, report));
            }
            Err(_) => skipped.push(SkippedTag {
                epc: epc.clone(),
                reason:
                    "the target's tag is too far outside the workspace; using the untagged case"
                        .into(),
            }),
        }
    }
    let mut u = uncertainty.clone();
    let mut kernels = Vec::new();
    for tag in tags {
        if target.epc.as_ref() == Some(&tag.epc) {
            continue;
        }
        match catalog.get(&tag.epc) {
            Some(item) => {
                RfKernel::new(tag.position, &item.dims).add_to(&mut u, 1.0);
                kernels.push(tag.epc.clone());
            }
            None => skipped.push(SkippedTag {
                epc: tag.epc.clone(),
                reason: "not in the catalog: its item's size is unknown".into(),
            }),
        }
    }
    let k = target_kernel(&target.dims, uncertainty.spec().resolution());
    let (p, method) = convolution::convolve(&u, &k);
    let d = Distribution::from_weights(p).map_err(|_| {
        DistributionError::NoCandidates(format!(
            "{} unobserved voxels, {} RF kernels",
            uncertainty.as_slice().iter().filter(|&&c| c > 0.0).count(),
            kernels.len()
        ))
    })?;
    Ok((
        d,
        DistributionReport {
            mode: DistributionMode::Untagged,
            kernels,
            skipped,
            method: Some(method),
        },
    ))
}
