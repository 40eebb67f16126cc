//! Closed-loop episodes on small fixed scenes: the stopping rules, determinism, and the looks
//! a policy asks for. (What every contender, the oracle among them, does on them is
//! `fusebot-bench`'s `tests/contenders.rs`.)

use fusebot_core::policy::{FuseBot, Perceiver, Policy};
use fusebot_core::vision::VisionSettings;
use fusebot_core::vision::grasp::{AnalyticParams, GraspEstimator};
use fusebot_sim::episode::EpisodeLog;
use fusebot_sim::{
    ArrangedItem, EpisodeFailure, EpisodeRules, ItemShape, ScenarioSpec, SearchSettings, Simulator,
    run_episode, run_episode_in,
};

fn perceiver() -> Perceiver {
    Perceiver::new(
        VisionSettings::default(),
        GraspEstimator::Analytic(AnalyticParams::default()),
    )
}

fn item(sides: [f64; 3], at: [f64; 3], tagged: bool) -> ArrangedItem {
    ArrangedItem {
        shape: ItemShape::Box {
            half_m: sides.map(|s| s / 2.0),
        },
        position_world: at,
        yaw_rad: 0.0,
        tagged,
    }
}

/// The target (5 × 5 × 3 cm) under one flat box that overhangs it on every side.
fn target_under_one_box(spec: &ScenarioSpec) -> Simulator {
    Simulator::arranged(
        spec,
        &[
            item([0.05, 0.05, 0.03], [0.02, 0.01, 0.016], false),
            item([0.12, 0.07, 0.025], [0.02, 0.01, 0.045], false),
        ],
    )
    .unwrap()
}

fn episode(
    sim: Simulator,
    policy: &str,
    rules: &EpisodeRules,
) -> (fusebot_sim::EpisodeResult, EpisodeLog) {
    let mut c = fusebot_core::policy::by_name(policy, 5).unwrap();
    let mut log = EpisodeLog::default();
    let settings = SearchSettings {
        rules: *rules,
        ..Default::default()
    };
    let r = run_episode_in(sim, &mut c, &perceiver(), &settings, &mut log).unwrap();
    log.finish(&r);
    (r, log)
}

#[test]
fn fusebot_digs_in_the_untagged_pile_first() {
    let spec = ScenarioSpec::default();
    // Pile A (x < 0): two tagged boxes side by side, nothing under them. Pile B (x > 0): the
    // target under an untagged box of the same size.
    let sim = Simulator::arranged(
        &spec,
        &[
            item([0.05, 0.05, 0.03], [0.15, 0.0, 0.016], false),
            item([0.12, 0.07, 0.04], [0.15, 0.0, 0.05], false),
            item([0.12, 0.07, 0.04], [-0.15, 0.0, 0.021], true),
            item([0.12, 0.07, 0.04], [-0.15, 0.0, 0.062], true),
        ],
    )
    .unwrap();
    // Both boxes are equally graspable; the analytic model rates them near τ = 0.8, one just
    // above and one just below, so τ is lowered here to test the scores alone (the τ rule has
    // its own tests in fusebot-core).
    let mut c: Box<dyn Policy> = Box::new(FuseBot {
        tau: 0.5,
        ..FuseBot::default()
    });
    let mut log = EpisodeLog::default();
    let r = run_episode_in(
        sim,
        &mut c,
        &perceiver(),
        &SearchSettings::default(),
        &mut log,
    )
    .unwrap();
    let first = log
        .lines
        .iter()
        .map(|l| serde_json::from_str::<serde_json::Value>(l).unwrap())
        .find(|v| v["type"] == "step")
        .unwrap();
    let x = first["grasp"]["position"][0].as_f64().unwrap();
    assert!(x > 0.0, "first grasp at x = {x}: {}", log.text());
    assert!(r.n_localized >= 1, "{r:?}");
}

#[test]
fn five_empty_grasps_in_a_row_end_the_episode() {
    let spec = ScenarioSpec {
        tagged: 0,
        ..Default::default()
    };
    // The cover is wider than the gripper in every direction: every grasp lifts nothing.
    let sim = Simulator::arranged(
        &spec,
        &[
            item([0.05, 0.05, 0.03], [0.0, 0.0, 0.016], false),
            item([0.13, 0.13, 0.025], [0.0, 0.0, 0.045], false),
        ],
    )
    .unwrap();
    let (r, log) = episode(sim, "fusebot", &EpisodeRules::default());
    assert_eq!(
        r.failure,
        Some(EpisodeFailure::EmptyGrasps),
        "{}",
        log.text()
    );
    assert_eq!(r.actions, 5);
    assert!(!r.success);
}

