//! Extraction policies: given what the robot knows ([`Belief`]) and sees ([`Perception`] of its
//! latest [`Observation`]), choose the next grasp.
//!
//! - [`FuseBot`]: RF-Visual extraction (paper §V, Algorithm 1): mask scores (eq. 1), grasp
//!   quality (eq. 2) and the τ rule; the camera moves over the most likely region first.
//! - [`XRay`]: the vision-only baseline (paper §VII-B): a 2D occupancy of hidden target
//!   placements, the mask with the largest sum, no grasp-quality term.
//! - [`Naive`]: paper §VIII-B.3: the most probable voxel, the best grasp within 5 cm of it.
//! - [`LargestFirst`] (Mechanical Search, 2019) and [`RandomMask`].
//! - [`Lookahead`]: beyond the paper, the removal that reveals the most probability per
//!   expected action, over the masks' stacks and calibrated grasp success ([`plan_removal`]).
//!
//! Every policy acts on the target as soon as it is in sight, by one shared [`TargetRule`]
//! (the end of Algorithm 1's loop): the target's mask is the one holding most target-coloured
//! pixels ([`target_mask`]); by default it is grasped when its grasp is feasible, and what blocks
//! it is removed first otherwise ([`target_choice`]). A target in sight outside every mask has
//! what lies on its pixels removed, and the camera goes over it ([`TargetSighting`]); a target
//! seen before and out of sight now has what lies where it was last seen removed
//! ([`sighting_choice`], the sighting the belief's: [`Belief::target_sighting`]).
//!
//! A policy receives only robot-side types: images with poses, tag estimates, the catalog and
//! the target's description. This crate has no simulator in it, so a policy cannot reach a
//! simulator's ground truth.

mod belief;
mod chord;
mod decision;
mod fusebot;
pub mod grasp_memory;
mod largest_first;
mod lookahead;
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
pub use lookahead::{
    DEFAULT_MIN_SUCCESS, Lookahead, PLAN_DEPTH, RemovalCandidate, RemovalPlan, TAG_MATCH_MARGIN_M,
    cheapest_removal, identify_tagged_masks, plan_removal,
};
pub use mask_score::{DEFAULT_GAMMA, MaskScore, mask_scores, mask_scores_below};
pub use naive::{NAIVE_RADIUS_M, Naive};
pub use perception::{
    COVER_STEP_M, CoverGraph, GraspScoring, MAX_COVERED_FRACTION, MaskGrasp, Perceiver, Perception,
    covered_fractions, mask_grasp, mask_grasp_on,
};
pub use random::RandomMask;
pub use selection::{
    DEFAULT_MIN_SCORE_RATIO, DEFAULT_TAU, MaskCandidate, ScoredMask, Selection, SelectionReason,
    TauRule, choose_mask, select_mask, select_mask_by, select_mask_with,
};
pub use view::{
    CLUSTER_FRACTION, Region, TargetSighting, most_likely_region, region_view,
    sees_whole_workspace, sighting_or_region_view, view_over_most_likely_region,
};
pub use xray::{XRay, placement_counts};

use crate::catalog::BoxDims;
use crate::geometry::{CameraPose, Intrinsics};
use crate::observation::Observation;
use crate::occupancy::DistributionError;
use crate::vision::VisionError;

/// Why a policy could not decide.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum PolicyError {
    /// The occupancy distribution could not be computed (boxed: the error is large, and rare).
    #[error("occupancy distribution: {0}")]
    Distribution(Box<DistributionError>),
    /// The perception inputs disagree (sizes, missing colour).
    #[error(transparent)]
    Vision(#[from] VisionError),
    /// A policy implemented outside the library (a Python policy of the `fusebot` package)
    /// failed, with its message.
    #[error("{0}")]
    Failed(String),
    /// The policy reads the grasp maps and the perception was made without them
    /// ([`Policy::reads_grasp_maps`], [`Perceiver::perceive_for`]).
    #[error("policy {0} reads the grasp maps, and the perception has none")]
    NoGraspMaps(&'static str),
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

    /// Whether the robot, when the frame from [`Policy::view`] was not taken at `home` and does
    /// not show the target in a mask ([`Perception::target_located`]), also looks from `home`
    /// before acting, and acts on that frame when it shows the target in a mask (or in sight
    /// where the first did not). A target partly uncovered shows its side first, which the
    /// overview sees obliquely and a camera straight above it may not, and a target at the
    /// moved view's border may lie outside every mask; the extra look costs camera time, never
    /// a grasp. The default is no.
    ///
    /// A policy that says yes has [`Policy::decide`] called twice in such a step (on the moved
    /// frame, then on the overview's) and the first decision may be the one executed, so its
    /// `decide` must not commit to state that only the executed decision may change.
    fn looks_from_home_for_target(&self) -> bool {
        false
    }

    /// Whether [`Policy::decide`] reads the per-pixel grasp maps ([`Perception::grasps`]).
    /// When it does not, and the grasp quality `g_i` does not depend on them
    /// ([`GraspScoring::reads_map_quality`]), a search skips them
    /// ([`Perceiver::perceive_for`]). The default is yes.
    fn reads_grasp_maps(&self) -> bool {
        true
    }
}

/// The names [`by_name`] knows.
pub const POLICY_NAMES: [&str; 10] = [
    "fusebot",
    "fusebot-paper",
    "fusebot-target",
    "fusebot-one-view",
    "xray",
    "naive",
    "largest-first",
    "random",
    "lookahead",
    "lookahead-shared-uncover",
];

/// Settings shared by the policies that use them.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PolicySettings {
    /// The grasp-quality threshold τ of FuseBot's variants (paper: 0.8).
    pub tau: f64,
    /// The discount per voxel below a mask's top, γ, of FuseBot's variants (paper: 0.95).
    pub gamma: f64,
    /// Whether FuseBot's variants and the naive policy move the camera over the most likely
    /// region before deciding (paper §V); `false` keeps them at the overview pose.
    pub move_camera: bool,
    /// The least grasp success `lookahead` assumes ([`DEFAULT_MIN_SUCCESS`]).
    pub lookahead_min_success: f64,
}

