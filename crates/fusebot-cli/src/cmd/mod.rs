//! The subcommands, one module each.

use clap::{Parser, Subcommand};

pub mod bench;
pub mod demo;
pub mod distribution;
pub mod download;
pub mod example;
pub mod export_points;
pub mod fetch;
pub mod ggcnn;
pub mod grasp_map;
pub mod grasp_model;
pub mod import_bag;
pub mod localize;
pub mod manifest;
pub mod map;
pub mod models;
pub mod perception_eval;
pub mod plan;
pub mod recording;
pub mod render;
pub mod run_episode;
pub mod scan_map;
pub mod search_args;
pub mod segment;

/// RF-Visual mechanical search: mapping, planning and benchmarks.
#[derive(Debug, Parser)]
#[command(name = "fusebot", version, about)]
pub struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Build the visual uncertainty map of a scan: uint8 (nx, ny, nz), 0 unobserved, 1 free, 2 surface.
    Map(map::Args),
    /// Compute the 3D occupancy distribution of the target: float32 (nx, ny, nz), summing to 1.
    Distribution(distribution::Args),
    /// Write PNG pictures of a saved map or distribution (top-down max projection, vertical slice).
    RenderMap(map::RenderArgs),
    /// Write a small synthetic example scan (boxes on a table seen from a square scan).
    Example(example::Args),
    /// Write each frame's depth pixels as world-frame points (for comparing with other mappers).
    ExportPoints(export_points::Args),
    /// The main job: generate the example scan, map it, compute the distribution, draw it.
    Demo(demo::Args),
    /// Convert a ROS 2 bag (MCAP) into a scan directory: depth, colour, camera info, tf poses, RFID reads.
    ImportBag(import_bag::Args),
    /// Localize the RFID tags of a scan: SCAN/rfid.csv -> tags.json (world frame, metres).
    Localize(localize::Args),
    /// Measure RFID localization accuracy on random tags under a square scan (median, p90 error).
    LocalizeAccuracy(localize::AccuracyArgs),
    /// Instance masks of one frame as a 16-bit label PNG (external frames/NNN.masks.png first).
    Segment(segment::Args),
    /// Grasp quality, angle and opening maps of one frame (GG-CNN, or the analytic fallback).
    GraspMap(grasp_map::Args),
    /// Fit a grasp-success model to logged grasp attempts (`fit`), or measure one (`eval`).
    GraspModel(grasp_model::Args),
    /// Run the raw GG-CNN network on a normalized 300×300 float32 .npy.
    Ggcnn(ggcnn::Args),
    /// The next grasp for a recorded scan (RF-Visual extraction's choice), as decision.json.
    Plan(plan::Args),
    /// Draw a simulated pile scene and write its scan (frames, rfid.csv, truth.json, instances).
    Render(render::Args),
    /// Measure segmentation and best-grasp success on simulated scenes against ground truth.
    PerceptionEval(perception_eval::Args),
    /// Run a benchmark suite (table1, table2, table3, fig6a, fig6b, fig6c, all) on simulated scenes; `bench merge` joins shards.
    Bench(bench::Args),
    /// One simulated search with a picture per step and the step log (log.jsonl).
    Run(run_episode::Args),
    /// Model weights: `list` what can be fetched, `fetch NAME` to download, verify and convert
    /// one into the per-user models directory.
    Models(fetch::Args),
    /// Print a run configuration as TOML: `--default` for the defaults, or a file checked and
    /// filled in.
    Config(search_args::PrintArgs),
}

/// Runs the parsed command.
pub fn run(cli: Cli) -> anyhow::Result<()> {
    match cli.command {
        Command::Map(a) => map::run(a),
        Command::Distribution(a) => distribution::run(a),
        Command::RenderMap(a) => map::render(a),
        Command::Example(a) => example::run(a),
        Command::Demo(a) => demo::run(a),
        Command::ExportPoints(a) => export_points::run(a),
        Command::ImportBag(a) => import_bag::run(a),
        Command::Localize(a) => localize::run(a),
        Command::LocalizeAccuracy(a) => localize::run_accuracy_cmd(a),
        Command::Segment(a) => segment::run(a),
        Command::GraspMap(a) => grasp_map::run(a),
        Command::GraspModel(a) => grasp_model::run(a),
        Command::Ggcnn(a) => ggcnn::run(a),
        Command::Render(a) => render::run(a),
        Command::Plan(a) => plan::run(a),
        Command::PerceptionEval(a) => perception_eval::run(a),
        Command::Bench(a) => bench::run(a),
        Command::Run(a) => run_episode::run(a),
        Command::Models(a) => fetch::run(a),
        Command::Config(a) => search_args::print(a),
    }
}
