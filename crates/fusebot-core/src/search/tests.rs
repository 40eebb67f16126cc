//! The search loop on a fake robot made of boxes (no simulator): the target grasped once seen,
//! the stopping rules, forgetting lifted tags, and robot errors.

use super::*;
use crate::catalog::{BoxDims, Catalog, CatalogItem, Epc};
use crate::config::EpisodeRules;
use crate::example::{BoxScene, SceneBox, camera_above};
use crate::geometry::Intrinsics;
use crate::grid::GridSpec;
use crate::io::TargetSpec;
use crate::policy::by_name;
use crate::rf::{Measurement, RfidRead};
use crate::top_down_grasp::TopDownGrasp;
use crate::vision::grasp::{AnalyticParams, GraspEstimator};
use crate::vision::{InstanceMasks, VisionSettings};
use nalgebra::Point3;

const BLUE: [u8; 3] = [40, 90, 200];
const RED: [u8; 3] = [220, 20, 20];

/// A robot over a table of boxes: frames rendered from any pose, a grasp lifts the box whose
/// footprint holds the grasp point, unless `grip` says it slips.
struct BoxRobot {
    scene: BoxScene,
    k: Intrinsics,
    clock_s: f64,
    /// Whether grasps ever lift anything.
    grip: bool,
    /// Fail with an error at this grasp (1-based).
    fail_at: Option<u32>,
    grasps: u32,
    /// The tags read in the scan: (EPC, position) of the tagged boxes.
    tags: Vec<(Epc, Point3<f64>)>,
}

