//! The selection rule of Algorithm 1: a target in sight is grasped at once; otherwise, among
//! masks whose best grasp quality `g_i = max q` exceeds τ, the one with the highest score
//! (eq. 1); if none does, the highest score overall ([`TauRule::Paper`]).
//!
//! [`TauRule::Bounded`] keeps the τ filter from sending the robot to worthless masks. Let B be
//! the best-scoring mask. When `g_B > τ`, B. Otherwise the best-scoring mask A with `g_A > τ`
//! is taken only when `s_A ≥ ρ · s_B` (ρ = [`DEFAULT_MIN_SCORE_RATIO`]); else the nearest mask
//! blocking B (lying on it or under its jaws) with `g > τ`, else B itself. Why: eq. 1's score
//! is the probability mass a removal can reveal, and an action spent on A instead of B is worth
//! it only when A can reveal a comparable share. Two actions (remove what blocks B, then B)
//! reach B's mass; so an A below half of B's score does less per action than going for B, and
//! a graspable mask with almost no mass (the paper's rule with `g_B = 0` takes even a score of
//! 0) does nothing for the search.

/// The paper's grasp-quality threshold (§V, footnote 5).
pub const DEFAULT_TAU: f64 = 0.8;

/// ρ of [`TauRule::Bounded`]: a graspable alternative must score at least this fraction of the
/// best mask's score.
pub const DEFAULT_MIN_SCORE_RATIO: f64 = 0.5;

/// How the grasp-quality threshold τ enters the choice.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum TauRule {
    /// Algorithm 1 as written: the best score among masks with `g > τ`, else the best score.
    Paper,
    /// The bounded rule of this module's documentation.
    Bounded {
        /// ρ: the least fraction of the best score a graspable alternative must hold.
        min_score_ratio: f64,
    },
}

impl Default for TauRule {
    fn default() -> Self {
        Self::Bounded {
            min_score_ratio: DEFAULT_MIN_SCORE_RATIO,
        }
    }
}

/// A mask with its score `s_i` and best grasp quality `g_i`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MaskCandidate {
    /// The mask's label.
    pub label: u16,
    /// `s_i` (eq. 1).
    pub score: f64,
    /// `g_i` (eq. 2).
    pub grasp_quality: f64,
}

/// Why a mask was chosen.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SelectionReason {
    /// The target is in sight in this mask.
    TargetInSight,
    /// The highest score among masks with grasp quality above τ.
    GraspableBestScore,
    /// No mask's grasp quality exceeds τ: the highest score overall.
    BestScore,
    /// The best mask's quality is not above τ and no graspable mask scores at least ρ of it:
    /// a mask blocking it (lying on it or under its jaws), nearest first.
    BlockerOfBest,
    /// The best mask's quality is not above τ, no graspable mask scores at least ρ of it and
    /// nothing graspable blocks it: the best mask itself.
    BestDespiteQuality,
}

impl SelectionReason {
    /// A short description for logs and decision files.
    pub fn describe(self) -> &'static str {
        match self {
            Self::TargetInSight => "target in sight",
            Self::GraspableBestScore => "highest score among masks with grasp quality above tau",
            Self::BestScore => "no grasp quality above tau: highest score",
            Self::BlockerOfBest => {
                "best mask not graspable, no graspable mask near its score: remove what blocks it"
            }
            Self::BestDespiteQuality => {
                "best mask not graspable, nothing graspable near its score or blocking it: grasp it"
            }
        }
    }
}

/// The chosen mask and why.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Selection {
    /// The mask's label.
    pub label: u16,
    /// Why.
    pub reason: SelectionReason,
}

/// The score rule alone: `None` when there are no candidates. Ties go to the lower label.
pub fn select_mask(candidates: &[MaskCandidate], tau: f64) -> Option<Selection> {
    let best = |pool: &mut dyn Iterator<Item = &MaskCandidate>| {
        pool.fold(None::<&MaskCandidate>, |b, c| match b {
            Some(b) if b.score > c.score || (b.score == c.score && b.label < c.label) => Some(b),
            _ => Some(c),
        })
        .map(|c| c.label)
    };
    best(&mut candidates.iter().filter(|c| c.grasp_quality > tau))
        .map(|label| Selection {
            label,
            reason: SelectionReason::GraspableBestScore,
        })
        .or_else(|| {
            best(&mut candidates.iter()).map(|label| Selection {
                label,
                reason: SelectionReason::BestScore,
            })
        })
}

