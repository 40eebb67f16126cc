//! `fusebot plan SCAN --out decision.json`: the next grasp for a robot's recorded scan, by
//! RF-Visual extraction's selection (paper §V, Algorithm 1): if the target is in sight, grasp
//! it; else score every mask by the discounted vertical projection of the occupancy
//! distribution (eq. 1), take its best grasp quality (eq. 2), and choose the highest score among
//! masks with quality above τ, or the highest score overall. With `--mcap OUT.mcap`, the
//! decision as a one-step Foxglove recording (at time 0).

use super::recording::RecordingArgs;
use super::scan_map::{map_scan, scan_tags};
use super::search_args::ConfigArgs;
use super::segment::{find_frame, input_error};
use crate::exit::BadInput;
use fusebot_core::io::foxglove::{GraspOutcome, StepScene};
use fusebot_core::io::{Outputs, ScanError};
use fusebot_core::occupancy::DistributionMode;
use fusebot_core::policy::{
    Belief, FuseBot, GraspScoring, Perception, PlannedGrasp, Policy, Step, mask_scores,
};
use fusebot_core::vision::{DepthSegmenter, MaskSource, VisionSettings, segment_frame};
use serde_json::{Value, json};
use std::path::PathBuf;

/// `decision.json`'s `target_detection` for a frame without a colour image (else `"on"`).
const TARGET_DETECTION_NO_COLOUR: &str = "off: no colour image";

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
    /// The run configuration, the grasp model and τ.
    #[command(flatten)]
    pub config: ConfigArgs,
    /// Discount per voxel below a mask's top, γ (`policy.gamma`, default 0.95).
    #[arg(long)]
    pub gamma: Option<f64>,
    /// The Foxglove recording.
    #[command(flatten)]
    pub recording: RecordingArgs,
}

/// A planned grasp in the world: centre (metres, world frame), closing axis (unit vector,
/// world frame), yaw about +z, opening (metres), and the pixel it was planned on.
fn grasp_json(g: &PlannedGrasp) -> Value {
    let (p, a) = (g.position_world, g.closing_axis_world);
    json!({
        "pixel": [g.pixel.u, g.pixel.v],
        "position": [p.x, p.y, p.z],
        "closing_axis": [a.x, a.y, a.z],
        "yaw_rad": g.yaw_rad,
        "approach": [0.0, 0.0, -1.0],
        "opening_m": g.opening_m,
        "quality": g.pixel.quality,
    })
}

