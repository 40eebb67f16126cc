//! `fusebot grasp-model fit|eval`: fit a grasp-success model to logged grasp attempts, and
//! measure one's calibration on other logs.

use crate::exit::BadInput;
use clap::Subcommand;
use fusebot_core::grasp_success::{
    Attempt, Calibration, DEFAULT_L2, FitError, FitOptions, GraspSuccessModel, ReliabilitySeries,
    auc, brier, calibration, default_features, fit, log_loss, read_attempts, reliability_diagram,
};
use fusebot_core::io::Outputs;
use fusebot_core::io::png_image::stage_rgb_png;
use serde::Serialize;
use std::path::PathBuf;

/// The number of equal-width calibration bins.
const BINS: usize = 10;

/// Arguments of `fusebot grasp-model`.
#[derive(Debug, clap::Args)]
pub struct Args {
    #[command(subcommand)]
    command: GraspModelCommand,
}

#[derive(Debug, Subcommand)]
enum GraspModelCommand {
    /// Fit a model to the attempts of LOGS (.jsonl files or directories of them).
    Fit(FitArgs),
    /// Measure a model on the attempts of LOGS: DIR/metrics.json and DIR/reliability.png.
    Eval(EvalArgs),
}

/// Arguments of `fusebot grasp-model fit`.
#[derive(Debug, clap::Args)]
struct FitArgs {
    /// Episode step logs or attempt logs (.jsonl), or directories read recursively.
    #[arg(required = true)]
    logs: Vec<PathBuf>,
    /// Where to write the model (JSON).
    #[arg(long)]
    out: PathBuf,
    /// The L2 penalty on the standardized weights.
    #[arg(long, default_value_t = DEFAULT_L2)]
    l2: f64,
    /// Comma-separated feature names (default: every feature but map_quality,
    /// has_map_quality and repeats_failure, plus at_image_border).
    #[arg(long, value_delimiter = ',')]
    features: Option<Vec<String>>,
}

/// Arguments of `fusebot grasp-model eval`.
#[derive(Debug, clap::Args)]
struct EvalArgs {
    /// The model file.
    model: PathBuf,
    /// Episode step logs or attempt logs (.jsonl), or directories read recursively.
    #[arg(required = true)]
    logs: Vec<PathBuf>,
    /// The directory for metrics.json and reliability.png.
    #[arg(long)]
    out: PathBuf,
}

/// Runs `fusebot grasp-model`.
pub fn run(a: Args) -> anyhow::Result<()> {
    match a.command {
        GraspModelCommand::Fit(a) => run_fit(a),
        GraspModelCommand::Eval(a) => run_eval(a),
    }
}

fn bad(e: impl std::fmt::Display) -> anyhow::Error {
    BadInput(e.to_string()).into()
}

/// The attempts of every path in order, the files read, and the lines skipped.
fn read_all(paths: &[PathBuf]) -> anyhow::Result<(Vec<Attempt>, Vec<PathBuf>, usize)> {
    let mut attempts = Vec::new();
    let mut files = Vec::new();
    let mut skipped = 0;
    for p in paths {
        let log = read_attempts(p).map_err(bad)?;
        attempts.extend(log.attempts);
        files.extend(log.files);
        skipped += log.skipped_lines;
    }
    if attempts.is_empty() {
        return Err(bad(format!(
            "no grasp attempts in {} (steps need grasp.features; see docs/formats.md)",
            names(&files).join(", ")
        )));
    }
    Ok((attempts, files, skipped))
}

/// The paths as text, for the records.
fn names(paths: &[PathBuf]) -> Vec<String> {
    paths.iter().map(|p| p.display().to_string()).collect()
}

fn outcomes(attempts: &[Attempt]) -> Vec<bool> {
    attempts.iter().map(|a| a.lifted).collect()
}

fn run_fit(a: FitArgs) -> anyhow::Result<()> {
    let (attempts, logs, skipped) = read_all(&a.logs)?;
    let command = std::iter::once("fusebot".to_string())
        .chain(std::env::args().skip(1))
        .collect::<Vec<_>>()
        .join(" ");
    let options = FitOptions {
        features: a.features.unwrap_or_else(default_features),
        l2: a.l2,
        sources: names(&logs),
        command,
        ..FitOptions::default()
    };
    let model = fit(&attempts, &options).map_err(|e| match e {
        FitError::NotConverged { .. } => anyhow::Error::new(e),
        e => bad(e),
    })?;
    let mut out = Outputs::protecting(&logs);
    out.put(
        &a.out,
        "the model (--out)",
        model.to_json_string().as_bytes(),
    )?;
    out.commit()?;
    let p: Vec<f64> = attempts
        .iter()
        .map(|x| model.predict(&x.features))
        .collect();
    let y = outcomes(&attempts);
    let cal = calibration(&p, &y, BINS);
    println!(
        "fitted {} attempts ({} lifted; {} lines skipped) on {} features: training ECE {:.4}, AUC {:.4}; wrote {}",
        attempts.len(),
        model.trained_on().successes,
        skipped,
        model.features().len(),
        cal.ece,
        auc(&p, &y).unwrap_or(f64::NAN),
        a.out.display()
    );
    Ok(())
}

