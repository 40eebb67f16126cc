//! `lookahead`: the removal that reveals the most probability per expected action (issue 15).
//!
//! The paper's goal is the fewest expected actions; Algorithm 1 pursues it greedily, by the
//! probability under each mask (eq. 1) filtered by grasp quality (the τ rule). This planner
//! weighs the same probabilities against what each removal costs, with what the robot sees:
//!
//! - **mass** `m_i`: the probability under mask `i` (eq. 1 on the occupancy distribution, the
//!   exact expectation of the weighted target hypotheses under its columns). A mask that a
//!   localized tag names as a catalogued item ([`identify_tagged_masks`]) leaves out the
//!   voxel layers that item fills under its surface (its shortest side): the target is not
//!   inside another item.
//! - **success** `q_i`: the perception's `g_i`, with a calibrated grasp model the probability
//!   that the mask's grasp lifts its item; attempts repeat until one lifts, so taking mask `i`
//!   costs `1 / q_i` actions in expectation (at least [`DEFAULT_MIN_SUCCESS`] is assumed).
//! - **blockers**: the masks blocking `i` (lying on it or under its jaws, from depth), nearest
//!   first.
//!
//! For every mask two ways to search under it are priced: take it now (mass `m_i`, cost
//! `1/q_i`), or free it first: remove each of its blockers the cheapest way, then take it at
//! `q_i'`, its success once nothing blocks it (at least the best success of a mask that
//! nothing blocks in this frame). A blocker's cheapest way is itself either at once or, within
//! [`PLAN_DEPTH`] levels, after its own blockers: a chain of up to three removals before the
//! mask. The plan reveals the mass of every mask it removes, at the sum of their expected
//! attempts. The plan with the largest ratio of mass to cost is taken, and its first grasp
//! executed (the deepest blocker of the chain first).
//!
//! **Why the ratio.** If the target lies under place `j` with probability `p_j` and searching
//! there costs `c_j` actions, the expected number of actions before it is revealed is
//! `Σ_j p_j C_j`, `C_j` the cumulative cost when place `j` is searched: the single-machine
//! weighted-completion-time problem, which Smith's ratio rule (largest `p_j / c_j` first)
//! solves exactly for independent places; with precedence (a blocker before what it blocks),
//! Sidney's decomposition schedules first the initial set of largest ratio, of which a mask
//! with the blockers its plan removes is the candidate here. The plan is made again after every action from the
//! new frame, so only its first step is executed. Assumptions: the target's place does not
//! change with a removal, clearing a region reveals a target under it, attempts succeed
//! independently with probability `q`, and a failed attempt disturbs nothing.
//!
//! Once the target is in sight (or was seen where something now lies), the shared
//! [`TargetRule`] decides, as for every policy, whether to take it or uncover it; which of its
//! blockers comes off first is the planner's: the one with the fewest expected actions
//! ([`cheapest_removal`]). The camera moves as FuseBot's does.

use super::{
    Belief, DEFAULT_GAMMA, Decision, MaskRating, Perception, Policy, PolicyError, Step, TargetRule,
    grasp_mask, grasp_target_in_sight, grasp_target_in_sight_by, ratings_by_score,
};
use crate::catalog::Epc;
use crate::geometry::{CameraPose, Intrinsics};
use crate::observation::Observation;
use crate::vision::InstanceMasks;

/// The least grasp success the planner assumes of any grasp: the cost of a mask whose grasp
/// the model gives no chance is then 20 attempts, large but finite (something may still come
/// off it). A modelling floor, not tuned.
pub const DEFAULT_MIN_SUCCESS: f64 = 0.05;

/// How far a tag's estimate may lie above the surface seen at its pixel, or below it beyond
/// the item's longest side, and still name the item there, metres (added to twice the
/// estimate's standard deviation when it has a covariance).
pub const TAG_MATCH_MARGIN_M: f64 = 0.02;

/// The planner's view of one visible mask.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RemovalCandidate {
    /// The mask's label.
    pub label: u16,
    /// The probability mass a removal of the mask reveals (≥ 0).
    pub mass: f64,
    /// The probability that the mask's grasp lifts its item, in [0, 1].
    pub success: f64,
}

