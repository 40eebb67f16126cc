//! The per-voxel integrator (`VisibilityMap::integrate`) against the per-ray reference
//! (`VisibilityMap::integrate_by_rays`, OctoMap's traversal) on frames of every kind: looking
//! down and oblique, near and far, lattice-aligned and not, with holes and truncated rays.

use fusebot_core::example::{BoxScene, SceneBox, example_scan};
use fusebot_core::image::DepthImage;
use fusebot_core::map::VisibilityMap;
use fusebot_core::{CameraPose, GridSpec, Intrinsics, Observation};
use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};

/// Both maps after integrating `frames` each way, checking which path `integrate` took and that
/// the frames' statistics agree (the free count only when `same_free`).
fn both(
    spec: GridSpec,
    frames: &[Observation],
    max_range: f64,
    expect_traced: bool,
    same_free: bool,
) -> (VisibilityMap, VisibilityMap) {
    let mut fast = VisibilityMap::new(spec);
    let mut slow = VisibilityMap::new(spec);
    for f in frames {
        let a = fast.integrate(f, max_range);
        let b = slow.integrate_by_rays(f, max_range);
        assert_eq!(a.traced_rays, expect_traced, "path taken by integrate");
        assert!(b.traced_rays);
        assert_eq!(
            (a.rays, a.truncated, a.surface_voxels),
            (b.rays, b.truncated, b.surface_voxels)
        );
        if same_free {
            assert_eq!(a.free_voxels, b.free_voxels);
        }
    }
    (fast, slow)
}

/// Asserts that every voxel has the same class in both maps; returns how many were observed.
fn assert_same_classes(spec: GridSpec, frames: &[Observation], max_range: f64) -> usize {
    let (fast, slow) = both(spec, frames, max_range, false, true);
    let (ca, cb) = (fast.classes(), slow.classes());
    for (i, (a, b)) in ca.as_slice().iter().zip(cb.as_slice()).enumerate() {
        assert_eq!(
            a,
            b,
            "voxel {:?}: per voxel {a}, per ray {b}",
            spec.unflat(i)
        );
    }
    cb.as_slice().iter().filter(|&&c| c != 0).count()
}

/// Boxes in two piles from a seeded LCG.
fn piles(seed: u64, n: usize) -> BoxScene {
    let mut s = seed;
    let mut rnd = || {
        s = s
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (s >> 11) as f64 / (1u64 << 53) as f64
    };
    let mut boxes = Vec::new();
    for i in 0..n {
        let pile = if i % 2 == 0 {
            (-0.12, -0.05)
        } else {
            (0.15, 0.08)
        };
        let (cx, cy) = (pile.0 + 0.2 * (rnd() - 0.5), pile.1 + 0.2 * (rnd() - 0.5));
        let (hx, hy, hz) = (
            0.02 + 0.05 * rnd(),
            0.02 + 0.05 * rnd(),
            0.01 + 0.03 * rnd(),
        );
        let z0 = 0.06 * rnd() * (i / 2 % 4) as f64;
        let mut b = SceneBox::from_corners(
            [cx - hx, cy - hy, z0],
            [cx + hx, cy + hy, z0 + 2.0 * hz],
            [120, 120, 120],
        );
        b.yaw = rnd() * 3.0;
        boxes.push(b);
    }
    BoxScene {
        boxes,
        target: None,
    }
}

/// A camera at `eye` looking at `at` (world, metres).
fn look_at(eye: [f64; 3], at: [f64; 3]) -> CameraPose {
    // nalgebra's face_towards points +z at the target; image y must point away from world +z.
    let iso = Isometry3::face_towards(
        &Point3::from(eye),
        &Point3::from(at),
        &Vector3::new(0.0, 0.0, -1.0),
    );
    CameraPose::from_isometry(iso)
}

#[test]
fn frames_from_above_agree() {
    let k = Intrinsics::d415_default();
    let scene = piles(3, 30);
    let spec = GridSpec::from_bounds([-0.5, -0.5, -0.025], [0.5, 0.5, 0.4], 0.025).unwrap();
    let frames: Vec<_> = [
        [0.0031, 0.0017, 0.7],
        [0.1337, -0.2093, 0.6],
        [-0.3011, 0.2049, 0.9],
    ]
    .iter()
    .map(|&c| scene.render(&k, &CameraPose::looking_down(Vector3::from(c))))
    .collect();
    for res in [0.025, 0.01] {
        let spec = GridSpec::from_bounds(spec.min(), spec.max(), res).unwrap();
        let observed = assert_same_classes(spec, &frames, 2.0);
        assert!(observed > spec.len() / 10, "{observed} of {}", spec.len());
    }
}