#[derive(Debug, thiserror::Error)]
#[error("the arm stopped: {0}")]
struct ArmError(&'static str);

impl BoxRobot {
    fn new(boxes: Vec<SceneBox>, target: usize, grip: bool) -> Self {
        let tags = boxes
            .iter()
            .filter_map(|b| b.tag.as_ref().map(|(e, p)| (e.clone(), *p)))
            .collect();
        Self {
            scene: BoxScene {
                boxes,
                target: Some(target),
            },
            k: Intrinsics::pinhole(320, 240, 307.5, 307.5, 159.5, 119.5),
            clock_s: 0.0,
            grip,
            fail_at: None,
            grasps: 0,
            tags,
        }
    }
}

impl Robot for BoxRobot {
    type Error = ArmError;

    fn scan(&mut self) -> Result<RobotScan, ArmError> {
        self.clock_s += 10.0;
        let mut reads = Vec::new();
        for (epc, p) in &self.tags {
            for a in crate::example::square_scan([-0.25, 0.25], [-0.25, 0.25], 0.6, 3) {
                reads.push(RfidRead {
                    epc: epc.clone(),
                    antenna_world: a,
                    measurement: Measurement::Range {
                        range_m: (a - p).norm(),
                    },
                    rssi_dbm: None,
                    timestamp_s: None,
                });
            }
        }
        Ok(RobotScan {
            observations: vec![self.scene.render(&self.k, &camera_above([0.0, 0.0, 0.6]))],
            reads,
            frames_dropped: 0,
            tags: None,
        })
    }

    fn observe(&mut self, pose: &CameraPose) -> Result<Observation, ArmError> {
        self.clock_s += 1.0;
        Ok(self.scene.render(&self.k, pose))
    }

    fn execute(&mut self, grasp: &TopDownGrasp) -> Result<GraspReport, ArmError> {
        self.clock_s += 5.0;
        self.grasps += 1;
        if self.fail_at == Some(self.grasps) {
            return Err(ArmError("emergency stop"));
        }
        let p = grasp.centre_world;
        // The highest box whose footprint holds the grasp point.
        let hit = (0..self.scene.boxes.len())
            .filter(|&i| {
                let b = &self.scene.boxes[i];
                (p.x - b.centre.x).abs() <= b.half[0] + 0.005
                    && (p.y - b.centre.y).abs() <= b.half[1] + 0.005
            })
            .max_by(|&i, &j| {
                let top = |k: usize| self.scene.boxes[k].centre.z + self.scene.boxes[k].half[2];
                top(i).total_cmp(&top(j))
            });
        let (Some(i), true) = (hit, self.grip) else {
            return Ok(GraspReport {
                lifted: Lifted::Nothing,
                failure: Some("slipped".into()),
                tag: None,
                held: Some(true),
            });
        };
        let b = self.scene.boxes.remove(i);
        let lifted = if Some(i) == self.scene.target {
            self.scene.target = None;
            Lifted::Target
        } else {
            if let Some(t) = self.scene.target.as_mut()
                && *t > i
            {
                *t -= 1;
            }
            Lifted::Distractor
        };
        Ok(GraspReport {
            lifted,
            failure: None,
            tag: b.tag.map(|(e, _)| e),
            held: None,
        })
    }

    fn catalog(&self) -> Catalog {
        let mut c = Catalog::new();
        for (epc, _) in &self.tags {
            c.insert(CatalogItem {
                epc: epc.clone(),
                dims: BoxDims::new([0.07, 0.12, 0.06]).unwrap(),
                name: None,
            });
        }
        c
    }

    fn target(&self) -> TargetSpec {
        TargetSpec {
            dims: BoxDims::new([0.06, 0.06, 0.04]).unwrap(),
            epc: None,
        }
    }

    fn workspace(&self, resolution_m: f64) -> Result<Workspace, ArmError> {
        Ok(Workspace {
            grid: GridSpec::from_bounds([-0.3, -0.3, 0.0], [0.3, 0.3, 0.2], resolution_m)
                .map_err(|_| ArmError("bad grid"))?,
            max_range_m: 2.0,
        })
    }

    fn intrinsics(&self) -> &Intrinsics {
        &self.k
    }

    fn home(&self) -> CameraPose {
        camera_above([0.0, 0.0, 0.6])
    }

    fn elapsed_s(&self) -> f64 {
        self.clock_s
    }
}

fn perceiver() -> Perceiver {
    Perceiver::new(
        VisionSettings::default(),
        GraspEstimator::Analytic(AnalyticParams::default()),
    )
}

/// A red target (6 × 6 × 4 cm) in the open and a blue box (tagged `tag`) beside it.
fn open_scene(tag: Option<&str>) -> Vec<SceneBox> {
    let mut blue = SceneBox::on_table(-0.12, 0.0, [0.07, 0.12, 0.06], BLUE);
    blue.tag = tag.map(|e| (Epc(e.into()), Point3::new(-0.12, 0.0, 0.06)));
    vec![SceneBox::on_table(0.1, 0.05, [0.06, 0.06, 0.04], RED), blue]
}

fn search(robot: &mut BoxRobot, policy: &str) -> (EpisodeResult, EpisodeLog) {
    let mut chooser = by_name(policy, 0).unwrap();
    let mut log = EpisodeLog::default();
    let result = run_search(
        robot,
        &mut chooser,
        &perceiver(),
        &SearchSettings::default(),
        &mut log,
    )
    .unwrap();
    (result, log)
}

fn lines(log: &EpisodeLog) -> Vec<serde_json::Value> {
    log.lines
        .iter()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect()
}

#[test]
fn a_target_in_sight_is_grasped_first_and_ends_the_search() {
    for policy in ["fusebot", "xray", "naive"] {
        let mut robot = BoxRobot::new(open_scene(None), 0, true);
        let (r, log) = search(&mut robot, policy);
        assert!(r.success && r.actions == 1, "{policy}: {r:?}");
        assert_eq!(r.failure, None);
        let l = lines(&log);
        assert_eq!(l[0]["type"], "episode");
        assert_eq!(l[1]["type"], "step");
        assert_eq!(l[1]["lifted"], "target");
        assert_eq!(l[1]["target_in_sight"], true);
        assert_eq!(l.len(), 2, "{policy}: header and one step");
        // The robot's clock: scan 10 s, one look 1 s, one grasp 5 s.
        assert_eq!(r.scan_time_s, if policy == "xray" { 0.0 } else { 10.0 });
        assert_eq!(r.time_s, r.scan_time_s + 6.0, "{policy}");
    }
}

#[test]
fn a_target_cut_by_the_images_border_is_looked_at_again_from_above_before_the_grasp() {
    // The red target straddles the home view's far border (y = 0.22 m at the target's top).
    let boxes = vec![
        SceneBox::on_table(0.05, 0.21, [0.06, 0.06, 0.04], RED),
        SceneBox::on_table(-0.12, 0.0, [0.07, 0.12, 0.06], BLUE),
    ];
    for policy in ["xray", "largest-first"] {
        let mut robot = BoxRobot::new(boxes.clone(), 0, true);
        let (r, log) = search(&mut robot, policy);
        assert!(r.success && r.actions == 1, "{policy}: {r:?}");
        let step = &lines(&log)[1];
        assert_eq!(step["looks"], 2, "{policy}: {step}");
        // The frame acted on was taken straight above the target's mask.
        let t = &step["view"]["translation"];
        let (x, y) = (t[0].as_f64().unwrap(), t[1].as_f64().unwrap());
        assert!((x - 0.05).abs() < 0.02 && y > 0.17, "{policy}: {t}");
        assert_eq!(step["reason"], "target in sight", "{policy}");
    }
    // In full view the target is grasped from the first look.
    let mut robot = BoxRobot::new(open_scene(None), 0, true);
    let (_, log) = search(&mut robot, "xray");
    assert_eq!(lines(&log)[1]["looks"], 1);
}

#[test]
fn grasps_that_never_lift_end_the_search_by_the_empty_grasp_rule() {
    let mut robot = BoxRobot::new(open_scene(None), 0, false);
    let (r, log) = search(&mut robot, "fusebot");
    let rules = SearchSettings::default().rules;
    assert!(!r.success);
    assert_eq!(r.failure, Some(EpisodeFailure::EmptyGrasps));
    assert_eq!(r.actions, rules.max_empty_grasps);
    let steps = lines(&log);
    assert!(steps[1..].iter().all(|s| s["lifted"] == "nothing"));
    assert!(steps[1..].iter().all(|s| s["grasp_failure"] == "slipped"));
}

#[test]
fn the_action_limit_ends_a_search_that_keeps_lifting_distractors() {
    // Eight blue boxes and no visible target: the target is under the last one, which the
    // robot never gets to within three actions.
    let mut boxes: Vec<SceneBox> = (0..8)
        .map(|i| SceneBox::on_table(-0.21 + 0.06 * i as f64, -0.15, [0.05, 0.05, 0.05], BLUE))
        .collect();
    boxes.push(SceneBox::on_table(0.2, 0.15, [0.05, 0.05, 0.03], BLUE));
    let mut robot = BoxRobot::new(boxes, 8, true);
    let mut chooser = by_name("largest-first", 0).unwrap();
    let settings = SearchSettings {
        rules: EpisodeRules {
            max_actions: 3,
            ..SearchSettings::default().rules
        },
        ..SearchSettings::default()
    };
    let r = run_search(&mut robot, &mut chooser, &perceiver(), &settings, &mut ()).unwrap();
    assert_eq!(r.failure, Some(EpisodeFailure::MaxActions));
    assert_eq!(r.actions, 3);
    assert_eq!(robot.scene.boxes.len(), 6);
}

#[test]
fn a_tag_read_from_a_lifted_item_is_forgotten_and_logged() {
    // The red target under a tagged blue box that hides it from above: the box first, then
    // the target.
    let mut blue = SceneBox::from_corners([-0.035, -0.06, 0.04], [0.035, 0.06, 0.1], BLUE);
    blue.tag = Some((Epc("E200".into()), Point3::new(0.0, 0.0, 0.1)));
    let red = SceneBox::on_table(0.0, 0.0, [0.06, 0.06, 0.04], RED);
    let mut robot = BoxRobot::new(vec![red, blue], 0, true);
    /// The belief's tags after each step.
    struct TagsSeen(Vec<Vec<String>>);
    impl EpisodeObserver for TagsSeen {
        fn step(&mut self, view: &StepView<'_>) {
            let tags = view.belief.tags().iter().map(|t| t.epc.0.clone()).collect();
            self.0.push(tags);
        }
    }
    let mut seen = TagsSeen(Vec::new());
    let mut log = EpisodeLog::default();
    let mut chooser = by_name("largest-first", 0).unwrap();
    let settings = SearchSettings::default();
    let r = run_search(
        &mut robot,
        &mut chooser,
        &perceiver(),
        &settings,
        &mut Both(&mut log, &mut seen),
    )
    .unwrap();
    assert_eq!(
        seen.0,
        [Vec::<String>::new(), vec![]],
        "forgotten once lifted"
    );
    let l = lines(&log);
    assert_eq!(
        l[0]["tags"][0][0], "E200",
        "localized from the scan's reads"
    );
    assert_eq!(r.n_tags, 1);
    assert_eq!(r.n_localized, 1);
    let lifted_tags: Vec<_> = l[1..].iter().map(|s| s["lifted_tag"].clone()).collect();
    assert_eq!(lifted_tags[0], "E200", "{lifted_tags:?}");
    assert_eq!(l[1]["target_in_sight"], false);
    assert!(r.success && r.actions == 2, "{r:?}");
}

#[test]
fn a_robot_error_stops_the_search_with_the_robots_error() {
    let mut robot = BoxRobot::new(open_scene(None), 0, true);
    robot.fail_at = Some(1);
    let mut chooser = by_name("fusebot", 0).unwrap();
    let err = run_search(
        &mut robot,
        &mut chooser,
        &perceiver(),
        &SearchSettings::default(),
        &mut (),
    )
    .unwrap_err();
    assert!(matches!(
        err,
        SearchError::Robot(ArmError("emergency stop"))
    ));
    assert_eq!(err.to_string(), "the arm stopped: emergency stop");
}

/// The log lines without the wall-clock fields (`timings`, `compute_s`).
fn decisions(log: &EpisodeLog) -> Vec<serde_json::Value> {
    let mut l = lines(log);
    for line in &mut l {
        if let Some(o) = line.as_object_mut() {
            o.remove("timings");
            o.remove("compute_s");
        }
    }
    l
}

#[test]
fn a_recorded_search_decides_as_an_unrecorded_one() {
    use crate::io::foxglove::{Recorder, RecordingSettings, topic};
    // The tagged-box scene: two steps, a tag forgotten between them.
    let scene = || {
        let mut blue = SceneBox::from_corners([-0.035, -0.06, 0.04], [0.035, 0.06, 0.1], BLUE);
        blue.tag = Some((Epc("E200".into()), Point3::new(0.0, 0.0, 0.1)));
        vec![SceneBox::on_table(0.0, 0.0, [0.06, 0.06, 0.04], RED), blue]
    };
    let (plain, plain_log) = search(&mut BoxRobot::new(scene(), 0, true), "fusebot");
    let mut robot = BoxRobot::new(scene(), 0, true);
    let mut chooser = by_name("fusebot", 0).unwrap();
    let mut log = EpisodeLog::default();
    let mut recorder = Recorder::new(
        std::io::Cursor::new(Vec::new()),
        std::path::Path::new("search.mcap"),
        RecordingSettings::default(),
    )
    .unwrap();
    let recorded = run_search(
        &mut robot,
        &mut chooser,
        &perceiver(),
        &SearchSettings::default(),
        &mut Both(&mut log, &mut recorder),
    )
    .unwrap();
    assert_eq!(decisions(&log), decisions(&plain_log));
    assert_eq!(
        EpisodeResult {
            compute_s: 0.0,
            ..recorded
        },
        EpisodeResult {
            compute_s: 0.0,
            ..plain
        }
    );
    let steps = recorder.steps();
    assert_eq!(steps, plain.actions);
    let bytes = recorder.finish().unwrap().into_inner();
    let logged: Vec<f64> = lines(&log)[1..]
        .iter()
        .map(|s| s["robot_time_s"].as_f64().unwrap())
        .collect();
    let mut times = Vec::new();
    for m in mcap::MessageStream::new(&bytes).unwrap() {
        let m = m.unwrap();
        if m.channel.topic == topic::LOG {
            times.push(m.log_time as f64 / 1e9);
        }
    }
    assert_eq!(times, logged, "one step each, at the robot's time");
}

/// A calibrated model that reads no map quality: the chance of a lift falls with the jaws'
/// clearance lost and the chord's width.
#[derive(Debug)]
struct ClearanceModel;

impl crate::grasp_success::SuccessPredictor for ClearanceModel {
    fn predict(&self, f: &crate::grasp_success::GraspFeatures) -> f64 {
        let x = 200.0 * f.jaw_clearance_m + 20.0 * f.width_margin_m - 5.0 * f.covered_fraction;
        1.0 / (1.0 + (-x).exp())
    }

    fn name(&self) -> String {
        "clearance-test".into()
    }

    fn reads_map_quality(&self) -> bool {
        false
    }
}

/// A policy run as a chooser that says it reads the grasp maps, so the search computes them.
struct ReadsMaps(Box<dyn crate::policy::Policy>);

impl<R: Robot + ?Sized> Chooser<R> for ReadsMaps {
    fn name(&self) -> &'static str {
        crate::policy::Policy::name(self.0.as_ref())
    }

    fn view(
        &mut self,
        robot: &R,
        belief: &Belief,
        home: &CameraPose,
    ) -> Result<CameraPose, crate::policy::PolicyError> {
        Chooser::view(&mut self.0, robot, belief, home)
    }

    fn decide(
        &mut self,
        robot: &R,
        step: &crate::policy::Step<'_>,
    ) -> Result<crate::policy::Decision, crate::policy::PolicyError> {
        assert!(step.perception.grasps.is_some());
        Chooser::decide(&mut self.0, robot, step)
    }

    fn uses_scan(&self) -> bool {
        Chooser::<R>::uses_scan(&self.0)
    }

    fn looks_from_home_for_target(&self) -> bool {
        Chooser::<R>::looks_from_home_for_target(&self.0)
    }
}

