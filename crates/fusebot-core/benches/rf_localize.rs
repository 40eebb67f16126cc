//! Time per tag of the two localizers on the accuracy protocol's geometry: 50 stops on a
//! 0.4 m square at z = 0.35 m over a 1 m × 1 m × 0.2 m workspace, default reader noise.
//! Run with `cargo bench -p fusebot-core --bench rf_localize`.

use divan::Bencher;
use fusebot_core::catalog::Epc;
use fusebot_core::grid::GridSpec;
use fusebot_core::rf::RfidRead;
use fusebot_core::rf::accuracy::square_scan;
use fusebot_core::rf::localize::{LocalizeParams, localize_tag};
use fusebot_core::rf::model::ReaderModel;
use nalgebra::Point3;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn main() {
    divan::main();
}

fn workspace() -> GridSpec {
    GridSpec::from_bounds([-0.5, -0.5, 0.0], [0.5, 0.5, 0.2], 0.025).unwrap()
}

/// Reads of 16 random tags, so that one iteration localizes one tag (cycled).
fn tag_reads(phase: bool) -> Vec<Vec<RfidRead>> {
    let model = ReaderModel::default();
    let stops = square_scan([0.0, 0.0], 0.4, 0.35, 50);
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    (0..16)
        .map(|i| {
            let tag = Point3::new(
                rng.random_range(-0.5..0.5),
                rng.random_range(-0.5..0.5),
                rng.random_range(0.0..0.2),
            );
            let epc = Epc(format!("T{i}"));
            if phase {
                let offsets = model.draw_phase_offsets(&mut rng);
                model.phase_reads(&epc, &tag, &stops, 8, &offsets, 0.1, &mut rng)
            } else {
                model.range_reads(&epc, &tag, &stops, 0.1, &mut rng)
            }
        })
        .collect()
}

fn run(bencher: Bencher, phase: bool) {
    let tags = tag_reads(phase);
    let ws = workspace();
    let params = LocalizeParams::default();
    let mut i = 0;
    bencher.bench_local(|| {
        i = (i + 1) % tags.len();
        divan::black_box(localize_tag(divan::black_box(&tags[i]), &ws, &params)).is_ok()
    });
}

/// One tag from 50 range reads.
#[divan::bench]
fn range_per_tag(bencher: Bencher) {
    run(bencher, false);
}

/// One tag from 400 phase reads (8 channels per stop).
#[divan::bench(sample_count = 30)]
fn phase_per_tag(bencher: Bencher) {
    run(bencher, true);
}
