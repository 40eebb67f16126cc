//! What a policy decides: the next grasp (in the image and in the world) or to stop, why, and
//! how every visible mask was rated, so that a log can replay the choice.

use crate::gripper::GripperSpec;
use crate::observation::Observation;
use crate::top_down_grasp::TopDownGrasp;
use crate::vision::grasp::Grasp;

/// A grasp planned on one frame: the world grasp a robot executes, with the mask it is meant to
/// take and the image grasp it was planned at (for logs and pictures).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlannedGrasp {
    /// The mask the grasp is meant to take (`None` when the grasp was not chosen by mask).
    pub label: Option<u16>,
    /// Where in the image it was planned: the pixel, the quality the policy rated it with, the
    /// grasp maps' angle and the opening in pixels. Only logs and pictures read it.
    pub pixel: Grasp,
    /// The grasp, world frame: what a [`crate::search::Robot`] executes.
    pub grasp: TopDownGrasp,
}

impl PlannedGrasp {
    /// Lifts an image grasp of the grasp maps on `obs` into the world once, with the frame's
    /// depth and pose ([`Grasp::lift`]), for `gripper`: the jaws opened to its widest, closing
    /// its grasp depth down. `None` when the pixel has no valid depth reading or lies outside
    /// the image.
    pub fn on_frame(
        obs: &Observation,
        pixel: &Grasp,
        label: Option<u16>,
        gripper: &GripperSpec,
    ) -> Option<Self> {
        let grasp = pixel.lift(obs, gripper.max_opening_m, gripper.grasp_depth_m)?;
        Some(Self {
            label,
            pixel: *pixel,
            grasp,
        })
    }
}

/// How one mask was rated by a policy. Its grasp quality `g_i` (eq. 2) is the perception's
/// ([`super::Perception::grasp_quality`]), evaluated only where the choice reads it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MaskRating {
    /// The mask's label.
    pub label: u16,
    /// The mask's pixels.
    pub pixels: usize,
    /// The policy's score of the mask (eq. 1 for FuseBot, X-Ray's occupancy sum, …); `None`
    /// when the policy does not score masks.
    pub score: Option<f64>,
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
    use crate::image::DepthImage;
    use nalgebra::{UnitQuaternion, Vector3};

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
            let gripper = GripperSpec::default();
            let p = PlannedGrasp::on_frame(&obs, &g, None, &gripper)
                .unwrap()
                .grasp;
            assert_eq!((p.opening_m, p.depth_m), (0.085, 0.03));
            let a = p.closing_axis_world();
            assert!(a.z.abs() < 1e-12 && (a.norm() - 1.0).abs() < 1e-12, "{a:?}");
            assert!(p.centre_world.z.abs() < 1e-6, "{:?}", p.centre_world);
            // A step along the axis on the table shows along the image angle (either way: the
            // axis is a line).
            let k = &obs.intrinsics;
            let ahead = obs.pose.world_to_camera(&(p.centre_world + a * 1e-4));
            let (pu, pv) = k.project(&ahead).unwrap();
            let dir = Vector3::new(pu - u as f64, pv - v as f64, 0.0).normalize();
            let want = Vector3::new((angle as f64).cos(), -(angle as f64).sin(), 0.0);
            assert!(
                (dir - want).norm().min((dir + want).norm()) < 1e-3,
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
        let p = PlannedGrasp::on_frame(&obs, &g, None, &GripperSpec::default())
            .unwrap()
            .grasp;
        // Image −v is world +y for a downward camera: the line of ±π/2 (the f32 image angle
        // may put it just past either end of (−π/2, π/2]).
        assert!(
            (p.yaw_rad.abs() - std::f64::consts::FRAC_PI_2).abs() < 1e-6,
            "{}",
            p.yaw_rad
        );
        assert!(p.closing_axis_world().dot(&Vector3::y()).abs() > 1.0 - 1e-9);
    }
}