/// The planner's choice.
#[derive(Debug, Clone, PartialEq)]
pub struct RemovalPlan {
    /// The mask to grasp now.
    pub grasp: u16,
    /// The mask whose region the plan searches.
    pub under: u16,
    /// The masks the plan removes, in order of removal (ending with `under`); one when `under`
    /// is taken at once.
    pub stack: Vec<u16>,
    /// The probability mass the plan reveals.
    pub mass: f64,
    /// Its expected number of actions.
    pub expected_actions: f64,
}

impl RemovalPlan {
    /// The plan that removes `stack` in order (non-empty) to search under `under`.
    fn chain(under: u16, stack: Vec<u16>, mass: f64, expected_actions: f64) -> Self {
        Self {
            grasp: stack[0],
            under,
            stack,
            mass,
            expected_actions,
        }
    }

    /// Mass revealed per expected action, the plan's index.
    pub fn index(&self) -> f64 {
        self.mass / self.expected_actions
    }
}

/// How many levels of blockers a plan looks through: a mask's blockers, and theirs (a chain of
/// up to three removals before the mask itself).
pub const PLAN_DEPTH: usize = 2;

/// What [`plan_removal`] reads of one frame.
struct Frame<'a> {
    candidates: &'a [RemovalCandidate],
    blockers: &'a dyn Fn(u16) -> Vec<u16>,
    min_success: f64,
    /// The best success of a grasp that nothing blocks: what a mask's grasp is taken to reach
    /// once what blocks it is gone.
    free_success: f64,
}

impl<'a> Frame<'a> {
    /// The frame of `candidates`, with the best success of a grasp that nothing blocks.
    fn new(
        candidates: &'a [RemovalCandidate],
        blockers: &'a dyn Fn(u16) -> Vec<u16>,
        min_success: f64,
    ) -> Self {
        let mut frame = Frame {
            candidates,
            blockers,
            min_success,
            free_success: 0.0,
        };
        frame.free_success = candidates
            .iter()
            .filter(|c| frame.blocking(c.label, &[]).is_empty())
            .map(|c| frame.success(c.label))
            .fold(0.0, f64::max);
        frame
    }

    fn get(&self, label: u16) -> Option<&RemovalCandidate> {
        self.candidates.iter().find(|c| c.label == label)
    }

    /// `q_i`, floored.
    fn success(&self, label: u16) -> f64 {
        self.get(label)
            .map_or(0.0, |c| c.success)
            .clamp(self.min_success.max(1e-6), 1.0)
    }

    fn mass(&self, label: u16) -> f64 {
        self.get(label).map_or(0.0, |c| c.mass.max(0.0))
    }

    /// The masks of the frame blocking `label`, nearest first, leaving out those in `skip`.
    fn blocking(&self, label: u16, skip: &[u16]) -> Vec<u16> {
        (self.blockers)(label)
            .into_iter()
            .filter(|&b| b != label && self.get(b).is_some() && !skip.contains(&b))
            .collect()
    }

    /// Appends to `order` the cheapest way to remove `label` (unless `order` already removes
    /// it): at once, or, within `depth` levels, what blocks it first (each the cheapest way),
    /// then the mask at the success of a free grasp. `path` holds the masks being freed, so a
    /// cycle of blockers ends. Returns the expected attempts and the mass the appended
    /// removals add.
    fn cheapest(
        &self,
        label: u16,
        depth: usize,
        order: &mut Vec<u16>,
        path: &mut Vec<u16>,
    ) -> (f64, f64) {
        if order.contains(&label) {
            return (0.0, 0.0);
        }
        let at_once = 1.0 / self.success(label);
        let mut skip = order.clone();
        skip.extend_from_slice(path);
        let blocking = self.blocking(label, &skip);
        if depth > 0 && !blocking.is_empty() {
            let mut trial = order.clone();
            let (cost, mass) = self.free_first(label, &blocking, depth, &mut trial, path);
            if cost < at_once {
                *order = trial;
                return (cost, mass);
            }
        }
        order.push(label);
        (at_once, self.mass(label))
    }

    /// Appends the removal of `blocking` (each the cheapest way, within `depth − 1` levels),
    /// then of `label` at the success of a free grasp; returns their expected attempts and mass.
    fn free_first(
        &self,
        label: u16,
        blocking: &[u16],
        depth: usize,
        order: &mut Vec<u16>,
        path: &mut Vec<u16>,
    ) -> (f64, f64) {
        path.push(label);
        let (mut cost, mut mass) = (0.0, 0.0);
        for &b in blocking {
            let (c, m) = self.cheapest(b, depth - 1, order, path);
            cost += c;
            mass += m;
        }
        path.pop();
        order.push(label);
        let freed = self.success(label).max(self.free_success);
        (cost + 1.0 / freed, mass + self.mass(label))
    }
}