/// Runs `fusebot plan`.
pub fn run(a: Args) -> anyhow::Result<()> {
    let mut config = a.config.load()?;
    if let Some(gamma) = a.gamma {
        if !(gamma.is_finite() && gamma > 0.0 && gamma <= 1.0) {
            return Err(BadInput(format!("--gamma {gamma}: must be in (0, 1]")).into());
        }
        config.policy.gamma = gamma;
    }
    let m = map_scan(&a.scan, fusebot_core::occupancy::BYTES_PER_VOXEL)?;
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
    // `map_scan` has already refused every frame that can only give garbage.
    let obs = scan.observation(frame)?;
    // The configuration's vision settings, with the scan's own `[vision]` keys over them.
    let settings = VisionSettings::from_scan_over(scan, config.perception.vision())?;
    let segmenter =
        DepthSegmenter::new(settings.segment.clone()).with_workspace(scan.config.workspace);
    let (masks, source) = segment_frame(frame, &obs, &segmenter).map_err(input_error)?;
    // `plan` scores g_i by the raw map quality: the maps' quality is always read.
    let estimator = a.config.estimator(&mut config, true)?;
    let mut outputs = Outputs::protecting(scan.files());
    for input in a.config.input_files(&config) {
        outputs.protect(&input);
    }
    // A recording that cannot be written stops the plan before it is made, and so does one
    // that would be written where the decision goes.
    let recorder = a.recording.stage(&mut outputs)?;
    let decision_what = "the decision (--out)";
    outputs.check(&a.out, decision_what)?;
    let maps = estimator.grasp_maps(&obs).map_err(input_error)?;
    let model = maps.model;
    // A depth-only frame plans with target detection off: the target is never in sight.
    let target_detection = if obs.color.is_some() {
        "on"
    } else {
        eprintln!(
            "fusebot: warning: {}: frame {index} has no colour image: target detection is off \
             (the target is never in sight)",
            a.scan.display()
        );
        TARGET_DETECTION_NO_COLOUR
    };
    let perception = if obs.color.is_some() {
        Perception::from_parts_checked(
            &obs,
            masks,
            maps,
            &settings.target,
            &GraspScoring::RawMap,
            &target.dims,
            &scan.config.workspace,
            &config.gripper,
        )
    } else {
        Perception::from_parts_without_target(&obs, masks, maps, &config.gripper)
    }
    .map_err(input_error)?;
    let (tags, tag_source) = scan_tags(scan, false, &config.localize)?;
    let catalog = scan.read_catalog()?;
    let q = config.policy;
    let mut belief = Belief::from_map(m.map, scan.config.max_range, catalog, target)
        .with_rf_kernel(q.rf_kernel)
        .with_target_kernel(q.target_kernel);
    belief.set_tags(tags);
    let mut policy = FuseBot {
        gamma: q.gamma,
        tau: q.tau,
        move_camera: false,
        ..FuseBot::default()
    };
    let decision = policy
        .decide(&Step {
            belief: &belief,
            observation: &obs,
            perception: &perception,
        })
        .map_err(|e| BadInput(format!("{}: {e}", a.scan.display())))?;
    let (_, report) = belief
        .distribution()
        .map_err(|e| BadInput(format!("{}: {e}", a.scan.display())))?;
    let chosen = decision.grasp();
    let chosen_json = chosen.map(|g| {
        let r = decision.masks.iter().find(|r| Some(r.label) == g.label);
        json!({"label": g.label, "score": r.and_then(|r| r.score),
               "grasp_quality": r.map(|r| r.grasp_quality), "grasp": grasp_json(g)})
    });
    // Eq. 1's geometry of each mask (its voxel columns and top layer), for the record.
    let (dist, _) = belief
        .distribution()
        .map_err(|e| BadInput(format!("{}: {e}", a.scan.display())))?;
    let geometry = mask_scores(&perception.masks, &obs, dist, q.gamma).map_err(input_error)?;
    let masks_json: Vec<Value> = decision
        .masks
        .iter()
        .map(|r| {
            let g = geometry.iter().find(|g| g.label == r.label);
            json!({"label": r.label, "pixels": r.pixels,
                   "columns": g.map(|g| g.columns), "top_layer": g.and_then(|g| g.top_layer),
                   "score": r.score, "grasp_quality": r.grasp_quality,
                   "target_pixels": r.target_pixels})
        })
        .collect();
    let mode = match &report.mode {
        DistributionMode::Untagged => json!("untagged"),
        DistributionMode::TaggedTarget(e) => json!({"tagged_target": e.0}),
    };
    let out = json!({
        "frame": index,
        "action": if chosen.is_some() { "grasp" } else { "none" },
        "reason": decision.reason,
        "chosen": chosen_json,
        "masks": masks_json,
        "target_in_sight": perception.detection.in_sight,
        "target_pixels": perception.detection.pixel_count,
        "target_detection": target_detection,
        "target_test": perception.detection.test.describe(),
        "segmentation": match source { MaskSource::External(_) => "external", MaskSource::Segmenter => "depth" },
        "grasp_model": model.name(),
        "tau": q.tau,
        "gamma": q.gamma,
        "config_hash": config.hash(),
        "distribution": {"mode": mode, "tag_source": tag_source.name(),
                         "kernels": report.kernels.iter().map(|e| e.0.clone()).collect::<Vec<_>>()},
    });
    if let Some(mut r) = recorder {
        r.record_step(&StepScene {
            step: 1,
            time_s: 0.0,
            observation: &obs,
            masks: &perception.masks,
            belief: &belief,
            grasp: chosen.map(|g| (g, GraspOutcome::Planned)),
            reason: &decision.reason,
        })?;
        r.finish_file()?;
    }
    outputs.put(
        &a.out,
        decision_what,
        serde_json::to_string_pretty(&out).expect("json").as_bytes(),
    )?;
    outputs.commit()?;
    match chosen {
        Some(g) => println!(
            "plan: grasp mask {} of {} ({}); grasp model {}; wrote {}",
            g.label.unwrap_or(0),
            perception.masks.count(),
            decision.reason,
            model.name(),
            a.out.display()
        ),
        None => println!(
            "plan: {} in frame {index}; wrote {}",
            decision.reason,
            a.out.display()
        ),
    }
    Ok(())
}
