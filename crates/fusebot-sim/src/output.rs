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
use fusebot_core::io::png_image::write_gray16;
use fusebot_core::io::rfid_csv::write_rfid_csv;
use fusebot_core::io::{ScanContents, write_scan};
use std::path::Path;

/// What [`write_scan_dir`] wrote.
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

fn io_err(path: &Path, e: std::io::Error) -> SimError {
    SimError::Scan(fusebot_core::io::error::io_error(
        path,
        "simulator output",
        e,
    ))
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
/// missing), with range reads.
pub fn write_scan_dir(sim: &mut Simulator, root: &Path) -> Result<ScanSummary, SimError> {
    write_scan_dir_with(sim, root, RfidKind::Range)
}

/// As [`write_scan_dir`], with the chosen kind of RFID reads.
pub fn write_scan_dir_with(
    sim: &mut Simulator,
    root: &Path,
    rfid: RfidKind,
) -> Result<ScanSummary, SimError> {
    std::fs::create_dir_all(root.join("frames")).map_err(|e| io_err(root, e))?;
    let plan = sim.scan_plan();
    let mut observations = Vec::with_capacity(plan.camera_poses.len());
    for (i, pose) in plan.camera_poses.iter().enumerate() {
        let (obs, ids) = sim.capture_with_instances(pose);
        write_gray16(
            &root.join("frames").join(format!("{i:03}.instances.png")),
            obs.depth.width(),
            obs.depth.height(),
            &ids,
        )?;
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
    write_scan(
        root,
        &ScanContents {
            config: &sim.scan_config(),
            observations: &observations,
            catalog: &catalog,
            tags: None,
        },
    )?;
    write_rfid_csv(&root.join("rfid.csv"), &reads)?;
    let truth = sim.truth();
    let p = root.join("truth.json");
    std::fs::write(&p, truth.to_json()).map_err(|e| io_err(&p, e))?;
    let p = root.join("scenario.toml");
    std::fs::write(&p, sim.spec().to_toml_string()).map_err(|e| io_err(&p, e))?;
    Ok(ScanSummary {
        frames: observations.len(),
        reads: reads.len(),
        tagged: catalog.len(),
        objects: truth.objects.iter().filter(|o| o.present).count(),
    })
}
