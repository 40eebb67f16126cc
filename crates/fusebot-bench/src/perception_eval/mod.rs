//! The perception stack measured on simulated scenes against the simulator's ground truth
//! (`fusebot perception-eval`; issue 5, "Measured quality"; issue 12, dressed frames).
//!
//! Every (dressing, resolution) pair is a *condition* ([`Condition`]). Dressed scenes are
//! [`dressed_spec`]: the default scenario plus robot base, wall, second table, a bin, the D4xx
//! sensor model and the views tilted 5° · (seed mod 14) from vertical. Each scene is built and
//! scanned once at 640×480; the evaluated view is taken again in every other camera mode, and
//! items smaller than [`min_gt_pixels`] (400 px at 640×480, scaled with the pixel footprint)
//! are ignored. Grasps are measured on the plain 640×480 frames only. With the defaults
//! (plain, 640×480) the output is that of issue 5.
//!
//! For each scene seed `S, S+1, …` (the default [`ScenarioSpec`] otherwise):
//! - the square scan is run and ONE frame is evaluated: the scan view with the most
//!   ground-truth item pixels (the first such view on ties);
//! - **segmentation** ([`segmentation`]): the run configuration's `[perception.segment]`
//!   [`DepthSegmenter`], inside the scene's workspace box, on that frame against the
//!   simulator's instance image. Ground-truth items with at least [`MIN_GT_PIXELS`] visible
//!   pixels are *evaluated*; visible items with fewer are *ignored*. Predicted masks and
//!   evaluated items are matched one-to-one, greedily by decreasing IoU, among pairs with
//!   IoU ≥ 0.5. A match is a true positive; an evaluated item left unmatched is a false
//!   negative; a predicted mask left unmatched is a false positive unless its IoU with some
//!   ignored item is ≥ 0.5 (then it is not counted at all). Precision = TP / (TP + FP) and
//!   recall = TP / (TP + FN) are pooled over all scenes; mean IoU is over all matched pairs;
//! - **grasping** ([`grasp`]): for GG-CNN (when the caller gives its estimator) and for the
//!   analytic fallback, the highest-quality pixel of the frame restricted to pixels of
//!   predicted masks becomes a grasp (angle θ of GG-CNN's convention → image angle −θ, opening
//!   = width px · depth / fx, capped at the gripper's opening; the gripper is the
//!   configuration's `[gripper]`) executed with that gripper on a freshly rebuilt simulator of
//!   the same spec and seed, so both models face the same pile. Success = the grasp lifted
//!   something (a distractor or the target); the outcomes are counted by name
//!   ([`grasp::GraspTally`]; a failed grasp by [`fusebot_sim::GraspFailure::name`], the name
//!   the step logs' `grasp_failure` begins with).
//!
//! Everything is seeded: the same plan gives the same numbers.

pub mod error;
pub mod grasp;
pub mod segmentation;

pub use error::PerceptionEvalError;
use grasp::{GraspResult, GraspTally, best_grasp_outcome};
use segmentation::{SegCounts, evaluate_segmentation};

use fusebot_core::Intrinsics;
use fusebot_core::config::RunConfig;
use fusebot_core::vision::{DepthSegmenter, GraspEstimator, Segmenter};
use fusebot_sim::sensor::d4xx_intrinsics;
use fusebot_sim::{DressingSpec, ScenarioSpec, Simulator};
use serde_json::{Value, json};
use std::collections::{BTreeMap, HashMap};

/// Ground-truth items with fewer visible pixels (at 640×480) are ignored by the segmentation
/// metrics.
pub const MIN_GT_PIXELS: usize = 400;
/// The IoU a predicted mask needs with an item to count as finding it.
pub const IOU_THRESHOLD: f64 = 0.5;
/// For the failure breakdown: an item "is in" a mask (or a mask "holds" part of an item) when
/// the overlap is at least this fraction of the mask's (resp. the item's) pixels.
pub const SUBSTANTIAL: f64 = 0.1;

