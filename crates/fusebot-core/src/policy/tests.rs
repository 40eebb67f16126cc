//! Policies on small fixed scenes of boxes.

use super::*;
use crate::catalog::{BoxDims, Catalog, CatalogItem, Epc};
use crate::example::SceneBox;
use crate::example::{BoxScene, camera_above};
use crate::grid::GridSpec;
use crate::gripper::GripperSpec;
use crate::io::TargetSpec;
use crate::rf::TagEstimate;
use crate::vision::grasp::{GraspEstimator, GraspMaps, GraspModel};
use crate::vision::{InstanceMasks, TargetColor, VisionSettings};
use nalgebra::Point3;

const A: [u8; 3] = [40, 90, 200];
const B: [u8; 3] = [40, 200, 90];
const RED: [u8; 3] = [220, 20, 20];

fn k() -> Intrinsics {
    Intrinsics::pinhole(320, 240, 307.5, 307.5, 159.5, 119.5)
}

/// Two equal piles (one box each, 7 cm across so the gripper can take it) at x = ∓0.2 m; the
/// second pile's box optionally red.
fn scene(b_color: [u8; 3]) -> BoxScene {
    BoxScene {
        boxes: vec![
            SceneBox::on_table(-0.2, 0.0, [0.07, 0.16, 0.081], A),
            SceneBox::on_table(0.2, 0.0, [0.07, 0.16, 0.081], b_color),
        ],
        target: None,
    }
}

/// Masks by colour: the pixels of `palette[i]`'s colours get label `i + 1`, the rest 0.
fn masks_by(obs: &Observation, palette: &[&[[u8; 3]]]) -> InstanceMasks {
    let c = obs.color.as_ref().unwrap();
    let labels = (0..c.height())
        .flat_map(|v| (0..c.width()).map(move |u| (u, v)))
        .map(|(u, v)| {
            let x = c.at(u, v);
            palette
                .iter()
                .position(|colours| colours.contains(&x))
                .map_or(0, |i| i as u16 + 1)
        })
        .collect();
    InstanceMasks::from_labels(c.width(), c.height(), labels).unwrap()
}

/// Masks by colour: A → 1, B (or red) → 2.
fn masks(obs: &Observation) -> InstanceMasks {
    masks_by(obs, &[&[A], &[B, RED]])
}

fn belief(scene: &BoxScene, tags: Vec<TagEstimate>, target_epc: Option<Epc>) -> Belief {
    let spec = GridSpec::from_bounds([-0.4, -0.2, 0.0], [0.4, 0.2, 0.2], 0.025).unwrap();
    let mut catalog = Catalog::new();
    for t in &tags {
        catalog.insert(CatalogItem {
            epc: t.epc.clone(),
            dims: BoxDims::new([0.16, 0.16, 0.08]).unwrap(),
            name: None,
        });
    }
    let target = TargetSpec {
        dims: BoxDims::new([0.06, 0.06, 0.04]).unwrap(),
        epc: target_epc,
    };
    let mut b = Belief::new(spec, 2.0, catalog, target);
    for x in [-0.3, -0.1, 0.1, 0.3] {
        b.integrate(&scene.render(&k(), &camera_above([x, 0.0, 0.8])));
    }
    b.set_tags(tags);
    b
}

fn tag(epc: &str, x: f64, y: f64, z: f64) -> TagEstimate {
    TagEstimate {
        epc: Epc(epc.into()),
        position: Point3::new(x, y, z),
        covariance: None,
    }
}

/// A uniform grasp quality of 0.9: these tests are about the scores and the rules, and the
/// masks' own grasp check (`mask_grasp`) still applies.
fn uniform_maps(obs: &Observation) -> GraspMaps {
    let n = obs.depth.width() * obs.depth.height();
    GraspMaps {
        image_width: obs.depth.width(),
        image_height: obs.depth.height(),
        quality: vec![0.9; n],
        angle: vec![0.0; n],
        width: vec![30.0; n],
        model: GraspModel::Analytic,
    }
}

/// The frame from above the middle of `scene`, and its perception (masks by colour, uniform
/// grasp maps).
fn frame_of(scene: &BoxScene) -> (Observation, Perception) {
    let obs = scene.render(&k(), &camera_above([0.0, 0.0, 0.8]));
    let perception = Perception::from_parts(
        &obs,
        masks(&obs),
        uniform_maps(&obs),
        &TargetColor::default(),
    )
    .unwrap();
    (obs, perception)
}

fn decide(policy: &mut dyn Policy, scene: &BoxScene, belief: &Belief) -> Decision {
    let (obs, perception) = frame_of(scene);
    policy
        .decide(&Step {
            belief,
            observation: &obs,
            perception: &perception,
        })
        .unwrap()
}

fn chosen(d: &Decision) -> Option<u16> {
    d.grasp().and_then(|g| g.label)
}

/// Tagged items all over the first pile (x = −0.2 m).
fn tags_all_over_the_first_pile() -> Vec<TagEstimate> {
    vec![
        tag("A1", -0.2, 0.0, 0.06),
        tag("A2", -0.25, 0.05, 0.03),
        tag("A3", -0.15, -0.05, 0.03),
    ]
}

#[test]
fn fusebot_goes_to_the_untagged_pile_first() {
    let s = scene(B);
    let b = belief(&s, tags_all_over_the_first_pile(), None);
    let d = decide(&mut FuseBot::default(), &s, &b);
    assert_eq!(chosen(&d), Some(2), "{d:?}");
    let scores: Vec<f64> = d.masks.iter().map(|m| m.score.unwrap()).collect();
    assert!(scores[1] > 2.0 * scores[0], "{scores:?}");
    // Without tags both piles hide the target equally: the scores are (nearly) equal.
    let b = belief(&s, Vec::new(), None);
    let d = decide(&mut FuseBot::default(), &s, &b);
    let scores: Vec<f64> = d.masks.iter().map(|m| m.score.unwrap()).collect();
    assert!(
        (scores[0] - scores[1]).abs() < 0.1 * scores[0],
        "{scores:?}"
    );
    // The naive policy also avoids the tagged pile.
    let b = belief(&s, vec![tag("A1", -0.2, 0.0, 0.06)], None);
    let d = decide(&mut Naive::default(), &s, &b);
    assert_eq!(chosen(&d), Some(2), "{d:?}");
}