#[test]
fn the_action_cap_ends_the_episode() {
    let spec = ScenarioSpec {
        tagged: 0,
        ..Default::default()
    };
    let rules = EpisodeRules {
        max_actions: 1,
        ..Default::default()
    };
    let (r, _) = episode(target_under_one_box(&spec), "largest-first", &rules);
    assert_eq!(r.failure, Some(EpisodeFailure::MaxActions));
    assert_eq!(r.actions, 1);
}

/// The log without its wall-clock parts.
fn replayable(log: &EpisodeLog) -> Vec<serde_json::Value> {
    log.lines
        .iter()
        .map(|l| {
            let mut v: serde_json::Value = serde_json::from_str(l).unwrap();
            if let Some(o) = v.as_object_mut() {
                o.remove("timings");
                o.remove("compute_s");
            }
            v
        })
        .collect()
}

#[test]
fn the_same_seed_gives_the_same_episode() {
    let spec = ScenarioSpec {
        seed: 12,
        piles: 1,
        distractors: 12,
        tagged: 2,
        ..Default::default()
    };
    let run = |policy: &str| {
        let mut c = fusebot_core::policy::by_name(policy, spec.seed).unwrap();
        let mut log = EpisodeLog::default();
        let rules = EpisodeRules {
            max_actions: 3,
            ..Default::default()
        };
        let settings = SearchSettings {
            rules,
            ..Default::default()
        };
        let r = run_episode(&spec, &mut c, &perceiver(), &settings, &mut log).unwrap();
        log.finish(&r);
        replayable(&log)
    };
    for policy in ["fusebot", "random"] {
        let a = run(policy);
        assert!(a.len() >= 3, "{a:?}");
        assert_eq!(a, run(policy), "{policy}");
    }
}

#[test]
fn a_copied_scene_runs_the_same_episode() {
    // The benchmark copies a built scene for each policy that runs on it.
    let spec = ScenarioSpec {
        seed: 21,
        piles: 1,
        distractors: 12,
        tagged: 2,
        ..Default::default()
    };
    let rules = EpisodeRules {
        max_actions: 3,
        ..Default::default()
    };
    let built = Simulator::new(&spec).unwrap();
    let (a, log_a) = episode(built.clone(), "fusebot", &rules);
    let (b, log_b) = episode(Simulator::new(&spec).unwrap(), "fusebot", &rules);
    assert!(a.actions >= 2, "{a:?}");
    assert_eq!(replayable(&log_a), replayable(&log_b));
    let same = |r: &fusebot_sim::EpisodeResult| (r.success, r.actions, r.time_s, r.failure);
    assert_eq!(same(&a), same(&b));
}

#[test]
fn a_copy_of_a_scanned_scene_runs_the_same_episode() {
    // The benchmark shares a scene after its scan; a tag moved by the scan (the `moved_tags`
    // fault re-settles the pile) must be where a fresh scan would leave it.
    let spec = ScenarioSpec {
        seed: 22,
        piles: 1,
        distractors: 12,
        tagged: 3,
        faults: fusebot_sim::FaultSpec {
            moved_tags: 1.0,
            ..Default::default()
        },
        ..Default::default()
    };
    let rules = EpisodeRules {
        max_actions: 3,
        ..Default::default()
    };
    let scanned = Simulator::new(&spec).unwrap().scanned().unwrap();
    let (a, log_a) = episode(scanned.clone(), "fusebot", &rules);
    let (b, log_b) = episode(Simulator::new(&spec).unwrap(), "fusebot", &rules);
    assert!(a.actions >= 2, "{a:?}");
    assert_eq!(replayable(&log_a), replayable(&log_b));
    let same = |r: &fusebot_sim::EpisodeResult| (r.success, r.actions, r.time_s, r.failure);
    assert_eq!(same(&a), same(&b));
    // The kept scan is returned once; the next scan is a new one.
    let mut s = scanned;
    let first = s.square_scan().unwrap();
    let fresh = Simulator::new(&spec).unwrap().square_scan().unwrap();
    assert_eq!(first.reads, fresh.reads);
    let depths = |s: &fusebot_sim::ScanResult| -> Vec<Vec<f32>> {
        s.observations
            .iter()
            .map(|o| o.depth.as_slice().to_vec())
            .collect()
    };
    assert_eq!(depths(&first), depths(&fresh));
    let again = s.square_scan().unwrap();
    assert_ne!(again.reads, first.reads);
}

