//! Perception: what one RGB-D frame tells the extraction policy.
//!
//! - [`segment`]: instance masks, from depth (table removal, discontinuities, creases) or from
//!   an external `frames/NNN.masks.png`.
//! - [`grasp`]: per-pixel top-down grasp quality, angle and opening for a whole frame, from
//!   GG-CNN ([`ggcnn`]) or, without weights, from an analytic model; [`GraspModel`] says which.
//! - [`detect`]: the "target in sight" test by HSV colour thresholds.
//!
//! Images are row-major `(v, u)`; depth is metres; angles are radians.

pub mod config;
pub mod detect;
pub mod error;
pub mod ggcnn;
pub mod grasp;
pub mod npz;
pub mod scene;
pub mod segment;

pub use config::VisionSettings;
pub use detect::{TargetColor, TargetDetection, detect_target};
pub use error::VisionError;
pub use ggcnn::{GgCnn, RawOutput, locate_weights};
pub use grasp::{AnalyticParams, Grasp, GraspEstimator, GraspMaps, GraspModel};
pub use segment::{
    DepthSegmenter, InstanceMasks, MaskSource, SegmentParams, Segmenter, TablePlane,
    read_external_masks, segment_frame,
};