/// The score rule under `rule`: [`select_mask`] for [`TauRule::Paper`]; for
/// [`TauRule::Bounded`] the rule of this module's documentation, with `blockers(l)` the masks
/// blocking mask `l`, nearest first. `None` when there are no candidates.
pub fn select_mask_with(
    candidates: &[MaskCandidate],
    tau: f64,
    rule: TauRule,
    blockers: &dyn Fn(u16) -> Vec<u16>,
) -> Option<Selection> {
    let scored: Vec<ScoredMask> = candidates
        .iter()
        .map(|c| ScoredMask {
            label: c.label,
            score: c.score,
        })
        .collect();
    let quality = |l: u16| {
        candidates
            .iter()
            .find(|c| c.label == l)
            .map_or(0.0, |c| c.grasp_quality)
    };
    select_mask_by(&scored, tau, rule, &quality, blockers)
}

/// A mask with its score `s_i`, its grasp quality still to be asked for.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ScoredMask {
    /// The mask's label.
    pub label: u16,
    /// `s_i` (eq. 1).
    pub score: f64,
}

/// [`select_mask_with`] asking `quality(l)` for `g_l` only where the rule reads it: masks in
/// order of score (ties to the lower label) until the choice is settled, then the best mask's
/// blockers in order. Under [`TauRule::Bounded`] that is the best mask, the masks scoring at
/// least ρ of it up to the first with `g > τ`, and the best mask's blockers up to the first
/// graspable one; under [`TauRule::Paper`] the masks up to the first with `g > τ`. The choice
/// is the one [`select_mask_with`] makes with every `g_i` known. Only labels of `scored` count
/// as candidates (a blocker that is not one is passed over).
pub fn select_mask_by(
    scored: &[ScoredMask],
    tau: f64,
    rule: TauRule,
    quality: &dyn Fn(u16) -> f64,
    blockers: &dyn Fn(u16) -> Vec<u16>,
) -> Option<Selection> {
    let mut order: Vec<&ScoredMask> = scored.iter().collect();
    // Highest score first (−0 as +0, as the comparisons of `select_mask` see it), ties to the
    // lower label.
    order.sort_by(|a, b| {
        (b.score + 0.0)
            .total_cmp(&(a.score + 0.0))
            .then(a.label.cmp(&b.label))
    });
    let best = *order.first()?;
    let pick = |label, reason| Some(Selection { label, reason });
    let TauRule::Bounded { min_score_ratio } = rule else {
        return match order.iter().find(|c| quality(c.label) > tau) {
            Some(c) => pick(c.label, SelectionReason::GraspableBestScore),
            None => pick(best.label, SelectionReason::BestScore),
        };
    };
    if quality(best.label) > tau {
        return pick(best.label, SelectionReason::GraspableBestScore);
    }
    // The best-scoring graspable mask is taken only when it scores at least ρ of the best, so
    // the masks below that need no grasp quality.
    let floor = min_score_ratio * best.score;
    if let Some(a) = order
        .iter()
        .skip(1)
        .take_while(|c| c.score >= floor)
        .find(|c| quality(c.label) > tau)
    {
        return pick(a.label, SelectionReason::GraspableBestScore);
    }
    let candidate = |l: u16| scored.iter().any(|c| c.label == l);
    match blockers(best.label)
        .into_iter()
        .find(|&l| candidate(l) && quality(l) > tau)
    {
        Some(l) => pick(l, SelectionReason::BlockerOfBest),
        None => pick(best.label, SelectionReason::BestDespiteQuality),
    }
}

