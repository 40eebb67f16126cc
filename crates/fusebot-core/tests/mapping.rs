//! End-to-end properties of the RF-Visual mapping on analytic scenes.

use fusebot_core::example::{BoxScene, SceneBox, example_scan};
use fusebot_core::io::TargetSpec;
use fusebot_core::map::{VisibilityMap, VoxelClass};
use fusebot_core::occupancy::convolution::{convolve_direct, convolve_fft};
use fusebot_core::occupancy::{
    DistributionMode, RfKernelModel, compute_distribution, compute_distribution_with, target_kernel,
};
use fusebot_core::{
    BoxDims, CameraPose, Catalog, CatalogItem, Epc, GridSpec, Intrinsics, TagEstimate, VoxelIndex,
};
use nalgebra::{Point3, Vector3};

/// A 0.2 m × 0.2 m box, 0.1125 m tall, centred under a camera 2 m above the table.
fn box_under_camera() -> (GridSpec, VisibilityMap) {
    let spec = GridSpec::from_bounds([0.3, 0.3, -0.025], [0.7, 0.7, 0.2], 0.025).unwrap();
    let scene = BoxScene {
        boxes: vec![SceneBox::from_corners(
            [0.4, 0.4, 0.0],
            [0.6, 0.6, 0.1125],
            [9, 9, 9],
        )],
        target: None,
    };
    let k = Intrinsics::d415_default();
    let obs = scene.render(&k, &CameraPose::looking_down(Vector3::new(0.5, 0.5, 2.0)));
    let mut map = VisibilityMap::new(spec);
    map.integrate(&obs, 3.0);
    (spec, map)
}

#[test]
fn box_shadow_is_unobserved_and_everything_else_observed() {
    let (spec, map) = box_under_camera();
    let c = map.uncertainty();
    // Under the top face: x, y in [0.4, 0.6) → voxels 4..12; z in [0, 0.1) → voxels 1..5.
    for v in spec.voxels() {
        let inside = (4..12).contains(&v.ix) && (4..12).contains(&v.iy) && (1..5).contains(&v.iz);
        let want = if inside { 1.0 } else { 0.0 };
        assert_eq!(*c.get(v), want, "voxel {v:?} centre {:?}", spec.centre(v));
    }
    // The top face's layer is surface, the air above it free, the table layer beside it surface.
    assert_eq!(
        map.class_at(spec.flat(VoxelIndex {
            ix: 6,
            iy: 6,
            iz: 5
        })),
        VoxelClass::Surface
    );
    assert_eq!(
        map.class_at(spec.flat(VoxelIndex {
            ix: 6,
            iy: 6,
            iz: 7
        })),
        VoxelClass::Free
    );
    assert_eq!(
        map.class_at(spec.flat(VoxelIndex {
            ix: 1,
            iy: 1,
            iz: 1
        })),
        VoxelClass::Surface
    );
    // Below the table (z < 0) is never a candidate even though it is unobserved.
    assert_eq!(
        map.class_at(spec.flat(VoxelIndex {
            ix: 6,
            iy: 6,
            iz: 0
        })),
        VoxelClass::Unobserved
    );
    assert_eq!(
        *c.get(VoxelIndex {
            ix: 6,
            iy: 6,
            iz: 0
        }),
        0.0
    );
}

#[test]
fn rays_beyond_max_range_clear_space_but_mark_no_surface() {
    let spec = GridSpec::from_bounds([0.3, 0.3, -0.025], [0.7, 0.7, 0.2], 0.025).unwrap();
    let scene = BoxScene {
        boxes: vec![],
        target: None,
    };
    let obs = scene.render(
        &Intrinsics::d415_default(),
        &CameraPose::looking_down(Vector3::new(0.5, 0.5, 1.0)),
    );
    let mut map = VisibilityMap::new(spec);
    // The table is 1 m away; a 0.9 m range stops 0.1 m above it.
    let stats = map.integrate(&obs, 0.9);
    assert_eq!(stats.truncated, stats.rays);
    let [_, free, surface] = map.class_counts();
    assert_eq!(surface, 0);
    assert!(free > 0);
    // z in [0.1, 0.2) is cleared (the ray's voxel at the range limit itself is not), below stays unobserved.
    assert_eq!(
        map.class_at(spec.flat(VoxelIndex {
            ix: 8,
            iy: 8,
            iz: 6
        })),
        VoxelClass::Free
    );
    assert_eq!(
        map.class_at(spec.flat(VoxelIndex {
            ix: 8,
            iy: 8,
            iz: 2
        })),
        VoxelClass::Unobserved
    );
}