/// The removal of largest index (this module's documentation): `blockers(l)` are the masks
/// blocking mask `l`, nearest first; `min_success` the least success assumed. `None` without
/// candidates. Ties go to the lower label, then to the shorter plan.
pub fn plan_removal(
    candidates: &[RemovalCandidate],
    blockers: &dyn Fn(u16) -> Vec<u16>,
    min_success: f64,
) -> Option<RemovalPlan> {
    let frame = Frame::new(candidates, blockers, min_success);
    let mut best: Option<RemovalPlan> = None;
    let mut consider = |plan: RemovalPlan| {
        let better = match &best {
            None => true,
            Some(b) => plan.index() > b.index() * (1.0 + 1e-12),
        };
        if better {
            best = Some(plan);
        }
    };
    for c in candidates {
        let l = c.label;
        consider(RemovalPlan {
            grasp: l,
            under: l,
            stack: vec![l],
            mass: frame.mass(l),
            expected_actions: 1.0 / frame.success(l),
        });
        let blocking = frame.blocking(l, &[]);
        if blocking.is_empty() {
            continue;
        }
        let mut order = Vec::new();
        let (cost, mass) = frame.free_first(l, &blocking, PLAN_DEPTH, &mut order, &mut Vec::new());
        consider(RemovalPlan::chain(l, order, mass, cost));
    }
    best
}

/// The removal of one of `targets` (masks that must come off, nearest first) with the fewest
/// expected actions: each priced the cheapest way, at once or after its own blockers within
/// [`PLAN_DEPTH`] levels, as [`plan_removal`] prices the stacks over a mask; masks in `keep`
/// (the target's own) are never part of a plan. Ties go to the earlier of `targets`. `None`
/// without targets.
///
/// **Why the fewest actions.** Once the target is seen, the mass is all under its blockers: the
/// target is taken when they are gone, so each removal has the same worth and Smith's ratio
/// rule orders them by cost alone, cheapest first. Each removal may also free the target early
/// (the frame is perceived again after it), which favours the cheap ones further.
pub fn cheapest_removal(
    candidates: &[RemovalCandidate],
    blockers: &dyn Fn(u16) -> Vec<u16>,
    min_success: f64,
    targets: &[u16],
    keep: &[u16],
) -> Option<RemovalPlan> {
    let frame = Frame::new(candidates, blockers, min_success);
    let mut best: Option<RemovalPlan> = None;
    for &t in targets {
        let (mut order, mut path) = (Vec::new(), keep.to_vec());
        let (cost, mass) = frame.cheapest(t, PLAN_DEPTH, &mut order, &mut path);
        let plan = RemovalPlan::chain(t, order, mass, cost);
        if best
            .as_ref()
            .is_none_or(|b| plan.expected_actions < b.expected_actions * (1.0 - 1e-12))
        {
            best = Some(plan);
        }
    }
    best
}

/// The masks of a frame that localized tags name: for each of `belief`'s tag estimates of an
/// item in its catalog (the target's own tag excluded), the mask at the pixel the estimate projects to,
/// when the surface seen there is no more than [`TAG_MATCH_MARGIN_M`] (plus twice the
/// estimate's standard deviation) below the tag and no more than the item's longest side plus
/// that margin above it: a tag on the item's surface, within the item's extent under its top.
/// Pairs in tag order; a mask named by two tags keeps the first.
pub fn identify_tagged_masks(
    obs: &Observation,
    masks: &InstanceMasks,
    belief: &Belief,
) -> Vec<(u16, Epc)> {
    let target = belief.target().epc.as_ref();
    let mut out: Vec<(u16, Epc)> = Vec::new();
    for t in belief.tags() {
        if Some(&t.epc) == target {
            continue;
        }
        let Some(item) = belief.catalog().get(&t.epc) else {
            continue;
        };
        let cam = obs.pose.world_to_camera(&t.position);
        let Some(px) = obs
            .intrinsics
            .project(&cam)
            .and_then(|(u, v)| obs.intrinsics.pixel_at(u, v))
        else {
            continue;
        };
        let label = masks.label_at(px.u, px.v);
        if label == 0 || out.iter().any(|(l, _)| *l == label) {
            continue;
        }
        let Some(surface) = obs.point_world(px.u, px.v) else {
            continue;
        };
        let sd = t.covariance.map_or(0.0, |c| {
            c.diagonal().iter().fold(0.0f64, |a, &v| a.max(v)).sqrt()
        });
        let margin = TAG_MATCH_MARGIN_M + 2.0 * sd;
        let above = surface.z - t.position.z;
        if above >= -margin && above <= item.dims.longest() + margin {
            out.push((label, t.epc.clone()));
        }
    }
    out
}

