//! `--mcap OUT.mcap` of `fusebot plan` and `fusebot run`: the Foxglove recording read back
//! with the MCAP reader (channels, schemas, encodings, messages per step, the fields Foxglove
//! requires), the same decisions as without it, and refused paths before anything runs.

mod common;
use common::{example_scan, fresh_dir, fusebot};

use fusebot_core::io::foxglove::base64;
use fusebot_core::io::foxglove::schemas::misfit;
use serde_json::Value;
use std::collections::BTreeMap;
use std::path::Path;

/// The Foxglove schema of each topic, as docs/formats.md lists them.
const TOPICS: [(&str, &str); 11] = [
    ("/tf", "foxglove.FrameTransform"),
    ("/camera/calibration", "foxglove.CameraCalibration"),
    ("/camera/depth", "foxglove.RawImage"),
    ("/camera/color", "foxglove.RawImage"),
    ("/camera/masks", "foxglove.RawImage"),
    ("/camera/points", "foxglove.PointCloud"),
    ("/map/visibility", "foxglove.SceneUpdate"),
    ("/map/occupancy", "foxglove.SceneUpdate"),
    ("/tags", "foxglove.SceneUpdate"),
    ("/grasp", "foxglove.SceneUpdate"),
    ("/log", "foxglove.Log"),
];

/// A recording read back: each topic's messages (log time in ns, JSON body), in file order.
struct Recording {
    topics: BTreeMap<String, Vec<(u64, Value)>>,
}

impl Recording {
    fn on(&self, topic: &str) -> &[(u64, Value)] {
        self.topics.get(topic).map_or(&[], Vec::as_slice)
    }
}

/// Reads `path`, checking every channel's schema name and encodings against [`TOPICS`] and
/// every message against its channel's schema and against what Foxglove needs of it.
fn read(path: &Path) -> Recording {
    let bytes = std::fs::read(path).unwrap();
    let summary = mcap::Summary::read(&bytes).unwrap().expect("a summary");
    let mut channels: Vec<&str> = summary
        .channels
        .values()
        .map(|c| c.topic.as_str())
        .collect();
    channels.sort();
    let mut expected: Vec<&str> = TOPICS.iter().map(|(t, _)| *t).collect();
    expected.sort();
    assert_eq!(channels, expected);
    let mut topics: BTreeMap<String, Vec<(u64, Value)>> = BTreeMap::new();
    for m in mcap::MessageStream::new(&bytes).unwrap() {
        let m = m.unwrap();
        let topic = m.channel.topic.as_str();
        let schema = m.channel.schema.as_ref().unwrap();
        let want = TOPICS.iter().find(|(t, _)| *t == topic).unwrap().1;
        assert_eq!(schema.name, want, "{topic}");
        assert_eq!(schema.encoding, "jsonschema", "{topic}");
        assert_eq!(m.channel.message_encoding, "json", "{topic}");
        let document: Value = serde_json::from_slice(&schema.data).unwrap();
        let body: Value = serde_json::from_slice(&m.data).unwrap();
        if let Some(why) = misfit(&document, &body) {
            panic!("{topic}: {why}");
        }
        check_foxglove_fields(want, &body);
        topics
            .entry(topic.to_owned())
            .or_default()
            .push((m.log_time, body));
    }
    Recording { topics }
}

fn time_ok(t: &Value) -> bool {
    t["sec"].is_u64() && t["nsec"].as_u64().is_some_and(|n| n < 1_000_000_000)
}

fn vector_ok(v: &Value, keys: &[&str]) -> bool {
    keys.iter()
        .all(|k| v[*k].is_f64() || v[*k].is_i64() || v[*k].is_u64())
}

fn pose_ok(p: &Value) -> bool {
    vector_ok(&p["position"], &["x", "y", "z"])
        && vector_ok(&p["orientation"], &["x", "y", "z", "w"])
}