/// A camera mode `WIDTHxHEIGHT`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Resolution {
    /// Width, pixels.
    pub width: usize,
    /// Height, pixels.
    pub height: usize,
}

impl std::fmt::Display for Resolution {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}x{}", self.width, self.height)
    }
}

/// The view tilt of dressed scene `seed`, degrees from vertical: 0°, 5°, …, 65° in turn.
pub fn dressed_tilt_deg(seed: u64) -> f64 {
    5.0 * (seed % 14) as f64
}

/// The dressed scenario of `seed`: the default scenario with robot base, wall, second table, a
/// 0.12 m bin around the workspace, the D4xx sensor model and the views tilted
/// [`dressed_tilt_deg`].
pub fn dressed_spec(seed: u64) -> ScenarioSpec {
    ScenarioSpec {
        seed,
        dressing: DressingSpec::full(dressed_tilt_deg(seed)),
        ..ScenarioSpec::default()
    }
}

/// `base` (a dressed scenario of the caller's) for scene `seed`: its seed and view tilt set as
/// for [`dressed_spec`].
pub fn dressed_from(base: &ScenarioSpec, seed: u64) -> ScenarioSpec {
    let mut spec = base.clone();
    spec.seed = seed;
    spec.dressing.view_tilt_deg = dressed_tilt_deg(seed);
    spec
}

/// Items smaller than this many pixels are ignored at intrinsics `k`: [`MIN_GT_PIXELS`] at the
/// D415's 615 px focal length, scaled by `fx · fy / 615²`, so the smallest evaluated item has
/// the same angular (and, at a given distance, metric) size at every resolution: 400 px at
/// 640×480, 900 px at 1280×720.
pub fn min_gt_pixels(k: &Intrinsics) -> usize {
    (MIN_GT_PIXELS as f64 * k.fx * k.fy / (615.0 * 615.0)).round() as usize
}

/// What to evaluate.
#[derive(Debug, Clone, PartialEq)]
pub struct EvalPlan {
    /// Number of scenes (seeds `first_seed`, `first_seed + 1`, …).
    pub scenes: u64,
    /// Seed of the first scene.
    pub first_seed: u64,
    /// Which scenes, in order: `false` plain (the default scenario), `true` dressed.
    pub dressings: Vec<bool>,
    /// The camera modes; every mode evaluates the same view of the same scene.
    pub resolutions: Vec<Resolution>,
    /// The dressed scenes' scenario ([`dressed_from`]); `None`: [`dressed_spec`].
    pub dressed_base: Option<ScenarioSpec>,
    /// The run configuration: its `[perception.segment]` and `[perception.analytic]` set the
    /// segmenter and the analytic grasp model, its `[gripper]` the gripper.
    pub config: RunConfig,
}

impl EvalPlan {
    /// The conditions, dressing by dressing, each over every resolution; none evaluated yet.
    pub fn conditions(&self) -> Vec<Condition> {
        self.dressings
            .iter()
            .flat_map(|&dressed| {
                self.resolutions.iter().map(move |&r| {
                    let k = d4xx_intrinsics(r.width, r.height);
                    Condition {
                        dressed,
                        resolution: r,
                        min_px: min_gt_pixels(&k),
                        intrinsics: k,
                        total: SegCounts::default(),
                        per_scene: Vec::new(),
                    }
                })
            })
            .collect()
    }

    /// The index of the condition whose grasps are measured: the plain frames at the D415's
    /// 640×480; `None` when the plan has none (then no grasp is measured and no GG-CNN needed).
    pub fn grasp_condition(&self) -> Option<usize> {
        self.conditions()
            .iter()
            .position(|c| !c.dressed && c.intrinsics == Intrinsics::d415_default())
    }

