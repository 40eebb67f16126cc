//! Builds scenes for a few seeds and prints how long it took (a quick manual check).
use fusebot_sim::{ScenarioSpec, Simulator};
fn main() {
    for seed in 0..4 {
        for (piles, n) in [(1, 20), (3, 40)] {
            let spec = ScenarioSpec {
                seed,
                piles,
                distractors: n,
                ..Default::default()
            };
            let t = std::time::Instant::now();
            match Simulator::new(&spec) {
                Ok(sim) => {
                    let truth = sim.truth();
                    println!(
                        "seed {seed} piles {piles} n {n}: {:.0} ms, draws {}, steps {}, present {}",
                        t.elapsed().as_secs_f64() * 1e3,
                        truth.draws,
                        sim.settle_steps(),
                        truth.objects.iter().filter(|o| o.present).count()
                    );
                }
                Err(e) => println!(
                    "seed {seed} piles {piles}: {e} ({:.0} ms)",
                    t.elapsed().as_secs_f64() * 1e3
                ),
            }
        }
    }
}
