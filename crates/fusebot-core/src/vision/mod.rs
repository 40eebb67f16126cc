//! Perception: what one RGB-D frame tells the extraction policy.
//!
//! - [`segment`]: instance masks, from depth (table removal, discontinuities, creases) or from
//!   an external `frames/NNN.masks.png`; [`hole_fill`]: the small holes of a stereo depth
//!   frame filled from the surface around them, before segmenting.
//! - [`grasp`]: per-pixel top-down grasp quality, angle and opening for a whole frame, from
//!   GG-CNN ([`ggcnn`], its matrix product in `gemm`, run fully convolutionally over the pixels
//!   a step needs by [`ggcnn_region`], its file found in a caller's places by [`weights`]) or,
//!   without weights, from an analytic model; [`GraspModel`] says which.
//! - [`detect`]: the "target in sight" test by HSV colour thresholds, and [`target_size`]:
//!   the size check that keeps only blobs the target's box can show, inside the workspace;
//!   [`merged_target`]: the target's mask split from a neighbour the segmenter merged into it.
//!
//! Images are row-major `(v, u)`; depth is metres; angles are radians.
//!
//! ```
//! use fusebot_core::Intrinsics;
//! use fusebot_core::example::{SceneBox, camera_above, render_boxes};
//! use fusebot_core::vision::{
//!     DepthSegmenter, GraspEstimator, GraspModel, Segmenter, TargetColor, detect_target,
//! };
//! // A red 4 cm × 8 cm box and a green one on the table, seen from 0.7 m above.
//! let obs = render_boxes(
//!     &Intrinsics::d415_default(),
//!     &camera_above([0.0, 0.0, 0.7]),
//!     &[
//!         SceneBox::on_table(-0.1, 0.0, [0.04, 0.08, 0.05], [200, 30, 30]),
//!         SceneBox::on_table(0.1, 0.05, [0.05, 0.05, 0.03], [30, 200, 30]),
//!     ],
//! );
//! let masks = DepthSegmenter::default().segment(&obs).unwrap();
//! assert_eq!(masks.count(), 2);
//! // The analytic model; `GraspEstimator::ggcnn(path)` loads GG-CNN from its weights.
//! let grasps = GraspEstimator::Analytic(Default::default()).grasp_maps(&obs).unwrap();
//! assert_eq!(grasps.model, GraspModel::Analytic);
//! let best = grasps.best_per_instance(&masks).unwrap();
//! assert!(best.iter().all(|g| g.is_some_and(|g| g.quality > 0.5)));
//! let target = detect_target(&obs, &TargetColor::default()).unwrap();
//! assert!(target.in_sight);
//! let per_mask = target.pixels_per_instance(&masks).unwrap();
//! assert!(per_mask.iter().filter(|&&n| n > 0).count() == 1);
//! ```

pub mod detect;
pub mod error;
mod gemm;
pub mod ggcnn;
pub mod ggcnn_region;
pub mod grasp;
pub mod hole_fill;
pub mod merged_target;
pub mod segment;
pub mod settings;
pub mod target_size;
pub mod weights;

pub use detect::{TargetColor, TargetDetection, detect_target};
pub use error::VisionError;
pub use ggcnn::{GgCnn, RawOutput};
pub use grasp::{AnalyticParams, Grasp, GraspEstimator, GraspMaps, GraspModel};
pub use segment::{
    DepthSegmenter, InstanceMasks, MaskSource, PixelRect, SegmentParams, Segmenter, TablePlane,
    read_external_masks, segment_frame,
};
pub use settings::VisionSettings;
pub use target_size::{SightTest, check_target_size};
pub use weights::{first_weights, user_models_dir, weights_in};