impl Default for PolicySettings {
    fn default() -> Self {
        Self {
            tau: DEFAULT_TAU,
            gamma: DEFAULT_GAMMA,
            move_camera: true,
            lookahead_min_success: DEFAULT_MIN_SUCCESS,
        }
    }
}

/// [`by_name`] with `settings` applied.
pub fn by_name_with(name: &str, seed: u64, settings: &PolicySettings) -> Option<Box<dyn Policy>> {
    let fusebot = |f: FuseBot| -> Box<dyn Policy> {
        Box::new(FuseBot {
            tau: settings.tau,
            gamma: settings.gamma,
            move_camera: settings.move_camera,
            ..f
        })
    };
    Some(match name {
        "fusebot" => fusebot(FuseBot::default()),
        "fusebot-paper" => fusebot(FuseBot::paper()),
        "fusebot-target" => fusebot(FuseBot {
            tau_rule: TauRule::Paper,
            look_from_home: false,
            ..FuseBot::default()
        }),
        "fusebot-one-view" => fusebot(FuseBot {
            look_from_home: false,
            ..FuseBot::default()
        }),
        "xray" => Box::new(XRay::default()),
        "naive" => Box::new(Naive {
            move_camera: settings.move_camera,
            ..Naive::default()
        }),
        "largest-first" => Box::new(LargestFirst),
        "random" => Box::new(RandomMask::new(seed)),
        "lookahead" | "lookahead-shared-uncover" => Box::new(Lookahead {
            gamma: settings.gamma,
            min_success: settings.lookahead_min_success,
            move_camera: settings.move_camera,
            plan_uncovering: name == "lookahead",
            ..Lookahead::default()
        }),
        _ => return None,
    })
}

/// A policy with its defaults by name; `seed` drives the random policy. `None` for an unknown
/// name. `fusebot` is RF-Visual extraction with the target rule and the bounded τ rule;
/// `fusebot-paper` is Algorithm 1 as written; `fusebot-target` adds only the target rule (the
/// ablation's middle row); `fusebot-one-view` is `fusebot` without the look from home for the
/// target ([`Policy::looks_from_home_for_target`]).
pub fn by_name(name: &str, seed: u64) -> Option<Box<dyn Policy>> {
    by_name_with(name, seed, &PolicySettings::default())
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
            target_pixels: perception
                .target_pixels
                .get(l as usize - 1)
                .copied()
                .unwrap_or(0),
        })
        .collect()
}

/// Every mask's rating with its eq. 1 score from `scores` (masks `scores` omits are not scored).
pub fn ratings_by_score(perception: &Perception, scores: &[MaskScore]) -> Vec<MaskRating> {
    let mut by_label = vec![None; perception.masks.count()];
    for s in scores {
        by_label[s.label as usize - 1] = Some(s.score);
    }
    ratings(perception, &by_label)
}

/// How a policy acts once the target is in sight.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub enum TargetRule {
    /// Algorithm 1 as written: grasp the target's mask at once, whatever lies on it.
    Paper,
    /// The target, once seen, is the goal: grasp it when its grasp is feasible and it is not
    /// partly hidden; otherwise remove what blocks it (masks lying on it, or under its jaws'
    /// descent), nearest first, preferring those that can be taken now
    /// ([`target_choice`]); the target itself when nothing is seen blocking it.
    #[default]
    Uncover,
}

