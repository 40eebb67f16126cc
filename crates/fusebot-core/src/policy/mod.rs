//! Extraction policies: given what the robot knows ([`Belief`]) and sees ([`Perception`] of its
//! latest [`Observation`]), choose the next grasp.
//!
//! - [`FuseBot`]: RF-Visual extraction (paper §V, Algorithm 1): mask scores (eq. 1), grasp
//!   quality (eq. 2) and the τ rule; the camera moves over the most likely region first.
//! - [`XRay`]: the vision-only baseline (paper §VII-B): a 2D occupancy of hidden target
//!   placements, the mask with the largest sum, no grasp-quality term.
//! - [`Naive`]: paper §VIII-B.3: the most probable voxel, the best grasp within 5 cm of it.
//! - [`LargestFirst`] (Mechanical Search, 2019) and [`RandomMask`].
//!
//! Every policy grasps the target as soon as it is in sight (the end of Algorithm 1's loop),
//! each through the mask holding most target-coloured pixels, once that mask has a grasp whose
//! jaws can close around it ([`target_mask`]).
//!
//! A policy receives only robot-side types: images with poses, tag estimates, the catalog and
//! the target's description. This crate has no simulator in it, so a policy cannot reach a
//! simulator's ground truth.

mod belief;
mod decision;
mod fusebot;
mod largest_first;
mod mask_score;
mod naive;
mod perception;
mod random;
mod selection;
mod view;
mod xray;

pub use belief::Belief;
pub use decision::{Action, Decision, MaskRating, PlannedGrasp};
pub use fusebot::FuseBot;
pub use largest_first::LargestFirst;
pub use mask_score::{DEFAULT_GAMMA, MaskScore, mask_scores};
pub use naive::{NAIVE_RADIUS_M, Naive};
pub use perception::{
    COVER_STEP_M, MAX_COVERED_FRACTION, Perceiver, Perception, covered_fractions, mask_grasp,
};
pub use random::RandomMask;
pub use selection::{
    DEFAULT_TAU, MaskCandidate, Selection, SelectionReason, choose_mask, select_mask,
};
pub use view::{
    CLUSTER_FRACTION, Region, most_likely_region, region_view, sees_whole_workspace,
    view_over_most_likely_region,
};
pub use xray::{XRay, placement_counts};

use crate::geometry::{CameraPose, Intrinsics};
use crate::observation::Observation;
use crate::vision::VisionError;

/// Why a policy could not decide.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum PolicyError {
    /// The occupancy distribution could not be computed.
    #[error("occupancy distribution: {0}")]
    Distribution(String),
    /// The perception inputs disagree (sizes, missing colour).
    #[error(transparent)]
    Vision(#[from] VisionError),
}

/// One decision's inputs: the belief after integrating the latest frame, that frame, and its
/// perception.
#[derive(Debug, Clone, Copy)]
pub struct Step<'a> {
    /// What the robot knows.
    pub belief: &'a Belief,
    /// The latest frame (the one the masks and grasps were computed on).
    pub observation: &'a Observation,
    /// Masks, grasps and the target detection of that frame.
    pub perception: &'a Perception,
}

/// An extraction policy.
pub trait Policy: Send {
    /// The policy's name as used on the command line and in results (`"fusebot"`, …).
    fn name(&self) -> &'static str;

    /// The camera pose (`T_world_camera`) to observe from before the next decision. `home` is
    /// the robot's overview pose above the workspace. The default stays at `home`.
    fn view(
        &mut self,
        belief: &Belief,
        home: &CameraPose,
        intrinsics: &Intrinsics,
    ) -> Result<CameraPose, PolicyError> {
        let _ = (belief, intrinsics);
        Ok(*home)
    }

    /// The next action.
    fn decide(&mut self, step: &Step<'_>) -> Result<Decision, PolicyError>;

    /// Whether the policy uses the square scan (the map of all scan frames and the RFID tags).
    /// Vision-only policies that decide on the latest frame alone say no: a robot running them
    /// would not spend the scan's time (paper Table II charges the scan to FuseBot only).
    fn uses_scan(&self) -> bool {
        true
    }
}

/// The names [`by_name`] knows.
pub const POLICY_NAMES: [&str; 5] = ["fusebot", "xray", "naive", "largest-first", "random"];

/// A policy with its paper defaults by name; `seed` drives the random policy. `None` for an
/// unknown name.
pub fn by_name(name: &str, seed: u64) -> Option<Box<dyn Policy>> {
    Some(match name {
        "fusebot" => Box::new(FuseBot::default()),
        "xray" => Box::new(XRay::default()),
        "naive" => Box::new(Naive::default()),
        "largest-first" => Box::new(LargestFirst),
        "random" => Box::new(RandomMask::new(seed)),
        _ => return None,
    })
}

/// Every mask's rating with the given scores (by label − 1; `None`: not scored).
pub fn ratings(perception: &Perception, scores: &[Option<f64>]) -> Vec<MaskRating> {
    let areas = perception.masks.areas();
    (1..=perception.masks.count() as u16)
        .filter(|&l| areas[l as usize - 1] > 0)
        .map(|l| MaskRating {
            label: l,
            pixels: areas[l as usize - 1],
            score: scores.get(l as usize - 1).copied().flatten(),
            grasp_quality: perception.grasp_quality(l),
            target_pixels: perception
                .target_pixels
                .get(l as usize - 1)
                .copied()
                .unwrap_or(0),
        })
        .collect()
}

/// The mask holding most target pixels when the target is in sight (ties to the lower label)
/// and that mask has a grasp (quality above 0: the jaws can close around it clear of the
/// surroundings). A target that shows only a sliver under other items is left until they are
/// removed.
pub fn target_mask(perception: &Perception) -> Option<u16> {
    if !perception.detection.in_sight {
        return None;
    }
    choose_mask(&[], true, &perception.target_pixels, DEFAULT_TAU)
        .map(|s| s.label)
        .filter(|&l| perception.grasp_quality(l) > 0.0)
}

/// A decision to grasp mask `label` at its best grasp; a stop when the mask has no grasp with
/// a depth reading.
pub fn grasp_mask(
    step: &Step<'_>,
    label: u16,
    reason: impl Into<String>,
    masks: Vec<MaskRating>,
) -> Decision {
    let reason = reason.into();
    match step
        .perception
        .best_grasp(label)
        .and_then(|g| PlannedGrasp::on_frame(step.observation, &g, Some(label)))
    {
        Some(g) => Decision {
            action: Action::Grasp(g),
            reason,
            masks,
        },
        None => Decision::stop(
            format!("mask {label} has no grasp with depth ({reason})"),
            masks,
        ),
    }
}

/// The shared end of Algorithm 1's loop: when the target is in sight, grasp it.
pub fn grasp_target_in_sight(step: &Step<'_>, masks: &[MaskRating]) -> Option<Decision> {
    target_mask(step.perception).map(|l| {
        grasp_mask(
            step,
            l,
            SelectionReason::TargetInSight.describe(),
            masks.to_vec(),
        )
    })
}

#[cfg(test)]
mod tests;
