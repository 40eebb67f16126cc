//! `fusebot grasp-model fit|eval` on a small synthetic log.

mod common;
use common::{fresh_dir, fusebot};

use fusebot_core::grasp_success::{GraspFeatures, GraspSuccessModel, RELIABILITY_SIZE};
use fusebot_core::io::png_image::read_rgb_png;
use serde_json::{Value, json};
use std::path::Path;

/// A fixed-seed xorshift in [0, 1).
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> f64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// A step log of `n` grasps whose lift odds rise with jaw clearance and fall with cover,
/// with an episode line, a step without a grasp and a cut-short last line mixed in.
fn write_log(path: &Path, n: usize, seed: u64) {
    let mut rng = Rng(seed);
    let mut lines = vec![json!({"type": "episode", "policy": "fusebot"}).to_string()];
    for i in 0..n {
        let clearance = rng.next() * 0.06 - 0.03;
        let covered = rng.next();
        let f = GraspFeatures {
            map_quality: Some(rng.next()),
            jaw_clearance_m: clearance,
            chord_width_m: 0.04 + 0.02 * rng.next(),
            width_margin_m: 0.03,
            covered_fraction: covered,
            higher_neighbours: (rng.next() * 3.0) as u32,
            mask_area_m2: 0.004,
            top_height_m: 0.08,
            height_above_jaws_m: 0.02,
            centre_offset_m: 0.002,
            roundness: 0.7,
            valid_depth_fraction: 1.0,
            at_image_border: rng.next() < 0.2,
            repeats_failure: false,
            repeats_unheld_failure: false,
        };
        let z = 0.2 + 80.0 * clearance - 2.0 * covered;
        let lifted = rng.next() < 1.0 / (1.0 + (-z).exp());
        let lifted = if !lifted {
            "nothing"
        } else if i % 7 == 0 {
            "target"
        } else {
            "distractor"
        };
        lines.push(
            json!({"type": "step", "step": i + 1, "reason": "best score",
                "grasp": {"label": 2, "pixel": [10, 20], "quality": 0.5, "features": f},
                "lifted": lifted})
            .to_string(),
        );
    }
    lines.push(json!({"type": "step", "step": n + 1, "grasp": null, "lifted": null}).to_string());
    let mut text = lines.join("\n");
    text.push_str("\n{\"type\": \"step\", \"grasp\": {\"feat");
    std::fs::write(path, text).unwrap();
}

fn run_ok(args: &[&str]) -> String {
    let r = fusebot(args);
    assert!(
        r.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&r.stderr)
    );
    String::from_utf8_lossy(&r.stdout).into_owned()
}

#[test]
fn fit_then_eval_writes_a_model_metrics_and_a_reliability_png() {
    let d = fresh_dir("grasp-model");
    let log = d.join("logs/run.jsonl");
    std::fs::create_dir_all(log.parent().unwrap()).unwrap();
    write_log(&log, 400, 7);
    let model = d.join("model.json");
    let (logs, m) = (d.join("logs"), model.to_str().unwrap());
    let out = run_ok(&["grasp-model", "fit", logs.to_str().unwrap(), "--out", m]);
    assert!(out.contains("fitted 400 attempts"), "{out}");
    assert!(out.contains("ECE") && out.contains("AUC"), "{out}");

    let first = std::fs::read(&model).unwrap();
    run_ok(&["grasp-model", "fit", logs.to_str().unwrap(), "--out", m]);
    assert_eq!(
        std::fs::read(&model).unwrap(),
        first,
        "same logs, same bytes"
    );

    let parsed = GraspSuccessModel::load(&model).unwrap();
    assert_eq!(parsed.trained_on().attempts, 400);
    assert_eq!(parsed.trained_on().sources, [log.display().to_string()]);
    assert!(parsed.features().iter().all(|f| !f.contains("map_quality")));
    assert!(parsed.features().iter().any(|f| f == "at_image_border"));
    let v: Value = serde_json::from_slice(&first).unwrap();
    assert_eq!(v["format"], "fusebot-grasp-success/1");
    let names: Vec<&str> = v["features"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_str().unwrap())
        .collect();
    let clearance = names.iter().position(|n| *n == "jaw_clearance_m").unwrap();
    let covered = names.iter().position(|n| *n == "covered_fraction").unwrap();
    assert!(v["weights"][clearance].as_f64().unwrap() > 0.3);
    assert!(v["weights"][covered].as_f64().unwrap() < -0.3);

    let eval = d.join("eval");
    let out = run_ok(&[
        "grasp-model",
        "eval",
        m,
        log.to_str().unwrap(),
        "--out",
        eval.to_str().unwrap(),
    ]);
    assert!(
        out.contains("400 attempts") && out.contains("map quality"),
        "{out}"
    );
    let metrics: Value =
        serde_json::from_str(&std::fs::read_to_string(eval.join("metrics.json")).unwrap()).unwrap();
    assert_eq!(metrics["attempts"], 400);
    let ece = metrics["ece"].as_f64().unwrap();
    assert!(ece < 0.1, "training-set ECE {ece}");
    assert!(metrics["auc"].as_f64().unwrap() > 0.7);
    assert!(metrics["brier"].as_f64().unwrap() < 0.25);
    assert!(metrics["log_loss"].as_f64().unwrap() > 0.0);
    let bins = metrics["bins"].as_array().unwrap();
    assert_eq!(bins.len(), 10);
    let total: u64 = bins.iter().map(|b| b["count"].as_u64().unwrap()).sum();
    assert_eq!(total, 400);
    // The map quality here is noise: it ranks no better than chance, roughly.
    let mq = &metrics["map_quality"];
    assert!((mq["auc"].as_f64().unwrap() - 0.5).abs() < 0.15, "{mq}");
    assert_eq!(mq["bins"].as_array().unwrap().len(), 10);

    let png = read_rgb_png(&eval.join("reliability.png")).unwrap();
    assert_eq!((png.width(), png.height()), RELIABILITY_SIZE);
}