#[test]
fn fusebot_evaluates_only_the_grasps_its_choice_reads_and_decides_as_with_all_known() {
    let s = scene(B);
    let b = belief(&s, tags_all_over_the_first_pile(), None);
    let (obs, lazy) = frame_of(&s);
    let eager = lazy.clone();
    eager.evaluate_all();
    assert_eq!((lazy.evaluated(), eager.evaluated()), (0, 2));
    let step = |p| Step {
        belief: &b,
        observation: &obs,
        perception: p,
    };
    let d = FuseBot::default().decide(&step(&lazy)).unwrap();
    assert_eq!(chosen(&d), Some(2), "{d:?}");
    assert!(lazy.grasp_quality(2) > DEFAULT_TAU);
    // The best-scoring mask is graspable: the other mask's grasp was never needed.
    assert_eq!(lazy.evaluated(), 1);
    assert_eq!(d, FuseBot::default().decide(&step(&eager)).unwrap());
    // Asked for afterwards, every mask's values are the eager ones.
    for l in 1..=2 {
        assert_eq!(lazy.planned_grasp(l), eager.planned_grasp(l));
        assert_eq!(lazy.features_of(l), eager.features_of(l));
        assert_eq!(lazy.is_feasible(l), eager.is_feasible(l));
        assert_eq!(lazy.blockers_of(l), eager.blockers_of(l));
        assert_eq!(lazy.centroid_of(l), eager.centroid_of(l));
    }
    assert_eq!(lazy.evaluated(), 2);
    assert_eq!(lazy.planned_grasp(3), None);
}

#[test]
fn a_tagged_target_draws_fusebot_to_its_tag() {
    let s = scene(B);
    let b = belief(&s, vec![tag("T", -0.2, 0.02, 0.02)], Some(Epc("T".into())));
    let d = decide(&mut FuseBot::default(), &s, &b);
    assert_eq!(chosen(&d), Some(1), "{d:?}");
}

#[test]
fn every_policy_grasps_the_target_once_in_sight() {
    let s = scene(RED);
    let b = belief(&s, vec![tag("A1", 0.2, 0.0, 0.06)], None);
    for name in POLICY_NAMES {
        let mut p = by_name(name, 7).unwrap();
        let d = decide(p.as_mut(), &s, &b);
        assert_eq!(chosen(&d), Some(2), "{name}: {d:?}");
        assert!(
            d.reason.starts_with("target in sight"),
            "{name}: {}",
            d.reason
        );
        let g = d.grasp().unwrap();
        assert!(
            g.grasp.centre_world.x > 0.1 && g.grasp.opening_m > 0.0,
            "{name}: {g:?}"
        );
    }
}

#[test]
fn xray_counts_placements_only_under_surfaces_tall_enough_to_hide_the_target() {
    let s = BoxScene {
        boxes: vec![
            SceneBox::on_table(-0.2, 0.0, [0.16, 0.16, 0.081], A),
            // Lower than the target: nothing can hide under it.
            SceneBox::on_table(0.2, 0.0, [0.16, 0.16, 0.031], B),
        ],
        target: None,
    };
    let obs = s.render(&k(), &camera_above([0.0, 0.0, 0.8]));
    let spec = GridSpec::from_bounds([-0.4, -0.2, 0.0], [0.4, 0.2, 0.2], 0.025).unwrap();
    let dims = BoxDims::new([0.06, 0.06, 0.04]).unwrap();
    let m = placement_counts(
        &crate::world_points::WorldPoints::of(&obs),
        &spec,
        &dims,
        0.01,
        8,
    );
    let at = |x, y| m.counts[m.cell(x, y).unwrap()];
    assert!(at(-0.2, 0.0) > 0);
    assert_eq!(at(0.2, 0.0), 0);
    assert_eq!(at(0.0, 0.0), 0, "bare table");
    let b = belief(&s, Vec::new(), None);
    let d = decide(&mut XRay::default(), &s, &b);
    assert_eq!(chosen(&d), Some(1), "{d:?}");
}

#[test]
fn largest_first_and_random_pick_visible_masks() {
    let s = BoxScene {
        boxes: vec![
            SceneBox::on_table(-0.2, 0.0, [0.08, 0.08, 0.05], A),
            SceneBox::on_table(0.2, 0.0, [0.16, 0.16, 0.05], B),
        ],
        target: None,
    };
    let b = belief(&s, Vec::new(), None);
    assert_eq!(chosen(&decide(&mut LargestFirst, &s, &b)), Some(2));
    let picks: Vec<Option<u16>> = (0..2)
        .map(|_| {
            let mut r = RandomMask::new(3);
            (0..6)
                .map(|_| chosen(&decide(&mut r, &s, &b)))
                .collect::<Vec<_>>()
        })
        .next()
        .unwrap();
    assert!(picks.iter().all(|p| matches!(p, Some(1) | Some(2))));
    let again: Vec<Option<u16>> = {
        let mut r = RandomMask::new(3);
        (0..6).map(|_| chosen(&decide(&mut r, &s, &b))).collect()
    };
    assert_eq!(picks, again, "same seed, same choices");
}

#[test]
fn no_masks_means_stop() {
    let s = BoxScene {
        boxes: Vec::new(),
        target: None,
    };
    let b = belief(&s, Vec::new(), None);
    for name in POLICY_NAMES {
        let d = decide(by_name(name, 1).unwrap().as_mut(), &s, &b);
        assert_eq!(d.action, Action::Stop, "{name}");
    }
}

fn grasp_of(boxes: Vec<SceneBox>) -> (Option<MaskGrasp>, Vec<f64>, Observation) {
    let s = BoxScene {
        boxes,
        target: None,
    };
    let obs = s.render(&k(), &camera_above([0.0, 0.0, 0.8]));
    let m = masks(&obs);
    (
        mask_grasp(&obs, &m, 1, Some(0.9), &GripperSpec::default()),
        covered_fractions(&obs, &m),
        obs,
    )
}

