use super::*;
use crate::rf::accuracy::square_scan;
use crate::rf::model::{PhaseNoise, RangeNoise, ReaderModel};
use nalgebra::Point3;
use proptest::prelude::*;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

fn workspace() -> GridSpec {
    GridSpec::from_bounds([-0.5, -0.5, 0.0], [0.5, 0.5, 0.2], 0.025).unwrap()
}

fn scan() -> Vec<PointWorld> {
    square_scan([0.0, 0.0], 0.4, 0.35, 50)
}

fn range_read(epc: &str, a: PointWorld, range_m: f64) -> RfidRead {
    RfidRead {
        epc: Epc(epc.into()),
        antenna_world: a,
        measurement: Measurement::Range { range_m },
        rssi_dbm: None,
        timestamp_s: None,
    }
}

fn exact_ranges(epc: &str, tag: &PointWorld, antennas: &[PointWorld]) -> Vec<RfidRead> {
    antennas
        .iter()
        .map(|a| range_read(epc, *a, (a - tag).norm()))
        .collect()
}

fn noiseless_model() -> ReaderModel {
    let d = ReaderModel::default();
    ReaderModel {
        range: RangeNoise {
            sigma_m: 0.0,
            nlos_fraction: 0.0,
            nlos_bias_m: [0.0, 0.0],
        },
        phase: PhaseNoise {
            sigma_rad: 0.0,
            ..d.phase.clone()
        },
        ..d
    }
}

fn phase_reads(model: &ReaderModel, tag: &PointWorld, seed: u64) -> Vec<RfidRead> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let offsets = model.draw_phase_offsets(&mut rng);
    model.phase_reads(&Epc("P".into()), tag, &scan(), 8, &offsets, 0.1, &mut rng)
}

#[test]
fn noiseless_ranges_give_the_exact_position() {
    let ws = workspace();
    for tag in [
        Point3::new(0.0, 0.0, 0.1),
        Point3::new(0.13, -0.17, 0.02),
        Point3::new(-0.45, 0.4, 0.19),
    ] {
        let s = localize_tag(
            &exact_ranges("A", &tag, &scan()),
            &ws,
            &LocalizeParams::default(),
        )
        .unwrap();
        assert!((s.position - tag).norm() < 1e-6, "{tag} -> {}", s.position);
        assert_eq!(s.reads_used, 50);
        assert!(s.residual_rms_m < 1e-6);
        assert_eq!(s.method, Method::Range);
    }
}

#[test]
fn mirror_ambiguity_resolves_below_antenna() {
    // The workspace holds both mirror images (z = 0.10 and z = 0.60): the lower one wins.
    let tall = GridSpec::from_bounds([-0.5, -0.5, 0.0], [0.5, 0.5, 0.7], 0.025).unwrap();
    let tag = Point3::new(0.05, 0.1, 0.10);
    let reads = exact_ranges("A", &tag, &scan());
    let s = localize_tag(&reads, &tall, &LocalizeParams::default()).unwrap();
    assert!((s.position - tag).norm() < 1e-6, "{}", s.position);
    // Only the upper image is inside this workspace: the workspace wins over "below".
    let above = GridSpec::from_bounds([-0.5, -0.5, 0.45], [0.5, 0.5, 0.8], 0.025).unwrap();
    let upper = Point3::new(0.05, 0.1, 0.60);
    let s = localize_tag(&reads, &above, &LocalizeParams::default()).unwrap();
    assert!((s.position - upper).norm() < 1e-6, "{}", s.position);
}

#[test]
fn mirror_ambiguity_resolves_below_antenna_for_phases() {
    let tall = GridSpec::from_bounds([-0.5, -0.5, 0.0], [0.5, 0.5, 0.7], 0.025).unwrap();
    let tag = Point3::new(-0.05, 0.08, 0.12);
    let s = localize_tag(
        &phase_reads(&noiseless_model(), &tag, 3),
        &tall,
        &LocalizeParams::default(),
    )
    .unwrap();
    assert!((s.position - tag).norm() < 1e-4, "{}", s.position);
}

