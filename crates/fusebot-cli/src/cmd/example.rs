//! `fusebot example --out DIR`: writes the synthetic example scan.

use crate::exit::BadInput;
use fusebot_core::example::example_scan_with;
use fusebot_core::io::rfid_csv::rfid_csv_text;
use fusebot_core::io::scan::{remove_stale_scan_files, stage_scan};
use fusebot_core::io::{Outputs, ScanContents};
use fusebot_core::{GridSpec, Intrinsics};
use fusebot_sim::output::GROUND_TRUTH_FILES;
use std::path::{Path, PathBuf};

/// Arguments of `fusebot example`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Directory to create (must be empty or absent unless --force).
    #[arg(long)]
    pub out: PathBuf,
    /// Seed of the RFID read noise.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Write into a non-empty directory, replacing the scan there: its scan files are
    /// replaced, those of the old scan the new one lacks are removed, other files stay.
    #[arg(long)]
    pub force: bool,
    /// Camera: `small` (320×240, fx = 307.5) or `d415` (640×480, fx = 615).
    #[arg(long, default_value = "small")]
    pub camera: CameraChoice,
    /// Voxel edge written to scan.toml, metres.
    #[arg(long, default_value_t = 0.025)]
    pub resolution: f64,
}

/// The example's camera.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum CameraChoice {
    /// 320×240, fx = fy = 307.5.
    Small,
    /// 640×480, fx = fy = 615 (RealSense D415-like).
    D415,
}

/// Writes the example scan into `out`; returns the number of frames.
pub fn write_example(
    out: &Path,
    seed: u64,
    camera: CameraChoice,
    resolution: f64,
) -> anyhow::Result<usize> {
    let intrinsics = match camera {
        CameraChoice::Small => Intrinsics::pinhole(320, 240, 307.5, 307.5, 159.5, 119.5),
        CameraChoice::D415 => Intrinsics::d415_default(),
    };
    let mut ex = example_scan_with(seed, &intrinsics);
    let ws = ex.config.workspace;
    ex.config.workspace = GridSpec::from_bounds(ws.min(), ws.max(), resolution)
        .map_err(|e| BadInput(format!("--resolution {resolution}: {e}")))?;
    let mut outputs = Outputs::new();
    stage_scan(
        &mut outputs,
        out,
        &ScanContents {
            config: &ex.config,
            observations: &ex.observations,
            catalog: &ex.catalog,
            tags: None,
        },
    )?;
    let reads = rfid_csv_text(&ex.reads);
    outputs.put(&out.join("rfid.csv"), "a scan file", reads.as_bytes())?;
    commit_scan(outputs, out)?;
    Ok(ex.observations.len())
}

/// Refuses to write a scan into `out` when it is a non-empty directory, unless `force`: a
/// scan written over another would otherwise keep the old one's extra frames.
pub(crate) fn refuse_non_empty(out: &Path, force: bool) -> Result<(), BadInput> {
    if !force && out.read_dir().is_ok_and(|mut d| d.next().is_some()) {
        return Err(BadInput(format!(
            "{}: directory is not empty (use --force to write into it)",
            out.display()
        )));
    }
    Ok(())
}

/// Renames a staged scan into `out`, then removes the files of an older scan there that the
/// new one does not have (frames beyond its own, a `tags.json`, a simulator's ground truth).
pub(crate) fn commit_scan(outputs: Outputs, out: &Path) -> anyhow::Result<()> {
    let written = outputs.commit()?;
    remove_stale_scan_files(out, &written, &GROUND_TRUTH_FILES)?;
    Ok(())
}

/// Runs `fusebot example`.
pub fn run(a: Args) -> anyhow::Result<()> {
    refuse_non_empty(&a.out, a.force)?;
    let n = write_example(&a.out, a.seed, a.camera, a.resolution)?;
    println!(
        "wrote an example scan with {n} frames to {}",
        a.out.display()
    );
    Ok(())
}