#[test]
fn mask_grasps_are_planned_for_the_gripper_given() {
    // A 7 cm wide box: the default 8.5 cm opening takes it, a 6 cm gripper cannot.
    let s = BoxScene {
        boxes: vec![SceneBox::on_table(-0.2, 0.0, [0.07, 0.16, 0.05], A)],
        target: None,
    };
    let obs = s.render(&k(), &camera_above([0.0, 0.0, 0.8]));
    let m = masks(&obs);
    let wide = mask_grasp(&obs, &m, 1, Some(0.9), &GripperSpec::default()).unwrap();
    assert!(wide.clear);
    let narrow = GripperSpec {
        max_opening_m: 0.06,
        ..GripperSpec::default()
    };
    let g = mask_grasp(&obs, &m, 1, Some(0.9), &narrow).unwrap();
    assert!(!g.clear, "{g:?}");
    assert!(g.features.width_margin_m < 0.0, "{:?}", g.features);
    // A jaw needing more depth beside the item than the box's 5 cm cannot descend.
    let deep = GripperSpec {
        grasp_depth_m: 0.08,
        ..GripperSpec::default()
    };
    let g = mask_grasp(&obs, &m, 1, Some(0.9), &deep).unwrap();
    assert!(g.features.jaw_clearance_m < wide.features.jaw_clearance_m);
}

#[test]
fn a_mask_grasp_closes_across_the_narrow_side_when_the_jaws_are_clear() {
    // 16 cm along y, 7 cm along x: the jaws close along x.
    let (g, cover, obs) = grasp_of(vec![SceneBox::on_table(-0.2, 0.0, [0.07, 0.16, 0.05], A)]);
    let mg = g.unwrap();
    assert!(mg.clear);
    assert!(mg.jaw_blockers.is_empty());
    let f = mg.features;
    assert!(f.jaw_clearance_m > 0.0, "{f:?}");
    assert!((f.chord_width_m - 0.07).abs() < 0.01, "{f:?}");
    assert!((f.top_height_m - 0.05).abs() < 0.01, "{f:?}");
    assert!((f.mask_area_m2 - 0.07 * 0.16).abs() < 0.002, "{f:?}");
    assert!(f.roundness < 0.6 && f.valid_depth_fraction > 0.99, "{f:?}");
    assert_eq!(f.map_quality, Some(0.9f32 as f64));
    let p = mg.world;
    assert!(p.closing_axis_world().x.abs() > 0.99, "{p:?}");
    assert_eq!((p.opening_m, p.depth_m), (0.085, 0.03));
    assert!(
        (p.centre_world.x + 0.2).abs() < 0.01 && p.centre_world.y.abs() < 0.02,
        "{p:?}"
    );
    // The image grasp of the pictures lifts back to the same world grasp.
    let lifted = mg.grasp.lift(&obs, p.opening_m, p.depth_m).unwrap();
    assert!(
        (lifted.centre_world - p.centre_world).norm() < 1e-9,
        "{lifted:?}"
    );
    let turn = (lifted.yaw_rad - p.yaw_rad).rem_euclid(std::f64::consts::PI);
    assert!(
        turn.min(std::f64::consts::PI - turn) < 1e-6,
        "{lifted:?} {p:?}"
    );
    assert!(cover[1] < MAX_COVERED_FRACTION);
    // Too wide every way: a grasp is returned but marked infeasible.
    let (g, _, _) = grasp_of(vec![SceneBox::on_table(-0.2, 0.0, [0.16, 0.16, 0.05], A)]);
    let g = g.unwrap();
    assert!(
        !g.clear && g.features.width_margin_m < 0.0,
        "{:?}",
        g.features
    );
    // A taller box right beside both long sides leaves no room for a jaw.
    let (g, _, _) = grasp_of(vec![
        SceneBox::on_table(-0.2, 0.0, [0.07, 0.16, 0.05], A),
        SceneBox::on_table(-0.27, 0.0, [0.06, 0.3, 0.1], B),
        SceneBox::on_table(-0.13, 0.0, [0.06, 0.3, 0.1], B),
    ]);
    let g = g.unwrap();
    assert!(
        !g.clear && g.features.jaw_clearance_m < 0.0,
        "{:?}",
        g.features
    );
    // The taller boxes share one mask (colour B): it is what blocks the jaws.
    assert_eq!(g.jaw_blockers, vec![2]);
}

#[test]
fn a_mask_under_another_item_counts_as_covered() {
    // The second box lies across the first one's middle, higher.
    let (_, cover, _) = grasp_of(vec![
        SceneBox::on_table(-0.2, 0.0, [0.07, 0.2, 0.04], A),
        SceneBox::from_corners([-0.26, -0.03, 0.04], [-0.14, 0.03, 0.08], B),
    ]);
    assert!(cover[1] >= MAX_COVERED_FRACTION, "{cover:?}");
    assert!(cover[2] < MAX_COVERED_FRACTION, "{cover:?}");
}

/// A red target box with a (blue) box lying across it; a green box elsewhere.
fn covered_target_scene() -> BoxScene {
    BoxScene {
        boxes: vec![
            SceneBox::on_table(-0.2, 0.0, [0.06, 0.14, 0.04], RED),
            SceneBox::from_corners([-0.26, -0.03, 0.04], [-0.14, 0.03, 0.08], A),
            SceneBox::on_table(0.2, 0.0, [0.07, 0.16, 0.081], B),
        ],
        target: None,
    }
}

fn target_masks(obs: &Observation) -> InstanceMasks {
    masks_by(obs, &[&[RED], &[A], &[B]])
}

fn perceive_covered_target() -> (Observation, Perception) {
    let s = covered_target_scene();
    let obs = s.render(&k(), &camera_above([0.0, 0.0, 0.8]));
    let masks = target_masks(&obs);
    let p =
        Perception::from_parts(&obs, masks, uniform_maps(&obs), &TargetColor::default()).unwrap();
    (obs, p)
}

