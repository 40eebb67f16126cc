//! `fusebot perception-eval [--scenes N] [--seed S] [--out DIR]`: measures the perception stack
//! on simulated scenes against the simulator's ground truth (issue 5, "Measured quality").
//!
//! For each scene seed `S, S+1, …` (the default [`ScenarioSpec`] otherwise):
//! - the square scan is run and ONE frame is evaluated: the scan view with the most
//!   ground-truth item pixels (the first such view on ties);
//! - **segmentation**: [`DepthSegmenter::default`], inside the scene's workspace box, on that
//!   frame against the simulator's instance image. Ground-truth items with at least [`MIN_GT_PIXELS`] visible pixels are
//!   *evaluated*; visible items with fewer are *ignored*. Predicted masks and evaluated items
//!   are matched one-to-one, greedily by decreasing IoU, among pairs with IoU ≥ 0.5. A match is
//!   a true positive; an evaluated item left unmatched is a false negative; a predicted mask
//!   left unmatched is a false positive unless its IoU with some ignored item is ≥ 0.5 (then it
//!   is not counted at all). Precision = TP / (TP + FP) and recall = TP / (TP + FN) are pooled
//!   over all scenes; mean IoU is over all matched pairs;
//! - **grasping**: for GG-CNN (weights found as `fusebot grasp-map` finds them) and for the
//!   analytic fallback, the highest-quality pixel of the frame restricted to pixels of
//!   predicted masks becomes a grasp (angle θ of GG-CNN's convention → image angle −θ, opening
//!   = width px · depth / fx, capped at [`MAX_OPENING_M`]) executed on a freshly rebuilt
//!   simulator of the same spec and seed, so both models face the same pile. Success = the
//!   grasp lifted something (a distractor or the target).
//!
//! Everything is seeded: the same arguments give the same numbers.

use super::models::{Weights, find_weights};
use crate::exit::BadInput;
use anyhow::Context;
use fusebot_core::Observation;
use fusebot_core::io::Outputs;
use fusebot_core::vision::{
    AnalyticParams, DepthSegmenter, GraspEstimator, GraspMaps, InstanceMasks, Segmenter,
};
use fusebot_sim::{GraspFailure, Lifted, ScenarioSpec, Simulator};
use serde_json::{Value, json};
use std::collections::{BTreeMap, HashMap};
use std::path::PathBuf;

/// Ground-truth items with fewer visible pixels are ignored by the segmentation metrics.
pub const MIN_GT_PIXELS: usize = 400;
/// The IoU a predicted mask needs with an item to count as finding it.
pub const IOU_THRESHOLD: f64 = 0.5;
/// For the failure breakdown: an item "is in" a mask (or a mask "holds" part of an item) when
/// the overlap is at least this fraction of the mask's (resp. the item's) pixels.
pub const SUBSTANTIAL: f64 = 0.1;

/// Arguments of `fusebot perception-eval`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Number of scenes (seeds `seed`, `seed + 1`, …).
    #[arg(long, default_value_t = 50)]
    pub scenes: u64,
    /// Seed of the first scene.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Directory to write `results.json` into (created if missing).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// The models directory or the GG-CNN weights file (default: $FUSEBOT_MODELS, then the
    /// per-user models directory of `fusebot models fetch`, then shared/models beside the
    /// current directory or the fusebot binary); without weights
    /// only the analytic model is measured.
    #[arg(long)]
    pub models: Option<PathBuf>,
}

