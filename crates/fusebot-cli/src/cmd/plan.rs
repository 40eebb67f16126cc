//! `fusebot plan SCAN --out decision.json`: the next grasp for a robot's recorded scan, by
//! RF-Visual extraction's selection (paper §V, Algorithm 1): if the target is in sight, grasp
//! it; else score every mask by the discounted vertical projection of the occupancy
//! distribution (eq. 1), take its best grasp quality (eq. 2), and choose the highest score among
//! masks with quality above τ, or the highest score overall.

use super::scan_map::{map_scan, scan_tags};
use super::segment::{find_frame, input_error};
use crate::exit::BadInput;
use fusebot_core::io::ScanError;
use fusebot_core::io::error::write_bytes;
use fusebot_core::occupancy::{DistributionMode, compute_distribution};
use fusebot_core::policy::{DEFAULT_GAMMA, DEFAULT_TAU, MaskCandidate, choose_mask, mask_scores};
use fusebot_core::vision::grasp::{AnalyticParams, Grasp, GraspEstimator};
use fusebot_core::vision::{
    DepthSegmenter, MaskSource, VisionSettings, detect_target, segment_frame,
};
use fusebot_core::{DepthImage, Observation};
use serde_json::{Value, json};
use std::path::PathBuf;

/// Arguments of `fusebot plan`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The scan directory (needs `[target] dims_m` in scan.toml).
    pub scan: PathBuf,
    /// Where to write the decision (JSON).
    #[arg(long)]
    pub out: PathBuf,
    /// The frame to plan on (default: the last one, the latest view).
    #[arg(long)]
    pub frame: Option<u32>,
    /// The models directory or the GG-CNN weights file (default: $FUSEBOT_MODELS, then
    /// ../shared/models; the analytic model runs when none holds weights).
    #[arg(long)]
    pub models: Option<PathBuf>,
    /// Use the analytic grasp model even when GG-CNN weights are available.
    #[arg(long)]
    pub analytic: bool,
    /// Grasp-quality threshold τ.
    #[arg(long, default_value_t = DEFAULT_TAU)]
    pub tau: f64,
    /// Discount per voxel below a mask's top, γ.
    #[arg(long, default_value_t = DEFAULT_GAMMA)]
    pub gamma: f64,
}

/// A grasp in the world: the centre (metres, world frame), the closing axis (unit vector,
/// world frame, horizontal for a camera looking down) and the opening (metres).
fn grasp_json(obs: &Observation, g: &Grasp) -> Option<Value> {
    let d = obs.depth.at(g.u, g.v);
    if !DepthImage::is_valid(d) {
        return None;
    }
    let k = &obs.intrinsics;
    let d = d as f64;
    let centre = obs
        .pose
        .camera_to_world(&k.deproject(g.u as f64, g.v as f64, d));
    // The maps' closing axis is (cos θ, −sin θ) in image (u, v): the world vector from the
    // centre to the point one pixel along it, at the same depth.
    let (s, c) = (g.angle as f64).sin_cos();
    let along = obs
        .pose
        .camera_to_world(&k.deproject(g.u as f64 + c, g.v as f64 - s, d));
    let dir = (along - centre).normalize();
    let opening = g.opening_m(d, k.fx);
    Some(json!({
        "pixel": [g.u, g.v],
        "position": [centre.x, centre.y, centre.z],
        "closing_axis": [dir.x, dir.y, dir.z],
        "yaw_rad": dir.y.atan2(dir.x),
        "approach": [0.0, 0.0, -1.0],
        "opening_m": opening,
        "quality": g.quality,
    }))
}

