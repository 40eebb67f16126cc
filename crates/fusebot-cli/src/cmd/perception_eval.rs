//! `fusebot perception-eval [--scenes N] [--seed S] [--out DIR] [--dressing plain|dressed|both]
//! [--resolution 640x480,1280x720]`: measures the perception stack on simulated scenes against
//! the simulator's ground truth (issue 5, "Measured quality"; issue 12, dressed frames).
//!
//! Every (dressing, resolution) pair is a *condition*. Dressed scenes are [`dressed_spec`]: the
//! default scenario plus robot base, wall, second table, a bin, the D4xx sensor model and the
//! views tilted 5° · (seed mod 14) from vertical. Each scene is built and scanned once at
//! 640×480; the evaluated view is taken again in every other camera mode, and items smaller
//! than [`min_gt_pixels`] (400 px at 640×480, scaled with the pixel footprint) are ignored.
//! Grasps are measured on the plain 640×480 frames only. With the defaults (plain, 640×480)
//! the output is that of issue 5.
//!
//! For each scene seed `S, S+1, …` (the default [`ScenarioSpec`] otherwise):
//! - the square scan is run and ONE frame is evaluated: the scan view with the most
//!   ground-truth item pixels (the first such view on ties);
//! - **segmentation**: [`DepthSegmenter::default`] (or `--config`'s `[perception.segment]`),
//!   inside the scene's workspace box, on that frame against the simulator's instance image.
//!   Ground-truth items with at least [`MIN_GT_PIXELS`] visible pixels are
//!   *evaluated*; visible items with fewer are *ignored*. Predicted masks and evaluated items
//!   are matched one-to-one, greedily by decreasing IoU, among pairs with IoU ≥ 0.5. A match is
//!   a true positive; an evaluated item left unmatched is a false negative; a predicted mask
//!   left unmatched is a false positive unless its IoU with some ignored item is ≥ 0.5 (then it
//!   is not counted at all). Precision = TP / (TP + FP) and recall = TP / (TP + FN) are pooled
//!   over all scenes; mean IoU is over all matched pairs;
//! - **grasping**: for GG-CNN (weights found as `fusebot grasp-map` finds them) and for the
//!   analytic fallback, the highest-quality pixel of the frame restricted to pixels of
//!   predicted masks becomes a grasp (angle θ of GG-CNN's convention → image angle −θ, opening
//!   = width px · depth / fx, capped at the gripper's opening; the gripper is `--config`'s
//!   `[gripper]`) executed with that gripper on a freshly rebuilt simulator of the same spec
//!   and seed, so both models face the same pile. Success = the
//!   grasp lifted something (a distractor or the target).
//!
//! Everything is seeded: the same arguments give the same numbers.

use super::models::{Weights, find_weights};
use crate::exit::BadInput;
use anyhow::Context;
use fusebot_core::config::RunConfig;
use fusebot_core::gripper::GripperSpec;
use fusebot_core::io::Outputs;
use fusebot_core::vision::{DepthSegmenter, GraspEstimator, GraspMaps, InstanceMasks, Segmenter};
use fusebot_core::{Intrinsics, Observation};
use fusebot_sim::sensor::d4xx_intrinsics;
use fusebot_sim::{DressingSpec, GraspFailure, Lifted, ScenarioSpec, Simulator};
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
    /// Which scenes: `plain` (the default scenario), `dressed` (robot base, wall, second table,
    /// bin, D4xx sensor, views tilted 0–65°; see [`dressed_spec`]) or `both`.
    #[arg(long, value_enum, default_value = "plain")]
    pub dressing: DressingChoice,
    /// Camera modes to evaluate, comma-separated `WIDTHxHEIGHT` (fx = fy = 615 · height / 480);
    /// every mode evaluates the same view of the same scene.
    #[arg(long, default_value = "640x480")]
    pub resolution: String,
    /// Dressed scenes from this scenario file (its `[dressing]` and every other field; the seed
    /// and the view tilt are set per scene as for the built-in dressed scenes).
    #[arg(long)]
    pub dressed_scenario: Option<PathBuf>,
    /// A run configuration (docs/formats.md) whose `[perception.segment]` and
    /// `[perception.analytic]` set the segmenter and the analytic grasp model (default: their
    /// defaults); its other tables are checked and otherwise unused.
    #[arg(long)]
    pub config: Option<PathBuf>,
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
    min_gt_pixels: usize,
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
        .filter(|(_, a)| **a >= min_gt_pixels)
        .map(|(g, _)| *g)
        .collect();
    // Candidate pairs with IoU ≥ threshold, best first (ties: lower item id, lower label).
    let mut pairs: Vec<(f64, u16, u16)> = inter
        .keys()
        .filter(|(_, g)| gt_area[g] >= min_gt_pixels)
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
            .any(|(&g, &a)| a < min_gt_pixels && iou(p, g) >= IOU_THRESHOLD);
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