#[test]
fn a_search_without_grasp_maps_decides_and_logs_as_one_with_them() {
    use crate::policy::GraspScoring;
    use std::sync::Arc;
    let calibrated =
        || perceiver().with_scoring(GraspScoring::Calibrated(Arc::new(ClearanceModel)));
    // Eight boxes, the target under the last: several steps, each grasp logged.
    let scene = || {
        let mut boxes: Vec<SceneBox> = (0..8)
            .map(|i| {
                let h = 0.03 + 0.005 * i as f64;
                SceneBox::on_table(-0.21 + 0.06 * i as f64, -0.15, [0.05, 0.05, h], BLUE)
            })
            .collect();
        boxes.push(SceneBox::on_table(0.2, 0.15, [0.06, 0.05, 0.03], BLUE));
        boxes.push(SceneBox::on_table(0.2, 0.15, [0.03, 0.03, 0.02], RED));
        boxes
    };
    for policy in ["fusebot", "xray", "lookahead", "largest-first"] {
        let run = |chooser: &mut dyn Chooser<BoxRobot>| {
            let mut robot = BoxRobot::new(scene(), 9, true);
            let mut log = EpisodeLog::default();
            let settings = SearchSettings::default();
            let r = run_search(&mut robot, chooser, &calibrated(), &settings, &mut log);
            (r.unwrap(), decisions(&log))
        };
        let skipped = run(&mut by_name(policy, 0).unwrap());
        let computed = run(&mut ReadsMaps(by_name(policy, 0).unwrap()));
        assert_eq!(skipped.1, computed.1, "{policy}");
        assert!(skipped.0.actions >= 2, "{policy}: {:?}", skipped.0);
        // Every grasp's features carry the map quality of its mask.
        let q: Vec<f64> = skipped.1[1..]
            .iter()
            .map(|s| s["grasp"]["features"]["map_quality"].as_f64().unwrap())
            .collect();
        assert!(q.iter().any(|&q| q > 0.0), "{policy}: {q:?}");
    }
}