#[test]
fn a_seen_but_covered_target_has_its_cover_removed_first() {
    let (_, p) = perceive_covered_target();
    assert!(p.detection.in_sight);
    assert!(!p.is_feasible(1), "the target lies under mask 2");
    assert_eq!(p.blockers_of(1), &[2]);
    assert!(p.is_feasible(2));
    let (label, reason) = target_choice(&p, TargetRule::Uncover, None).unwrap();
    assert_eq!(label, 2, "{reason}");
    assert!(reason.contains("remove mask 2"), "{reason}");
    // Algorithm 1 as written grasps the target anyway.
    assert_eq!(target_choice(&p, TargetRule::Paper, None).unwrap().0, 1);
}

#[test]
fn a_partly_hidden_target_has_its_blocker_removed_even_when_its_grasp_looks_feasible() {
    let (_, mut p) = perceive_covered_target();
    // As if the cover's edge had not been seen as covering the target.
    p.set_feasible(1, true);
    let seen = p.features_of(1).unwrap().mask_area_m2;
    // A box whose middle face is far larger than what the mask shows: partly hidden.
    let big = BoxDims::new([0.06, 0.3, 0.04]).unwrap();
    assert!(
        seen < PARTLY_HIDDEN_FRACTION * big.middle_face_m2(),
        "{seen}"
    );
    let (label, reason) = target_choice(&p, TargetRule::Uncover, Some(&big)).unwrap();
    assert_eq!(label, 2, "{reason}");
    assert!(reason.contains("partly hidden"), "{reason}");
    // A box the mask can show whole, or no box known: the feasible target is grasped.
    let small = BoxDims::new([0.02, 0.03, 0.02]).unwrap();
    assert_eq!(
        target_choice(&p, TargetRule::Uncover, Some(&small))
            .unwrap()
            .0,
        1
    );
    assert_eq!(target_choice(&p, TargetRule::Uncover, None).unwrap().0, 1);
}

#[test]
fn what_lies_on_a_blocker_comes_off_before_the_blocker() {
    // The target, a box across it, and a third box standing on that one.
    let s = BoxScene {
        boxes: vec![
            SceneBox::on_table(-0.2, 0.0, [0.06, 0.14, 0.04], RED),
            SceneBox::from_corners([-0.26, -0.03, 0.04], [-0.14, 0.03, 0.08], A),
            SceneBox::from_corners([-0.23, -0.02, 0.08], [-0.17, 0.02, 0.12], B),
        ],
        target: None,
    };
    let obs = s.render(&k(), &camera_above([0.0, 0.0, 0.8]));
    let masks = masks_by(&obs, &[&[RED], &[A], &[B]]);
    let p =
        Perception::from_parts(&obs, masks, uniform_maps(&obs), &TargetColor::default()).unwrap();
    assert!(p.blockers_of(1).contains(&2), "{:?}", p.blockers_of(1));
    assert!(!p.is_feasible(2), "the middle box has the third on it");
    assert_eq!(p.blockers_of(2), &[3]);
    assert!(p.is_feasible(3) && p.blockers_of(3).is_empty());
    let (label, reason) = target_choice(&p, TargetRule::Uncover, None).unwrap();
    assert_eq!(label, 3, "{reason}");
    assert!(reason.contains("it lies on blocker 2"), "{reason}");
}

/// The mask policy `name` (seed 1) grasps on the frame `obs` perceived as `p`.
fn choice_of(name: &str, b: &Belief, obs: &Observation, p: &Perception) -> Option<u16> {
    let d = by_name(name, 1)
        .unwrap()
        .decide(&Step {
            belief: b,
            observation: obs,
            perception: p,
        })
        .unwrap();
    chosen(&d)
}

#[test]
fn every_policy_removes_what_covers_a_seen_target() {
    let s = covered_target_scene();
    let b = belief(&s, Vec::new(), None);
    let obs = s.render(&k(), &camera_above([0.0, 0.0, 0.8]));
    let (_, p) = perceive_covered_target();
    for name in POLICY_NAMES {
        let expected = if name == "fusebot-paper" { 1 } else { 2 };
        assert_eq!(choice_of(name, &b, &obs, &p), Some(expected), "{name}");
    }
}

/// The covered target's frame with the target left out of every mask: the cover is mask 1,
/// the green box mask 2.
fn perceive_unmasked_target() -> Perception {
    let s = covered_target_scene();
    let obs = s.render(&k(), &camera_above([0.0, 0.0, 0.8]));
    let masks = masks_by(&obs, &[&[A], &[B]]);
    Perception::from_parts(&obs, masks, uniform_maps(&obs), &TargetColor::default()).unwrap()
}

#[test]
fn a_target_in_sight_outside_every_mask_has_what_lies_on_it_removed() {
    let p = perceive_unmasked_target();
    assert!(p.detection.in_sight);
    assert!(!p.target_located());
    assert_eq!(target_mask(&p), None);
    // The target's two visible ends, either side of the cover, centre on the box's middle.
    let c = p.target_centroid().unwrap();
    assert!((c[0] + 0.2).abs() < 0.01 && c[1].abs() < 0.01, "{c:?}");
    assert_eq!(p.masks_over_unmasked_target(), vec![1]);
    let (label, reason) = target_choice(&p, TargetRule::Uncover, None).unwrap();
    assert_eq!(label, 1, "{reason}");
    assert!(reason.contains("outside every mask"), "{reason}");
    assert!(reason.contains("remove mask 1"), "{reason}");
    // Algorithm 1 as written has no target mask to grasp: eq. 1 decides.
    assert_eq!(target_choice(&p, TargetRule::Paper, None), None);
    // Every policy with the target rule acts on the sighting, which is remembered.
    let s = covered_target_scene();
    let b = belief(&s, Vec::new(), None);
    let obs = s.render(&k(), &camera_above([0.0, 0.0, 0.8]));
    for name in POLICY_NAMES.iter().filter(|&&n| n != "fusebot-paper") {
        assert_eq!(choice_of(name, &b, &obs, &p), Some(1), "{name}");
    }
    let mut seen = TargetSighting::default();
    seen.update(&p);
    assert_eq!(seen.last_seen(), Some(c));
}

