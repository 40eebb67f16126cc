//! Behaviour of the simulator as an episode runner sees it.

use fusebot_core::rf::Measurement;
use fusebot_core::{CameraPose, DepthImage};
use fusebot_sim::{
    ArrangedItem, GraspFailure, ItemShape, Lifted, NearestTag, SEEN_TARGET_PX, ScenarioSpec,
    Simulator, TopDownGrasp,
};
use nalgebra::{Point3, Vector3};

fn small_spec(seed: u64) -> ScenarioSpec {
    ScenarioSpec {
        seed,
        piles: 1,
        distractors: 16,
        tagged: 2,
        ..Default::default()
    }
}

fn box_item(sides: [f64; 3], at: [f64; 3]) -> ArrangedItem {
    ArrangedItem {
        shape: ItemShape::Box {
            half_m: sides.map(|s| s / 2.0),
        },
        position_world: at,
        yaw_rad: 0.0,
        tagged: false,
    }
}

#[test]
fn same_spec_and_seed_give_bit_identical_scenes() {
    let spec = small_spec(11);
    let mut a = Simulator::new(&spec).unwrap();
    let mut b = Simulator::new(&spec).unwrap();
    assert_eq!(a.truth().to_json(), b.truth().to_json());
    let pose = a.scan_plan().camera_poses[0];
    let (oa, ob) = (a.observe(&pose), b.observe(&pose));
    let bits = |d: &DepthImage| d.as_slice().iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    assert_eq!(bits(&oa.depth), bits(&ob.depth));
    assert_eq!(oa.color, ob.color);
    let antennas = a.scan_plan().antenna_path;
    assert_eq!(a.rfid_reads(&antennas, 0.1), b.rfid_reads(&antennas, 0.1));
    // A different seed draws a different scene.
    let c = Simulator::new(&small_spec(12)).unwrap();
    assert_ne!(a.truth().to_json(), c.truth().to_json());
}

#[test]
fn target_is_hidden_from_every_scan_view_when_asked() {
    for seed in [3, 4] {
        let spec = small_spec(seed);
        let mut sim = Simulator::new(&spec).unwrap();
        let truth = sim.truth();
        let target = &truth.objects[truth.target_id as usize - 1];
        assert!(target.present);
        for pose in sim.scan_plan().camera_poses {
            let shown = sim
                .instances(&pose)
                .iter()
                .filter(|&&i| i == truth.target_id)
                .count();
            assert!(shown < SEEN_TARGET_PX, "seed {seed}: {shown} target pixels");
            // Independently of the id image: too few red pixels in the colour frame for the
            // detector to call the target in sight.
            let obs = sim.observe(&pose);
            let red = obs
                .color
                .unwrap()
                .as_bytes()
                .chunks(3)
                .filter(|p| p[0] > 120 && p[1] < 60 && p[2] < 60)
                .count();
            assert!(red < SEEN_TARGET_PX, "seed {seed}: {red} red pixels");
        }
        // The target is there: seen from straight above once the items on it are gone.
        let above = CameraPose::looking_down(Vector3::new(
            target.pose.translation[0],
            target.pose.translation[1],
            0.6,
        ));
        for o in truth.objects.iter().skip(1) {
            sim.remove_object(o.id).unwrap();
        }
        assert!(sim.instances(&above).contains(&truth.target_id));
    }
}

#[test]
fn paper_burial_lays_one_to_four_covers_and_deep_burial_lays_none() {
    use fusebot_sim::Burial;
    assert_eq!(ScenarioSpec::default().burial, Burial::Paper);
    let spec = ScenarioSpec::from_toml_str("burial = \"deep\"\n").unwrap();
    assert_eq!(spec.burial, Burial::Deep);
    assert!(ScenarioSpec::from_toml_str("burial = \"shallow\"\n").is_err());
    for seed in [3, 5] {
        let sim = Simulator::new(&small_spec(seed)).unwrap();
        let covers = sim.truth().covers_laid.unwrap();
        assert!((1..=4).contains(&covers), "seed {seed}: {covers}");
        for pose in sim.scan_plan().camera_poses {
            assert!(sim.target_pixels(&pose) < SEEN_TARGET_PX, "seed {seed}");
        }
    }
    let deep = Simulator::new(&ScenarioSpec {
        burial: Burial::Deep,
        ..small_spec(3)
    })
    .unwrap();
    assert_eq!(deep.truth().covers_laid, None);
    assert_eq!(deep.truth().objects.len(), 17);
}