/// The scores of one predictor in `metrics.json`.
#[derive(Debug, Serialize)]
struct Scores {
    ece: f64,
    auc: Option<f64>,
    brier: f64,
    log_loss: f64,
    bins: Vec<fusebot_core::grasp_success::CalibrationBin>,
}

impl Scores {
    /// `probabilities` for calibration, Brier and log loss; `ranking` for the AUC.
    fn new(probabilities: &[f64], ranking: &[f64], y: &[bool]) -> (Self, Calibration) {
        let cal = calibration(probabilities, y, BINS);
        let s = Self {
            ece: cal.ece,
            auc: auc(ranking, y),
            brier: brier(probabilities, y),
            log_loss: log_loss(probabilities, y),
            bins: cal.bins.clone(),
        };
        (s, cal)
    }
}

/// `metrics.json`.
#[derive(Debug, Serialize)]
struct Metrics {
    model: String,
    logs: Vec<String>,
    attempts: usize,
    successes: usize,
    skipped_lines: usize,
    #[serde(flatten)]
    scores: Scores,
    map_quality: Option<Scores>,
}

fn run_eval(a: EvalArgs) -> anyhow::Result<()> {
    let model = GraspSuccessModel::load(&a.model).map_err(bad)?;
    let (attempts, logs, skipped) = read_all(&a.logs)?;
    let y = outcomes(&attempts);
    let p: Vec<f64> = attempts
        .iter()
        .map(|x| model.predict(&x.features))
        .collect();
    let (scores, cal) = Scores::new(&p, &p, &y);
    // The raw grasp-map quality as a predictor (clipped to [0, 1] as a probability), when
    // every attempt has one.
    let quality: Option<Vec<f64>> = attempts.iter().map(|x| x.features.map_quality).collect();
    let baseline = quality.map(|q| {
        let clipped: Vec<f64> = q.iter().map(|v| v.clamp(0.0, 1.0)).collect();
        Scores::new(&clipped, &q, &y)
    });
    let mut series = vec![ReliabilitySeries {
        label: "model",
        calibration: &cal,
        auc: scores.auc,
    }];
    if let Some((s, c)) = &baseline {
        series.push(ReliabilitySeries {
            label: "map quality",
            calibration: c,
            auc: s.auc,
        });
    }
    let picture = reliability_diagram(&series);
    let mut out = Outputs::protecting(logs.iter().chain([&a.model]));
    stage_rgb_png(
        &mut out,
        &a.out.join("reliability.png"),
        "the reliability diagram",
        &picture,
    )?;
    let summary = format!(
        "{} attempts ({} lifted): ECE {:.4}, AUC {}, Brier {:.4}, log loss {:.4}",
        attempts.len(),
        y.iter().filter(|&&v| v).count(),
        scores.ece,
        fmt_auc(scores.auc),
        scores.brier,
        scores.log_loss
    );
    let baseline_summary = baseline
        .as_ref()
        .map(|(s, _)| format!("; map quality ECE {:.4}, AUC {}", s.ece, fmt_auc(s.auc)));
    let metrics = Metrics {
        model: a.model.display().to_string(),
        logs: names(&logs),
        attempts: attempts.len(),
        successes: y.iter().filter(|&&v| v).count(),
        skipped_lines: skipped,
        scores,
        map_quality: baseline.map(|(s, _)| s),
    };
    let mut text = serde_json::to_string_pretty(&metrics)?;
    text.push('\n');
    out.put(&a.out.join("metrics.json"), "the metrics", text.as_bytes())?;
    out.commit()?;
    println!(
        "{summary}{}; wrote {}",
        baseline_summary.unwrap_or_default(),
        a.out.display()
    );
    Ok(())
}

fn fmt_auc(a: Option<f64>) -> String {
    a.map_or("n/a (one outcome)".to_string(), |a| format!("{a:.4}"))
}
