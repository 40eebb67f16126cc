//! What the search loop asks of a robot: [`Robot`], implemented by the simulator, by the replay
//! of a recorded scan ([`crate::plan::ScanReplay`]) and by a
//! real arm's integration.

use crate::catalog::{Catalog, Epc};
use crate::geometry::{CameraPose, Intrinsics};
use crate::grid::GridSpec;
use crate::io::TargetSpec;
use crate::observation::Observation;
use crate::rf::{RfidRead, TagEstimate};
use crate::top_down_grasp::TopDownGrasp;
use crate::vision::InstanceMasks;
use serde::Serialize;

/// The square scan of paper §IV-A as the robot delivers it.
#[derive(Debug, Clone)]
pub struct RobotScan {
    /// The frames that arrived, each with its pose `T_world_camera`.
    pub observations: Vec<Observation>,
    /// The RFID reads along the antenna's path (world frame, metres).
    pub reads: Vec<RfidRead>,
    /// Frames of the scan that never arrived.
    pub frames_dropped: usize,
    /// Tag estimates the robot made itself (world frame, metres; a recorded scan's
    /// `tags.json`). When present the search takes them as they are and localizes nothing;
    /// `None` has the search localize the tags from `reads`.
    pub tags: Option<Vec<TagEstimate>>,
}

/// The map's box: the workspace gridded at the search's resolution, and the camera's range.
#[derive(Debug, Clone, PartialEq)]
pub struct Workspace {
    /// The voxel grid of the workspace box (world frame, metres).
    pub grid: GridSpec,
    /// Depth readings beyond this are not trusted, metres.
    pub max_range_m: f64,
}

/// What a grasp brought up, by the robot's own check of what is in its hand.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Lifted {
    /// Nothing: the grasp failed.
    Nothing,
    /// An item that is not the target.
    Distractor,
    /// The target.
    Target,
}

impl Lifted {
    /// The name in logs (`"nothing"`, `"distractor"`, `"target"`).
    pub fn name(self) -> &'static str {
        match self {
            Self::Nothing => "nothing",
            Self::Distractor => "distractor",
            Self::Target => "target",
        }
    }
}

/// What a grasp did.
#[derive(Debug, Clone, PartialEq)]
pub struct GraspReport {
    /// What came up.
    pub lifted: Lifted,
    /// Why nothing came up, in the robot's words (for the log; e.g. the simulator's
    /// `jaw_blocked`); `None` when something did or the robot cannot tell.
    pub failure: Option<String>,
    /// The EPC the wrist antenna read from the lifted item, if it carries a readable tag.
    pub tag: Option<Epc>,
    /// On a grasp that lifted nothing, whether the gripper had closed on an item (its object
    /// detection): `Some(true)` when it held something and lost it on the way up (a slip, or a
    /// load it could not lift), `Some(false)` when it closed on nothing or could not close
    /// around the item (a jaw landed on something, the item was too wide); `None` when
    /// something came up or the robot cannot tell. The belief remembers it with the failure
    /// ([`crate::policy::grasp_memory`]).
    pub held: Option<bool>,
}

/// A robot with a wrist RGB-D camera, a wrist RFID antenna and a top-down parallel-jaw
/// gripper: everything [`super::run_search`] needs, and nothing a real robot would not have.
///
/// Frames are in the world frame (z up, metres); poses are `T_world_camera` with the camera in
/// the OpenCV convention.
pub trait Robot {
    /// What can go wrong on this robot (a driver error, the simulator's physics).
    type Error: std::error::Error + Send + Sync + 'static;

    /// Runs the square scan: frames from its stops and the RFID reads along its path.
    fn scan(&mut self) -> Result<RobotScan, Self::Error>;

    /// Moves the wrist camera to `pose` and takes one frame there.
    fn observe(&mut self, pose: &CameraPose) -> Result<Observation, Self::Error>;

    /// Instance masks of `obs` (the frame [`Robot::observe`] just gave) made by a segmenter of
    /// the robot's own: a recorded scan's `frames/NNN.masks.png`, a learned segmenter. The
    /// default, `None`, has the perceiver segment the frame from depth.
    fn instance_masks(&mut self, _obs: &Observation) -> Result<Option<InstanceMasks>, Self::Error> {
        Ok(None)
    }

    /// Executes a top-down grasp (straight down over `grasp.centre_world`, the jaws opened to
    /// `grasp.opening_m` along `grasp.closing_axis_world()`, closing `grasp.depth_m` below the
    /// item's top), lifts, and says what came up.
    fn execute(&mut self, grasp: &TopDownGrasp) -> Result<GraspReport, Self::Error>;

    /// The catalog of tagged items (EPC → box), as the warehouse knows it.
    fn catalog(&self) -> Catalog;

    /// What to look for: the target's box and, when tagged, its EPC.
    fn target(&self) -> TargetSpec;

    /// The workspace box gridded at `resolution_m` metres per voxel.
    fn workspace(&self, resolution_m: f64) -> Result<Workspace, Self::Error>;

    /// The wrist camera's intrinsics.
    fn intrinsics(&self) -> &Intrinsics;

    /// The overview pose above the workspace.
    fn home(&self) -> CameraPose;

    /// The robot's clock since it started, seconds (motion time; the simulator's model).
    fn elapsed_s(&self) -> f64;

    /// Frames that never arrived so far (scan and steps). The default: none are ever lost.
    fn frames_dropped(&self) -> u64 {
        0
    }

    /// The scene's seed, for the log (a simulated robot's scene; 0 by default).
    fn scene_seed(&self) -> u64 {
        0
    }

    /// Faults injected into this robot on purpose, for the log (a simulator's `[faults]`;
    /// `"none"` by default). Never seen by the policy.
    fn injected_faults(&self) -> String {
        "none".to_owned()
    }
}
