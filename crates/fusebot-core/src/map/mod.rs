//! The visual uncertainty map `C` (paper §IV-A): which voxels of the workspace the camera has
//! observed, from depth frames taken at known poses.

mod frame_marks;
mod pixel_rays;
mod projective;
mod range_pyramid;
mod raycast;
mod visibility;

pub use raycast::{SegmentEnd, trace_segment};
pub use visibility::{IntegrationStats, LogOddsParams, VisibilityMap, VoxelClass};