#[test]
fn the_perceiver_skips_the_maps_only_when_nothing_reads_them() {
    use crate::policy::{GraspScoring, Step};
    use std::sync::Arc;
    let robot = BoxRobot::new(open_scene(None), 0, true);
    let obs = robot.scene.render(&robot.k, &camera_above([0.0, 0.0, 0.6]));
    let ws = GridSpec::from_bounds([-0.3, -0.3, 0.0], [0.3, 0.3, 0.2], 0.02).unwrap();
    let target = TargetSpec {
        dims: BoxDims::new([0.06, 0.06, 0.04]).unwrap(),
        epc: None,
    };
    let mut belief = Belief::new(ws, 2.0, Catalog::new(), target);
    belief.integrate(&obs);
    let calibrated = perceiver().with_scoring(GraspScoring::Calibrated(Arc::new(ClearanceModel)));
    let raw = perceiver();
    let skipped = calibrated.perceive_for(&obs, &belief, false).unwrap();
    assert!(skipped.grasps.is_none());
    assert!(
        (1..=skipped.masks.count() as u16)
            .filter_map(|l| skipped.features_of(l))
            .all(|f| f.map_quality.is_none())
    );
    assert!(
        calibrated
            .perceive_for(&obs, &belief, true)
            .unwrap()
            .grasps
            .is_some()
    );
    // The raw maps' quality is g_i: the analytic model's is computed on each mask whose grasp
    // is evaluated, the value the maps give.
    let per_mask = raw.perceive_for(&obs, &belief, false).unwrap();
    let maps = raw.perceive_for(&obs, &belief, true).unwrap();
    assert!(per_mask.grasps.is_none() && maps.grasps.is_some());
    assert!(maps.masks.count() >= 2);
    for l in 1..=maps.masks.count() as u16 {
        assert_eq!(per_mask.planned_grasp(l), maps.planned_grasp(l), "mask {l}");
        assert_eq!(per_mask.features_of(l), maps.features_of(l), "mask {l}");
        assert!(maps.features_of(l).is_none_or(|f| f.map_quality.is_some()));
    }
    // Filled in for one mask, the map quality is the one the maps give.
    let with = calibrated.perceive_for(&obs, &belief, true).unwrap();
    let mut filled = skipped.clone();
    calibrated.fill_map_quality(&obs, &mut filled, 1).unwrap();
    assert_eq!(filled.features_of(1), with.features_of(1));
    assert!(filled.features_of(2).unwrap().map_quality.is_none());
    // A policy that reads the maps says so, and refuses a perception without them.
    let mut naive = by_name("naive", 0).unwrap();
    assert!(crate::policy::Policy::reads_grasp_maps(naive.as_ref()));
    assert!(!crate::policy::Policy::reads_grasp_maps(
        by_name("fusebot", 0).unwrap().as_ref()
    ));
    let step = Step {
        belief: &belief,
        observation: &obs,
        perception: &skipped,
    };
    let err = crate::policy::Policy::decide(naive.as_mut(), &step);
    assert!(matches!(
        err,
        Err(crate::policy::PolicyError::NoGraspMaps("naive"))
    ));
}

