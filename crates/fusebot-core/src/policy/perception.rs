//! What the robot sees in its latest frame, computed once per step and shared by every policy:
//! instance masks (depth segmentation), per-pixel grasp maps (GG-CNN or the analytic model),
//! the best grasp inside each mask, and the target-colour detection.

use crate::observation::Observation;
use crate::vision::grasp::{Grasp, GraspEstimator, GraspMaps, GraspModel};
use crate::vision::{
    DepthSegmenter, InstanceMasks, Segmenter, TargetColor, TargetDetection, VisionError,
    VisionSettings, detect_target,
};

/// The perception of one frame. Vectors indexed by mask are label − 1.
#[derive(Debug, Clone)]
pub struct Perception {
    /// Instance masks (label image, 0 = table or background).
    pub masks: InstanceMasks,
    /// Grasp maps over the whole frame.
    pub grasps: GraspMaps,
    /// The best grasp inside each mask (`g_i` of eq. 2 with its pixel), `None` for masks
    /// without pixels.
    pub best: Vec<Option<Grasp>>,
    /// Target-coloured pixels.
    pub detection: TargetDetection,
    /// Target-coloured pixels inside each mask.
    pub target_pixels: Vec<usize>,
}

impl Perception {
    /// Computes everything from masks and maps that were made elsewhere (e.g. a robot's own
    /// segmentation network). Fails when their sizes disagree with the frame's.
    pub fn from_parts(
        obs: &Observation,
        masks: InstanceMasks,
        grasps: GraspMaps,
        target_color: &TargetColor,
    ) -> Result<Self, VisionError> {
        let best = grasps.best_per_instance(&masks)?;
        let detection = detect_target(obs, target_color)?;
        let target_pixels = detection.pixels_per_instance(&masks)?;
        Ok(Self {
            masks,
            grasps,
            best,
            detection,
            target_pixels,
        })
    }

    /// The best grasp quality inside mask `label` (0 when it has none).
    pub fn grasp_quality(&self, label: u16) -> f64 {
        self.best_grasp(label).map_or(0.0, |g| g.quality as f64)
    }

    /// The best grasp inside mask `label`.
    pub fn best_grasp(&self, label: u16) -> Option<Grasp> {
        (label as usize)
            .checked_sub(1)
            .and_then(|i| self.best.get(i).copied().flatten())
    }
}

/// The perception pipeline: a depth segmenter, a grasp estimator and the target's colour.
#[derive(Debug)]
pub struct Perceiver {
    segmenter: DepthSegmenter,
    estimator: GraspEstimator,
    target_color: TargetColor,
}

impl Perceiver {
    /// A pipeline from perception settings and a grasp estimator.
    pub fn new(settings: VisionSettings, estimator: GraspEstimator) -> Self {
        Self {
            segmenter: DepthSegmenter::new(settings.segment),
            estimator,
            target_color: settings.target,
        }
    }

    /// The grasp model in use.
    pub fn grasp_model(&self) -> GraspModel {
        self.estimator.model()
    }

    /// Perceives one frame (it needs a colour image for the target detection).
    pub fn perceive(&self, obs: &Observation) -> Result<Perception, VisionError> {
        let masks = self.segmenter.segment(obs)?;
        let grasps = self.estimator.grasp_maps(obs)?;
        Perception::from_parts(obs, masks, grasps, &self.target_color)
    }
}