#[test]
fn ten_percent_outliers_move_the_estimate_less_than_1cm() {
    let ws = workspace();
    let antennas = scan();
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let noise = Normal::new(0.0, 0.015).unwrap();
    let mut worst: f64 = 0.0;
    for trial in 0..40 {
        let tag = Point3::new(
            rng.random_range(-0.2..0.2),
            rng.random_range(-0.2..0.2),
            rng.random_range(0.0..0.2),
        );
        let clean: Vec<RfidRead> = antennas
            .iter()
            .map(|a| range_read("A", *a, (a - tag).norm() + noise.sample(&mut rng)))
            .collect();
        let mut dirty = clean.clone();
        // Exactly 10 % of the reads (5 of 50) become NLOS, +5..50 cm.
        let mut idx: Vec<usize> = (0..dirty.len()).collect();
        for k in 0..5 {
            let j = rng.random_range(k..idx.len());
            idx.swap(k, j);
            if let Measurement::Range { range_m } = &mut dirty[idx[k]].measurement {
                *range_m += rng.random_range(0.05..0.5);
            }
        }
        let a = localize_tag(&clean, &ws, &LocalizeParams::default()).unwrap();
        let b = localize_tag(&dirty, &ws, &LocalizeParams::default()).unwrap();
        let moved = (a.position - b.position).norm();
        worst = worst.max(moved);
        assert!(moved < 0.01, "trial {trial}: moved {moved} m");
        assert!(b.reads_used <= 50 && b.reads_used >= 45 - 5);
    }
    assert!(worst > 0.0);
}

#[test]
fn one_point_geometry_is_unlocalized_with_reason() {
    let tag = Point3::new(0.0, 0.0, 0.1);
    let antennas = vec![Point3::new(0.0, 0.0, 0.35); 20];
    let doc = localize_all(
        &exact_ranges("A", &tag, &antennas),
        &workspace(),
        &LocalizeParams::default(),
    );
    assert!(doc.tags.is_empty());
    assert_eq!(doc.unlocalized.len(), 1);
    assert!(
        doc.unlocalized[0].reason.contains("one point"),
        "{:?}",
        doc.unlocalized
    );
}

#[test]
fn one_line_geometry_is_unlocalized_with_reason() {
    let tag = Point3::new(0.0, 0.0, 0.1);
    let antennas: Vec<_> = (0..20)
        .map(|i| Point3::new(-0.2 + 0.02 * i as f64, 0.1, 0.35))
        .collect();
    let doc = localize_all(
        &exact_ranges("A", &tag, &antennas),
        &workspace(),
        &LocalizeParams::default(),
    );
    assert!(
        doc.unlocalized[0].reason.contains("one line"),
        "{:?}",
        doc.unlocalized
    );
    // The phase path gives the same verdict.
    let model = noiseless_model();
    let mut rng = ChaCha8Rng::seed_from_u64(2);
    let offsets = model.draw_phase_offsets(&mut rng);
    let reads = model.phase_reads(
        &Epc("P".into()),
        &tag,
        &antennas,
        8,
        &offsets,
        0.1,
        &mut rng,
    );
    let e = localize_tag(&reads, &workspace(), &LocalizeParams::default()).unwrap_err();
    assert!(e.to_string().contains("one line"), "{e}");
}

#[test]
fn too_few_reads_are_unlocalized_with_reason() {
    let tag = Point3::new(0.0, 0.0, 0.1);
    let reads = exact_ranges("A", &tag, &scan()[..4]);
    let doc = localize_all(&reads, &workspace(), &LocalizeParams::default());
    assert!(doc.tags.is_empty());
    assert!(
        doc.unlocalized[0].reason.contains("too few reads"),
        "{:?}",
        doc.unlocalized
    );
    // Phase: one read per channel carries no phase difference at all.
    let model = noiseless_model();
    let mut rng = ChaCha8Rng::seed_from_u64(2);
    let offsets = model.draw_phase_offsets(&mut rng);
    let reads = model.phase_reads(
        &Epc("P".into()),
        &tag,
        &scan()[..6],
        8,
        &offsets,
        0.1,
        &mut rng,
    );
    let e = localize_tag(&reads, &workspace(), &LocalizeParams::default()).unwrap_err();
    assert!(
        matches!(e, LocalizeError::TooFewReads { usable: 0, .. }),
        "{e}"
    );
}

#[test]
fn inconsistent_ranges_are_not_given_a_position() {
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let reads: Vec<RfidRead> = scan()
        .iter()
        .map(|a| range_read("A", *a, rng.random_range(0.1..1.0)))
        .collect();
    let e = localize_tag(&reads, &workspace(), &LocalizeParams::default()).unwrap_err();
    assert!(
        matches!(
            e,
            LocalizeError::ResidualTooLarge { .. }
                | LocalizeError::TooManyOutliers { .. }
                | LocalizeError::OutsideWorkspace { .. }
        ),
        "{e}"
    );
}

