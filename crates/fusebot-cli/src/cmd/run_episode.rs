//! `fusebot run SCENARIO --seed N --policy P --out DIR`: one simulated search, with a picture
//! per step (`step_NN.png`: colour and grasp, masks, distribution projection, mask scores) and
//! the step log (`log.jsonl`: the episode header, one line per step, the result), and with
//! `--mcap OUT.mcap` a Foxglove recording of the search.
//!
//! SCENARIO is a scenario TOML file, or a benchmark cell named `SUITE/CELL` (e.g.
//! `table1/untagged`, `fig6a/3x42`), or `default`.

use super::recording::RecordingArgs;
use super::search_args::SearchArgs;
use crate::exit::BadInput;
use fusebot_bench::contender::{CONTENDER_NAMES, Contender};
use fusebot_bench::runner::{CONFIG_FILE, config_file_text};
use fusebot_core::io::Outputs;
use fusebot_core::io::png_image::stage_rgb_png;
use fusebot_core::viz::step_picture;
use fusebot_sim::SearchSettings;
use fusebot_sim::episode::{Both, EpisodeLog};
use fusebot_sim::{EpisodeObserver, FaultSpec, ScenarioSpec, StepView, run_episode};
use std::path::{Path, PathBuf};

/// Arguments of `fusebot run`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// A scenario TOML file, a benchmark cell `SUITE/CELL` (e.g. table1/untagged), or `default`.
    pub scenario: String,
    /// The scene seed (overrides the scenario's `seed`).
    #[arg(long)]
    pub seed: Option<u64>,
    /// The policy: fusebot, fusebot-paper, fusebot-target, fusebot-one-view, xray, naive,
    /// largest-first, random, lookahead, lookahead-shared-uncover, or oracle (ground truth).
    #[arg(long, default_value = "fusebot")]
    pub policy: String,
    /// Output directory (log.jsonl, step_NN.png, scenario.toml, config.toml).
    #[arg(long)]
    pub out: PathBuf,
    /// The run configuration, and the options that override it: perception, RF kernel, τ
    /// and burial.
    #[command(flatten)]
    pub search: SearchArgs,
    /// Faults injected into the scene (overrides the scenario's `[faults]`), e.g.
    /// `tag_dropout=0.3,extra_slip=0.1`; see `fusebot bench --faults`.
    #[arg(long, value_name = "SPEC", value_parser = super::bench::parse_faults)]
    pub faults: Option<FaultSpec>,
    /// Do not draw the step pictures.
    #[arg(long)]
    pub no_pictures: bool,
    /// The Foxglove recording.
    #[command(flatten)]
    pub recording: RecordingArgs,
}

/// The scenario named by `name` (a file, `SUITE/CELL` or `default`) with `seed` applied.
pub fn resolve_scenario(name: &str, seed: Option<u64>) -> anyhow::Result<ScenarioSpec> {
    fusebot_bench::suite::resolve_scenario(name, seed).map_err(|e| BadInput(e.0).into())
}

/// Draws each step into `out`, the run's outputs (renamed into place when the run ends).
struct Pictures {
    dir: PathBuf,
    policy: &'static str,
    out: Outputs,
    error: Option<anyhow::Error>,
}

impl EpisodeObserver for Pictures {
    fn step(&mut self, view: &StepView<'_>) {
        if self.error.is_some() {
            return;
        }
        let r = view.record;
        let dist = view.belief.distribution().ok().map(|(d, _)| d);
        let title = format!(
            "{} STEP {}: {}",
            self.policy.to_uppercase(),
            r.step,
            r.lifted.unwrap_or("no grasp").to_uppercase()
        );
        let image = step_picture(
            view.observation,
            view.perception,
            dist,
            view.decision,
            &title,
        );
        let path = self.dir.join(format!("step_{:02}.png", r.step));
        if let Err(e) = stage_rgb_png(&mut self.out, &path, "a step picture", &image) {
            self.error = Some(e.into());
        }
    }
}