#[test]
fn oblique_frames_with_holes_and_truncation_agree() {
    let k = Intrinsics::pinhole(320, 240, 300.0, 300.0, 160.2, 119.7);
    let scene = piles(11, 24);
    let spec = GridSpec::from_bounds([-0.45, -0.4, 0.0], [0.45, 0.4, 0.3], 0.02).unwrap();
    let mut frames = Vec::new();
    for eye in [[0.6, 0.1, 0.5], [-0.2, -0.7, 0.45], [0.05, 0.4, 0.8]] {
        let mut f = scene.render(&k, &look_at(eye, [0.0, 0.0, 0.05]));
        // Holes: a stripe of invalid depth and scattered NaNs.
        for v in 100..110 {
            for u in 0..320 {
                f.depth.set(u, v, 0.0);
            }
        }
        for i in (0..320 * 240).step_by(97) {
            f.depth.set(i % 320, i / 320, f32::NAN);
        }
        frames.push(f);
    }
    let f = VisibilityMap::new(spec).integrate(&frames[2], 0.75);
    assert!(
        f.truncated > 1000,
        "the far frame must have truncated rays: {f:?}"
    );
    let observed = assert_same_classes(spec, &frames, 0.75);
    assert!(observed > 1000, "{observed}");
}

#[test]
fn lattice_aligned_box_agrees() {
    // Box faces, the table and the camera's x and y all on voxel faces.
    let spec = GridSpec::from_bounds([0.3, 0.3, -0.025], [0.7, 0.7, 0.2], 0.025).unwrap();
    let boxes = vec![
        SceneBox::on_table(0.5, 0.5, [0.2, 0.2, 0.1125], [9, 9, 9]),
        SceneBox::on_table(0.375, 0.625, [0.05, 0.1, 0.075], [9, 9, 9]),
    ];
    let scene = BoxScene {
        boxes,
        target: None,
    };
    let k = Intrinsics::d415_default();
    let frames =
        [2.0, 0.5].map(|z| scene.render(&k, &CameraPose::looking_down(Vector3::new(0.5, 0.5, z))));
    // End points on the table plane z = 0, a voxel face, are where the traversal's accumulated
    // rounding may step one voxel past the end; that voxel lies below the table, so the
    // uncertainty C, and every class at or above the table, still agree.
    let (fast, slow) = both(spec, &frames, 3.0, false, false);
    assert_eq!(fast.uncertainty().as_slice(), slow.uncertainty().as_slice());
    let (ca, cb) = (fast.classes(), slow.classes());
    for v in spec.voxels().filter(|v| !spec.layer_below_table(v.iz)) {
        assert_eq!(ca.get(v), cb.get(v), "voxel {v:?}");
    }
}

#[test]
fn example_scan_agrees() {
    let ex = example_scan(1);
    assert_same_classes(ex.config.workspace, &ex.observations, 2.0);
}

#[test]
fn a_camera_inside_the_workspace_falls_back_to_rays() {
    let scene = piles(5, 10);
    let spec = GridSpec::from_bounds([-0.5, -0.5, 0.0], [0.5, 0.5, 1.0], 0.05).unwrap();
    let pose = CameraPose::from_isometry(Isometry3::from_parts(
        Translation3::new(0.0, 0.0, 0.6),
        UnitQuaternion::from_axis_angle(&Vector3::x_axis(), 2.6),
    ));
    let f = scene.render(&Intrinsics::d415_default(), &pose);
    let (fast, slow) = both(spec, &[f], 2.0, true, true);
    assert_eq!(fast.classes().as_slice(), slow.classes().as_slice());
}

