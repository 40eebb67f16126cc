//! Recordings of the example scan, read back with the MCAP reader: channels, schemas,
//! encodings, one message per topic and step, and every message fitting its schema.

use super::*;
use crate::example::example_scan;
use crate::policy::{Belief, Decision, FuseBot, Perceiver, Policy, Step};
use crate::rf::{LocalizeParams, localize_all};
use crate::vision::VisionSettings;
use crate::vision::grasp::{AnalyticParams, GraspEstimator};
use serde_json::Value;
use std::collections::BTreeMap;
use std::io::Cursor;
use std::path::Path;

/// One message read back: topic, log time (ns) and JSON body.
struct Read {
    topic: String,
    log_time: u64,
    body: Value,
}

/// Every message of `bytes` after checking each channel's schema name and encodings.
fn read_back(bytes: &[u8]) -> Vec<Read> {
    let expected: BTreeMap<&str, Schema> = CHANNELS.into_iter().collect();
    let mut out = Vec::new();
    for m in mcap::MessageStream::new(bytes).unwrap() {
        let m = m.unwrap();
        let schema = m
            .channel
            .schema
            .as_ref()
            .expect("every channel has a schema");
        let want = expected[m.channel.topic.as_str()];
        assert_eq!(schema.name, want.name(), "{}", m.channel.topic);
        assert_eq!(schema.encoding, "jsonschema");
        assert_eq!(m.channel.message_encoding, "json");
        let document: Value = serde_json::from_slice(&schema.data).unwrap();
        let body: Value = serde_json::from_slice(&m.data).unwrap();
        if let Some(why) = schemas::misfit(&document, &body) {
            panic!("{}: {why}", m.channel.topic);
        }
        out.push(Read {
            topic: m.channel.topic.clone(),
            log_time: m.log_time,
            body,
        });
    }
    out
}

/// The example scan's belief (every frame, localized tags), and the decision and perception
/// of FuseBot on its last frame.
fn example_step() -> (
    crate::example::ExampleScan,
    Belief,
    crate::policy::Perception,
    Decision,
) {
    let scan = example_scan(1);
    let target = scan.config.target.clone().unwrap();
    let mut belief = Belief::new(
        scan.config.workspace,
        scan.config.max_range,
        scan.catalog.clone(),
        target,
    );
    for obs in &scan.observations {
        belief.integrate(obs);
    }
    let tags = localize_all(
        &scan.reads,
        &scan.config.workspace,
        &LocalizeParams::default(),
    );
    belief.set_tags(tags.estimates());
    let perceiver = Perceiver::new(
        VisionSettings::default(),
        GraspEstimator::Analytic(AnalyticParams::default()),
    );
    let obs = scan.observations.last().unwrap();
    let perception = perceiver.perceive(obs, &belief).unwrap();
    let decision = FuseBot::default()
        .decide(&Step {
            belief: &belief,
            observation: obs,
            perception: &perception,
        })
        .unwrap();
    (scan, belief, perception, decision)
}

