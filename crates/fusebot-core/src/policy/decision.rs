//! What a policy decides: the next grasp (in the image and in the world) or to stop, why, and
//! how every visible mask was rated, so that a log can replay the choice.

use crate::geometry::PointWorld;
use crate::image::DepthImage;
use crate::observation::Observation;
use crate::vision::grasp::{Grasp, MAX_OPENING_M};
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
    /// The jaws' closing axis, a unit vector in the world frame (horizontal for a camera looking
    /// straight down).
    pub closing_axis_world: Vector3<f64>,
    /// The closing axis's angle about world +z from world +x, radians.
    pub yaw_rad: f64,
    /// Jaw opening before closing, metres: the gripper's widest, [`MAX_OPENING_M`]. A mask
    /// often shows only part of its item, so its visible width underestimates the item's; the
    /// Robotiq 2F-85 opens fully before each top-down grasp.
    pub opening_m: f64,
}

impl PlannedGrasp {
    /// Lifts an image grasp on `obs` into the world with the frame's depth and pose. `None` when
    /// the pixel has no valid depth reading or lies outside the image.
    pub fn on_frame(obs: &Observation, grasp: &Grasp, label: Option<u16>) -> Option<Self> {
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
        // The maps' closing axis is (cos θ, −sin θ) in image (u, v): the world vector from the
        // centre to the point one pixel along it, at the same depth.
        let (s, c) = (grasp.angle as f64).sin_cos();
        let along = obs.pose.camera_to_world(&k.deproject(u + c, v - s, d));
        let axis = along - centre;
        let axis = if axis.norm() > 0.0 {
            axis.normalize()
        } else {
            Vector3::x()
        };
        let opening = MAX_OPENING_M;
        Some(Self {
            label,
            pixel: *grasp,
            position_world: centre,
            closing_axis_world: axis,
            yaw_rad: axis.y.atan2(axis.x),
            opening_m: opening,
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
