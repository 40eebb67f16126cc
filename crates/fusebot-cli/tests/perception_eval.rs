//! `fusebot perception-eval` measures segmentation and grasping on a couple of simulated scenes.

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
