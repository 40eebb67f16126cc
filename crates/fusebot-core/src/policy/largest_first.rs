//! Largest-first (Mechanical Search, Danielczuk et al. 2019): remove the biggest visible item.

use super::{Decision, Policy, PolicyError, Step, grasp_mask, grasp_target_in_sight, ratings};

/// Grasps the mask with the most pixels (ties to the lower label); the target once in sight.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct LargestFirst;

impl Policy for LargestFirst {
    fn name(&self) -> &'static str {
        "largest-first"
    }

    /// It reads mask areas and grasps, never the per-pixel grasp maps.
    fn reads_grasp_maps(&self) -> bool {
        false
    }

    fn uses_scan(&self) -> bool {
        false
    }

    fn decide(&mut self, step: &Step<'_>) -> Result<Decision, PolicyError> {
        let areas: Vec<Option<f64>> = step
            .perception
            .masks
            .areas()
            .into_iter()
            .map(|a| Some(a as f64))
            .collect();
        let rated = ratings(step.perception, &areas);
        if let Some(d) = grasp_target_in_sight(step, &rated, super::TargetRule::Uncover) {
            return Ok(d);
        }
        let largest = rated.iter().fold(None::<(u16, usize)>, |b, r| match b {
            Some((_, n)) if n >= r.pixels => b,
            _ => Some((r.label, r.pixels)),
        });
        Ok(match largest {
            Some((l, _)) => grasp_mask(step, l, "largest mask", rated),
            None => Decision::stop("no masks in this frame", rated),
        })
    }
}