/// The tagged-box scene: the red target under a tagged blue box.
fn covered_scene() -> Vec<SceneBox> {
    let mut blue = SceneBox::from_corners([-0.035, -0.06, 0.04], [0.035, 0.06, 0.1], BLUE);
    blue.tag = Some((Epc("E200".into()), Point3::new(0.0, 0.0, 0.1)));
    vec![SceneBox::on_table(0.0, 0.0, [0.06, 0.06, 0.04], RED), blue]
}

/// `policy`'s planned first step on `robot` under the default settings.
fn planned<R: Robot>(robot: &mut R, policy: &str) -> PlannedStep {
    let mut chooser = by_name(policy, 0).unwrap();
    plan_step(
        robot,
        &mut chooser,
        &perceiver(),
        &SearchSettings::default(),
    )
    .unwrap()
}

#[test]
fn the_planned_step_is_the_searchs_first_step_and_grasps_nothing() {
    for policy in ["fusebot", "xray", "naive"] {
        let (_, log) = search(&mut BoxRobot::new(covered_scene(), 0, true), policy);
        let first = &lines(&log)[1];
        let mut robot = BoxRobot::new(covered_scene(), 0, true);
        let step = planned(&mut robot, policy);
        assert_eq!(robot.grasps, 0, "{policy}: nothing executed");
        assert_eq!(first["reason"], step.decision.reason, "{policy}");
        let g = step.decision.grasp().expect("a grasp");
        let p = g.grasp.centre_world;
        assert_eq!(
            first["grasp"]["position"],
            serde_json::json!([p.x, p.y, p.z])
        );
        assert_eq!(first["grasp"]["label"], serde_json::json!(g.label));
        assert_eq!(
            first["masks_found"],
            serde_json::json!(step.perception.masks.count())
        );
        assert_eq!(step.belief.tags().len(), 1, "{policy}: the scan's tag");
        assert!(step.unlocalized.is_empty());
    }
}

