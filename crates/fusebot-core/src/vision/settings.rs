//! The perception settings of a scan or a run: the target's colour thresholds and the depth
//! segmenter's settings. Read from `scan.toml`'s `[vision]` table by
//! [`crate::io::vision_table`] ([`VisionSettings::from_scan`]) and from a run configuration by
//! [`crate::config`].

use super::detect::TargetColor;
use super::segment::SegmentParams;

/// The perception settings of a scan.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct VisionSettings {
    /// Target colour thresholds.
    pub target: TargetColor,
    /// Depth segmentation settings.
    pub segment: SegmentParams,
}