/// The best grasp of `maps` inside the predicted masks, executed with `gripper` on a fresh
/// simulator of `spec` (which must reproduce the evaluated scene: checked on `gt` from `pose`).
fn best_grasp_outcome(
    spec: &ScenarioSpec,
    obs: &Observation,
    gt: &[u16],
    masks: &InstanceMasks,
    maps: &GraspMaps,
    gripper: &GripperSpec,
) -> anyhow::Result<GraspResult> {
    let labels = masks.labels();
    let Some(best) = maps.best_where(|i| labels[i] != 0) else {
        return Ok(GraspResult::failed("no_mask"));
    };
    let z = obs.depth.at(best.u, best.v) as f64;
    let opening = best.opening_m(z, obs.intrinsics.fx, gripper);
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
    let Some(grasp) = best.lift(obs, opening, gripper.grasp_depth_m) else {
        r.outcome = "no_depth".into();
        return Ok(r);
    };
    let mut fresh = Simulator::new(spec)
        .context("rebuilding the scene")?
        .with_gripper(gripper.clone())
        .context("the configuration's [gripper]")?;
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

/// Which scenes `--dressing` evaluates.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum DressingChoice {
    /// The default scenario (no dressing).
    Plain,
    /// The default scenario with [`dressed_spec`]'s dressing.
    Dressed,
    /// Both, plain first.
    Both,
}

/// A camera mode `WIDTHxHEIGHT` of `--resolution`.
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

