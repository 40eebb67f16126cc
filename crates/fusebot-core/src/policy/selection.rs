//! The selection rule: among masks whose best grasp quality `g_i = max q` exceeds τ, the one with
//! the highest score; if none does, the highest score overall (Algorithm 1, MASK SELECTION).

/// The paper's grasp-quality threshold (§V, footnote 5).
pub const DEFAULT_TAU: f64 = 0.8;

/// A mask with its score `s_i` and best grasp quality `g_i`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MaskCandidate {
    /// The mask's label.
    pub label: u16,
    /// `s_i` (eq. 1).
    pub score: f64,
    /// `g_i` (eq. 2), in [0, 1].
    pub grasp_quality: f64,
}

/// The label to grasp, or `None` when there are no candidates. Ties go to the lower label.
pub fn select_mask(candidates: &[MaskCandidate], tau: f64) -> Option<u16> {
    let best = |pool: &mut dyn Iterator<Item = &MaskCandidate>| {
        pool.fold(None::<&MaskCandidate>, |b, c| match b {
            Some(b) if b.score > c.score || (b.score == c.score && b.label < c.label) => Some(b),
            _ => Some(c),
        })
        .map(|c| c.label)
    };
    best(&mut candidates.iter().filter(|c| c.grasp_quality > tau))
        .or_else(|| best(&mut candidates.iter()))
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

    #[test]
    fn prefers_graspable_masks_then_falls_back_to_score() {
        let masks = [c(1, 0.5, 0.9), c(2, 0.9, 0.3), c(3, 0.6, 0.85)];
        assert_eq!(select_mask(&masks, DEFAULT_TAU), Some(3));
        let hard = [c(1, 0.5, 0.2), c(2, 0.9, 0.3)];
        assert_eq!(select_mask(&hard, DEFAULT_TAU), Some(2));
        assert_eq!(select_mask(&[], DEFAULT_TAU), None);
        // g = τ exactly is not above τ.
        assert_eq!(
            select_mask(&[c(1, 0.9, 0.8), c(2, 0.1, 0.81)], 0.8),
            Some(2)
        );
        assert_eq!(select_mask(&[c(4, 0.5, 0.9), c(2, 0.5, 0.9)], 0.8), Some(2));
    }
}
