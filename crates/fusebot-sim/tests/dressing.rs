//! Dressed scenes (issue 12, item 4): geometry outside the workspace that is never an item,
//! oblique views, the D4xx sensor model, and what the segmenter makes of them.

use fusebot_core::vision::{DepthSegmenter, Segmenter};
use fusebot_core::{DepthImage, GridSpec, Observation};
use fusebot_sim::d4xx::D4xxSpec;
use fusebot_sim::sensor::d4xx_intrinsics;
use fusebot_sim::{ArrangedItem, DressingSpec, ItemShape, ScenarioSpec, SensorModel, Simulator};
use nalgebra::Point3;

fn dressed(seed: u64, tilt_deg: f64, sensor: SensorModel) -> ScenarioSpec {
    ScenarioSpec {
        seed,
        piles: 1,
        distractors: 12,
        tagged: 1,
        dressing: DressingSpec {
            sensor,
            ..DressingSpec::full(tilt_deg)
        },
        ..Default::default()
    }
}

/// The world point of pixel `i` of `obs` (metres), `None` without a reading.
fn world_point(obs: &Observation, i: usize) -> Option<Point3<f64>> {
    let w = obs.depth.width();
    let d = obs.depth.as_slice()[i];
    if !DepthImage::is_valid(d) {
        return None;
    }
    let c = obs
        .intrinsics
        .deproject((i % w) as f64, (i / w) as f64, d as f64);
    Some(obs.pose.camera_to_world(&c))
}

fn inside(ws: &GridSpec, p: &Point3<f64>, margin: f64) -> bool {
    (0..3).all(|a| p[a] > ws.min()[a] + margin && p[a] < ws.max()[a] - margin)
}

#[test]
fn an_all_default_dressing_leaves_the_scenario_file_as_before() {
    let spec = ScenarioSpec::default();
    assert!(!spec.to_toml_string().contains("dressing"));
    let d = dressed(1, 30.0, SensorModel::D4xx);
    let text = d.to_toml_string();
    assert!(text.contains("[dressing]"), "{text}");
    assert_eq!(ScenarioSpec::from_toml_str(&text).unwrap(), d);
}

#[test]
fn dressing_is_seen_outside_the_workspace_and_never_labelled() {
    let spec = dressed(3, 40.0, SensorModel::Basic);
    let mut sim = Simulator::new(&spec).unwrap();
    let ws = sim.scan_config().workspace;
    let truth = sim.truth();
    let n_items = truth.objects.len() as u16;
    let mut dressing_pixels = 0usize;
    for pose in sim.scan_plan().camera_poses {
        let (obs, ids) = sim.capture_with_instances(&pose);
        for (i, &id) in ids.iter().enumerate() {
            assert!(id <= n_items, "label {id} is not an item");
            let Some(p) = world_point(&obs, i) else {
                continue;
            };
            // Background well above the table: dressing (or the floor beyond), never inside
            // the workspace box (1 cm in from its faces, for the depth noise).
            if id == 0 && p.z > 0.02 {
                dressing_pixels += 1;
                assert!(
                    !inside(&ws, &p, 0.01),
                    "background point {p} in the workspace"
                );
            }
        }
    }
    // The dressing is in the frames (bin walls at least), or this test checks nothing.
    assert!(dressing_pixels > 1000, "{dressing_pixels} dressing pixels");
    // Every item settled inside the bin.
    for o in truth.objects.iter().filter(|o| o.present) {
        let t = o.pose.translation;
        assert!(
            t[0].abs() < 0.47 && t[1].abs() < 0.47,
            "item {} at {t:?} outside the bin",
            o.id
        );
    }
}

#[test]
fn d4xx_frames_are_deterministic_quantized_and_have_holes() {
    let spec = dressed(5, 20.0, SensorModel::D4xx);
    let mut a = Simulator::new(&spec).unwrap();
    let mut b = Simulator::new(&spec).unwrap();
    let pose = a.scan_plan().camera_poses[2];
    let (oa, ob) = (a.capture(&pose), b.capture(&pose));
    let bits = |d: &DepthImage| d.as_slice().iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    assert_eq!(bits(&oa.depth), bits(&ob.depth));
    // The same scene with the basic sensor: the D4xx frame has more holes, and its readings
    // sit on disparity steps (the basic one's do not).
    let basic = ScenarioSpec {
        dressing: DressingSpec {
            sensor: SensorModel::Basic,
            ..spec.dressing.clone()
        },
        ..spec.clone()
    };
    let mut c = Simulator::new(&basic).unwrap();
    assert_eq!(c.truth().to_json(), a.truth().to_json());
    let oc = c.capture(&pose);
    let holes = |d: &DepthImage| d.as_slice().iter().filter(|&&x| x == 0.0).count();
    assert!(
        holes(&oa.depth) > holes(&oc.depth) + 200,
        "{} vs {}",
        holes(&oa.depth),
        holes(&oc.depth)
    );
    let d4 = D4xxSpec::default();
    let fb = oa.intrinsics.fx * d4.baseline_m;
    let on_step = |d: &DepthImage| {
        let read: Vec<f32> = d.as_slice().iter().copied().filter(|&x| x > 0.0).collect();
        let on = read
            .iter()
            .filter(|&&z| {
                let s = fb / z as f64 / d4.subpixel_px;
                (s - s.round()).abs() < 1e-3
            })
            .count();
        on as f64 / read.len() as f64
    };
    assert!(on_step(&oa.depth) > 0.999, "{}", on_step(&oa.depth));
    assert!(on_step(&oc.depth) < 0.1, "{}", on_step(&oc.depth));
}