    /// The scene of `seed` under a dressing.
    fn spec(&self, dressed: bool, seed: u64) -> ScenarioSpec {
        if dressed {
            match &self.dressed_base {
                Some(base) => dressed_from(base, seed),
                None => dressed_spec(seed),
            }
        } else {
            ScenarioSpec {
                seed,
                ..ScenarioSpec::default()
            }
        }
    }
}

/// One (dressing, resolution) condition and its tally.
#[derive(Debug, Clone, PartialEq)]
pub struct Condition {
    /// Dressed scenes (else plain).
    pub dressed: bool,
    /// The camera mode.
    pub resolution: Resolution,
    /// The camera's intrinsics in that mode ([`d4xx_intrinsics`]).
    pub intrinsics: Intrinsics,
    /// Items with fewer visible pixels are ignored ([`min_gt_pixels`]).
    pub min_px: usize,
    /// The segmentation counts pooled over the scenes evaluated so far.
    pub total: SegCounts,
    /// Each scene's `per_scene` object of `results.json`, in order.
    pub per_scene: Vec<Value>,
}

impl Condition {
    /// `plain 640x480`, `dressed 1280x720`, ….
    pub fn name(&self) -> String {
        format!(
            "{} {}",
            if self.dressed { "dressed" } else { "plain" },
            self.resolution
        )
    }

    /// Its `segmentation` object of `results.json`: the pooled counts, precision, recall,
    /// mean IoU and the breakdown by shape.
    pub fn summary_json(&self) -> Value {
        let t = &self.total;
        let by_shape: BTreeMap<&str, Value> = t
            .by_shape
            .iter()
            .map(|(k, v)| {
                (
                    *k,
                    json!({"evaluated": v[0], "matched": v[1], "merged": v[2], "split": v[3], "missed": v[4], "partial": v[5], "fragment_false_positives": v[6]}),
                )
            })
            .collect();
        json!({
            "evaluated_items": t.evaluated,
            "ignored_items": t.ignored_items,
            "predicted_masks": t.predicted,
            "true_positives": t.tp,
            "false_positives": t.fp,
            "ignored_predictions": t.ignored_predictions,
            "false_positives_one_item": t.fp_kind[0],
            "false_positives_several_items": t.fp_kind[1],
            "false_positives_no_item": t.fp_kind[2],
            "precision": t.precision(),
            "recall": t.recall(),
            "mean_iou": t.mean_iou(),
            "by_shape": by_shape,
        })
    }
}

/// One scene evaluated in one condition, as [`evaluate`] reports it when done.
#[derive(Debug, Clone, Copy)]
pub struct SceneRow<'a> {
    /// The condition.
    pub condition: &'a Condition,
    /// The scene's seed.
    pub seed: u64,
    /// The evaluated scan view's index.
    pub view: usize,
    /// The frame's segmentation counts.
    pub segmentation: &'a SegCounts,
    /// GG-CNN's best grasp (grasp condition only, with GG-CNN).
    pub ggcnn: Option<&'a GraspResult>,
    /// The analytic model's best grasp (grasp condition only).
    pub analytic: Option<&'a GraspResult>,
}

/// What [`evaluate`] measured.
#[derive(Debug, Clone, PartialEq)]
pub struct Evaluation {
    /// Every condition with its tally, in [`EvalPlan::conditions`] order.
    pub conditions: Vec<Condition>,
    /// [`EvalPlan::grasp_condition`].
    pub grasp_condition: Option<usize>,
    /// GG-CNN's grasps, when it ran (a grasp condition and an estimator given).
    pub ggcnn: Option<GraspTally>,
    /// The analytic model's grasps, when there is a grasp condition.
    pub analytic: Option<GraspTally>,
}

