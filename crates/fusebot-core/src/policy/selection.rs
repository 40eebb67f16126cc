//! The selection rule of Algorithm 1: a target in sight is grasped at once; otherwise, among
//! masks whose best grasp quality `g_i = max q` exceeds τ, the one with the highest score
//! (eq. 1); if none does, the highest score overall.

/// The paper's grasp-quality threshold (§V, footnote 5).
pub const DEFAULT_TAU: f64 = 0.8;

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
}

impl SelectionReason {
    /// A short description for logs and decision files.
    pub fn describe(self) -> &'static str {
        match self {
            Self::TargetInSight => "target in sight",
            Self::GraspableBestScore => "highest score among masks with grasp quality above tau",
            Self::BestScore => "no grasp quality above tau: highest score",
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

/// Algorithm 1's whole choice: when the target is in sight, the mask holding most target pixels
/// (`target_pixels[i]` is label `i + 1`; ties to the lower label); else [`select_mask`].
pub fn choose_mask(
    candidates: &[MaskCandidate],
    target_in_sight: bool,
    target_pixels: &[usize],
    tau: f64,
) -> Option<Selection> {
    let target = target_pixels
        .iter()
        .enumerate()
        .filter(|(_, n)| **n > 0)
        .fold(None::<(usize, usize)>, |b, (i, &n)| match b {
            Some((_, bn)) if bn >= n => b,
            _ => Some((i, n)),
        })
        .filter(|_| target_in_sight);
    match target {
        Some((i, _)) => Some(Selection {
            label: i as u16 + 1,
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
