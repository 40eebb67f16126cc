//! Running a suite: the trials (cell × scene seed × policy), in parallel, resumable, sharded,
//! each appended to `results.jsonl` as it finishes; then `summary.md` and the plots.
//!
//! Output directory:
//! - `results.jsonl`: one [`TrialRecord`] per line.
//! - `summary.md`: [`crate::summary::summary_markdown`] of every record in the file, then the
//!   effective run configuration.
//! - `config.toml`: the effective run configuration ([`fusebot_core::config::RunConfig`]),
//!   whose hash every record carries; `--config` reads it back.
//! - `<suite>_actions.png`, `<suite>_cdf.png`: [`crate::plots`].
//! - `logs/<suite>/<cell>/<seed>_<policy>.jsonl`: each episode's step log (unless disabled).
//! - `.lock`: [`crate::lock::OutLock`], held by the caller while a run lasts.

use crate::contender::{CONTENDER_NAMES, Contender};
use crate::error::BenchError;
use crate::plots::stage_plots;
use crate::record::{
    PROGRAM_COMMIT, PROGRAM_VERSION, Provenance, TrialKey, TrialRecord, append_jsonl, read_jsonl,
};
use crate::shared_scene::SharedScene;
use crate::suite::{Cell, SUITES, suite_cells};
use crate::summary::summary_markdown;
use fusebot_core::config::RunConfig;
use fusebot_core::io::Outputs;
use fusebot_core::io::output::write_file;
use fusebot_core::policy::Perceiver;
use fusebot_sim::FaultSpec;
use fusebot_sim::episode::{EpisodeError, EpisodeLog, SearchSettings, run_episode, run_episode_in};
use fusebot_sim::scenario::Burial;
use rayon::prelude::*;
use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::sync::Mutex;

/// One part of a sweep split over `count` machines: trial `k` of the full plan belongs to shard
/// `k mod count`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Shard {
    /// This shard, `0 ≤ index < count`.
    pub index: usize,
    /// Number of shards.
    pub count: usize,
}

impl std::str::FromStr for Shard {
    type Err = BenchError;

    fn from_str(s: &str) -> Result<Self, BenchError> {
        let bad = |reason: &str| BenchError::BadShard {
            value: s.to_owned(),
            reason: reason.to_owned(),
        };
        let (i, n) = s
            .split_once('/')
            .ok_or_else(|| bad("expected i/n, e.g. 0/4"))?;
        let index: usize = i.trim().parse().map_err(|_| bad("i is not a number"))?;
        let count: usize = n.trim().parse().map_err(|_| bad("n is not a number"))?;
        if count == 0 || index >= count {
            return Err(bad("need 0 <= i < n"));
        }
        Ok(Self { index, count })
    }
}

/// What to run.
#[derive(Debug, Clone, PartialEq)]
pub struct BenchOptions {
    /// A suite of [`SUITES`] or `"all"`.
    pub suite: String,
    /// Scenes per cell.
    pub trials: usize,
    /// The first scene seed; scenes are `seed, seed + 1, …`.
    pub seed: u64,
    /// Episodes run at once.
    pub jobs: usize,
    /// Only this shard of the plan.
    pub shard: Option<Shard>,
    /// Replace every cell's policies with these.
    pub policies: Option<Vec<String>>,
    /// The output directory.
    pub out: PathBuf,
    /// Write each episode's step log under `logs/`.
    pub logs: bool,
    /// The effective run configuration: the stopping rules, the map, the localizers, the
    /// kernels and the policies' settings come from it, and it is recorded (its hash in every
    /// record, its text in `config.toml` and `summary.md`). The perceiver passed with these
    /// options must have been built from its `[perception]`.
    pub config: RunConfig,
    /// How every scene hides its target.
    pub burial: Burial,
    /// The faults injected into every scene (none by default).
    pub faults: FaultSpec,
    /// The files the run reads (its `--config`, grasp-success model, GG-CNN weights): no
    /// output may overwrite one ([`Outputs::protect`]).
    pub inputs: Vec<PathBuf>,
}