/// Largest-first with the camera moved over (−0.3, −0.3), away from the target; whether it
/// asks to look for the target from the overview too is the test's switch.
struct LooksAway {
    look_from_home: bool,
}

impl Policy for LooksAway {
    fn name(&self) -> &'static str {
        "looks-away"
    }

    fn view(
        &mut self,
        _belief: &fusebot_core::policy::Belief,
        home: &fusebot_core::CameraPose,
        _intrinsics: &fusebot_core::Intrinsics,
    ) -> Result<fusebot_core::CameraPose, fusebot_core::policy::PolicyError> {
        Ok(fusebot_core::CameraPose::looking_down(
            nalgebra::Vector3::new(-0.3, -0.3, home.centre_world().z),
        ))
    }

    fn decide(
        &mut self,
        step: &fusebot_core::policy::Step<'_>,
    ) -> Result<fusebot_core::policy::Decision, fusebot_core::policy::PolicyError> {
        fusebot_core::policy::LargestFirst.decide(step)
    }

    fn looks_from_home_for_target(&self) -> bool {
        self.look_from_home
    }
}

/// One [`LooksAway`] episode: its result, its step records and its log.
fn looks_away(
    sim: Simulator,
    look_from_home: bool,
) -> (
    fusebot_sim::EpisodeResult,
    Vec<serde_json::Value>,
    EpisodeLog,
) {
    let mut c: Box<dyn Policy> = Box::new(LooksAway { look_from_home });
    let mut log = EpisodeLog::default();
    let r = run_episode_in(
        sim,
        &mut c,
        &perceiver(),
        &SearchSettings::default(),
        &mut log,
    )
    .unwrap();
    (r, steps(&log), log)
}

fn steps(log: &EpisodeLog) -> Vec<serde_json::Value> {
    log.lines
        .iter()
        .map(|l| serde_json::from_str::<serde_json::Value>(l).unwrap())
        .filter(|v| v["type"] == "step")
        .collect()
}

#[test]
fn a_policy_that_looks_from_home_for_the_target_acts_on_the_overview_that_shows_it() {
    let spec = ScenarioSpec {
        tagged: 0,
        ..Default::default()
    };
    // The target lies in the open at (0.3, 0.15), outside the moved view; a box lies under the
    // moved view.
    let scene = || {
        Simulator::arranged(
            &spec,
            &[
                item([0.05, 0.05, 0.03], [0.3, 0.15, 0.016], false),
                item([0.12, 0.07, 0.04], [-0.3, -0.3, 0.021], false),
            ],
        )
        .unwrap()
    };
    let (r, steps_look, log) = looks_away(scene(), true);
    let first = &steps_look[0];
    assert_eq!(first["target_in_sight"], true, "{}", log.text());
    assert_eq!(first["looks"], 2, "{}", log.text());
    assert_eq!(first["view"]["translation"][0].as_f64(), Some(0.0));
    assert_eq!(first["lifted"], "target", "{}", log.text());
    assert!(r.success && r.actions == 1, "{r:?}");
    let (_, steps_one_view, log) = looks_away(scene(), false);
    let first = &steps_one_view[0];
    assert_eq!(first["target_in_sight"], false, "{}", log.text());
    assert_eq!(first["looks"], 1, "{}", log.text());
    assert_eq!(first["view"]["translation"][0].as_f64(), Some(-0.3));
    assert_eq!(first["lifted"], "distractor", "{}", log.text());
}

#[test]
fn when_the_overview_does_not_show_the_target_the_moved_view_is_acted_on() {
    let spec = ScenarioSpec {
        tagged: 0,
        ..Default::default()
    };
    // The target hidden under a flat box near the centre (no view sees it); another box under
    // the moved view.
    let sim = Simulator::arranged(
        &spec,
        &[
            item([0.05, 0.05, 0.03], [0.02, 0.01, 0.016], false),
            item([0.12, 0.07, 0.025], [0.02, 0.01, 0.045], false),
            item([0.12, 0.07, 0.04], [-0.3, -0.3, 0.021], false),
        ],
    )
    .unwrap();
    let (_, steps, log) = looks_away(sim, true);
    let first = &steps[0];
    assert_eq!(first["target_in_sight"], false, "{}", log.text());
    assert_eq!(first["looks"], 2, "{}", log.text());
    assert_eq!(first["view"]["translation"][0].as_f64(), Some(-0.3));
    let x = first["grasp"]["position"][0].as_f64().unwrap();
    assert!(x < -0.2, "grasped at x = {x}: {}", log.text());
}