#[test]
fn noise_beyond_the_model_gives_residual_too_large() {
    // Gaussian range noise of 10 cm (the model's is 1.5 cm): a fit exists but explains
    // nothing, so no position is reported.
    let tag = Point3::new(0.0, 0.05, 0.1);
    let mut rng = ChaCha8Rng::seed_from_u64(6);
    let noise = Normal::new(0.0, 0.10).unwrap();
    let reads: Vec<RfidRead> = scan()
        .iter()
        .map(|a| range_read("A", *a, ((a - tag).norm() + noise.sample(&mut rng)).abs()))
        .collect();
    let e = localize_tag(&reads, &workspace(), &LocalizeParams::default()).unwrap_err();
    assert!(
        matches!(e, LocalizeError::ResidualTooLarge { unit: "m", .. }),
        "{e}"
    );
    assert!(e.to_string().starts_with("residual too large"));
}

#[test]
fn garbage_reads_do_not_panic() {
    let ws = workspace();
    let p = LocalizeParams::default();
    assert!(localize_all(&[], &ws, &p).tags.is_empty());
    let nan = Point3::new(f64::NAN, 0.0, 0.35);
    let mut reads = vec![range_read("A", nan, 0.3); 10];
    reads.push(range_read("B", Point3::new(0.0, 0.0, 0.35), f64::INFINITY));
    reads.push(RfidRead {
        epc: Epc("C".into()),
        antenna_world: Point3::new(0.0, 0.0, 0.35),
        measurement: Measurement::Phase {
            phase_rad: f64::NAN,
            frequency_hz: -1.0,
        },
        rssi_dbm: None,
        timestamp_s: None,
    });
    // The tag sits exactly at an antenna position: zero distance, zero gradient.
    let tag = Point3::new(0.0, 0.0, 0.1);
    let mut antennas = scan();
    antennas.push(tag);
    reads.extend(exact_ranges("D", &tag, &antennas));
    let doc = localize_all(&reads, &ws, &p);
    assert_eq!(doc.tags.len() + doc.unlocalized.len(), 4);
    assert!(
        doc.unlocalized
            .iter()
            .any(|u| u.epc.0 == "A" && u.reason.contains("dropped"))
    );
    let bad = LocalizeParams {
        min_spread_m: f64::NAN,
        ..Default::default()
    };
    let doc = localize_all(&exact_ranges("E", &tag, &scan()), &ws, &bad);
    assert!(doc.unlocalized[0].reason.contains("min_spread_m"));
}

#[test]
fn localize_all_groups_by_epc_in_order() {
    let ws = workspace();
    let a = Point3::new(0.1, 0.0, 0.05);
    let b = Point3::new(-0.1, 0.1, 0.15);
    let mut reads = exact_ranges("Z", &a, &scan());
    reads.extend(exact_ranges("B", &b, &scan()));
    reads.extend(exact_ranges("M", &b, &scan()[..2]));
    let doc = localize_all(&reads, &ws, &LocalizeParams::default());
    let epcs: Vec<&str> = doc.tags.iter().map(|t| t.estimate.epc.0.as_str()).collect();
    assert_eq!(epcs, ["B", "Z"]);
    assert!((doc.tags[0].estimate.position - b).norm() < 1e-6);
    assert!((doc.tags[1].estimate.position - a).norm() < 1e-6);
    assert_eq!(doc.tags[0].method.as_deref(), Some("range"));
    assert_eq!(doc.unlocalized.len(), 1);
    assert_eq!(doc.unlocalized[0].epc.0, "M");
}

#[test]
fn noiseless_phases_give_the_exact_position() {
    let model = noiseless_model();
    for (i, tag) in [
        Point3::new(0.0, 0.0, 0.1),
        Point3::new(0.17, -0.11, 0.03),
        Point3::new(-0.4, 0.35, 0.18),
    ]
    .into_iter()
    .enumerate()
    {
        let s = localize_tag(
            &phase_reads(&model, &tag, i as u64),
            &workspace(),
            &LocalizeParams::default(),
        )
        .unwrap();
        assert!((s.position - tag).norm() < 1e-5, "{tag} -> {}", s.position);
        assert_eq!(s.method, Method::Phase);
    }
}