impl BenchOptions {
    /// What every record of this run will say made it, with `perceiver`'s grasp model.
    pub fn provenance(&self, perceiver: &Perceiver) -> Provenance {
        Provenance {
            grasp_model: format!(
                "{}/{}",
                perceiver.grasp_model().name(),
                perceiver.scoring().name()
            ),
            rf_kernel: self.config.policy.rf_kernel.name().to_owned(),
            target_kernel: self.config.policy.target_kernel.name().to_owned(),
            tau: self.config.policy.tau.to_string(),
            burial: self.burial.name().to_owned(),
            faults: self.faults.name(),
            config_hash: self.config.hash(),
            version: PROGRAM_VERSION.to_owned(),
            commit: PROGRAM_COMMIT.to_owned(),
        }
    }
}

/// One planned trial.
#[derive(Debug, Clone, PartialEq)]
pub struct Trial {
    /// Its cell.
    pub cell: Cell,
    /// The scene seed.
    pub scene_seed: u64,
    /// The policy.
    pub policy: String,
}

impl Trial {
    /// The key its record will have.
    pub fn key(&self) -> TrialKey {
        TrialKey {
            suite: self.cell.suite.to_owned(),
            cell: self.cell.name.to_owned(),
            scene_seed: self.scene_seed,
            policy: self.policy.clone(),
        }
    }
}

/// The full plan in canonical order (cell, seed, policy), restricted to `shard`.
pub fn plan_trials(opts: &BenchOptions) -> Result<Vec<Trial>, BenchError> {
    if let Some(ps) = &opts.policies {
        for p in ps {
            if !CONTENDER_NAMES.contains(&p.as_str()) {
                return Err(BenchError::UnknownPolicy {
                    name: p.clone(),
                    known: CONTENDER_NAMES.join(", "),
                });
            }
        }
    }
    let mut plan = Vec::new();
    for cell in suite_cells(&opts.suite)? {
        let policies: Vec<String> = match &opts.policies {
            Some(ps) => ps.clone(),
            None => cell.policies.iter().map(|p| (*p).to_owned()).collect(),
        };
        for i in 0..opts.trials as u64 {
            for p in &policies {
                plan.push(Trial {
                    cell: cell.clone(),
                    scene_seed: opts.seed.wrapping_add(i),
                    policy: p.clone(),
                });
            }
        }
    }
    Ok(match opts.shard {
        Some(s) => plan
            .into_iter()
            .enumerate()
            .filter(|(k, _)| k % s.count == s.index)
            .map(|(_, t)| t)
            .collect(),
        None => plan,
    })
}

/// Runs one trial; an episode that errors is a failed trial whose `failure` says why.
pub fn run_trial(
    trial: &Trial,
    perceiver: &Perceiver,
    opts: &BenchOptions,
    log_dir: Option<&Path>,
) -> Result<TrialRecord, BenchError> {
    let mut contender = contender_for(trial, opts, perceiver)?;
    run_trial_in(trial, &mut contender, perceiver, opts, log_dir, None)
}

/// The contender `trial` names, with the policies' settings of `opts`, for a search with
/// `perceiver` ([`Contender::scoring_maps_like`]).
fn contender_for(
    trial: &Trial,
    opts: &BenchOptions,
    perceiver: &Perceiver,
) -> Result<Contender, BenchError> {
    let policy = opts.config.policy.settings();
    Contender::by_name_with(&trial.policy, trial.scene_seed, &policy)
        .map(|c| c.scoring_maps_like(perceiver))
        .ok_or_else(|| BenchError::UnknownPolicy {
            name: trial.policy.clone(),
            known: CONTENDER_NAMES.join(", "),
        })
}

/// The scenario of `trial` under `opts` (its burial and faults).
pub fn trial_spec(trial: &Trial, opts: &BenchOptions) -> fusebot_sim::ScenarioSpec {
    let mut spec = trial.cell.scenario(trial.scene_seed);
    spec.burial = opts.burial;
    spec.faults = opts.faults;
    spec
}

