//! The search's log: the episode header, one [`StepRecord`] per decision, the
//! [`EpisodeResult`], and the [`EpisodeObserver`] that receives them (JSON Lines in
//! [`EpisodeLog`]). docs/formats.md ("Episode logs") documents every field.

use crate::geometry::CameraPose;
use crate::grasp_success::GraspFeatures;
use crate::observation::Observation;
use crate::policy::{Belief, Decision, Perception};
use serde::Serialize;

/// Why an episode failed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum EpisodeFailure {
    /// `max_actions` grasps without the target.
    MaxActions,
    /// `max_empty_grasps` consecutive grasps lifted nothing.
    EmptyGrasps,
    /// The policy found nothing to grasp, even from the overview pose.
    NoGrasp,
}

impl EpisodeFailure {
    /// The name used in results (`"max_actions"`, `"empty_grasps"`, `"no_grasp"`).
    pub fn name(self) -> &'static str {
        match self {
            Self::MaxActions => "max_actions",
            Self::EmptyGrasps => "empty_grasps",
            Self::NoGrasp => "no_grasp",
        }
    }
}

/// A pose in the log: camera centre (world, metres) and `T_world_camera`'s rotation.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct LoggedPose {
    /// Camera centre, world frame, metres.
    pub translation: [f64; 3],
    /// Rotation camera → world as a quaternion `[x, y, z, w]`.
    pub rotation_xyzw: [f64; 4],
}

impl From<&CameraPose> for LoggedPose {
    fn from(p: &CameraPose) -> Self {
        let t = p.isometry().translation.vector;
        let q = p.isometry().rotation;
        Self {
            translation: [t.x, t.y, t.z],
            rotation_xyzw: [q.i, q.j, q.k, q.w],
        }
    }
}

/// The grasp of one step as executed.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct LoggedGrasp {
    /// The mask it was meant to take.
    pub label: Option<u16>,
    /// Pixel `[u, v]` of the grasp centre in the step's frame.
    pub pixel: [usize; 2],
    /// Grasp quality at that pixel.
    pub quality: f64,
    /// Grasp centre, world frame, metres.
    pub position: [f64; 3],
    /// Closing-axis angle about world +z from +x, radians.
    pub yaw_rad: f64,
    /// Jaw opening, metres.
    pub opening_m: f64,
    /// Whether the mask's grasp passed the geometric check (jaws clear, chord fits, nothing
    /// lying on it); `null` when the grasp was not planned on a mask.
    pub feasible: Option<bool>,
    /// What the robot saw of the grasp (the grasp-success model's inputs); `null` when the
    /// grasp was not planned on a mask.
    pub features: Option<GraspFeatures>,
}

/// One mask's rating in the log.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct LoggedMask {
    /// Label in the step's mask image.
    pub label: u16,
    /// Pixels.
    pub pixels: usize,
    /// The policy's score (`null` if the policy does not score masks).
    pub score: Option<f64>,
    /// Best grasp quality in the mask.
    pub grasp_quality: f64,
    /// Target-coloured pixels in the mask.
    pub target_pixels: usize,
}

/// Wall-clock compute of one step, milliseconds (not deterministic; not part of any result).
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct StepTimings {
    /// Rendering the frame.
    pub observe_ms: f64,
    /// Integrating it into the map.
    pub map_ms: f64,
    /// Segmentation, grasp maps, target detection.
    pub perceive_ms: f64,
    /// The policy's decision (including the distribution and the grasps it read).
    pub decide_ms: f64,
    /// Rating, for the log, every mask the decision did not need.
    pub log_ms: f64,
    /// Executing the grasp and re-settling the pile.
    pub execute_ms: f64,
}

impl StepTimings {
    /// The sum of two looks' timings.
    pub(crate) fn plus(self, o: StepTimings) -> StepTimings {
        StepTimings {
            observe_ms: self.observe_ms + o.observe_ms,
            map_ms: self.map_ms + o.map_ms,
            perceive_ms: self.perceive_ms + o.perceive_ms,
            decide_ms: self.decide_ms + o.decide_ms,
            log_ms: self.log_ms + o.log_ms,
            execute_ms: self.execute_ms + o.execute_ms,
        }
    }
}

/// One step of the JSON Lines log.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct StepRecord {
    /// `"step"`.
    #[serde(rename = "type")]
    pub kind: &'static str,
    /// Step number from 1.
    pub step: u32,
    /// Where the camera looked from.
    pub view: LoggedPose,
    /// Instance masks in the frame.
    pub masks_found: usize,
    /// Whether the target colour was in sight.
    pub target_in_sight: bool,
    /// Which test decided it ([`crate::vision::SightTest::describe`]): the colour
    /// test and the size check, with what the check dropped.
    pub target_test: String,
    /// Masks whose grasp repeated a grasp that lifted nothing since something was last lifted,
    /// and so counted as infeasible (`[episode] avoid_repeated_grasps`; empty when off).
    pub repeats_ruled_out: Vec<u16>,
    /// The policy's reason.
    pub reason: String,
    /// The grasp executed (`null` when the policy stopped).
    pub grasp: Option<LoggedGrasp>,
    /// `"nothing"`, `"distractor"` or `"target"` (`null` when no grasp was made).
    pub lifted: Option<&'static str>,
    /// Why the grasp lifted nothing (the simulator's reason).
    pub grasp_failure: Option<String>,
    /// EPC read from the lifted item.
    pub lifted_tag: Option<String>,
    /// Every mask's rating.
    pub masks: Vec<LoggedMask>,
    /// The occupancy distribution's most probable voxel centre (world, metres) and its
    /// probability, when the distribution exists.
    pub distribution_peak: Option<([f64; 3], f64)>,
    /// Robot time so far, seconds.
    pub robot_time_s: f64,
    /// Frames taken this step: 1, or 2 when the robot also looked from the overview pose (the
    /// moved view had nothing to grasp, or did not show the target to a policy that looks for
    /// it from there). Every frame is integrated into the map; `view` is the frame acted on.
    pub looks: u32,
    /// Frames lost this step and taken again (the `dropped_frames` fault).
    pub frames_dropped: u64,
    /// The fraction of the acted-on frame's pixels without a depth reading.
    pub depth_missing: f64,
    /// Compute timings, summed over the step's looks.
    pub timings: StepTimings,
}