#[test]
fn what_lies_over_a_paper_burial_target_is_its_covers_alone() {
    // The covers are laid first (ids 2 to 1 + covers), the rest of the pile around the target,
    // not on it or leant over it: every vertical line through the target's outline meets the
    // target or a cover first.
    for seed in [3, 5, 8, 13] {
        let sim = Simulator::new(&small_spec(seed)).unwrap();
        let truth = sim.truth();
        let covers = truth.covers_laid.unwrap() as u16;
        let target = sim.target_id();
        let outline = sim.item_vertices_world(target).unwrap();
        let n = outline.len() as f32;
        let c = outline
            .iter()
            .fold([0.0f32; 2], |a, p| [a[0] + p[0] / n, a[1] + p[1] / n]);
        for p in &outline {
            for f in [0.0f32, 0.4, 0.8] {
                let (x, y) = (c[0] + (p[0] - c[0]) * f, c[1] + (p[1] - c[1]) * f);
                let met = sim.first_item_below(x as f64, y as f64).unwrap();
                assert!(
                    met == target || (2..=1 + covers).contains(&met),
                    "seed {seed}: item {met} lies over the target at ({x:.3}, {y:.3}); \
                     covers are items 2 to {}",
                    1 + covers
                );
            }
        }
    }
}

#[test]
fn removed_item_leaves_the_depth_image() {
    let mut sim = Simulator::new(&small_spec(5)).unwrap();
    let pose = CameraPose::looking_down(Vector3::new(0.0, 0.0, 0.6));
    let ids = sim.instances(&pose);
    // The item covering the most pixels.
    let mut counts = std::collections::BTreeMap::<u16, usize>::new();
    for &i in ids.iter().filter(|&&i| i != 0) {
        *counts.entry(i).or_default() += 1;
    }
    let (&top, &n) = counts.iter().max_by_key(|(_, c)| **c).unwrap();
    assert!(n > 500);
    let before = sim.capture(&pose);
    assert!(sim.remove_object(top).unwrap());
    let after = sim.capture(&pose);
    let ids_after = sim.instances(&pose);
    assert!(!ids_after.contains(&top));
    // Where the item was, the camera now sees farther (what lay under it, or the table).
    let (mut farther, mut total) = (0, 0);
    for (i, &id) in ids.iter().enumerate() {
        let (b, a) = (before.depth.as_slice()[i], after.depth.as_slice()[i]);
        if id == top && b > 0.0 && a > 0.0 {
            total += 1;
            if a > b + 0.005 {
                farther += 1;
            }
        }
    }
    assert!(farther as f64 > 0.9 * total as f64, "{farther}/{total}");
    assert!(!sim.remove_object(top).unwrap());
}