/// [`run_trial`] with a contender built by the caller (a policy written outside this
/// workspace, such as a Python one): the same scene, search and record. `trial.policy` names
/// it in the record.
pub fn run_trial_with(
    trial: &Trial,
    contender: &mut Contender,
    perceiver: &Perceiver,
    opts: &BenchOptions,
    log_dir: Option<&Path>,
) -> Result<TrialRecord, BenchError> {
    run_trial_in(trial, contender, perceiver, opts, log_dir, None)
}

/// [`run_trial_with`], taking the scene from `scene` when the plan shares it.
fn run_trial_in(
    trial: &Trial,
    contender: &mut Contender,
    perceiver: &Perceiver,
    opts: &BenchOptions,
    log_dir: Option<&Path>,
    scene: Option<&mut SharedScene>,
) -> Result<TrialRecord, BenchError> {
    let spec = trial_spec(trial, opts);
    let settings = &SearchSettings::from_config(&opts.config);
    let mut log = EpisodeLog::default();
    let started = std::time::Instant::now();
    let result = match scene.and_then(SharedScene::take) {
        Some(scene) => scene
            .with_gripper(perceiver.gripper().clone())
            .map_err(EpisodeError::Robot)
            .and_then(|sim| run_episode_in(sim, contender, perceiver, settings, &mut log)),
        None => run_episode(&spec, contender, perceiver, settings, &mut log),
    };
    let mut record = TrialRecord {
        suite: trial.cell.suite.to_owned(),
        cell: trial.cell.name.to_owned(),
        scene_seed: trial.scene_seed,
        policy: trial.policy.clone(),
        target_tagged: spec.target.tagged,
        n_tags: spec.tagged + usize::from(spec.target.tagged),
        n_localized: 0,
        piles: spec.piles,
        distractors: spec.distractors,
        success: false,
        actions: 0,
        time_s: 0.0,
        scan_time_s: 0.0,
        failure: None,
        compute_s: 0.0,
        provenance: opts.provenance(perceiver),
    };
    match &result {
        Ok(r) => {
            log.finish(r);
            record.n_tags = r.n_tags;
            record.n_localized = r.n_localized;
            record.success = r.success;
            record.actions = r.actions;
            record.time_s = r.time_s;
            record.scan_time_s = r.scan_time_s;
            record.failure = r.failure.map(|f| f.name().to_owned());
        }
        Err(e) => {
            record.failure = Some(format!("error: {e}"));
            log.lines
                .push(serde_json::json!({"type": "error", "error": e.to_string()}).to_string());
        }
    }
    record.compute_s = started.elapsed().as_secs_f64();
    if let Some(dir) = log_dir {
        let path = dir
            .join(&record.suite)
            .join(&record.cell)
            .join(format!("{}_{}.jsonl", record.scene_seed, record.policy));
        write_file(&path, "the episode log", log.text().as_bytes())?;
    }
    Ok(record)
}

/// `trials` grouped by scene (the same scenario), in the order each scene first appears.
fn by_scene<'a>(trials: &[&'a Trial], opts: &BenchOptions) -> Vec<Vec<&'a Trial>> {
    let mut groups: Vec<Vec<&'a Trial>> = Vec::new();
    // A scene's identity: its whole scenario, serialized.
    let mut index: std::collections::HashMap<String, usize> = Default::default();
    for &t in trials {
        let key = serde_json::to_string(&trial_spec(t, opts)).expect("a scenario serializes");
        let i = *index.entry(key).or_insert_with(|| {
            groups.push(Vec::new());
            groups.len() - 1
        });
        groups[i].push(t);
    }
    groups
}

/// Sorts records as the plan orders them: suite, cell, scene seed, policy.
pub fn canonical_sort(records: &mut [TrialRecord]) {
    let cells: Vec<(String, String)> = suite_cells("all")
        .unwrap_or_default()
        .into_iter()
        .map(|c| (c.suite.to_owned(), c.name.to_owned()))
        .collect();
    let rank = |r: &TrialRecord| {
        let suite = SUITES
            .iter()
            .position(|s| *s == r.suite)
            .unwrap_or(usize::MAX);
        let cell = cells
            .iter()
            .position(|(s, c)| *s == r.suite && *c == r.cell)
            .unwrap_or(usize::MAX);
        let policy = CONTENDER_NAMES
            .iter()
            .position(|p| *p == r.policy)
            .unwrap_or(usize::MAX);
        (
            suite,
            r.suite.clone(),
            cell,
            r.cell.clone(),
            policy,
            r.policy.clone(),
            r.scene_seed,
        )
    };
    records.sort_by_cached_key(rank);
}

