//! The [`Recorder`]: one MCAP file, a channel per topic of [`super::CHANNELS`], and per step
//! one message on each (the colour image only when the frame has one). It is an
//! [`EpisodeObserver`], so a search records itself by adding it to its observers; it only
//! reads what it is shown, so a recorded search decides exactly as an unrecorded one.

use super::error::FoxgloveError;
use super::images::{calibration, color_image, depth_image, mask_image, point_cloud};
use super::messages::{
    FrameTransform, LOG_INFO, Log, Quaternion, SceneEntityDeletion, SceneUpdate, Time, Vector3,
};
use super::scene::{
    GraspOutcome, gripper_entity, occupancy_entity, tag_entities, visibility_entity,
};
use super::{CAMERA_FRAME, CHANNELS, WORLD_FRAME, topic};
use crate::io::Outputs;
use crate::observation::Observation;
use crate::policy::{Belief, PlannedGrasp};
use crate::search::{EpisodeObserver, Lifted, StepView};
use crate::vision::InstanceMasks;
use serde::Serialize;
use std::collections::BTreeMap;
use std::fs::File;
use std::io::{BufWriter, Seek, Write};
use std::path::{Path, PathBuf};

/// How much of the belief a recording draws.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RecordingSettings {
    /// Occupancy voxels are drawn when their probability is at least this fraction of the
    /// most probable voxel's (default 0.05).
    pub occupancy_min_fraction: f32,
    /// At most this many cubes per voxel entity (visibility, occupancy; default 20 000).
    pub max_cubes: usize,
    /// At most this many points per point cloud (default 20 000: every 4th pixel of every
    /// 4th row of a 640 × 480 frame).
    pub max_points: usize,
}

impl Default for RecordingSettings {
    fn default() -> Self {
        Self {
            occupancy_min_fraction: 0.05,
            max_cubes: 20_000,
            max_points: 20_000,
        }
    }
}

/// What one step of a search shows a recording.
#[derive(Debug, Clone, Copy)]
pub struct StepScene<'a> {
    /// Step number, from 1.
    pub step: u32,
    /// When the step ended, seconds since the recording's epoch (a run's robot time; 0 for a
    /// plan). Earlier than a previous step's, it is taken as that step's.
    pub time_s: f64,
    /// The frame the decision was made on (its pose `T_world_camera`).
    pub observation: &'a Observation,
    /// Its instance masks.
    pub masks: &'a InstanceMasks,
    /// The belief: the visibility map, the tags, the occupancy distribution. A search shows
    /// it as it is at the end of the step (after the grasp: a tag read from the lifted item
    /// is gone).
    pub belief: &'a Belief,
    /// The chosen grasp and what became of it; `None` when the policy stopped.
    pub grasp: Option<(&'a PlannedGrasp, GraspOutcome)>,
    /// The policy's reason.
    pub reason: &'a str,
}

/// Writes a Foxglove recording of a search to `W` (an MCAP file, JSON messages, zstd chunks).
pub struct Recorder<W: Write + Seek> {
    writer: mcap::Writer<W>,
    file: PathBuf,
    channels: BTreeMap<&'static str, u16>,
    settings: RecordingSettings,
    sequence: u32,
    last_ns: u64,
    steps: u32,
    failed: Option<FoxgloveError>,
}

impl<W: Write + Seek> std::fmt::Debug for Recorder<W> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Recorder")
            .field("file", &self.file)
            .field("steps", &self.steps)
            .finish_non_exhaustive()
    }
}

