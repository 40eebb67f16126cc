//! FuseBot's RF-Visual extraction (paper §V, Algorithm 1).

use super::{
    Belief, DEFAULT_GAMMA, DEFAULT_TAU, Decision, MaskCandidate, Policy, PolicyError, Step,
    grasp_mask, grasp_target_in_sight, mask_scores, ratings, select_mask,
};
use crate::geometry::{CameraPose, Intrinsics};

/// RF-Visual extraction: score every mask by the discounted vertical projection of the
/// occupancy distribution (eq. 1, discount `gamma` per voxel), take each mask's best grasp
/// quality (eq. 2), and grasp the highest-scoring mask among those with quality above `tau`,
/// else the highest-scoring mask. The target, once in sight, is grasped at once. With a tagged
/// and localized target, the distribution is the target's own RF kernel (paper §IV-C).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FuseBot {
    /// Discount per voxel below a mask's top, γ (paper: 0.95).
    pub gamma: f64,
    /// Grasp-quality threshold τ (paper: 0.8).
    pub tau: f64,
    /// Move the camera over the most likely region before each decision when the workspace is
    /// larger than the view (paper §V).
    pub move_camera: bool,
}

impl Default for FuseBot {
    fn default() -> Self {
        Self {
            gamma: DEFAULT_GAMMA,
            tau: DEFAULT_TAU,
            move_camera: true,
        }
    }
}

impl Policy for FuseBot {
    fn name(&self) -> &'static str {
        "fusebot"
    }

    fn view(
        &mut self,
        belief: &Belief,
        home: &CameraPose,
        intrinsics: &Intrinsics,
    ) -> Result<CameraPose, PolicyError> {
        super::region_view(self.move_camera, belief, home, intrinsics)
    }

    fn decide(&mut self, step: &Step<'_>) -> Result<Decision, PolicyError> {
        let p = step.perception;
        if p.masks.areas().iter().all(|&a| a == 0) {
            return Ok(Decision::stop("no masks in this frame", Vec::new()));
        }
        let (dist, _) = step.belief.distribution()?;
        let scores = mask_scores(&p.masks, step.observation, dist, self.gamma)?;
        let mut by_label = vec![None; p.masks.count()];
        for s in &scores {
            by_label[s.label as usize - 1] = Some(s.score);
        }
        let rated = ratings(p, &by_label);
        let candidates: Vec<MaskCandidate> = rated
            .iter()
            .map(|r| MaskCandidate {
                label: r.label,
                score: r.score.unwrap_or(0.0),
                grasp_quality: r.grasp_quality,
            })
            .collect();
        if let Some(d) = grasp_target_in_sight(step, &rated) {
            return Ok(d);
        }
        match select_mask(&candidates, self.tau) {
            Some(s) => Ok(grasp_mask(step, s.label, s.reason.describe(), rated)),
            None => Ok(Decision::stop("no masks in this frame", rated)),
        }
    }
}