/// Evaluates `plan`, calling `on_row` after each scene of each condition. GG-CNN's grasps are
/// measured with `ggcnn` when given (and the plan has a grasp condition).
pub fn evaluate(
    plan: &EvalPlan,
    ggcnn: Option<&GraspEstimator>,
    on_row: &mut dyn FnMut(&SceneRow<'_>),
) -> Result<Evaluation, PerceptionEvalError> {
    let mut conditions = plan.conditions();
    let grasp_condition = plan.grasp_condition();
    let ggcnn = ggcnn.filter(|_| grasp_condition.is_some());
    let config = &plan.config;
    let analytic = GraspEstimator::Analytic(config.analytic_params());
    let segmenter = DepthSegmenter::new(config.perception.segment.clone());
    let (mut tally_ggcnn, mut tally_analytic) = (GraspTally::default(), GraspTally::default());
    for &dressed in &plan.dressings {
        for seed in plan.first_seed..plan.first_seed + plan.scenes {
            let spec = plan.spec(dressed, seed);
            let mut sim = Simulator::new(&spec).map_err(|source| PerceptionEvalError::Scene {
                seed,
                source: Box::new(source),
            })?;
            let scan = sim
                .square_scan()
                .map_err(|source| PerceptionEvalError::Scan {
                    seed,
                    source: Box::new(source),
                })?;
            // The view with the most ground-truth item pixels at 640×480 (first on ties); every
            // resolution evaluates that view.
            let mut best_view = (0usize, 0usize, Vec::new());
            for (i, pose) in scan.plan.camera_poses.iter().enumerate() {
                let ids = sim.instances(pose);
                let n = ids.iter().filter(|&&g| g != 0).count();
                if i == 0 || n > best_view.1 {
                    best_view = (i, n, ids);
                }
            }
            let (view, _, gt_default) = best_view;
            let pose = scan.plan.camera_poses[view];
            let truth = sim.truth();
            let shapes: HashMap<u16, &'static str> = truth
                .objects
                .iter()
                .map(|o| (o.id, o.shape.kind_name()))
                .collect();
            let shape_of = |g: u16| shapes.get(&g).copied().unwrap_or("unknown");
            let workspace = sim.scan_config().workspace;
            for (ci, cond) in conditions.iter_mut().enumerate() {
                if cond.dressed != dressed {
                    continue;
                }
                let (obs, gt) = if cond.intrinsics == Intrinsics::d415_default() {
                    (scan.observations[view].clone(), gt_default.clone())
                } else {
                    // The same view, taken again in this camera mode.
                    sim.set_intrinsics(cond.intrinsics.clone());
                    let frame = sim.capture_with_instances(&pose);
                    sim.set_intrinsics(Intrinsics::d415_default());
                    frame
                };
                let masks = segmenter
                    .clone()
                    .with_workspace(workspace)
                    .segment(&obs)
                    .map_err(|source| PerceptionEvalError::Segment {
                        seed,
                        condition: cond.name(),
                        source: Box::new(source),
                    })?;
                let seg = evaluate_segmentation(&masks, &gt, &shape_of, cond.min_px);
                cond.total.add(&seg);
                let (mut g_ggcnn, mut g_analytic) = (None, None);
                if grasp_condition == Some(ci) {
                    let run_model = |model: &'static str, est: &GraspEstimator| {
                        let maps = est.grasp_maps(&obs).map_err(|source| {
                            PerceptionEvalError::GraspMaps {
                                model,
                                seed,
                                source: Box::new(source),
                            }
                        })?;
                        best_grasp_outcome(model, &spec, &obs, &gt, &masks, &maps, &config.gripper)
                    };
                    if let Some(est) = ggcnn {
                        g_ggcnn = Some(run_model("GG-CNN", est)?);
                    }
                    g_analytic = Some(run_model("analytic grasp", &analytic)?);
                    if let Some(g) = &g_ggcnn {
                        tally_ggcnn.add(g);
                    }
                    if let Some(g) = &g_analytic {
                        tally_analytic.add(g);
                    }
                }
                on_row(&SceneRow {
                    condition: cond,
                    seed,
                    view,
                    segmentation: &seg,
                    ggcnn: g_ggcnn.as_ref(),
                    analytic: g_analytic.as_ref(),
                });
                let mut row = json!({
                    "seed": seed,
                    "view": view,
                    "evaluated_items": seg.evaluated,
                    "ignored_items": seg.ignored_items,
                    "predicted_masks": seg.predicted,
                    "true_positives": seg.tp,
                    "false_positives": seg.fp,
                    "ignored_predictions": seg.ignored_predictions,
                    "precision": seg.precision(),
                    "recall": seg.recall(),
                    "mean_iou": seg.mean_iou(),
                });
                if dressed {
                    row["view_tilt_deg"] = json!(spec.dressing.view_tilt_deg);
                }
                if grasp_condition == Some(ci) {
                    row["grasp_ggcnn"] = json!(g_ggcnn.as_ref().map(GraspResult::to_json));
                    row["grasp_analytic"] = json!(g_analytic.as_ref().map(GraspResult::to_json));
                }
                cond.per_scene.push(row);
            }
        }
    }
    Ok(Evaluation {
        conditions,
        grasp_condition,
        ggcnn: ggcnn.map(|_| tally_ggcnn),
        analytic: grasp_condition.map(|_| tally_analytic),
    })
}

