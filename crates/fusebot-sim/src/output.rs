//! Writing a simulated scan as a scan directory in the core's format, plus the ground truth:
//!
//! ```text
//! SCAN/
//!   scan.toml, intrinsics.json, catalog.toml, rfid.csv      (core formats)
//!   frames/NNN.{depth.png,color.png,pose.json}              (core formats)
//!   frames/NNN.instances.png   16-bit, 0 = table/background, else the object id of truth.json
//!   truth.json                 objects, target_id, tags (ground truth, for evaluation)
//!   scenario.toml              the scenario that drew the scene, with its seed
//! ```

use crate::error::SimError;
use crate::sim::Simulator;
use fusebot_core::io::png_image::gray16_png_bytes;
use fusebot_core::io::rfid_csv::rfid_csv_text;
use fusebot_core::io::scan::stage_scan;
use fusebot_core::io::{Outputs, ScanContents};
use std::path::Path;

/// The files a simulated scan holds besides the core's scan files (and
/// `frames/NNN.instances.png`): the ground truth and the scenario.
pub const GROUND_TRUTH_FILES: [&str; 2] = ["truth.json", "scenario.toml"];

/// What [`stage_scan_dir`] staged.
#[derive(Debug, Clone, PartialEq)]
pub struct ScanSummary {
    /// Frames written.
    pub frames: usize,
    /// RFID reads written.
    pub reads: usize,
    /// Tagged items in the catalog.
    pub tagged: usize,
    /// Items in the scene.
    pub objects: usize,
}

/// Which RFID reads `rfid.csv` gets.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum RfidKind {
    /// Time-of-flight ranges (`range_m`).
    #[default]
    Range,
    /// Wrapped phases of a commercial reader (`phase_rad`, `frequency_hz`), this many hopping
    /// channels per antenna position.
    Phase {
        /// Channels read at each antenna position, ≥ 1.
        channels_per_stop: usize,
    },
}

/// Runs the scenario's square scan on `sim` and writes everything to `root` (created if
/// missing), with range reads; every file appears at once ([`Outputs`]).
pub fn write_scan_dir(sim: &mut Simulator, root: &Path) -> Result<ScanSummary, SimError> {
    let mut out = Outputs::new();
    let summary = stage_scan_dir(sim, &mut out, root, RfidKind::Range)?;
    out.commit().map_err(fusebot_core::io::ScanError::from)?;
    Ok(summary)
}

/// Runs the scenario's square scan on `sim` and stages the scan directory `root` into `out`,
/// with the chosen kind of RFID reads; nothing is in place before `out` is committed.
pub fn stage_scan_dir(
    sim: &mut Simulator,
    out: &mut Outputs,
    root: &Path,
    rfid: RfidKind,
) -> Result<ScanSummary, SimError> {
    let plan = sim.scan_plan();
    let mut observations = Vec::with_capacity(plan.camera_poses.len());
    let what = "a scan file";
    let put = |out: &mut Outputs, path: &Path, bytes: &[u8]| {
        out.put(path, what, bytes)
            .map_err(|e| SimError::Scan(e.into()))
    };
    for (i, pose) in plan.camera_poses.iter().enumerate() {
        let (obs, ids) = sim.capture_with_instances(pose);
        let path = root.join("frames").join(format!("{i:03}.instances.png"));
        let bytes = gray16_png_bytes(&path, obs.depth.width(), obs.depth.height(), &ids)?;
        put(out, &path, &bytes)?;
        observations.push(obs);
    }
    let travel_s = plan.path_length_m / sim.spec().timing.arm_speed_m_s;
    let per_stop = travel_s / plan.antenna_path.len().max(1) as f64;
    let reads = match rfid {
        RfidKind::Range => sim.rfid_reads(&plan.antenna_path, per_stop),
        RfidKind::Phase { channels_per_stop } => {
            sim.rfid_phase_reads(&plan.antenna_path, channels_per_stop.max(1), per_stop)
        }
    };
    let catalog = sim.catalog();
    stage_scan(
        out,
        root,
        &ScanContents {
            config: &sim.scan_config(),
            observations: &observations,
            catalog: &catalog,
            tags: None,
        },
    )?;
    put(
        out,
        &root.join("rfid.csv"),
        rfid_csv_text(&reads).as_bytes(),
    )?;
    let truth = sim.truth();
    let [truth_file, scenario_file] = GROUND_TRUTH_FILES;
    put(out, &root.join(truth_file), truth.to_json().as_bytes())?;
    put(
        out,
        &root.join(scenario_file),
        sim.spec().to_toml_string().as_bytes(),
    )?;
    Ok(ScanSummary {
        frames: observations.len(),
        reads: reads.len(),
        tagged: catalog.len(),
        objects: truth.objects.iter().filter(|o| o.present).count(),
    })
}
