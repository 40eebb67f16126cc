//! The options of the configured commands: `--config FILE` (the run configuration, see
//! `fusebot_core::config`) and the options that override it. `bench` and `run` take
//! [`SearchArgs`]; `plan` takes [`ConfigArgs`]. The effective configuration (the file, or the
//! defaults, with the options applied) is the one source every setting is built from.

use super::models::require_weights;
use crate::exit::BadInput;
use fusebot_core::config::{GraspScoringKind, RunConfig};
use fusebot_core::grasp_success::GraspSuccessModel;
use fusebot_core::occupancy::{RfKernelModel, TargetKernelModel};
use fusebot_core::policy::{GraspScoring, Perceiver};
use fusebot_core::vision::GraspModel;
use fusebot_core::vision::grasp::GraspEstimator;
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

/// The run configuration and the options `bench`, `run` and `plan` share.
#[derive(Debug, Clone, clap::Args)]
pub struct ConfigArgs {
    /// The run configuration (TOML; `fusebot config --default` prints the defaults, see
    /// docs/formats.md). The options below override it.
    #[arg(long, value_name = "FILE")]
    pub config: Option<PathBuf>,
    /// The models directory or GG-CNN weights file (overrides `perception.weights`; default:
    /// $FUSEBOT_MODELS, then the per-user models directory of `fusebot models fetch`, then
    /// shared/models beside the current directory or the fusebot binary). Without weights the
    /// GG-CNN model stops with an error naming `fusebot models fetch ggcnn-cornell`.
    #[arg(long)]
    pub models: Option<PathBuf>,
    /// Use the analytic grasp maps (`perception.grasp_model = "analytic"`).
    #[arg(long)]
    pub analytic: bool,
    /// The grasp-quality threshold τ of FuseBot's variants (`policy.tau`, default 0.8).
    #[arg(long)]
    pub tau: Option<f64>,
}

/// A command-line number outside its range, named as the option.
fn check_option(name: &str, x: f64, ok: bool, range: &str) -> Result<(), BadInput> {
    if ok && x.is_finite() {
        Ok(())
    } else {
        Err(BadInput(format!("{name} {x}: must be in {range}")))
    }
}

impl ConfigArgs {
    /// The configuration file, or the defaults, with these options applied and checked.
    pub fn load(&self) -> anyhow::Result<RunConfig> {
        let mut config = match &self.config {
            Some(path) => RunConfig::load(path)?,
            None => RunConfig::default(),
        };
        if let Some(m) = &self.models {
            config.perception.weights = Some(m.clone());
        }
        if self.analytic {
            config.perception.grasp_model = GraspModel::Analytic;
        }
        if let Some(tau) = self.tau {
            check_option("--tau", tau, (0.0..=1.0).contains(&tau), "[0, 1]")?;
            config.policy.tau = tau;
        }
        Ok(config)
    }

    /// The files a command configured by these options and `config` (their effective
    /// configuration) reads: the `--config` file, the GG-CNN weights and the grasp-success
    /// model. Its outputs must not overwrite them.
    pub fn input_files(&self, config: &RunConfig) -> Vec<PathBuf> {
        let p = &config.perception;
        self.config
            .iter()
            .chain(&p.weights)
            .chain(&p.grasp_success_model)
            .cloned()
            .collect()
    }

    /// The grasp-map estimator `config` asks for, with the configuration made effective: the
    /// analytic model when it asks for it or when `needs_quality` is false (no scoring reads
    /// the maps' quality: `perception.grasp_model` becomes `"analytic"`), else GG-CNN, whose
    /// weights must be found (`perception.weights` becomes the file).
    pub fn estimator(
        &self,
        config: &mut RunConfig,
        needs_quality: bool,
    ) -> anyhow::Result<GraspEstimator> {
        let analytic = config.analytic_params();
        let p = &mut config.perception;
        if p.grasp_model == GraspModel::Analytic || !needs_quality {
            p.grasp_model = GraspModel::Analytic;
            return Ok(GraspEstimator::Analytic(analytic));
        }
        let how = match (&self.models, &self.config) {
            (Some(_), _) => "--models".to_owned(),
            (None, Some(file)) => format!("perception.weights of {}", file.display()),
            (None, None) => "perception.weights".to_owned(),
        };
        let file = require_weights(p.weights.as_deref().map(|w| (w, how.as_str())))?;
        let estimator = GraspEstimator::ggcnn(&file).map_err(|e| BadInput(e.to_string()))?;
        p.weights = Some(file);
        Ok(estimator)
    }
}

/// The options shared by `bench` and `run`.
#[derive(Debug, Clone, clap::Args)]
pub struct SearchArgs {
    /// The run configuration, the grasp model and τ.
    #[command(flatten)]
    pub config: ConfigArgs,
    /// How the policies weigh a mask's grasp: `calibrated` (the probability that it lifts the
    /// item) or `raw` (the grasp map's quality of a feasible mask); `perception.grasp_scoring`.
    #[arg(long, value_enum)]
    pub grasp_scoring: Option<Scoring>,
    /// The grasp-success model file (JSON, from `fusebot grasp-model fit`);
    /// `perception.grasp_success_model`, default: the model shipped with fusebot
    /// (models/grasp-success.json in its repository).
    #[arg(long, value_name = "MODEL")]
    pub grasp_success_model: Option<PathBuf>,
    /// The RF kernel model of the occupancy distribution (`policy.rf_kernel`).
    #[arg(long, value_enum)]
    pub rf_kernel: Option<RfKernel>,
    /// How the target's shape enters the distribution: `paper` (the paper's Gaussian kernel)
    /// or `fit` (where its box fits in unobserved space, for ablation); `policy.target_kernel`.
    #[arg(long, value_enum)]
    pub target_kernel: Option<TargetKernel>,
    /// How scenes hide their target (default: the scenario's, `paper` for benchmark cells).
    #[arg(long, value_enum)]
    pub burial: Option<BurialArg>,
}