impl<W: Write + Seek> Recorder<W> {
    /// Starts a recording on `writer`, with every channel of [`CHANNELS`]; `file` names it in
    /// errors.
    pub fn new(writer: W, file: &Path, settings: RecordingSettings) -> Result<Self, FoxgloveError> {
        let mcap_error = |e| FoxgloveError::Mcap {
            file: file.to_owned(),
            source: Box::new(e),
        };
        let mut writer = mcap::WriteOptions::new()
            .library(format!("fusebot {}", env!("CARGO_PKG_VERSION")))
            .compression(Some(mcap::Compression::Zstd))
            // One thread: the same bytes on every machine, and no threads beside rayon's.
            .compression_threads(0)
            .create(writer)
            .map_err(mcap_error)?;
        let mut schemas = BTreeMap::new();
        let mut channels = BTreeMap::new();
        for (name, schema) in CHANNELS {
            let id = match schemas.get(&schema) {
                Some(&id) => id,
                None => {
                    let id = writer
                        .add_schema(schema.name(), "jsonschema", &schema.bytes())
                        .map_err(mcap_error)?;
                    schemas.insert(schema, id);
                    id
                }
            };
            let channel = writer
                .add_channel(id, name, "json", &BTreeMap::new())
                .map_err(mcap_error)?;
            channels.insert(name, channel);
        }
        Ok(Self {
            writer,
            file: file.to_owned(),
            channels,
            settings,
            sequence: 0,
            last_ns: 0,
            steps: 0,
            failed: None,
        })
    }

    /// Steps recorded so far.
    pub fn steps(&self) -> u32 {
        self.steps
    }

    /// Writes `message` as JSON on `topic` at `ns`.
    fn put<M: Serialize>(
        &mut self,
        topic: &'static str,
        step: u32,
        ns: u64,
        message: &M,
    ) -> Result<(), FoxgloveError> {
        let channel_id = self.channels[topic];
        let data = serde_json::to_vec(message).expect("a Foxglove message always serializes");
        self.sequence = self.sequence.wrapping_add(1);
        self.writer
            .write_to_known_channel(
                &mcap::records::MessageHeader {
                    channel_id,
                    sequence: self.sequence,
                    log_time: ns,
                    publish_time: ns,
                },
                &data,
            )
            .map_err(|e| FoxgloveError::Message {
                file: self.file.clone(),
                topic,
                step,
                source: Box::new(e),
            })
    }

    /// Records one step: one message on every channel (none on the colour channel for a
    /// depth-only frame), all at the step's time.
    pub fn record_step(&mut self, s: &StepScene<'_>) -> Result<(), FoxgloveError> {
        let wanted = if s.time_s.is_finite() && s.time_s > 0.0 {
            (s.time_s * 1e9).round().min(u64::MAX as f64) as u64
        } else {
            0
        };
        let ns = wanted.max(self.last_ns);
        self.last_ns = ns;
        let t = Time::from_ns(ns);
        let step = s.step;
        let obs = s.observation;
        let iso = obs.pose.isometry();
        let c = iso.translation.vector;
        self.put(
            topic::TF,
            step,
            ns,
            &FrameTransform {
                timestamp: t,
                parent_frame_id: WORLD_FRAME.to_owned(),
                child_frame_id: CAMERA_FRAME.to_owned(),
                translation: Vector3::new([c.x, c.y, c.z]),
                rotation: Quaternion::of(&iso.rotation),
            },
        )?;
        self.put(
            topic::CALIBRATION,
            step,
            ns,
            &calibration(&obs.intrinsics, t),
        )?;
        self.put(topic::DEPTH, step, ns, &depth_image(obs, t))?;
        if let Some(color) = color_image(obs, t) {
            self.put(topic::COLOR, step, ns, &color)?;
        }
        self.put(topic::MASKS, step, ns, &mask_image(s.masks, t))?;
        let cloud = point_cloud(obs, self.settings.max_points, t);
        self.put(topic::POINTS, step, ns, &cloud)?;
        let visibility = visibility_entity(s.belief.map(), t, self.settings.max_cubes);
        self.put(
            topic::VISIBILITY,
            step,
            ns,
            &SceneUpdate {
                deletions: Vec::new(),
                entities: vec![visibility],
            },
        )?;
        let occupancy = match s.belief.distribution() {
            Ok((dist, _)) => SceneUpdate {
                deletions: Vec::new(),
                entities: vec![occupancy_entity(
                    dist,
                    t,
                    self.settings.occupancy_min_fraction,
                    self.settings.max_cubes,
                )],
            },
            // No distribution (nothing left where the target could be): an empty scene.
            Err(_) => SceneUpdate {
                deletions: vec![SceneEntityDeletion::all(t)],
                entities: Vec::new(),
            },
        };
        self.put(topic::OCCUPANCY, step, ns, &occupancy)?;
        let target_epc = s.belief.target().epc.as_ref();
        self.put(
            topic::TAGS,
            step,
            ns,
            &SceneUpdate {
                deletions: vec![SceneEntityDeletion::all(t)],
                entities: tag_entities(s.belief.tags(), target_epc, t),
            },
        )?;
        let grasp = match s.grasp {
            Some((g, outcome)) => SceneUpdate {
                deletions: Vec::new(),
                entities: vec![gripper_entity(g, outcome, t)],
            },
            None => SceneUpdate {
                deletions: vec![SceneEntityDeletion::all(t)],
                entities: Vec::new(),
            },
        };
        self.put(topic::GRASP, step, ns, &grasp)?;
        let outcome = s
            .grasp
            .map_or("no grasp".to_owned(), |(g, o)| match g.label {
                Some(l) => format!("grasp mask {l}: {}", o.name()),
                None => format!("grasp: {}", o.name()),
            });
        self.put(
            topic::LOG,
            step,
            ns,
            &Log {
                timestamp: t,
                level: LOG_INFO,
                message: format!("step {step}: {}; {outcome}", s.reason),
                name: "fusebot".to_owned(),
                file: String::new(),
                line: 0,
            },
        )?;
        self.steps += 1;
        Ok(())
    }