#[test]
fn a_target_in_sight_outside_every_mask_with_nothing_on_it_leaves_the_choice_to_the_policy() {
    // The red box stands alone at x = 0.2 m and no mask holds it.
    let s = scene(RED);
    let obs = s.render(&k(), &camera_above([0.0, 0.0, 0.8]));
    let masks = masks_by(&obs, &[&[A]]);
    let p =
        Perception::from_parts(&obs, masks, uniform_maps(&obs), &TargetColor::default()).unwrap();
    assert!(p.detection.in_sight && !p.target_located());
    assert!(p.masks_over_unmasked_target().is_empty());
    assert_eq!(target_choice(&p, TargetRule::Uncover, None), None);
    let c = p.target_centroid().unwrap();
    assert!((c[0] - 0.2).abs() < 0.01 && c[1].abs() < 0.01, "{c:?}");
    // A target in a mask is located; what lies on it is then the blockers' business.
    let (_, located) = perceive_covered_target();
    assert!(located.target_located());
    assert!(located.masks_over_unmasked_target().is_empty());
}

#[test]
fn a_search_splits_the_target_from_a_box_merged_into_its_mask_when_told_to() {
    // The red target (6 × 6 × 4 cm, the belief's target box) and a green box touching it at
    // the same height: no depth edge between them.
    let s = BoxScene {
        boxes: vec![
            SceneBox::from_corners([-0.06, -0.03, 0.0], [0.0, 0.03, 0.04], RED),
            SceneBox::from_corners([0.0, -0.03, 0.0], [0.1, 0.03, 0.04], B),
        ],
        target: None,
    };
    let b = belief(&s, Vec::new(), None);
    let obs = s.render(&k(), &camera_above([0.0, 0.0, 0.8]));
    let perceive = |split: bool| {
        let mut settings = VisionSettings::default();
        settings.segment.split_merged_target = split;
        Perceiver::new(settings, GraspEstimator::Analytic(Default::default()))
            .perceive(&obs, &b)
            .unwrap()
    };
    let merged = perceive(false);
    assert_eq!(merged.masks.count(), 1, "the segmenter merges the two tops");
    assert!(merged.target_split.is_none());
    let split = perceive(true);
    assert_eq!(split.masks.count(), 2);
    let report = split.target_split.as_ref().unwrap();
    assert_eq!((report.target, report.split_off.clone()), (1, vec![2]));
    assert!(
        split.target_test().contains("target mask 1"),
        "{}",
        split.target_test()
    );
    assert_eq!(target_mask(&split), Some(1));
    // The target's grasp is planned on the red box, not between the two.
    let g = split.planned_grasp(1).unwrap().grasp;
    assert!(
        (g.centre_world.x + 0.03).abs() < 0.01,
        "{:?}",
        g.centre_world
    );
    let m = merged.planned_grasp(1).unwrap().grasp;
    assert!(
        (m.centre_world.x + 0.03).abs() > 0.02,
        "{:?}",
        m.centre_world
    );
}

/// The covered target's scene with a wider cover (A) that hides the red box from above.
fn hidden_target_frame() -> (BoxScene, Observation, Perception) {
    let s = BoxScene {
        boxes: vec![
            SceneBox::on_table(-0.2, 0.0, [0.06, 0.06, 0.04], RED),
            SceneBox::from_corners([-0.25, -0.05, 0.04], [-0.15, 0.05, 0.08], A),
            SceneBox::on_table(0.2, 0.0, [0.07, 0.16, 0.081], B),
        ],
        target: None,
    };
    let obs = s.render(&k(), &camera_above([-0.2, 0.0, 0.8]));
    let masks = masks_by(&obs, &[&[A], &[B]]);
    let p =
        Perception::from_parts(&obs, masks, uniform_maps(&obs), &TargetColor::default()).unwrap();
    (s, obs, p)
}

#[test]
fn a_target_seen_before_and_now_hidden_has_what_lies_where_it_was_seen_removed() {
    let (_, _, p) = hidden_target_frame();
    assert!(!p.detection.in_sight);
    let dims = BoxDims::new([0.06, 0.06, 0.04]).unwrap();
    let seen = Some([-0.2, 0.0]);
    assert_eq!(p.masks_near([-0.2, 0.0], 0.02), vec![1]);
    let (label, reason) = sighting_choice(&p, TargetRule::Uncover, seen, Some(&dims)).unwrap();
    assert_eq!(label, 1, "{reason}");
    assert!(
        reason.starts_with("target out of sight, last seen at (-0.200, 0.000) m"),
        "{reason}"
    );
    // Never seen, seen where the table now shows, or Algorithm 1 as written: no choice.
    assert_eq!(
        sighting_choice(&p, TargetRule::Uncover, None, Some(&dims)),
        None
    );
    assert_eq!(
        sighting_choice(&p, TargetRule::Uncover, Some([0.0, 0.15]), Some(&dims)),
        None
    );
    assert_eq!(
        sighting_choice(&p, TargetRule::Paper, seen, Some(&dims)),
        None
    );
    // A target in sight is the target rule's.
    let (_, in_sight) = perceive_covered_target();
    assert_eq!(
        sighting_choice(&in_sight, TargetRule::Uncover, seen, Some(&dims)),
        None
    );
}

#[test]
fn every_policy_with_the_target_rule_removes_what_hides_a_target_it_saw() {
    let (s, obs, p) = hidden_target_frame();
    let mut b = belief(&s, Vec::new(), None);
    assert_eq!(b.target_sighting().last_seen(), None);
    // An earlier frame showed the target's ends either side of a narrower cover.
    let (_, earlier) = perceive_covered_target();
    b.record_sighting(&earlier);
    let c = b.target_sighting().last_seen().unwrap();
    assert!((c[0] + 0.2).abs() < 0.01 && c[1].abs() < 0.01, "{c:?}");
    // A frame without the target keeps the sighting.
    b.record_sighting(&p);
    assert_eq!(b.target_sighting().last_seen(), Some(c));
    for name in POLICY_NAMES {
        let choice = choice_of(name, &b, &obs, &p);
        if name == "fusebot-paper" {
            continue;
        }
        assert_eq!(choice, Some(1), "{name}");
    }
}

