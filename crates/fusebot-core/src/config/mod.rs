//! The run configuration: every setting of a search that is not the scene or the policy's name,
//! as one TOML file (`fusebot bench|run|plan --config FILE`;
//! `fusebot config --default` prints the defaults).
//!
//! Every table and key is optional: an empty file is the default configuration. Unknown keys
//! are refused by name, and so are values of the wrong type or out of range
//! ([`RunConfig::validate`]). Lengths are metres, angles radians, as everywhere in fusebot;
//! every key's unit and default are on its field below and in `docs/formats.md`.
//!
//! ```toml
//! [perception]
//! grasp_model = "ggcnn"          # "ggcnn" | "analytic"
//! grasp_scoring = "calibrated"   # "calibrated" | "raw"
//! # weights = "/path/to/models"  # GG-CNN weights (a directory or the file); default: the CLI's search
//! # grasp_success_model = "m.json"  # default: the model shipped with fusebot
//! [perception.target_color]      # vision::TargetColor
//! [perception.segment]           # vision::SegmentParams
//! [perception.analytic]          # vision::grasp::AnalyticParams (also the jaw dimensions)
//! [policy]
//! tau = 0.8
//! gamma = 0.95
//! move_camera = true
//! rf_kernel = "occupancy"        # "occupancy" | "paper"
//! target_kernel = "paper"        # "paper" | "fit"
//! lookahead_min_success = 0.05   # policy::Lookahead
//! [map]
//! resolution_m = 0.025
//! [localize]                     # rf::LocalizeParams, with [localize.range] and [localize.phase]
//! [episode]
//! max_actions = 15
//! max_empty_grasps = 5
//! [gripper]                      # gripper::GripperSpec: jaws (perception, policy, simulator)
//! max_opening_m = 0.085
//! [gripper.slip]                 # gripper::SlipSpec: the simulator's slip model
//! ```
//!
//! ```
//! use fusebot_core::config::RunConfig;
//! let text = RunConfig::default().to_toml_string();
//! let back = RunConfig::from_toml_str(std::path::Path::new("run.toml"), &text).unwrap();
//! assert_eq!(back, RunConfig::default());
//! let err = RunConfig::from_toml_str("run.toml".as_ref(), "[policy]\ntau = 1.5\n").unwrap_err();
//! assert!(err.to_string().contains("policy.tau"));
//! ```

mod check;
mod locate;

use crate::gripper::GripperSpec;
use crate::io::ScanError;
use crate::io::scan_config::DEFAULT_RESOLUTION;
use crate::occupancy::{RfKernelModel, TargetKernelModel};
use crate::policy::{DEFAULT_GAMMA, DEFAULT_MIN_SUCCESS, DEFAULT_TAU, PolicySettings};
use crate::rf::LocalizeParams;
use crate::vision::detect::TargetColor;
use crate::vision::grasp::{AnalyticParams, GraspModel};
use crate::vision::{SegmentParams, VisionSettings};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// A whole run configuration (see the module docs for the file).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RunConfig {
    /// `[perception]`: segmentation, target colour, grasp maps and how `g_i` is scored.
    pub perception: PerceptionConfig,
    /// `[policy]`: τ, γ, camera moves, the RF and target kernels.
    pub policy: PolicyConfig,
    /// `[map]`: the robot's voxel map in simulated searches.
    pub map: MapConfig,
    /// `[localize]`: the RFID localizers.
    pub localize: LocalizeParams,
    /// `[episode]`: the stopping rules of the search loop.
    pub episode: EpisodeRules,
    /// `[gripper]`: the gripper's jaws, for which perception and the policies plan grasps and
    /// with which a simulated search executes them (with its slip and load limits).
    pub gripper: GripperSpec,
}

/// How `g_i`, a mask's grasp term, is scored.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum GraspScoringKind {
    /// The calibrated probability that the grasp lifts the item (`grasp_success_model`, or the
    /// model shipped with fusebot).
    #[default]
    Calibrated,
    /// The raw grasp-map quality of a feasible mask.
    Raw,
}