/// Algorithm 1's whole choice: when the target is in sight, the mask holding most target pixels
/// (`target_pixels[i]` is label `i + 1`; ties to the lower label); else [`select_mask`].
pub fn choose_mask(
    candidates: &[MaskCandidate],
    target_in_sight: bool,
    target_pixels: &[usize],
    tau: f64,
) -> Option<Selection> {
    let target = crate::vision::detect::mask_with_most_target_pixels(target_pixels)
        .filter(|_| target_in_sight);
    match target {
        Some(label) => Some(Selection {
            label,
            reason: SelectionReason::TargetInSight,
        }),
        None => select_mask(candidates, tau),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn c(label: u16, score: f64, grasp_quality: f64) -> MaskCandidate {
        MaskCandidate {
            label,
            score,
            grasp_quality,
        }
    }

    fn label(s: Option<Selection>) -> Option<u16> {
        s.map(|s| s.label)
    }

    #[test]
    fn prefers_graspable_masks_then_falls_back_to_score() {
        let masks = [c(1, 0.5, 0.9), c(2, 0.9, 0.3), c(3, 0.6, 0.85)];
        assert_eq!(
            select_mask(&masks, DEFAULT_TAU),
            Some(Selection {
                label: 3,
                reason: SelectionReason::GraspableBestScore
            })
        );
        let hard = [c(1, 0.5, 0.2), c(2, 0.9, 0.3)];
        assert_eq!(
            select_mask(&hard, DEFAULT_TAU),
            Some(Selection {
                label: 2,
                reason: SelectionReason::BestScore
            })
        );
        assert_eq!(select_mask(&[], DEFAULT_TAU), None);
        // g = τ exactly is not above τ.
        assert_eq!(
            label(select_mask(&[c(1, 0.9, 0.8), c(2, 0.1, 0.81)], 0.8)),
            Some(2)
        );
        assert_eq!(
            label(select_mask(&[c(4, 0.5, 0.9), c(2, 0.5, 0.9)], 0.8)),
            Some(2)
        );
    }

    #[test]
    fn the_bounded_rule_takes_an_alternative_only_near_the_best_score() {
        let none = |_: u16| Vec::new();
        let rule = TauRule::default();
        // The best mask is graspable: taken.
        let masks = [c(1, 0.9, 0.9), c(2, 0.5, 0.95)];
        assert_eq!(label(select_mask_with(&masks, 0.8, rule, &none)), Some(1));
        // Not graspable; the alternative holds more than half its score: the alternative.
        let masks = [c(1, 0.8, 0.0), c(2, 0.5, 0.95)];
        assert_eq!(label(select_mask_with(&masks, 0.8, rule, &none)), Some(2));
        // The alternative holds almost nothing (the paper's rule would take it).
        let masks = [c(1, 0.8, 0.0), c(2, 0.02, 0.95), c(3, 0.1, 0.3)];
        assert_eq!(label(select_mask(&masks, 0.8)), Some(2));
        let chosen = select_mask_with(&masks, 0.8, rule, &none).unwrap();
        assert_eq!(
            (chosen.label, chosen.reason),
            (1, SelectionReason::BestDespiteQuality)
        );
        // ... unless something graspable blocks the best mask: the nearest such blocker.
        let blockers = |l: u16| if l == 1 { vec![3, 2] } else { Vec::new() };
        let chosen = select_mask_with(&masks, 0.8, rule, &blockers).unwrap();
        assert_eq!(
            (chosen.label, chosen.reason),
            (2, SelectionReason::BlockerOfBest)
        );
        // The paper's rule under `select_mask_with`.
        assert_eq!(
            label(select_mask_with(&masks, 0.8, TauRule::Paper, &blockers)),
            Some(2)
        );
        assert_eq!(select_mask_with(&[], 0.8, rule, &none), None);
    }

    /// The bounded rule as its documentation states it, with every `g_i` known.
    fn bounded_reference(
        masks: &[MaskCandidate],
        tau: f64,
        rho: f64,
        blockers: &dyn Fn(u16) -> Vec<u16>,
    ) -> Option<Selection> {
        fn best_of(pool: Vec<&MaskCandidate>) -> Option<&MaskCandidate> {
            pool.into_iter()
                .fold(None::<&MaskCandidate>, |b, c| match b {
                    Some(b) if b.score > c.score || (b.score == c.score && b.label < c.label) => {
                        Some(b)
                    }
                    _ => Some(c),
                })
        }
        let best = best_of(masks.iter().collect())?;
        let pick = |label, reason| Some(Selection { label, reason });
        if best.grasp_quality > tau {
            return pick(best.label, SelectionReason::GraspableBestScore);
        }
        if let Some(a) = best_of(masks.iter().filter(|c| c.grasp_quality > tau).collect())
            && a.score >= rho * best.score
        {
            return pick(a.label, SelectionReason::GraspableBestScore);
        }
        let graspable = |l| masks.iter().any(|c| c.label == l && c.grasp_quality > tau);
        match blockers(best.label).into_iter().find(|&l| graspable(l)) {
            Some(l) => pick(l, SelectionReason::BlockerOfBest),
            None => pick(best.label, SelectionReason::BestDespiteQuality),
        }
    }

    #[test]
    fn the_lazy_rule_asks_only_for_the_grasps_that_can_win_and_chooses_as_with_all_known() {
        use std::cell::RefCell;
        // A small linear congruential generator: many random mask sets, scores with ties.
        let mut state = 12345u64;
        let mut next = move |n: u64| {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (state >> 33) % n
        };
        let mut asked_fewer = 0;
        for _ in 0..2000 {
            let n = 1 + next(8) as u16;
            let masks: Vec<MaskCandidate> = (1..=n)
                .map(|l| c(l, next(6) as f64 / 5.0, next(10) as f64 / 9.0))
                .collect();
            let cover: Vec<Vec<u16>> = (1..=n)
                .map(|_| {
                    (0..next(3))
                        .map(|_| 1 + next(n as u64 + 1) as u16)
                        .collect()
                })
                .collect();
            let blockers = |l: u16| cover[l as usize - 1].clone();
            let asked = RefCell::new(Vec::new());
            let quality = |l: u16| {
                asked.borrow_mut().push(l);
                masks[l as usize - 1].grasp_quality
            };
            let scored: Vec<ScoredMask> = masks
                .iter()
                .map(|m| ScoredMask {
                    label: m.label,
                    score: m.score,
                })
                .collect();
            for rule in [TauRule::default(), TauRule::Paper] {
                asked.borrow_mut().clear();
                let lazy = select_mask_by(&scored, 0.8, rule, &quality, &blockers);
                let eager = match rule {
                    TauRule::Paper => select_mask(&masks, 0.8),
                    TauRule::Bounded { min_score_ratio } => {
                        bounded_reference(&masks, 0.8, min_score_ratio, &blockers)
                    }
                };
                assert_eq!(lazy, eager, "{masks:?} {cover:?} {rule:?}");
                let mut distinct = asked.borrow().clone();
                distinct.sort_unstable();
                distinct.dedup();
                if distinct.len() < masks.len() {
                    asked_fewer += 1;
                }
                // The best-scoring mask graspable: no other grasp asked for.
                let top = select_mask(&masks, f64::INFINITY).unwrap().label;
                if masks[top as usize - 1].grasp_quality > 0.8 {
                    assert_eq!(distinct, vec![top], "{masks:?} {rule:?}");
                }
            }
        }
        assert!(asked_fewer > 1000, "{asked_fewer}");
    }

    #[test]
    fn a_target_in_sight_wins_over_every_score() {
        let masks = [c(1, 0.9, 0.95), c(2, 0.0, 0.1), c(3, 0.2, 0.2)];
        let chosen = choose_mask(&masks, true, &[0, 40, 300], DEFAULT_TAU).unwrap();
        assert_eq!(
            chosen,
            Selection {
                label: 3,
                reason: SelectionReason::TargetInSight
            }
        );
        // Not in sight (too few pixels overall): the score rule.
        assert_eq!(
            label(choose_mask(&masks, false, &[0, 40, 3], DEFAULT_TAU)),
            Some(1)
        );
        assert_eq!(
            label(choose_mask(&masks, true, &[0, 7, 7], DEFAULT_TAU)),
            Some(2)
        );
    }
}