#[test]
fn grasp_on_item_wider_than_gripper_fails() {
    let spec = ScenarioSpec::default();
    // A 15 × 12 × 5 cm box: wider than 85 mm along both horizontal axes.
    let mut sim =
        Simulator::arranged(&spec, &[box_item([0.15, 0.12, 0.05], [0.0, 0.0, 0.03])]).unwrap();
    for angle in [0.0, std::f64::consts::FRAC_PI_2, 0.7] {
        let g = TopDownGrasp {
            centre_world: Point3::new(0.0, 0.0, 0.05),
            yaw_rad: angle,
            opening_m: 0.085,
            depth_m: 0.03,
        };
        let out = sim.execute(&g).unwrap();
        assert_eq!(out.lifted, Lifted::Nothing);
        assert!(
            matches!(out.failure, Some(GraspFailure::TooWide { width_m }) if width_m > 0.085),
            "{out:?}"
        );
        assert!(out.duration_s >= spec.timing.grasp_s - 1e-9);
    }
    assert!(sim.target_present());
    // An opening beyond the Robotiq 2F-85 is refused.
    let g = TopDownGrasp {
        centre_world: Point3::new(0.0, 0.0, 0.05),
        yaw_rad: 0.0,
        opening_m: 0.12,
        depth_m: 0.03,
    };
    assert!(sim.execute(&g).is_err());
    // So is a grasp deeper than the pads, or of no depth.
    for depth_m in [0.0, 0.031, f64::NAN] {
        let g = TopDownGrasp {
            opening_m: 0.085,
            depth_m,
            ..g
        };
        let e = sim.execute(&g).unwrap_err().to_string();
        assert!(e.contains("depth_m"), "{e}");
    }
}

#[test]
fn narrow_free_item_is_lifted_and_the_table_is_a_miss() {
    let spec = ScenarioSpec::default();
    let mut sim = Simulator::arranged(
        &spec,
        &[
            box_item([0.05, 0.12, 0.04], [0.0, 0.0, 0.03]),
            box_item([0.06, 0.06, 0.06], [0.25, 0.0, 0.04]),
        ],
    )
    .unwrap();
    let miss = sim
        .execute(&TopDownGrasp {
            centre_world: Point3::new(-0.2, 0.2, 0.0),
            yaw_rad: 0.0,
            opening_m: 0.08,
            depth_m: 0.03,
        })
        .unwrap();
    assert_eq!(miss.failure, Some(GraspFailure::NothingThere));
    // Closing along x (5 cm) fits; along y (12 cm) would not.
    let along_y = sim
        .execute(&TopDownGrasp {
            centre_world: Point3::new(0.0, 0.0, 0.04),
            yaw_rad: std::f64::consts::FRAC_PI_2,
            opening_m: 0.085,
            depth_m: 0.03,
        })
        .unwrap();
    assert!(matches!(
        along_y.failure,
        Some(GraspFailure::TooWide { .. })
    ));
    // Off-centre by 1.5 cm with a 6 cm opening: the item sticks out past a jaw.
    let off = sim
        .execute(&TopDownGrasp {
            centre_world: Point3::new(0.015, 0.0, 0.04),
            yaw_rad: 0.0,
            opening_m: 0.06,
            depth_m: 0.03,
        })
        .unwrap();
    assert_eq!(off.failure, Some(GraspFailure::OffCentre));
    // Centred: lifted, unless the small random slip strikes; then again.
    let mut lifted = Lifted::Nothing;
    for _ in 0..5 {
        let out = sim
            .execute(&TopDownGrasp {
                centre_world: Point3::new(0.0, 0.0, 0.04),
                yaw_rad: 0.0,
                opening_m: 0.085,
                depth_m: 0.03,
            })
            .unwrap();
        lifted = out.lifted;
        if lifted != Lifted::Nothing {
            break;
        }
        assert_eq!(out.failure, Some(GraspFailure::Slipped));
    }
    assert_eq!(lifted, Lifted::Target);
    assert!(!sim.target_present());
    assert!(sim.truth().objects[1].present);
}