    /// Finishes the file (its summary and footer) and gives the writer back; the first error
    /// of a step recorded as an [`EpisodeObserver`], if any, instead.
    pub fn finish(mut self) -> Result<W, FoxgloveError> {
        if let Some(e) = self.failed.take() {
            return Err(e);
        }
        self.writer.finish().map_err(|e| FoxgloveError::Mcap {
            file: self.file.clone(),
            source: Box::new(e),
        })?;
        Ok(self.writer.into_inner())
    }
}

/// A recording written to a file staged in an [`Outputs`] set.
pub type FileRecorder = Recorder<BufWriter<File>>;

impl FileRecorder {
    /// Stages `path` in `outputs` ([`Outputs::stage_file`]: an unwritable path fails here,
    /// before any search) and starts a recording there; it appears at `path` when `outputs`
    /// is committed after [`FileRecorder::finish_file`].
    pub fn stage(
        outputs: &mut Outputs,
        path: &Path,
        settings: RecordingSettings,
    ) -> Result<Self, FoxgloveError> {
        let file = outputs.stage_file(path, "the Foxglove recording (--mcap)")?;
        Self::new(BufWriter::new(file), path, settings)
    }

    /// Finishes the recording and flushes it to its staged file.
    pub fn finish_file(self) -> Result<(), FoxgloveError> {
        let file = self.file.clone();
        let writer = self.finish()?;
        writer
            .into_inner()
            .map_err(|e| FoxgloveError::Io {
                file,
                source: e.into_error(),
            })
            .map(drop)
    }
}

/// What a step's log line says came up (`record.lifted`).
fn lifted_named(name: &str) -> Option<Lifted> {
    [Lifted::Nothing, Lifted::Distractor, Lifted::Target]
        .into_iter()
        .find(|l| l.name() == name)
}

impl<W: Write + Seek> EpisodeObserver for Recorder<W> {
    /// Records the step; a failure is kept for [`Recorder::finish`] and stops the recording.
    fn step(&mut self, view: &StepView<'_>) {
        if self.failed.is_some() {
            return;
        }
        let r = view.record;
        let outcome = match r.lifted.and_then(lifted_named) {
            Some(l) => GraspOutcome::Executed(l),
            None => GraspOutcome::Planned,
        };
        let scene = StepScene {
            step: r.step,
            time_s: r.robot_time_s,
            observation: view.observation,
            masks: &view.perception.masks,
            belief: view.belief,
            grasp: view.decision.grasp().map(|g| (g, outcome)),
            reason: &view.decision.reason,
        };
        if let Err(e) = self.record_step(&scene) {
            self.failed = Some(e);
        }
    }
}
