//! # fusebot-sim
//!
//! The simulator FuseBot's benchmark runs on: piles of rigid items on a table (rapier3d), a
//! D415-like RGB-D camera and an RFID reader on the wrist, a top-down parallel-jaw gripper whose
//! grasps succeed or fail by geometry, and a motion-time model. Only the world: the
//! benchmark's suites, runner, records and reports, the ground-truth oracle and perception
//! evaluation are `fusebot-bench`'s.
//!
//! Frames and units (DESIGN.md §3): metres, radians, seconds; world frame right-handed, z up,
//! table top at z = 0, gravity −z; camera frame OpenCV; poses `T_world_camera`.
//!
//! A policy sees only what a robot would: [`Simulator::observe`] / [`Simulator::square_scan`]
//! (images with poses and RFID reads), [`Simulator::catalog`], [`Simulator::target_spec`], and
//! the [`GraspOutcome`] of [`Simulator::execute`]. The ground truth is behind
//! [`Simulator::truth`], [`Simulator::instances`] and the truth queries an oracle plans with
//! ([`Simulator::would_hold`], [`Simulator::first_item_below`],
//! [`Simulator::item_vertices_world`], [`Simulator::target_id`]).
//!
//! How a scene is drawn ([`Simulator::new`]): pile centres at least `table.pile_spacing_m`
//! apart; the target first, resting on its largest face at (`deep`) or near (`paper`) the
//! first pile's centre; then the
//! distractors one by one, each placed just above whatever lies under its drop point, with heavy
//! damping so the piles heap up rather than scatter (normal damping is restored afterwards).
//! How the target is hidden is the scenario's `burial`: `paper` (the default) lays 1–4 items
//! over it until nothing of it shows from above, then drops the rest of its pile around it
//! (`burial.rs`); `deep` lays flat boxes
//! (≤ 7.5 cm wide, so the gripper can take them) side by side across it and drops two thirds
//! of its pile over its footprint. Everything steps until it sleeps; items that leave the table
//! are dropped from the scene; tags go to distractors chosen by the nearest-tag category; the
//! scene is re-drawn (next sub-seed) until no scan view shows [`SEEN_TARGET_PX`] pixels of
//! the target (the robot's detector's default minimum).
//!
//! ```
//! use fusebot_core::vision::grasp::Grasp;
//! use fusebot_sim::{Lifted, ScenarioSpec, Simulator};
//! let spec = ScenarioSpec { distractors: 12, tagged: 2, ..Default::default() };
//! let mut sim = Simulator::new(&spec).unwrap();
//! let scan = sim.square_scan().unwrap(); // 8 frames from the square scan, RFID reads along it
//! assert_eq!(scan.observations.len(), 8);
//! assert_eq!(sim.catalog().len(), 2);
//! // The target is hidden from every scan view (the scenario's default): too little of it shows
//! // for the detector to call it in sight.
//! let truth = sim.truth(); // evaluation only
//! for pose in &scan.plan.camera_poses {
//!     assert!(sim.target_pixels(pose) < fusebot_sim::SEEN_TARGET_PX);
//! }
//! // A grasp at the image centre, lifted into the world (jaws 8.5 cm open, closing 3 cm down);
//! // the simulator's geometry decides what comes up.
//! let obs = &scan.observations[0];
//! let pixel = Grasp { u: 320, v: 240, quality: 1.0, angle: 0.0, width: 0.0 };
//! if let Some(grasp) = pixel.lift(obs, 0.085, 0.03) {
//!     let outcome = sim.execute(&grasp).unwrap();
//!     assert!(outcome.duration_s >= spec.timing.grasp_s);
//!     assert_eq!(outcome.lifted == Lifted::Nothing, outcome.failure.is_some());
//! }
//! assert!(sim.elapsed_s() > 0.0 && truth.target_id == 1);
//! ```
#![deny(missing_docs)]
// `!(x > 0.0)` is used on purpose throughout: unlike `x <= 0.0` it also rejects NaN.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

mod burial;
pub mod convert;
pub mod d4xx;
pub mod dressing;
pub mod episode;
pub mod error;
pub mod fault;
pub mod grasp;
pub mod mesh;
pub mod output;
pub mod physics;
pub mod render;
pub mod robot;
pub mod scenario;
pub mod sensor;
pub mod shapes;
pub mod sim;
pub mod truth;

pub use dressing::{DressingSpec, SensorModel};
pub use episode::{
    EpisodeError, EpisodeFailure, EpisodeObserver, EpisodeResult, EpisodeRules, SearchSettings,
    StepRecord, StepView, run_episode, run_episode_in,
};
pub use error::SimError;
pub use fault::{FaultSpec, FaultSpecError};
pub use fusebot_core::TopDownGrasp;
pub use grasp::{GraspFailure, GraspOutcome, Lifted};
pub use robot::{MotionClock, ScanPlan};
pub use scenario::{Burial, NearestTag, SEEN_TARGET_PX, ScenarioSpec, ShapeKind};
pub use shapes::ItemShape;
pub use sim::{ArrangedItem, ScanResult, Simulator};
pub use truth::Truth;
