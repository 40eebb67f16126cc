//! The next grasp on a robot's recorded scan (what `fusebot plan` writes to `decision.json`),
//! by RF-Visual extraction's selection (paper §V, Algorithm 1): if the target is in sight,
//! grasp it; else score every mask by the discounted vertical projection of the occupancy
//! distribution (eq. 1), take its best grasp quality (eq. 2), and choose by the τ rule.
//!
//! Two steps, so that a caller can check its outputs between them before the costly part:
//! [`PlanFrame::prepare`] (the target, the frame, its observation and masks) and
//! [`PlanFrame::decide`], which runs one step of the search loop a robot runs
//! ([`crate::search::plan_step`]: map, tags, perception, the distribution and the decision) on
//! the scan's replay ([`ScanReplay`]), with FuseBot's camera kept on the frame.

mod replay;
mod scan_map;

pub use replay::{ReplayError, ScanReplay};
pub use scan_map::{MappedScan, ScanTags, TagSource, TagsError, map_scan, scan_tags};

use crate::config::RunConfig;
use crate::io::{FrameFiles, Scan, ScanError, TargetSpec};
use crate::map::VisibilityMap;
use crate::observation::Observation;
use crate::occupancy::{BYTES_PER_VOXEL, DistributionMode};
use crate::policy::{
    Belief, Decision, FuseBot, Perceiver, Perception, PlannedGrasp, Policy, PolicyError,
    mask_scores,
};
use crate::search::{PlannedStep, SearchError, SearchSettings, plan_step};
use crate::vision::grasp::GraspEstimator;
use crate::vision::{
    DepthSegmenter, InstanceMasks, MaskSource, VisionError, VisionSettings, segment_frame,
};
use serde_json::{Value, json};
use std::path::PathBuf;

/// `decision.json`'s `target_detection` for a frame without a colour image (else `"on"`).
pub const TARGET_DETECTION_NO_COLOUR: &str = "off: no colour image";

