//! One perceive-decide step of a search, as the main job runs it (issue 17): a scene of 3 piles
//! × 25 items from the simulator, its square scan already in the belief (frames and localized
//! tags), then one frame from the overview pose: integrate it, the occupancy distribution, the
//! depth segmentation, the analytic grasp maps on the masks, GG-CNN's maps on the masks (with
//! the weights of `shared/models`), the whole perception (the default run configuration: the
//! shipped grasp-success model, which reads no map quality, so the maps are skipped; the mask
//! grasps evaluated on first use), the perception with every mask's grasp evaluated, FuseBot's
//! decision, and the whole step. At 640×480 and 1280×720; the segmentation also at 2064×1544
//! (a PhoXi-class frame, the D415's field of view: issue 12 asks for under 1 s on one core).
//!
//! Run: `RAYON_NUM_THREADS=1 cargo bench -p fusebot-sim --bench step` (one thread), and without
//! the variable (all threads). Results: docs/performance.md.

use divan::Bencher;
use fusebot_core::Observation;
use fusebot_core::config::RunConfig;
use fusebot_core::grasp_success::GraspSuccessModel;
use fusebot_core::policy::{Belief, FuseBot, GraspScoring, Perceiver, Policy, Step};
use fusebot_core::rf::localize_all;
use fusebot_core::search::SearchSettings;
use fusebot_core::vision::grasp::{GraspEstimator, analytic_grasp_maps_on_masks};
use fusebot_core::vision::{DepthSegmenter, Segmenter};
use fusebot_sim::episode::home_pose;
use fusebot_sim::sensor::d4xx_intrinsics;
use fusebot_sim::{ScenarioSpec, Simulator};
use std::sync::Arc;

fn main() {
    divan::main();
}

const SIZES: [&str; 2] = ["640x480", "1280x720"];

/// The segmentation's sizes: [`SIZES`] and a PhoXi-class 2064×1544 (fx = fy scaled from the
/// D415's with the height, the same field of view). Only the segmentation runs at that size:
/// issue 12's goal (under 1 s on one core) is about it.
const SEGMENT_SIZES: [&str; 3] = ["640x480", "1280x720", "2064x1544"];

/// The model the main job scores grasps with.
const SHIPPED_MODEL: &str = include_str!("../../../models/grasp-success.json");

/// Everything a step starts from.
struct Fixture {
    /// The overview frame of the step.
    obs: Observation,
    /// The belief after the scan, before the step's frame.
    belief: Belief,
    /// The same belief with the step's frame integrated and its distribution computed.
    ready: Belief,
    perceiver: Perceiver,
}

fn build(size: &str) -> Fixture {
    let (w, h) = match size {
        "640x480" => (640, 480),
        "1280x720" => (1280, 720),
        "2064x1544" => (2064, 1544),
        _ => panic!("no fixture of size {size}"),
    };
    let spec = ScenarioSpec {
        seed: 3,
        piles: 3,
        distractors: 25,
        ..Default::default()
    };
    let config = RunConfig::default();
    let settings = SearchSettings::from_config(&config);
    let mut sim = Simulator::new(&spec)
        .and_then(|s| s.with_gripper(config.gripper.clone()))
        .expect("scene");
    sim.set_intrinsics(d4xx_intrinsics(w, h));
    let scan = sim.square_scan().expect("scan");
    let ws = sim
        .scan_config_at(settings.resolution_m)
        .expect("workspace");
    let mut belief = Belief::new(ws.workspace, ws.max_range, sim.catalog(), sim.target_spec())
        .with_rf_kernel(settings.rf_kernel)
        .with_target_kernel(settings.target_kernel);
    for o in &scan.observations {
        belief.integrate(o);
    }
    let tags = localize_all(&scan.reads, &ws.workspace, &settings.localize).estimates();
    belief.set_tags(tags);
    let obs = sim.observe(&home_pose(&spec));
    let mut ready = belief.clone();
    ready.integrate(&obs);
    ready.distribution().expect("distribution");
    let model = GraspSuccessModel::from_json_str(SHIPPED_MODEL).expect("shipped model");
    let perceiver = Perceiver::new(
        config.perception.vision(),
        GraspEstimator::Analytic(config.analytic_params()),
    )
    .with_scoring(GraspScoring::Calibrated(Arc::new(model)))
    .with_gripper(config.gripper.clone());
    Fixture {
        obs,
        belief,
        ready,
        perceiver,
    }
}

fn fixture(size: &str) -> &'static Fixture {
    // A belief caches its distribution in a cell that is not `Sync`: one fixture per thread
    // (divan runs the benches on one).
    thread_local! {
        static FIXTURES: std::cell::RefCell<Vec<(String, &'static Fixture)>> =
            const { std::cell::RefCell::new(Vec::new()) };
    }
    FIXTURES.with(|all| {
        if let Some((_, f)) = all.borrow().iter().find(|(s, _)| s == size) {
            return *f;
        }
        let f: &'static Fixture = Box::leak(Box::new(build(size)));
        all.borrow_mut().push((size.to_owned(), f));
        f
    })
}