#[test]
fn every_policy_name_round_trips_and_every_fusebot_variant_has_its_own_name() {
    for name in POLICY_NAMES {
        assert_eq!(by_name(name, 1).unwrap().name(), name);
    }
    let mut names = std::collections::BTreeSet::new();
    for target_rule in [TargetRule::Paper, TargetRule::Uncover] {
        for tau_rule in [TauRule::Paper, TauRule::default()] {
            for look_from_home in [false, true] {
                let f = FuseBot {
                    target_rule,
                    tau_rule,
                    look_from_home,
                    ..FuseBot::default()
                };
                assert_eq!(f.looks_from_home_for_target(), look_from_home);
                names.insert(f.name());
            }
        }
    }
    assert_eq!(names.len(), 8, "{names:?}");
    assert!(by_name("fusebot", 1).unwrap().looks_from_home_for_target());
    assert!(
        !by_name("fusebot-one-view", 1)
            .unwrap()
            .looks_from_home_for_target()
    );
    assert!(!by_name("xray", 1).unwrap().looks_from_home_for_target());
}

/// The perception of `obs` with uniform grasp maps, with the masks whose grasp repeats one of
/// `b`'s failed grasps ruled out when `b` avoids repeats (as the search loop does).
fn perceive_remembering(obs: &Observation, b: &Belief) -> Perception {
    let mut p = Perception::from_parts(obs, masks(obs), uniform_maps(obs), &TargetColor::default())
        .unwrap();
    if b.avoids_repeated_grasps() {
        p.rule_out_repeats(b.failed_grasps());
    }
    p
}

/// With the memory on, X-Ray's largest-sum rule passes over a mask whose grasp just failed,
/// and without it takes the same mask again.
#[test]
fn xray_does_not_repeat_a_failed_grasp_while_the_memory_is_on() {
    let s = scene(B);
    let obs = s.render(&k(), &camera_above([0.0, 0.0, 0.8]));
    let decide = |b: &Belief| {
        let p = perceive_remembering(&obs, b);
        by_name("xray", 1)
            .unwrap()
            .decide(&Step {
                belief: b,
                observation: &obs,
                perception: &p,
            })
            .unwrap()
    };
    for memory in [true, false] {
        let mut b = belief(&s, Vec::new(), None).with_repeat_avoidance(memory);
        let first = decide(&b);
        let g = *first.grasp().unwrap();
        b.record_grasp_outcome(&g, false);
        let second = decide(&b);
        if memory {
            assert_ne!(chosen(&second), g.label, "{}", second.reason);
        } else {
            assert_eq!(chosen(&second), g.label, "{}", second.reason);
        }
    }
}

/// A grasp that lifted nothing is not planned again on the unchanged scene while the memory is
/// on: its mask counts as infeasible and FuseBot takes the other, equally likely pile; lifting
/// anything forgets it.
#[test]
fn a_failed_grasp_is_not_repeated_until_something_is_lifted() {
    let s = scene(B);
    let obs = s.render(&k(), &camera_above([0.0, 0.0, 0.8]));
    let perceive = |b: &Belief| perceive_remembering(&obs, b);
    let decide_on = |b: &Belief, p: &Perception| {
        let mut f = FuseBot {
            move_camera: false,
            ..FuseBot::default()
        };
        f.decide(&Step {
            belief: b,
            observation: &obs,
            perception: p,
        })
        .unwrap()
    };
    let mut b = belief(&s, Vec::new(), None).with_repeat_avoidance(true);
    let p = perceive(&b);
    assert!(p.repeats_ruled_out.is_empty());
    let first = decide_on(&b, &p);
    let g = *first.grasp().unwrap();
    let failed = g.label.unwrap();
    b.record_grasp_outcome(&g, false);
    assert_eq!(b.failed_grasps().attempts().len(), 1);
    let p = perceive(&b);
    assert_eq!(p.repeats_ruled_out, vec![failed]);
    assert!(!p.is_feasible(failed));
    assert_eq!(p.grasp_quality(failed), 0.0);
    let second = decide_on(&b, &p);
    assert_ne!(chosen(&second), Some(failed), "{}", second.reason);
    // Without the memory the same failure changes nothing.
    let mut off = belief(&s, Vec::new(), None);
    off.record_grasp_outcome(&g, false);
    assert!(perceive(&off).repeats_ruled_out.is_empty());
    // Something lifted: the pile changed, the failure is forgotten.
    b.record_grasp_outcome(&g, true);
    assert!(perceive(&b).repeats_ruled_out.is_empty());
}

/// The default perception pipeline with the analytic grasp maps (no network weights).
fn analytic_perceiver() -> Perceiver {
    Perceiver::new(
        VisionSettings::default(),
        GraspEstimator::Analytic(Default::default()),
    )
}

/// A grasp-success model for tests that reads only the repeat flag: a first attempt lifts in
/// 0.8, a repeat of a failure in 0.1.
#[derive(Debug)]
struct RepeatModel;

impl crate::grasp_success::SuccessPredictor for RepeatModel {
    fn predict(&self, f: &crate::grasp_success::GraspFeatures) -> f64 {
        if f.repeats_failure { 0.1 } else { 0.8 }
    }

    fn name(&self) -> String {
        "repeat".into()
    }
}

