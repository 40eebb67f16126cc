//! Decision speed: one decision of `lookahead` and of `fusebot` on a 640×480 frame of fourteen
//! boxes, with the belief's occupancy distribution over a 0.8 × 0.6 × 0.3 m workspace at
//! 2.5 cm already computed (it is shared by every decision on the same belief), on one
//! thread. Run: `cargo bench -p fusebot-core --bench policy`. Issue 15's budget for
//! `lookahead` is 50 ms per decision on one core at 2.5 cm.

use fusebot_core::catalog::{BoxDims, Catalog};
use fusebot_core::example::{assorted_boxes, camera_above, render_boxes};
use fusebot_core::geometry::Intrinsics;
use fusebot_core::grid::GridSpec;
use fusebot_core::io::TargetSpec;
use fusebot_core::observation::Observation;
use fusebot_core::policy::{Belief, FuseBot, Lookahead, Perceiver, Perception, Policy, Step};
use fusebot_core::vision::VisionSettings;
use fusebot_core::vision::grasp::{AnalyticParams, GraspEstimator};

fn main() {
    // One core: rayon's global pool (used by anything parallel a decision calls) has one thread.
    rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build_global()
        .expect("rayon's global pool");
    divan::main();
}

/// The fourteen boxes of `assorted_boxes` seen from 0.7 m; the belief integrates the frame, and
/// the frame's perception uses the analytic grasp maps.
fn setup() -> (Observation, Belief, Perception) {
    let obs = render_boxes(
        &Intrinsics::d415_default(),
        &camera_above([0.0, 0.0, 0.7]),
        &assorted_boxes(),
    );
    let spec = GridSpec::from_bounds([-0.4, -0.3, 0.0], [0.4, 0.3, 0.3], 0.025).unwrap();
    let target = TargetSpec {
        dims: BoxDims::new([0.06, 0.05, 0.03]).unwrap(),
        epc: None,
    };
    let mut belief = Belief::new(spec, 2.0, Catalog::new(), target);
    belief.integrate(&obs);
    belief.distribution().expect("distribution");
    let perceiver = Perceiver::new(
        VisionSettings::default(),
        GraspEstimator::Analytic(AnalyticParams::default()),
    );
    let perception = perceiver.perceive(&obs, &belief).expect("perception");
    (obs, belief, perception)
}

fn decide(policy: &mut dyn Policy, (obs, belief, perception): &(Observation, Belief, Perception)) {
    let step = Step {
        belief,
        observation: obs,
        perception,
    };
    divan::black_box(policy.decide(&step).expect("decision"));
}

#[divan::bench]
fn lookahead_decision_one_thread(b: divan::Bencher) {
    let (mut p, s) = (Lookahead::default(), setup());
    b.bench_local(|| decide(&mut p, &s));
}

#[divan::bench]
fn fusebot_decision_one_thread(b: divan::Bencher) {
    let (mut p, s) = (FuseBot::default(), setup());
    b.bench_local(|| decide(&mut p, &s));
}