/// Segmentation counts of one frame.
#[derive(Debug, Default, Clone)]
struct SegCounts {
    evaluated: usize,
    ignored_items: usize,
    predicted: usize,
    tp: usize,
    fp: usize,
    ignored_predictions: usize,
    iou_sum: f64,
    /// False positives by what they cover (items holding ≥ [`SUBSTANTIAL`] of the mask):
    /// [one item (a fragment of a split item, or too little of it), several items (a merge),
    /// no item (table or background)].
    fp_kind: [usize; 3],
    /// Per shape kind: [evaluated, matched, merged, split, missed, partial]. An unmatched item
    /// is *merged* when one mask holds ≥ half of it and that mask spans ≥ 2 items; else *split*
    /// when ≥ 2 masks each hold ≥ [`SUBSTANTIAL`] of it; else *missed* when masks cover less
    /// than half of it; else *partial* (one mask holds most of it, but with IoU < 0.5).
    /// Last: false-positive masks lying on a single item of that shape (fragments).
    by_shape: BTreeMap<&'static str, [usize; 7]>,
}

impl SegCounts {
    fn add(&mut self, o: &SegCounts) {
        self.evaluated += o.evaluated;
        self.ignored_items += o.ignored_items;
        self.predicted += o.predicted;
        self.tp += o.tp;
        self.fp += o.fp;
        self.ignored_predictions += o.ignored_predictions;
        self.iou_sum += o.iou_sum;
        for (a, b) in self.fp_kind.iter_mut().zip(&o.fp_kind) {
            *a += b;
        }
        for (k, v) in &o.by_shape {
            let e = self.by_shape.entry(k).or_default();
            for (a, b) in e.iter_mut().zip(v) {
                *a += b;
            }
        }
    }
    fn precision(&self) -> f64 {
        ratio(self.tp, self.tp + self.fp)
    }
    fn recall(&self) -> f64 {
        ratio(self.tp, self.evaluated)
    }
    fn mean_iou(&self) -> f64 {
        if self.tp == 0 {
            0.0
        } else {
            self.iou_sum / self.tp as f64
        }
    }
}

/// `a / b`, or 0 when `b` is 0.
fn ratio(a: usize, b: usize) -> f64 {
    if b == 0 { 0.0 } else { a as f64 / b as f64 }
}