/// The fields Foxglove reads of each schema, checked by hand (not from the stored schema).
fn check_foxglove_fields(schema: &str, m: &Value) {
    match schema {
        "foxglove.RawImage" => {
            assert!(time_ok(&m["timestamp"]));
            assert_eq!(m["frame_id"], "camera");
            let bpp = match m["encoding"].as_str().unwrap() {
                "16UC1" => 2,
                "rgb8" => 3,
                other => panic!("encoding {other}"),
            };
            let (w, h, step) = (
                m["width"].as_u64().unwrap(),
                m["height"].as_u64().unwrap(),
                m["step"].as_u64().unwrap(),
            );
            assert_eq!(step, w * bpp);
            let data = base64::decode(m["data"].as_str().unwrap()).unwrap();
            assert_eq!(data.len() as u64, step * h);
        }
        "foxglove.CameraCalibration" => {
            assert_eq!(m["frame_id"], "camera");
            assert_eq!(m["K"].as_array().unwrap().len(), 9);
            assert_eq!(m["P"].as_array().unwrap().len(), 12);
            assert_eq!(m["distortion_model"], "plumb_bob");
        }
        "foxglove.PointCloud" => {
            assert_eq!(m["frame_id"], "world");
            assert!(pose_ok(&m["pose"]));
            let stride = m["point_stride"].as_u64().unwrap();
            let names: Vec<&str> = m["fields"]
                .as_array()
                .unwrap()
                .iter()
                .map(|f| {
                    assert!(f["offset"].as_u64().unwrap() < stride);
                    f["name"].as_str().unwrap()
                })
                .collect();
            assert!(["x", "y", "z"].iter().all(|n| names.contains(n)));
            let data = base64::decode(m["data"].as_str().unwrap()).unwrap();
            assert_eq!(data.len() as u64 % stride, 0);
            assert!(data.len() as u64 / stride <= 20_000);
        }
        "foxglove.SceneUpdate" => {
            for d in m["deletions"].as_array().unwrap() {
                assert!(time_ok(&d["timestamp"]) && d["type"].is_u64());
            }
            for e in m["entities"].as_array().unwrap() {
                assert!(time_ok(&e["timestamp"]));
                assert_eq!(e["frame_id"], "world");
                assert!(!e["id"].as_str().unwrap().is_empty());
                for kind in ["cubes", "spheres"] {
                    for c in e[kind].as_array().unwrap() {
                        assert!(pose_ok(&c["pose"]), "{c}");
                        assert!(vector_ok(&c["size"], &["x", "y", "z"]));
                        assert!(vector_ok(&c["color"], &["r", "g", "b", "a"]));
                    }
                }
                assert!(e["cubes"].as_array().unwrap().len() <= 20_000);
            }
        }
        "foxglove.FrameTransform" => {
            assert_eq!(m["parent_frame_id"], "world");
            assert_eq!(m["child_frame_id"], "camera");
            assert!(vector_ok(&m["translation"], &["x", "y", "z"]));
            assert!(vector_ok(&m["rotation"], &["x", "y", "z", "w"]));
        }
        "foxglove.Log" => {
            assert!(!m["message"].as_str().unwrap().is_empty());
            assert!(m["level"].is_u64());
        }
        other => panic!("schema {other}"),
    }
}

fn meta<'a>(entity: &'a Value, key: &str) -> &'a str {
    entity["metadata"]
        .as_array()
        .unwrap()
        .iter()
        .find(|kv| kv["key"] == key)
        .unwrap_or_else(|| panic!("no {key} in {entity}"))["value"]
        .as_str()
        .unwrap()
}

fn ok(args: &[&str]) -> String {
    let r = fusebot(args);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    String::from_utf8_lossy(&r.stdout).into_owned()
}