#[test]
fn frames_accumulate_and_observed_voxels_stay_observed() {
    let ex = example_scan(1);
    let mut one = VisibilityMap::new(ex.config.workspace);
    one.integrate(&ex.observations[0], 2.0);
    let mut all = VisibilityMap::new(ex.config.workspace);
    for o in &ex.observations {
        all.integrate(o, 2.0);
    }
    let (c1, ca) = (one.uncertainty(), all.uncertainty());
    let n1 = c1.as_slice().iter().filter(|&&c| c == 0.0).count();
    let na = ca.as_slice().iter().filter(|&&c| c == 0.0).count();
    assert!(na > n1, "more frames observe more: {na} vs {n1}");
    for (a, b) in c1.as_slice().iter().zip(ca.as_slice()) {
        assert!(
            !(*a == 0.0 && *b == 1.0),
            "a voxel observed in frame 0 became unobserved"
        );
    }
}

#[test]
fn direct_and_fft_agree_on_a_real_map() {
    let map = example_map(None);
    let c = map.uncertainty();
    for dims in [[0.12, 0.08, 0.05], [0.3, 0.2, 0.1], [0.02, 0.02, 0.02]] {
        let k = target_kernel(&BoxDims::new(dims).unwrap(), c.spec().resolution()).unwrap();
        let d = convolve_direct(&c, &k);
        let f = convolve_fft(&c, &k);
        let scale = d.as_slice().iter().fold(0f32, |m, x| m.max(x.abs()));
        let err = d
            .as_slice()
            .iter()
            .zip(f.as_slice())
            .map(|(a, b)| (a - b).abs())
            .fold(0f32, f32::max);
        assert!(err <= 1e-5 * scale, "dims {dims:?}: {err} vs scale {scale}");
    }
}

/// The example scan's map after frame `only`, or after all its frames.
fn example_map(only: Option<usize>) -> VisibilityMap {
    let ex = example_scan(1);
    let mut map = VisibilityMap::new(ex.config.workspace);
    for (i, o) in ex.observations.iter().enumerate() {
        if only.is_none_or(|k| k == i) {
            map.integrate(o, 2.0);
        }
    }
    map
}

fn target() -> TargetSpec {
    TargetSpec {
        dims: BoxDims::new([0.12, 0.08, 0.05]).unwrap(),
        epc: None,
    }
}

#[test]
fn distribution_sums_to_one_and_is_zero_where_observed_far_from_uncertainty() {
    let map = example_map(None);
    let (d, report) =
        compute_distribution(&map.uncertainty(), &[], &Catalog::new(), &target()).unwrap();
    let sum: f64 = d.grid().as_slice().iter().map(|&p| p as f64).sum();
    assert!((sum - 1.0).abs() < 1e-5, "{sum}");
    assert!(d.grid().as_slice().iter().all(|&p| p >= 0.0));
    assert_eq!(report.mode, DistributionMode::Untagged);
    // The most likely place is under a pile, where the camera could not see.
    let (v, _) = d.argmax();
    assert_eq!(
        *map.uncertainty().get(v),
        1.0,
        "argmax {v:?} should be unobserved"
    );
}

/// The example with one tagged neighbour of the target: the distribution without and with its
/// tag, at the voxels of the target's centre and of the tag.
fn neighbour_case(model: RfKernelModel) -> [f32; 4] {
    let map = example_map(None);
    let c = map.uncertainty();
    // The example's target sits at (-0.16, -0.01, 0.025), buried in pile 1.
    let spec = *c.spec();
    let truth = spec.voxel_at(&Point3::new(-0.16, -0.01, 0.025)).unwrap();
    let (plain, _) = compute_distribution_with(&c, &[], &Catalog::new(), &target(), model).unwrap();
    let epc = Epc("NEIGHBOUR".into());
    let mut catalog = Catalog::new();
    catalog.insert(CatalogItem {
        epc: epc.clone(),
        dims: BoxDims::new([0.1, 0.08, 0.04]).unwrap(),
        name: None,
    });
    let tag_at = Point3::new(-0.12, 0.02, 0.05);
    let tag = TagEstimate {
        epc,
        position: tag_at,
        covariance: None,
    };
    let (with_tag, report) =
        compute_distribution_with(&c, &[tag], &catalog, &target(), model).unwrap();
    assert_eq!(report.kernels.len(), 1);
    assert_eq!(report.rf_kernel, model);
    let at_tag = spec.voxel_at(&tag_at).unwrap();
    [
        plain.probability(truth),
        with_tag.probability(truth),
        plain.probability(at_tag),
        with_tag.probability(at_tag),
    ]
}

