//! Draw statistics: for seeds 0..20 of a few scenarios, how many draws a hidden-target scene
//! took and how long building it took. `cargo run --release -p fusebot-sim --example probe`.
use fusebot_sim::{ScenarioSpec, Simulator};
fn main() {
    for (piles, n) in [(1, 20), (2, 20), (3, 25), (3, 40)] {
        let (mut draws, mut ms, mut worst) = (Vec::new(), Vec::new(), 0);
        for seed in 0..20 {
            let spec = ScenarioSpec {
                seed,
                piles,
                distractors: n,
                ..Default::default()
            };
            let t = std::time::Instant::now();
            match Simulator::new(&spec) {
                Ok(sim) => {
                    draws.push(sim.truth().draws);
                    ms.push(t.elapsed().as_secs_f64() * 1e3);
                    worst = worst.max(sim.truth().draws);
                }
                Err(e) => println!("piles {piles} n {n} seed {seed}: {e}"),
            }
        }
        draws.sort();
        ms.sort_by(f64::total_cmp);
        println!(
            "piles {piles} distractors {n}: {} of 20 built; draws median {} max {worst}; build median {:.0} ms, max {:.0} ms",
            draws.len(),
            draws[draws.len() / 2],
            ms[ms.len() / 2],
            ms[ms.len() - 1]
        );
    }
}