/// A robot that segments its own frames (one mask: the whole blue box) and localizes its own
/// tags.
struct OwnPerception(BoxRobot, Vec<crate::rf::TagEstimate>);

impl Robot for OwnPerception {
    type Error = ArmError;
    fn scan(&mut self) -> Result<RobotScan, ArmError> {
        let mut s = self.0.scan()?;
        s.reads.clear();
        s.tags = Some(self.1.clone());
        Ok(s)
    }
    fn observe(&mut self, pose: &CameraPose) -> Result<Observation, ArmError> {
        self.0.observe(pose)
    }
    fn instance_masks(&mut self, obs: &Observation) -> Result<Option<InstanceMasks>, ArmError> {
        let (w, h) = (obs.depth.width(), obs.depth.height());
        let labels = (0..w * h)
            .map(|i| u16::from(obs.depth.as_slice()[i] < 0.55))
            .collect();
        Ok(Some(InstanceMasks::from_labels(w, h, labels).unwrap()))
    }
    fn execute(&mut self, grasp: &TopDownGrasp) -> Result<GraspReport, ArmError> {
        self.0.execute(grasp)
    }
    fn catalog(&self) -> Catalog {
        self.0.catalog()
    }
    fn target(&self) -> TargetSpec {
        self.0.target()
    }
    fn workspace(&self, resolution_m: f64) -> Result<Workspace, ArmError> {
        self.0.workspace(resolution_m)
    }
    fn intrinsics(&self) -> &Intrinsics {
        self.0.intrinsics()
    }
    fn home(&self) -> CameraPose {
        self.0.home()
    }
    fn elapsed_s(&self) -> f64 {
        self.0.elapsed_s()
    }
}

#[test]
fn a_robots_own_masks_and_tag_estimates_are_used_as_they_are() {
    let estimate = crate::rf::TagEstimate {
        epc: Epc("E200".into()),
        position: Point3::new(0.01, -0.02, 0.09),
        covariance: None,
    };
    let mut robot = OwnPerception(
        BoxRobot::new(covered_scene(), 0, true),
        vec![estimate.clone()],
    );
    let step = planned(&mut robot, "fusebot");
    assert_eq!(step.belief.tags(), std::slice::from_ref(&estimate));
    assert_eq!(step.perception.masks.count(), 1, "the robot's one mask");
    let own = robot.instance_masks(&step.observation).unwrap().unwrap();
    assert_eq!(step.perception.masks.labels(), own.labels());
}
