//! Grasp-success models: the probability that a planned top-down grasp lifts its item, from
//! what the robot sees ([`GraspFeatures`]).

mod features;
mod predictor;

pub use features::{FEATURE_NAMES, GraspFeatures};
pub use predictor::SuccessPredictor;
