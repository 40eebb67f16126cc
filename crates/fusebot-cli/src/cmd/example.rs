//! `fusebot example --out DIR`: writes the synthetic example scan.

use crate::exit::BadInput;
use fusebot_core::example::example_scan;
use fusebot_core::io::rfid_csv::write_rfid_csv;
use fusebot_core::io::{ScanContents, write_scan};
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
}

/// Writes the example scan into `out`; returns the number of frames.
pub fn write_example(out: &Path, seed: u64) -> anyhow::Result<usize> {
    let ex = example_scan(seed);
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
    let n = write_example(&a.out, a.seed)?;
    println!(
        "wrote an example scan with {n} frames to {}",
        a.out.display()
    );
    Ok(())
}