/// Compares predicted masks with the ground-truth instance image (0 = table/background).
/// `shape_of(id)` names an item's shape kind, for the failure breakdown.
fn evaluate_segmentation(
    masks: &InstanceMasks,
    gt: &[u16],
    shape_of: &dyn Fn(u16) -> &'static str,
) -> SegCounts {
    let mut gt_area: BTreeMap<u16, usize> = BTreeMap::new();
    let mut pred_area: BTreeMap<u16, usize> = BTreeMap::new();
    let mut inter: HashMap<(u16, u16), usize> = HashMap::new();
    for (&p, &g) in masks.labels().iter().zip(gt) {
        if g != 0 {
            *gt_area.entry(g).or_default() += 1;
        }
        if p != 0 {
            *pred_area.entry(p).or_default() += 1;
            if g != 0 {
                *inter.entry((p, g)).or_default() += 1;
            }
        }
    }
    let iou = |p: u16, g: u16| -> f64 {
        let i = inter.get(&(p, g)).copied().unwrap_or(0);
        let u = pred_area[&p] + gt_area[&g] - i;
        ratio(i, u)
    };
    let evaluated: Vec<u16> = gt_area
        .iter()
        .filter(|(_, a)| **a >= MIN_GT_PIXELS)
        .map(|(g, _)| *g)
        .collect();
    // Candidate pairs with IoU ≥ threshold, best first (ties: lower item id, lower label).
    let mut pairs: Vec<(f64, u16, u16)> = inter
        .keys()
        .filter(|(_, g)| gt_area[g] >= MIN_GT_PIXELS)
        .map(|&(p, g)| (iou(p, g), g, p))
        .filter(|(x, _, _)| *x >= IOU_THRESHOLD)
        .collect();
    pairs.sort_by(|a, b| b.0.total_cmp(&a.0).then(a.1.cmp(&b.1)).then(a.2.cmp(&b.2)));
    let mut gt_match: BTreeMap<u16, u16> = BTreeMap::new();
    let mut pred_matched: BTreeMap<u16, bool> = BTreeMap::new();
    let mut c = SegCounts {
        evaluated: evaluated.len(),
        ignored_items: gt_area.len() - evaluated.len(),
        predicted: pred_area.len(),
        ..SegCounts::default()
    };
    for (x, g, p) in pairs {
        if gt_match.contains_key(&g) || pred_matched.contains_key(&p) {
            continue;
        }
        gt_match.insert(g, p);
        pred_matched.insert(p, true);
        c.tp += 1;
        c.iou_sum += x;
    }
    // Which items make up a mask: those holding at least SUBSTANTIAL of its pixels.
    let items_in = |p: u16| -> usize {
        let area = pred_area[&p];
        inter
            .iter()
            .filter(|((pp, _), n)| *pp == p && **n as f64 >= SUBSTANTIAL * area as f64)
            .count()
    };
    for &p in pred_area.keys() {
        if pred_matched.contains_key(&p) {
            continue;
        }
        let covers_ignored = gt_area
            .iter()
            .any(|(&g, &a)| a < MIN_GT_PIXELS && iou(p, g) >= IOU_THRESHOLD);
        if covers_ignored {
            c.ignored_predictions += 1;
            continue;
        }
        c.fp += 1;
        let kind = match items_in(p) {
            0 => 2,
            1 => 0,
            _ => 1,
        };
        c.fp_kind[kind] += 1;
        if kind == 0 {
            // A fragment: charge it to the shape of the item it lies on.
            let on = inter
                .iter()
                .filter(|((pp, _), _)| *pp == p)
                .max_by_key(|(k, n)| (**n, std::cmp::Reverse(k.1)))
                .map(|(&(_, g), _)| g);
            if let Some(g) = on {
                c.by_shape.entry(shape_of(g)).or_default()[6] += 1;
            }
        }
    }
    // Why each unmatched item failed (see `SegCounts::by_shape`).
    for &g in &evaluated {
        let e = c.by_shape.entry(shape_of(g)).or_default();
        e[0] += 1;
        if gt_match.contains_key(&g) {
            e[1] += 1;
            continue;
        }
        let area = gt_area[&g] as f64;
        let mut overlaps: Vec<(usize, u16)> = inter
            .iter()
            .filter(|((_, gg), _)| *gg == g)
            .map(|(&(p, _), &n)| (n, p))
            .collect();
        overlaps.sort_unstable_by(|a, b| b.cmp(a));
        let covered: usize = overlaps.iter().map(|o| o.0).sum();
        let holders = overlaps
            .iter()
            .filter(|o| o.0 as f64 >= SUBSTANTIAL * area)
            .count();
        let kind = match overlaps.first() {
            Some(&(n, p)) if n as f64 >= 0.5 * area && items_in(p) >= 2 => 2,
            _ if holders >= 2 => 3,
            _ if (covered as f64) < 0.5 * area => 4,
            _ => 5,
        };
        e[kind] += 1;
    }
    c
}

/// What one model's best grasp of a scene did.
#[derive(Debug, Clone)]
struct GraspResult {
    /// "distractor", "target", or why nothing came up.
    outcome: String,
    success: bool,
    quality: Option<f64>,
    pixel: Option<(usize, usize)>,
    opening_m: Option<f64>,
}

impl GraspResult {
    fn failed(why: &str) -> Self {
        Self {
            outcome: why.to_owned(),
            success: false,
            quality: None,
            pixel: None,
            opening_m: None,
        }
    }
    fn to_json(&self) -> Value {
        json!({
            "outcome": self.outcome,
            "success": self.success,
            "quality": self.quality,
            "pixel_uv": self.pixel.map(|(u, v)| [u, v]),
            "opening_m": self.opening_m,
        })
    }
}

fn failure_name(f: &GraspFailure) -> &'static str {
    match f {
        GraspFailure::NothingThere => "nothing_there",
        GraspFailure::TooWide { .. } => "too_wide",
        GraspFailure::OffCentre => "off_centre",
        GraspFailure::JawBlocked => "jaw_blocked",
        GraspFailure::Buried { .. } => "buried",
        GraspFailure::Slipped => "slipped",
        _ => "other",
    }
}

