//! Round trips through the file formats, as property tests: what a writer writes, its reader
//! reads back unchanged. Grids (`.npy` and its JSON sidecar), tag documents (`tags.json`), RFID
//! reads (`rfid.csv`) and whole scan directories (`scan.toml`, `intrinsics.json`, depth and
//! colour PNGs, poses, `catalog.toml`, `tags.json`).

use fusebot_core::catalog::{BoxDims, Catalog, CatalogItem, Epc};
use fusebot_core::grid::{Grid, GridSpec};
use fusebot_core::image::{DepthImage, RgbImage};
use fusebot_core::io::grid_file::{read_grid_f32, write_grid};
use fusebot_core::io::npy::{self, NpyData};
use fusebot_core::io::rfid_csv::{read_rfid_csv, write_rfid_csv};
use fusebot_core::io::tags::{read_tags, write_tags};
use fusebot_core::io::{
    Scan, ScanConfig, ScanContents, TagDocument, TagRecord, TargetSpec, UnlocalizedTag, write_scan,
};
use fusebot_core::rf::{Measurement, RfidRead, TagEstimate};
use fusebot_core::{CameraPose, Intrinsics, Observation};
use nalgebra::{Matrix3, Point3, UnitQuaternion, Vector3};
use proptest::prelude::*;
use std::path::PathBuf;

