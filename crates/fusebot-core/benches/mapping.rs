//! Mapping benchmarks: integrating one 640×480 frame into a 1 m × 1 m × 0.5 m workspace (and, for
//! comparison, the same frame by per-ray traversal), and the occupancy distribution of a 10-tag
//! scene, at 2.5 cm and 1 cm, on one thread and on all.
//!
//! `cargo bench -p fusebot-core --bench mapping`

use divan::Bencher;
use fusebot_core::example::{BoxScene, SceneBox};
use fusebot_core::io::TargetSpec;
use fusebot_core::map::VisibilityMap;
use fusebot_core::occupancy::compute_distribution;
use fusebot_core::{
    BoxDims, CameraPose, Catalog, CatalogItem, Epc, GridSpec, Intrinsics, Observation, TagEstimate,
};
use nalgebra::{Point3, Vector3};

fn main() {
    divan::main();
}

/// Two piles of boxes seen from 0.7 m by a D415-like 640×480 camera.
fn frame() -> Observation {
    let mut boxes = Vec::new();
    let mut s = 12345u64;
    let mut rnd = || {
        s = s
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (s >> 11) as f64 / (1u64 << 53) as f64
    };
    for pile in [(-0.15, -0.05), (0.2, 0.1)] {
        for level in 0..4 {
            for _ in 0..5 {
                let (cx, cy) = (pile.0 + 0.16 * (rnd() - 0.5), pile.1 + 0.16 * (rnd() - 0.5));
                let (hx, hy, hz) = (
                    0.02 + 0.06 * rnd(),
                    0.02 + 0.06 * rnd(),
                    0.015 + 0.03 * rnd(),
                );
                let z0 = level as f64 * 0.05;
                let mut b = SceneBox::from_corners(
                    [cx - hx, cy - hy, z0],
                    [cx + hx, cy + hy, z0 + 2.0 * hz],
                    [150, 150, 150],
                );
                b.yaw = rnd() * 3.0;
                boxes.push(b);
            }
        }
    }
    let scene = BoxScene {
        boxes,
        target: None,
    };
    scene.render(
        &Intrinsics::d415_default(),
        &CameraPose::looking_down(Vector3::new(0.0, 0.0, 0.7)),
    )
}

fn workspace(resolution: f64) -> GridSpec {
    GridSpec::from_bounds([-0.5, -0.5, 0.0], [0.5, 0.5, 0.5], resolution).unwrap()
}

fn single_thread() -> rayon::ThreadPool {
    rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap()
}

#[divan::bench(args = [0.025, 0.01])]
fn integrate_frame_1_thread(bencher: Bencher, resolution: f64) {
    let obs = frame();
    let pool = single_thread();
    bencher
        .with_inputs(|| VisibilityMap::new(workspace(resolution)))
        .bench_local_values(|mut map| pool.install(|| map.integrate(&obs, 2.0)));
}

/// The per-ray reference (OctoMap's algorithm) on the same frame, for comparison.
#[divan::bench(args = [0.025, 0.01])]
fn integrate_frame_by_rays_1_thread(bencher: Bencher, resolution: f64) {
    let obs = frame();
    let pool = single_thread();
    bencher
        .with_inputs(|| VisibilityMap::new(workspace(resolution)))
        .bench_local_values(|mut map| pool.install(|| map.integrate_by_rays(&obs, 2.0)));
}

#[divan::bench(args = [0.025, 0.01])]
fn integrate_frame_all_threads(bencher: Bencher, resolution: f64) {
    let obs = frame();
    bencher
        .with_inputs(|| VisibilityMap::new(workspace(resolution)))
        .bench_local_values(|mut map| map.integrate(&obs, 2.0));
}

/// The map after the frame, ten tagged items and a 12 × 8 × 5 cm target.
fn distribution_inputs(resolution: f64) -> (VisibilityMap, Vec<TagEstimate>, Catalog, TargetSpec) {
    let mut map = VisibilityMap::new(workspace(resolution));
    map.integrate(&frame(), 2.0);
    let mut catalog = Catalog::new();
    let mut tags = Vec::new();
    for i in 0..10 {
        let epc = Epc(format!("E{i:03}"));
        let f = i as f64 / 10.0;
        let dims = BoxDims::new([0.05 + 0.15 * f, 0.04 + 0.05 * f, 0.03 + 0.02 * f]).unwrap();
        catalog.insert(CatalogItem {
            epc: epc.clone(),
            dims,
            name: None,
        });
        let pos = Point3::new(-0.3 + 0.6 * f, 0.25 * (6.0 * f).sin(), 0.02 + 0.1 * f);
        tags.push(TagEstimate {
            epc,
            position: pos,
            covariance: None,
        });
    }
    let target = TargetSpec {
        dims: BoxDims::new([0.12, 0.08, 0.05]).unwrap(),
        epc: None,
    };
    (map, tags, catalog, target)
}

#[divan::bench(args = [0.025, 0.01])]
fn distribution_10_tags_1_thread(bencher: Bencher, resolution: f64) {
    let (map, tags, catalog, target) = distribution_inputs(resolution);
    let pool = single_thread();
    bencher.bench_local(|| {
        pool.install(|| compute_distribution(&map.uncertainty(), &tags, &catalog, &target).unwrap())
    });
}

#[divan::bench(args = [0.025, 0.01])]
fn distribution_10_tags_all_threads(bencher: Bencher, resolution: f64) {
    let (map, tags, catalog, target) = distribution_inputs(resolution);
    bencher.bench_local(|| {
        compute_distribution(&map.uncertainty(), &tags, &catalog, &target).unwrap()
    });
}

/// The two convolutions on the bench map's `C` with the 12 × 8 × 5 cm target kernel, and with a
/// 30 × 20 × 10 cm one: the data behind the direct/FFT switch in `occupancy::convolution`.
#[divan::bench(args = [(0.025, 0.12), (0.025, 0.3), (0.01, 0.12), (0.01, 0.3)])]
fn convolution_direct_1_thread(bencher: Bencher, (resolution, longest): (f64, f64)) {
    let (map, _, _, _) = distribution_inputs(resolution);
    let c = map.uncertainty();
    let k = fusebot_core::occupancy::target_kernel(
        &BoxDims::new([longest, 0.08, 0.05]).unwrap(),
        resolution,
    )
    .expect("a bench-sized kernel");
    let pool = single_thread();
    bencher.bench_local(|| {
        pool.install(|| fusebot_core::occupancy::convolution::convolve_direct(&c, &k))
    });
}

#[divan::bench(args = [(0.025, 0.12), (0.025, 0.3), (0.01, 0.12), (0.01, 0.3)])]
fn convolution_fft_1_thread(bencher: Bencher, (resolution, longest): (f64, f64)) {
    let (map, _, _, _) = distribution_inputs(resolution);
    let c = map.uncertainty();
    let k = fusebot_core::occupancy::target_kernel(
        &BoxDims::new([longest, 0.08, 0.05]).unwrap(),
        resolution,
    )
    .expect("a bench-sized kernel");
    let pool = single_thread();
    bencher.bench_local(|| {
        pool.install(|| fusebot_core::occupancy::convolution::convolve_fft(&c, &k))
    });
}