#[test]
fn noisy_phases_localize_within_a_centimetre_under_the_scan() {
    let model = ReaderModel::default();
    let mut rng = ChaCha8Rng::seed_from_u64(9);
    let mut errors = Vec::new();
    for i in 0..20 {
        let tag = Point3::new(
            rng.random_range(-0.2..0.2),
            rng.random_range(-0.2..0.2),
            rng.random_range(0.0..0.2),
        );
        let s = localize_tag(
            &phase_reads(&model, &tag, 100 + i),
            &workspace(),
            &LocalizeParams::default(),
        )
        .unwrap();
        errors.push((s.position - tag).norm());
    }
    errors.sort_by(f64::total_cmp);
    assert!(errors[10] < 0.01, "{errors:?}");
}

#[test]
fn covariance_matches_the_scatter_of_repeated_fits() {
    // The reported covariance's trace is within a factor of 2 of the observed error variance.
    let tag = Point3::new(0.05, -0.05, 0.1);
    let d = ReaderModel::default();
    let model = ReaderModel {
        range: RangeNoise {
            nlos_fraction: 0.0,
            ..d.range.clone()
        },
        ..d
    };
    let mut rng = ChaCha8Rng::seed_from_u64(21);
    let (mut sq, mut trace) = (0.0, 0.0);
    let n = 200;
    for _ in 0..n {
        let reads = model.range_reads(&Epc("A".into()), &tag, &scan(), 0.1, &mut rng);
        let s = localize_tag(&reads, &workspace(), &LocalizeParams::default()).unwrap();
        sq += (s.position - tag).norm_squared();
        trace += s.covariance.trace();
    }
    let ratio = (trace / n as f64) / (sq / n as f64);
    assert!((0.5..2.0).contains(&ratio), "{ratio}");
}

#[test]
fn phases_wrapped_any_way_give_the_same_position() {
    let tag = Point3::new(0.12, 0.03, 0.07);
    let reads = phase_reads(&ReaderModel::default(), &tag, 17);
    let mut rng = ChaCha8Rng::seed_from_u64(18);
    let shifted: Vec<RfidRead> = reads
        .iter()
        .map(|r| {
            let mut r = r.clone();
            if let Measurement::Phase { phase_rad, .. } = &mut r.measurement {
                *phase_rad += std::f64::consts::TAU * rng.random_range(-3i32..=3) as f64;
            }
            r
        })
        .collect();
    let p = LocalizeParams::default();
    let a = localize_tag(&reads, &workspace(), &p).unwrap();
    let b = localize_tag(&shifted, &workspace(), &p).unwrap();
    assert!((a.position - b.position).norm() < 1e-9);
    assert!((a.position - tag).norm() < 0.01, "{}", a.position);
}

#[test]
fn single_frequency_phases_still_localize() {
    // Every read on one carrier: one channel, one offset, 50 reads.
    let d = ReaderModel::default();
    let model = ReaderModel {
        phase: PhaseNoise {
            channels_hz: vec![915.25e6],
            ..d.phase.clone()
        },
        ..d
    };
    let tag = Point3::new(-0.08, 0.1, 0.05);
    let mut rng = ChaCha8Rng::seed_from_u64(8);
    let offsets = model.draw_phase_offsets(&mut rng);
    let reads = model.phase_reads(&Epc("P".into()), &tag, &scan(), 1, &offsets, 0.1, &mut rng);
    let s = localize_tag(&reads, &workspace(), &LocalizeParams::default()).unwrap();
    assert!((s.position - tag).norm() < 0.02, "{}", s.position);
}

