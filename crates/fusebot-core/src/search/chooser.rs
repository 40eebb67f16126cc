//! Who chooses views and grasps in [`super::run_search`]: a robot-side [`Policy`], or (in the
//! simulator) a contender that may read the robot itself, such as the ground-truth oracle.

use super::robot::Robot;
use crate::geometry::CameraPose;
use crate::policy::{Belief, Decision, Policy, PolicyError, Step};

/// Chooses where to look and what to grasp. A [`Policy`] sees only the belief and the step;
/// `robot` is passed for contenders that are not policies (the simulator's oracle reads its
/// ground truth through it, and is labelled as such).
pub trait Chooser<R: Robot + ?Sized> {
    /// The name used in logs and results.
    fn name(&self) -> &'static str;

    /// The camera pose to look from before the next decision.
    fn view(
        &mut self,
        robot: &R,
        belief: &Belief,
        home: &CameraPose,
    ) -> Result<CameraPose, PolicyError>;

    /// The next action on `step`.
    fn decide(&mut self, robot: &R, step: &Step<'_>) -> Result<Decision, PolicyError>;

    /// Whether the scan's time is charged to it ([`Policy::uses_scan`]).
    fn uses_scan(&self) -> bool {
        true
    }

    /// Whether it also looks from the overview for the target
    /// ([`Policy::looks_from_home_for_target`]).
    fn looks_from_home_for_target(&self) -> bool {
        false
    }

    /// Whether its decisions read the per-pixel grasp maps ([`Policy::reads_grasp_maps`]).
    fn reads_grasp_maps(&self) -> bool {
        true
    }
}

impl<R: Robot + ?Sized> Chooser<R> for Box<dyn Policy> {
    fn name(&self) -> &'static str {
        Policy::name(self.as_ref())
    }

    fn view(
        &mut self,
        robot: &R,
        belief: &Belief,
        home: &CameraPose,
    ) -> Result<CameraPose, PolicyError> {
        Policy::view(self.as_mut(), belief, home, robot.intrinsics())
    }

    fn decide(&mut self, _robot: &R, step: &Step<'_>) -> Result<Decision, PolicyError> {
        Policy::decide(self.as_mut(), step)
    }

    fn uses_scan(&self) -> bool {
        Policy::uses_scan(self.as_ref())
    }

    fn looks_from_home_for_target(&self) -> bool {
        Policy::looks_from_home_for_target(self.as_ref())
    }

    fn reads_grasp_maps(&self) -> bool {
        Policy::reads_grasp_maps(self.as_ref())
    }
}
