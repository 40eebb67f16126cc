//! One closed-loop search (paper Algorithm 1 and §VII-C): scan (camera + RFID), localize the
//! tags, then repeat — choose a view, observe, update the map, perceive, decide, grasp — until
//! the target is lifted or a stopping rule ends the episode.
//!
//! Stopping rules: every grasp attempt is one action (a distractor, the target or a miss); the
//! episode fails at [`EpisodeRules::max_actions`] actions without the target, or after
//! [`EpisodeRules::max_empty_grasps`] consecutive grasps that lift nothing, or when the policy
//! finds nothing to grasp even from the overview pose.
//!
//! The planner receives only what a robot has: the frames with their poses, the RFID reads (as
//! tag estimates), the catalog, the target's description, and after each grasp whether
//! something came up and the tag the wrist antenna read from it. Only the [`Oracle`] reads the
//! ground truth, and it is labelled as such everywhere.

use crate::error::SimError;
use crate::grasp::{Grasp, GraspFailure, Lifted};
use crate::oracle::Oracle;
use crate::scenario::ScenarioSpec;
use crate::sim::Simulator;
use fusebot_core::grasp_success::GraspFeatures;
use fusebot_core::occupancy::{RfKernelModel, TargetKernelModel};
use fusebot_core::policy::{
    Action, Belief, Decision, POLICY_NAMES, Perceiver, Perception, Policy, PolicyError,
    PolicySettings, Step,
};
use fusebot_core::rf::{LocalizeParams, localize_all};
use fusebot_core::{CameraPose, Observation};
use nalgebra::Vector3;
use serde::Serialize;
use std::time::Instant;

pub use fusebot_core::config::EpisodeRules;
use fusebot_core::config::RunConfig;

/// Everything about a search that is not the scene, the policy or perception: the stopping
/// rules, the robot's map grid, how it localizes tags and turns them into RF kernels. Built
/// from a run configuration by [`SearchSettings::from_config`]; the default is the default
/// configuration's.
#[derive(Debug, Clone, PartialEq)]
pub struct SearchSettings {
    /// The stopping rules.
    pub rules: EpisodeRules,
    /// The RF kernel model of the occupancy distribution.
    pub rf_kernel: RfKernelModel,
    /// How the target's shape enters the occupancy distribution.
    pub target_kernel: TargetKernelModel,
    /// The voxel edge of the robot's map, metres (the scenario's workspace box, this grid).
    pub resolution_m: f64,
    /// The RFID localizers' settings.
    pub localize: LocalizeParams,
}

impl SearchSettings {
    /// The settings of a run configuration (`[episode]`, `[policy]`'s kernels, `[map]`,
    /// `[localize]`).
    pub fn from_config(config: &RunConfig) -> Self {
        Self {
            rules: config.episode,
            rf_kernel: config.policy.rf_kernel,
            target_kernel: config.policy.target_kernel,
            resolution_m: config.map.resolution_m,
            localize: config.localize.clone(),
        }
    }
}

impl Default for SearchSettings {
    fn default() -> Self {
        Self::from_config(&RunConfig::default())
    }
}

/// Who chooses the grasps: a policy, or the ground-truth oracle (a lower bound).
pub enum Contender {
    /// A robot-side policy.
    Policy(Box<dyn Policy>),
    /// The oracle; reads the simulator's ground truth.
    Oracle(Oracle),
}

/// Every contender name: the policies of `fusebot_core::policy` and `"oracle"`.
pub const CONTENDER_NAMES: [&str; 9] = [
    POLICY_NAMES[0],
    POLICY_NAMES[1],
    POLICY_NAMES[2],
    POLICY_NAMES[3],
    POLICY_NAMES[4],
    POLICY_NAMES[5],
    POLICY_NAMES[6],
    POLICY_NAMES[7],
    Oracle::NAME,
];

impl Contender {
    /// A contender by name (see [`CONTENDER_NAMES`]); `seed` drives the random policy.
    pub fn by_name(name: &str, seed: u64) -> Option<Self> {
        Self::by_name_with(name, seed, &PolicySettings::default())
    }

    /// A contender by name with the given policy settings.
    pub fn by_name_with(name: &str, seed: u64, settings: &PolicySettings) -> Option<Self> {
        if name == Oracle::NAME {
            return Some(Self::Oracle(Oracle));
        }
        fusebot_core::policy::by_name_with(name, seed, settings).map(Self::Policy)
    }

