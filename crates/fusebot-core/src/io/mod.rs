//! File formats: the scan directory (the path to real robots), ROS 2 bags in ([`bag`]),
//! Foxglove recordings out ([`foxglove`]) and the outputs.
//! Every reader returns [`ScanError`], which names the file, field and value at fault; every
//! output goes through [`Outputs`] (written whole or not at all, never through a link, never
//! over an input).

pub mod bag;
pub mod catalog;
pub mod error;
pub mod fields;
pub mod foxglove;
pub mod frame_check;
pub mod grid_file;
pub mod intrinsics;
pub mod limits;
pub mod masks_png;
pub mod npy;
pub mod npz;
pub mod output;
pub mod png_image;
pub mod pose;
pub mod rfid_csv;
pub mod safetensors;
pub mod scan;
pub mod scan_config;
pub mod tags;
pub mod torch;
pub mod vision_table;

pub use error::ScanError;
pub use output::{OutputError, Outputs};
pub use scan::{FrameFiles, Scan, ScanContents, write_scan};
pub use scan_config::{ScanConfig, TargetSpec};
pub use tags::{TagDocument, TagRecord, UnlocalizedTag};