/// The best grasp of `maps` inside the predicted masks, executed on a fresh simulator of
/// `spec` (which must reproduce the evaluated scene: checked on `gt` from `pose`).
fn best_grasp_outcome(
    spec: &ScenarioSpec,
    obs: &Observation,
    gt: &[u16],
    masks: &InstanceMasks,
    maps: &GraspMaps,
) -> anyhow::Result<GraspResult> {
    let labels = masks.labels();
    let Some(best) = maps.best_where(|i| labels[i] != 0) else {
        return Ok(GraspResult::failed("no_mask"));
    };
    let z = obs.depth.at(best.u, best.v) as f64;
    let opening = best.opening_m(z, obs.intrinsics.fx);
    let mut r = GraspResult {
        outcome: String::new(),
        success: false,
        quality: Some(best.quality as f64),
        pixel: Some((best.u, best.v)),
        opening_m: opening.is_finite().then_some(opening),
    };
    if opening.is_nan() || opening <= 0.0 {
        r.outcome = "invalid_opening".into();
        return Ok(r);
    }
    let depth_m = fusebot_core::gripper::GripperSpec::default().grasp_depth_m;
    let Some(grasp) = best.lift(obs, opening, depth_m) else {
        r.outcome = "no_depth".into();
        return Ok(r);
    };
    let mut fresh = Simulator::new(spec).context("rebuilding the scene")?;
    anyhow::ensure!(
        fresh.instances(&obs.pose) == gt,
        "the rebuilt simulator of seed {} differs from the evaluated scene",
        spec.seed
    );
    let outcome = fresh.execute(&grasp).context("executing the grasp")?;
    r.success = matches!(outcome.lifted, Lifted::Distractor | Lifted::Target);
    r.outcome = match (outcome.lifted, &outcome.failure) {
        (Lifted::Target, _) => "target".into(),
        (Lifted::Distractor, _) => "distractor".into(),
        (Lifted::Nothing, Some(f)) => failure_name(f).into(),
        (Lifted::Nothing, None) => "nothing".into(),
    };
    Ok(r)
}

/// Success tally of one grasp model over the scenes.
#[derive(Debug, Default)]
struct GraspTally {
    attempts: usize,
    successes: usize,
    outcomes: BTreeMap<String, usize>,
}

impl GraspTally {
    fn add(&mut self, r: &GraspResult) {
        self.attempts += 1;
        self.successes += r.success as usize;
        *self.outcomes.entry(r.outcome.clone()).or_default() += 1;
    }
    fn rate(&self) -> f64 {
        ratio(self.successes, self.attempts)
    }
    fn to_json(&self, model: &str) -> Value {
        json!({
            "model": model,
            "scenes": self.attempts,
            "successes": self.successes,
            "success_rate": self.rate(),
            "outcomes": self.outcomes,
        })
    }
}

