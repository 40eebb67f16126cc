//! `fusebot distribution SCAN --out p.npy`: the target's 3D occupancy distribution.

use super::scan_map::{map_scan, scan_tags};
use crate::exit::BadInput;
use fusebot_core::io::Outputs;
use fusebot_core::io::grid_file::stage_grid;
use fusebot_core::io::png_image::stage_rgb_png;
use fusebot_core::occupancy::{
    DistributionMode, DistributionModels, RfKernelModel, TargetKernelModel,
    compute_distribution_with,
};
use fusebot_core::viz::value_picture;
use serde_json::json;
use std::path::PathBuf;
use std::time::Instant;

/// Arguments of `fusebot distribution`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The scan directory (needs `[target] dims_m` in scan.toml).
    pub scan: PathBuf,
    /// Output `.npy` (float32, shape (nx, ny, nz), sums to 1); a JSON sidecar with the same stem is written beside it.
    #[arg(long)]
    pub out: PathBuf,
    /// Also write a PNG picture of the distribution here.
    #[arg(long)]
    pub png: Option<PathBuf>,
    /// Use an existing tags.json instead of localizing rfid.csv.
    #[arg(long)]
    pub use_tags_json: bool,
    /// The RF kernel: `occupancy` (the probability that a tagged item occupies each voxel) or
    /// `paper` (the paper's literal formula, for ablation).
    #[arg(long, value_name = "MODEL", default_value_t = RfKernelModel::default())]
    pub rf_kernel: RfKernelModel,
    /// The target kernel: `paper` (the paper's Gaussian kernel) or `fit` (where the target's
    /// box fits in unobserved space, for ablation).
    #[arg(long, value_name = "MODEL", default_value_t = TargetKernelModel::default())]
    pub target_kernel: TargetKernelModel,
}

/// Runs `fusebot distribution`.
pub fn run(a: Args) -> anyhow::Result<()> {
    let m = map_scan(&a.scan, fusebot_core::occupancy::BYTES_PER_VOXEL)?;
    let scan_toml = m.scan.root.join("scan.toml");
    let target = m.scan.config.target.clone().ok_or_else(|| {
        fusebot_core::io::ScanError::field(
            &scan_toml,
            "target.dims_m",
            "<missing>",
            "the distribution needs the target's size: add [target] dims_m = [a, b, c]",
        )
    })?;
    let (tags, source) = scan_tags(&m.scan, a.use_tags_json, &Default::default())?;
    let catalog = m.scan.read_catalog()?;
    let t = Instant::now();
    let c = m.map.uncertainty();
    let models = DistributionModels {
        rf_kernel: a.rf_kernel,
        target_kernel: a.target_kernel,
    };
    let (d, report) = compute_distribution_with(&c, &tags, &catalog, &target, models)
        .map_err(|e| BadInput(format!("{}: {e}", a.scan.display())))?;
    let dist_s = t.elapsed().as_secs_f64();
    let (best, p) = d.argmax();
    let centre = d.grid().spec().centre(best);
    let mode = match &report.mode {
        DistributionMode::Untagged => json!("untagged"),
        DistributionMode::TaggedTarget(e) => json!({"tagged_target": e.0}),
    };
    let skipped: Vec<_> = report
        .skipped
        .iter()
        .map(|s| json!({"epc": s.epc.0, "reason": s.reason}))
        .collect();
    for s in &report.skipped {
        eprintln!("fusebot: warning: tag {} not used: {}", s.epc, s.reason);
    }
    // Nothing is in place until every output is written; none overwrites a file of the scan.
    let mut out = Outputs::protecting(m.scan.files());
    let side = stage_grid(
        &mut out,
        &a.out,
        "the distribution (--out)",
        d.grid(),
        json!({
            "kind": "distribution",
            "mode": mode,
            "tag_source": source.name(),
            "rf_kernel": report.rf_kernel,
            "target_kernel": report.target_kernel,
            "kernels": report.kernels.iter().map(|e| e.0.clone()).collect::<Vec<_>>(),
            "skipped": skipped,
            "argmax": {"voxel": [best.ix, best.iy, best.iz], "centre": [centre.x, centre.y, centre.z], "p": p},
        }),
    )?;
    if let Some(png) = &a.png {
        let picture = value_picture(d.grid(), "OCCUPANCY DISTRIBUTION", None);
        stage_rgb_png(&mut out, png, "the picture (--png)", &picture)?;
    }
    out.commit()?;
    println!(
        "distribution: {} frames, {} tags ({}), {} RF kernels ({}), mode {}; most likely voxel {:?} at ({:.3}, {:.3}, {:.3}) m with p = {:.5}; integration {:.1} ms, distribution {:.1} ms",
        m.scan.frames.len(),
        tags.len(),
        source.name(),
        report.kernels.len(),
        report.rf_kernel,
        mode,
        [best.ix, best.iy, best.iz],
        centre.x,
        centre.y,
        centre.z,
        p,
        m.integrate_s * 1e3,
        dist_s * 1e3
    );
    println!("wrote {} and {}", a.out.display(), side.display());
    Ok(())
}