#[test]
fn fit_with_chosen_features_and_penalty() {
    let d = fresh_dir("grasp-model-features");
    let log = d.join("run.jsonl");
    write_log(&log, 200, 3);
    let model = d.join("m.json");
    run_ok(&[
        "grasp-model",
        "fit",
        log.to_str().unwrap(),
        "--out",
        model.to_str().unwrap(),
        "--features",
        "jaw_clearance_m,map_quality",
        "--l2",
        "0.5",
    ]);
    let m = GraspSuccessModel::load(&model).unwrap();
    assert_eq!(m.features(), ["jaw_clearance_m", "map_quality"]);
    assert_eq!(m.l2(), 0.5);
}

#[test]
fn bad_input_exits_2_naming_what_is_wrong() {
    let d = fresh_dir("grasp-model-bad");
    let log = d.join("run.jsonl");
    write_log(&log, 50, 1);
    let (l, m) = (log.to_str().unwrap(), d.join("m.json"));
    let m = m.to_str().unwrap();
    let expect_2 = |args: &[&str], needle: &str| {
        let r = fusebot(args);
        let err = String::from_utf8_lossy(&r.stderr);
        assert_eq!(r.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(needle), "{args:?}: {err} lacks {needle}");
    };
    expect_2(
        &["grasp-model", "fit", "/nonexistent/x.jsonl", "--out", m],
        "/nonexistent/x.jsonl",
    );
    expect_2(
        &[
            "grasp-model",
            "fit",
            l,
            "--out",
            m,
            "--features",
            "jaw_width",
        ],
        "jaw_width",
    );
    let malformed = d.join("bad.jsonl");
    let text = std::fs::read_to_string(&log)
        .unwrap()
        .replacen("\"roundness\"", "\"roundnes\"", 1);
    std::fs::write(&malformed, text).unwrap();
    expect_2(
        &[
            "grasp-model",
            "fit",
            malformed.to_str().unwrap(),
            "--out",
            m,
        ],
        "bad.jsonl:2",
    );
    let one_class = d.join("one.jsonl");
    let text = std::fs::read_to_string(&log)
        .unwrap()
        .replace("\"distractor\"", "\"nothing\"")
        .replace("\"target\"", "\"nothing\"");
    std::fs::write(&one_class, text).unwrap();
    expect_2(
        &[
            "grasp-model",
            "fit",
            one_class.to_str().unwrap(),
            "--out",
            m,
        ],
        "lifted nothing",
    );
    let not_a_model = d.join("model.json");
    std::fs::write(&not_a_model, "{\"format\": \"other\"}").unwrap();
    let out = d.join("eval");
    expect_2(
        &[
            "grasp-model",
            "eval",
            not_a_model.to_str().unwrap(),
            l,
            "--out",
            out.to_str().unwrap(),
        ],
        "model.json",
    );
}