/// Parses `640x480`.
fn parse_resolution(s: &str) -> Result<Resolution, String> {
    let (w, h) = s
        .split_once(['x', 'X'])
        .ok_or_else(|| format!("`{s}` is not WIDTHxHEIGHT (e.g. 640x480)"))?;
    let px = |t: &str| {
        t.trim()
            .parse::<usize>()
            .ok()
            .filter(|&n| (16..=4096).contains(&n))
            .ok_or_else(|| format!("`{t}` in `{s}` is not a size of 16 to 4096 pixels"))
    };
    Ok(Resolution {
        width: px(w)?,
        height: px(h)?,
    })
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

/// `base` (a `--dressed-scenario`) for scene `seed`: its seed and view tilt set as for
/// [`dressed_spec`].
fn dressed_from(base: &ScenarioSpec, seed: u64) -> ScenarioSpec {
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

/// One (dressing, resolution) condition's tally.
struct Condition {
    dressed: bool,
    resolution: Resolution,
    intrinsics: Intrinsics,
    min_px: usize,
    total: SegCounts,
    per_scene: Vec<Value>,
}

impl Condition {
    fn name(&self) -> String {
        format!(
            "{} {}",
            if self.dressed { "dressed" } else { "plain" },
            self.resolution
        )
    }
    fn summary_json(&self) -> Value {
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

/// Prints a condition's segmentation tables.
fn print_segmentation(scenes: u64, c: &Condition, several: bool) {
    let total = &c.total;
    println!();
    if several {
        println!(
            "segmentation, {}, over {} scenes (one frame each; items ≥ {} px, IoU ≥ {}):",
            c.name(),
            scenes,
            c.min_px,
            IOU_THRESHOLD
        );
    } else {
        println!(
            "segmentation over {} scenes (one frame each; items ≥ {} px, IoU ≥ {}):",
            scenes, c.min_px, IOU_THRESHOLD
        );
    }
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
}

/// Runs `fusebot perception-eval`.
pub fn run(a: Args) -> anyhow::Result<()> {
    if a.scenes == 0 {
        return Err(BadInput("--scenes must be at least 1".into()).into());
    }
    let resolutions = a
        .resolution
        .split(',')
        .map(parse_resolution)
        .collect::<Result<Vec<_>, _>>()
        .map_err(|e| BadInput(format!("--resolution: {e}")))?;
    let dressings: &[bool] = match a.dressing {
        DressingChoice::Plain => &[false],
        DressingChoice::Dressed => &[true],
        DressingChoice::Both => &[false, true],
    };
    let mut conditions: Vec<Condition> = dressings
        .iter()
        .flat_map(|&dressed| {
            resolutions.iter().map(move |&r| {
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
        .collect();
    let several = conditions.len() > 1;
    // Grasps are measured on the plain 640×480 frames (issue 5) only.
    let grasp_condition = conditions
        .iter()
        .position(|c| !c.dressed && c.intrinsics == Intrinsics::d415_default());
    let mut outputs = Outputs::new();
    let ggcnn = match grasp_condition {
        None => None,
        Some(_) => match find_weights(a.models.as_deref().map(|m| (m, "--models")))? {
            Weights::Found(file) => {
                eprintln!("GG-CNN weights: {}", file.display());
                outputs.protect(&file);
                Some(GraspEstimator::ggcnn(&file).map_err(|e| BadInput(e.to_string()))?)
            }
            Weights::NotFound(looked) => {
                eprintln!("no GG-CNN weights found ({looked}): measuring the analytic model only");
                None
            }
        },
    };
    let dressed_base = match &a.dressed_scenario {
        Some(path) => {
            let text = std::fs::read_to_string(path)
                .map_err(|e| BadInput(format!("{}: {e}", path.display())))?;
            Some(
                ScenarioSpec::from_toml_str(&text)
                    .map_err(|e| BadInput(format!("{}: {e}", path.display())))?,
            )
        }
        None => None,
    };
    let config = match &a.config {
        Some(path) => RunConfig::load(path)?,
        None => RunConfig::default(),
    };
    let analytic = GraspEstimator::Analytic(config.analytic_params());
    let segmenter = DepthSegmenter::new(config.perception.segment.clone());
    let (mut tally_ggcnn, mut tally_analytic) = (GraspTally::default(), GraspTally::default());
    let prefix = |c: &Condition| {
        if several {
            format!(
                "{:>7} {:>9} ",
                if c.dressed { "dressed" } else { "plain" },
                c.resolution
            )
        } else {
            String::new()
        }
    };
    if several {
        print!("{:>7} {:>9} ", "scene", "camera");
    }
    println!(
        "{:>6} {:>5} {:>4} {:>4} {:>4} {:>4} {:>4} {:>6} {:>14} {:>14}",
        "seed", "view", "gt", "ign", "pred", "tp", "fp", "mIoU", "ggcnn", "analytic"
    );
    for &dressed in dressings {
        for seed in a.seed..a.seed + a.scenes {
            let spec = if dressed {
                match &dressed_base {
                    Some(base) => dressed_from(base, seed),
                    None => dressed_spec(seed),
                }
            } else {
                ScenarioSpec {
                    seed,
                    ..ScenarioSpec::default()
                }
            };
            let mut sim = Simulator::new(&spec).with_context(|| format!("scene of seed {seed}"))?;
            let scan = sim
                .square_scan()
                .with_context(|| format!("scan of seed {seed}"))?;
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
                    .with_context(|| format!("segmenting seed {seed} ({})", cond.name()))?;
                let seg = evaluate_segmentation(&masks, &gt, &shape_of, cond.min_px);
                cond.total.add(&seg);
                let (mut g_ggcnn, mut g_analytic) = (None, None);
                if grasp_condition == Some(ci) {
                    let run_model = |est: &GraspEstimator| -> anyhow::Result<GraspResult> {
                        let maps = est.grasp_maps(&obs)?;
                        best_grasp_outcome(&spec, &obs, &gt, &masks, &maps, &config.gripper)
                    };
                    if let Some(est) = &ggcnn {
                        g_ggcnn =
                            Some(run_model(est).with_context(|| format!("GG-CNN on seed {seed}"))?);
                    }
                    g_analytic = Some(
                        run_model(&analytic)
                            .with_context(|| format!("analytic grasp on seed {seed}"))?,
                    );
                    if let Some(g) = &g_ggcnn {
                        tally_ggcnn.add(g);
                    }
                    if let Some(g) = &g_analytic {
                        tally_analytic.add(g);
                    }
                }
                println!(
                    "{}{:>6} {:>5} {:>4} {:>4} {:>4} {:>4} {:>4} {:>6.3} {:>14} {:>14}",
                    prefix(cond),
                    seed,
                    view,
                    seg.evaluated,
                    seg.ignored_items,
                    seg.predicted,
                    seg.tp,
                    seg.fp,
                    seg.mean_iou(),
                    g_ggcnn.as_ref().map_or("-", |g| g.outcome.as_str()),
                    g_analytic.as_ref().map_or("-", |g| g.outcome.as_str()),
                );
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
    for c in &conditions {
        print_segmentation(a.scenes, c, several);
    }
    if grasp_condition.is_some() {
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
    }
    if several {
        println!();
        println!("segmentation by condition ({} scenes each):", a.scenes);
        println!(
            "| scenes | camera | min item px | evaluated | predicted | TP / FP | precision | recall | mean IoU |"
        );
        println!("|---|---|---|---|---|---|---|---|---|");
        for c in &conditions {
            let t = &c.total;
            println!(
                "| {} | {} | {} | {} | {} | {} / {} | {:.3} | {:.3} | {:.3} |",
                if c.dressed { "dressed" } else { "plain" },
                c.resolution,
                c.min_px,
                t.evaluated,
                t.predicted,
                t.tp,
                t.fp,
                t.precision(),
                t.recall(),
                t.mean_iou()
            );
        }
    }
    if let Some(dir) = &a.out {
        // The top-level `segmentation` and `per_scene` are those of the first condition (the
        // plain 640×480 frames when evaluated); `conditions` holds every condition.
        let first = &conditions[grasp_condition.unwrap_or(0)];
        let doc = json!({
            "scenes": a.scenes,
            "first_seed": a.seed,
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
            "segment_params": config.perception.segment,
            "dressed_scenes": "robot base, wall, second table, 0.12 m bin, d4xx sensor, view tilt 5 * (seed mod 14) degrees",
            "segmentation": first.summary_json(),
            "grasp": {
                "ggcnn": ggcnn.as_ref().map(|_| tally_ggcnn.to_json("ggcnn")),
                "analytic": grasp_condition.map(|_| tally_analytic.to_json("analytic")),
            },
            "per_scene": first.per_scene,
            "conditions": conditions.iter().map(|c| json!({
                "dressing": if c.dressed { "dressed" } else { "plain" },
                "resolution": c.resolution.to_string(),
                "fx": c.intrinsics.fx,
                "min_item_pixels": c.min_px,
                "segmentation": c.summary_json(),
                "per_scene": c.per_scene,
            })).collect::<Vec<_>>(),
        });
        let path = dir.join("results.json");
        let text = serde_json::to_string_pretty(&doc)? + "\n";
        outputs.put(&path, "the results", text.as_bytes())?;
        outputs.commit()?;
        println!("\nwrote {}", path.display());
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn resolutions_parse_and_bad_ones_name_the_text() {
        assert_eq!(
            parse_resolution("1280x720").unwrap(),
            Resolution {
                width: 1280,
                height: 720
            }
        );
        assert!(parse_resolution("1280").unwrap_err().contains("1280"));
        assert!(parse_resolution("0x480").unwrap_err().contains("`0`"));
    }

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