/// What a bench run did.
#[derive(Debug, Clone, PartialEq)]
pub struct BenchReport {
    /// Trials planned (this shard).
    pub planned: usize,
    /// Trials skipped because `results.jsonl` already had them.
    pub skipped: usize,
    /// Trials run now.
    pub ran: usize,
    /// The summary (also in `summary.md`).
    pub summary: String,
    /// Files written besides `results.jsonl`.
    pub written: Vec<PathBuf>,
}

fn results_path(dir: &Path) -> PathBuf {
    dir.join("results.jsonl")
}

/// The file of an output directory holding its effective run configuration.
pub const CONFIG_FILE: &str = "config.toml";

/// The text of `config.toml`: a comment naming the hash, then the configuration's TOML.
pub fn config_file_text(config: &RunConfig) -> String {
    format!(
        "# The effective fusebot run configuration of these results; `--config` reads it back.\n\
         # config_hash {} (FNV-1a 64 of this TOML without its file paths)\n\n{}",
        config.hash(),
        config.to_toml_string()
    )
}

/// Runs the plan of `opts`: trials already in `OUT/results.jsonl` are skipped, the others run
/// `opts.jobs` at a time and are appended as they finish; `progress(record, done, total)` is
/// called after each. Then the summary and plots of every record in the file are written.
/// Two runs on one directory would both append the same trials: callers hold the directory's
/// [`crate::lock::OutLock`] for the run (`fusebot bench` does).
pub fn run_bench(
    opts: &BenchOptions,
    perceiver: &Perceiver,
    progress: &(dyn Fn(&TrialRecord, usize, usize) + Sync),
) -> Result<BenchReport, BenchError> {
    let plan = plan_trials(opts)?;
    std::fs::create_dir_all(&opts.out).map_err(|source| BenchError::Io {
        path: opts.out.clone(),
        action: "create",
        source,
    })?;
    let results = results_path(&opts.out);
    // Appended, not replaced: checked (no link, not an input) before it is read.
    Outputs::protecting(&opts.inputs).check(&results, "the results")?;
    let provenance = opts.provenance(perceiver);
    let done: BTreeSet<TrialKey> = if results.exists() {
        let existing = read_jsonl(&results)?;
        if let Some(other) = existing.iter().find(|r| r.provenance != provenance) {
            return Err(BenchError::MixedProvenance {
                path: results,
                existing: other.provenance.to_string(),
                requested: provenance.to_string(),
            });
        }
        existing.iter().map(TrialRecord::key).collect()
    } else {
        BTreeSet::new()
    };
    let config_text = config_file_text(&opts.config);
    let mut config_out = Outputs::protecting(&opts.inputs);
    config_out.put(
        &opts.out.join(CONFIG_FILE),
        "the run configuration",
        config_text.as_bytes(),
    )?;
    config_out.commit()?;
    let todo: Vec<&Trial> = plan.iter().filter(|t| !done.contains(&t.key())).collect();
    let skipped = plan.len() - todo.len();
    let log_dir = opts.logs.then(|| opts.out.join("logs"));
    let sink = Mutex::new(0usize);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(opts.jobs.max(1))
        .build()
        .map_err(|e| BenchError::Io {
            path: opts.out.clone(),
            action: "start worker threads for",
            source: std::io::Error::other(e.to_string()),
        })?;
    let total = todo.len();
    // The policies of a scene seed run one after another on one build of the scene.
    let groups = by_scene(&todo, opts);
    pool.install(|| {
        groups.par_iter().with_max_len(1).try_for_each(|group| {
            let mut scene = SharedScene::new(trial_spec(group[0], opts), group.len());
            for t in group {
                let record = run_trial_in(
                    t,
                    &mut contender_for(t, opts, perceiver)?,
                    perceiver,
                    opts,
                    log_dir.as_deref(),
                    Some(&mut scene),
                )?;
                let mut n = sink.lock().unwrap_or_else(|e| e.into_inner());
                append_jsonl(&results, &record)?;
                *n += 1;
                progress(&record, *n, total);
            }
            Ok::<(), BenchError>(())
        })
    })?;
    let mut records = read_jsonl(&results)?;
    let mut out = Outputs::protecting(&opts.inputs);
    let (summary, written) = stage_reports(&mut records, &mut out, &opts.out, Some(&config_text))?;
    out.commit()?;
    Ok(BenchReport {
        planned: plan.len(),
        skipped,
        ran: total,
        summary,
        written,
    })
}