#[test]
fn rendered_depth_matches_a_box_at_a_known_pose() {
    let spec = ScenarioSpec::default();
    // 10 × 8 × 4 cm box at rest on the table, centred at (0.05, −0.03).
    let mut sim = Simulator::arranged(
        &spec,
        &[box_item([0.10, 0.08, 0.04], [0.05, -0.03, 0.0201])],
    )
    .unwrap();
    let p = sim.truth().objects[0].pose.translation;
    assert!((p[2] - 0.02).abs() < 2e-3, "{p:?}");
    let pose = CameraPose::looking_down(Vector3::new(0.0, 0.0, 0.6));
    let obs = sim.capture(&pose);
    let k = sim.intrinsics().clone();
    // The top face (z = 0.04) is at depth 0.56; its centre projects to the pixel below.
    let (cx, cy) = (p[0], p[1]);
    let u = k.ppx + k.fx * cx / 0.56;
    let v = k.ppy + k.fy * (-cy) / 0.56;
    let mut inside = Vec::new();
    for dv in -10..=10 {
        for du in -10..=10 {
            let d = obs
                .depth
                .at((u as i64 + du) as usize, (v as i64 + dv) as usize);
            if d > 0.0 {
                inside.push(d);
            }
        }
    }
    inside.sort_by(f32::total_cmp);
    let median = inside[inside.len() / 2];
    assert!((median - 0.56).abs() < 0.002, "{median}");
    // The face spans 0.10 m in x: 615 · 0.10 / 0.56 ≈ 110 px. Just outside it, the table (0.6 m).
    let half_u = k.fx * 0.05 / 0.56;
    let ids = sim.instances(&pose);
    let id_at = |u: f64, v: f64| ids[v.round() as usize * k.width + u.round() as usize];
    assert_eq!(id_at(u - half_u + 2.0, v), 1);
    assert_eq!(id_at(u + half_u - 2.0, v), 1);
    assert_eq!(id_at(u + half_u + 6.0, v), 0);
    let table = obs.depth.at(40, 40);
    assert!((table - 0.6).abs() < 0.01, "{table}");
    // Target red on the top face.
    let c = obs.color.unwrap().at(u as usize, v as usize);
    assert!(c[0] > 120 && c[1] < 60 && c[2] < 60, "{c:?}");
}

#[test]
fn rfid_ranges_follow_the_true_tag_positions() {
    let mut spec = small_spec(8);
    spec.tagged = 4;
    spec.target.tagged = true;
    let mut sim = Simulator::new(&spec).unwrap();
    let truth = sim.truth();
    assert_eq!(truth.tags.len(), 5);
    assert_eq!(sim.catalog().len(), 5);
    assert!(sim.target_spec().epc.is_some());
    let scan = sim.square_scan().unwrap();
    assert_eq!(scan.observations.len(), scan.plan.camera_poses.len());
    assert!(sim.elapsed_s() > 0.0);
    let mut errs = Vec::new();
    for r in &scan.reads {
        let tag = truth.tags.iter().find(|t| t.epc == r.epc).unwrap();
        let d = (r.antenna_world - Point3::from(tag.position)).norm();
        if let Measurement::Range { range_m } = r.measurement {
            errs.push((range_m - d).abs());
        }
    }
    assert_eq!(errs.len(), 5 * scan.plan.antenna_path.len());
    errs.sort_by(f64::total_cmp);
    assert!(
        errs[errs.len() / 2] < 0.02,
        "median error {}",
        errs[errs.len() / 2]
    );
    // Tags sit on their items' surfaces: within the item's bounding sphere.
    for t in &truth.tags {
        let o = &truth.objects[t.object_id as usize - 1];
        let r = o.bbox_sides_m.iter().map(|s| s * s).sum::<f64>().sqrt() / 2.0;
        let d = (Point3::from(t.position) - Point3::from(o.pose.translation)).norm();
        assert!(d <= r + 1e-4, "{d} > {r}");
    }
}

#[test]
fn tags_in_other_piles_only_when_asked() {
    let spec = ScenarioSpec {
        seed: 2,
        piles: 2,
        distractors: 14,
        tagged: 3,
        nearest_tag: NearestTag::OtherPiles,
        fully_occluded: false,
        ..Default::default()
    };
    let sim = Simulator::new(&spec).unwrap();
    let truth = sim.truth();
    let tagged: Vec<_> = truth.objects.iter().filter(|o| o.epc.is_some()).collect();
    assert_eq!(tagged.len(), 3);
    assert!(
        tagged
            .iter()
            .all(|o| o.pile != 0 && o.id != truth.target_id)
    );
}

