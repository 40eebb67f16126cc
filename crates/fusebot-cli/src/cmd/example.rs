//! `fusebot example --out DIR`: writes the synthetic example scan.

use crate::exit::BadInput;
use fusebot_core::example::example_scan_with;
use fusebot_core::io::rfid_csv::write_rfid_csv;
use fusebot_core::io::{ScanContents, write_scan};
use fusebot_core::{GridSpec, Intrinsics};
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
    /// Write into a non-empty directory, replacing the scan files there.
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
    write_scan(
        out,
        &ScanContents {
            config: &ex.config,
            observations: &ex.observations,
            catalog: &ex.catalog,
            tags: None,
        },
    )?;
    write_rfid_csv(&out.join("rfid.csv"), &ex.reads)?;
    Ok(ex.observations.len())
}

/// Runs `fusebot example`.
pub fn run(a: Args) -> anyhow::Result<()> {
    if !a.force && a.out.read_dir().is_ok_and(|mut d| d.next().is_some()) {
        return Err(BadInput(format!(
            "{}: directory is not empty (use --force to write into it)",
            a.out.display()
        ))
        .into());
    }
    let n = write_example(&a.out, a.seed, a.camera, a.resolution)?;
    println!(
        "wrote an example scan with {n} frames to {}",
        a.out.display()
    );
    Ok(())
}