#[test]
fn plan_records_its_decision_as_one_step_on_every_topic() {
    let scan = example_scan("fox-plan");
    let root = scan.parent().unwrap();
    let rec = root.join("rec/plan.mcap");
    let with = root.join("with.json");
    let without = root.join("without.json");
    let s = scan.to_str().unwrap();
    ok(&[
        "plan",
        s,
        "--out",
        with.to_str().unwrap(),
        "--analytic",
        "--mcap",
        rec.to_str().unwrap(),
    ]);
    ok(&["plan", s, "--out", without.to_str().unwrap(), "--analytic"]);
    assert_eq!(
        std::fs::read(&with).unwrap(),
        std::fs::read(&without).unwrap(),
        "the recording changes nothing of the decision"
    );
    let r = read(&rec);
    for (topic, _) in TOPICS {
        assert_eq!(r.on(topic).len(), 1, "{topic}");
        assert_eq!(r.on(topic)[0].0, 0, "{topic}: a plan is at time 0");
    }
    let decision: Value = serde_json::from_str(&std::fs::read_to_string(&with).unwrap()).unwrap();
    let grasp = &r.on("/grasp")[0].1["entities"][0];
    assert_eq!(meta(grasp, "outcome"), "planned");
    assert_eq!(
        meta(grasp, "mask"),
        decision["chosen"]["label"].to_string(),
        "{decision}"
    );
    // The gripper's fingers sit either side of the planned grasp centre.
    let centre: Vec<f64> = decision["chosen"]["grasp"]["position"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect();
    let fingers = &grasp["cubes"].as_array().unwrap()[..2];
    for axis in ["x", "y"] {
        let i = if axis == "x" { 0 } else { 1 };
        let mid = (fingers[0]["pose"]["position"][axis].as_f64().unwrap()
            + fingers[1]["pose"]["position"][axis].as_f64().unwrap())
            / 2.0;
        assert!(
            (mid - centre[i]).abs() < 1e-9,
            "{axis}: {mid} vs {}",
            centre[i]
        );
    }
    // The example's three tags, localized from rfid.csv, each with its ellipsoid.
    let tags = r.on("/tags")[0].1["entities"].as_array().unwrap();
    assert_eq!(tags.len(), 3);
    assert!(
        tags.iter()
            .all(|t| t["spheres"].as_array().unwrap().len() == 2)
    );
    let occupancy = &r.on("/map/occupancy")[0].1["entities"][0];
    assert_eq!(meta(occupancy, "min_fraction_of_peak"), "0.05");
    assert!(!occupancy["cubes"].as_array().unwrap().is_empty());
    // The same scan records the same bytes.
    let again = root.join("again.mcap");
    ok(&[
        "plan",
        s,
        "--out",
        without.to_str().unwrap(),
        "--analytic",
        "--mcap",
        again.to_str().unwrap(),
    ]);
    assert_eq!(std::fs::read(&rec).unwrap(), std::fs::read(&again).unwrap());
    let _ = std::fs::remove_dir_all(root);
}

#[test]
fn a_depth_only_plan_records_no_colour_image() {
    let scan = example_scan("fox-depth-only");
    for e in std::fs::read_dir(scan.join("frames")).unwrap() {
        let p = e.unwrap().path();
        if p.to_string_lossy().ends_with(".color.png") {
            std::fs::remove_file(&p).unwrap();
        }
    }
    let root = scan.parent().unwrap();
    let rec = root.join("depth.mcap");
    ok(&[
        "plan",
        scan.to_str().unwrap(),
        "--out",
        root.join("d.json").to_str().unwrap(),
        "--analytic",
        "--mcap",
        rec.to_str().unwrap(),
    ]);
    let r = read(&rec);
    assert!(r.on("/camera/color").is_empty());
    assert_eq!(r.on("/camera/depth").len(), 1);
    let _ = std::fs::remove_dir_all(root);
}

/// The log lines of `dir/log.jsonl` without the wall-clock fields.
fn decisions(dir: &Path) -> Vec<Value> {
    std::fs::read_to_string(dir.join("log.jsonl"))
        .unwrap()
        .lines()
        .map(|l| {
            let mut v: Value = serde_json::from_str(l).unwrap();
            let o = v.as_object_mut().unwrap();
            o.remove("timings");
            o.remove("compute_s");
            v
        })
        .collect()
}

/// `fusebot run` of the small tagged scene the tests use (five steps of FuseBot) into `out`,
/// with `extra` options.
fn run(out: &Path, extra: &[&str]) -> std::process::Output {
    let mut args = vec![
        "run",
        "table1/tagged",
        "--seed",
        "2",
        "--policy",
        "fusebot",
        "--analytic",
        "--no-pictures",
        "--out",
        out.to_str().unwrap(),
    ];
    args.extend_from_slice(extra);
    fusebot(&args)
}

#[test]
fn run_records_every_step_at_its_robot_time_and_decides_as_without() {
    let root = fresh_dir("fox-run");
    let rec = root.join("run.mcap");
    let r = run(&root.join("with"), &["--mcap", rec.to_str().unwrap()]);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let stdout = String::from_utf8_lossy(&r.stdout);
    assert!(stdout.contains("Foxglove recording: "), "{stdout}");
    assert!(run(&root.join("without"), &[]).status.success());
    let with = decisions(&root.join("with"));
    assert_eq!(
        with,
        decisions(&root.join("without")),
        "same seed, same decisions"
    );
    let steps: Vec<&Value> = with.iter().filter(|l| l["type"] == "step").collect();
    assert!(!steps.is_empty());
    let r = read(&rec);
    for (topic, _) in TOPICS {
        let ms = r.on(topic);
        assert_eq!(ms.len(), steps.len(), "{topic}: one message per step");
        for (m, s) in ms.iter().zip(&steps) {
            let want = (s["robot_time_s"].as_f64().unwrap() * 1e9).round() as u64;
            assert_eq!(m.0, want, "{topic} at step {}", s["step"]);
        }
    }
    for ((_, grasp), s) in r.on("/grasp").iter().zip(&steps) {
        match s["lifted"].as_str() {
            Some(lifted) => assert_eq!(meta(&grasp["entities"][0], "outcome"), lifted),
            None => assert_eq!(grasp["entities"], serde_json::json!([])),
        }
    }
    for ((_, tf), s) in r.on("/tf").iter().zip(&steps) {
        assert_eq!(tf["translation"]["z"], s["view"]["translation"][2]);
    }
    // Each step shows the tags in use at its end: the scan's, less those read from lifted
    // items so far; the tagged target's own tag green.
    let header = &with[0];
    let target = header["target_epc"].as_str().unwrap();
    let mut known: Vec<String> = header["tags"]
        .as_array()
        .unwrap()
        .iter()
        .map(|t| format!("tag/{}", t[0].as_str().unwrap()))
        .collect();
    for ((_, tags), s) in r.on("/tags").iter().zip(&steps) {
        if let Some(lifted) = s["lifted_tag"].as_str() {
            known.retain(|id| *id != format!("tag/{lifted}"));
        }
        let ids: Vec<&str> = tags["entities"]
            .as_array()
            .unwrap()
            .iter()
            .map(|e| e["id"].as_str().unwrap())
            .collect();
        assert_eq!(ids, known, "step {}", s["step"]);
        for e in tags["entities"].as_array().unwrap() {
            let is_target = e["id"] == format!("tag/{target}");
            assert_eq!(meta(e, "target"), is_target.to_string());
        }
    }
    assert!(
        r.on("/tags")[0].1["entities"]
            .as_array()
            .unwrap()
            .iter()
            .any(|e| e["id"] == format!("tag/{target}")),
        "the target's tag is drawn before it is lifted"
    );
    let _ = std::fs::remove_dir_all(&root);
}

#[test]
fn an_unwritable_recording_path_is_refused_by_name_before_anything_runs() {
    let root = fresh_dir("fox-bad");
    let blocker = root.join("a-file");
    std::fs::write(&blocker, "not a directory").unwrap();
    let inside = blocker.join("run.mcap");
    let out = root.join("out");
    let r = run(&out, &["--mcap", inside.to_str().unwrap()]);
    assert_eq!(r.status.code(), Some(2));
    let err = String::from_utf8_lossy(&r.stderr);
    assert!(
        err.contains("a-file") && err.contains("Foxglove recording"),
        "{err}"
    );
    assert!(
        !out.exists(),
        "nothing written: {:?}",
        std::fs::read_dir(&out).ok()
    );
    // A directory, and the decision's own path, are refused too.
    let scan = example_scan("fox-bad-plan");
    let decision = root.join("d.json");
    for (mcap, needle) in [
        (root.clone(), "directory"),
        (decision.clone(), "the decision"),
        (scan.join("scan.toml"), "an input of this command"),
    ] {
        let r = fusebot(&[
            "plan",
            scan.to_str().unwrap(),
            "--out",
            decision.to_str().unwrap(),
            "--analytic",
            "--mcap",
            mcap.to_str().unwrap(),
        ]);
        assert_eq!(r.status.code(), Some(2), "{}", mcap.display());
        let err = String::from_utf8_lossy(&r.stderr);
        assert!(err.contains(needle), "{}: {err}", mcap.display());
        assert!(!decision.exists());
    }
    // The run's own log is refused before the run, too.
    let log = out.join("log.jsonl");
    let r = run(&out, &["--mcap", log.to_str().unwrap()]);
    assert_eq!(r.status.code(), Some(2));
    let err = String::from_utf8_lossy(&r.stderr);
    assert!(
        err.contains("log.jsonl") && err.contains("the step log"),
        "{err}"
    );
    assert!(!log.exists());
    let _ = std::fs::remove_dir_all(&root);
    let _ = std::fs::remove_dir_all(scan.parent().unwrap());
}