impl Evaluation {
    /// The `results.json` document of `plan`'s evaluation (docs/formats.md). Its top-level
    /// `segmentation` and `per_scene` are those of the grasp condition (the plain 640×480
    /// frames) when evaluated, else of the first condition; `conditions` holds every one.
    pub fn results_json(&self, plan: &EvalPlan) -> Value {
        let first = &self.conditions[self.grasp_condition.unwrap_or(0)];
        json!({
            "scenes": plan.scenes,
            "first_seed": plan.first_seed,
            "rule": format!(
                "one frame per scene (the scan view with the most ground-truth item pixels at \
                 640x480, taken again at every resolution); items with >= {MIN_GT_PIXELS} visible \
                 pixels at 640x480 (scaled by fx*fy/615^2 at other resolutions) are evaluated, \
                 smaller visible items ignored; greedy one-to-one matching by decreasing IoU among \
                 pairs with IoU >= {IOU_THRESHOLD}; an unmatched predicted mask is a false \
                 positive unless its IoU with an ignored item is >= {IOU_THRESHOLD}; precision and \
                 recall pooled over scenes; mean IoU over matched pairs; grasp (plain 640x480 \
                 only) = highest-quality pixel inside the predicted masks, executed on a rebuilt \
                 simulator, success = lifted anything"
            ),
            "segment_params": plan.config.perception.segment,
            "dressed_scenes": "robot base, wall, second table, 0.12 m bin, d4xx sensor, view tilt 5 * (seed mod 14) degrees",
            "segmentation": first.summary_json(),
            "grasp": {
                "ggcnn": self.ggcnn.as_ref().map(|t| t.to_json("ggcnn")),
                "analytic": self.analytic.as_ref().map(|t| t.to_json("analytic")),
            },
            "per_scene": first.per_scene,
            "conditions": self.conditions.iter().map(|c| json!({
                "dressing": if c.dressed { "dressed" } else { "plain" },
                "resolution": c.resolution.to_string(),
                "fx": c.intrinsics.fx,
                "min_item_pixels": c.min_px,
                "segmentation": c.summary_json(),
                "per_scene": c.per_scene,
            })).collect::<Vec<_>>(),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_smallest_evaluated_item_scales_with_the_pixel_footprint() {
        assert_eq!(min_gt_pixels(&Intrinsics::d415_default()), MIN_GT_PIXELS);
        assert_eq!(min_gt_pixels(&d4xx_intrinsics(1280, 720)), 900);
    }

    #[test]
    fn dressed_tilts_cover_zero_to_65_degrees() {
        let tilts: Vec<f64> = (0..14).map(dressed_tilt_deg).collect();
        assert_eq!(tilts[0], 0.0);
        assert_eq!(tilts[13], 65.0);
        assert!(dressed_spec(3).validate().is_ok());
    }
}
