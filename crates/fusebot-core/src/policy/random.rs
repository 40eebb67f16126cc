//! The random baseline: a uniformly random visible mask.

use super::{Decision, Policy, PolicyError, Step, grasp_mask, grasp_target_in_sight, ratings};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Grasps a uniformly random mask (its best grasp); the target once in sight. Seeded: the same
/// seed and the same frames give the same choices.
#[derive(Debug, Clone)]
pub struct RandomMask {
    rng: ChaCha8Rng,
}

impl RandomMask {
    /// A random policy drawing from `seed`.
    pub fn new(seed: u64) -> Self {
        Self {
            rng: ChaCha8Rng::seed_from_u64(seed ^ 0x05EE_D0F7_A4D0),
        }
    }
}

impl Policy for RandomMask {
    fn name(&self) -> &'static str {
        "random"
    }

    /// It reads the masks' grasps, never the per-pixel grasp maps.
    fn reads_grasp_maps(&self) -> bool {
        false
    }

    fn uses_scan(&self) -> bool {
        false
    }

    fn decide(&mut self, step: &Step<'_>) -> Result<Decision, PolicyError> {
        let rated = ratings(step.perception, &[]);
        if let Some(d) = grasp_target_in_sight(step, &rated, super::TargetRule::Uncover) {
            return Ok(d);
        }
        if rated.is_empty() {
            return Ok(Decision::stop("no masks in this frame", rated));
        }
        let pick = rated[self.rng.random_range(0..rated.len())].label;
        Ok(grasp_mask(step, pick, "random mask", rated))
    }
}
