//! A recorded scan replayed as a robot (`plan::ScanReplay`): what it gives the search loop and
//! what it refuses, and `plan` as one step of the loop on it.

use fusebot_core::TopDownGrasp;
use fusebot_core::config::RunConfig;
use fusebot_core::example::{camera_above, example_scan};
use fusebot_core::io::{Scan, ScanContents, write_scan};
use fusebot_core::plan::{PlanFrame, ReplayError, ScanReplay, TagSource};
use fusebot_core::rf::localize_all;
use fusebot_core::search::Robot;
use fusebot_core::vision::grasp::{AnalyticParams, GraspEstimator};
use nalgebra::Point3;
use std::path::PathBuf;

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("fusebot-replay-{}-{name}", std::process::id()));
    std::fs::remove_dir_all(&dir).ok();
    dir
}

/// The example scan written with its tags localized into `tags.json` and no `rfid.csv`.
fn scan_with_tags_json(name: &str) -> PathBuf {
    let ex = example_scan(1);
    let doc = localize_all(&ex.reads, &ex.config.workspace, &Default::default());
    assert!(!doc.tags.is_empty());
    let root = scratch(name);
    write_scan(
        &root,
        &ScanContents {
            config: &ex.config,
            observations: &ex.observations,
            catalog: &ex.catalog,
            tags: Some(&doc),
        },
    )
    .unwrap();
    root
}

#[test]
fn the_replay_scans_every_other_frame_and_looks_only_from_the_planned_one() {
    let root = scan_with_tags_json("robot");
    let scan = Scan::open(&root).unwrap();
    let n = scan.frames.len();
    assert!(n >= 3);
    let planned = scan.frames[1].index;
    let obs = scan.observation(&scan.frames[1]).unwrap();
    let target = scan.config.target.clone().unwrap();
    let res = scan.config.workspace.resolution();
    let mut replay = ScanReplay::new(scan, planned, obs.clone(), None, target).unwrap();

    let s = replay.scan().unwrap();
    assert_eq!(s.observations.len(), n - 1, "all but the planned frame");
    assert!(s.observations.iter().all(|o| o.pose != obs.pose));
    assert!(s.reads.is_empty());
    assert!(!s.tags.expect("tags.json's estimates").is_empty());
    assert_eq!(replay.tag_source(), TagSource::TagsJson);

    assert_eq!(replay.home(), obs.pose);
    assert_eq!(replay.observe(&obs.pose).unwrap().depth, obs.depth);
    let elsewhere = camera_above([0.3, 0.3, 0.7]);
    assert!(matches!(
        replay.observe(&elsewhere),
        Err(ReplayError::NoFrameAt { .. })
    ));
    let grasp = TopDownGrasp {
        centre_world: Point3::new(0.0, 0.0, 0.05),
        yaw_rad: 0.0,
        opening_m: 0.05,
        depth_m: 0.02,
    };
    let e = replay.execute(&grasp).unwrap_err();
    assert!(matches!(e, ReplayError::CannotExecute { .. }));
    assert!(e.to_string().contains("cannot execute a grasp"), "{e}");
    assert!(replay.workspace(res).is_ok());
    assert!(matches!(
        replay.workspace(res * 2.0),
        Err(ReplayError::Resolution { .. })
    ));
    std::fs::remove_dir_all(root).ok();
}

#[test]
fn a_plan_on_the_replay_names_where_its_tags_came_from() {
    let root = scan_with_tags_json("plan");
    let config = RunConfig::default();
    let frame = PlanFrame::prepare(Scan::open(&root).unwrap(), None, &config).unwrap();
    let estimator = GraspEstimator::Analytic(AnalyticParams::default());
    let plan = frame.decide(estimator, &config).unwrap();
    assert_eq!(plan.document["distribution"]["tag_source"], "tags.json");
    assert!(!plan.belief.tags().is_empty());
    assert_eq!(plan.document["action"], "grasp");
    std::fs::remove_dir_all(root).ok();
}