/// `[perception]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PerceptionConfig {
    /// The grasp-map model: `"ggcnn"` (needs its weights: without them the run stops) or
    /// `"analytic"` (depth geometry, no weights). Default `"ggcnn"`. The maps' quality is read
    /// only by `raw` scoring and by calibrated models with a `map_quality` feature; otherwise
    /// (the shipped model) the analytic maps are used, no weights are read, and the effective
    /// configuration says `"analytic"`.
    pub grasp_model: GraspModel,
    /// The GG-CNN weights: a models directory holding `ggcnn_cornell.safetensors`, or the file.
    /// A relative path is relative to the configuration file. Default: none, the `fusebot`
    /// binary's search (`--models`, then `$FUSEBOT_MODELS`, then the per-user models directory
    /// of `fusebot models fetch`, then `shared/models` beside the checkout). Not part of [`RunConfig::hash`] (a machine's file layout).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub weights: Option<PathBuf>,
    /// How `g_i` is scored: `"calibrated"` or `"raw"`. Default `"calibrated"`.
    pub grasp_scoring: GraspScoringKind,
    /// The grasp-success model file (JSON, from `fusebot grasp-model fit`) of calibrated
    /// scoring; relative to the configuration file. Default: none, the model shipped with
    /// fusebot. Not part of [`RunConfig::hash`]: results name the model by its own hash.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub grasp_success_model: Option<PathBuf>,
    /// `[perception.target_color]`: the target's colour thresholds.
    pub target_color: TargetColor,
    /// `[perception.segment]`: the depth segmenter.
    pub segment: SegmentParams,
    /// `[perception.analytic]`: the analytic grasp model, with the jaw dimensions.
    pub analytic: AnalyticParams,
}

impl Default for PerceptionConfig {
    fn default() -> Self {
        Self {
            grasp_model: GraspModel::GgCnn,
            weights: None,
            grasp_scoring: GraspScoringKind::default(),
            grasp_success_model: None,
            target_color: TargetColor::default(),
            segment: SegmentParams::default(),
            analytic: AnalyticParams::default(),
        }
    }
}

impl PerceptionConfig {
    /// The segmenter's and the target detector's settings.
    pub fn vision(&self) -> VisionSettings {
        VisionSettings {
            target: self.target_color.clone(),
            segment: self.segment.clone(),
        }
    }
}

/// `[policy]`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PolicyConfig {
    /// The grasp-quality threshold τ of FuseBot's variants, in [0, 1]. Default 0.8 (paper).
    pub tau: f64,
    /// The discount per voxel below a mask's top, γ, of FuseBot's variants (paper eq. 1), in
    /// (0, 1]. Default 0.95 (paper).
    pub gamma: f64,
    /// Move the camera over the most likely region before deciding (paper §V; FuseBot's
    /// variants and the naive policy). Default true. `plan` decides on a recorded frame and
    /// never moves the camera.
    pub move_camera: bool,
    /// The RF kernel model of the occupancy distribution: `"occupancy"` or `"paper"`. Default
    /// `"occupancy"`.
    pub rf_kernel: RfKernelModel,
    /// How the target's shape enters the distribution: `"paper"` or `"fit"`. Default
    /// `"paper"`.
    pub target_kernel: TargetKernelModel,
    /// The least grasp success `lookahead` assumes of any grasp, in (0, 1]. Default 0.05
    /// ([`crate::policy::DEFAULT_MIN_SUCCESS`]).
    pub lookahead_min_success: f64,
}

impl Default for PolicyConfig {
    fn default() -> Self {
        Self {
            tau: DEFAULT_TAU,
            gamma: DEFAULT_GAMMA,
            move_camera: true,
            rf_kernel: RfKernelModel::default(),
            target_kernel: TargetKernelModel::default(),
            lookahead_min_success: DEFAULT_MIN_SUCCESS,
        }
    }
}

impl PolicyConfig {
    /// The policies' settings.
    pub fn settings(&self) -> PolicySettings {
        PolicySettings {
            tau: self.tau,
            gamma: self.gamma,
            move_camera: self.move_camera,
            lookahead_min_success: self.lookahead_min_success,
        }
    }
}

/// `[map]`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MapConfig {
    /// The voxel edge of the robot's map in simulated searches (`bench`, `run`), metres, in
    /// [0.005, 0.2]. Default 0.025 (the paper's). `plan` maps on the grid of the scan's
    /// `scan.toml`.
    pub resolution_m: f64,
}

impl Default for MapConfig {
    fn default() -> Self {
        Self {
            resolution_m: DEFAULT_RESOLUTION,
        }
    }
}

