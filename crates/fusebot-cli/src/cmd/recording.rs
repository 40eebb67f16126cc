//! `--mcap OUT.mcap` of `fusebot run` and `fusebot plan`: a Foxglove recording of the search
//! (`fusebot_core::io::foxglove`), staged with the command's other outputs.

use fusebot_core::io::Outputs;
use fusebot_core::io::foxglove::{FileRecorder, FoxgloveError, RecordingSettings};
use std::path::PathBuf;

/// The `--mcap` option.
#[derive(Debug, Clone, clap::Args)]
pub struct RecordingArgs {
    /// Also write a Foxglove recording (MCAP, JSON messages) of every step: depth, colour and
    /// masks, the world-frame point cloud, the visibility map and the occupancy distribution as
    /// voxel cubes, the tags with their covariance ellipsoids, the grasp and the camera pose
    /// (docs/formats.md, "Foxglove recordings out").
    #[arg(long, value_name = "OUT.mcap")]
    pub mcap: Option<PathBuf>,
}

impl RecordingArgs {
    /// Stages the recording in `outputs` when asked for: a path that cannot receive it (a
    /// link, a directory, an input, an unwritable directory) is an input error (exit 2) here,
    /// before the search runs.
    pub fn stage(&self, outputs: &mut Outputs) -> anyhow::Result<Option<FileRecorder>> {
        let Some(path) = &self.mcap else {
            return Ok(None);
        };
        match FileRecorder::stage(outputs, path, RecordingSettings::default()) {
            Ok(r) => Ok(Some(r)),
            // The output error itself, so that the exit code sees it.
            Err(FoxgloveError::Output(e)) => Err(e.into()),
            Err(e) => Err(e.into()),
        }
    }
}