#[test]
fn impossible_occlusion_is_a_clear_error() {
    // A 20 cm box under 10 distractors that must sit in a 2 × 2 m spread: never hidden in 2 draws.
    let mut spec = small_spec(1);
    spec.distractors = 10;
    spec.max_attempts = 2;
    spec.target.dims_m = Some([0.2, 0.2, 0.2]);
    spec.table.pile_radius_m = 0.6;
    let err = Simulator::new(&spec).unwrap_err().to_string();
    assert!(err.contains("2 draws") && err.contains("visible"), "{err}");
}

#[test]
fn a_pile_that_cannot_settle_in_the_step_cap_is_a_clear_error() {
    let mut spec = small_spec(1);
    spec.physics.max_settle_steps = 3;
    let err = Simulator::new(&spec).unwrap_err().to_string();
    assert!(
        err.contains("did not settle") && err.contains("3 steps"),
        "{err}"
    );
}

#[test]
fn a_tagged_item_touches_the_target_when_asked() {
    let spec = ScenarioSpec {
        seed: 6,
        nearest_tag: NearestTag::Touching,
        fully_occluded: false,
        ..small_spec(6)
    };
    let sim = Simulator::new(&spec).unwrap();
    let truth = sim.truth();
    let target = &truth.objects[0];
    // Some tagged item lies within a few millimetres of the target's bounding sphere sum.
    let close = truth
        .objects
        .iter()
        .skip(1)
        .filter(|o| o.epc.is_some())
        .any(|o| {
            let d =
                (Point3::from(o.pose.translation) - Point3::from(target.pose.translation)).norm();
            let r = |s: &[f64; 3]| s.iter().map(|x| x * x).sum::<f64>().sqrt() / 2.0;
            d <= r(&o.bbox_sides_m) + r(&target.bbox_sides_m) + 0.005
        });
    assert!(close);
}

#[test]
fn scan_time_follows_the_motion_model() {
    let spec = small_spec(9);
    let mut sim = Simulator::new(&spec).unwrap();
    let t0 = sim.elapsed_s();
    let scan = sim.square_scan().unwrap();
    let t = &spec.timing;
    // From home (above the origin) to the first corner, the square, and a dwell per stop.
    let first = scan.plan.camera_poses[0].centre_world();
    let home = Point3::new(0.0, 0.0, spec.scan.height_m);
    let expected = (first - home).norm() / t.arm_speed_m_s
        + scan.plan.path_length_m / t.arm_speed_m_s
        + t.scan_stop_s * scan.plan.camera_poses.len() as f64;
    assert!((sim.elapsed_s() - t0 - expected).abs() < 1e-9);
}

#[test]
fn windowed_target_count_matches_the_full_instance_image() {
    let spec = ScenarioSpec {
        fully_occluded: false,
        ..small_spec(13)
    };
    let sim = Simulator::new(&spec).unwrap();
    let mut some_visible = false;
    let mut poses = sim.scan_plan().camera_poses;
    poses.push(CameraPose::looking_down(Vector3::new(0.0, 0.0, 0.5)));
    for pose in poses {
        let full = sim.instances(&pose).iter().filter(|&&i| i == 1).count();
        assert_eq!(sim.target_pixels(&pose), full);
        some_visible |= full > 0;
    }
    assert!(some_visible, "pick a seed where the target shows somewhere");
}

