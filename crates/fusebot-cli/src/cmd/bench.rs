//! `fusebot bench [SUITE] --out DIR [--trials N] [--seed S] [--jobs J] [--shard i/n]`: runs a
//! benchmark suite on simulated scenes, every policy on the same scenes, and writes
//! `results.jsonl`, `summary.md` and the plots; `fusebot bench merge --out DIR IN...` joins the
//! results of shards.

use super::search_args::SearchArgs;
use crate::exit::BadInput;
use fusebot_bench::error::BenchError;
use fusebot_bench::lock::OutLock;
use fusebot_bench::runner::{BenchOptions, Shard, merge, run_bench};
use fusebot_sim::FaultSpec;
use indicatif::{ProgressBar, ProgressStyle};
use std::path::PathBuf;

/// Arguments of `fusebot bench`.
#[derive(Debug, clap::Args)]
#[command(args_conflicts_with_subcommands = true)]
pub struct Args {
    #[command(subcommand)]
    pub merge: Option<MergeCommand>,
    #[command(flatten)]
    pub run: RunArgs,
}

/// `fusebot bench merge`.
#[derive(Debug, clap::Subcommand)]
pub enum MergeCommand {
    /// Merge the results of several output directories (e.g. shards) into one, with its summary
    /// and plots.
    Merge(MergeArgs),
}

/// Arguments of `fusebot bench merge`.
#[derive(Debug, clap::Args)]
pub struct MergeArgs {
    /// Output directories (or results.jsonl files) to merge.
    #[arg(required = true)]
    pub inputs: Vec<PathBuf>,
    /// Where to write the merged results.jsonl, summary.md and plots.
    #[arg(long)]
    pub out: PathBuf,
}

/// Arguments of a bench run.
#[derive(Debug, clap::Args)]
pub struct RunArgs {
    /// The suite: table1, table2, table3, fig6a, fig6b, fig6c or all.
    #[arg(default_value = "table1")]
    pub suite: String,
    /// Output directory (results.jsonl, summary.md, plots, logs/); trials already in its
    /// results.jsonl are skipped. Locked (DIR/.lock) while the run lasts: one run at a time.
    #[arg(long, default_value = "out/bench")]
    pub out: PathBuf,
    /// Scenes per suite cell.
    #[arg(long, default_value_t = 50)]
    pub trials: usize,
    /// The first scene seed (scenes are S, S+1, ...).
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Episodes run at once (default: the number of cores).
    #[arg(long)]
    pub jobs: Option<usize>,
    /// Run only shard i of n (0-based), e.g. 0/4; merge the shards with `fusebot bench merge`.
    #[arg(long)]
    pub shard: Option<String>,
    /// Replace each cell's policies, comma-separated (fusebot, fusebot-paper, fusebot-target,
    /// fusebot-one-view, xray, naive, largest-first, random, lookahead, lookahead-shared-uncover,
    /// oracle).
    #[arg(long, value_delimiter = ',')]
    pub policies: Option<Vec<String>>,
    /// The run configuration, and the options that override it: perception, RF kernel, τ
    /// and burial.
    #[command(flatten)]
    pub search: SearchArgs,
    /// Faults injected into every scene, `name=value` pairs separated by commas (tag_dropout,
    /// range_outliers, depth_holes, dropped_frames, extra_slip, moved_tags), e.g.
    /// `tag_dropout=0.3`; `none` by default.
    #[arg(long, value_name = "SPEC", value_parser = parse_faults)]
    pub faults: Option<FaultSpec>,
    /// Do not write the per-episode step logs under logs/.
    #[arg(long)]
    pub no_logs: bool,
    /// Do not show the progress bar.
    #[arg(long)]
    pub quiet: bool,
}

/// `--faults SPEC` ([`FaultSpec::parse`]).
pub fn parse_faults(text: &str) -> Result<FaultSpec, String> {
    FaultSpec::parse(text).map_err(|e| e.to_string())
}

fn bench_error(e: BenchError) -> anyhow::Error {
    match e {
        BenchError::UnknownSuite { .. }
        | BenchError::UnknownPolicy { .. }
        | BenchError::BadShard { .. }
        | BenchError::BadLine { .. }
        | BenchError::MixedProvenance { .. }
        | BenchError::Locked { .. } => BadInput(e.to_string()).into(),
        BenchError::Output(e) => e.into(),
        other => other.into(),
    }
}

/// Runs `fusebot bench`.
pub fn run(a: Args) -> anyhow::Result<()> {
    if let Some(MergeCommand::Merge(m)) = a.merge {
        let (n, summary) = merge(&m.inputs, &m.out).map_err(bench_error)?;
        println!("{summary}");
        println!("merged {n} trials into {}", m.out.display());
        return Ok(());
    }
    let r = a.run;
    let shard = r
        .shard
        .as_deref()
        .map(str::parse::<Shard>)
        .transpose()
        .map_err(bench_error)?;
    if r.trials == 0 {
        return Err(BadInput("--trials must be at least 1".into()).into());
    }
    let jobs = r
        .jobs
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
    if jobs == 0 {
        return Err(BadInput("--jobs must be at least 1".into()).into());
    }
    let super::search_args::Configured { config, perceiver } = r.search.effective()?;
    let inputs = r.search.config.input_files(&config);
    let opts = BenchOptions {
        suite: r.suite.clone(),
        trials: r.trials,
        seed: r.seed,
        jobs,
        shard,
        policies: r.policies.clone(),
        out: r.out.clone(),
        logs: !r.no_logs,
        config,
        burial: r.search.burial().unwrap_or_default(),
        faults: r.faults.unwrap_or_default(),
        inputs,
    };
    // One run per output directory; the lock file goes when `lock` drops, on error too.
    let lock = OutLock::acquire(&opts.out).map_err(bench_error)?;
    if let Some(stale) = lock.taken_over() {
        eprintln!(
            "fusebot: warning: {}: took over a stale lock of a run that no longer runs ({stale})",
            lock.path().display()
        );
    }
    let started = std::time::Instant::now();
    let bar = if r.quiet {
        ProgressBar::hidden()
    } else {
        ProgressBar::new(0)
    };
    bar.set_style(
        ProgressStyle::with_template(
            "{elapsed_precise} [{bar:30}] {pos}/{len} trials, eta {eta} {msg}",
        )
        .expect("a valid template")
        .progress_chars("=> "),
    );
    let progress = |rec: &fusebot_bench::record::TrialRecord, done: usize, total: usize| {
        bar.set_length(total as u64);
        bar.set_position(done as u64);
        bar.set_message(format!(
            "{}/{} seed {} {}: {}",
            rec.suite,
            rec.cell,
            rec.scene_seed,
            rec.policy,
            if rec.success {
                format!("{} actions", rec.actions)
            } else {
                "failed".to_owned()
            }
        ));
    };
    let report = run_bench(&opts, &perceiver, &progress).map_err(bench_error)?;
    bar.finish_and_clear();
    println!("{}", report.summary);
    println!(
        "bench {}: {} trials planned, {} already done, {} run now in {:.1} s with {} jobs ({}); wrote {}",
        opts.suite,
        report.planned,
        report.skipped,
        report.ran,
        started.elapsed().as_secs_f64(),
        jobs,
        opts.provenance(&perceiver),
        opts.out.display()
    );
    Ok(())
}
