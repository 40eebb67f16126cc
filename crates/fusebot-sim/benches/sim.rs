//! Simulator benchmarks: settling a 40-item scene, rendering a 640×480 frame, removal and
//! re-settling, and the simulator's share of one episode. Results: docs/performance.md.

use divan::Bencher;
use fusebot_core::CameraPose;
use fusebot_core::vision::grasp::Grasp;
use fusebot_sim::{ScenarioSpec, Simulator, TopDownGrasp};
use nalgebra::{Point3, Vector3};

fn main() {
    divan::main();
}

fn spec40(seed: u64) -> ScenarioSpec {
    ScenarioSpec {
        seed,
        piles: 3,
        distractors: 40,
        tagged: 5,
        fully_occluded: false,
        ..Default::default()
    }
}

/// One draw: drop 41 items into 3 piles and step until all sleep.
#[divan::bench(sample_count = 10)]
fn settle_41_items(b: Bencher) {
    let mut seed = 0;
    b.bench_local(|| {
        seed += 1;
        Simulator::new(&spec40(seed)).unwrap()
    });
}

/// Noise-free rasterization of depth, ids and shading (41 items, 640×480).
#[divan::bench(sample_count = 50)]
fn raster_640x480_41_items(b: Bencher) {
    let sim = Simulator::new(&spec40(1)).unwrap();
    let pose = CameraPose::looking_down(Vector3::new(0.1, 0.1, 0.65));
    b.bench_local(|| sim.instances(&pose));
}

/// A full frame: rasterization plus the sensor model (noise, dropouts, colour).
#[divan::bench(sample_count = 50)]
fn frame_640x480_41_items(b: Bencher) {
    let mut sim = Simulator::new(&spec40(1)).unwrap();
    let pose = CameraPose::looking_down(Vector3::new(0.1, 0.1, 0.65));
    b.bench_local(|| sim.capture(&pose));
}

/// Removing the top item and re-settling the pile.
#[divan::bench(sample_count = 20)]
fn remove_and_resettle(b: Bencher) {
    b.with_inputs(|| Simulator::new(&spec40(2)).unwrap())
        .bench_local_values(|mut sim| {
            let pose = CameraPose::looking_down(Vector3::new(0.0, 0.0, 0.65));
            let ids = sim.instances(&pose);
            let top = ids.iter().copied().find(|&i| i != 0).unwrap();
            sim.remove_object(top).unwrap();
            sim
        });
}

/// The simulator's part of an episode: draw a hidden-target scene (default scenario), one
/// square scan (8 frames + RFID), then 15 grasps each followed by a new frame.
#[divan::bench(sample_count = 10)]
fn episode_overhead(b: Bencher) {
    let mut seed = 0;
    b.bench_local(|| {
        seed += 1;
        let mut sim = Simulator::new(&ScenarioSpec {
            seed,
            ..Default::default()
        })
        .unwrap();
        let scan = sim.square_scan().unwrap();
        let mut obs = scan.observations[0].clone();
        for k in 0..15 {
            let (u, v) = (200 + 17 * k, 150 + 11 * k);
            let pixel = Grasp {
                u,
                v,
                quality: 1.0,
                angle: 0.3 * k as f32,
                width: 0.0,
            };
            let g = pixel.lift(&obs, 0.085, 0.03).unwrap_or(TopDownGrasp::new(
                Point3::new(0.0, 0.0, 0.1),
                0.0,
                0.085,
                0.03,
            ));
            sim.execute(&g).unwrap();
            obs = sim.observe(&CameraPose::looking_down(Vector3::new(0.0, 0.0, 0.65)));
        }
        sim.elapsed_s()
    });
}