/// Runs `fusebot plan`.
pub fn run(a: Args) -> anyhow::Result<()> {
    let m = map_scan(&a.scan)?;
    let scan = &m.scan;
    let target = scan.config.target.clone().ok_or_else(|| {
        ScanError::field(
            &scan.root.join("scan.toml"),
            "target.dims_m",
            "<missing>",
            "planning needs the target's size: add [target] dims_m = [a, b, c]",
        )
    })?;
    let index = a
        .frame
        .unwrap_or_else(|| scan.frames.last().map_or(0, |f| f.index));
    let frame = find_frame(scan, index)?;
    let obs = scan.observation(frame)?;
    let settings = VisionSettings::from_scan(scan)?;
    let segmenter = DepthSegmenter::new(settings.segment.clone());
    let (masks, source) = segment_frame(frame, &obs, &segmenter).map_err(input_error)?;
    let estimator = if a.analytic {
        GraspEstimator::Analytic(AnalyticParams::default())
    } else {
        GraspEstimator::from_models(a.models.as_deref()).map_err(input_error)?
    };
    let maps = estimator.grasp_maps(&obs).map_err(input_error)?;
    let best = maps.best_per_instance(&masks).map_err(input_error)?;
    let detection = detect_target(&obs, &settings.target).map_err(input_error)?;
    let target_px = detection.pixels_per_instance(&masks).map_err(input_error)?;

    let (tags, tag_source) = scan_tags(scan, false)?;
    let (dist, report) = compute_distribution(&m.map.uncertainty(), &tags, &scan.catalog, &target)
        .map_err(|e| BadInput(format!("{}: {e}", a.scan.display())))?;
    let scores = mask_scores(&masks, &obs, &dist, a.gamma).map_err(input_error)?;

    let candidates: Vec<MaskCandidate> = scores
        .iter()
        .map(|s| MaskCandidate {
            label: s.label,
            score: s.score,
            grasp_quality: best
                .get(s.label as usize - 1)
                .copied()
                .flatten()
                .map_or(0.0, |g| g.quality as f64),
        })
        .collect();
    let selection = choose_mask(&candidates, detection.in_sight, &target_px, a.tau);
    let chosen = selection.map(|s| s.label);
    let chosen_json = chosen.map(|l| {
        let c = candidates.iter().find(|c| c.label == l);
        let grasp = best.get(l as usize - 1).copied().flatten().and_then(|g| grasp_json(&obs, &g));
        json!({"label": l, "score": c.map(|c| c.score), "grasp_quality": c.map(|c| c.grasp_quality), "grasp": grasp})
    });
    let masks_json: Vec<Value> = scores
        .iter()
        .zip(&candidates)
        .map(|(s, c)| {
            json!({"label": s.label, "pixels": s.pixels, "columns": s.columns, "top_layer": s.top_layer,
                   "score": s.score, "grasp_quality": c.grasp_quality,
                   "target_pixels": target_px.get(s.label as usize - 1).copied().unwrap_or(0)})
        })
        .collect();
    let mode = match &report.mode {
        DistributionMode::Untagged => json!("untagged"),
        DistributionMode::TaggedTarget(e) => json!({"tagged_target": e.0}),
    };
    let decision = json!({
        "frame": index,
        "action": if chosen.is_some() { "grasp" } else { "none" },
        "reason": selection.map_or("no masks in this frame", |s| s.reason.describe()),
        "chosen": chosen_json,
        "masks": masks_json,
        "target_in_sight": detection.in_sight,
        "target_pixels": detection.pixel_count,
        "segmentation": match source { MaskSource::External(_) => "external", MaskSource::Segmenter => "depth" },
        "grasp_model": maps.model.name(),
        "tau": a.tau,
        "gamma": a.gamma,
        "distribution": {"mode": mode, "tag_source": tag_source.name(),
                         "kernels": report.kernels.iter().map(|e| e.0.clone()).collect::<Vec<_>>()},
    });
    write_bytes(
        &a.out,
        serde_json::to_string_pretty(&decision)
            .expect("json")
            .as_bytes(),
    )?;
    match chosen {
        Some(l) => println!(
            "plan: grasp mask {l} of {} ({}); grasp model {}; wrote {}",
            masks.count(),
            selection.map_or("", |s| s.reason.describe()),
            maps.model.name(),
            a.out.display()
        ),
        None => println!("plan: no masks in frame {index}; wrote {}", a.out.display()),
    }
    Ok(())
}