#[test]
fn tray_walls_are_seen_as_table() {
    let mut spec = ScenarioSpec::default();
    spec.table.half_extent_m = [0.3, 0.3];
    spec.table.tray_height_m = Some(0.1);
    let sim =
        Simulator::arranged(&spec, &[box_item([0.05, 0.05, 0.05], [0.0, 0.0, 0.03])]).unwrap();
    // A camera 0.6 m up looking down near the +x wall: the wall's top (z = 0.1) at depth 0.5.
    let pose = CameraPose::looking_down(Vector3::new(0.31, 0.0, 0.6));
    let ids = sim.instances(&pose);
    let mut s = sim;
    let obs = s.capture(&pose);
    let k = s.intrinsics().clone();
    let (u, v) = (k.ppx.round() as usize, k.ppy.round() as usize);
    assert_eq!(ids[v * k.width + u], 0);
    let d = obs.depth.at(u, v);
    assert!((d - 0.5).abs() < 0.005, "{d}");
}

#[test]
fn only_the_part_between_the_pads_counts_toward_the_width() {
    // A 20 × 7 × 4 cm box, closing axis 10° off its narrow axis: the whole box spans
    // 0.07·cos 10° + 0.20·sin 10° ≈ 10.4 cm along it, but the 22 mm pads meet only ≈ 7.5 cm.
    let spec = ScenarioSpec::default();
    let mut item = box_item([0.07, 0.20, 0.04], [0.0, 0.0, 0.0205]);
    item.yaw_rad = 0.0;
    let mut sim = Simulator::arranged(&spec, &[item]).unwrap();
    let mut lifted = Lifted::Nothing;
    for _ in 0..5 {
        let out = sim
            .execute(&TopDownGrasp {
                centre_world: Point3::new(0.0, 0.0, 0.04),
                yaw_rad: 10f64.to_radians(),
                opening_m: 0.085,
                depth_m: 0.03,
            })
            .unwrap();
        assert!(
            !matches!(out.failure, Some(GraspFailure::TooWide { .. })),
            "{out:?}"
        );
        lifted = out.lifted;
        if lifted != Lifted::Nothing {
            break;
        }
    }
    assert_eq!(lifted, Lifted::Target);
}

#[test]
fn grasps_are_executed_with_the_gripper_given() {
    use fusebot_core::gripper::{GripperSpec, SlipSpec};
    let spec = ScenarioSpec::default();
    let arranged =
        || Simulator::arranged(&spec, &[box_item([0.10, 0.05, 0.04], [0.0, 0.0, 0.03])]).unwrap();
    // Closing along x across the 10 cm side: too wide for the default 8.5 cm opening.
    let across = |opening_m| TopDownGrasp {
        centre_world: Point3::new(0.0, 0.0, 0.04),
        yaw_rad: 0.0,
        opening_m,
        depth_m: 0.03,
    };
    let mut sim = arranged();
    assert!(sim.execute(&across(0.11)).is_err(), "beyond 0.085 m");
    let out = sim.execute(&across(0.085)).unwrap();
    assert!(matches!(out.failure, Some(GraspFailure::TooWide { .. })));
    // A wider gripper that never slips takes it at once.
    let wide = GripperSpec {
        max_opening_m: 0.12,
        slip: SlipSpec::never(),
        ..GripperSpec::default()
    };
    let mut sim = arranged().with_gripper(wide.clone()).unwrap();
    assert_eq!(sim.gripper(), &wide);
    assert_eq!(sim.execute(&across(0.11)).unwrap().lifted, Lifted::Target);
    // A gripper that always slips never lifts it.
    let slippery = GripperSpec {
        slip: SlipSpec {
            base: 1.0,
            max: 1.0,
            ..wide.slip.clone()
        },
        ..wide
    };
    let mut sim = arranged().with_gripper(slippery).unwrap();
    let out = sim.execute(&across(0.11)).unwrap();
    assert_eq!(out.failure, Some(GraspFailure::Slipped));
    // Fields out of range are refused by name.
    let bad = GripperSpec {
        pad_width_m: -0.01,
        ..GripperSpec::default()
    };
    let err = arranged().with_gripper(bad).unwrap_err().to_string();
    assert!(err.contains("gripper.pad_width_m"), "{err}");
}
