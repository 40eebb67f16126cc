//! What a policy decides: the next grasp (in the image and in the world) or to stop, why, and
//! how every visible mask was rated, so that a log can replay the choice.

use crate::geometry::PointWorld;
use crate::image::DepthImage;
use crate::observation::Observation;
use crate::vision::grasp::Grasp;
use nalgebra::Vector3;

/// A top-down grasp planned on one frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlannedGrasp {
    /// The mask the grasp is meant to take (`None` when the grasp was not chosen by mask).
    pub label: Option<u16>,
    /// The grasp in the image (pixel, quality, angle in the grasp maps' convention, opening in
    /// pixels).
    pub pixel: Grasp,
    /// The grasp centre: the depth point of the pixel, world frame, metres.
    pub position_world: PointWorld,
    /// The jaws' closing axis, a horizontal unit vector in the world frame (on every view: the
    /// approach is straight down), at [`PlannedGrasp::yaw_rad`] from world +x.
    pub closing_axis_world: Vector3<f64>,
    /// The closing axis's angle about world +z from world +x, radians.
    pub yaw_rad: f64,
    /// Jaw opening before closing, metres: the gripper's widest
    /// ([`crate::gripper::GripperSpec::max_opening_m`]). A mask often shows only part of its
    /// item, so its visible width underestimates the item's; the gripper opens fully before
    /// each top-down grasp.
    pub opening_m: f64,
}

impl PlannedGrasp {
    /// Lifts an image grasp on `obs` into the world with the frame's depth and pose, the jaws
    /// opened to `opening_m` (metres). `None` when the pixel has no valid depth reading or lies
    /// outside the image.
    pub fn on_frame(
        obs: &Observation,
        grasp: &Grasp,
        label: Option<u16>,
        opening_m: f64,
    ) -> Option<Self> {
        if grasp.u >= obs.depth.width() || grasp.v >= obs.depth.height() {
            return None;
        }
        let d = obs.depth.at(grasp.u, grasp.v);
        if !DepthImage::is_valid(d) {
            return None;
        }
        let k = &obs.intrinsics;
        let d = d as f64;
        let (u, v) = (grasp.u as f64, grasp.v as f64);
        let centre = obs.pose.camera_to_world(&k.deproject(u, v, d));
        // The maps' closing axis is (cos θ, −sin θ) in image (u, v). The jaws close in the
        // horizontal plane through the centre (the approach is straight down), along the
        // direction that the image shows along that axis on that plane: where the ray through
        // the pixel one step along it meets the plane. For a camera looking straight down the
        // plane is the centre's depth plane, so that point is the one at the same depth.
        let (s, c) = (grasp.angle as f64).sin_cos();
        let along = obs.pose.camera_to_world(&k.deproject(u + c, v - s, d));
        let axis = along - centre;
        let axis = if axis.z.abs() <= 1e-12 * axis.norm() {
            axis
        } else {
            let origin = obs.pose.centre_world();
            let ray = obs.pose.camera_to_world(&k.deproject(u + c, v - s, 1.0)) - origin;
            let t = (centre.z - origin.z) / ray.z;
            if ray.z.abs() > 1e-12 && t > 0.0 {
                origin + ray * t - centre
            } else {
                axis
            }
        };
        let flat = Vector3::new(axis.x, axis.y, 0.0);
        let (axis, closing) = if flat.norm() > 0.0 {
            (axis.normalize(), flat.normalize())
        } else {
            (Vector3::x(), Vector3::x())
        };
        Some(Self {
            label,
            pixel: *grasp,
            position_world: centre,
            closing_axis_world: closing,
            yaw_rad: axis.y.atan2(axis.x),
            opening_m,
        })
    }
}

/// How one mask was rated by a policy.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MaskRating {
    /// The mask's label.
    pub label: u16,
    /// The mask's pixels.
    pub pixels: usize,
    /// The policy's score of the mask (eq. 1 for FuseBot, X-Ray's occupancy sum, …); `None`
    /// when the policy does not score masks.
    pub score: Option<f64>,
    /// The best grasp quality inside the mask (eq. 2).
    pub grasp_quality: f64,
    /// Target-coloured pixels inside the mask.
    pub target_pixels: usize,
}

/// The next action.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub enum Action {
    /// Execute this grasp.
    Grasp(PlannedGrasp),
    /// Nothing can be grasped in this frame.
    Stop,
}

