//! `fusebot perception-eval` measures segmentation and grasping on a couple of simulated scenes.

mod common;
use common::{fresh_dir, fusebot};
use std::process::Command;

#[test]
fn perception_eval_reports_metrics_in_unit_range() {
    let dir = std::env::temp_dir().join(format!("fusebot-perception-eval-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let out = Command::new(env!("CARGO_BIN_EXE_fusebot"))
        .args(["perception-eval", "--scenes", "2", "--seed", "0", "--out"])
        .arg(&dir)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let stdout = String::from_utf8_lossy(&out.stdout);
    for field in [
        "precision",
        "recall",
        "mean IoU",
        "analytic",
        "success rate",
    ] {
        assert!(stdout.contains(field), "no {field:?} in:\n{stdout}");
    }
    let text = std::fs::read_to_string(dir.join("results.json")).unwrap();
    let doc: serde_json::Value = serde_json::from_str(&text).unwrap();
    assert_eq!(doc["scenes"], 2);
    assert!(doc["rule"].as_str().is_some_and(|r| r.contains("IoU")));
    let unit = |v: &serde_json::Value, what: &str| {
        let x = v.as_f64().unwrap_or_else(|| panic!("{what} missing: {v}"));
        assert!((0.0..=1.0).contains(&x), "{what} = {x}");
    };
    let seg = &doc["segmentation"];
    for k in ["precision", "recall", "mean_iou"] {
        unit(&seg[k], k);
    }
    assert!(seg["evaluated_items"].as_u64().unwrap() > 0);
    unit(
        &doc["grasp"]["analytic"]["success_rate"],
        "analytic success rate",
    );
    // GG-CNN runs when the shared weights are present (null otherwise).
    let ggcnn = &doc["grasp"]["ggcnn"];
    if !ggcnn.is_null() {
        unit(&ggcnn["success_rate"], "ggcnn success rate");
    }
    let scenes = doc["per_scene"].as_array().unwrap();
    assert_eq!(scenes.len(), 2);
    for s in scenes {
        for k in ["precision", "recall", "mean_iou"] {
            unit(&s[k], k);
        }
        assert!(s["grasp_analytic"]["success"].is_boolean());
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// `--dressing both --resolution 640x480,1280x720` on one oblique scene (seed 9: views tilted
/// 45°) reports the four conditions, in order, each in the summary table and in
/// `results.json`, with the smallest evaluated item scaled to the resolution; the top-level
/// fields stay those of the plain 640×480 frames, and `--config` sets the segmenter.
#[test]
fn perception_eval_reports_plain_and_dressed_scenes_at_two_resolutions() {
    let dir = fresh_dir("perception-eval-conditions");
    let config = dir.join("old-segmenter.toml");
    std::fs::write(
        &config,
        "[perception.segment]\nhole_fill_max_m2 = 0.0\nfragment_border_m = 0.0\n",
    )
    .unwrap();
    let out_dir = dir.join("out");
    let out = fusebot(&[
        "perception-eval",
        "--scenes",
        "1",
        "--seed",
        "9",
        "--dressing",
        "both",
        "--resolution",
        "640x480,1280x720",
        "--config",
        config.to_str().unwrap(),
        "--out",
        out_dir.to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let stdout = String::from_utf8_lossy(&out.stdout);
    let expected = [
        ("plain", "640x480", 400),
        ("plain", "1280x720", 900),
        ("dressed", "640x480", 400),
        ("dressed", "1280x720", 900),
    ];
    let table = stdout
        .split("segmentation by condition")
        .nth(1)
        .unwrap_or_else(|| panic!("no summary table in:\n{stdout}"));
    let rows: Vec<&str> = table
        .lines()
        .filter(|l| l.starts_with("| plain") || l.starts_with("| dressed"))
        .collect();
    assert_eq!(rows.len(), 4, "{table}");
    for (row, (dressing, res, px)) in rows.iter().zip(expected) {
        assert!(
            row.starts_with(&format!("| {dressing} | {res} | {px} |")),
            "{row}"
        );
    }
    assert!(stdout.contains("success rate"), "{stdout}");

    let text = std::fs::read_to_string(out_dir.join("results.json")).unwrap();
    let doc: serde_json::Value = serde_json::from_str(&text).unwrap();
    assert_eq!(doc["segment_params"]["hole_fill_max_m2"], 0.0);
    assert_eq!(doc["segment_params"]["fragment_border_m"], 0.0);
    let conditions = doc["conditions"].as_array().unwrap();
    assert_eq!(conditions.len(), 4);
    for (c, (dressing, res, px)) in conditions.iter().zip(expected) {
        assert_eq!(c["dressing"], dressing);
        assert_eq!(c["resolution"], res);
        assert_eq!(c["min_item_pixels"], px);
        let seg = &c["segmentation"];
        assert!(seg["evaluated_items"].as_u64().unwrap() > 0, "{c}");
        for k in ["precision", "recall", "mean_iou"] {
            let x = seg[k].as_f64().unwrap_or_else(|| panic!("{k}: {seg}"));
            assert!((0.0..=1.0).contains(&x), "{k} = {x}");
        }
        let scenes = c["per_scene"].as_array().unwrap();
        assert_eq!(scenes.len(), 1);
        assert_eq!(scenes[0]["seed"], 9);
        if dressing == "dressed" {
            assert_eq!(scenes[0]["view_tilt_deg"], 45.0);
        }
    }
    // The top level is the plain 640×480 condition, with its grasps.
    assert_eq!(doc["segmentation"], conditions[0]["segmentation"]);
    assert!(doc["per_scene"][0]["grasp_analytic"]["success"].is_boolean());
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_bad_resolution_is_refused_with_exit_2() {
    let out = fusebot(&["perception-eval", "--scenes", "1", "--resolution", "640x"]);
    assert_eq!(out.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("--resolution"), "{stderr}");
}

/// Grasps are planned and executed for `--config`'s `[gripper]`: with jaws that open 4 cm, no
/// grasp opens wider (the default opens up to 8.5 cm, and seed 0's best grasp does).
#[test]
fn perception_eval_grasps_with_the_configurations_gripper() {
    let openings = |config: Option<&str>| -> Vec<f64> {
        let dir = fresh_dir("perception-eval-gripper");
        let mut args = vec!["perception-eval", "--scenes", "1", "--seed", "0"];
        let cfg = dir.with_extension("toml");
        if let Some(text) = config {
            std::fs::write(&cfg, text).unwrap();
            args.extend(["--config", cfg.to_str().unwrap()]);
        }
        args.extend(["--out", dir.to_str().unwrap()]);
        let out = fusebot(&args);
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let doc: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(dir.join("results.json")).unwrap())
                .unwrap();
        let _ = std::fs::remove_dir_all(&dir);
        let _ = std::fs::remove_file(&cfg);
        doc["per_scene"]
            .as_array()
            .unwrap()
            .iter()
            .filter_map(|s| s["grasp_analytic"]["opening_m"].as_f64())
            .collect()
    };
    let default = openings(None);
    assert!(default.iter().any(|&o| o > 0.04), "{default:?}");
    let narrow = openings(Some(
        "[gripper]\nmax_opening_m = 0.04\npad_width_m = 0.02\n",
    ));
    assert!(
        !narrow.is_empty() && narrow.iter().all(|&o| o <= 0.04 + 1e-12),
        "{narrow:?}"
    );
}