#[test]
fn an_empty_or_invalid_frame_marks_nothing() {
    let spec = GridSpec::from_bounds([-0.2, -0.2, 0.0], [0.2, 0.2, 0.2], 0.02).unwrap();
    let pose = CameraPose::looking_down(Vector3::new(0.0031, 0.0017, 0.6));
    let empty = Observation {
        depth: DepthImage::new(0, 0, Vec::new()).unwrap(),
        color: None,
        intrinsics: Intrinsics::pinhole(0, 0, 300.0, 300.0, 0.0, 0.0),
        pose,
    };
    let holes = Observation {
        depth: DepthImage::new(4, 3, [0.0, f32::NAN, -1.0, f32::INFINITY].repeat(3)).unwrap(),
        color: None,
        intrinsics: Intrinsics::pinhole(4, 3, 3.0, 3.0, 1.5, 1.0),
        pose,
    };
    for f in [empty, holes] {
        let mut map = VisibilityMap::new(spec);
        let s = map.integrate(&f, 2.0);
        assert_eq!((s.rays, s.surface_voxels, s.free_voxels), (0, 0, 0));
        assert_eq!(map.class_counts()[0], spec.len());
    }
}

/// The frame seen through a mirrored model: image flipped left-right (and/or up-down) with the
/// focal length negated, so every pixel keeps its ray.
fn mirrored(f: &Observation, flip_u: bool, flip_v: bool) -> Observation {
    let (w, h) = (f.depth.width(), f.depth.height());
    let mut depth = DepthImage::empty(w, h);
    for v in 0..h {
        for u in 0..w {
            let (su, sv) = (
                if flip_u { w - 1 - u } else { u },
                if flip_v { h - 1 - v } else { v },
            );
            depth.set(u, v, f.depth.at(su, sv));
        }
    }
    let k = &f.intrinsics;
    let (fx, ppx) = if flip_u {
        (-k.fx, (w - 1) as f64 - k.ppx)
    } else {
        (k.fx, k.ppx)
    };
    let (fy, ppy) = if flip_v {
        (-k.fy, (h - 1) as f64 - k.ppy)
    } else {
        (k.fy, k.ppy)
    };
    Observation {
        depth,
        color: None,
        intrinsics: Intrinsics::pinhole(w, h, fx, fy, ppx, ppy),
        pose: f.pose,
    }
}

#[test]
fn a_mirrored_camera_model_gives_the_same_map() {
    let k = Intrinsics::pinhole(160, 120, 150.0, 150.0, 80.3, 59.6);
    let scene = piles(7, 16);
    let spec = GridSpec::from_bounds([-0.4, -0.4, 0.0], [0.4, 0.4, 0.3], 0.02).unwrap();
    let f = scene.render(&k, &look_at([0.31, -0.22, 0.7], [0.0, 0.0, 0.0]));
    let mut plain = VisibilityMap::new(spec);
    plain.integrate(&f, 2.0);
    for (fu, fv) in [(true, false), (false, true), (true, true)] {
        let m = mirrored(&f, fu, fv);
        assert_same_classes(spec, std::slice::from_ref(&m), 2.0);
        let mut map = VisibilityMap::new(spec);
        map.integrate(&m, 2.0);
        assert_eq!(
            map.classes().as_slice(),
            plain.classes().as_slice(),
            "flip u {fu}, flip v {fv}"
        );
    }
}

#[test]
fn a_pose_or_model_with_nan_marks_nothing_and_does_not_panic() {
    let spec = GridSpec::from_bounds([-0.2, -0.2, 0.0], [0.2, 0.2, 0.2], 0.02).unwrap();
    let scene = piles(9, 6);
    let k = Intrinsics::pinhole(64, 48, 60.0, 60.0, 31.7, 23.2);
    let good = scene.render(
        &k,
        &CameraPose::looking_down(Vector3::new(0.0031, 0.0017, 0.6)),
    );
    let mut bad_pose = good.clone();
    bad_pose.pose = CameraPose::looking_down(Vector3::new(f64::NAN, 0.0017, 0.6));
    let mut bad_model = good.clone();
    bad_model.intrinsics = Intrinsics::pinhole(64, 48, f64::NAN, 60.0, 31.7, 23.2);
    for f in [bad_pose, bad_model] {
        let mut a = VisibilityMap::new(spec);
        let mut b = VisibilityMap::new(spec);
        let (sa, sb) = (a.integrate(&f, 2.0), b.integrate_by_rays(&f, 2.0));
        assert!(sa.traced_rays);
        assert_eq!((sa.surface_voxels, sa.free_voxels), (0, 0));
        assert_eq!(sa, sb);
    }
}