/// A seen target counts as partly hidden when its mask shows less than this fraction of the
/// area of its box's middle face ([`BoxDims::middle_face_m2`]). An item resting in a pile lies
/// on one of its two larger faces (standing on its smallest face is the least stable rest), so
/// its top face has at least that area, and a face seen within 45° of its normal keeps at least
/// cos 45° ≈ 0.71 of it in view: a target showing less lies partly under something (or beyond
/// the image's border).
pub const PARTLY_HIDDEN_FRACTION: f64 = 0.7;

/// The mask holding most target pixels when the target is in sight (ties to the lower label).
pub fn target_mask(perception: &Perception) -> Option<u16> {
    if !perception.detection.in_sight {
        return None;
    }
    choose_mask(&[], true, &perception.target_pixels, DEFAULT_TAU).map(|s| s.label)
}

/// Whether the target's mask `t` shows less of the target than its box `dims` must show
/// ([`PARTLY_HIDDEN_FRACTION`]).
fn partly_hidden(perception: &Perception, t: u16, dims: &BoxDims) -> bool {
    perception
        .features_of(t)
        .is_some_and(|f| f.mask_area_m2 < PARTLY_HIDDEN_FRACTION * dims.middle_face_m2())
}

/// What to grasp when the target is in sight, under `rule`, and why; `None` when it is not in
/// sight, or (under [`TargetRule::Paper`], or with nothing seen lying on it) when it is in sight
/// outside every mask. `target_box` is the target's box from its description (`None`: its size
/// is unknown).
///
/// Under [`TargetRule::Uncover`] the target's mask is grasped when its grasp is feasible and,
/// if its box is known, the mask is not [partly hidden](PARTLY_HIDDEN_FRACTION) under a seen
/// blocker. Otherwise a blocker is removed, in this order of preference, each nearest first: a
/// blocker whose grasp is feasible and which nothing else blocks; a feasible, unblocked mask
/// blocking one of the blockers (what lies on a blocker comes off first); a feasible blocker; a
/// blocker whose grasp does not repeat one that just failed; the nearest blocker. With no
/// blocker in view the target is grasped. A target in sight whose pixels no mask holds has the
/// masks lying on those pixels removed the same way
/// ([`Perception::masks_over_unmasked_target`]).
pub fn target_choice(
    perception: &Perception,
    rule: TargetRule,
    target_box: Option<&BoxDims>,
) -> Option<(u16, String)> {
    target_choice_by(perception, rule, target_box, &removal)
}

/// Which of a seen or remembered target's blockers to remove, and why: called with the
/// perception, the blockers (nearest first, never empty) and the target's mask when one holds
/// it; `None` leaves the target rule to its own end (the target itself, or eq. 1). The shared
/// choice is the blockers' preference of [`target_choice`]; `lookahead` prices the blockers
/// instead ([`cheapest_removal`]).
pub type BlockerChoice<'a> = &'a dyn Fn(&Perception, &[u16], Option<u16>) -> Option<(u16, String)>;

/// [`target_choice`] with the blockers chosen by `choose` instead of the shared preference.
pub fn target_choice_by(
    perception: &Perception,
    rule: TargetRule,
    target_box: Option<&BoxDims>,
    choose: BlockerChoice<'_>,
) -> Option<(u16, String)> {
    let Some(t) = target_mask(perception) else {
        if rule == TargetRule::Paper || !perception.detection.in_sight {
            return None;
        }
        let covers = perception.masks_over_unmasked_target();
        if covers.is_empty() {
            return None;
        }
        let (b, which) = choose(perception, &covers, None)?;
        return Some((
            b,
            format!(
                "target in sight outside every mask, under mask(s) {covers:?}: remove mask {b} ({which})"
            ),
        ));
    };
    if rule == TargetRule::Paper {
        return Some((t, SelectionReason::TargetInSight.describe().to_owned()));
    }
    let blockers = perception.blockers_of(t);
    let hidden =
        !blockers.is_empty() && target_box.is_some_and(|d| partly_hidden(perception, t, d));
    if perception.is_feasible(t) && !hidden {
        return Some((t, SelectionReason::TargetInSight.describe().to_owned()));
    }
    let why = if hidden { "partly hidden" } else { "blocked" };
    let chosen = (!blockers.is_empty())
        .then(|| choose(perception, blockers, Some(t)))
        .flatten();
    Some(match chosen {
        Some((b, which)) => (
            b,
            format!("target in sight in mask {t}, {why}: remove mask {b} ({which})"),
        ),
        None => (
            t,
            "target in sight, grasp not feasible and nothing seen blocking it: grasp it".to_owned(),
        ),
    })
}

