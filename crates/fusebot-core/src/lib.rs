//! # fusebot-core
//!
//! The algorithms of RF-Visual mechanical search (FuseBot, RSS 2022) for a robot with a wrist
//! camera and a wrist RFID antenna, with no simulator inside: what a robot integrator links.
//!
//! - [`map::VisibilityMap`]: the visual uncertainty map `C` built from depth frames.
//! - [`occupancy`]: RF kernels, the target kernel, and the 3D occupancy distribution
//!   `P = normalize(max(0, (C + R) ⊛ k))`.
//! - [`io`]: the scan-directory format (depth PNG/NPY, intrinsics, poses, catalog, tags).
//!
//! Conventions: metres, radians, seconds; world frame z up with the table at z = 0; camera
//! frame OpenCV; poses are `T_world_camera`; grids are C-order `(nx, ny, nz)`.
//!
//! ```
//! use fusebot_core::grid::GridSpec;
//! use fusebot_core::map::VisibilityMap;
//! let spec = GridSpec::from_bounds([0.0, 0.0, 0.0], [1.0, 1.0, 0.5], 0.025).unwrap();
//! let map = VisibilityMap::new(spec);
//! assert_eq!(map.uncertainty().as_slice().iter().filter(|&&c| c == 1.0).count(), 40 * 40 * 20);
//! ```
#![deny(missing_docs)]

pub mod catalog;
pub mod config;
pub mod example;
pub mod fingerprint;
pub mod geometry;
pub mod grasp_success;
pub mod grid;
pub mod gripper;
pub mod image;
pub mod io;
pub mod map;
pub mod observation;
pub mod occupancy;
pub mod plan;
pub mod policy;
pub mod rf;
pub mod search;
pub mod top_down_grasp;
pub mod vision;
pub mod viz;
pub mod world_points;

pub use catalog::{BoxDims, Catalog, CatalogItem, Epc};
pub use geometry::{CameraPose, Intrinsics, Pixel, PointWorld};
pub use grid::{Grid, GridSpec, VoxelIndex};
pub use image::{DepthImage, RgbImage};
pub use observation::Observation;
pub use rf::TagEstimate;
pub use top_down_grasp::TopDownGrasp;