/// A policy's decision with its reasons.
#[derive(Debug, Clone, PartialEq)]
pub struct Decision {
    /// What to do.
    pub action: Action,
    /// Why, in a few words (e.g. "target in sight").
    pub reason: String,
    /// Every mask's rating, in label order.
    pub masks: Vec<MaskRating>,
}

impl Decision {
    /// A stop with its reason.
    pub fn stop(reason: impl Into<String>, masks: Vec<MaskRating>) -> Self {
        Self {
            action: Action::Stop,
            reason: reason.into(),
            masks,
        }
    }

    /// The planned grasp, if the action is one.
    pub fn grasp(&self) -> Option<&PlannedGrasp> {
        match &self.action {
            Action::Grasp(g) => Some(g),
            Action::Stop => None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::{CameraPose, Intrinsics};
    use nalgebra::UnitQuaternion;

    /// A frame of the table top (z = 0) from `pose`, with depth only at pixel `(u, v)`.
    fn table_frame(pose: CameraPose, u: usize, v: usize) -> Observation {
        let k = Intrinsics::pinhole(640, 480, 615.0, 615.0, 319.5, 239.5);
        let origin = pose.centre_world();
        let ray = pose.camera_to_world(&k.deproject(u as f64, v as f64, 1.0)) - origin;
        // The ray's point at camera depth 1 is at distance `t = 1` along it: the hit's depth
        // is the parameter where it meets z = 0.
        let depth = -origin.z / ray.z;
        let mut image = DepthImage::empty(k.width, k.height);
        image.set(u, v, depth as f32);
        Observation {
            depth: image,
            color: None,
            intrinsics: k,
            pose,
        }
    }

    #[test]
    fn the_closing_axis_is_horizontal_and_shows_the_image_angle_on_a_tilted_view() {
        // 62° from the vertical, 0.66 m from the table's point under the image centre.
        let tilt = 62f64.to_radians();
        let rotation =
            UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI - tilt);
        let centre = Vector3::new(0.0, -0.66 * tilt.sin(), 0.66 * tilt.cos());
        let pose = CameraPose::from_parts(centre, rotation);
        let (u, v) = (400, 300);
        let obs = table_frame(pose, u, v);
        for angle in [0.0f32, 0.5, 1.2, -0.9, 2.8] {
            let g = Grasp {
                u,
                v,
                quality: 1.0,
                angle,
                width: 30.0,
            };
            let p = PlannedGrasp::on_frame(&obs, &g, None, 0.085).unwrap();
            let a = p.closing_axis_world;
            assert!(a.z.abs() < 1e-12 && (a.norm() - 1.0).abs() < 1e-12, "{a:?}");
            assert!(
                (a.y.atan2(a.x) - p.yaw_rad).abs() < 1e-9,
                "{a:?} {}",
                p.yaw_rad
            );
            assert!(p.position_world.z.abs() < 1e-6, "{:?}", p.position_world);
            // A step along the axis on the table shows along the image angle.
            let k = &obs.intrinsics;
            let ahead = obs.pose.world_to_camera(&(p.position_world + a * 1e-4));
            let (pu, pv) = k.project(&ahead).unwrap();
            let dir = Vector3::new(pu - u as f64, pv - v as f64, 0.0).normalize();
            let want = Vector3::new((angle as f64).cos(), -(angle as f64).sin(), 0.0);
            assert!(
                (dir - want).norm() < 1e-3,
                "angle {angle}: {dir:?} vs {want:?}"
            );
        }
    }

    #[test]
    fn looking_down_the_axis_is_the_same_depth_direction() {
        let obs = table_frame(
            CameraPose::looking_down(Vector3::new(0.1, 0.0, 0.6)),
            200,
            100,
        );
        let g = Grasp {
            u: 200,
            v: 100,
            quality: 1.0,
            angle: std::f32::consts::FRAC_PI_2,
            width: 30.0,
        };
        let p = PlannedGrasp::on_frame(&obs, &g, None, 0.085).unwrap();
        // Image −v is world +y for a downward camera.
        assert!(
            (p.yaw_rad - std::f64::consts::FRAC_PI_2).abs() < 1e-6,
            "{}",
            p.yaw_rad
        );
        assert!((p.closing_axis_world - Vector3::y()).norm() < 1e-6);
    }
}
