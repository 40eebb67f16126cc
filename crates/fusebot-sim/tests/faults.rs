//! The injected faults (`[faults]`, `fusebot bench --faults`) do what they say, and nothing
//! when they are off.

use fusebot_sim::{ArrangedItem, FaultSpec, GraspFailure, ItemShape, Lifted, TopDownGrasp};
use fusebot_sim::{ScenarioSpec, Simulator};
use nalgebra::Point3;

fn spec_with(faults: FaultSpec) -> ScenarioSpec {
    ScenarioSpec {
        seed: 21,
        piles: 1,
        distractors: 12,
        tagged: 3,
        faults,
        ..Default::default()
    }
}

#[test]
fn a_scenario_file_names_its_faults_and_refuses_bad_ones() {
    let spec =
        ScenarioSpec::from_toml_str("[faults]\ntag_dropout = 0.3\nextra_slip = 0.1\n").unwrap();
    assert_eq!(spec.faults.name(), "tag_dropout=0.3,extra_slip=0.1");
    let e = ScenarioSpec::from_toml_str("[faults]\ndepth_holes = 2.0\n").unwrap_err();
    assert!(e.to_string().contains("faults.depth_holes"), "{e}");
    assert!(ScenarioSpec::from_toml_str("[faults]\nholes = 0.1\n").is_err());
    // The default scenario injects none, and its TOML reads back the same.
    let back = ScenarioSpec::from_toml_str(&spec.to_toml_string()).unwrap();
    assert_eq!(back.faults, spec.faults);
}

#[test]
fn silenced_tags_give_no_reads_in_the_scan() {
    let mut sim = Simulator::new(&spec_with(FaultSpec {
        tag_dropout: 1.0,
        ..FaultSpec::default()
    }))
    .unwrap();
    let scan = sim.square_scan().unwrap();
    assert_eq!(sim.catalog().len(), 3, "the catalog still knows the items");
    assert!(scan.reads.is_empty());
    let mut clean = Simulator::new(&spec_with(FaultSpec::default())).unwrap();
    assert!(!clean.square_scan().unwrap().reads.is_empty());
}

/// One narrow box alone at the origin, with `faults`.
fn one_item(faults: FaultSpec, tagged: bool) -> Simulator {
    let spec = ScenarioSpec {
        faults,
        ..ScenarioSpec::default()
    };
    let item = ArrangedItem {
        shape: ItemShape::Box {
            half_m: [0.025, 0.06, 0.02],
        },
        position_world: [0.0, 0.0, 0.03],
        yaw_rad: 0.0,
        tagged,
    };
    Simulator::arranged(&spec, &[item]).unwrap()
}

/// A grasp of [`one_item`]'s box across its narrow side.
const CENTRE: TopDownGrasp = TopDownGrasp {
    centre_world: Point3::new(0.0, 0.0, 0.04),
    yaw_rad: 0.0,
    opening_m: 0.085,
    depth_m: 0.03,
};

#[test]
fn a_silenced_tag_is_not_read_from_its_lifted_item() {
    let faults = FaultSpec {
        tag_dropout: 1.0,
        ..FaultSpec::default()
    };
    let mut sim = one_item(faults, true);
    let out = (0..10)
        .map(|_| sim.execute(&CENTRE).unwrap())
        .find(|o| o.lifted == Lifted::Target)
        .expect("lifted within 10 tries");
    assert_eq!(out.lifted_tag, None);
}

#[test]
fn extra_slip_of_one_makes_every_good_grasp_slip() {
    let faults = FaultSpec {
        extra_slip: 1.0,
        ..FaultSpec::default()
    };
    let mut sim = one_item(faults, false);
    // A slip disturbs the item, so later grasps may also miss it; none lifts it.
    for k in 0..5 {
        let out = sim.execute(&CENTRE).unwrap();
        assert_eq!(out.lifted, Lifted::Nothing);
        if k == 0 {
            assert_eq!(out.failure, Some(GraspFailure::Slipped));
        }
    }
    assert!(sim.target_present());
}

#[test]
fn lost_frames_are_missing_from_the_scan_and_retaken_in_a_step() {
    let faults = FaultSpec {
        dropped_frames: 0.5,
        ..FaultSpec::default()
    };
    let mut sim = Simulator::new(&spec_with(faults)).unwrap();
    let scan = sim.square_scan().unwrap();
    assert_eq!(
        scan.observations.len() + scan.frames_dropped,
        scan.plan.camera_poses.len()
    );
    assert!(scan.frames_dropped > 0, "seed 21 loses some of 8 frames");
    assert_eq!(sim.frames_dropped(), scan.frames_dropped as u64);
    let pose = scan.plan.camera_poses[0];
    let before = sim.frames_dropped();
    let t0 = sim.elapsed_s();
    for _ in 0..10 {
        let obs = sim.observe(&pose);
        assert_eq!(obs.depth.width(), sim.intrinsics().width);
    }
    let lost = sim.frames_dropped() - before;
    assert!(lost > 0, "about half of the frames are lost");
    // Each lost frame costs one more stop.
    let stop = sim.spec().timing.scan_stop_s;
    assert!(sim.elapsed_s() - t0 >= (10 + lost) as f64 * stop - 1e-9);
}

#[test]
fn holes_take_a_tenth_of_every_frame() {
    let mut holed = Simulator::new(&spec_with(FaultSpec {
        depth_holes: 0.1,
        ..FaultSpec::default()
    }))
    .unwrap();
    let mut clean = Simulator::new(&spec_with(FaultSpec::default())).unwrap();
    let pose = clean.scan_plan().camera_poses[0];
    let missing = |d: &fusebot_core::DepthImage| {
        d.as_slice().iter().filter(|v| **v == 0.0).count() as f64 / d.as_slice().len() as f64
    };
    let (h, c) = (holed.observe(&pose), clean.observe(&pose));
    assert!(
        missing(&h.depth) >= missing(&c.depth) + 0.08,
        "{} vs {}",
        missing(&h.depth),
        missing(&c.depth)
    );
    // Where the holed frame has a reading, it is the clean frame's: holes only remove.
    for (a, b) in h.depth.as_slice().iter().zip(c.depth.as_slice()) {
        assert!(*a == 0.0 || a == b);
    }
}

#[test]
fn disturbed_tagged_items_move_after_the_scan() {
    let mut moved = Simulator::new(&spec_with(FaultSpec {
        moved_tags: 1.0,
        ..FaultSpec::default()
    }))
    .unwrap();
    let before = moved.truth();
    moved.square_scan().unwrap();
    let after = moved.truth();
    let shift = |epc| {
        let p = |t: &fusebot_sim::Truth| {
            t.tags
                .iter()
                .find(|g| g.epc == epc)
                .map(|g| Point3::from(g.position))
        };
        match (p(&before), p(&after)) {
            (Some(a), Some(b)) => (a - b).xy().norm(),
            _ => f64::INFINITY, // it left the table
        }
    };
    for tag in &before.tags {
        assert!(shift(tag.epc.clone()) > 0.03, "{} stayed", tag.epc.0);
    }
    // Without the fault the scan moves nothing.
    let mut clean = Simulator::new(&spec_with(FaultSpec::default())).unwrap();
    let t0 = clean.truth();
    clean.square_scan().unwrap();
    assert_eq!(t0.to_json(), clean.truth().to_json());
}