/// The step itself: what `fusebot_core::search::run_search` does between the robot's frame
/// and its grasp.
fn step(f: &Fixture) -> fusebot_core::policy::Decision {
    let mut belief = f.belief.clone();
    belief.integrate(&f.obs);
    belief.distribution().expect("distribution");
    let perception = f
        .perceiver
        .perceive_for(&f.obs, &belief, false)
        .expect("perception");
    let s = Step {
        belief: &belief,
        observation: &f.obs,
        perception: &perception,
    };
    FuseBot::default().decide(&s).expect("decision")
}

#[divan::bench(args = SIZES, sample_count = 20)]
fn integrate_frame(b: Bencher, size: &str) {
    let f = fixture(size);
    b.with_inputs(|| f.belief.clone())
        .bench_local_values(|mut belief| belief.integrate(&f.obs));
}

#[divan::bench(args = SIZES, sample_count = 20)]
fn distribution(b: Bencher, size: &str) {
    let f = fixture(size);
    b.with_inputs(|| {
        let mut belief = f.belief.clone();
        belief.integrate(&f.obs);
        belief
    })
    .bench_local_refs(|belief| belief.distribution().is_ok());
}

/// The segmenter the perceiver runs: the default settings, inside the belief's workspace.
fn segmenter(f: &Fixture) -> DepthSegmenter {
    DepthSegmenter::new(RunConfig::default().perception.vision().segment)
        .with_workspace(*f.belief.workspace())
}

#[divan::bench(args = SEGMENT_SIZES, sample_count = 20)]
fn segment(b: Bencher, size: &str) {
    let f = fixture(size);
    let seg = segmenter(f);
    b.bench_local(|| seg.segment(&f.obs).expect("masks"));
}

#[divan::bench(args = SIZES, sample_count = 10)]
fn grasp_maps_on_masks(b: Bencher, size: &str) {
    let f = fixture(size);
    let masks = segmenter(f).segment(&f.obs).expect("masks");
    let params = RunConfig::default().analytic_params();
    b.bench_local(|| analytic_grasp_maps_on_masks(&f.obs, &params, &masks).unwrap());
}

/// GG-CNN's maps where the step's masks need them: one fully convolutional pass over their
/// rectangle (`vision::ggcnn_region`), what raw GG-CNN scoring computes in a step. Skipped
/// (loudly) without the weights in `shared/models` beside the repository or `$FUSEBOT_MODELS`.
#[divan::bench(args = SIZES, sample_count = 10)]
fn ggcnn_grasp_maps_on_masks(b: Bencher, size: &str) {
    let env = std::env::var_os("FUSEBOT_MODELS").map(std::path::PathBuf::from);
    let beside = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).ancestors();
    let places = env
        .into_iter()
        .chain(beside.map(|a| a.join("shared/models")));
    let Some(weights) = fusebot_core::vision::first_weights(places) else {
        eprintln!("SKIPPED: GG-CNN weights not found; ggcnn_grasp_maps_on_masks does nothing");
        return;
    };
    let estimator = GraspEstimator::ggcnn(&weights).expect("weights");
    let f = fixture(size);
    let masks = segmenter(f).segment(&f.obs).expect("masks");
    b.bench_local(|| estimator.grasp_maps_on_masks(&f.obs, &masks).unwrap());
}

#[divan::bench(args = SIZES, sample_count = 20)]
fn perceive(b: Bencher, size: &str) {
    let f = fixture(size);
    b.bench_local(|| f.perceiver.perceive_for(&f.obs, &f.ready, false).unwrap());
}

/// The perception with every mask's grasp and blockers evaluated, as the step log asks for
/// them after the decision (and as every step computed them before they were evaluated on
/// first use).
#[divan::bench(args = SIZES, sample_count = 20)]
fn perceive_every_mask(b: Bencher, size: &str) {
    let f = fixture(size);
    b.bench_local(|| {
        let p = f.perceiver.perceive_for(&f.obs, &f.ready, false).unwrap();
        p.evaluate_all();
        p
    });
}

#[divan::bench(args = SIZES, sample_count = 20)]
fn decide_fusebot(b: Bencher, size: &str) {
    let f = fixture(size);
    let perception = f.perceiver.perceive_for(&f.obs, &f.ready, false).unwrap();
    // A fresh copy each time: the mask grasps a decision reads are evaluated in it, on first
    // use, as in a search.
    b.with_inputs(|| perception.clone())
        .bench_local_refs(|perception| {
            let s = Step {
                belief: &f.ready,
                observation: &f.obs,
                perception,
            };
            FuseBot::default().decide(&s).unwrap()
        });
}

#[divan::bench(args = SIZES, sample_count = 20)]
fn whole_step(b: Bencher, size: &str) {
    let f = fixture(size);
    b.bench_local(|| step(f));
}
