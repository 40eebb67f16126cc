//! `fusebot render [SCENARIO.toml] --seed N --out SCAN/ [--phase-channels K]`: draws a simulated scene and writes its
//! square scan as a scan directory (core formats) plus `truth.json` and
//! `frames/NNN.instances.png`.

use super::example::{commit_scan, refuse_non_empty};
use crate::exit::BadInput;
use fusebot_core::io::Outputs;
use fusebot_sim::output::{RfidKind, stage_scan_dir};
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
    /// Output scan directory (created if missing; must be empty or absent unless --force).
    #[arg(long)]
    pub out: PathBuf,
    /// Write into a non-empty directory, replacing the scan there: its scan files are
    /// replaced, those of the old scan the new one lacks are removed, other files stay.
    #[arg(long)]
    pub force: bool,
    /// Write phase reads (this many hopping channels per antenna position) instead of ranges.
    #[arg(long, value_name = "N")]
    pub phase_channels: Option<usize>,
}

/// Runs `fusebot render`.
pub fn run(a: Args) -> anyhow::Result<()> {
    refuse_non_empty(&a.out, a.force)?;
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
    let mut outputs = Outputs::protecting(&a.scenario);
    // A file error stays a `ScanError` (exit 2), not hidden in the transparent `SimError`.
    let summary = stage_scan_dir(&mut sim, &mut outputs, &a.out, rfid).map_err(|e| match e {
        SimError::Scan(s) => anyhow::Error::new(s),
        other => anyhow::Error::new(other),
    })?;
    commit_scan(outputs, &a.out)?;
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
