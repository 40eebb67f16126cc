//! `fusebot export-points SCAN --out DIR`: each frame's valid depth pixels as world-frame points,
//! for feeding the same data to other mapping tools (e.g. OctoMap in
//! `scripts/bench-vs-octomap.sh`).
//!
//! Writes `DIR/NNN.points.bin`: little-endian `f32`, first the camera centre (x, y, z), then every
//! valid pixel's point (x, y, z), row-major, world frame, metres.

use fusebot_core::DepthImage;
use fusebot_core::io::{Outputs, Scan};
use std::path::PathBuf;

/// Arguments of `fusebot export-points`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The scan directory.
    pub scan: PathBuf,
    /// Output directory.
    #[arg(long)]
    pub out: PathBuf,
}

/// Runs `fusebot export-points`.
pub fn run(a: Args) -> anyhow::Result<()> {
    let scan = Scan::open(&a.scan)?;
    let mut out = Outputs::protecting(scan.files());
    let mut counts = Vec::new();
    for frame in &scan.frames {
        let obs = scan.observation(frame)?;
        let c = obs.pose.centre_world();
        let mut bytes: Vec<u8> = Vec::new();
        let mut put = |p: [f64; 3]| {
            for x in p {
                bytes.extend_from_slice(&(x as f32).to_le_bytes());
            }
        };
        put([c.x, c.y, c.z]);
        let mut n = 0usize;
        for v in 0..obs.depth.height() {
            for u in 0..obs.depth.width() {
                let d = obs.depth.at(u, v);
                if DepthImage::is_valid(d) {
                    let p = obs
                        .pose
                        .camera_to_world(&obs.intrinsics.deproject(u as f64, v as f64, d as f64));
                    put([p.x, p.y, p.z]);
                    n += 1;
                }
            }
        }
        let path = a.out.join(format!("{:03}.points.bin", frame.index));
        out.put(&path, "a frame's points", &bytes)?;
        counts.push((path, n));
    }
    out.commit()?;
    for (path, n) in counts {
        println!("{}: {n} points", path.display());
    }
    Ok(())
}