    /// Its name.
    pub fn name(&self) -> &'static str {
        match self {
            Self::Policy(p) => p.name(),
            Self::Oracle(_) => Oracle::NAME,
        }
    }
}

impl std::fmt::Debug for Contender {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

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
    /// The policy's decision (including the distribution).
    pub decide_ms: f64,
    /// Executing the grasp and re-settling the pile.
    pub execute_ms: f64,
}

impl StepTimings {
    /// The sum of two looks' timings.
    fn plus(self, o: StepTimings) -> StepTimings {
        StepTimings {
            observe_ms: self.observe_ms + o.observe_ms,
            map_ms: self.map_ms + o.map_ms,
            perceive_ms: self.perceive_ms + o.perceive_ms,
            decide_ms: self.decide_ms + o.decide_ms,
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
    /// Which test decided it ([`fusebot_core::vision::SightTest::describe`]): the colour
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
    /// it, without it for vision-only ones ([`Policy::uses_scan`]).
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
    /// The faults the scenario injected ([`crate::FaultSpec::name`]; `"none"`). Written for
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

/// An error while running an episode.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum EpisodeError {
    /// The simulator failed (scene drawing, physics).
    #[error(transparent)]
    Sim(#[from] SimError),
    /// The policy failed.
    #[error("policy {policy}: {source}")]
    Policy {
        /// The policy's name.
        policy: &'static str,
        /// What failed.
        source: PolicyError,
    },
    /// Perception failed on a frame.
    #[error("perception: {0}")]
    Perception(#[from] fusebot_core::vision::VisionError),
}

fn ms(t: Instant) -> f64 {
    t.elapsed().as_secs_f64() * 1e3
}

/// One look of a step: the pose, its frame, what perception made of it and the decision on it.
type Looked = (CameraPose, Observation, Perception, Decision);

/// The overview pose: above the scan square's centre at the scan's height, looking down.
pub fn home_pose(spec: &ScenarioSpec) -> CameraPose {
    CameraPose::looking_down(Vector3::new(0.0, 0.0, spec.scan.height_m))
}

/// Runs one episode of `contender` on the scene of `spec` (its seed). The same spec, contender
/// and perceiver give the same decisions and the same result (apart from compute timings).
pub fn run_episode(
    spec: &ScenarioSpec,
    contender: &mut Contender,
    perceiver: &Perceiver,
    settings: &SearchSettings,
    observer: &mut dyn EpisodeObserver,
) -> Result<EpisodeResult, EpisodeError> {
    let sim = Simulator::new(spec)?;
    run_episode_in(sim, contender, perceiver, settings, observer)
}

/// Runs one episode in a scene already built (e.g. [`Simulator::arranged`]).
pub fn run_episode_in(
    mut sim: Simulator,
    contender: &mut Contender,
    perceiver: &Perceiver,
    settings: &SearchSettings,
    observer: &mut dyn EpisodeObserver,
) -> Result<EpisodeResult, EpisodeError> {
    let rules = &settings.rules;
    let started = Instant::now();
    let name = contender.name();
    let spec = sim.spec().clone();
    let scan = sim.scan()?;
    let scan_time_s = sim.elapsed_s();
    let config = sim.scan_config_at(settings.resolution_m)?;
    let target = sim.target_spec();
    let n_tags = sim.catalog().len();
    let mut belief = Belief::new(
        config.workspace,
        config.max_range,
        sim.catalog(),
        target.clone(),
    )
    .with_rf_kernel(settings.rf_kernel)
    .with_target_kernel(settings.target_kernel)
    .with_repeat_avoidance(rules.avoid_repeated_grasps);
    for obs in &scan.observations {
        belief.integrate(obs);
    }
    let tags = localize_all(&scan.reads, &config.workspace, &settings.localize).estimates();
    let n_localized = tags.len();
    // What the robot can tell it could not use: catalog tags it never heard, and tags it
    // heard but could not localize.
    let heard: std::collections::BTreeSet<&str> =
        scan.reads.iter().map(|r| r.epc.0.as_str()).collect();
    let catalog = sim.catalog();
    let tags_unread: Vec<String> = catalog
        .iter()
        .map(|item| item.epc.0.clone())
        .filter(|e| !heard.contains(e.as_str()))
        .collect();
    let tags_not_localized: Vec<String> = heard
        .iter()
        .filter(|e| !tags.iter().any(|t| t.epc.0 == **e))
        .map(|e| (*e).to_owned())
        .collect();
    let home = home_pose(&spec);
    observer.header(&EpisodeHeader {
        kind: "episode",
        policy: name,
        scene_seed: spec.seed,
        grasp_model: perceiver.grasp_model().name(),
        grasp_scoring: perceiver.scoring().name(),
        rf_kernel: settings.rf_kernel.name(),
        target_kernel: settings.target_kernel.name(),
        scan_frames: scan.observations.len(),
        scan_frames_dropped: scan.frames_dropped,
        rfid_reads: scan.reads.len(),
        tags_unread,
        tags_not_localized,
        faults: sim.faults().name(),
        tags: tags
            .iter()
            .map(|t| {
                let p = t.position;
                (t.epc.0.clone(), [p.x, p.y, p.z])
            })
            .collect(),
        target_dims_m: target.dims.sides(),
        target_epc: target.epc.as_ref().map(|e| e.0.clone()),
        home: LoggedPose::from(&home),
    });
    belief.set_tags(tags);

    let policy_error = |source| EpisodeError::Policy {
        policy: name,
        source,
    };
    let mut actions = 0u32;
    let mut empty = 0u32;
    let mut step = 0u32;
    let failure = loop {
        if actions >= rules.max_actions {
            break Some(EpisodeFailure::MaxActions);
        }
        if empty >= rules.max_empty_grasps {
            break Some(EpisodeFailure::EmptyGrasps);
        }
        step += 1;
        let dropped_before = sim.frames_dropped();
        let mut pose = match contender {
            Contender::Policy(p) => p
                .view(&belief, &home, sim.intrinsics())
                .map_err(policy_error)?,
            Contender::Oracle(o) => o.view(&sim, &home),
        };
        // Look, perceive, decide; a policy that finds nothing to grasp from a moved view gets
        // one more look from the overview pose, and so does one that asks to look for the
        // target from there (`Policy::looks_from_home_for_target`): it acts on the overview's
        // frame when that shows the target and gives a grasp, else on the moved view's.
        let look_for_target = match contender {
            Contender::Policy(p) => p.looks_from_home_for_target(),
            Contender::Oracle(_) => false,
        };
        let mut moved: Option<Looked> = None;
        let mut looks = 0u32;
        let mut spent = StepTimings::default();
        let (pose, obs, perception, decision) = loop {
            looks += 1;
            let mut timings = StepTimings::default();
            let t = Instant::now();
            let obs = sim.observe(&pose);
            timings.observe_ms = ms(t);
            let t = Instant::now();
            belief.integrate(&obs);
            timings.map_ms = ms(t);
            let t = Instant::now();
            let perception = perceiver.perceive(&obs, &belief)?;
            timings.perceive_ms = ms(t);
            let t = Instant::now();
            let s = Step {
                belief: &belief,
                observation: &obs,
                perception: &perception,
            };
            let decision = match contender {
                Contender::Policy(p) => p.decide(&s).map_err(policy_error)?,
                Contender::Oracle(o) => o.decide(&sim, &s),
            };
            timings.decide_ms = ms(t);
            spent = spent.plus(timings);
            if pose != home {
                let has_grasp = decision.grasp().is_some();
                if !has_grasp || (look_for_target && !perception.detection.in_sight) {
                    if has_grasp {
                        moved = Some((pose, obs, perception, decision));
                    }
                    pose = home;
                    continue;
                }
            }
            // The overview's frame wins over the moved view's only when it shows the target
            // and gives a grasp.
            let overview_acts = perception.detection.in_sight && decision.grasp().is_some();
            if let Some(first) = moved.take()
                && !overview_acts
            {
                break first;
            }
            break (pose, obs, perception, decision);
        };
        let mut record = StepRecord {
            kind: "step",
            step,
            view: LoggedPose::from(&pose),
            masks_found: perception.masks.count(),
            target_in_sight: perception.detection.in_sight,
            target_test: perception.detection.test.describe(),
            repeats_ruled_out: perception.repeats_ruled_out.clone(),
            reason: decision.reason.clone(),
            grasp: None,
            lifted: None,
            grasp_failure: None,
            lifted_tag: None,
            masks: decision
                .masks
                .iter()
                .map(|m| LoggedMask {
                    label: m.label,
                    pixels: m.pixels,
                    score: m.score,
                    grasp_quality: m.grasp_quality,
                    target_pixels: m.target_pixels,
                })
                .collect(),
            distribution_peak: belief.distribution().ok().map(|(d, _)| {
                let (v, p) = d.argmax();
                let c = d.grid().spec().centre(v);
                ([c.x, c.y, c.z], p as f64)
            }),
            robot_time_s: 0.0,
            looks,
            frames_dropped: sim.frames_dropped() - dropped_before,
            depth_missing: missing_fraction(&obs),
            timings: spent,
        };
        let mut outcome_lifted = None;
        if let Action::Grasp(g) = &decision.action {
            let t = Instant::now();
            let outcome = sim.execute(&Grasp {
                point_world: g.position_world,
                angle_rad: g.yaw_rad,
                opening_m: g.opening_m,
            })?;
            record.timings.execute_ms = ms(t);
            actions += 1;
            let p = g.position_world;
            record.grasp = Some(LoggedGrasp {
                label: g.label,
                pixel: [g.pixel.u, g.pixel.v],
                quality: g.pixel.quality as f64,
                position: [p.x, p.y, p.z],
                yaw_rad: g.yaw_rad,
                opening_m: g.opening_m,
                feasible: g.label.map(|l| perception.is_feasible(l)),
                features: g.label.and_then(|l| perception.features_of(l).copied()),
            });
            record.lifted = Some(match outcome.lifted {
                Lifted::Nothing => "nothing",
                Lifted::Distractor => "distractor",
                Lifted::Target => "target",
            });
            record.grasp_failure = outcome.failure.map(failure_name);
            record.lifted_tag = outcome.lifted_tag.as_ref().map(|e| e.0.clone());
            if outcome.lifted == Lifted::Nothing {
                empty += 1;
            } else {
                empty = 0;
            }
            if let Some(epc) = &outcome.lifted_tag {
                belief.remove_tag(epc);
            }
            belief.record_grasp_outcome(g, outcome.lifted != Lifted::Nothing);
            outcome_lifted = Some(outcome.lifted);
        }
        record.robot_time_s = sim.elapsed_s();
        observer.step(&StepView {
            record: &record,
            observation: &obs,
            perception: &perception,
            belief: &belief,
            decision: &decision,
        });
        match outcome_lifted {
            Some(Lifted::Target) => break None,
            Some(_) => {}
            None => break Some(EpisodeFailure::NoGrasp),
        }
    };
    // A vision-only policy's robot would not have scanned: its time starts at the overview.
    let uses_scan = match contender {
        Contender::Policy(p) => p.uses_scan(),
        Contender::Oracle(_) => true,
    };
    let charged_scan_s = if uses_scan { scan_time_s } else { 0.0 };
    Ok(EpisodeResult {
        kind: "result",
        policy: name,
        scene_seed: spec.seed,
        success: failure.is_none(),
        actions,
        failure,
        time_s: sim.elapsed_s() - scan_time_s + charged_scan_s,
        scan_time_s: charged_scan_s,
        n_tags,
        n_localized,
        target_tagged: target.epc.is_some(),
        compute_s: started.elapsed().as_secs_f64(),
    })
}

/// The fraction of a frame's pixels without a usable depth reading.
fn missing_fraction(obs: &Observation) -> f64 {
    let d = obs.depth.as_slice();
    let missing = d.iter().filter(|v| !(v.is_finite() && **v > 0.0)).count();
    missing as f64 / d.len().max(1) as f64
}

/// The simulator's reason for an empty grasp, as a short name.
pub fn failure_name(f: GraspFailure) -> String {
    match f {
        GraspFailure::NothingThere => "nothing_there".into(),
        GraspFailure::TooWide { width_m } => format!("too_wide ({width_m:.3} m)"),
        GraspFailure::OffCentre => "off_centre".into(),
        GraspFailure::JawBlocked => "jaw_blocked".into(),
        GraspFailure::Buried { load_ratio } => format!("buried (load ratio {load_ratio:.2})"),
        GraspFailure::Slipped => "slipped".into(),
    }
}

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
