//! The visual uncertainty map `C` (paper §IV-A): which voxels of the workspace the camera has
//! observed, from depth frames taken at known poses.

mod raycast;
mod visibility;

pub use raycast::{SegmentEnd, trace_segment};
pub use visibility::{IntegrationStats, LogOddsParams, VisibilityMap, VoxelClass};
