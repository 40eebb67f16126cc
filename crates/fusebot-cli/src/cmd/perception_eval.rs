//! `fusebot perception-eval [--scenes N] [--seed S] [--out DIR] [--dressing plain|dressed|both]
//! [--resolution 640x480,1280x720]`: measures the perception stack on simulated scenes against
//! the simulator's ground truth (issue 5, "Measured quality"; issue 12, dressed frames).
//!
//! What is measured and how is `fusebot_bench::perception_eval`'s; this command parses the
//! arguments, finds the GG-CNN weights (as `fusebot grasp-map` finds them; without them only
//! the analytic model is measured), reads `--config` and `--dressed-scenario`, prints a row per
//! scene and the tables, and writes `results.json`.
//!
//! Everything is seeded: the same arguments give the same numbers.

use super::models::{Weights, find_weights};
use crate::exit::BadInput;
use fusebot_bench::perception_eval::grasp::GraspTally;
use fusebot_bench::perception_eval::segmentation::ratio;
use fusebot_bench::perception_eval::{
    Condition, EvalPlan, IOU_THRESHOLD, Resolution, SceneRow, evaluate,
};
use fusebot_core::config::RunConfig;
use fusebot_core::io::Outputs;
use fusebot_core::vision::GraspEstimator;
use fusebot_sim::ScenarioSpec;
use std::path::PathBuf;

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
    /// bin, D4xx sensor, views tilted 0–65°; see `fusebot_bench::perception_eval::dressed_spec`)
    /// or `both`.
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

/// Which scenes `--dressing` evaluates.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum DressingChoice {
    /// The default scenario (no dressing).
    Plain,
    /// The default scenario with `fusebot_bench::perception_eval::dressed_spec`'s dressing.
    Dressed,
    /// Both, plain first.
    Both,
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
    let dressings = match a.dressing {
        DressingChoice::Plain => vec![false],
        DressingChoice::Dressed => vec![true],
        DressingChoice::Both => vec![false, true],
    };
    let mut plan = EvalPlan {
        scenes: a.scenes,
        first_seed: a.seed,
        dressings,
        resolutions,
        dressed_base: None,
        config: RunConfig::default(),
    };
    let several = plan.conditions().len() > 1;
    let grasp_condition = plan.grasp_condition();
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
    if let Some(path) = &a.dressed_scenario {
        let text = std::fs::read_to_string(path)
            .map_err(|e| BadInput(format!("{}: {e}", path.display())))?;
        plan.dressed_base = Some(
            ScenarioSpec::from_toml_str(&text)
                .map_err(|e| BadInput(format!("{}: {e}", path.display())))?,
        );
    }
    if let Some(path) = &a.config {
        plan.config = RunConfig::load(path)?;
    }
    if several {
        print!("{:>7} {:>9} ", "scene", "camera");
    }
    println!(
        "{:>6} {:>5} {:>4} {:>4} {:>4} {:>4} {:>4} {:>6} {:>14} {:>14}",
        "seed", "view", "gt", "ign", "pred", "tp", "fp", "mIoU", "ggcnn", "analytic"
    );
    let eval = evaluate(&plan, ggcnn.as_ref(), &mut |row: &SceneRow<'_>| {
        print_row(row, several)
    })?;
    for c in &eval.conditions {
        print_segmentation(a.scenes, c, several);
    }
    if grasp_condition.is_some() {
        print_grasps(eval.ggcnn.as_ref(), eval.analytic.as_ref());
    }
    if several {
        print_conditions(a.scenes, &eval.conditions);
    }
    if let Some(dir) = &a.out {
        let doc = eval.results_json(&plan);
        let path = dir.join("results.json");
        let text = serde_json::to_string_pretty(&doc)? + "\n";
        outputs.put(&path, "the results", text.as_bytes())?;
        outputs.commit()?;
        println!("\nwrote {}", path.display());
    }
    Ok(())
}

/// Prints one scene's row (prefixed with its condition when there are several).
fn print_row(row: &SceneRow<'_>, several: bool) {
    let c = row.condition;
    if several {
        print!(
            "{:>7} {:>9} ",
            if c.dressed { "dressed" } else { "plain" },
            c.resolution
        );
    }
    let seg = row.segmentation;
    println!(
        "{:>6} {:>5} {:>4} {:>4} {:>4} {:>4} {:>4} {:>6.3} {:>14} {:>14}",
        row.seed,
        row.view,
        seg.evaluated,
        seg.ignored_items,
        seg.predicted,
        seg.tp,
        seg.fp,
        seg.mean_iou(),
        row.ggcnn.map_or("-", |g| g.outcome.as_str()),
        row.analytic.map_or("-", |g| g.outcome.as_str()),
    );
}

/// Prints the table of the best grasps per scene (GG-CNN `None`: not run, no weights).
fn print_grasps(ggcnn: Option<&GraspTally>, analytic: Option<&GraspTally>) {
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
    match ggcnn {
        Some(t) => println!(
            "| ggcnn | {} | {} | {:.3} | {} |",
            t.attempts,
            t.successes,
            t.rate(),
            outcomes(t)
        ),
        None => println!("| ggcnn | not run (no weights) | | | |"),
    }
    let empty = GraspTally::default();
    let t = analytic.unwrap_or(&empty);
    println!(
        "| analytic | {} | {} | {:.3} | {} |",
        t.attempts,
        t.successes,
        t.rate(),
        outcomes(t)
    );
}

/// Prints the segmentation of every condition side by side.
fn print_conditions(scenes: u64, conditions: &[Condition]) {
    println!();
    println!("segmentation by condition ({scenes} scenes each):");
    println!(
        "| scenes | camera | min item px | evaluated | predicted | TP / FP | precision | recall | mean IoU |"
    );
    println!("|---|---|---|---|---|---|---|---|---|");
    for c in conditions {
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
}