/// The grasp-success model shipped with fusebot, fitted by `fusebot grasp-model fit` on the
/// simulator's training seeds (see docs/results.md for the command).
pub const SHIPPED_MODEL: &str = include_str!("../../../../models/grasp-success.json");

/// The calibrated model `config` asks for (`None` with raw scoring).
fn success_model(config: &RunConfig) -> anyhow::Result<Option<GraspSuccessModel>> {
    let p = &config.perception;
    if p.grasp_scoring == GraspScoringKind::Raw {
        return Ok(None);
    }
    let model = match &p.grasp_success_model {
        Some(path) => GraspSuccessModel::load(path).map_err(|e| BadInput(e.to_string()))?,
        None => GraspSuccessModel::from_json_str(SHIPPED_MODEL)
            .map_err(|e| anyhow::anyhow!("the shipped grasp-success model: {e}"))?,
    };
    Ok(Some(model))
}

/// What a configured search runs with: the effective configuration and its perceiver.
#[derive(Debug)]
pub struct Configured {
    /// The effective configuration (see [`ConfigArgs::estimator`]).
    pub config: RunConfig,
    /// The perception pipeline built from its `[perception]`.
    pub perceiver: Perceiver,
}

impl SearchArgs {
    /// The effective configuration: the file (or the defaults) with every option applied.
    pub fn effective(&self) -> anyhow::Result<Configured> {
        let mut config = self.config.load()?;
        let p = &mut config.perception;
        if let Some(s) = self.grasp_scoring {
            p.grasp_scoring = match s {
                Scoring::Calibrated => GraspScoringKind::Calibrated,
                Scoring::Raw => GraspScoringKind::Raw,
            };
        }
        if let Some(m) = &self.grasp_success_model {
            p.grasp_success_model = Some(m.clone());
        }
        let q = &mut config.policy;
        if let Some(k) = self.rf_kernel {
            q.rf_kernel = match k {
                RfKernel::Occupancy => RfKernelModel::Occupancy,
                RfKernel::Paper => RfKernelModel::Paper,
            };
        }
        if let Some(k) = self.target_kernel {
            q.target_kernel = match k {
                TargetKernel::Fit => TargetKernelModel::Fit,
                TargetKernel::Paper => TargetKernelModel::Paper,
            };
        }
        let model = success_model(&config)?;
        // Only the two map-quality features read the grasp maps' quality.
        let needs_quality = model.as_ref().is_none_or(|m| {
            m.features()
                .iter()
                .any(|f| f == "map_quality" || f == "has_map_quality")
        });
        let estimator = self.config.estimator(&mut config, needs_quality)?;
        let scoring = match model {
            Some(m) => GraspScoring::Calibrated(Arc::new(m)),
            None => GraspScoring::RawMap,
        };
        let perceiver = Perceiver::new(config.perception.vision(), estimator)
            .with_scoring(scoring)
            .with_gripper(config.gripper.clone());
        Ok(Configured { config, perceiver })
    }

    /// The burial asked for, if any.
    pub fn burial(&self) -> Option<Burial> {
        self.burial.map(|b| match b {
            BurialArg::Paper => Burial::Paper,
            BurialArg::Deep => Burial::Deep,
        })
    }
}

/// `fusebot config`: prints a run configuration as TOML.
#[derive(Debug, clap::Args)]
pub struct PrintArgs {
    /// Print the default configuration (feed it back with `--config` for the same behaviour).
    #[arg(long, conflicts_with = "file")]
    pub default: bool,
    /// A configuration file to check and print in full (every key, its defaults filled in).
    #[arg(required_unless_present = "default")]
    pub file: Option<PathBuf>,
}

/// Runs `fusebot config`.
pub fn print(a: PrintArgs) -> anyhow::Result<()> {
    let config = match &a.file {
        Some(path) => RunConfig::load(path)?,
        None => RunConfig::default(),
    };
    print!(
        "# fusebot run configuration (docs/formats.md)\n\n{}",
        config.to_toml_string()
    );
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_analytic_estimator_is_for_the_configurations_gripper() {
        let args = ConfigArgs {
            config: None,
            models: None,
            analytic: true,
            tau: None,
        };
        let mut config = args.load().unwrap();
        config.gripper.max_opening_m = 0.05;
        config.gripper.grasp_depth_m = 0.04;
        match args.estimator(&mut config, true).unwrap() {
            GraspEstimator::Analytic(p) => assert_eq!(p.gripper, config.gripper),
            other => panic!("not the analytic model: {other:?}"),
        }
    }
}