/// Runs `fusebot run`.
pub fn run(a: Args) -> anyhow::Result<()> {
    let mut spec = resolve_scenario(&a.scenario, a.seed)?;
    if let Some(b) = a.search.burial() {
        spec.burial = b;
    }
    if let Some(f) = a.faults {
        spec.faults = f;
    }
    let super::search_args::Configured { config, perceiver } = a.search.effective()?;
    let mut contender = Contender::by_name_with(&a.policy, spec.seed, &config.policy.settings())
        .map(|c| c.scoring_maps_like(&perceiver))
        .ok_or_else(|| {
            BadInput(format!(
                "unknown policy `{}` (known: {})",
                a.policy,
                CONTENDER_NAMES.join(", ")
            ))
        })?;
    // Every output waits in `out` until the search ends; none overwrites an input.
    let mut out = Outputs::protecting(a.search.config.input_files(&config));
    if Path::new(&a.scenario).is_file() {
        out.protect(Path::new(&a.scenario));
    }
    let scenario_toml = spec.to_toml_string();
    out.put(
        &a.out.join("scenario.toml"),
        "the scenario",
        scenario_toml.as_bytes(),
    )?;
    let config_toml = config_file_text(&config);
    out.put(
        &a.out.join(CONFIG_FILE),
        "the run configuration",
        config_toml.as_bytes(),
    )?;
    // A recording that cannot be written stops the run before it starts, and so does one
    // that would be written where the step log goes.
    let mut recorder = a.recording.stage(&mut out)?;
    let log_path = a.out.join("log.jsonl");
    out.check(&log_path, "the step log")?;
    let mut log = EpisodeLog::default();
    let mut pictures = Pictures {
        dir: a.out.clone(),
        policy: contender.name(),
        out,
        error: None,
    };
    let (mut no_pictures, mut no_recording) = ((), ());
    let observer: &mut dyn EpisodeObserver = if a.no_pictures {
        &mut no_pictures
    } else {
        &mut pictures
    };
    let recording: &mut dyn EpisodeObserver = match recorder.as_mut() {
        Some(r) => r,
        None => &mut no_recording,
    };
    let result = run_episode(
        &spec,
        &mut contender,
        &perceiver,
        &SearchSettings::from_config(&config),
        &mut Both(&mut log, &mut Both(observer, recording)),
    )
    .map_err(|e| match e {
        fusebot_sim::EpisodeError::Robot(fusebot_sim::SimError::Spec(s)) => {
            anyhow::Error::new(BadInput(format!("scenario {}: {s}", a.scenario)))
        }
        other => anyhow::Error::new(other),
    })?;
    log.finish(&result);
    if let Some(e) = pictures.error {
        return Err(e.context("writing a step picture"));
    }
    if let Some(r) = recorder {
        r.finish_file()?;
    }
    let mut out = pictures.out;
    out.put(&log_path, "the step log", log.text().as_bytes())?;
    let written = out.commit()?;
    remove_stale_pictures(&a.out, &written)?;
    println!(
        "run {} seed {}: {} after {} actions ({:.0} s robot time, {:.0} s of it scanning; {} of {} tags localized); wrote {}",
        result.policy,
        result.scene_seed,
        match result.failure {
            None => "target retrieved".to_owned(),
            Some(f) => format!("failed ({})", f.name()),
        },
        result.actions,
        result.time_s,
        result.scan_time_s,
        result.n_localized,
        result.n_tags,
        a.out.display()
    );
    if let Some(p) = &a.recording.mcap {
        println!("Foxglove recording: {}", p.display());
    }
    Ok(())
}

/// Removes the `step_NN.png` pictures in `dir` that this run did not write (left by an earlier,
/// longer run into the same directory), so that the directory shows this run only.
fn remove_stale_pictures(dir: &Path, written: &[PathBuf]) -> anyhow::Result<()> {
    let entries = std::fs::read_dir(dir)
        .map_err(|e| anyhow::anyhow!("{}: cannot list the directory: {e}", dir.display()))?;
    for entry in entries.flatten() {
        let name = entry.file_name();
        let name = name.to_string_lossy();
        let is_picture = name
            .strip_prefix("step_")
            .and_then(|n| n.strip_suffix(".png"))
            .is_some_and(|n| !n.is_empty() && n.bytes().all(|b| b.is_ascii_digit()));
        let path = entry.path();
        if is_picture && entry.file_type().is_ok_and(|t| t.is_file()) && !written.contains(&path) {
            std::fs::remove_file(&path).map_err(|e| {
                anyhow::anyhow!(
                    "{}: cannot remove a stale step picture: {e}",
                    path.display()
                )
            })?;
        }
    }
    Ok(())
}
