//! Scene statistics of the benchmark's suites, for calibrating the scene generator with ground
//! truth only (no policy under test). Run by hand:
//!
//! ```sh
//! FUSEBOT_SEEDS=1000..1030 cargo test --release -p fusebot-bench --test scene_statistics -- --ignored --nocapture
//! ```
//!
//! One line per scene: seed, draws, covers laid over the target, items whose top lies over the
//! target's footprint.

use fusebot_bench::suite::suite_cells;
use fusebot_sim::Simulator;

#[test]
#[ignore = "a calibration tool: prints statistics of many scenes"]
fn print_table1_scene_statistics() {
    let seeds = std::env::var("FUSEBOT_SEEDS").unwrap_or_else(|_| "1000..1010".into());
    let (a, b) = seeds.split_once("..").expect("FUSEBOT_SEEDS=a..b");
    let (a, b): (u64, u64) = (a.parse().unwrap(), b.parse().unwrap());
    let cell = &suite_cells("table1").unwrap()[0];
    let mut covers = Vec::new();
    for seed in a..b {
        let spec = cell.scenario(seed);
        let started = std::time::Instant::now();
        match Simulator::new(&spec) {
            Ok(sim) => {
                let t = sim.truth();
                println!(
                    "seed {seed}: piles {} distractors {} draws {} covers {:?} ({:.1} s)",
                    spec.piles,
                    spec.distractors,
                    t.draws,
                    t.covers_laid,
                    started.elapsed().as_secs_f64()
                );
                covers.extend(t.covers_laid);
            }
            Err(e) => println!("seed {seed}: {e}"),
        }
    }
    covers.sort_unstable();
    println!("covers laid, sorted: {covers:?}");
}