/// The planner as a policy (this module's documentation).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Lookahead {
    /// Discount per voxel below a mask's top in its mass, γ (eq. 1; paper: 0.95).
    pub gamma: f64,
    /// The least grasp success assumed ([`DEFAULT_MIN_SUCCESS`]).
    pub min_success: f64,
    /// Move the camera over the most likely region before each decision when the workspace is
    /// larger than the view (as FuseBot).
    pub move_camera: bool,
    /// What to do once the target is in sight (shared by every policy).
    pub target_rule: TargetRule,
    /// Once the target is seen (or remembered), choose which of what blocks it to remove by
    /// expected actions ([`cheapest_removal`]) rather than by the shared blockers' preference;
    /// whether to take the target or uncover it stays the shared rule's.
    pub plan_uncovering: bool,
    /// Look from the overview too when the moved view does not show the target.
    pub look_from_home: bool,
}

impl Default for Lookahead {
    fn default() -> Self {
        Self {
            gamma: DEFAULT_GAMMA,
            min_success: DEFAULT_MIN_SUCCESS,
            move_camera: true,
            target_rule: TargetRule::Uncover,
            plan_uncovering: true,
            look_from_home: true,
        }
    }
}

impl Lookahead {
    /// The planner's view of every mask a policy may choose: its eq. 1 mass and its `g_i`.
    fn candidates(&self, p: &Perception, rated: &[MaskRating]) -> Vec<RemovalCandidate> {
        p.choosable(rated)
            .into_iter()
            .map(|r| RemovalCandidate {
                label: r.label,
                mass: r.score.unwrap_or(0.0),
                success: p.grasp_quality(r.label),
            })
            .collect()
    }
}

