//! # fusebot-bench
//!
//! FuseBot's benchmark: the suites of the paper's Tables I–III and Fig. 6 run in the simulator
//! (`fusebot-sim`), one record per trial, the statistics and reports over the records, the
//! ground-truth oracle that bounds the tables from below, and the measurement of the
//! perception stack against the simulator's truth (`fusebot perception-eval`).
//!
//! The analysis part needs no physics: with `default-features = false` (no `sim` feature)
//! only it builds, and `fusebot-sim` and rapier3d are not compiled.
//!
//! - [`record`]: [`record::TrialRecord`], one JSON object per line of `results.jsonl`, read
//!   back tolerant of a run killed mid-write.
//! - [`stats`]: numpy-style percentiles, quantile triples, success rates and a deterministic
//!   paired bootstrap.
//! - [`summary`]: the Markdown tables in the manner of the paper's Tables I–III (success rate,
//!   actions and time quantiles, paired differences against FuseBot).
//! - [`plots`]: the Fig. 6-style bar charts and the cumulative success curves as PNG images.
//! - [`lock`]: [`lock::OutLock`], one run at a time per output directory (`OUT/.lock`).
//! - [`error`]: [`error::BenchError`], what reading or writing those files can fail with.
//!
//! With the `sim` feature (the default):
//!
//! - `suite`: the suites and their cells (which scenes, which policies).
//! - `runner`: running a plan in parallel, resumable and sharded, and merging shards.
//! - `shared_scene`: one build (and scan) of a scene for all the policies that run on it.
//! - `contender`: `Contender`, a policy or the oracle, the simulator's chooser in a trial.
//! - `oracle`: `Oracle`, the ground-truth lower bound (not a robot policy).
//! - `perception_eval`: segmentation (IoU matching) and best-grasp outcomes on simulated
//!   scenes against ground truth.
//!
//! Summarising records needs only this crate's analysis part:
//!
//! ```
//! use fusebot_bench::record::{Provenance, TrialRecord};
//! use fusebot_bench::summary::summary_markdown;
//! let record = |seed, actions| TrialRecord {
//!     suite: "table1".into(),
//!     cell: "untagged".into(),
//!     scene_seed: seed,
//!     policy: "fusebot".into(),
//!     target_tagged: false,
//!     n_tags: 0,
//!     n_localized: 0,
//!     piles: 1,
//!     distractors: 10,
//!     success: true,
//!     actions,
//!     time_s: 30.0,
//!     scan_time_s: 13.4,
//!     failure: None,
//!     compute_s: 1.0,
//!     provenance: Provenance::default(),
//! };
//! let text = summary_markdown(&[record(0, 2), record(1, 4)]);
//! assert!(text.contains("| untagged | fusebot | 2 | 2 | 100.0 |"), "{text}");
//! ```
#![deny(missing_docs)]

pub mod error;
pub mod lock;
pub mod plots;
pub mod record;
pub mod stats;
pub mod summary;

#[cfg(feature = "sim")]
pub mod contender;
#[cfg(feature = "sim")]
pub mod oracle;
#[cfg(feature = "sim")]
pub mod perception_eval;
#[cfg(feature = "sim")]
pub mod runner;
#[cfg(feature = "sim")]
pub mod shared_scene;
#[cfg(feature = "sim")]
pub mod suite;
