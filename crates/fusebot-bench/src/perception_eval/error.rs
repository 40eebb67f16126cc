//! What evaluating the perception on simulated scenes can fail with; each error names the
//! scene's seed, and the grasp model or condition where one is involved.

use fusebot_core::vision::VisionError;
use fusebot_sim::SimError;

/// An error of [`super::evaluate`].
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum PerceptionEvalError {
    /// The scene of a seed could not be built.
    #[error("scene of seed {seed}")]
    Scene {
        /// The scene's seed.
        seed: u64,
        /// The simulator's reason (boxed: a simulator error is large).
        #[source]
        source: Box<SimError>,
    },
    /// The square scan of a scene failed.
    #[error("scan of seed {seed}")]
    Scan {
        /// The scene's seed.
        seed: u64,
        /// The simulator's reason (boxed: a simulator error is large).
        #[source]
        source: Box<SimError>,
    },
    /// The segmenter failed on the evaluated frame.
    #[error("segmenting seed {seed} ({condition})")]
    Segment {
        /// The scene's seed.
        seed: u64,
        /// The condition, e.g. `plain 640x480`.
        condition: String,
        /// The segmenter's reason (boxed: a vision error is large).
        #[source]
        source: Box<VisionError>,
    },
    /// A grasp model could not compute its maps of the evaluated frame.
    #[error("{model} on seed {seed}")]
    GraspMaps {
        /// The grasp model (`GG-CNN`, `analytic grasp`).
        model: &'static str,
        /// The scene's seed.
        seed: u64,
        /// The model's reason (boxed: a vision error is large).
        #[source]
        source: Box<VisionError>,
    },
    /// Rebuilding the scene for a grasp, giving it the configuration's gripper, or executing
    /// the grasp failed.
    #[error("{model} on seed {seed}: {what}")]
    GraspScene {
        /// The grasp model (`GG-CNN`, `analytic grasp`).
        model: &'static str,
        /// The scene's seed.
        seed: u64,
        /// What was being done (`rebuilding the scene`, …).
        what: &'static str,
        /// The simulator's reason (boxed: a simulator error is large).
        #[source]
        source: Box<SimError>,
    },
    /// The scene rebuilt for a grasp is not the evaluated scene (its instance image from the
    /// evaluated view differs): the simulator is not deterministic for this spec.
    #[error(
        "{model} on seed {seed}: the rebuilt simulator of seed {seed} differs from the evaluated scene"
    )]
    RebuiltSceneDiffers {
        /// The grasp model (`GG-CNN`, `analytic grasp`).
        model: &'static str,
        /// The scene's seed.
        seed: u64,
    },
}
