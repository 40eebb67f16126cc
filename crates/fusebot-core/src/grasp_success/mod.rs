//! Grasp-success models: the probability that a planned top-down grasp lifts its item, from
//! what the robot sees ([`GraspFeatures`]).

mod features;

pub use features::{FEATURE_NAMES, GraspFeatures};