/// Runs `fusebot perception-eval`.
pub fn run(a: Args) -> anyhow::Result<()> {
    if a.scenes == 0 {
        return Err(BadInput("--scenes must be at least 1".into()).into());
    }
    let mut outputs = Outputs::new();
    let ggcnn = match find_weights(a.models.as_deref().map(|m| (m, "--models")))? {
        Weights::Found(file) => {
            eprintln!("GG-CNN weights: {}", file.display());
            outputs.protect(&file);
            Some(GraspEstimator::ggcnn(&file).map_err(|e| BadInput(e.to_string()))?)
        }
        Weights::NotFound(looked) => {
            eprintln!("no GG-CNN weights found ({looked}): measuring the analytic model only");
            None
        }
    };
    let analytic = GraspEstimator::Analytic(AnalyticParams::default());
    let segmenter = DepthSegmenter::default();
    let mut total = SegCounts::default();
    let (mut tally_ggcnn, mut tally_analytic) = (GraspTally::default(), GraspTally::default());
    let mut scenes_json = Vec::new();
    println!(
        "{:>6} {:>5} {:>4} {:>4} {:>4} {:>4} {:>4} {:>6} {:>14} {:>14}",
        "seed", "view", "gt", "ign", "pred", "tp", "fp", "mIoU", "ggcnn", "analytic"
    );
    for seed in a.seed..a.seed + a.scenes {
        let spec = ScenarioSpec {
            seed,
            ..ScenarioSpec::default()
        };
        let mut sim = Simulator::new(&spec).with_context(|| format!("scene of seed {seed}"))?;
        let scan = sim.scan().with_context(|| format!("scan of seed {seed}"))?;
        // The view with the most ground-truth item pixels (first on ties).
        let mut best_view = (0usize, 0usize, Vec::new());
        for (i, pose) in scan.plan.camera_poses.iter().enumerate() {
            let ids = sim.instances(pose);
            let n = ids.iter().filter(|&&g| g != 0).count();
            if i == 0 || n > best_view.1 {
                best_view = (i, n, ids);
            }
        }
        let (view, _, gt) = best_view;
        let obs = &scan.observations[view];
        let truth = sim.truth();
        let shapes: HashMap<u16, &'static str> = truth
            .objects
            .iter()
            .map(|o| (o.id, o.shape.kind_name()))
            .collect();
        let masks = segmenter
            .clone()
            .with_workspace(sim.scan_config().workspace)
            .segment(obs)
            .with_context(|| format!("segmenting seed {seed}"))?;
        let shape_of = |g: u16| shapes.get(&g).copied().unwrap_or("unknown");
        let seg = evaluate_segmentation(&masks, &gt, &shape_of);
        total.add(&seg);

        let run_model = |est: &GraspEstimator| -> anyhow::Result<GraspResult> {
            let maps = est.grasp_maps(obs)?;
            best_grasp_outcome(&spec, obs, &gt, &masks, &maps)
        };
        let g_ggcnn = match &ggcnn {
            Some(est) => Some(run_model(est).with_context(|| format!("GG-CNN on seed {seed}"))?),
            None => None,
        };
        let g_analytic =
            run_model(&analytic).with_context(|| format!("analytic grasp on seed {seed}"))?;
        if let Some(g) = &g_ggcnn {
            tally_ggcnn.add(g);
        }
        tally_analytic.add(&g_analytic);
        println!(
            "{:>6} {:>5} {:>4} {:>4} {:>4} {:>4} {:>4} {:>6.3} {:>14} {:>14}",
            seed,
            view,
            seg.evaluated,
            seg.ignored_items,
            seg.predicted,
            seg.tp,
            seg.fp,
            seg.mean_iou(),
            g_ggcnn.as_ref().map_or("-", |g| g.outcome.as_str()),
            g_analytic.outcome,
        );
        scenes_json.push(json!({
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
            "grasp_ggcnn": g_ggcnn.as_ref().map(GraspResult::to_json),
            "grasp_analytic": g_analytic.to_json(),
        }));
    }
    let by_shape: BTreeMap<&str, Value> = total
        .by_shape
        .iter()
        .map(|(k, v)| {
            (
                *k,
                json!({"evaluated": v[0], "matched": v[1], "merged": v[2], "split": v[3], "missed": v[4], "partial": v[5], "fragment_false_positives": v[6]}),
            )
        })
        .collect();
    println!();
    println!(
        "segmentation over {} scenes (one frame each; items ≥ {} px, IoU ≥ {}):",
        a.scenes, MIN_GT_PIXELS, IOU_THRESHOLD
    );
    println!("| metric | value |");
    println!("|---|---|");
    println!("| evaluated items | {} |", total.evaluated);
    println!("| predicted masks | {} |", total.predicted);
    println!(
        "| true / false positives | {} / {} (+{} on ignored items) |",
        total.tp, total.fp, total.ignored_predictions
    );
    println!(
        "| false positives: on one item / spanning several items / on no item | {} / {} / {} |",
        total.fp_kind[0], total.fp_kind[1], total.fp_kind[2]
    );
    println!("| precision | {:.3} |", total.precision());
    println!("| recall | {:.3} |", total.recall());
    println!("| mean IoU of matches | {:.3} |", total.mean_iou());
    println!();
    println!(
        "unmatched items by shape (merged / split / missed / partial), and false-positive fragments on items of that shape:"
    );
    println!(
        "| shape | evaluated | matched | recall | merged | split | missed | partial | FP fragments |"
    );
    println!("|---|---|---|---|---|---|---|---|---|");
    for (k, v) in &total.by_shape {
        println!(
            "| {k} | {} | {} | {:.3} | {} | {} | {} | {} | {} |",
            v[0],
            v[1],
            ratio(v[1], v[0]),
            v[2],
            v[3],
            v[4],
            v[5],
            v[6]
        );
    }
    println!();
    println!("best grasp per scene, executed by the simulator:");
    println!("| model | scenes | successes | success rate | outcomes |");
    println!("|---|---|---|---|---|");
    let outcomes = |t: &GraspTally| {
        t.outcomes
            .iter()
            .map(|(k, n)| format!("{k} {n}"))
            .collect::<Vec<_>>()
            .join(", ")
    };
    if ggcnn.is_some() {
        println!(
            "| ggcnn | {} | {} | {:.3} | {} |",
            tally_ggcnn.attempts,
            tally_ggcnn.successes,
            tally_ggcnn.rate(),
            outcomes(&tally_ggcnn)
        );
    } else {
        println!("| ggcnn | not run (no weights) | | | |");
    }
    println!(
        "| analytic | {} | {} | {:.3} | {} |",
        tally_analytic.attempts,
        tally_analytic.successes,
        tally_analytic.rate(),
        outcomes(&tally_analytic)
    );
    if let Some(dir) = &a.out {
        let doc = json!({
            "scenes": a.scenes,
            "first_seed": a.seed,
            "rule": format!(
                "one frame per scene (the scan view with the most ground-truth item pixels); \
                 items with >= {MIN_GT_PIXELS} visible pixels are evaluated, smaller visible items \
                 ignored; greedy one-to-one matching by decreasing IoU among pairs with IoU >= \
                 {IOU_THRESHOLD}; an unmatched predicted mask is a false positive unless its IoU \
                 with an ignored item is >= {IOU_THRESHOLD}; precision and recall pooled over \
                 scenes; mean IoU over matched pairs; grasp = highest-quality pixel inside the \
                 predicted masks, executed on a rebuilt simulator, success = lifted anything"
            ),
            "segmentation": {
                "evaluated_items": total.evaluated,
                "ignored_items": total.ignored_items,
                "predicted_masks": total.predicted,
                "true_positives": total.tp,
                "false_positives": total.fp,
                "ignored_predictions": total.ignored_predictions,
                "false_positives_one_item": total.fp_kind[0],
                "false_positives_several_items": total.fp_kind[1],
                "false_positives_no_item": total.fp_kind[2],
                "precision": total.precision(),
                "recall": total.recall(),
                "mean_iou": total.mean_iou(),
                "by_shape": by_shape,
            },
            "grasp": {
                "ggcnn": ggcnn.as_ref().map(|_| tally_ggcnn.to_json("ggcnn")),
                "analytic": tally_analytic.to_json("analytic"),
            },
            "per_scene": scenes_json,
        });
        let path = dir.join("results.json");
        let text = serde_json::to_string_pretty(&doc)? + "\n";
        outputs.put(&path, "the results", text.as_bytes())?;
        outputs.commit()?;
        println!("\nwrote {}", path.display());
    }
    Ok(())
}
