//! `fusebot demo`: the main job until the benchmark lands. Writes the example scan, builds the
//! visibility map and the occupancy distribution, and draws both.

use super::example::{CameraChoice, write_example};
use std::path::PathBuf;

/// Arguments of `fusebot demo`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Output directory (its `scan/`, `vis.*` and `p.*` are replaced).
    #[arg(long, default_value = "out/demo")]
    pub out: PathBuf,
}

/// Runs `fusebot demo`.
pub fn run(a: Args) -> anyhow::Result<()> {
    let scan = a.out.join("scan");
    if scan.exists() {
        std::fs::remove_dir_all(&scan)
            .map_err(|e| anyhow::anyhow!("{}: cannot replace: {e}", scan.display()))?;
    }
    let n = write_example(&scan, 0, CameraChoice::Small, 0.025)?;
    println!(
        "wrote an example scan with {n} frames to {}",
        scan.display()
    );
    super::map::run(super::map::Args {
        scan: scan.clone(),
        out: a.out.join("vis.npy"),
        png: Some(a.out.join("vis.png")),
    })?;
    super::distribution::run(super::distribution::Args {
        scan,
        out: a.out.join("p.npy"),
        png: Some(a.out.join("p.png")),
        use_tags_json: false,
        rf_kernel: Default::default(),
        target_kernel: Default::default(),
    })?;
    println!(
        "pictures: {} and {}",
        a.out.join("vis.png").display(),
        a.out.join("p.png").display()
    );
    Ok(())
}