/// The robot's memory of its failed grasps reaches the grasp model whether or not repeats are
/// ruled out: a mask whose grasp repeats a failure has `repeats_failure` set, and a calibrated
/// `g_i` that reads it; lifting anything forgets it.
#[test]
fn a_grasp_that_repeats_a_failure_is_marked_for_the_grasp_model() {
    let s = scene(B);
    let obs = s.render(&k(), &camera_above([0.0, 0.0, 0.8]));
    let perceiver = analytic_perceiver()
        .with_scoring(GraspScoring::Calibrated(std::sync::Arc::new(RepeatModel)));
    let mut b = belief(&s, Vec::new(), None);
    let p = perceiver.perceive(&obs, &b).unwrap();
    let labels: Vec<u16> = (1..=p.masks.count() as u16).collect();
    assert!(labels.len() >= 2, "{labels:?}");
    assert!(
        labels
            .iter()
            .all(|&l| !p.features_of(l).unwrap().repeats_failure)
    );
    let g = p.planned_grasp(labels[0]).unwrap();
    assert!((p.grasp_quality(labels[0]) - 0.8).abs() < 1e-6);
    b.record_grasp_outcome(&g, false);
    let p = perceiver.perceive(&obs, &b).unwrap();
    let repeated: Vec<u16> = labels
        .iter()
        .copied()
        .filter(|&l| p.features_of(l).unwrap().repeats_failure)
        .collect();
    assert_eq!(repeated, vec![labels[0]]);
    assert!((p.grasp_quality(labels[0]) - 0.1).abs() < 1e-6);
    assert!((p.grasp_quality(labels[1]) - 0.8).abs() < 1e-6);
    // Nothing is ruled out: the memory only informs the model here.
    assert!(p.repeats_ruled_out.is_empty());
    // Not knowing whether the gripper held anything, the repeat is not an unheld one.
    assert!(!p.features_of(labels[0]).unwrap().repeats_unheld_failure);
    b.record_grasp_outcome(&g, true);
    let p = perceiver.perceive(&obs, &b).unwrap();
    assert!(!p.features_of(labels[0]).unwrap().repeats_failure);
    // A failure in which the gripper closed on nothing is repeated as an unheld one; a slip
    // (held, then lost) is not.
    for (held, unheld) in [(Some(false), true), (Some(true), false)] {
        let mut b = belief(&s, Vec::new(), None);
        b.record_grasp_report(&g, false, held);
        let f = *perceiver
            .perceive(&obs, &b)
            .unwrap()
            .features_of(labels[0])
            .unwrap();
        assert!(f.repeats_failure, "{held:?}");
        assert_eq!(f.repeats_unheld_failure, unheld, "{held:?}");
    }
}

/// With replanning on, a mask whose grasp closed on nothing is given another grasp of the
/// same mask, one that repeats no such failure; a slip is tried again as it was, and with
/// replanning off every grasp is planned as before.
#[test]
fn a_grasp_that_held_nothing_is_replanned_on_the_same_mask() {
    let s = scene(B);
    let obs = s.render(&k(), &camera_above([0.0, 0.0, 0.8]));
    let perceiver = analytic_perceiver();
    let fresh = perceiver
        .perceive(&obs, &belief(&s, Vec::new(), None))
        .unwrap();
    let labels: Vec<u16> = (1..=fresh.masks.count() as u16).collect();
    assert!(labels.len() >= 2, "{labels:?}");
    let failed = fresh.planned_grasp(labels[0]).unwrap();
    let other = fresh.planned_grasp(labels[1]).unwrap();
    let planned = |held: Option<bool>, replan: bool| {
        let mut b = belief(&s, Vec::new(), None).with_unheld_replanning(replan);
        assert_eq!(b.replans_unheld_repeats(), replan);
        b.record_grasp_report(&failed, false, held);
        let p = perceiver.perceive(&obs, &b).unwrap();
        let f = *p.features_of(labels[0]).unwrap();
        let g = p.planned_grasp(labels[0]).unwrap();
        assert_eq!(p.planned_grasp(labels[1]).unwrap().grasp, other.grasp);
        (g, f, p.is_feasible(labels[0]), b)
    };
    let (g, f, feasible, b) = planned(Some(false), true);
    let memory = b.failed_grasps();
    assert!(!memory.repeats_unheld(&g.grasp.centre_world, g.grasp.yaw_rad));
    assert!(memory.repeats_unheld(&failed.grasp.centre_world, failed.grasp.yaw_rad));
    assert_ne!(g.grasp, failed.grasp);
    assert_eq!(g.label, Some(labels[0]));
    assert!(feasible, "the box can be taken another way");
    assert!(!f.repeats_unheld_failure);
    // A slip, or replanning off: the same grasp, marked as the repeat it is.
    for (held, replan, unheld) in [(Some(true), true, false), (Some(false), false, true)] {
        let (g, f, ..) = planned(held, replan);
        assert_eq!(g.grasp, failed.grasp, "{held:?} {replan}");
        assert!(f.repeats_failure);
        assert_eq!(f.repeats_unheld_failure, unheld, "{held:?} {replan}");
    }
}

#[test]
fn a_tagged_item_in_a_mask_is_recognised_as_that_item() {
    let s = scene(B);
    // A1's estimate is 2 cm under box A's top (8.1 cm): on that item. A2's is 10 cm above box
    // B's top: no item under it is the one it names.
    let tags = vec![tag("A1", -0.2, 0.0, 0.06), tag("A2", 0.2, 0.0, 0.18)];
    let b = belief(&s, tags.clone(), None);
    let obs = s.render(&k(), &camera_above([0.0, 0.0, 0.8]));
    let m = masks(&obs);
    assert_eq!(
        identify_tagged_masks(&obs, &m, &b),
        vec![(1, Epc("A1".into()))]
    );
    // The target's own tag names no other item.
    let b = belief(&s, tags.clone(), Some(Epc("A1".into())));
    assert!(identify_tagged_masks(&obs, &m, &b).is_empty());
    // The planner says which masks it recognised.
    let b = belief(&s, tags, None);
    let d = decide(&mut Lookahead::default(), &s, &b);
    assert!(d.reason.contains("tagged masks 1=A1"), "{}", d.reason);
    assert!(
        d.reason.starts_with("lookahead: search under mask"),
        "{}",
        d.reason
    );
}

#[test]
fn lookahead_goes_to_the_untagged_pile_first() {
    let s = scene(B);
    let b = belief(&s, tags_all_over_the_first_pile(), None);
    let d = decide(&mut Lookahead::default(), &s, &b);
    assert_eq!(chosen(&d), Some(2), "{d:?}");
}

/// The colour of the plate on top of [`stack_beside_an_easy_box`]'s stack.
const STACK_TOP: [u8; 3] = [200, 200, 40];

/// A tall stack at x = −0.2 m (a 16 cm plate, 6 cm thick, on a 14 cm block, 8 cm high: the plate
/// is wider than the gripper opens, and it lies on the block) beside one easy 7 cm box at
/// x = +0.2 m, 8.1 cm high.
fn stack_beside_an_easy_box() -> BoxScene {
    BoxScene {
        boxes: vec![
            SceneBox::on_table(-0.2, 0.0, [0.14, 0.14, 0.08], A),
            SceneBox::from_corners([-0.28, -0.08, 0.08], [-0.12, 0.08, 0.14], STACK_TOP),
            SceneBox::on_table(0.2, 0.0, [0.07, 0.16, 0.081], B),
        ],
        target: None,
    }
}

