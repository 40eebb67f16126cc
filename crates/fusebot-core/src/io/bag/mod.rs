//! ROS 2 bags in: a rosbag2 recording (MCAP storage) to a scan directory, as
//! `fusebot import-bag` does, without the command line.
//!
//! - [`cdr`]: the CDR serialization of ROS 2 messages;
//! - [`messages`]: the messages read (`sensor_msgs/msg/Image`, `sensor_msgs/msg/CameraInfo`,
//!   `tf2_msgs/msg/TFMessage`, `std_msgs/msg/String`);
//! - [`images`]: depth (`16UC1`, `mono16`, `32FC1`) and colour (`rgb8`, `bgr8`) pixels;
//! - [`tf`]: the transform buffer, camera poses `T_world_camera` at any stamp;
//! - [`rfid`]: RFID reads as CSV lines on a `String` topic;
//! - [`files`]: the MCAP files of a bag (one file, or a split rosbag2 directory);
//! - [`template`]: the `scan.toml` a bag cannot give (workspace, target);
//! - [`import`]: the two passes over the bag that stage the scan directory;
//! - [`writer`]: writing bags (for tests and tools), and [`example`], a small recording.
//!
//! `docs/formats.md` ("ROS 2 bags in") describes topics, frames and flags.
//!
//! ```no_run
//! use fusebot_core::io::bag::{ImportOptions, ScanTemplate, import_bag};
//! use std::path::Path;
//! let template = ScanTemplate::read(Path::new("scan-template.toml"))?;
//! let report = import_bag(Path::new("run.mcap"), Some(&template), Path::new("SCAN"), &ImportOptions::default())?;
//! println!("{} frames, poses in `{}`", report.frames, report.world_frame);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

pub mod cdr;
pub mod error;
pub mod example;
pub mod files;
pub mod images;
pub mod import;
pub mod messages;
pub mod rfid;
pub mod template;
pub mod tf;
pub mod writer;

pub use error::{BagError, FieldError};
pub use files::BagFiles;
pub use import::{ImportOptions, ImportReport, import_bag, stage_import};
pub use messages::Stamp;
pub use template::ScanTemplate;
pub use tf::{TfError, TransformBuffer};

#[cfg(test)]
mod tests;
