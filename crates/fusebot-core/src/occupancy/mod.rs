//! The RF-Visual occupancy distribution (paper §IV-B, §IV-C):
//! `U = C + R`, `R = Σ m_i` (RF kernels, ≤ 0), `P = normalize(max(0, U ⊛ k))` with `k` the
//! target kernel; for a tagged target `P ∝ max(0, −m_target)`.

pub mod convolution;
mod distribution;
mod kernel;
mod rf_kernel;
mod target_kernel;

pub use distribution::{
    Distribution, DistributionError, DistributionMode, DistributionReport, SkippedTag,
    compute_distribution,
};
pub use kernel::Kernel3;
pub use rf_kernel::RfKernel;
pub use target_kernel::target_kernel;
