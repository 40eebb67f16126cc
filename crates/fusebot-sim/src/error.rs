//! The simulator's errors; each carries what failed.

use std::path::PathBuf;

/// What can go wrong while building or running a simulated scene.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum SimError {
    /// The scenario spec is invalid.
    #[error(transparent)]
    Spec(#[from] crate::scenario::SpecError),
    /// A mesh file of the user's folder cannot be used.
    #[error("mesh {path}: {reason}")]
    Mesh {
        /// The file or folder.
        path: PathBuf,
        /// Why.
        reason: String,
    },
    /// A pile was still moving after the step cap.
    #[error(
        "the pile did not settle while {stage}: {moving} bodies still awake after {steps} steps (raise physics.max_settle_steps or check the shapes)"
    )]
    NotSettled {
        /// What the simulator was doing.
        stage: &'static str,
        /// Steps taken.
        steps: usize,
        /// Bodies still awake.
        moving: usize,
    },
    /// No drawn scene satisfied the scenario.
    #[error(
        "no scene out of {attempts} draws satisfied the scenario (last rejection: {last_reason}); raise max_attempts or relax fully_occluded / nearest_tag"
    )]
    NoValidScene {
        /// Draws made.
        attempts: usize,
        /// Why the last one was rejected.
        last_reason: String,
    },
    /// A grasp request outside the gripper's limits.
    #[error("grasp {field} = {value}: {reason}")]
    InvalidGrasp {
        /// The field.
        field: &'static str,
        /// Its value.
        value: f64,
        /// Why it is rejected.
        reason: &'static str,
    },
    /// A gripper field out of range.
    #[error(transparent)]
    Gripper(#[from] fusebot_core::gripper::GripperFieldError),
    /// Writing an output failed.
    #[error(transparent)]
    Scan(#[from] fusebot_core::io::ScanError),
    /// The workspace box cannot be gridded at the asked resolution.
    #[error("the workspace grid: {0}")]
    Grid(#[from] fusebot_core::grid::GridError),
}
