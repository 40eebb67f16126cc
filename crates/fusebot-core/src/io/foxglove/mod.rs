//! Foxglove recordings out: a search as an MCAP file that Foxglove opens and shows in 3D over
//! time, as `fusebot run --mcap` and `fusebot plan --mcap` write it.
//!
//! Messages are JSON (MCAP message encoding `json`) in Foxglove's published schemas, each
//! channel's schema a JSON Schema (encoding `jsonschema`) named as Foxglove expects
//! (`foxglove.RawImage`, …); chunks are zstd-compressed. Each step writes one message on every
//! topic of [`CHANNELS`] at the step's time (a run's robot time, seconds; 0 for a plan), except
//! `/camera/color` for a frame without colour:
//!
//! | topic | schema | what |
//! |---|---|---|
//! | `/tf` | `foxglove.FrameTransform` | `T_world_camera` of the step's frame: `camera` in `world` |
//! | `/camera/calibration` | `foxglove.CameraCalibration` | the pinhole intrinsics (`plumb_bob`, no distortion) |
//! | `/camera/depth` | `foxglove.RawImage` | depth, `16UC1` millimetres, 0 = no reading |
//! | `/camera/color` | `foxglove.RawImage` | colour, `rgb8` |
//! | `/camera/masks` | `foxglove.RawImage` | instance masks, `rgb8`, one colour per label, 0 black |
//! | `/camera/points` | `foxglove.PointCloud` | the frame's depth points in `world`, coloured |
//! | `/map/visibility` | `foxglove.SceneUpdate` | surface and never-observed voxels as cubes, the workspace box |
//! | `/map/occupancy` | `foxglove.SceneUpdate` | the occupancy distribution's likely voxels as cubes |
//! | `/tags` | `foxglove.SceneUpdate` | tag estimates with their covariance ellipsoids |
//! | `/grasp` | `foxglove.SceneUpdate` | the chosen grasp as a gripper |
//! | `/log` | `foxglove.Log` | the step's decision in words |
//!
//! Frames: [`WORLD_FRAME`] (`world`: z up, the table top at z = 0, metres) holds every scene
//! entity and the point cloud; [`CAMERA_FRAME`] (`camera`: OpenCV axes, x right, y down,
//! z forward) holds the images and the calibration, and moves with each step's `/tf`.
//! Limits ([`RecordingSettings`]): at most 20 000 points per cloud (every k-th pixel of every
//! k-th row), at most 20 000 cubes per voxel entity, occupancy voxels only from 5 % of the
//! peak probability; `docs/formats.md` ("Foxglove recordings out") has the details.
//!
//! ```no_run
//! use fusebot_core::io::Outputs;
//! use fusebot_core::io::foxglove::{FileRecorder, RecordingSettings};
//! use std::path::Path;
//! let mut outputs = Outputs::new();
//! let recorder = FileRecorder::stage(&mut outputs, Path::new("run.mcap"), RecordingSettings::default())?;
//! // … pass `&mut recorder` to `run_search` as its observer (or call `record_step`) …
//! recorder.finish_file()?;
//! outputs.commit()?;
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

pub mod base64;
pub mod error;
pub mod images;
pub mod messages;
pub mod recorder;
pub mod scene;
pub mod schemas;

pub use error::FoxgloveError;
pub use recorder::{FileRecorder, Recorder, RecordingSettings, StepScene};
pub use scene::GraspOutcome;
pub use schemas::Schema;

/// The fixed frame of every scene entity and point cloud: the world (z up, metres).
pub const WORLD_FRAME: &str = "world";
/// The frame of the images: the wrist camera's optical frame (OpenCV axes), placed in
/// [`WORLD_FRAME`] by `/tf` at each step.
pub const CAMERA_FRAME: &str = "camera";

/// The topics of a recording.
pub mod topic {
    /// `T_world_camera` of each step's frame.
    pub const TF: &str = "/tf";
    /// The camera's intrinsics.
    pub const CALIBRATION: &str = "/camera/calibration";
    /// Depth images.
    pub const DEPTH: &str = "/camera/depth";
    /// Colour images.
    pub const COLOR: &str = "/camera/color";
    /// Instance masks.
    pub const MASKS: &str = "/camera/masks";
    /// World-frame point clouds.
    pub const POINTS: &str = "/camera/points";
    /// The visibility map.
    pub const VISIBILITY: &str = "/map/visibility";
    /// The occupancy distribution.
    pub const OCCUPANCY: &str = "/map/occupancy";
    /// Tag estimates.
    pub const TAGS: &str = "/tags";
    /// The chosen grasp.
    pub const GRASP: &str = "/grasp";
    /// The decision in words.
    pub const LOG: &str = "/log";
}

/// Every channel of a recording: its topic and schema, in the order written each step.
pub const CHANNELS: [(&str, Schema); 11] = [
    (topic::TF, Schema::FrameTransform),
    (topic::CALIBRATION, Schema::CameraCalibration),
    (topic::DEPTH, Schema::RawImage),
    (topic::COLOR, Schema::RawImage),
    (topic::MASKS, Schema::RawImage),
    (topic::POINTS, Schema::PointCloud),
    (topic::VISIBILITY, Schema::SceneUpdate),
    (topic::OCCUPANCY, Schema::SceneUpdate),
    (topic::TAGS, Schema::SceneUpdate),
    (topic::GRASP, Schema::SceneUpdate),
    (topic::LOG, Schema::Log),
];

#[cfg(test)]
mod tests;
