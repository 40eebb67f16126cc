//! The subcommands, one module each.

use clap::{Parser, Subcommand};

pub mod demo;
pub mod distribution;
pub mod example;
pub mod map;
pub mod render;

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
    /// The main job: generate the example scan, map it, compute the distribution, draw it.
    Demo(demo::Args),
    /// Draw a simulated pile scene and write its scan (frames, rfid.csv, truth.json, instances).
    Render(render::Args),
}

/// Runs the parsed command.
pub fn run(cli: Cli) -> anyhow::Result<()> {
    match cli.command {
        Command::Map(a) => map::run(a),
        Command::Distribution(a) => distribution::run(a),
        Command::RenderMap(a) => map::render(a),
        Command::Example(a) => example::run(a),
        Command::Demo(a) => demo::run(a),
        Command::Render(a) => render::run(a),
    }
}
