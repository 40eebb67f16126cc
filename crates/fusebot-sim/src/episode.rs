//! One closed-loop search in the simulator: the core's search loop
//! ([`fusebot_core::search::run_search`], paper Algorithm 1) on a [`Simulator`], which
//! implements [`Robot`], with a [`Contender`]: a robot-side policy or the ground-truth
//! [`Oracle`] (a lower bound, labelled as such everywhere; the only contender that reads the
//! simulator's truth).

use crate::error::SimError;
use crate::oracle::Oracle;
use crate::scenario::ScenarioSpec;
use crate::sim::Simulator;
use fusebot_core::TopDownGrasp;
use fusebot_core::io::TargetSpec;
use fusebot_core::policy::{
    Belief, Decision, POLICY_NAMES, Perceiver, Policy, PolicyError, PolicySettings, Step,
};
use fusebot_core::search::{Chooser, GraspReport, Robot, RobotScan, Workspace, run_search};
use fusebot_core::vision::GraspEstimator;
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

/// Who chooses the grasps: a policy, or the ground-truth oracle (a lower bound).
pub enum Contender {
    /// A robot-side policy.
    Policy(Box<dyn Policy>),
    /// The oracle; reads the simulator's ground truth.
    Oracle(Oracle),
}

/// Every contender name: the policies of `fusebot_core::policy` and `"oracle"`.
pub const CONTENDER_NAMES: [&str; 10] = [
    POLICY_NAMES[0],
    POLICY_NAMES[1],
    POLICY_NAMES[2],
    POLICY_NAMES[3],
    POLICY_NAMES[4],
    POLICY_NAMES[5],
    POLICY_NAMES[6],
    POLICY_NAMES[7],
    POLICY_NAMES[8],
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
            return Some(Self::Oracle(Oracle::default()));
        }
        fusebot_core::policy::by_name_with(name, seed, settings).map(Self::Policy)
    }

    /// The same contender; an oracle among them scores its grasps' map quality itself with
    /// `perceiver`'s analytic model (the value the step's maps would give), so that a search
    /// with `perceiver` computes no grasp maps for it. Policies, and an oracle beside GG-CNN,
    /// are returned as they are.
    pub fn scoring_maps_like(self, perceiver: &Perceiver) -> Self {
        match (self, perceiver.estimator()) {
            (Self::Oracle(_), GraspEstimator::Analytic(p)) => {
                Self::Oracle(Oracle::with_analytic_maps(p.clone()))
            }
            (c, _) => c,
        }
    }

    /// Its name.
    pub fn name(&self) -> &'static str {
        match self {
            Self::Policy(p) => Policy::name(p.as_ref()),
            Self::Oracle(_) => Oracle::NAME,
        }
    }
}

impl std::fmt::Debug for Contender {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl Chooser<Simulator> for Contender {
    fn name(&self) -> &'static str {
        Contender::name(self)
    }

    fn view(
        &mut self,
        sim: &Simulator,
        belief: &Belief,
        home: &CameraPose,
    ) -> Result<CameraPose, PolicyError> {
        match self {
            Self::Policy(p) => Chooser::<Simulator>::view(p, sim, belief, home),
            Self::Oracle(o) => Ok(o.view(sim, home)),
        }
    }

    fn decide(&mut self, sim: &Simulator, step: &Step<'_>) -> Result<Decision, PolicyError> {
        match self {
            Self::Policy(p) => Chooser::<Simulator>::decide(p, sim, step),
            Self::Oracle(o) => Ok(o.decide(sim, step)),
        }
    }

    fn uses_scan(&self) -> bool {
        match self {
            Self::Policy(p) => Policy::uses_scan(p.as_ref()),
            Self::Oracle(_) => true,
        }
    }

    fn looks_from_home_for_target(&self) -> bool {
        match self {
            Self::Policy(p) => Policy::looks_from_home_for_target(p.as_ref()),
            Self::Oracle(_) => false,
        }
    }

    /// The oracle logs the maps' quality of its grasps; it reads the maps unless it scores
    /// them itself ([`Contender::scoring_maps_like`]).
    fn reads_grasp_maps(&self) -> bool {
        match self {
            Self::Policy(p) => Policy::reads_grasp_maps(p.as_ref()),
            Self::Oracle(o) => o.reads_grasp_maps(),
        }
    }
}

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

/// Runs one episode of `contender` on the scene of `spec` (its seed). The simulator executes
/// the grasps with the gripper the perceiver plans for ([`Perceiver::gripper`]): one gripper,
/// as on a real robot. The same spec, contender and perceiver give the same decisions and the
/// same result (apart from compute timings).
pub fn run_episode(
    spec: &ScenarioSpec,
    contender: &mut Contender,
    perceiver: &Perceiver,
    settings: &SearchSettings,
    observer: &mut dyn EpisodeObserver,
) -> Result<EpisodeResult, EpisodeError> {
    let sim = Simulator::new(spec)
        .and_then(|s| s.with_gripper(perceiver.gripper().clone()))
        .map_err(EpisodeError::Robot)?;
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
    run_search(&mut sim, contender, perceiver, settings, observer)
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