/// `[episode]`: the paper's stopping rules (Algorithm 1).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct EpisodeRules {
    /// Failure after this many grasp attempts without the target, at least 1. Default 15
    /// (paper).
    pub max_actions: u32,
    /// Failure after this many consecutive grasps that lift nothing, at least 1. Default 5
    /// (paper).
    pub max_empty_grasps: u32,
    /// Whether the robot avoids repeating a grasp that lifted nothing until something is
    /// lifted (`policy::grasp_memory`: such a mask's grasp counts as infeasible, for every
    /// policy). Default `false` (Algorithm 1 has no such memory).
    pub avoid_repeated_grasps: bool,
    /// Whether the grasp planner, on a mask whose best grasp repeats a grasp that lifted
    /// nothing and in which the gripper held nothing (`GraspReport::held` false; centre within
    /// 2 cm, closing axis within 20°, since something was last lifted), plans the mask's best
    /// grasp that repeats no such failure (`policy::mask_grasp_on`; feasible grasps still
    /// first), for every policy that perceives through `policy::Perceiver`. Default `false`
    /// (tried on development seeds, docs/results.md, 2026-12-25's sixth session).
    pub replan_unheld_repeats: bool,
}

impl Default for EpisodeRules {
    fn default() -> Self {
        Self {
            max_actions: 15,
            max_empty_grasps: 5,
            avoid_repeated_grasps: false,
            replan_unheld_repeats: false,
        }
    }
}

impl RunConfig {
    /// Parses and checks a configuration; `path` names the file in errors (an unknown key, a
    /// value of the wrong type or out of range is a [`ScanError::Field`] naming the dotted key
    /// and the value). Relative paths are kept as written.
    pub fn from_toml_str(path: &Path, text: &str) -> Result<Self, ScanError> {
        let config: Self = toml::from_str(text).map_err(|e| locate::toml_error(path, text, &e))?;
        config.validate(path)?;
        Ok(config)
    }

    /// Reads, parses and checks a configuration file (a regular file of at most
    /// [`crate::io::limits::MAX_TEXT_BYTES`]); relative paths in it become relative to the
    /// file's directory.
    pub fn load(path: &Path) -> Result<Self, ScanError> {
        let text = crate::io::error::read_text(path, "run configuration")?;
        let mut config = Self::from_toml_str(path, &text)?;
        let dir = path.parent().unwrap_or(Path::new(""));
        let p = &mut config.perception;
        for file in [&mut p.weights, &mut p.grasp_success_model]
            .into_iter()
            .flatten()
        {
            if file.is_relative() {
                *file = dir.join(&*file);
            }
        }
        Ok(config)
    }

    /// The analytic grasp model's parameters for this configuration's gripper
    /// (`[perception.analytic]` with `[gripper]`'s jaws).
    pub fn analytic_params(&self) -> AnalyticParams {
        AnalyticParams {
            gripper: self.gripper.clone(),
            ..self.perception.analytic.clone()
        }
    }

    /// The configuration as TOML; [`RunConfig::from_toml_str`] reads it back to an equal value.
    pub fn to_toml_string(&self) -> String {
        toml::to_string(self).expect("a run configuration always serializes")
    }

    /// Checks every value's range; the error names the file `path`, the dotted key and the
    /// value.
    pub fn validate(&self, path: &Path) -> Result<(), ScanError> {
        check::check(self).map_err(|p| ScanError::field(path, p.field, p.value, p.reason))
    }

    /// The canonical text [`RunConfig::hash`] is taken of: the TOML of the configuration
    /// without its file paths (`perception.weights`, `perception.grasp_success_model`), which
    /// differ between machines that run the same configuration.
    pub fn canonical_toml(&self) -> String {
        let mut c = self.clone();
        c.perception.weights = None;
        c.perception.grasp_success_model = None;
        c.to_toml_string()
    }

    /// FNV-1a (64 bit) of [`RunConfig::canonical_toml`], as 16 lower-case hex digits: the
    /// `config_hash` of `results.jsonl`.
    pub fn hash(&self) -> String {
        format!(
            "{:016x}",
            crate::fingerprint::fnv1a64(self.canonical_toml().as_bytes())
        )
    }
}

#[cfg(test)]
mod tests;
