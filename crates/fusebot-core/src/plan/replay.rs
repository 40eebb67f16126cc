//! A recorded scan directory as a [`Robot`]: what `fusebot plan` runs one step of the search
//! loop on ([`crate::search::plan_step`]).
//!
//! The replay's square scan is every frame of the scan but the one planned on, in the scan's
//! order; its overview pose is the planned frame's pose, and a look from there gives that frame
//! (with its colour image, and the masks the planner gives it as the robot's own: the scan's
//! `frames/NNN.masks.png`, or a segmentation the planner has already made), so the loop
//! integrates it last, as its latest look. The RFID reads are `rfid.csv`'s,
//! localized by the loop; a scan without `rfid.csv` gives its `tags.json` estimates as they are.
//! A recording can neither move its camera elsewhere nor grasp: asking it to is an error.

use super::scan_map::{TagSource, TagsError};
use crate::catalog::Catalog;
use crate::geometry::{CameraPose, Intrinsics};
use crate::io::rfid_csv::read_rfid_csv;
use crate::io::{Scan, ScanError, TargetSpec};
use crate::observation::Observation;
use crate::search::{GraspReport, Robot, RobotScan, Workspace};
use crate::top_down_grasp::TopDownGrasp;
use crate::vision::InstanceMasks;
use std::path::PathBuf;

/// Why the replay of a recorded scan could not do what the loop asked.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ReplayError {
    /// A file of the scan (its path, field and value).
    #[error(transparent)]
    Scan(#[from] ScanError),
    /// The scan's tags (`rfid.csv`, `tags.json`).
    #[error(transparent)]
    Tags(#[from] TagsError),
    /// A look from a pose the scan has no frame from.
    #[error("{}: a recorded scan cannot move its camera: it has no frame from the pose asked for", scan.display())]
    NoFrameAt {
        /// The scan directory.
        scan: PathBuf,
    },
    /// A grasp: a recording cannot execute one.
    #[error("{}: a recorded scan cannot execute a grasp", scan.display())]
    CannotExecute {
        /// The scan directory.
        scan: PathBuf,
    },
    /// A map resolution other than the scan's own.
    #[error("{}: the scan's grid has {has} m voxels, not the {asked} m asked for", scan.display())]
    Resolution {
        /// The scan directory.
        scan: PathBuf,
        /// The resolution asked for, metres.
        asked: f64,
        /// The scan's, metres.
        has: f64,
    },
}

/// A recorded scan replayed as a robot that has already moved to the planned frame's pose.
#[derive(Debug)]
pub struct ScanReplay {
    scan: Scan,
    planned: u32,
    observation: Observation,
    masks: Option<InstanceMasks>,
    catalog: Catalog,
    target: TargetSpec,
    tag_source: TagSource,
}

impl ScanReplay {
    /// The replay of `scan` planning on frame `planned`, whose observation is `observation`
    /// (read from the scan), with `masks` as the robot's own segmentation of it (`None`: the
    /// perceiver segments it). The catalog is read now.
    pub fn new(
        scan: Scan,
        planned: u32,
        observation: Observation,
        masks: Option<InstanceMasks>,
        target: TargetSpec,
    ) -> Result<Self, ScanError> {
        let catalog = scan.read_catalog()?;
        Ok(Self {
            scan,
            planned,
            observation,
            masks,
            catalog,
            target,
            tag_source: TagSource::None,
        })
    }

    /// Where the scan's tags came from (known once [`Robot::scan`] has run).
    pub fn tag_source(&self) -> TagSource {
        self.tag_source
    }

    /// The replayed scan.
    pub fn recorded(&self) -> &Scan {
        &self.scan
    }
}

impl Robot for ScanReplay {
    type Error = ReplayError;

    fn scan(&mut self) -> Result<RobotScan, ReplayError> {
        let mut observations = Vec::with_capacity(self.scan.frames.len());
        for frame in &self.scan.frames {
            if frame.index != self.planned {
                observations.push(self.scan.checked_depth_observation(frame)?);
            }
        }
        let (reads, tags, source) = match self.scan.rfid_csv().map_err(TagsError::Reads)? {
            Some(csv) => (
                read_rfid_csv(&csv).map_err(TagsError::Reads)?,
                None,
                TagSource::RfidCsv,
            ),
            None => match self.scan.read_tags().map_err(TagsError::TagsJson)? {
                Some(doc) => (Vec::new(), Some(doc.estimates()), TagSource::TagsJson),
                None => (Vec::new(), None, TagSource::None),
            },
        };
        self.tag_source = source;
        Ok(RobotScan {
            observations,
            reads,
            frames_dropped: 0,
            tags,
        })
    }

    fn observe(&mut self, pose: &CameraPose) -> Result<Observation, ReplayError> {
        if *pose != self.observation.pose {
            return Err(ReplayError::NoFrameAt {
                scan: self.scan.root.clone(),
            });
        }
        Ok(self.observation.clone())
    }

    fn instance_masks(&mut self, _obs: &Observation) -> Result<Option<InstanceMasks>, ReplayError> {
        Ok(self.masks.clone())
    }

    fn execute(&mut self, _grasp: &TopDownGrasp) -> Result<GraspReport, ReplayError> {
        Err(ReplayError::CannotExecute {
            scan: self.scan.root.clone(),
        })
    }

    fn catalog(&self) -> Catalog {
        self.catalog.clone()
    }

    fn target(&self) -> TargetSpec {
        self.target.clone()
    }

    fn workspace(&self, resolution_m: f64) -> Result<Workspace, ReplayError> {
        let grid = self.scan.config.workspace;
        if resolution_m != grid.resolution() {
            return Err(ReplayError::Resolution {
                scan: self.scan.root.clone(),
                asked: resolution_m,
                has: grid.resolution(),
            });
        }
        Ok(Workspace {
            grid,
            max_range_m: self.scan.config.max_range,
        })
    }

    fn intrinsics(&self) -> &Intrinsics {
        &self.observation.intrinsics
    }

    fn home(&self) -> CameraPose {
        self.observation.pose
    }

    fn elapsed_s(&self) -> f64 {
        0.0
    }
}