/// A fresh, empty scratch directory for one case.
fn scratch(name: &str) -> PathBuf {
    static N: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
    let n = N.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let dir = std::env::temp_dir().join(format!(
        "fusebot-roundtrip-{}-{name}-{n}",
        std::process::id()
    ));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// Any finite `f64`, of any sign and magnitude (subnormals and zeros included).
fn finite() -> impl Strategy<Value = f64> {
    prop::num::f64::NORMAL | prop::num::f64::SUBNORMAL | prop::num::f64::ZERO
}

/// Any string, control characters and quotes included.
fn text() -> impl Strategy<Value = String> {
    prop::collection::vec(any::<char>(), 0..12).prop_map(String::from_iter)
}

fn grid_spec() -> impl Strategy<Value = GridSpec> {
    (
        [-2.0f64..2.0, -2.0f64..2.0, -2.0f64..2.0],
        0.001f64..0.2,
        [1usize..6, 1usize..6, 1usize..6],
    )
        .prop_map(|(min, res, shape)| GridSpec::new(min, res, shape).unwrap())
}

fn tag_document() -> impl Strategy<Value = TagDocument> {
    let record = (
        text(),
        [finite(), finite(), finite()],
        prop::option::of(prop::array::uniform9(finite())),
        prop::option::of(any::<usize>()),
        prop::option::of(finite()),
        prop::option::of(text()),
    )
        .prop_map(|(epc, p, cov, reads, residual_rms_m, method)| TagRecord {
            estimate: TagEstimate {
                epc: Epc(epc),
                position: Point3::from(p),
                covariance: cov.map(|c| Matrix3::from_row_slice(&c)),
            },
            reads,
            residual_rms_m,
            method,
        });
    let unlocalized = (text(), text()).prop_map(|(epc, reason)| UnlocalizedTag {
        epc: Epc(epc),
        reason,
    });
    (
        prop::collection::vec(record, 0..4),
        prop::collection::vec(unlocalized, 0..3),
    )
        .prop_map(|(tags, unlocalized)| TagDocument { tags, unlocalized })
}

fn rfid_read() -> impl Strategy<Value = RfidRead> {
    let measurement = prop_oneof![
        finite().prop_map(|r| Measurement::Range { range_m: r.abs() }),
        (finite(), finite().prop_filter("positive", |f| *f != 0.0)).prop_map(|(p, f)| {
            Measurement::Phase {
                phase_rad: p,
                frequency_hz: f.abs(),
            }
        }),
    ];
    (
        // The reader trims cells, so an EPC has no space at either end; `,`, `"` and a
        // leading `#` need quoting.
        "[#A-Z0-9,\"]{1,12}",
        [finite(), finite(), finite()],
        measurement,
        prop::option::of(finite()),
        prop::option::of(finite()),
    )
        .prop_map(|(epc, a, measurement, rssi_dbm, timestamp_s)| RfidRead {
            epc: Epc(epc),
            antenna_world: Point3::from(a),
            measurement,
            rssi_dbm,
            timestamp_s,
        })
}

/// A written scan directory's contents, owned.
#[derive(Debug, Clone)]
struct ScanCase {
    config: ScanConfig,
    observations: Vec<Observation>,
    catalog: Catalog,
    tags: Option<TagDocument>,
}

fn box_dims() -> impl Strategy<Value = BoxDims> {
    [0.001f64..5.0, 0.001f64..5.0, 0.001f64..5.0].prop_map(|s| BoxDims::new(s).unwrap())
}

fn scan_config() -> impl Strategy<Value = ScanConfig> {
    let target = (box_dims(), prop::option::of(text())).prop_map(|(dims, epc)| TargetSpec {
        dims,
        // An empty `epc` reads as "untagged".
        epc: epc.filter(|e| !e.is_empty()).map(Epc),
    });
    (
        [-1.0f64..0.0, -1.0f64..0.0, -1.0f64..0.0],
        [0.05f64..1.0, 0.05f64..1.0, 0.05f64..1.0],
        0.01f64..0.1,
        1e-5f64..0.01,
        0.5f64..5.0,
        prop::option::of(target),
    )
        .prop_map(|(min, extent, res, depth_scale, max_range, target)| {
            let max = std::array::from_fn(|a| min[a] + extent[a]);
            ScanConfig {
                workspace: GridSpec::from_bounds(min, max, res).unwrap(),
                depth_scale,
                max_range,
                target,
                raw: serde_json::Value::Null,
            }
        })
}

fn catalog() -> impl Strategy<Value = Catalog> {
    prop::collection::vec((text(), box_dims(), prop::option::of(text())), 0..4).prop_map(|items| {
        let mut c = Catalog::new();
        for (epc, dims, name) in items {
            c.insert(CatalogItem {
                epc: Epc(epc),
                dims,
                name,
            });
        }
        c
    })
}

/// Frames of one size: depth in whole units of `depth_scale` (what a 16-bit PNG holds),
/// optional colour, any pose.
fn frames(depth_scale: f64) -> impl Strategy<Value = Vec<Observation>> {
    (1usize..6, 1usize..5).prop_flat_map(move |(w, h)| {
        let intrinsics = (
            1.0f64..1000.0,
            1.0f64..1000.0,
            -10.0f64..10.0,
            -10.0f64..10.0,
            "[a-z_]{0,12}",
            prop::array::uniform5(-1.0f64..1.0),
        )
            .prop_map(move |(fx, fy, ppx, ppy, model, coeffs)| Intrinsics {
                model,
                coeffs,
                ..Intrinsics::pinhole(w, h, fx, fy, ppx, ppy)
            });
        let frame = (
            prop::collection::vec(any::<u16>(), w * h),
            prop::option::of(prop::collection::vec(any::<u8>(), 3 * w * h)),
            [-1.0f64..1.0, -1.0f64..1.0, -1.0f64..1.0],
            [-3.2f64..3.2, -3.2f64..3.2, -3.2f64..3.2],
        );
        (intrinsics, prop::collection::vec(frame, 1..4)).prop_map(move |(k, frames)| {
            frames
                .into_iter()
                .map(|(raw, rgb, t, [roll, pitch, yaw])| Observation {
                    depth: DepthImage::new(
                        w,
                        h,
                        raw.iter()
                            .map(|&v| (v as f64 * depth_scale) as f32)
                            .collect(),
                    )
                    .unwrap(),
                    color: rgb.map(|b| RgbImage::new(w, h, b).unwrap()),
                    intrinsics: k.clone(),
                    pose: CameraPose::from_parts(
                        Vector3::from(t),
                        UnitQuaternion::from_euler_angles(roll, pitch, yaw),
                    ),
                })
                .collect()
        })
    })
}

fn scan_case() -> impl Strategy<Value = ScanCase> {
    scan_config().prop_flat_map(|config| {
        (
            frames(config.depth_scale),
            catalog(),
            prop::option::of(tag_document()),
        )
            .prop_map(move |(observations, catalog, tags)| ScanCase {
                config: config.clone(),
                observations,
                catalog,
                tags,
            })
    })
}

proptest! {
    #[test]
    fn a_float_grid_reads_back_bit_for_bit(
        (spec, values) in grid_spec().prop_flat_map(|s| {
            (Just(s), prop::collection::vec(any::<f32>(), s.len()))
        })
    ) {
        let dir = scratch("grid");
        let path = dir.join("p.npy");
        let grid = Grid::from_vec(spec, values).unwrap();
        write_grid(&path, &grid, serde_json::json!({"kind": "test"})).unwrap();
        let back = read_grid_f32(&path).unwrap();
        prop_assert_eq!(back.spec(), grid.spec());
        let bits = |g: &Grid<f32>| g.as_slice().iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        prop_assert_eq!(bits(&back), bits(&grid));
        std::fs::remove_dir_all(dir).ok();
    }

    #[test]
    fn a_label_grid_reads_back_unchanged(
        (shape, values) in [1usize..6, 1usize..6, 1usize..6].prop_flat_map(|s| {
            (Just(s), prop::collection::vec(0u8..3, s[0] * s[1] * s[2]))
        })
    ) {
        let dir = scratch("u8grid");
        let path = dir.join("vis.npy");
        npy::write(&path, &shape, &values).unwrap();
        let back = npy::read(&path).unwrap();
        prop_assert_eq!(back.shape, shape.to_vec());
        prop_assert_eq!(back.data, NpyData::U8(values));
        std::fs::remove_dir_all(dir).ok();
    }

    #[test]
    fn rfid_reads_read_back_unchanged(reads in prop::collection::vec(rfid_read(), 0..6)) {
        let dir = scratch("rfid");
        let path = dir.join("rfid.csv");
        write_rfid_csv(&path, &reads).unwrap();
        prop_assert_eq!(read_rfid_csv(&path).unwrap(), reads);
        std::fs::remove_dir_all(dir).ok();
    }

    #[test]
    fn a_tag_document_reads_back_unchanged(doc in tag_document()) {
        let dir = scratch("tags");
        let path = dir.join("tags.json");
        write_tags(&path, &doc).unwrap();
        prop_assert_eq!(read_tags(&path).unwrap(), doc);
        std::fs::remove_dir_all(dir).ok();
    }
}

proptest! {
    // Each case writes and reads a whole directory of PNGs and text files.
    #![proptest_config(ProptestConfig { cases: 48, .. ProptestConfig::default() })]

    #[test]
    fn a_scan_directory_reads_back_unchanged(case in scan_case()) {
        let root = scratch("scan");
        write_scan(&root, &ScanContents {
            config: &case.config,
            observations: &case.observations,
            catalog: &case.catalog,
            tags: case.tags.as_ref(),
        }).unwrap();
        let scan = Scan::open(&root).unwrap();
        prop_assert_eq!(scan.config.workspace, case.config.workspace);
        prop_assert_eq!(scan.config.depth_scale, case.config.depth_scale);
        prop_assert_eq!(scan.config.max_range, case.config.max_range);
        prop_assert_eq!(&scan.config.target, &case.config.target);
        prop_assert_eq!(&scan.intrinsics, &case.observations[0].intrinsics);
        prop_assert_eq!(scan.frames.len(), case.observations.len());
        for (frame, want) in scan.frames.iter().zip(&case.observations) {
            let got = scan.observation(frame).unwrap();
            prop_assert_eq!(&got.depth, &want.depth);
            prop_assert_eq!(&got.color, &want.color);
            let (a, b) = (got.pose.isometry(), want.pose.isometry());
            prop_assert_eq!(a.translation, b.translation);
            prop_assert!(a.rotation.angle_to(&b.rotation) < 1e-12, "{:?} vs {:?}", a, b);
        }
        prop_assert_eq!(scan.read_catalog().unwrap(), case.catalog);
        prop_assert_eq!(scan.read_tags().unwrap(), case.tags);
        std::fs::remove_dir_all(root).ok();
    }
}