/// Stages into `out` `summary.md` (the summary of `records`, sorted canonically first, then
/// `config`, the text of `config.toml`, when known) and the plots of `dir`. Returns the
/// summary without the configuration and the files staged.
pub fn stage_reports(
    records: &mut [TrialRecord],
    out: &mut Outputs,
    dir: &Path,
    config: Option<&str>,
) -> Result<(String, Vec<PathBuf>), BenchError> {
    canonical_sort(records);
    let summary = summary_markdown(records);
    let path = dir.join("summary.md");
    let config_section = match config {
        Some(text) => format!("\n## Configuration\n\n```toml\n{}```\n", text),
        None => "\n## Configuration\n\nNot known: no input directory holds its config.toml.\n"
            .to_owned(),
    };
    out.put(
        &path,
        "the summary",
        format!("{summary}{config_section}").as_bytes(),
    )?;
    let mut written = vec![path];
    written.extend(stage_plots(records, out, dir)?);
    Ok((summary, written))
}

/// Merges the `results.jsonl` of several output directories (shards) into `out`: one record
/// per trial (the first seen wins), then the summary and plots, all written at once. No output
/// may overwrite an input (a results file read, or the `config.toml` beside it). Returns the
/// record count and the summary.
pub fn merge(inputs: &[PathBuf], out: &Path) -> Result<(usize, String), BenchError> {
    let mut seen = BTreeSet::new();
    let mut records: Vec<TrialRecord> = Vec::new();
    let mut config: Option<String> = None;
    let mut outputs = Outputs::new();
    for dir in inputs {
        let file = if dir.is_dir() {
            results_path(dir)
        } else {
            dir.clone()
        };
        let beside = file.with_file_name(CONFIG_FILE);
        outputs.protect(&file);
        outputs.protect(&beside);
        // The records carry the configuration's hash; its text is the input's config.toml.
        if config.is_none() {
            config = std::fs::read_to_string(beside).ok();
        }
        for r in read_jsonl(&file)? {
            if let Some(first) = records.first()
                && first.provenance != r.provenance
            {
                return Err(BenchError::MixedProvenance {
                    path: file,
                    existing: r.provenance.to_string(),
                    requested: first.provenance.to_string(),
                });
            }
            if seen.insert(r.key()) {
                records.push(r);
            }
        }
    }
    canonical_sort(&mut records);
    let merged = results_path(out);
    let mut text = String::new();
    for r in &records {
        text.push_str(&serde_json::to_string(r).map_err(|e| BenchError::BadLine {
            path: merged.clone(),
            line: 0,
            reason: e.to_string(),
        })?);
        text.push('\n');
    }
    outputs.put(&merged, "the merged results", text.as_bytes())?;
    // Only a config.toml whose hash is the records' describes them.
    let config = config.filter(|text| {
        let parsed = RunConfig::from_toml_str(Path::new(CONFIG_FILE), text);
        records
            .first()
            .zip(parsed.ok())
            .is_some_and(|(r, c)| c.hash() == r.provenance.config_hash)
    });
    if let Some(text) = &config {
        outputs.put(
            &out.join(CONFIG_FILE),
            "the run configuration",
            text.as_bytes(),
        )?;
    }
    let (summary, _) = stage_reports(&mut records, &mut outputs, out, config.as_deref())?;
    outputs.commit()?;
    Ok((records.len(), summary))
}
