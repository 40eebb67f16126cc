//! `fusebot render [SCENARIO.toml] --seed N --out SCAN/ [--phase-channels K]`: draws a simulated scene and writes its
//! square scan as a scan directory (core formats) plus `truth.json` and
//! `frames/NNN.instances.png`.

use crate::exit::BadInput;
use anyhow::Context;
use fusebot_sim::output::{RfidKind, write_scan_dir_with};
use fusebot_sim::{ScenarioSpec, SimError, Simulator};
use std::path::PathBuf;

/// Arguments of `fusebot render`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Scenario TOML (see docs/formats.md, "Simulator outputs"); the default scenario if absent.
    pub scenario: Option<PathBuf>,
    /// Seed of the scene and the sensor noise (overrides the scenario's `seed`).
    #[arg(long)]
    pub seed: Option<u64>,
    /// Output scan directory (created if missing).
    #[arg(long)]
    pub out: PathBuf,
    /// Write phase reads (this many hopping channels per antenna position) instead of ranges.
    #[arg(long, value_name = "N")]
    pub phase_channels: Option<usize>,
}

/// Runs `fusebot render`.
pub fn run(a: Args) -> anyhow::Result<()> {
    let mut spec = match &a.scenario {
        None => ScenarioSpec::default(),
        Some(p) => {
            let text = std::fs::read_to_string(p)
                .map_err(|e| BadInput(format!("cannot read scenario {}: {e}", p.display())))?;
            ScenarioSpec::from_toml_str(&text)
                .map_err(|e| BadInput(format!("scenario {}: {e}", p.display())))?
        }
    };
    if let Some(s) = a.seed {
        spec.seed = s;
    }
    let mut sim = Simulator::new(&spec).map_err(|e| match e {
        SimError::Spec(_) | SimError::Mesh { .. } => anyhow::Error::new(BadInput(e.to_string())),
        other => anyhow::Error::new(other),
    })?;
    let rfid = match a.phase_channels {
        None => RfidKind::Range,
        Some(0) => return Err(BadInput("--phase-channels must be at least 1".into()).into()),
        Some(n) => RfidKind::Phase {
            channels_per_stop: n,
        },
    };
    let summary = write_scan_dir_with(&mut sim, &a.out, rfid)
        .with_context(|| format!("writing the scan to {}", a.out.display()))?;
    println!(
        "wrote {}: {} frames, {} RFID reads, {} objects ({} tagged), scene draw {} of seed {}",
        a.out.display(),
        summary.frames,
        summary.reads,
        summary.objects,
        summary.tagged,
        sim.truth().draws,
        spec.seed
    );
    Ok(())
}
