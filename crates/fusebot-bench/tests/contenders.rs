//! Every contender of the benchmark, the policies and the ground-truth oracle, in a closed-loop
//! episode on a small fixed scene.

use fusebot_bench::contender::{CONTENDER_NAMES, Contender};
use fusebot_core::policy::Perceiver;
use fusebot_core::vision::VisionSettings;
use fusebot_core::vision::grasp::{AnalyticParams, GraspEstimator};
use fusebot_sim::episode::EpisodeLog;
use fusebot_sim::{
    ArrangedItem, ItemShape, ScenarioSpec, SearchSettings, Simulator, run_episode_in,
};

/// The target (5 × 5 × 3 cm) under one flat box (12 × 7 × 2.5 cm) that overhangs it on every
/// side.
fn target_under_one_box(spec: &ScenarioSpec) -> Simulator {
    let item = |sides: [f64; 3], at: [f64; 3]| ArrangedItem {
        shape: ItemShape::Box {
            half_m: sides.map(|s| s / 2.0),
        },
        position_world: at,
        yaw_rad: 0.0,
        tagged: false,
    };
    Simulator::arranged(
        spec,
        &[
            item([0.05, 0.05, 0.03], [0.02, 0.01, 0.016]),
            item([0.12, 0.07, 0.025], [0.02, 0.01, 0.045]),
        ],
    )
    .unwrap()
}

#[test]
fn a_target_under_one_box_takes_every_contender_two_actions() {
    let spec = ScenarioSpec {
        tagged: 0,
        ..Default::default()
    };
    let perceiver = Perceiver::new(
        VisionSettings::default(),
        GraspEstimator::Analytic(AnalyticParams::default()),
    );
    assert!(CONTENDER_NAMES.contains(&"oracle"));
    for name in CONTENDER_NAMES {
        let mut c = Contender::by_name(name, 5).unwrap();
        assert_eq!(c.name(), name);
        let mut log = EpisodeLog::default();
        let sim = target_under_one_box(&spec);
        let r = run_episode_in(
            sim,
            &mut c,
            &perceiver,
            &SearchSettings::default(),
            &mut log,
        )
        .unwrap();
        log.finish(&r);
        assert!(r.success, "{name}: {r:?}\n{}", log.text());
        assert_eq!(r.actions, 2, "{name}: {}", log.text());
        assert!(r.time_s > r.scan_time_s);
        // Vision-only policies are not charged the square scan (paper Table II).
        let vision_only = matches!(name, "xray" | "largest-first" | "random");
        assert_eq!(r.scan_time_s == 0.0, vision_only, "{name}: {r:?}");
    }
    assert!(Contender::by_name("no-such-policy", 0).is_none());
}