#[test]
fn jittered_scan_plane_still_resolves_below_antenna() {
    let tall = GridSpec::from_bounds([-0.5, -0.5, 0.0], [0.5, 0.5, 0.7], 0.025).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(31);
    let antennas: Vec<PointWorld> = scan()
        .into_iter()
        .map(|a| a + nalgebra::Vector3::new(0.0, 0.0, rng.random_range(-0.005..0.005)))
        .collect();
    for _ in 0..30 {
        let tag = Point3::new(
            rng.random_range(-0.3..0.3),
            rng.random_range(-0.3..0.3),
            rng.random_range(0.0..0.2),
        );
        let reads =
            ReaderModel::default().range_reads(&Epc("A".into()), &tag, &antennas, 0.1, &mut rng);
        let s = localize_tag(&reads, &tall, &LocalizeParams::default()).unwrap();
        assert!(s.position.z < 0.35, "{} for {}", s.position, tag);
        assert!(
            (s.position - tag).norm() < 0.06,
            "{} for {}",
            s.position,
            tag
        );
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, .. ProptestConfig::default() })]

    #[test]
    fn random_planar_scans_recover_noiseless_tags(
        tx in -0.45f64..0.45, ty in -0.45f64..0.45, tz in 0.0f64..0.2,
        cx in -0.2f64..0.2, cy in -0.2f64..0.2,
        side in 0.2f64..0.6, height in 0.3f64..0.6, stops in 8usize..60,
    ) {
        let tag = Point3::new(tx, ty, tz);
        let antennas = square_scan([cx, cy], side, height, stops);
        let s = localize_tag(&exact_ranges("A", &tag, &antennas), &workspace(), &LocalizeParams::default());
        let s = s.map_err(|e| TestCaseError::fail(e.to_string()))?;
        prop_assert!((s.position - tag).norm() < 1e-5, "{} vs {}", s.position, tag);
    }

    #[test]
    fn random_scattered_antennas_recover_noisy_tags_or_explain(
        seed in any::<u64>(), tx in -0.3f64..0.3, ty in -0.3f64..0.3, tz in 0.0f64..0.2,
    ) {
        // Antennas scattered in a slab above the pile (not planar), default noise model.
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let antennas: Vec<PointWorld> = (0..40)
            .map(|_| Point3::new(rng.random_range(-0.3..0.3), rng.random_range(-0.3..0.3), rng.random_range(0.3..0.45)))
            .collect();
        let tag = Point3::new(tx, ty, tz);
        let reads = ReaderModel::default().range_reads(&Epc("A".into()), &tag, &antennas, 0.1, &mut rng);
        let doc = localize_all(&reads, &workspace(), &LocalizeParams::default());
        prop_assert_eq!(doc.tags.len() + doc.unlocalized.len(), 1);
        for t in &doc.tags {
            let e = (t.estimate.position - tag).norm();
            prop_assert!(e < 0.08, "error {} m", e);
            prop_assert!(in_workspace(&workspace(), &t.estimate.position, 0.05));
        }
    }

    #[test]
    fn random_scans_recover_noiseless_phase_tags(
        seed in any::<u64>(), tx in -0.45f64..0.45, ty in -0.45f64..0.45, tz in 0.0f64..0.2,
        cx in -0.15f64..0.15, cy in -0.15f64..0.15, side in 0.3f64..0.5, stops in 30usize..60,
    ) {
        let tag = Point3::new(tx, ty, tz);
        let antennas = square_scan([cx, cy], side, 0.35, stops);
        let model = noiseless_model();
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let offsets = model.draw_phase_offsets(&mut rng);
        let reads = model.phase_reads(&Epc("P".into()), &tag, &antennas, 8, &offsets, 0.1, &mut rng);
        let s = localize_tag(&reads, &workspace(), &LocalizeParams::default())
            .map_err(|e| TestCaseError::fail(e.to_string()))?;
        prop_assert!((s.position - tag).norm() < 1e-4, "{} vs {}", s.position, tag);
    }

    #[test]
    fn arbitrary_reads_never_panic(
        values in proptest::collection::vec((-2.0f64..2.0, -2.0f64..2.0, -1.0f64..1.0, -0.5f64..3.0, any::<bool>()), 0..40),
    ) {
        let reads: Vec<RfidRead> = values.iter().map(|&(x, y, z, m, phase)| RfidRead {
            epc: Epc(if m > 1.0 { "A".into() } else { "B".into() }),
            antenna_world: Point3::new(x, y, z),
            measurement: if phase {
                Measurement::Phase { phase_rad: m * 3.0, frequency_hz: 902.75e6 + 0.5e6 * (x.abs() * 4.0).floor() }
            } else {
                Measurement::Range { range_m: m.abs() }
            },
            rssi_dbm: None,
            timestamp_s: None,
        }).collect();
        let doc = localize_all(&reads, &workspace(), &LocalizeParams::default());
        for t in &doc.tags {
            prop_assert!(in_workspace(&workspace(), &t.estimate.position, 0.05));
            prop_assert!(t.estimate.covariance.unwrap().iter().all(|c| c.is_finite()));
        }
    }
}
