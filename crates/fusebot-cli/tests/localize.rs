//! `fusebot localize` end to end: a scan directory holding only `scan.toml` and `rfid.csv`.

mod common;
use common::fusebot;

use fusebot_core::catalog::Epc;
use fusebot_core::geometry::PointWorld;
use fusebot_core::io::rfid_csv::write_rfid_csv;
use fusebot_core::io::tags::read_tags;
use fusebot_core::rf::{Measurement, RfidRead};
use std::path::{Path, PathBuf};

fn scan_dir(name: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("localize-{name}"));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(
        dir.join("scan.toml"),
        "[workspace]\nmin = [-0.5, -0.5, 0.0]\nmax = [0.5, 0.5, 0.3]\n",
    )
    .unwrap();
    dir
}

/// Exact ranges from a 5 × 5 grid of stops at z = 0.35 m.
fn reads(epc: &str, tag: PointWorld, stops: usize) -> Vec<RfidRead> {
    (0..stops)
        .map(|i| {
            let a = PointWorld::new(
                -0.2 + 0.1 * (i % 5) as f64,
                -0.2 + 0.1 * (i / 5) as f64,
                0.35,
            );
            RfidRead {
                epc: Epc(epc.into()),
                antenna_world: a,
                measurement: Measurement::Range {
                    range_m: (a - tag).norm(),
                },
                rssi_dbm: Some(-50.0),
                timestamp_s: Some(i as f64),
            }
        })
        .collect()
}

#[test]
fn localize_writes_tags_json_with_positions_and_reasons() {
    let dir = scan_dir("ok");
    let a = PointWorld::new(0.1, -0.05, 0.08);
    let b = PointWorld::new(-0.12, 0.2, 0.15);
    let mut all = reads("E200A", a, 25);
    all.extend(reads("E200B", b, 25));
    all.extend(reads("E200C", b, 3));
    write_rfid_csv(&dir.join("rfid.csv"), &all).unwrap();
    let out = dir.join("out/tags.json");
    let o = fusebot(&[
        "localize",
        dir.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let doc = read_tags(&out).unwrap();
    assert_eq!(doc.tags.len(), 2);
    assert!((doc.tags[0].estimate.position - a).norm() < 1e-5);
    assert!((doc.tags[1].estimate.position - b).norm() < 1e-5);
    assert_eq!(doc.tags[0].reads, Some(25));
    assert_eq!(doc.tags[0].method.as_deref(), Some("range"));
    assert!(doc.tags[0].estimate.covariance.is_some());
    assert_eq!(doc.unlocalized.len(), 1);
    assert_eq!(doc.unlocalized[0].epc.0, "E200C");
    assert!(doc.unlocalized[0].reason.contains("too few reads"));
    // Without --out the document lands in the scan directory.
    let o = fusebot(&["localize", dir.to_str().unwrap()]);
    assert!(o.status.success());
    assert_eq!(read_tags(&dir.join("tags.json")).unwrap(), doc);
}

#[test]
fn missing_rfid_csv_exits_2_naming_the_file() {
    let dir = scan_dir("missing");
    let o = fusebot(&["localize", dir.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("rfid.csv"), "{err}");
    assert!(!dir.join("tags.json").exists());
}

#[test]
fn bad_row_exits_2_naming_line_and_column() {
    let dir = scan_dir("bad");
    std::fs::write(
        dir.join("rfid.csv"),
        "epc,antenna_x,antenna_y,antenna_z,range_m\nA,0,0,0.35,0.3\nA,0,0,0.35,far\n",
    )
    .unwrap();
    let o = fusebot(&["localize", dir.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("line 3") && err.contains("range_m"), "{err}");
}

#[test]
fn accuracy_command_reports_both_paths() {
    let o = fusebot(&["localize-accuracy", "--tags", "20", "--seed", "3"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(
        text.contains("range path") && text.contains("phase path"),
        "{text}"
    );
    assert!(
        text.contains("under footprint") && text.contains("p90"),
        "{text}"
    );
    let o = fusebot(&["localize-accuracy", "--method", "sonar"]);
    assert_eq!(o.status.code(), Some(2));
}
