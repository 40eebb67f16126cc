//! FuseBot's RF-Visual extraction (paper §V, Algorithm 1).

use super::{
    Belief, DEFAULT_GAMMA, DEFAULT_TAU, Decision, Policy, PolicyError, ScoredMask, Step,
    TargetRule, TauRule, grasp_mask, grasp_target_in_sight, mask_scores, ratings_by_score,
    select_mask_by,
};
use crate::geometry::{CameraPose, Intrinsics};

/// RF-Visual extraction: score every mask by the discounted vertical projection of the
/// occupancy distribution (eq. 1, discount `gamma` per voxel), take each mask's grasp quality
/// (eq. 2), and choose by the τ rule (`tau_rule`: the paper's, or the bounded rule of
/// [`super::selection`]). The target, once in sight, is acted on by `target_rule`; with
/// [`TargetRule::Uncover`] the camera then stays over where it was last seen. With a tagged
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
    /// What to do once the target is in sight.
    pub target_rule: TargetRule,
    /// How τ enters the choice.
    pub tau_rule: TauRule,
    /// Look from the overview too when the moved view does not show the target
    /// ([`Policy::looks_from_home_for_target`]).
    pub look_from_home: bool,
}

impl Default for FuseBot {
    fn default() -> Self {
        Self {
            gamma: DEFAULT_GAMMA,
            tau: DEFAULT_TAU,
            move_camera: true,
            target_rule: TargetRule::Uncover,
            tau_rule: TauRule::default(),
            look_from_home: true,
        }
    }
}

impl FuseBot {
    /// Algorithm 1 as the paper writes it: the target grasped at once when seen, the paper's
    /// τ rule, no look from the overview for the target.
    pub fn paper() -> Self {
        Self {
            target_rule: TargetRule::Paper,
            tau_rule: TauRule::Paper,
            look_from_home: false,
            ..Self::default()
        }
    }
}

impl Policy for FuseBot {
    fn name(&self) -> &'static str {
        match (self.target_rule, self.tau_rule, self.look_from_home) {
            (TargetRule::Paper, TauRule::Paper, false) => "fusebot-paper",
            (TargetRule::Uncover, TauRule::Paper, false) => "fusebot-target",
            (TargetRule::Uncover, TauRule::Bounded { .. }, false) => "fusebot-one-view",
            (TargetRule::Uncover, TauRule::Bounded { .. }, true) => "fusebot",
            (TargetRule::Paper, TauRule::Bounded { .. }, false) => "fusebot-tau",
            (TargetRule::Paper, TauRule::Bounded { .. }, true) => "fusebot-tau-look",
            (TargetRule::Paper, TauRule::Paper, true) => "fusebot-paper-look",
            (TargetRule::Uncover, TauRule::Paper, true) => "fusebot-target-look",
        }
    }

    /// It reads eq. 1 scores and the masks' grasps, never the per-pixel grasp maps.
    fn reads_grasp_maps(&self) -> bool {
        false
    }

    fn looks_from_home_for_target(&self) -> bool {
        self.look_from_home
    }

    fn view(
        &mut self,
        belief: &Belief,
        home: &CameraPose,
        intrinsics: &Intrinsics,
    ) -> Result<CameraPose, PolicyError> {
        // With the target rule, the camera stays over where the target was last seen.
        let follow = (self.target_rule == TargetRule::Uncover).then_some(belief.target_sighting());
        super::sighting_or_region_view(follow, self.move_camera, belief, home, intrinsics)
    }

    fn decide(&mut self, step: &Step<'_>) -> Result<Decision, PolicyError> {
        let p = step.perception;
        if p.masks.areas().iter().all(|&a| a == 0) {
            return Ok(Decision::stop("no masks in this frame", Vec::new()));
        }
        let (dist, _) = step.belief.distribution()?;
        let scores = mask_scores(&p.masks, &p.points, dist, self.gamma)?;
        let rated = ratings_by_score(p, &scores);
        // With the memory of failed grasps on, a mask whose grasp would repeat one that just
        // lifted nothing is no candidate (unless every mask's is): the τ rule's last branch
        // would otherwise take it again.
        let candidates: Vec<ScoredMask> = p
            .choosable(&rated)
            .into_iter()
            .map(|r| ScoredMask {
                label: r.label,
                score: r.score.unwrap_or(0.0),
            })
            .collect();
        if let Some(d) = grasp_target_in_sight(step, &rated, self.target_rule) {
            return Ok(d);
        }
        // Grasps are evaluated only where the τ rule reads them.
        let quality = |l: u16| p.grasp_quality(l);
        let blockers = |l: u16| p.blockers_of(l).to_vec();
        match select_mask_by(&candidates, self.tau, self.tau_rule, &quality, &blockers) {
            Some(s) => Ok(grasp_mask(step, s.label, s.reason.describe(), rated)),
            None => Ok(Decision::stop("no masks in this frame", rated)),
        }
    }
}
