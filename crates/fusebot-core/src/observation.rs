//! What a robot's sensors give the planner: images with the camera's intrinsics and pose.
//!
//! An [`Observation`] holds only what a real robot would have; the simulator builds them from
//! rendered images, never from its ground truth.

use crate::geometry::{CameraPose, Intrinsics};
use crate::image::{DepthImage, RgbImage};

/// One RGB-D frame with its intrinsics and the camera pose `T_world_camera` at capture time.
#[derive(Debug, Clone)]
pub struct Observation {
    /// Depth in metres, registered to `color` when present.
    pub depth: DepthImage,
    /// Colour image of the same size, if the sensor gave one.
    pub color: Option<RgbImage>,
    /// Pinhole intrinsics; `width`/`height` equal the images' size.
    pub intrinsics: Intrinsics,
    /// `T_world_camera` when the frame was taken.
    pub pose: CameraPose,
}

impl Observation {
    /// The world-frame point (metres) seen at pixel `(u, v)`: its depth reading deprojected
    /// and moved by the pose. `None` outside the image or where the depth is invalid.
    pub fn point_world(&self, u: usize, v: usize) -> Option<crate::geometry::PointWorld> {
        if u >= self.depth.width() || v >= self.depth.height() {
            return None;
        }
        let d = self.depth.at(u, v);
        DepthImage::is_valid(d).then(|| {
            self.pose
                .camera_to_world(&self.intrinsics.deproject(u as f64, v as f64, d as f64))
        })
    }
}
