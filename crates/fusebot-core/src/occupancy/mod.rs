//! The RF-Visual occupancy distribution (paper §IV-B, §IV-C):
//! `U = C + R` with `R ≤ 0` the RF term of the localized tags, `P = normalize(max(0, U ⊛ k))`
//! with `k` the target kernel; for a tagged target `P ∝` its own RF kernel, `C` ignored.
//!
//! Two RF kernel models ([`RfKernelModel`]): the default [`OccupancyKernel`], the probability
//! `K_i ∈ [0, 1]` that tagged item `i` occupies a point, combined as
//! `R = −(1 − Π_i (1 − K_i))`; and the paper's literal [`RfKernel`] `m_i`, `R = Σ m_i`.
//!
//! Two target kernels ([`TargetKernelModel`]): the paper's Gaussian `k` (the default) gives
//! `P ∝ max(0, U ⊛ k)`; the fit model counts the placements of the target's box that fit in
//! unobserved space ([`fit_counts`]), `P ∝ n_fit · max(0, U)`.

pub mod convolution;
mod distribution;
mod kernel;
mod occupancy_kernel;
mod rf_kernel;
mod target_fit;
mod target_kernel;

pub use distribution::{
    Distribution, DistributionError, DistributionMode, DistributionModels, DistributionReport,
    SkippedTag, compute_distribution, compute_distribution_with,
};
/// Bytes per voxel of the largest per-voxel array the distribution allocates: the
/// convolution's `f64` working grids. For [`crate::grid::GridSpec::check_bytes`] before a
/// distribution is computed.
pub const BYTES_PER_VOXEL: u64 = 8;

pub use kernel::{Kernel3, KernelTooLarge, MAX_KERNEL_BYTES};
pub use occupancy_kernel::{MAX_SIGMA_M, OccupancyKernel};
pub use rf_kernel::{RfKernel, RfKernelModel, UnknownRfKernelModel};
pub use target_fit::{TargetKernelModel, UnknownTargetKernelModel, YAW_STEPS, fit_counts};
pub use target_kernel::target_kernel;
