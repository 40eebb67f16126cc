//! [`SearchSettings`]: everything about a search that is not the robot, the chooser or
//! perception.

use crate::config::{EpisodeRules, RunConfig};
use crate::occupancy::{RfKernelModel, TargetKernelModel};
use crate::rf::LocalizeParams;

/// The stopping rules, the robot's map grid, how it localizes tags and turns them into RF
/// kernels. Built from a run configuration by [`SearchSettings::from_config`]; the default is
/// the default configuration's.
#[derive(Debug, Clone, PartialEq)]
pub struct SearchSettings {
    /// The stopping rules.
    pub rules: EpisodeRules,
    /// The RF kernel model of the occupancy distribution.
    pub rf_kernel: RfKernelModel,
    /// How the target's shape enters the occupancy distribution.
    pub target_kernel: TargetKernelModel,
    /// The voxel edge of the robot's map, metres (the robot's workspace box, this grid).
    pub resolution_m: f64,
    /// The RFID localizers' settings.
    pub localize: LocalizeParams,
}

impl SearchSettings {
    /// The settings of a run configuration (`[episode]`, `[policy]`'s kernels, `[map]`,
    /// `[localize]`).
    pub fn from_config(config: &RunConfig) -> Self {
        Self {
            rules: config.episode,
            rf_kernel: config.policy.rf_kernel,
            target_kernel: config.policy.target_kernel,
            resolution_m: config.map.resolution_m,
            localize: config.localize.clone(),
        }
    }
}

impl Default for SearchSettings {
    fn default() -> Self {
        Self::from_config(&RunConfig::default())
    }
}
