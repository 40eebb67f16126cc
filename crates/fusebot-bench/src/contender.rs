//! Who chooses the grasps in a benchmark episode: a robot-side policy, or the ground-truth
//! [`Oracle`] (a lower bound, labelled as such everywhere; the only contender that reads the
//! simulator's truth). A [`Contender`] is a [`Chooser`] of the [`Simulator`], so
//! [`fusebot_sim::run_episode`] runs it like any other chooser.

use crate::oracle::Oracle;
use fusebot_core::CameraPose;
use fusebot_core::policy::{
    Belief, Decision, POLICY_NAMES, Perceiver, Policy, PolicyError, PolicySettings, Step,
};
use fusebot_core::search::Chooser;
use fusebot_core::vision::GraspEstimator;
use fusebot_sim::Simulator;

/// Who chooses the grasps: a policy, or the ground-truth oracle (a lower bound).
pub enum Contender {
    /// A robot-side policy.
    Policy(Box<dyn Policy>),
    /// The oracle; reads the simulator's ground truth.
    Oracle(Oracle),
}

/// Every contender name: the policies of `fusebot_core::policy` and `"oracle"`.
pub const CONTENDER_NAMES: [&str; 11] = [
    POLICY_NAMES[0],
    POLICY_NAMES[1],
    POLICY_NAMES[2],
    POLICY_NAMES[3],
    POLICY_NAMES[4],
    POLICY_NAMES[5],
    POLICY_NAMES[6],
    POLICY_NAMES[7],
    POLICY_NAMES[8],
    POLICY_NAMES[9],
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