#[test]
fn a_tag_beside_the_target_lowers_its_probability() {
    // The paper's kernel (peak 2.5 against C = 1, 20 cm wide) more than halves it.
    let [plain, with_tag, ..] = neighbour_case(RfKernelModel::Paper);
    assert!(with_tag < 0.5 * plain, "{with_tag} vs {plain}");
    // The occupancy kernel lowers it by the chance that the neighbour (10×8×4 cm, any
    // orientation) reaches the target's centre 5.6 cm from its tag, and lowers the voxel at the
    // tag (where that chance is 1/2) much more.
    let [plain, with_tag, plain_at_tag, with_tag_at_tag] = neighbour_case(RfKernelModel::Occupancy);
    assert!(with_tag < 0.95 * plain, "{with_tag} vs {plain}");
    assert!(
        with_tag_at_tag < 0.75 * plain_at_tag,
        "{with_tag_at_tag} vs {plain_at_tag}"
    );
}

#[test]
fn a_tagged_target_concentrates_probability_at_its_tag() {
    let map = example_map(Some(4));
    let epc = Epc("TARGET".into());
    let t = TargetSpec {
        dims: BoxDims::new([0.12, 0.08, 0.05]).unwrap(),
        epc: Some(epc.clone()),
    };
    let tag_pos = Point3::new(0.1, -0.1, 0.05);
    let tag = TagEstimate {
        epc: epc.clone(),
        position: tag_pos,
        covariance: None,
    };
    for model in RfKernelModel::ALL {
        let (d, report) = compute_distribution_with(
            &map.uncertainty(),
            std::slice::from_ref(&tag),
            &Catalog::new(),
            &t,
            model,
        )
        .unwrap();
        assert_eq!(report.mode, DistributionMode::TaggedTarget(epc.clone()));
        let (v, _) = d.argmax();
        assert!(
            (d.grid().spec().centre(v) - tag_pos).norm() < 0.025,
            "{model}"
        );
        // Zero beyond the sphere of radius d_l = 0.12 m (paper) or the box's diagonal,
        // 0.152 m (occupancy, no covariance).
        let far = d
            .grid()
            .spec()
            .voxel_at(&Point3::new(0.3, 0.2, 0.05))
            .unwrap();
        assert_eq!(d.probability(far), 0.0, "{model}");
    }
}

#[test]
fn tags_missing_from_the_catalog_are_reported_not_used() {
    let map = example_map(Some(4));
    let tag = TagEstimate {
        epc: Epc("UNKNOWN".into()),
        position: Point3::new(0.0, 0.0, 0.05),
        covariance: None,
    };
    let (_, report) =
        compute_distribution(&map.uncertainty(), &[tag], &Catalog::new(), &target()).unwrap();
    assert!(report.kernels.is_empty());
    assert_eq!(report.skipped.len(), 1);
}

#[test]
fn a_fully_observed_workspace_has_no_candidates() {
    let spec = GridSpec::from_bounds([0.3, 0.3, 0.0], [0.7, 0.7, 0.1], 0.025).unwrap();
    let scene = BoxScene {
        boxes: vec![],
        target: None,
    };
    let obs = scene.render(
        &Intrinsics::d415_default(),
        &CameraPose::looking_down(Vector3::new(0.5, 0.5, 1.0)),
    );
    let mut map = VisibilityMap::new(spec);
    map.integrate(&obs, 3.0);
    assert!(compute_distribution(&map.uncertainty(), &[], &Catalog::new(), &target()).is_err());
}
