//! RF-Visual extraction (paper §V): scoring the visible objects' masks against the occupancy
//! distribution (eq. 1) and choosing the next object to grasp with the grasp-quality rule
//! (eq. 2 and the τ threshold).

mod mask_score;
mod selection;

pub use mask_score::{DEFAULT_GAMMA, MaskScore, mask_scores};
pub use selection::{
    DEFAULT_TAU, MaskCandidate, Selection, SelectionReason, choose_mask, select_mask,
};
