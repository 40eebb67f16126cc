//! `fusebot render` writes a scan directory every core reader accepts.

use fusebot_core::io::Scan;
use fusebot_core::io::png_image::read_labels_png;
use fusebot_core::io::rfid_csv::read_rfid_csv;
use std::process::Command;

fn tmp(name: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("fusebot-render-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

#[test]
fn render_writes_a_scan_with_truth_and_instances() {
    let dir = tmp("ok");
    let scenario = dir.with_extension("toml");
    std::fs::write(
        &scenario,
        "piles = 1\ndistractors = 12\ntagged = 2\n[target]\ntagged = true\n",
    )
    .unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_fusebot"))
        .args(["render", scenario.to_str().unwrap(), "--seed", "3", "--out"])
        .arg(&dir)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let scan = Scan::open(&dir).unwrap();
    assert_eq!(scan.frames.len(), 8);
    assert_eq!(scan.read_catalog().unwrap().len(), 3);
    let target = scan.config.target.as_ref().unwrap();
    assert!(target.epc.is_some());
    let obs = scan.observation(&scan.frames[0]).unwrap();
    assert_eq!((obs.depth.width(), obs.depth.height()), (640, 480));
    let reads = read_rfid_csv(&dir.join("rfid.csv")).unwrap();
    assert!(!reads.is_empty());
    let truth: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("truth.json")).unwrap()).unwrap();
    let target_id = truth["target_id"].as_u64().unwrap();
    let n_objects = truth["objects"].as_array().unwrap().len() as u64;
    assert_eq!(n_objects, 13);
    assert_eq!(truth["tags"].as_array().unwrap().len(), 3);
    let (w, h, ids) = read_labels_png(&dir.join("frames/000.instances.png"), "instances").unwrap();
    assert_eq!((w, h), (640, 480));
    assert!(ids.iter().all(|&i| (i as u64) <= n_objects));
    assert!(ids.iter().any(|&i| i != 0));
    // The scenario asked for a hidden target: no frame shows it.
    for f in 0..8 {
        let p = dir.join(format!("frames/{f:03}.instances.png"));
        let (_, _, ids) = read_labels_png(&p, "instances").unwrap();
        assert!(ids.iter().all(|&i| i as u64 != target_id));
    }
    std::fs::remove_dir_all(&dir).ok();
    std::fs::remove_file(&scenario).ok();
}

#[test]
fn render_rejects_a_bad_scenario_with_exit_2() {
    let scenario = tmp("bad").with_extension("toml");
    std::fs::write(&scenario, "piles = 9\n").unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_fusebot"))
        .args(["render", scenario.to_str().unwrap(), "--out"])
        .arg(tmp("bad-out"))
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("piles"));
    std::fs::remove_file(&scenario).ok();
}

#[test]
fn two_renders_of_one_seed_are_byte_identical() {
    let (a, b) = (tmp("twin-a"), tmp("twin-b"));
    for dir in [&a, &b] {
        let out = Command::new(env!("CARGO_BIN_EXE_fusebot"))
            .args(["render", "--seed", "7", "--out"])
            .arg(dir)
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
    }
    for f in [
        "truth.json",
        "rfid.csv",
        "catalog.toml",
        "scan.toml",
        "frames/000.depth.png",
        "frames/005.color.png",
        "frames/003.instances.png",
    ] {
        assert_eq!(
            std::fs::read(a.join(f)).unwrap(),
            std::fs::read(b.join(f)).unwrap(),
            "{f}"
        );
    }
    std::fs::remove_dir_all(&a).ok();
    std::fs::remove_dir_all(&b).ok();
}

#[test]
fn phase_reads_on_request() {
    let dir = tmp("phase");
    let out = Command::new(env!("CARGO_BIN_EXE_fusebot"))
        .args(["render", "--seed", "2", "--phase-channels", "4", "--out"])
        .arg(&dir)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let reads = read_rfid_csv(&dir.join("rfid.csv")).unwrap();
    let catalog = Scan::open(&dir).unwrap().read_catalog().unwrap();
    // Every tag × every antenna position of the default square scan × 4 channels, every one a
    // wrapped phase.
    let stops = fusebot_sim::ScanPlan::square(&fusebot_sim::ScenarioSpec::default().scan)
        .antenna_path
        .len();
    assert_eq!(reads.len(), catalog.len() * stops * 4);
    assert!(reads.iter().all(|r| matches!(
        r.measurement,
        fusebot_core::rf::Measurement::Phase { phase_rad, frequency_hz }
            if (0.0..std::f64::consts::TAU).contains(&phase_rad) && frequency_hz > 9e8
    )));
    std::fs::remove_dir_all(&dir).ok();
}