#[test]
fn a_two_step_recording_has_every_channel_and_one_message_per_topic_and_step() {
    let (scan, belief, perception, decision) = example_step();
    let obs = scan.observations.last().unwrap();
    let g = decision.grasp().expect("the example gives a grasp");
    let mut rec = Recorder::new(
        Cursor::new(Vec::new()),
        Path::new("mem.mcap"),
        RecordingSettings::default(),
    )
    .unwrap();
    for (step, time_s, grasp) in [
        (
            1,
            12.5,
            Some((g, GraspOutcome::Executed(crate::search::Lifted::Nothing))),
        ),
        (2, 20.0, None),
    ] {
        rec.record_step(&StepScene {
            step,
            time_s,
            observation: obs,
            masks: &perception.masks,
            belief: &belief,
            grasp,
            reason: &decision.reason,
        })
        .unwrap();
    }
    assert_eq!(rec.steps(), 2);
    let bytes = rec.finish().unwrap().into_inner();
    let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
    let topics: Vec<&str> = summary
        .channels
        .values()
        .map(|c| c.topic.as_str())
        .collect();
    assert_eq!(topics.len(), CHANNELS.len());
    for (t, _) in CHANNELS {
        assert!(topics.contains(&t), "{t}");
    }
    let messages = read_back(&bytes);
    let mut per_topic: BTreeMap<&str, Vec<&Read>> = BTreeMap::new();
    for m in &messages {
        per_topic.entry(m.topic.as_str()).or_default().push(m);
    }
    for (t, _) in CHANNELS {
        let ms = &per_topic[t];
        assert_eq!(ms.len(), 2, "{t}");
        assert_eq!(ms[0].log_time, 12_500_000_000);
        assert_eq!(ms[1].log_time, 20_000_000_000);
    }
    let tf = &per_topic[topic::TF][0].body;
    let c = obs.pose.centre_world();
    assert_eq!(tf["parent_frame_id"], "world");
    assert_eq!(tf["child_frame_id"], "camera");
    assert_eq!(tf["translation"]["z"].as_f64().unwrap(), c.z);
    assert_eq!(
        tf["timestamp"],
        serde_json::json!({"sec": 12, "nsec": 500_000_000})
    );
    let depth = &per_topic[topic::DEPTH][0].body;
    assert_eq!(depth["encoding"], "16UC1");
    let data = base64::decode(depth["data"].as_str().unwrap()).unwrap();
    assert_eq!(data.len(), 320 * 240 * 2);
    let (u, v) = (160, 120);
    let i = (v * 320 + u) * 2;
    let mm = u16::from_le_bytes([data[i], data[i + 1]]);
    assert_eq!(mm, (obs.depth.at(u, v) * 1000.0).round() as u16);
    // The first step draws the grasp; the second, without one, deletes it.
    let grasp = &per_topic[topic::GRASP];
    assert_eq!(grasp[0].body["entities"][0]["id"], "grasp");
    assert_eq!(
        grasp[0].body["entities"][0]["cubes"]
            .as_array()
            .unwrap()
            .len(),
        3
    );
    assert_eq!(grasp[1].body["entities"], serde_json::json!([]));
    assert_eq!(grasp[1].body["deletions"][0]["type"], 1);
    // Every localized tag is drawn, the example's tags with a covariance ellipsoid.
    let tags = &per_topic[topic::TAGS][0].body["entities"];
    assert_eq!(tags.as_array().unwrap().len(), belief.tags().len());
    assert!(!belief.tags().is_empty());
    let occupancy = &per_topic[topic::OCCUPANCY][0].body["entities"][0];
    let cubes = occupancy["cubes"].as_array().unwrap();
    assert!(!cubes.is_empty() && cubes.len() <= 20_000);
    assert_eq!(cubes[0]["size"]["x"], 0.025);
    let visibility = &per_topic[topic::VISIBILITY][0].body["entities"][0];
    assert!(!visibility["cubes"].as_array().unwrap().is_empty());
    let log = &per_topic[topic::LOG][0].body["message"];
    assert!(log.as_str().unwrap().starts_with("step 1: "), "{log}");
    let cloud = &per_topic[topic::POINTS][0].body;
    let n = base64::decode(cloud["data"].as_str().unwrap())
        .unwrap()
        .len()
        / 16;
    assert!(n > 0 && n <= 20_000, "{n}");
}

#[test]
fn times_never_run_backwards_and_a_depth_only_frame_has_no_colour_message() {
    let (scan, belief, perception, decision) = example_step();
    let mut obs = scan.observations.last().unwrap().clone();
    obs.color = None;
    let mut rec = Recorder::new(
        Cursor::new(Vec::new()),
        Path::new("mem.mcap"),
        RecordingSettings {
            max_cubes: 10,
            max_points: 50,
            ..RecordingSettings::default()
        },
    )
    .unwrap();
    for (step, time_s) in [(1, 5.0), (2, 3.0), (3, f64::NAN)] {
        rec.record_step(&StepScene {
            step,
            time_s,
            observation: &obs,
            masks: &perception.masks,
            belief: &belief,
            grasp: decision.grasp().map(|g| (g, GraspOutcome::Planned)),
            reason: &decision.reason,
        })
        .unwrap();
    }
    let bytes = rec.finish().unwrap().into_inner();
    let messages = read_back(&bytes);
    assert!(messages.iter().all(|m| m.topic != topic::COLOR));
    assert!(messages.iter().all(|m| m.log_time == 5_000_000_000));
    for m in messages.iter().filter(|m| m.topic.starts_with("/map/")) {
        assert!(m.body["entities"][0]["cubes"].as_array().unwrap().len() <= 10);
    }
    for m in messages.iter().filter(|m| m.topic == topic::POINTS) {
        let n = base64::decode(m.body["data"].as_str().unwrap())
            .unwrap()
            .len()
            / 16;
        assert!(n <= 50, "{n}");
    }
}

