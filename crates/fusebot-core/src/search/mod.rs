//! The closed-loop search (paper Algorithm 1 and §VII-C) on any [`Robot`]: scan (camera +
//! RFID), localize the tags, then repeat — choose a view, observe, update the map, perceive,
//! decide, grasp — until the target is lifted or a stopping rule ends the search.
//!
//! Stopping rules ([`crate::config::EpisodeRules`]): every grasp attempt is one action (a
//! distractor, the target or a miss); the search fails at `max_actions` actions without the
//! target, or after `max_empty_grasps` consecutive grasps that lift nothing, or when the
//! chooser finds nothing to grasp even from the overview pose. A tag read from a lifted item is
//! forgotten (its item has left the scene).
//!
//! The chooser receives only what a robot has: the frames with their poses, the RFID reads (as
//! tag estimates), the catalog, the target's description, and after each grasp whether
//! something came up and the tag the wrist antenna read from it.
//!
//! ```
//! # use fusebot_core::search::*;
//! # fn demo<R: Robot>(robot: &mut R) -> Result<(), SearchError<R::Error>> {
//! use fusebot_core::policy::{Perceiver, by_name};
//! use fusebot_core::vision::VisionSettings;
//! use fusebot_core::vision::grasp::{AnalyticParams, GraspEstimator};
//! let mut policy = by_name("fusebot", 0).expect("a policy");
//! let estimator = GraspEstimator::Analytic(AnalyticParams::default());
//! let perceiver = Perceiver::new(VisionSettings::default(), estimator);
//! let result = run_search(robot, &mut policy, &perceiver, &SearchSettings::default(), &mut ())?;
//! println!("{} in {} actions", if result.success { "found" } else { "not found" }, result.actions);
//! # Ok(()) }
//! ```

mod chooser;
mod log;
mod robot;
mod settings;

pub use chooser::Chooser;
pub use log::{
    Both, EpisodeFailure, EpisodeHeader, EpisodeLog, EpisodeObserver, EpisodeResult, LoggedGrasp,
    LoggedMask, LoggedPose, StepRecord, StepTimings, StepView,
};
pub use robot::{GraspReport, Lifted, Robot, RobotScan, Workspace};
pub use settings::SearchSettings;

use crate::io::{TargetSpec, UnlocalizedTag};
use crate::policy::{Action, Belief, Decision, Perceiver, Perception, PolicyError, Step};
use crate::rf::localize_all;
use crate::vision::VisionError;
use crate::{CameraPose, Observation};
use std::collections::BTreeSet;
use std::time::Instant;

/// An error while searching.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum SearchError<E: std::error::Error + 'static> {
    /// The robot failed (a driver, the simulator's physics).
    #[error(transparent)]
    Robot(E),
    /// The chooser failed.
    #[error("policy {policy}: {source}")]
    Policy {
        /// The chooser's name.
        policy: &'static str,
        /// What failed.
        source: PolicyError,
    },
    /// Perception failed on a frame.
    #[error("perception: {0}")]
    Perception(#[from] VisionError),
}

fn ms(t: Instant) -> f64 {
    t.elapsed().as_secs_f64() * 1e3
}

/// One look of a step: the pose, its frame, what perception made of it and the decision on it.
type Looked = (CameraPose, Observation, Perception, Decision);

/// The fraction of a frame's pixels without a usable depth reading.
fn missing_fraction(obs: &Observation) -> f64 {
    let d = obs.depth.as_slice();
    let missing = d
        .iter()
        .filter(|v| !crate::DepthImage::is_valid(**v))
        .count();
    missing as f64 / d.len().max(1) as f64
}

/// The search after its scan: the belief holding the scan's frames and tags, the overview
/// pose, and what the result reports.
struct Started {
    belief: Belief,
    home: CameraPose,
    scan_time_s: f64,
    scene_seed: u64,
    target: TargetSpec,
    n_tags: usize,
    n_localized: usize,
    unlocalized: Vec<UnlocalizedTag>,
}