/// Which of the target's `blockers` (nearest first) to remove, and why; `target` is the
/// target's mask, when one holds it. In this order of preference, each nearest first: a blocker
/// whose grasp is feasible and which nothing else blocks; a feasible, unblocked mask blocking
/// one of the blockers (what lies on a blocker comes off first); a feasible blocker; a blocker
/// whose grasp does not repeat one that just failed; the nearest blocker. `None` without
/// blockers.
fn removal(
    perception: &Perception,
    blockers: &[u16],
    target: Option<u16>,
) -> Option<(u16, String)> {
    let free = |b: u16| {
        perception.is_feasible(b) && perception.blockers_of(b).iter().all(|&c| Some(c) == target)
    };
    blockers
        .iter()
        .copied()
        .find(|&b| free(b))
        .map(|b| (b, "nearest blocker".to_owned()))
        .or_else(|| {
            blockers.iter().find_map(|&b| {
                perception
                    .blockers_of(b)
                    .iter()
                    .copied()
                    .find(|&c| Some(c) != target && free(c))
                    .map(|c| (c, format!("it lies on blocker {b}")))
            })
        })
        .or_else(|| {
            blockers
                .iter()
                .copied()
                .find(|&b| perception.is_feasible(b))
                .map(|b| (b, "nearest feasible blocker".to_owned()))
        })
        .or_else(|| {
            // A blocker whose grasp would repeat one that just failed comes last.
            blockers
                .iter()
                .find(|b| !perception.repeats_ruled_out.contains(b))
                .or(blockers.first())
                .map(|&b| (b, "nearest blocker".to_owned()))
        })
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
    match step.perception.planned_grasp(label) {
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

/// What to grasp when the target, out of sight in this frame, was seen before at `last_seen`
/// (world x, y, metres), under `rule`, and why: under [`TargetRule::Uncover`] what lies over
/// that place now (masks with a depth point within half the target's shortest side of it,
/// [`SIGHTING_RADIUS_M`] when its box is unknown; [`Perception::masks_near`]) is removed,
/// nearest first, by the blockers' preference. A target seen is where it was seen until
/// something moves it, and a grasp elsewhere cannot uncover it. `None` when the target is in
/// sight, was never seen, nothing lies over the place (the table shows there), or under
/// [`TargetRule::Paper`].
pub fn sighting_choice(
    perception: &Perception,
    rule: TargetRule,
    last_seen: Option<[f64; 2]>,
    target_box: Option<&BoxDims>,
) -> Option<(u16, String)> {
    sighting_choice_by(perception, rule, last_seen, target_box, &removal)
}

/// [`sighting_choice`] with the masks over the sighting chosen by `choose`.
pub fn sighting_choice_by(
    perception: &Perception,
    rule: TargetRule,
    last_seen: Option<[f64; 2]>,
    target_box: Option<&BoxDims>,
    choose: BlockerChoice<'_>,
) -> Option<(u16, String)> {
    if rule == TargetRule::Paper || perception.detection.in_sight {
        return None;
    }
    let p = last_seen?;
    let radius = target_box.map_or(SIGHTING_RADIUS_M, |d| 0.5 * d.shortest());
    let over = perception.masks_near(p, radius);
    if over.is_empty() {
        return None;
    }
    let (b, which) = choose(perception, &over, None)?;
    Some((
        b,
        format!(
            "target out of sight, last seen at ({:.3}, {:.3}) m under mask(s) {over:?}: remove mask {b} ({which})",
            p[0], p[1]
        ),
    ))
}

/// How near the place where the target was last seen a mask must reach to lie over it when
/// the target's box is unknown, metres ([`sighting_choice`]).
pub const SIGHTING_RADIUS_M: f64 = 0.02;

/// The shared end of Algorithm 1's loop: when the target is in sight, act on it by `rule`
/// ([`target_choice`]); when it is not but was seen before ([`Belief::target_sighting`]),
/// remove what lies where it was seen ([`sighting_choice`]).
pub fn grasp_target_in_sight(
    step: &Step<'_>,
    masks: &[MaskRating],
    rule: TargetRule,
) -> Option<Decision> {
    grasp_target_in_sight_by(step, masks, rule, &removal)
}

/// [`grasp_target_in_sight`] with the blockers chosen by `choose` ([`BlockerChoice`]).
pub fn grasp_target_in_sight_by(
    step: &Step<'_>,
    masks: &[MaskRating],
    rule: TargetRule,
    choose: BlockerChoice<'_>,
) -> Option<Decision> {
    let (p, dims) = (step.perception, Some(&step.belief.target().dims));
    target_choice_by(p, rule, dims, choose)
        .or_else(|| {
            let last_seen = step.belief.target_sighting().last_seen();
            sighting_choice_by(p, rule, last_seen, dims, choose)
        })
        .map(|(l, reason)| grasp_mask(step, l, reason, masks.to_vec()))
}

#[cfg(test)]
mod tests;
