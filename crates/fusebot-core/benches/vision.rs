//! Perception speed: depth segmentation of a 640×480 frame, GG-CNN on one 300×300 window (on
//! one thread and on all), GG-CNN fully convolutional over a whole 640×480 and 1280×720 frame
//! (the network alone, on one thread: what `scripts/bench-vs-onnxruntime.sh` sets beside
//! onnxruntime), whole-frame grasp maps. Run: `cargo bench -p fusebot-core --bench vision`.
//! Results go to `docs/performance.md` with the date and machine.

use fusebot_core::example::{assorted_boxes, camera_above, render_boxes};
use fusebot_core::geometry::Intrinsics;
use fusebot_core::observation::Observation;
use fusebot_core::vision::first_weights;
use fusebot_core::vision::ggcnn::{GgCnn, SIDE_MULTIPLE, WINDOW};
use fusebot_core::vision::ggcnn_region::ggcnn_grasp_maps_full;
use fusebot_core::vision::grasp::{
    AnalyticParams, analytic_grasp_maps, ggcnn_grasp_maps, inpaint, normalize_window,
};
use fusebot_core::vision::{DepthSegmenter, Segmenter};
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

fn main() {
    divan::main();
}

/// Twelve boxes of assorted sizes and heights, some touching, seen from 0.7 m.
fn frame() -> &'static Observation {
    static FRAME: OnceLock<Observation> = OnceLock::new();
    FRAME.get_or_init(|| {
        render_boxes(
            &Intrinsics::d415_default(),
            &camera_above([0.0, 0.0, 0.7]),
            &assorted_boxes(),
        )
    })
}

fn network() -> Option<&'static GgCnn> {
    static NET: OnceLock<Option<GgCnn>> = OnceLock::new();
    NET.get_or_init(|| {
        // `$FUSEBOT_MODELS`, else `shared/models` beside the repository.
        let env = std::env::var_os("FUSEBOT_MODELS").map(PathBuf::from);
        let beside = Path::new(env!("CARGO_MANIFEST_DIR")).ancestors();
        let w = first_weights(
            env.into_iter()
                .chain(beside.map(|a| a.join("shared/models"))),
        );
        if w.is_none() {
            eprintln!("SKIPPED: GG-CNN weights not found; GG-CNN benches do nothing");
        }
        w.map(|w| GgCnn::load(&w).expect("weights"))
    })
    .as_ref()
}

fn one_thread() -> &'static rayon::ThreadPool {
    static POOL: OnceLock<rayon::ThreadPool> = OnceLock::new();
    POOL.get_or_init(|| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(1)
            .build()
            .unwrap()
    })
}

#[divan::bench]
fn segment_640x480_one_thread(b: divan::Bencher) {
    let obs = frame();
    let seg = DepthSegmenter::default();
    let masks = seg.segment(obs).unwrap();
    assert_eq!(masks.count(), 14, "areas {:?}", masks.areas());
    b.bench(|| one_thread().install(|| seg.segment(divan::black_box(obs)).unwrap()));
}

#[divan::bench]
fn segment_640x480_all_threads(b: divan::Bencher) {
    let obs = frame();
    let seg = DepthSegmenter::default();
    b.bench(|| seg.segment(divan::black_box(obs)).unwrap());
}

#[divan::bench]
fn ggcnn_window_one_thread(b: divan::Bencher) {
    let Some(net) = network() else { return };
    let x = normalize_window(&inpaint(&frame().depth), 170, 90);
    assert_eq!(x.len(), WINDOW * WINDOW);
    b.bench(|| one_thread().install(|| net.forward(divan::black_box(&x)).unwrap()));
}

#[divan::bench]
fn ggcnn_window_all_threads(b: divan::Bencher) {
    let Some(net) = network() else { return };
    let x = normalize_window(&inpaint(&frame().depth), 170, 90);
    b.bench(|| net.forward(divan::black_box(&x)).unwrap());
}

/// The network alone over a whole `size` frame, fully convolutionally: the sides rounded up to
/// the 12-px grid as the pass does (640 → 648, 1280 → 1284), the input the example frame's
/// normalized depth repeated (the cost does not depend on the values).
#[divan::bench(args = ["640x480", "1280x720"], sample_count = 10)]
fn ggcnn_full_frame_one_thread(b: divan::Bencher, size: &str) {
    let Some(net) = network() else { return };
    let (w, h): (usize, usize) = match size {
        "640x480" => (640, 480),
        _ => (1280, 720),
    };
    let (w, h) = (
        w.div_ceil(SIDE_MULTIPLE) * SIDE_MULTIPLE,
        h.div_ceil(SIDE_MULTIPLE) * SIDE_MULTIPLE,
    );
    let x = normalize_window(&inpaint(&frame().depth), 170, 90);
    let input: Vec<f32> = (0..w * h)
        .map(|i| x[(i / w % WINDOW) * WINDOW + i % w % WINDOW])
        .collect();
    b.bench(|| one_thread().install(|| net.forward_image(divan::black_box(&input), w, h).unwrap()));
}

#[divan::bench(sample_count = 10)]
fn ggcnn_grasp_maps_full_640x480_all_threads(b: divan::Bencher) {
    let Some(net) = network() else { return };
    let obs = frame();
    b.bench(|| ggcnn_grasp_maps_full(net, divan::black_box(&obs.depth)).unwrap());
}

#[divan::bench(sample_count = 10)]
fn ggcnn_grasp_maps_640x480_all_threads(b: divan::Bencher) {
    let Some(net) = network() else { return };
    let obs = frame();
    b.bench(|| ggcnn_grasp_maps(net, divan::black_box(&obs.depth)).unwrap());
}

#[divan::bench(sample_count = 10)]
fn analytic_grasp_maps_640x480_all_threads(b: divan::Bencher) {
    let obs = frame();
    let p = AnalyticParams::default();
    b.bench(|| analytic_grasp_maps(divan::black_box(obs), &p));
}

#[divan::bench(sample_count = 10)]
fn analytic_grasp_maps_640x480_one_thread(b: divan::Bencher) {
    let obs = frame();
    let p = AnalyticParams::default();
    b.bench(|| one_thread().install(|| analytic_grasp_maps(divan::black_box(obs), &p)));
}
