//! One closed-loop search in the simulator: the core's search loop
//! ([`fusebot_core::search::run_search`], paper Algorithm 1) on a [`Simulator`], which
//! implements [`Robot`], with any [`Chooser`] of the simulator: a robot-side policy (every
//! `Box<dyn Policy>` is one), or a chooser that also reads the simulator's ground truth, such
//! as the benchmark's oracle (`fusebot_bench::oracle`, a lower bound).

use crate::error::SimError;
use crate::scenario::ScenarioSpec;
use crate::sim::Simulator;
use fusebot_core::TopDownGrasp;
use fusebot_core::io::TargetSpec;
use fusebot_core::policy::Perceiver;
use fusebot_core::search::{Chooser, GraspReport, Robot, RobotScan, Workspace, run_search};
use fusebot_core::{CameraPose, Catalog, Intrinsics, Observation};
use nalgebra::Vector3;

pub use crate::grasp::GraspFailure;
pub use fusebot_core::config::EpisodeRules;
pub use fusebot_core::search::{
    Both, EpisodeFailure, EpisodeHeader, EpisodeLog, EpisodeObserver, EpisodeResult, LoggedGrasp,
    LoggedMask, LoggedPose, SearchSettings, StepRecord, StepTimings, StepView,
};

/// An error while running an episode in the simulator.
pub type EpisodeError = fusebot_core::search::SearchError<SimError>;

/// The simulator as the search loop's robot: the square scan, frames from any pose, top-down
/// grasps decided by its geometry and physics.
impl Robot for Simulator {
    type Error = SimError;

    fn scan(&mut self) -> Result<RobotScan, SimError> {
        let s = Simulator::square_scan(self)?;
        Ok(RobotScan {
            observations: s.observations,
            reads: s.reads,
            frames_dropped: s.frames_dropped,
            tags: None,
        })
    }

    fn observe(&mut self, pose: &CameraPose) -> Result<Observation, SimError> {
        Ok(Simulator::observe(self, pose))
    }

    fn execute(&mut self, grasp: &TopDownGrasp) -> Result<GraspReport, SimError> {
        let outcome = Simulator::execute(self, grasp)?;
        Ok(GraspReport {
            lifted: outcome.lifted,
            held: outcome.failure.map(|f| f.held()),
            failure: outcome.failure.map(failure_name),
            tag: outcome.lifted_tag,
        })
    }

    fn catalog(&self) -> Catalog {
        Simulator::catalog(self)
    }

    fn target(&self) -> TargetSpec {
        self.target_spec()
    }

    fn workspace(&self, resolution_m: f64) -> Result<Workspace, SimError> {
        let c = self.scan_config_at(resolution_m)?;
        Ok(Workspace {
            grid: c.workspace,
            max_range_m: c.max_range,
        })
    }

    fn intrinsics(&self) -> &Intrinsics {
        Simulator::intrinsics(self)
    }

    fn home(&self) -> CameraPose {
        home_pose(self.spec())
    }

    fn elapsed_s(&self) -> f64 {
        Simulator::elapsed_s(self)
    }

    fn frames_dropped(&self) -> u64 {
        Simulator::frames_dropped(self)
    }

    fn scene_seed(&self) -> u64 {
        self.spec().seed
    }

    fn injected_faults(&self) -> String {
        self.faults().name()
    }
}

/// The overview pose: above the scan square's centre at the scan's height, looking down.
pub fn home_pose(spec: &ScenarioSpec) -> CameraPose {
    CameraPose::looking_down(Vector3::new(0.0, 0.0, spec.scan.height_m))
}

/// Runs one episode of `chooser` on the scene of `spec` (its seed). The simulator executes
/// the grasps with the gripper the perceiver plans for ([`Perceiver::gripper`]): one gripper,
/// as on a real robot. The same spec, chooser and perceiver give the same decisions and the
/// same result (apart from compute timings).
pub fn run_episode<C: Chooser<Simulator> + ?Sized>(
    spec: &ScenarioSpec,
    chooser: &mut C,
    perceiver: &Perceiver,
    settings: &SearchSettings,
    observer: &mut dyn EpisodeObserver,
) -> Result<EpisodeResult, EpisodeError> {
    let sim = Simulator::new(spec)
        .and_then(|s| s.with_gripper(perceiver.gripper().clone()))
        .map_err(EpisodeError::Robot)?;
    run_episode_in(sim, chooser, perceiver, settings, observer)
}

/// Runs one episode in a scene already built (e.g. [`Simulator::arranged`]).
pub fn run_episode_in<C: Chooser<Simulator> + ?Sized>(
    mut sim: Simulator,
    chooser: &mut C,
    perceiver: &Perceiver,
    settings: &SearchSettings,
    observer: &mut dyn EpisodeObserver,
) -> Result<EpisodeResult, EpisodeError> {
    run_search(&mut sim, chooser, perceiver, settings, observer)
}

/// The simulator's reason for an empty grasp as the step logs write it (`grasp_failure`):
/// [`GraspFailure::name`], with the width (metres) of `too_wide` and the load ratio of
/// `buried` in brackets.
pub fn failure_name(f: GraspFailure) -> String {
    match f {
        GraspFailure::TooWide { width_m } => format!("{} ({width_m:.3} m)", f.name()),
        GraspFailure::Buried { load_ratio } => format!("{} (load ratio {load_ratio:.2})", f.name()),
        _ => f.name().to_owned(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn logged_failure_names_begin_with_the_short_name_and_carry_the_measurement() {
        let named = |f: GraspFailure| (failure_name(f), f.name());
        assert_eq!(
            named(GraspFailure::TooWide { width_m: 0.09249 }),
            ("too_wide (0.092 m)".to_owned(), "too_wide")
        );
        assert_eq!(
            named(GraspFailure::Buried { load_ratio: 2.5 }),
            ("buried (load ratio 2.50)".to_owned(), "buried")
        );
        for (f, name) in [
            (GraspFailure::NothingThere, "nothing_there"),
            (GraspFailure::OffCentre, "off_centre"),
            (GraspFailure::JawBlocked, "jaw_blocked"),
            (GraspFailure::Slipped, "slipped"),
        ] {
            assert_eq!(named(f), (name.to_owned(), name));
        }
    }

    #[test]
    fn the_gripper_held_the_item_when_it_slipped_or_was_held_down_only() {
        let held: Vec<bool> = [
            GraspFailure::NothingThere,
            GraspFailure::TooWide { width_m: 0.1 },
            GraspFailure::OffCentre,
            GraspFailure::JawBlocked,
            GraspFailure::Buried { load_ratio: 2.0 },
            GraspFailure::Slipped,
        ]
        .iter()
        .map(GraspFailure::held)
        .collect();
        assert_eq!(held, [false, false, false, false, true, true]);
    }
}
