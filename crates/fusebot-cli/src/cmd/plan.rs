//! `fusebot plan SCAN --out decision.json`: the next grasp for a robot's recorded scan, by
//! RF-Visual extraction's selection ([`fusebot_core::plan`], paper §V, Algorithm 1). With `--mcap OUT.mcap`, the
//! decision as a one-step Foxglove recording (at time 0).

use super::recording::RecordingArgs;
use super::search_args::ConfigArgs;
use super::segment::plan_error;
use crate::exit::BadInput;
use fusebot_core::io::foxglove::{GraspOutcome, StepScene};
use fusebot_core::io::{Outputs, Scan};
use fusebot_core::plan::PlanFrame;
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

/// Runs `fusebot plan`.
pub fn run(a: Args) -> anyhow::Result<()> {
    let mut config = a.config.load()?;
    if let Some(gamma) = a.gamma {
        if !(gamma.is_finite() && gamma > 0.0 && gamma <= 1.0) {
            return Err(BadInput(format!("--gamma {gamma}: must be in (0, 1]")).into());
        }
        config.policy.gamma = gamma;
    }
    let scan = Scan::open(&a.scan)?;
    let frame = PlanFrame::prepare(scan, a.frame, &config).map_err(plan_error)?;
    // `plan` scores g_i by the raw map quality: the maps' quality is always read.
    let estimator = a.config.estimator(&mut config, true)?;
    let mut outputs = Outputs::protecting(frame.scan.files());
    for input in a.config.input_files(&config) {
        outputs.protect(&input);
    }
    // A recording that cannot be written stops the plan before it is made, and so does one
    // that would be written where the decision goes.
    let recorder = a.recording.stage(&mut outputs)?;
    let decision_what = "the decision (--out)";
    outputs.check(&a.out, decision_what)?;
    let index = frame.index;
    let plan = frame.decide(estimator, &config).map_err(plan_error)?;
    for w in &plan.warnings {
        eprintln!("fusebot: warning: {w}");
    }
    let chosen = plan.decision.grasp();
    if let Some(mut r) = recorder {
        r.record_step(&StepScene {
            step: 1,
            time_s: 0.0,
            observation: &plan.observation,
            masks: &plan.perception.masks,
            belief: &plan.belief,
            grasp: chosen.map(|g| (g, GraspOutcome::Planned)),
            reason: &plan.decision.reason,
        })?;
        r.finish_file()?;
    }
    outputs.put(
        &a.out,
        decision_what,
        serde_json::to_string_pretty(&plan.document)
            .expect("json")
            .as_bytes(),
    )?;
    outputs.commit()?;
    match chosen {
        Some(g) => println!(
            "plan: grasp mask {} of {} ({}); grasp model {}; wrote {}",
            g.label.unwrap_or(0),
            plan.perception.masks.count(),
            plan.decision.reason,
            plan.document["grasp_model"].as_str().unwrap_or("?"),
            a.out.display()
        ),
        None => println!(
            "plan: {} in frame {index}; wrote {}",
            plan.decision.reason,
            a.out.display()
        ),
    }
    Ok(())
}