/// Why a plan could not be made.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum PlanError {
    /// A file of the scan (its path, field and value).
    #[error(transparent)]
    Scan(#[from] ScanError),
    /// The scan's tags.
    #[error(transparent)]
    Tags(#[from] TagsError),
    /// Perception: sizes that disagree, a model file.
    #[error(transparent)]
    Vision(#[from] VisionError),
    /// The scan has no frame of the number asked for.
    #[error("{}: no frame {index:03} (the scan has frames {})", scan.display(), list_frames(have))]
    NoFrame {
        /// The scan directory.
        scan: PathBuf,
        /// The frame asked for.
        index: u32,
        /// The frames the scan has.
        have: Vec<u32>,
    },
    /// The replay asked for what a recording cannot give (another pose, a grasp).
    #[error(transparent)]
    Replay(ReplayError),
    /// The decision (or its occupancy distribution) failed on the scan.
    #[error("{}: {source}", scan.display())]
    Policy {
        /// The scan directory.
        scan: PathBuf,
        /// What failed.
        source: PolicyError,
    },
}

fn list_frames(have: &[u32]) -> String {
    let names: Vec<String> = have.iter().map(|i| format!("{i:03}")).collect();
    names.join(", ")
}

/// The frame `index` of `scan`, or an error listing the frames it has.
pub fn find_frame(scan: &Scan, index: u32) -> Result<&FrameFiles, PlanError> {
    scan.frame(index).ok_or_else(|| PlanError::NoFrame {
        scan: scan.root.clone(),
        index,
        have: scan.frames.iter().map(|f| f.index).collect(),
    })
}

/// A frame of a scan, ready to be planned on.
#[derive(Debug)]
pub struct PlanFrame {
    /// The opened scan (its frames are read and integrated by [`PlanFrame::decide`]).
    pub scan: Scan,
    /// The target's description (`scan.toml`'s `[target]`).
    pub target: TargetSpec,
    /// The frame's number.
    pub index: u32,
    /// The frame: depth, colour (when the scan has it), intrinsics, `T_world_camera`.
    pub observation: Observation,
    /// The vision settings: the configuration's, with the scan's `[vision]` keys over them.
    pub settings: VisionSettings,
    /// The frame's instance masks (external `NNN.masks.png` first).
    pub masks: InstanceMasks,
    /// Where the masks came from.
    pub mask_source: MaskSource,
}

/// A plan: `decision.json` and what it was made from.
#[derive(Debug)]
pub struct Plan {
    /// The document `fusebot plan` writes (docs/formats.md, "decision.json").
    pub document: Value,
    /// The decision.
    pub decision: Decision,
    /// The frame planned on.
    pub observation: Observation,
    /// Its perception.
    pub perception: Perception,
    /// The belief: map, tags, catalog, target and distribution.
    pub belief: Belief,
    /// Warnings for the user (a frame without colour, tags not localized), one line each.
    pub warnings: Vec<String>,
}

/// A planned grasp in the world: centre (metres, world frame), closing axis (unit vector,
/// world frame), yaw about +z, opening and depth below the item's top (metres), and the pixel
/// it was planned on.
fn grasp_json(g: &PlannedGrasp) -> Value {
    let (p, a) = (g.grasp.centre_world, g.grasp.closing_axis_world());
    json!({
        "pixel": [g.pixel.u, g.pixel.v],
        "position": [p.x, p.y, p.z],
        "closing_axis": [a.x, a.y, a.z],
        "yaw_rad": g.grasp.yaw_rad,
        "approach": [0.0, 0.0, -1.0],
        "opening_m": g.grasp.opening_m,
        "depth_m": g.grasp.depth_m,
        "quality": g.pixel.quality,
    })
}

impl PlanFrame {
    /// Frame `frame` of `scan` (default: the last one, the latest view), with its
    /// observation (refused when it can only give garbage) and masks, under `config`'s vision
    /// settings. The workspace grid is checked against the byte budget of the maps the plan
    /// allocates before anything is read.
    pub fn prepare(scan: Scan, frame: Option<u32>, config: &RunConfig) -> Result<Self, PlanError> {
        scan.check_grid_bytes(BYTES_PER_VOXEL.max(VisibilityMap::BYTES_PER_VOXEL))?;
        let target = scan.config.target.clone().ok_or_else(|| {
            ScanError::field(
                &scan.root.join("scan.toml"),
                "target.dims_m",
                "<missing>",
                "planning needs the target's size: add [target] dims_m = [a, b, c]",
            )
        })?;
        let index = frame.unwrap_or_else(|| scan.frames.last().map_or(0, |f| f.index));
        let files = find_frame(&scan, index)?;
        // The other frames are refused, as this one is, when the loop reads them.
        let observation = scan.checked_observation(files)?;
        let settings = VisionSettings::from_scan_over(&scan, config.perception.vision())?;
        let segmenter =
            DepthSegmenter::new(settings.segment.clone()).with_workspace(scan.config.workspace);
        let (masks, mask_source) = segment_frame(files, &observation, &segmenter)?;
        Ok(Self {
            scan,
            target,
            index,
            observation,
            settings,
            masks,
            mask_source,
        })
    }

    /// Plans with `estimator`'s grasp maps under `config`, the effective configuration (its
    /// hash goes into the document): one step of the search loop
    /// ([`crate::search::plan_step`]) on the scan's replay ([`ScanReplay`]), with FuseBot's
    /// selection and its camera kept on the frame. `g_i` is scored by the raw map quality. The
    /// loop reads the scan's frames and builds the map, the planned frame last.
    pub fn decide(self, estimator: GraspEstimator, config: &RunConfig) -> Result<Plan, PlanError> {
        let Self {
            scan,
            target,
            index,
            observation,
            settings,
            masks,
            mask_source,
        } = self;
        let scan_root = scan.root.clone();
        let root = scan_root.display().to_string();
        let failed = |source: PolicyError| PlanError::Policy {
            scan: scan_root.clone(),
            source,
        };
        let mut warnings = Vec::new();
        let model = estimator.model();
        // A depth-only frame plans with target detection off: the target is never in sight.
        let target_detection = if observation.color.is_some() {
            "on"
        } else {
            warnings.push(format!(
                "{root}: frame {index} has no colour image: target detection is off \
                 (the target is never in sight)"
            ));
            TARGET_DETECTION_NO_COLOUR
        };
        let segmentation = match mask_source {
            MaskSource::External(_) => "external",
            MaskSource::Segmenter => "depth",
        };
        // The masks `prepare` made (the scan's `NNN.masks.png`, else the depth segmenter's
        // with the settings and workspace the perceiver would use) go in as the replay's own,
        // so the frame is not segmented twice.
        let q = config.policy;
        let perceiver = Perceiver::new(settings, estimator).with_gripper(config.gripper.clone());
        let mut search = SearchSettings::from_config(config);
        search.resolution_m = scan.config.workspace.resolution();
        let mut chooser: Box<dyn Policy> = Box::new(FuseBot {
            gamma: q.gamma,
            tau: q.tau,
            move_camera: false,
            ..FuseBot::default()
        });
        let mut replay = ScanReplay::new(scan, index, observation, Some(masks), target)?;
        let step =
            plan_step(&mut replay, &mut chooser, &perceiver, &search).map_err(|e| match e {
                SearchError::Robot(ReplayError::Scan(e)) => PlanError::Scan(e),
                SearchError::Robot(ReplayError::Tags(e)) => PlanError::Tags(e),
                SearchError::Robot(e) => PlanError::Replay(e),
                SearchError::Perception(e) => PlanError::Vision(e),
                SearchError::Policy { source, .. } => failed(source),
            })?;
        for u in &step.unlocalized {
            warnings.push(format!("tag {} not localized: {}", u.epc, u.reason));
        }
        let tag_source = replay.tag_source();
        let PlannedStep {
            belief,
            observation: obs,
            perception,
            decision,
            ..
        } = step;
        let (dist, report) = belief.distribution().map_err(failed)?;
        let chosen = decision.grasp();
        let chosen_json = chosen.map(|g| {
            let r = decision.masks.iter().find(|r| Some(r.label) == g.label);
            json!({"label": g.label, "score": r.and_then(|r| r.score),
                   "grasp_quality": r.map(|r| perception.grasp_quality(r.label)),
                   "grasp": grasp_json(g)})
        });
        // Eq. 1's geometry of each mask (its voxel columns and top layer), for the record.
        let geometry = mask_scores(&perception.masks, &perception.points, dist, q.gamma)?;
        let masks_json: Vec<Value> = decision
            .masks
            .iter()
            .map(|r| {
                let g = geometry.iter().find(|g| g.label == r.label);
                json!({"label": r.label, "pixels": r.pixels,
                       "columns": g.map(|g| g.columns), "top_layer": g.and_then(|g| g.top_layer),
                       "score": r.score, "grasp_quality": perception.grasp_quality(r.label),
                       "target_pixels": r.target_pixels})
            })
            .collect();
        let mode = match &report.mode {
            DistributionMode::Untagged => json!("untagged"),
            DistributionMode::TaggedTarget(e) => json!({"tagged_target": e.0}),
        };
        let document = json!({
            "frame": index,
            "action": if chosen.is_some() { "grasp" } else { "none" },
            "reason": decision.reason,
            "chosen": chosen_json,
            "masks": masks_json,
            "target_in_sight": perception.detection.in_sight,
            "target_pixels": perception.detection.pixel_count,
            "target_detection": target_detection,
            "target_test": perception.target_test(),
            "segmentation": segmentation,
            "grasp_model": model.name(),
            "tau": q.tau,
            "gamma": q.gamma,
            "config_hash": config.hash(),
            "distribution": {"mode": mode, "tag_source": tag_source.name(),
                             "kernels": report.kernels.iter().map(|e| e.0.clone()).collect::<Vec<_>>()},
        });
        Ok(Plan {
            document,
            decision,
            observation: obs,
            perception,
            belief,
            warnings,
        })
    }
}
