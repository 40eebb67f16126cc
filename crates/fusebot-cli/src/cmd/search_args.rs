//! The options `bench` and `run` share: how the robot perceives (grasp maps, how `g_i` is
//! scored), how its map weighs tags (the RF kernel), τ, and how scenes hide their target.

use crate::exit::BadInput;
use fusebot_core::grasp_success::GraspSuccessModel;
use fusebot_core::occupancy::{RfKernelModel, TargetKernelModel};
use fusebot_core::policy::{GraspScoring, Perceiver, PolicySettings};
use fusebot_core::vision::VisionSettings;
use fusebot_core::vision::grasp::{AnalyticParams, GraspEstimator};
use fusebot_sim::episode::SearchSettings;
use fusebot_sim::scenario::Burial;
use std::path::PathBuf;
use std::sync::Arc;

/// How `g_i` is scored.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Scoring {
    /// The calibrated grasp-success probability (`--grasp-success-model`, or the model shipped
    /// with fusebot).
    Calibrated,
    /// The raw grasp-map quality of a feasible mask (GG-CNN's, or the analytic model's).
    Raw,
}

/// The RF kernel model.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum RfKernel {
    /// The probability that the tagged item occupies a point (the default).
    Occupancy,
    /// The paper's formula as written.
    Paper,
}

/// How the target's shape enters the distribution.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum TargetKernel {
    /// The paper's Gaussian kernel, convolved (the default).
    Paper,
    /// Count the placements of the target's box that fit in unobserved space.
    Fit,
}

/// How scenes hide their target.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum BurialArg {
    /// 1–4 items laid over the target in its pile, as the paper's experiments are set up.
    Paper,
    /// Two thirds of the target's pile dropped over it (the scenes before 2026-12-16).
    Deep,
}

/// The options shared by `bench` and `run`.
#[derive(Debug, Clone, clap::Args)]
pub struct SearchArgs {
    /// How the policies weigh a mask's grasp: `calibrated` (the probability that it lifts the
    /// item) or `raw` (the grasp map's quality of a feasible mask).
    #[arg(long, value_enum, default_value = "calibrated")]
    pub grasp_scoring: Scoring,
    /// The grasp-success model file (JSON, from `fusebot grasp-model fit`); default: the model
    /// shipped with fusebot (models/grasp-success.json in its repository).
    #[arg(long, value_name = "MODEL")]
    pub grasp_success_model: Option<PathBuf>,
    /// The models directory or GG-CNN weights file (default: $FUSEBOT_MODELS, then
    /// ../shared/models; the analytic grasp model when none holds weights). Not read when the
    /// calibrated model does not use the map quality.
    #[arg(long)]
    pub models: Option<PathBuf>,
    /// Use the analytic grasp maps even when GG-CNN weights are available.
    #[arg(long)]
    pub analytic: bool,
    /// The RF kernel model of the occupancy distribution.
    #[arg(long, value_enum, default_value = "occupancy")]
    pub rf_kernel: RfKernel,
    /// How the target's shape enters the distribution: `paper` (the paper's Gaussian kernel)
    /// or `fit` (where its box fits in unobserved space, for ablation).
    #[arg(long, value_enum, default_value = "paper")]
    pub target_kernel: TargetKernel,
    /// The grasp-quality threshold τ of FuseBot's variants.
    #[arg(long, default_value_t = fusebot_core::policy::DEFAULT_TAU)]
    pub tau: f64,
    /// How scenes hide their target (default: the scenario's, `paper` for benchmark cells).
    #[arg(long, value_enum)]
    pub burial: Option<BurialArg>,
}

/// The grasp-success model shipped with fusebot, fitted by `fusebot grasp-model fit` on the
/// simulator's training seeds (see docs/results.md for the command).
pub const SHIPPED_MODEL: &str = include_str!("../../../../models/grasp-success.json");

impl SearchArgs {
    /// The calibrated model in use (`None` with raw scoring).
    pub fn success_model(&self) -> anyhow::Result<Option<GraspSuccessModel>> {
        if self.grasp_scoring == Scoring::Raw {
            return Ok(None);
        }
        let model = match &self.grasp_success_model {
            Some(p) => GraspSuccessModel::load(p).map_err(|e| BadInput(e.to_string()))?,
            None => GraspSuccessModel::from_json_str(SHIPPED_MODEL)
                .map_err(|e| anyhow::anyhow!("the shipped grasp-success model: {e}"))?,
        };
        Ok(Some(model))
    }

    /// The perception pipeline: grasp maps and scoring.
    pub fn perceiver(&self) -> anyhow::Result<Perceiver> {
        let model = self.success_model()?;
        // Only the two map-quality features read the grasp maps' quality.
        let needs_maps = model.as_ref().is_none_or(|m| {
            m.features()
                .iter()
                .any(|f| f == "map_quality" || f == "has_map_quality")
        });
        let estimator = if self.analytic || !needs_maps {
            GraspEstimator::Analytic(AnalyticParams::default())
        } else {
            GraspEstimator::from_models(self.models.as_deref())
                .map_err(|e| BadInput(e.to_string()))?
        };
        let scoring = match model {
            Some(m) => GraspScoring::Calibrated(Arc::new(m)),
            None => GraspScoring::RawMap,
        };
        Ok(Perceiver::new(VisionSettings::default(), estimator).with_scoring(scoring))
    }

    /// The search settings (stopping rules, RF and target kernels).
    pub fn search(&self) -> SearchSettings {
        SearchSettings {
            rf_kernel: match self.rf_kernel {
                RfKernel::Occupancy => RfKernelModel::Occupancy,
                RfKernel::Paper => RfKernelModel::Paper,
            },
            target_kernel: match self.target_kernel {
                TargetKernel::Fit => TargetKernelModel::Fit,
                TargetKernel::Paper => TargetKernelModel::Paper,
            },
            ..SearchSettings::default()
        }
    }

    /// The policy settings (τ), checked.
    pub fn policy(&self) -> anyhow::Result<PolicySettings> {
        if !(self.tau.is_finite() && (0.0..=1.0).contains(&self.tau)) {
            return Err(BadInput(format!("--tau {}: must be in [0, 1]", self.tau)).into());
        }
        Ok(PolicySettings { tau: self.tau })
    }

    /// The burial asked for, if any.
    pub fn burial(&self) -> Option<Burial> {
        self.burial.map(|b| match b {
            BurialArg::Paper => Burial::Paper,
            BurialArg::Deep => Burial::Deep,
        })
    }
}
