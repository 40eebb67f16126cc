//! One build of a scene for the trials of a plan that run on it: every policy of a cell meets
//! the same scene of a seed, so the scene (drawn until it hides the target,
//! [`Simulator::new`]) is built and scanned once ([`Simulator::scanned`]: every search starts
//! with the square scan) and each trial gets a copy. A copy runs the same episode as a fresh
//! build would (the world and its random streams are copied at the same moment), so records
//! do not change; only the trials' `compute_s` does (the build is charged to the first trial).
//!
//! The trials of one scene run one after another in one worker, so none ever waits for a
//! build another is making.

use fusebot_sim::{ScenarioSpec, Simulator};

/// A scene shared by `users` trials.
#[derive(Debug)]
pub struct SharedScene {
    spec: ScenarioSpec,
    users: usize,
    /// `None` until the first trial asks; then the scanned scene, `None` inside when building
    /// or scanning failed.
    built: Option<Option<Simulator>>,
}

impl SharedScene {
    /// The scene of `spec` for `users` trials.
    pub fn new(spec: ScenarioSpec, users: usize) -> Self {
        Self {
            spec,
            users,
            built: None,
        }
    }

    /// The scene for the next trial, after its scan: built at the first call, copied for the
    /// trials after it, the build itself handed to the last. `None` when building or scanning
    /// failed, or when every user has had its copy: the caller then builds the scene itself
    /// (and meets any error itself).
    pub fn take(&mut self) -> Option<Simulator> {
        if self.users == 0 {
            return None;
        }
        self.users -= 1;
        let built = self
            .built
            .get_or_insert_with(|| Simulator::new(&self.spec).and_then(Simulator::scanned).ok());
        if self.users == 0 {
            built.take()
        } else {
            built.clone()
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spec(seed: u64) -> ScenarioSpec {
        ScenarioSpec {
            seed,
            fully_occluded: false,
            ..Default::default()
        }
    }

    #[test]
    fn a_scene_is_built_once_and_each_user_gets_it_scanned() {
        let a = spec(1);
        let mut shared = SharedScene::new(a.clone(), 3);
        let mut fresh = Simulator::new(&a).unwrap();
        let fresh_scan = fresh.square_scan().unwrap();
        for _ in 0..3 {
            let mut s = shared.take().expect("built");
            assert_eq!(s.truth(), fresh.truth());
            assert_eq!(s.elapsed_s(), fresh.elapsed_s());
            assert_eq!(s.square_scan().unwrap().reads, fresh_scan.reads);
        }
        assert!(shared.take().is_none(), "no user left: the caller builds");
    }

    #[test]
    fn a_scene_that_cannot_be_built_leaves_each_trial_to_meet_the_error() {
        let mut bad = spec(2);
        bad.piles = 0;
        assert!(Simulator::new(&bad).is_err());
        let mut shared = SharedScene::new(bad, 2);
        assert!(shared.take().is_none());
        assert!(shared.take().is_none());
    }
}