#[test]
fn the_same_step_records_the_same_bytes() {
    let (scan, belief, perception, decision) = example_step();
    let record = || {
        let mut rec = Recorder::new(
            Cursor::new(Vec::new()),
            Path::new("mem.mcap"),
            RecordingSettings::default(),
        )
        .unwrap();
        rec.record_step(&StepScene {
            step: 1,
            time_s: 0.0,
            observation: scan.observations.last().unwrap(),
            masks: &perception.masks,
            belief: &belief,
            grasp: decision.grasp().map(|g| (g, GraspOutcome::Planned)),
            reason: &decision.reason,
        })
        .unwrap();
        rec.finish().unwrap().into_inner()
    };
    assert_eq!(record(), record());
}

/// A writer whose disk is full.
struct Full;

impl std::io::Write for Full {
    fn write(&mut self, _: &[u8]) -> std::io::Result<usize> {
        Err(std::io::Error::other("no space left"))
    }
    fn flush(&mut self) -> std::io::Result<()> {
        Ok(())
    }
}

impl std::io::Seek for Full {
    fn seek(&mut self, _: std::io::SeekFrom) -> std::io::Result<u64> {
        Ok(0)
    }
}

#[test]
fn a_failing_writer_is_an_error_naming_the_file() {
    let e = Recorder::new(
        Full,
        Path::new("out/rec.mcap"),
        RecordingSettings::default(),
    )
    .unwrap_err();
    let mut chain = e.to_string();
    let mut source = std::error::Error::source(&e);
    while let Some(s) = source {
        chain += &format!(": {s}");
        source = s.source();
    }
    assert!(
        chain.starts_with("out/rec.mcap: ") && chain.contains("no space left"),
        "{chain}"
    );
}

/// A writer that takes `left` bytes and then fails, as a disk that fills up.
struct FillsUp {
    left: usize,
    at: u64,
}

impl std::io::Write for FillsUp {
    fn write(&mut self, b: &[u8]) -> std::io::Result<usize> {
        if b.len() > self.left {
            return Err(std::io::Error::other("no space left"));
        }
        self.left -= b.len();
        self.at += b.len() as u64;
        Ok(b.len())
    }
    fn flush(&mut self) -> std::io::Result<()> {
        Ok(())
    }
}

impl std::io::Seek for FillsUp {
    fn seek(&mut self, pos: std::io::SeekFrom) -> std::io::Result<u64> {
        if let std::io::SeekFrom::Start(p) = pos {
            self.at = p;
        }
        Ok(self.at)
    }
}

#[test]
fn a_disk_filling_up_mid_recording_is_an_error_naming_the_file_step_and_topic() {
    let (scan, belief, perception, decision) = example_step();
    let mut rec = Recorder::new(
        FillsUp {
            left: 64 * 1024,
            at: 0,
        },
        Path::new("full.mcap"),
        RecordingSettings::default(),
    )
    .unwrap();
    // Chunks reach the writer when full (1 MiB before compression): within a few steps.
    let e = (1..=10)
        .find_map(|step| {
            rec.record_step(&StepScene {
                step,
                time_s: f64::from(step),
                observation: scan.observations.last().unwrap(),
                masks: &perception.masks,
                belief: &belief,
                grasp: None,
                reason: &decision.reason,
            })
            .err()
            .map(|e| (step, e))
        })
        .expect("the disk fills up");
    let (step, e) = (e.0, e.1.to_string());
    assert!(
        e.starts_with(&format!(
            "full.mcap: cannot write step {step}'s message on /"
        )),
        "{e}"
    );
}