impl Policy for Lookahead {
    fn name(&self) -> &'static str {
        if self.plan_uncovering {
            "lookahead"
        } else {
            "lookahead-shared-uncover"
        }
    }

    /// It reads eq. 1 masses and the masks' grasps, never the per-pixel grasp maps.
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
        let named = identify_tagged_masks(step.observation, &p.masks, step.belief);
        let res = step.belief.workspace().resolution();
        let occupied = |l: u16| {
            named
                .iter()
                .find(|(m, _)| *m == l)
                .and_then(|(_, e)| step.belief.catalog().get(e))
                .map_or(0, |item| (item.dims.shortest() / res).floor() as usize)
        };
        let (dist, _) = step.belief.distribution()?;
        let scores =
            super::mask_score::mask_scores_below(&p.masks, &p.points, dist, self.gamma, &occupied)?;
        let rated = ratings_by_score(p, &scores);
        let blockers = |l: u16| p.blockers_of(l).to_vec();
        // Made on first use: a step that grasps the seen target needs no grasp but its own.
        let candidates = std::cell::OnceCell::new();
        let candidates = || candidates.get_or_init(|| self.candidates(p, &rated));
        let seen = if self.plan_uncovering {
            let min_success = self.min_success;
            let choose = |_: &Perception, must_go: &[u16], target: Option<u16>| {
                let keep: Vec<u16> = target.into_iter().collect();
                let plan = cheapest_removal(candidates(), &blockers, min_success, must_go, &keep)?;
                let mut why = format!(
                    "lookahead: the cheapest, {:.2} expected actions",
                    plan.expected_actions
                );
                if plan.grasp != plan.under {
                    why.push_str(&format!(", to free mask {}", plan.under));
                }
                Some((plan.grasp, why))
            };
            grasp_target_in_sight_by(step, &rated, self.target_rule, &choose)
        } else {
            grasp_target_in_sight(step, &rated, self.target_rule)
        };
        if let Some(d) = seen {
            return Ok(d);
        }
        let Some(plan) = plan_removal(candidates(), &blockers, self.min_success) else {
            return Ok(Decision::stop("no masks in this frame", rated));
        };
        let mut reason = format!(
            "lookahead: search under mask {} (mass {:.3}, {:.2} expected actions, {:.3} per action)",
            plan.under,
            plan.mass,
            plan.expected_actions,
            plan.index()
        );
        if plan.grasp != plan.under {
            reason.push_str(&format!(": remove mask {} first", plan.grasp));
        }
        if !named.is_empty() {
            let list: Vec<String> = named.iter().map(|(l, e)| format!("{l}={e}")).collect();
            reason.push_str(&format!("; tagged masks {}", list.join(", ")));
        }
        Ok(grasp_mask(step, plan.grasp, reason, rated))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cand(label: u16, mass: f64, success: f64) -> RemovalCandidate {
        RemovalCandidate {
            label,
            mass,
            success,
        }
    }

    #[test]
    fn a_cheaper_region_beats_a_likelier_one_under_a_hard_stack() {
        // Mask 1: the likeliest region (0.40), under a tall stack: mask 2 lies on it and mask 3
        // on mask 2, both hard to grasp. Mask 4: a little less likely (0.30), under one easy
        // item, nothing on it.
        let c = [
            cand(1, 0.40, 0.3),
            cand(2, 0.02, 0.3),
            cand(3, 0.01, 0.3),
            cand(4, 0.30, 0.9),
        ];
        let blockers = |l: u16| match l {
            1 => vec![2],
            2 => vec![3],
            _ => vec![],
        };
        let plan = plan_removal(&c, &blockers, DEFAULT_MIN_SUCCESS).unwrap();
        assert_eq!((plan.grasp, plan.under), (4, 4), "{plan:?}");
        assert!((plan.expected_actions - 1.0 / 0.9).abs() < 1e-9);
        // The greedy score would take the likeliest mask (or what lies on it).
        let greedy = c.iter().max_by(|a, b| a.mass.total_cmp(&b.mass)).unwrap();
        assert_eq!(greedy.label, 1);
        // With the stack easy to clear from the top and the other region less likely, the
        // stack is cleared from the top: masks 1 and 2, covered, are hard to grasp as they are.
        let easy = [
            cand(1, 0.40, 0.3),
            cand(2, 0.20, 0.3),
            cand(3, 0.10, 0.9),
            cand(4, 0.10, 0.9),
        ];
        let plan = plan_removal(&easy, &blockers, DEFAULT_MIN_SUCCESS).unwrap();
        assert_eq!(plan.under, 1, "{plan:?}");
        assert_eq!(
            plan.grasp, 3,
            "what nothing blocks comes off first: {plan:?}"
        );
        assert_eq!(plan.stack, vec![3, 2, 1]);
        assert!((plan.expected_actions - 3.0 / 0.9).abs() < 1e-9, "{plan:?}");
        assert!((plan.mass - 0.7).abs() < 1e-9);
    }

    #[test]
    fn the_cheapest_blocker_of_a_seen_target_comes_off_first() {
        // The target, mask 1, is blocked by masks 2 (nearest, hard to grasp) and 3 (easy);
        // mask 4 lies on mask 2 and lifts well; mask 5 lies on mask 3.
        let c: Vec<_> = (1..)
            .zip([0.8, 0.2, 0.9, 0.9, 0.9])
            .map(|(l, q)| cand(l, 0.0, q))
            .collect();
        let blockers = |l: u16| match l {
            1 => vec![2, 3],
            2 => vec![4, 1],
            3 => vec![5],
            _ => vec![],
        };
        // Mask 3 at once (1/0.9) is cheaper than mask 2 at once (5) or freed through mask 4
        // (1/0.9 + 1/0.9); the target is never part of a plan.
        let plan = cheapest_removal(&c, &blockers, DEFAULT_MIN_SUCCESS, &[2, 3], &[1]).unwrap();
        assert_eq!((plan.grasp, plan.under), (3, 3), "{plan:?}");
        assert!((plan.expected_actions - 1.0 / 0.9).abs() < 1e-9, "{plan:?}");
        // Mask 2 alone must go: through mask 4, whatever the order of its blockers says.
        let plan = cheapest_removal(&c, &blockers, DEFAULT_MIN_SUCCESS, &[2], &[1]).unwrap();
        assert_eq!((plan.grasp, plan.under), (4, 2), "{plan:?}");
        assert_eq!(plan.stack, vec![4, 2]);
        // Equal costs go to the nearer (earlier) one; nothing to remove, no plan.
        let even = [cand(2, 0.0, 0.5), cand(3, 0.0, 0.5)];
        let none = |_: u16| Vec::new();
        let plan = cheapest_removal(&even, &none, DEFAULT_MIN_SUCCESS, &[3, 2], &[]).unwrap();
        assert_eq!(plan.grasp, 3);
        assert_eq!(
            cheapest_removal(&even, &none, DEFAULT_MIN_SUCCESS, &[], &[]),
            None
        );
    }

    #[test]
    fn a_blocker_that_comes_off_as_it_is_is_not_freed_first() {
        // Mask 1 is under mask 2, which mask 3 blocks but which lifts well anyway: freeing
        // mask 1 costs mask 2 and mask 1, not mask 3 as well.
        let c = [
            cand(1, 0.60, 0.2),
            cand(2, 0.05, 0.9),
            cand(3, 0.01, 0.5),
            cand(4, 0.05, 0.9),
        ];
        let blockers = |l: u16| match l {
            1 => vec![2],
            2 => vec![3],
            _ => vec![],
        };
        let plan = plan_removal(&c, &blockers, DEFAULT_MIN_SUCCESS).unwrap();
        assert_eq!((plan.grasp, plan.under), (2, 1), "{plan:?}");
        assert_eq!(plan.stack, vec![2, 1]);
        // Freed, mask 1 lifts like the best free grasp (mask 4's 0.9).
        assert!((plan.expected_actions - 2.0 / 0.9).abs() < 1e-9, "{plan:?}");
    }

    #[test]
    fn chains_deeper_than_the_plan_are_taken_as_they_are() {
        // 1 ← 2 ← 3 ← 4 ← 5, masks 1–4 hard to grasp, 5 easy: freeing mask 1 looks two
        // levels up (masks 2 and 3), and mask 3 is taken as it is, though freeing it through
        // masks 5 and 4 would be cheaper.
        let q = [0.1, 0.1, 0.2, 0.1, 0.9];
        let c: Vec<_> = (1..=5u16)
            .map(|l| cand(l, if l == 1 { 0.9 } else { 0.0 }, q[l as usize - 1]))
            .collect();
        let blockers = |l: u16| if l < 5 { vec![l + 1] } else { vec![] };
        let plan = plan_removal(&c, &blockers, DEFAULT_MIN_SUCCESS).unwrap();
        assert_eq!(plan.under, 1, "{plan:?}");
        assert_eq!(plan.stack, vec![3, 2, 1], "{plan:?}");
    }

    #[test]
    fn a_blocked_mask_is_taken_at_once_when_clearing_costs_more_than_it_reveals() {
        // Mask 1 can be grasped as it is (0.8); what blocks it (mask 2) is hard and empty.
        let c = [cand(1, 0.5, 0.8), cand(2, 0.0, 0.1)];
        let blockers = |l: u16| if l == 1 { vec![2] } else { vec![] };
        let plan = plan_removal(&c, &blockers, DEFAULT_MIN_SUCCESS).unwrap();
        assert_eq!((plan.grasp, plan.under, plan.stack.len()), (1, 1, 1));
    }

    #[test]
    fn cycles_of_blockers_end_and_zero_success_is_floored() {
        let c = [cand(1, 0.5, 0.0), cand(2, 0.1, 0.0)];
        let blockers = |l: u16| if l == 1 { vec![2] } else { vec![1] };
        let plan = plan_removal(&c, &blockers, DEFAULT_MIN_SUCCESS).unwrap();
        assert!(plan.expected_actions.is_finite() && plan.expected_actions >= 1.0);
        assert_eq!(plan.under, 1, "{plan:?}");
        assert!(plan_removal(&[], &blockers, DEFAULT_MIN_SUCCESS).is_none());
    }

    #[test]
    fn masks_absent_from_the_frame_do_not_block() {
        let c = [cand(1, 0.5, 0.9)];
        let blockers = |_| vec![7];
        let plan = plan_removal(&c, &blockers, DEFAULT_MIN_SUCCESS).unwrap();
        assert_eq!(plan.stack, vec![1]);
    }
}
