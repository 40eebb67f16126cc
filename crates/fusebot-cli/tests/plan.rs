//! `fusebot plan`: the next grasp for a recorded scan.

mod common;
use common::{example_scan, fusebot};

use fusebot_core::example::{BoxScene, SceneBox, camera_above};
use fusebot_core::io::scan_config::{DEFAULT_DEPTH_SCALE, DEFAULT_MAX_RANGE};
use fusebot_core::io::{ScanConfig, ScanContents, TargetSpec, write_scan};
use fusebot_core::{BoxDims, Catalog, GridSpec, Intrinsics};
use serde_json::Value;
use std::path::{Path, PathBuf};

fn temp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("fusebot-plan-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

fn plan(scan: &Path, out: &Path, extra: &[&str]) -> Value {
    let mut args = vec![
        "plan",
        scan.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ];
    args.extend_from_slice(extra);
    let r = fusebot(&args);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    serde_json::from_str(&std::fs::read_to_string(out).unwrap()).unwrap()
}

#[test]
fn a_buried_target_gets_the_best_scored_graspable_mask() {
    let root = temp("sim");
    let scan = root.join("scan");
    assert!(
        fusebot(&["render", "--seed", "1", "--out", scan.to_str().unwrap()])
            .status
            .success()
    );
    let d = plan(&scan, &root.join("decision.json"), &["--analytic"]);
    assert_eq!(d["action"], "grasp");
    assert_eq!(d["target_in_sight"], false);
    assert_eq!(d["grasp_model"], "analytic");
    let tau = d["tau"].as_f64().unwrap();
    let masks = d["masks"].as_array().unwrap();
    assert!(!masks.is_empty());
    let chosen = &d["chosen"];
    // The bounded τ rule (policy::selection): B, the best-scoring mask, when its quality is
    // above τ; else the best graspable mask A when it scores at least half of B; else a
    // graspable mask blocking B; else B itself.
    let score = |m: &Value| m["score"].as_f64().unwrap();
    let quality = |m: &Value| m["grasp_quality"].as_f64().unwrap();
    let best = |pool: &mut dyn Iterator<Item = &Value>| {
        pool.max_by(|a, b| score(a).total_cmp(&score(b)))
            .map(|m| (m["label"].as_u64().unwrap(), score(m)))
    };
    let (b_label, b_score) = best(&mut masks.iter()).unwrap();
    let b_graspable = masks
        .iter()
        .any(|m| m["label"].as_u64() == Some(b_label) && quality(m) > tau);
    let a = best(&mut masks.iter().filter(|m| quality(m) > tau));
    let reason = d["reason"].as_str().unwrap();
    let chosen_label = chosen["label"].as_u64().unwrap();
    match a {
        _ if b_graspable => assert_eq!(chosen_label, b_label),
        Some((a_label, a_score)) if a_score >= 0.5 * b_score => {
            assert_eq!(chosen_label, a_label)
        }
        _ if reason.contains("remove what blocks it") => {
            assert!(quality(chosen) > tau, "{chosen}")
        }
        _ => assert_eq!(chosen_label, b_label, "{reason}"),
    }
    let g = &chosen["grasp"];
    assert!(g["opening_m"].as_f64().unwrap() <= 0.085);
    let axis: Vec<f64> = g["closing_axis"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect();
    assert!((axis.iter().map(|x| x * x).sum::<f64>() - 1.0).abs() < 1e-9);
    // The run configuration's `[gripper]` is the one planned for: a narrower gripper gives
    // other analytic grasp maps and never opens wider than it can.
    let config = root.join("narrow.toml");
    std::fs::write(
        &config,
        "[gripper]\nmax_opening_m = 0.05\npad_width_m = 0.03\ngrasp_depth_m = 0.04\n",
    )
    .unwrap();
    let narrow = plan(
        &scan,
        &root.join("narrow.json"),
        &["--analytic", "--config", config.to_str().unwrap()],
    );
    assert_ne!(narrow["config_hash"], d["config_hash"]);
    let qualities = |d: &Value| -> Vec<f64> {
        d["masks"]
            .as_array()
            .unwrap()
            .iter()
            .map(|m| m["grasp_quality"].as_f64().unwrap())
            .collect()
    };
    assert_ne!(qualities(&narrow), qualities(&d));
    if let Some(o) = narrow["chosen"]["grasp"]["opening_m"].as_f64() {
        assert!(o <= 0.05, "{o}");
    }
    let _ = std::fs::remove_dir_all(&root);
}

/// A scan of one frame from 0.6 m above a red 6 × 6 × 4 cm box at x ≈ −0.12 and a grey box,
/// with the target's box `dims` and the workspace's x range `x_range` (metres).
fn red_box_scan(name: &str, dims: [f64; 3], x_range: [f64; 2]) -> PathBuf {
    let root = temp(name);
    let scan = root.join("scan");
    let boxes = vec![
        SceneBox::from_corners([-0.15, -0.03, 0.0], [-0.09, 0.03, 0.04], [210, 15, 15]),
        SceneBox::from_corners([0.05, -0.05, 0.0], [0.13, 0.05, 0.09], [120, 120, 110]),
    ];
    let k = Intrinsics::pinhole(320, 240, 307.5, 307.5, 159.5, 119.5);
    let obs = BoxScene {
        boxes,
        target: Some(0),
    }
    .render(&k, &camera_above([0.0, 0.0, 0.6]));
    let config = ScanConfig {
        workspace: GridSpec::from_bounds([x_range[0], -0.2, 0.0], [x_range[1], 0.2, 0.2], 0.025)
            .unwrap(),
        depth_scale: DEFAULT_DEPTH_SCALE,
        max_range: DEFAULT_MAX_RANGE,
        target: Some(TargetSpec {
            dims: BoxDims::new(dims).unwrap(),
            epc: None,
        }),
        raw: Value::Null,
    };
    write_scan(
        &scan,
        &ScanContents {
            config: &config,
            observations: &[obs],
            catalog: &Catalog::new(),
            tags: None,
        },
    )
    .unwrap();
    root
}

#[test]
fn a_target_in_sight_is_grasped_at_once() {
    let root = red_box_scan("visible", [0.06, 0.06, 0.04], [-0.3, 0.3]);
    let d = plan(
        &root.join("scan"),
        &root.join("decision.json"),
        &["--analytic"],
    );
    assert_eq!(d["target_in_sight"], true);
    assert_eq!(d["reason"], "target in sight");
    assert_eq!(d["target_detection"], "on");
    assert_eq!(d["target_test"], "colour and size: 1 blob kept");
    let label = d["chosen"]["label"].as_u64().unwrap();
    let m = d["masks"]
        .as_array()
        .unwrap()
        .iter()
        .find(|m| m["label"].as_u64() == Some(label))
        .unwrap();
    assert!(m["target_pixels"].as_u64().unwrap() > 100, "{m}");
    let _ = std::fs::remove_dir_all(&root);
}

/// Issue 12: "target in sight" fired on any red thing. A red item far larger than the target's
/// box, or red outside the workspace, is not the target.
#[test]
fn red_larger_than_the_target_or_outside_the_workspace_is_not_the_target() {
    let root = red_box_scan("too-large", [0.02, 0.02, 0.01], [-0.3, 0.3]);
    let d = plan(
        &root.join("scan"),
        &root.join("decision.json"),
        &["--analytic"],
    );
    assert_eq!(d["target_in_sight"], false, "{d}");
    assert_eq!(d["target_pixels"], 0);
    let test = d["target_test"].as_str().unwrap();
    assert!(test.contains("1 too large for the target"), "{test}");
    assert_ne!(d["reason"], "target in sight");
    let _ = std::fs::remove_dir_all(&root);

    let root = red_box_scan("outside", [0.06, 0.06, 0.04], [0.0, 0.3]);
    let d = plan(
        &root.join("scan"),
        &root.join("decision.json"),
        &["--analytic"],
    );
    assert_eq!(d["target_in_sight"], false, "{d}");
    let test = d["target_test"].as_str().unwrap();
    assert!(
        test.contains("pixels outside the workspace dropped"),
        "{test}"
    );
    let _ = std::fs::remove_dir_all(&root);
}

/// Issue 12: a depth-only scan (no `NNN.color.png`) stopped `plan` with "target detection: the
/// frame has no colour image"; it plans with target detection off, warns and says so.
#[test]
fn depth_only_scan_plans_with_target_detection_off() {
    let scan = example_scan("plan-depth-only");
    let frames = scan.join("frames");
    let mut removed = 0;
    for e in std::fs::read_dir(&frames).unwrap() {
        let p = e.unwrap().path();
        if p.to_string_lossy().ends_with(".color.png") {
            std::fs::remove_file(&p).unwrap();
            removed += 1;
        }
    }
    assert!(removed > 0, "the example scan has colour images to remove");
    let out = scan.with_file_name("decision.json");
    let r = fusebot(&[
        "plan",
        scan.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--analytic",
    ]);
    let stderr = String::from_utf8_lossy(&r.stderr);
    assert_eq!(r.status.code(), Some(0), "{stderr}");
    assert!(
        stderr.contains("warning") && stderr.contains("no colour image"),
        "{stderr}"
    );
    assert!(stderr.contains("target detection is off"), "{stderr}");
    let d: Value = serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap();
    assert_eq!(d["target_detection"], "off: no colour image");
    assert_eq!(d["target_in_sight"], false);
    assert_eq!(d["target_pixels"], 0);
    assert_eq!(d["action"], "grasp");
    let _ = std::fs::remove_dir_all(scan.parent().unwrap());
}
