//! The benchmark's bookkeeping: what one trial produced, the statistics over many trials, and
//! how they are reported.
//!
//! - [`record`]: [`record::TrialRecord`], one JSON object per line of `results.jsonl`, read
//!   back tolerant of a run killed mid-write.
//! - [`stats`]: numpy-style percentiles, quantile triples, success rates and a deterministic
//!   paired bootstrap.
//! - [`summary`]: the Markdown tables in the manner of the paper's Tables I–III (success rate,
//!   actions and time quantiles, paired differences against FuseBot).
//! - [`plots`]: the Fig. 6-style bar charts and the cumulative success curves as PNG images.
//! - [`suite`]: the suites and their cells (which scenes, which policies).
//! - [`runner`]: running a plan in parallel, resumable and sharded, and merging shards.
//! - [`shared_scene`]: one build (and scan) of a scene for all the policies that run on it.
//! - [`lock`]: [`lock::OutLock`], one run at a time per output directory (`OUT/.lock`).
//! - [`error`]: [`error::BenchError`], what reading or writing those files can fail with.

pub mod error;
pub mod lock;
pub mod plots;
pub mod record;
pub mod runner;
pub mod shared_scene;
pub mod stats;
pub mod suite;
pub mod summary;