/// Scans, builds the belief from the scan's frames, localizes the tags (or takes the robot's
/// own estimates, [`RobotScan::tags`]) and reports the header to `observer`.
fn start<R, C>(
    robot: &mut R,
    chooser: &C,
    perceiver: &Perceiver,
    settings: &SearchSettings,
    observer: &mut dyn EpisodeObserver,
) -> Result<Started, SearchError<R::Error>>
where
    R: Robot + ?Sized,
    C: Chooser<R> + ?Sized,
{
    let scan = robot.scan().map_err(SearchError::Robot)?;
    let scan_time_s = robot.elapsed_s();
    let workspace = robot
        .workspace(settings.resolution_m)
        .map_err(SearchError::Robot)?;
    let target = robot.target();
    let catalog = robot.catalog();
    let n_tags = catalog.len();
    let mut belief = Belief::new(
        workspace.grid,
        workspace.max_range_m,
        catalog.clone(),
        target.clone(),
    )
    .with_rf_kernel(settings.rf_kernel)
    .with_target_kernel(settings.target_kernel)
    .with_repeat_avoidance(settings.rules.avoid_repeated_grasps)
    .with_unheld_replanning(settings.rules.replan_unheld_repeats);
    for obs in &scan.observations {
        belief.integrate(obs);
    }
    let (tags, unlocalized) = match scan.tags {
        Some(tags) => (tags, Vec::new()),
        None => {
            let doc = localize_all(&scan.reads, &workspace.grid, &settings.localize);
            (doc.estimates(), doc.unlocalized)
        }
    };
    let n_localized = tags.len();
    // What the robot can tell it could not use: catalog tags it never heard, and tags it
    // heard but could not localize.
    let heard: BTreeSet<&str> = scan.reads.iter().map(|r| r.epc.0.as_str()).collect();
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
    let home = robot.home();
    let scene_seed = robot.scene_seed();
    observer.header(&EpisodeHeader {
        kind: "episode",
        policy: chooser.name(),
        scene_seed,
        grasp_model: perceiver.grasp_model().name(),
        grasp_scoring: perceiver.scoring().name(),
        rf_kernel: settings.rf_kernel.name(),
        target_kernel: settings.target_kernel.name(),
        scan_frames: scan.observations.len(),
        scan_frames_dropped: scan.frames_dropped,
        rfid_reads: scan.reads.len(),
        tags_unread,
        tags_not_localized,
        faults: robot.injected_faults(),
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
    Ok(Started {
        belief,
        home,
        scan_time_s,
        scene_seed,
        target,
        n_tags,
        n_localized,
        unlocalized,
    })
}

/// What one step's looks made: how many looks, the time they took, and the look acted on.
struct StepLooks {
    looks: u32,
    spent: StepTimings,
    acted_on: Looked,
}

/// One step's looking and deciding: the chooser's view, a frame from it, the map updated,
/// perception and the decision. A chooser that finds nothing to grasp from a moved view gets
/// one more look from the overview pose, and so does one that asks to look for the target from
/// there (`Policy::looks_from_home_for_target`) when the moved view does not show the target in
/// a mask (`Perception::target_located`): it acts on the overview's frame when that gives a
/// grasp and shows the target in a mask, or in sight where the moved view did not, else on the
/// moved view's. A decision to grasp the target's mask where the image's border cuts it (the
/// mask shows part of the target, and its grasp is planned on that part) gets one more look,
/// from straight above the target's mask ([`crate::policy::TargetSighting::view`]), and the
/// step acts on that frame when it gives a grasp, else on the cut one. Every chooser is
/// treated alike; the extra looks cost camera time, never a grasp.
fn look_and_decide<R, C>(
    robot: &mut R,
    chooser: &mut C,
    perceiver: &Perceiver,
    belief: &mut Belief,
    home: &CameraPose,
) -> Result<StepLooks, SearchError<R::Error>>
where
    R: Robot + ?Sized,
    C: Chooser<R> + ?Sized,
{
    let name = chooser.name();
    let policy_error = |source| SearchError::Policy {
        policy: name,
        source,
    };
    let look_for_target = chooser.looks_from_home_for_target();
    let maps_read = chooser.reads_grasp_maps();
    let mut pose = chooser.view(robot, belief, home).map_err(policy_error)?;
    let mut moved: Option<Looked> = None;
    let mut cut: Option<Looked> = None;
    let mut looks = 0u32;
    let mut spent = StepTimings::default();
    loop {
        looks += 1;
        let mut timings = StepTimings::default();
        let t = Instant::now();
        let obs = robot.observe(&pose).map_err(SearchError::Robot)?;
        timings.observe_ms = ms(t);
        let t = Instant::now();
        belief.integrate(&obs);
        timings.map_ms = ms(t);
        let t = Instant::now();
        let masks = robot.instance_masks(&obs).map_err(SearchError::Robot)?;
        let perception = perceiver.perceive_with(&obs, belief, maps_read, masks)?;
        belief.record_sighting(&perception);
        timings.perceive_ms = ms(t);
        let t = Instant::now();
        let s = Step {
            belief,
            observation: &obs,
            perception: &perception,
        };
        let decision = chooser.decide(robot, &s).map_err(policy_error)?;
        timings.decide_ms = ms(t);
        spent = spent.plus(timings);
        if let Some(first) = cut.take() {
            // The look over a target the border cut.
            let acted_on = match decision.grasp() {
                Some(_) => (pose, obs, perception, decision),
                None => first,
            };
            return Ok(StepLooks {
                looks,
                spent,
                acted_on,
            });
        }
        if grasps_a_target_cut_by_the_border(&perception, &decision)
            && let Some(over) = belief.target_sighting().view(home)
            && over != pose
        {
            cut = Some((pose, obs, perception, decision));
            moved = None;
            pose = over;
            continue;
        }
        if pose != *home {
            let has_grasp = decision.grasp().is_some();
            if !has_grasp || (look_for_target && !perception.target_located()) {
                if has_grasp {
                    moved = Some((pose, obs, perception, decision));
                }
                pose = *home;
                continue;
            }
        }
        // The overview's frame wins over the moved view's only when it gives a grasp and
        // shows the target in a mask, or in sight where the moved view did not show it.
        let overview_acts = |first: &Perception| {
            decision.grasp().is_some()
                && (perception.target_located()
                    || (perception.detection.in_sight && !first.detection.in_sight))
        };
        let acted_on = match moved.take() {
            Some(first) if !overview_acts(&first.2) => first,
            _ => (pose, obs, perception, decision),
        };
        return Ok(StepLooks {
            looks,
            spent,
            acted_on,
        });
    }
}

/// Whether `decision` grasps the target's mask ([`crate::policy::target_mask`]) and the
/// image's border cuts that mask.
fn grasps_a_target_cut_by_the_border(perception: &Perception, decision: &Decision) -> bool {
    decision.grasp().and_then(|g| g.label).is_some_and(|l| {
        crate::policy::target_mask(perception) == Some(l)
            && perception.features_of(l).is_some_and(|f| f.at_image_border)
    })
}

/// The first step of a search up to its decision, nothing executed: what a planner on a
/// recorded scan runs ([`crate::plan`]).
#[derive(Debug)]
pub struct PlannedStep {
    /// The belief after the scan and the step's frames (map, tags, catalog, target).
    pub belief: Belief,
    /// The pose of the frame acted on, `T_world_camera`.
    pub view: CameraPose,
    /// The frame acted on.
    pub observation: Observation,
    /// What perception made of it.
    pub perception: Perception,
    /// The decision on it; its grasp is not executed.
    pub decision: Decision,
    /// The tags heard but not localized, with why.
    pub unlocalized: Vec<UnlocalizedTag>,
}

/// Runs the scan and the first step of a search of `chooser` on `robot` up to the decision,
/// and executes nothing: the scan, map, perception and decision of [`run_search`]'s first
/// step. A robot that cannot move or grasp (a replay of a recorded scan) can run it.
pub fn plan_step<R, C>(
    robot: &mut R,
    chooser: &mut C,
    perceiver: &Perceiver,
    settings: &SearchSettings,
) -> Result<PlannedStep, SearchError<R::Error>>
where
    R: Robot + ?Sized,
    C: Chooser<R> + ?Sized,
{
    let Started {
        mut belief,
        home,
        unlocalized,
        ..
    } = start(robot, chooser, perceiver, settings, &mut ())?;
    let StepLooks { acted_on, .. } =
        look_and_decide(robot, chooser, perceiver, &mut belief, &home)?;
    let (view, observation, perception, decision) = acted_on;
    Ok(PlannedStep {
        belief,
        view,
        observation,
        perception,
        decision,
        unlocalized,
    })
}

/// Runs one search of `chooser` on `robot`, reporting the header and every step to `observer`.
/// The same robot state, chooser and perceiver give the same decisions and the same result
/// (apart from compute timings).
pub fn run_search<R, C>(
    robot: &mut R,
    chooser: &mut C,
    perceiver: &Perceiver,
    settings: &SearchSettings,
    observer: &mut dyn EpisodeObserver,
) -> Result<EpisodeResult, SearchError<R::Error>>
where
    R: Robot + ?Sized,
    C: Chooser<R> + ?Sized,
{
    let rules = &settings.rules;
    let started = Instant::now();
    let name = chooser.name();
    let Started {
        mut belief,
        home,
        scan_time_s,
        scene_seed,
        target,
        n_tags,
        n_localized,
        ..
    } = start(robot, chooser, perceiver, settings, observer)?;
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
        let dropped_before = robot.frames_dropped();
        let StepLooks {
            looks,
            spent,
            acted_on: (pose, obs, mut perception, decision),
        } = look_and_decide(robot, chooser, perceiver, &mut belief, &home)?;
        let mut record = StepRecord {
            kind: "step",
            step,
            view: LoggedPose::from(&pose),
            masks_found: perception.masks.count(),
            target_in_sight: perception.detection.in_sight,
            target_test: perception.target_test(),
            repeats_ruled_out: perception.repeats_ruled_out.clone(),
            reason: decision.reason.clone(),
            grasp: None,
            lifted: None,
            grasp_failure: None,
            lifted_tag: None,
            masks: Vec::new(),
            distribution_peak: belief.distribution().ok().map(|(d, _)| {
                let (v, p) = d.argmax();
                let c = d.grid().spec().centre(v);
                ([c.x, c.y, c.z], p as f64)
            }),
            robot_time_s: 0.0,
            looks,
            frames_dropped: robot.frames_dropped() - dropped_before,
            depth_missing: missing_fraction(&obs),
            timings: spent,
        };
        // The log rates every mask, after the decision: the grasps the decision did not read
        // are evaluated here.
        let t = Instant::now();
        record.masks = decision
            .masks
            .iter()
            .map(|m| LoggedMask {
                label: m.label,
                pixels: m.pixels,
                score: m.score,
                grasp_quality: perception.grasp_quality(m.label),
                target_pixels: m.target_pixels,
            })
            .collect();
        record.timings.log_ms = ms(t);
        let mut outcome_lifted = None;
        if let Action::Grasp(g) = &decision.action {
            // The log keeps the map quality of the mask grasped, with or without maps.
            if let Some(l) = g.label {
                perceiver.fill_map_quality(&obs, &mut perception, l)?;
            }
            let t = Instant::now();
            let report = robot.execute(&g.grasp).map_err(SearchError::Robot)?;
            record.timings.execute_ms = ms(t);
            actions += 1;
            let p = g.grasp.centre_world;
            record.grasp = Some(LoggedGrasp {
                label: g.label,
                pixel: [g.pixel.u, g.pixel.v],
                quality: g.pixel.quality as f64,
                position: [p.x, p.y, p.z],
                yaw_rad: g.grasp.yaw_rad,
                opening_m: g.grasp.opening_m,
                feasible: g.label.map(|l| perception.is_feasible(l)),
                features: g.label.and_then(|l| perception.features_of(l).copied()),
            });
            record.lifted = Some(report.lifted.name());
            record.grasp_failure = report.failure.clone();
            record.lifted_tag = report.tag.as_ref().map(|e| e.0.clone());
            if report.lifted == Lifted::Nothing {
                empty += 1;
            } else {
                empty = 0;
            }
            if let Some(epc) = &report.tag {
                belief.remove_tag(epc);
            }
            belief.record_grasp_report(g, report.lifted != Lifted::Nothing, report.held);
            outcome_lifted = Some(report.lifted);
        }
        record.robot_time_s = robot.elapsed_s();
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
    let charged_scan_s = if chooser.uses_scan() {
        scan_time_s
    } else {
        0.0
    };
    Ok(EpisodeResult {
        kind: "result",
        policy: name,
        scene_seed,
        success: failure.is_none(),
        actions,
        failure,
        time_s: robot.elapsed_s() - scan_time_s + charged_scan_s,
        scan_time_s: charged_scan_s,
        n_tags,
        n_localized,
        target_tagged: target.epc.is_some(),
        compute_s: started.elapsed().as_secs_f64(),
    })
}

#[cfg(test)]
mod tests;