/// The outcome of one episode.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct EpisodeResult {
    /// `"result"`.
    #[serde(rename = "type")]
    pub kind: &'static str,
    /// The contender's name.
    pub policy: &'static str,
    /// The scene seed.
    pub scene_seed: u64,
    /// Whether the target was lifted.
    pub success: bool,
    /// Grasp attempts.
    pub actions: u32,
    /// Why it failed (`null` on success).
    pub failure: Option<EpisodeFailure>,
    /// Robot motion time, seconds (paper Table II): including the scan for policies that use
    /// it, without it for vision-only ones ([`crate::policy::Policy::uses_scan`]).
    pub time_s: f64,
    /// Time of the scan charged to this policy, seconds (0 for vision-only policies).
    pub scan_time_s: f64,
    /// Tagged items in the scene (including a tagged target).
    pub n_tags: usize,
    /// Tags the robot localized.
    pub n_localized: usize,
    /// Whether the target carries a tag.
    pub target_tagged: bool,
    /// Wall-clock compute of the whole episode, seconds.
    pub compute_s: f64,
}

/// The episode's first log line: what the robot knew after the scan.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct EpisodeHeader {
    /// `"episode"`.
    #[serde(rename = "type")]
    pub kind: &'static str,
    /// The contender's name.
    pub policy: &'static str,
    /// The scene seed.
    pub scene_seed: u64,
    /// The grasp model of the perception.
    pub grasp_model: &'static str,
    /// How `g_i` is scored (`"raw"` or the calibrated model's name).
    pub grasp_scoring: String,
    /// The RF kernel model of the distribution.
    pub rf_kernel: &'static str,
    /// The target kernel model of the distribution.
    pub target_kernel: &'static str,
    /// Frames of the scan (those that arrived).
    pub scan_frames: usize,
    /// Scan frames that never arrived (the `dropped_frames` fault).
    pub scan_frames_dropped: usize,
    /// RFID reads of the scan.
    pub rfid_reads: usize,
    /// Catalog EPCs of which the scan gave no read.
    pub tags_unread: Vec<String>,
    /// EPCs the scan read but could not localize.
    pub tags_not_localized: Vec<String>,
    /// The faults the scenario injected (the robot's [`super::Robot::injected_faults`]; `"none"`). Written for
    /// the experimenter; the policy never sees it.
    pub faults: String,
    /// Localized tags: EPC and world position (metres).
    pub tags: Vec<(String, [f64; 3])>,
    /// The target's bounding-box sides, metres.
    pub target_dims_m: [f64; 3],
    /// The target's EPC when tagged.
    pub target_epc: Option<String>,
    /// The overview pose.
    pub home: LoggedPose,
}

/// What an observer of the episode sees at each step (for pictures and logs).
pub struct StepView<'a> {
    /// The step's record.
    pub record: &'a StepRecord,
    /// The frame the decision was made on.
    pub observation: &'a Observation,
    /// Its perception.
    pub perception: &'a Perception,
    /// The belief the decision was made with.
    pub belief: &'a Belief,
    /// The decision.
    pub decision: &'a Decision,
}

/// Receives the episode's log lines and step views.
pub trait EpisodeObserver {
    /// After the scan and localization.
    fn header(&mut self, _header: &EpisodeHeader) {}
    /// After each step.
    fn step(&mut self, _view: &StepView<'_>) {}
}

/// An observer that keeps nothing.
impl EpisodeObserver for () {}

/// An observer that keeps the episode's JSON Lines log: the header, one line per step and,
/// after [`EpisodeLog::finish`], the result.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct EpisodeLog {
    /// The lines so far, without newlines.
    pub lines: Vec<String>,
}

impl EpisodeLog {
    /// Appends the result line.
    pub fn finish(&mut self, result: &EpisodeResult) {
        self.lines
            .push(serde_json::to_string(result).expect("a result always serializes"));
    }

    /// The whole log as text, one JSON object per line.
    pub fn text(&self) -> String {
        let mut s = self.lines.join("\n");
        s.push('\n');
        s
    }
}

impl EpisodeObserver for EpisodeLog {
    fn header(&mut self, header: &EpisodeHeader) {
        self.lines
            .push(serde_json::to_string(header).expect("a header always serializes"));
    }

    fn step(&mut self, view: &StepView<'_>) {
        self.lines
            .push(serde_json::to_string(view.record).expect("a step always serializes"));
    }
}

/// Forwards to two observers.
pub struct Both<'a>(
    pub &'a mut dyn EpisodeObserver,
    pub &'a mut dyn EpisodeObserver,
);

impl EpisodeObserver for Both<'_> {
    fn header(&mut self, header: &EpisodeHeader) {
        self.0.header(header);
        self.1.header(header);
    }

    fn step(&mut self, view: &StepView<'_>) {
        self.0.step(view);
        self.1.step(view);
    }
}