#[test]
fn segmentation_of_a_dressed_scene_keeps_no_pixel_outside_the_workspace() {
    let spec = dressed(7, 55.0, SensorModel::D4xx);
    let mut sim = Simulator::new(&spec).unwrap();
    let ws = sim.scan_config().workspace;
    let segmenter = DepthSegmenter::default().with_workspace(ws);
    let mut labelled = 0;
    for pose in sim.scan_plan().camera_poses.iter().take(4) {
        let obs = sim.capture(pose);
        let masks = segmenter.segment(&obs).unwrap();
        for (i, &l) in masks.labels().iter().enumerate() {
            if l == 0 {
                continue;
            }
            labelled += 1;
            // Item sides take labels from the nearest top (step 6 of the segmenter), so a
            // labelled pixel may lie a little outside: 2 cm, half the bin's clearance plus wall.
            if let Some(p) = world_point(&obs, i) {
                assert!(
                    (0..3).all(|a| p[a] > ws.min()[a] - 0.02 && p[a] < ws.max()[a] + 0.02),
                    "mask pixel at {p} outside the workspace"
                );
            }
        }
    }
    assert!(labelled > 1000, "{labelled} labelled pixels");
}

#[test]
fn the_same_scene_at_640x480_and_1280x720_gives_the_same_objects() {
    let spec = ScenarioSpec {
        dressing: DressingSpec {
            sensor: SensorModel::D4xx,
            bin_height_m: Some(0.12),
            robot_base: true,
            ..Default::default()
        },
        ..Default::default()
    };
    let b = |sides: [f64; 3], at: [f64; 3], yaw: f64| ArrangedItem {
        shape: ItemShape::Box {
            half_m: sides.map(|s| s / 2.0),
        },
        position_world: at,
        yaw_rad: yaw,
        tagged: false,
    };
    let items = [
        b([0.10, 0.06, 0.05], [0.0, 0.0, 0.026], 0.3),
        b([0.08, 0.08, 0.03], [0.14, 0.05, 0.016], 0.0),
        b([0.12, 0.05, 0.07], [-0.12, 0.08, 0.036], 1.0),
        ArrangedItem {
            shape: ItemShape::Cylinder {
                radius_m: 0.03,
                half_height_m: 0.06,
            },
            position_world: [0.02, -0.13, 0.031],
            yaw_rad: 0.0,
            tagged: false,
        },
    ];
    let mut sim = Simulator::arranged(&spec, &items).unwrap();
    let ws = sim.scan_config().workspace;
    let segmenter = DepthSegmenter::default().with_workspace(ws);
    let pose = fusebot_core::CameraPose::looking_down(nalgebra::Vector3::new(0.05, 0.0, 0.7));
    let mut counts = Vec::new();
    for (w, h) in [(640, 480), (1280, 720)] {
        sim.set_intrinsics(d4xx_intrinsics(w, h));
        let (obs, ids) = sim.capture_with_instances(&pose);
        let masks = segmenter.segment(&obs).unwrap();
        // Each item's mask: the label covering most of its pixels holds ≥ 80 % of them.
        for id in 1..=items.len() as u16 {
            let px: Vec<usize> = (0..ids.len()).filter(|&i| ids[i] == id).collect();
            assert!(!px.is_empty(), "item {id} not in view at {w}x{h}");
            let mut votes = std::collections::HashMap::new();
            for &i in &px {
                *votes.entry(masks.labels()[i]).or_insert(0usize) += 1;
            }
            let (&l, &n) = votes.iter().max_by_key(|(_, n)| **n).unwrap();
            assert!(
                l != 0 && n as f64 >= 0.8 * px.len() as f64,
                "item {id} at {w}x{h}: label {l} holds {n} of {}",
                px.len()
            );
        }
        counts.push(masks.count());
    }
    assert_eq!(counts, vec![items.len(); 2], "masks at 640x480, 1280x720");
}