/// [`stack_beside_an_easy_box`] seen from above: its frame and its perception, with the block
/// as mask 1, the easy box as mask 2 and the plate as mask 3.
fn stack_frame() -> (Observation, Perception) {
    let obs = stack_beside_an_easy_box().render(&k(), &camera_above([0.0, 0.0, 0.8]));
    let m = masks_by(&obs, &[&[A], &[B], &[STACK_TOP]]);
    let p = Perception::from_parts(&obs, m, uniform_maps(&obs), &TargetColor::default()).unwrap();
    (obs, p)
}

#[test]
fn lookahead_searches_beside_a_hard_stack_where_the_greedy_score_goes_under_it() {
    let s = stack_beside_an_easy_box();
    let b = belief(&s, Vec::new(), None);
    let (obs, p) = stack_frame();
    let m = &p.masks;
    let (dist, _) = b.distribution().unwrap();
    let scores = mask_scores(
        m,
        &crate::world_points::WorldPoints::of(&obs),
        dist,
        DEFAULT_GAMMA,
    )
    .unwrap();
    let score = |l: u16| scores.iter().find(|s| s.label == l).unwrap().score;
    // The greedy score (eq. 1) is highest on the plate: the most hidden volume lies under the
    // stack. Its grasp is infeasible (too wide), and the block under it is covered.
    let greedy = (1..=3)
        .max_by(|&x, &y| score(x).total_cmp(&score(y)))
        .unwrap();
    assert_eq!(
        greedy,
        3,
        "eq. 1 scores {:?}",
        [score(1), score(2), score(3)]
    );
    assert!(!p.is_feasible(3) && p.is_feasible(2));
    assert!(p.blockers_of(1).contains(&3), "{:?}", p.blockers_of(1));
    let step = Step {
        belief: &b,
        observation: &obs,
        perception: &p,
    };
    let d = Lookahead::default().decide(&step).unwrap();
    assert_eq!(chosen(&d), Some(2), "{}", d.reason);
    assert!(d.reason.contains("search under mask 2"), "{}", d.reason);
}

#[test]
fn lookahead_takes_its_settings() {
    // With every grasp assumed to lift (a floor of 1), expected actions are counts of removals
    // and the planner goes where the mass is, the plate; by default it goes beside it.
    let s = stack_beside_an_easy_box();
    let b = belief(&s, Vec::new(), None);
    let (obs, p) = stack_frame();
    let step = Step {
        belief: &b,
        observation: &obs,
        perception: &p,
    };
    let mut by_default = by_name_with("lookahead", 0, &PolicySettings::default()).unwrap();
    assert_eq!(chosen(&by_default.decide(&step).unwrap()), Some(2));
    let settings = PolicySettings {
        lookahead_min_success: 1.0,
        ..PolicySettings::default()
    };
    let mut p = by_name_with("lookahead", 0, &settings).unwrap();
    assert_eq!(p.name(), "lookahead");
    let d = p.decide(&step).unwrap();
    assert_eq!(chosen(&d), Some(3), "{}", d.reason);
}

/// A grasp-success model for tests: small masks lift (0.9), large ones seldom (0.2).
#[derive(Debug)]
struct AreaModel;

impl crate::grasp_success::SuccessPredictor for AreaModel {
    fn predict(&self, f: &crate::grasp_success::GraspFeatures) -> f64 {
        if f.mask_area_m2 > 0.004 { 0.2 } else { 0.9 }
    }

    fn name(&self) -> String {
        "area".into()
    }
}

#[test]
fn lookahead_uncovers_a_seen_target_by_its_cheapest_blocker_where_the_shared_rule_takes_the_nearest()
 {
    // The target with a large box across its middle (nearest, lifting in 0.2 by the model) and
    // a small one on its end (lifting in 0.9).
    let s = BoxScene {
        boxes: vec![
            SceneBox::on_table(-0.2, 0.0, [0.06, 0.14, 0.04], RED),
            SceneBox::from_corners([-0.26, -0.03, 0.04], [-0.14, 0.03, 0.08], A),
            SceneBox::from_corners([-0.22, 0.055, 0.04], [-0.18, 0.095, 0.08], B),
        ],
        target: None,
    };
    let obs = s.render(&k(), &camera_above([0.0, 0.0, 0.8]));
    let masks = masks_by(&obs, &[&[RED], &[A], &[B]]);
    let scoring = GraspScoring::Calibrated(std::sync::Arc::new(AreaModel));
    let p = Perception::from_parts_scored(
        &obs,
        masks,
        uniform_maps(&obs),
        &TargetColor::default(),
        &scoring,
    )
    .unwrap();
    assert_eq!(p.blockers_of(1), &[2, 3]);
    assert!(p.blockers_of(2).is_empty() && p.blockers_of(3).is_empty());
    assert!(p.is_feasible(2) && p.is_feasible(3));
    assert!(p.grasp_quality(2) < 0.3 && p.grasp_quality(3) > 0.8);
    let b = belief(&s, Vec::new(), None);
    let step = Step {
        belief: &b,
        observation: &obs,
        perception: &p,
    };
    let shared = by_name("lookahead-shared-uncover", 0)
        .unwrap()
        .decide(&step)
        .unwrap();
    assert_eq!(chosen(&shared), Some(2), "{}", shared.reason);
    assert!(
        shared.reason.contains("nearest blocker"),
        "{}",
        shared.reason
    );
    let planned = by_name("lookahead", 0).unwrap().decide(&step).unwrap();
    assert_eq!(chosen(&planned), Some(3), "{}", planned.reason);
    assert!(
        planned
            .reason
            .contains("remove mask 3 (lookahead: the cheapest, 1.11 expected actions)"),
        "{}",
        planned.reason
    );
    // FuseBot keeps the shared preference.
    assert_eq!(choice_of("fusebot", &b, &obs, &p), Some(2));
}
