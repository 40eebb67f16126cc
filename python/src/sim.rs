//! `fusebot.sim`: scenarios (the CLI's scenario TOML and benchmark cells), their rendered
//! scans, and closed-loop searches in the simulator with a built-in policy or a Python one,
//! logged and judged by the same code as `fusebot run` and `fusebot bench`.

use crate::errors::{bad, fusebot_error};
use crate::policy::{PythonPolicy, RaisedSlot};
use crate::scan::{Scan, configured_estimator, json_lines, run_config};
use fusebot_bench::contender::{CONTENDER_NAMES, Contender};
use fusebot_bench::runner::{BenchOptions, Trial, run_trial_with};
use fusebot_bench::suite::{resolve_scenario, suite_cells};
use fusebot_core::config::{GraspScoringKind, RunConfig};
use fusebot_core::grasp_success::GraspSuccessModel;
use fusebot_core::io::{self, Outputs};
use fusebot_core::policy::{GraspScoring, Perceiver};
use fusebot_sim::episode::EpisodeLog;
use fusebot_sim::output::{RfidKind, stage_scan_dir};
use fusebot_sim::{
    Burial, FaultSpec, ScenarioSpec, SearchSettings, SimError, Simulator,
    run_episode as sim_run_episode,
};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::path::PathBuf;
use std::sync::Arc;

/// The grasp-success model shipped with fusebot (the `fusebot` binary compiles in the same
/// file).
const SHIPPED_MODEL: &str = include_str!("../../models/grasp-success.json");

/// A simulated scene: a scenario TOML file, a benchmark cell `SUITE/CELL` (e.g.
/// `table1/untagged`) or `"default"`, with `seed` (the scene and sensor noise), `burial`
/// (`"paper"` or `"deep"`) and `faults` (e.g. `"tag_dropout=0.3,extra_slip=0.1"`) applied, as
/// `fusebot run` and `fusebot render` take them (docs/formats.md, "Scenario TOML").
#[pyclass(module = "fusebot._fusebot", frozen)]
pub struct Scenario {
    pub(crate) spec: ScenarioSpec,
    name: String,
}

#[pymethods]
impl Scenario {
    #[new]
    #[pyo3(signature = (name = "default", seed = None, burial = None, faults = None))]
    fn new(
        name: &str,
        seed: Option<u64>,
        burial: Option<&str>,
        faults: Option<&str>,
    ) -> PyResult<Self> {
        let mut spec = resolve_scenario(name, seed).map_err(fusebot_error)?;
        if let Some(b) = burial {
            spec.burial = match b {
                "paper" => Burial::Paper,
                "deep" => Burial::Deep,
                other => {
                    return Err(bad(format!(
                        "burial {other:?}: expected \"paper\" or \"deep\""
                    )));
                }
            };
        }
        if let Some(f) = faults {
            spec.faults = FaultSpec::parse(f).map_err(|e| bad(format!("faults {f:?}: {e}")))?;
        }
        Ok(Self {
            spec,
            name: name.to_owned(),
        })
    }

    /// A scenario from the text of a scenario TOML file.
    #[staticmethod]
    fn from_toml(text: &str) -> PyResult<Self> {
        let spec = ScenarioSpec::from_toml_str(text).map_err(|e| bad(format!("scenario: {e}")))?;
        Ok(Self {
            spec,
            name: "<toml>".to_owned(),
        })
    }

    /// The scene seed.
    #[getter]
    fn seed(&self) -> u64 {
        self.spec.seed
    }

    /// The name it was made from.
    #[getter]
    fn name(&self) -> &str {
        &self.name
    }

    /// The scenario as TOML (what `fusebot run` writes to `scenario.toml`).
    fn toml(&self) -> String {
        self.spec.to_toml_string()
    }

    /// Renders the scene of `seed` (default: the scenario's) and writes its square scan to
    /// the directory `out`, as `fusebot render --seed SEED --out OUT` does (frames, rfid.csv,
    /// and the ground truth only in truth.json and frames/NNN.instances.png); `out` must be
    /// empty or absent. `phase_channels`: phase reads on that many channels instead of
    /// ranges. Returns the scan. The GIL is released while it renders.
    #[pyo3(signature = (out, seed = None, phase_channels = None))]
    fn render(
        &self,
        py: Python<'_>,
        out: PathBuf,
        seed: Option<u64>,
        phase_channels: Option<usize>,
    ) -> PyResult<Scan> {
        if out.read_dir().is_ok_and(|mut d| d.next().is_some()) {
            return Err(bad(format!("{}: directory is not empty", out.display())));
        }
        let rfid = match phase_channels {
            None => RfidKind::Range,
            Some(0) => return Err(bad("phase_channels must be at least 1")),
            Some(n) => RfidKind::Phase {
                channels_per_stop: n,
            },
        };
        let mut spec = self.spec.clone();
        if let Some(s) = seed {
            spec.seed = s;
        }
        py.detach(|| {
            let mut sim = Simulator::new(&spec)?;
            let mut outputs = Outputs::new();
            stage_scan_dir(&mut sim, &mut outputs, &out, rfid)?;
            outputs.commit().map_err(|e| SimError::Scan(e.into()))?;
            Ok::<_, SimError>(())
        })
        .map_err(fusebot_error)?;
        let scan = io::Scan::open(&out).map_err(fusebot_error)?;
        Ok(Scan { scan })
    }

    fn __repr__(&self) -> String {
        format!("Scenario({:?}, seed={})", self.name, self.spec.seed)
    }
}

/// The perceiver of `config`, made effective as `fusebot run` makes it (the grasp-success
/// model, and the grasp maps it needs).
fn perceiver(config: &mut RunConfig) -> PyResult<Perceiver> {
    let p = &config.perception;
    let model = if p.grasp_scoring == GraspScoringKind::Raw {
        None
    } else {
        Some(match &p.grasp_success_model {
            Some(path) => GraspSuccessModel::load(path).map_err(fusebot_error)?,
            None => GraspSuccessModel::from_json_str(SHIPPED_MODEL).map_err(fusebot_error)?,
        })
    };
    let needs_quality = model.as_ref().is_none_or(|m| {
        m.features()
            .iter()
            .any(|f| f == "map_quality" || f == "has_map_quality")
    });
    let estimator = configured_estimator(config, needs_quality)?;
    let scoring = match model {
        Some(m) => GraspScoring::Calibrated(Arc::new(m)),
        None => GraspScoring::RawMap,
    };
    Ok(Perceiver::new(config.perception.vision(), estimator).with_scoring(scoring))
}

/// A contender: a built-in policy's name (or `"oracle"`), or a Python `fusebot.Policy`.
fn contender(
    policy: &Bound<'_, PyAny>,
    seed: u64,
    config: &RunConfig,
    raised: &RaisedSlot,
) -> PyResult<Contender> {
    if let Ok(name) = policy.extract::<String>() {
        return Contender::by_name_with(&name, seed, &config.policy.settings()).ok_or_else(|| {
            bad(format!(
                "unknown policy `{name}` (known: {}; or a fusebot.Policy)",
                CONTENDER_NAMES.join(", ")
            ))
        });
    }
    Ok(Contender::Policy(Box::new(PythonPolicy::new(
        policy,
        config.policy.gamma,
        raised.clone(),
    )?)))
}

/// The exception a Python policy raised, if any, else `err`.
fn raised_or(raised: &RaisedSlot, err: PyErr) -> PyErr {
    raised
        .lock()
        .unwrap_or_else(|p| p.into_inner())
        .take()
        .unwrap_or(err)
}

/// One closed-loop search on `scenario`'s scene (at `seed`, default the scenario's) with
/// `policy`: a built-in policy's name (`"fusebot"`, `"xray"`, …, `"oracle"`) or a
/// `fusebot.Policy` whose `choose(observation)` decides. Settings as `fusebot run`'s:
/// `config` (a run configuration file), `analytic` (analytic grasp maps), `models` (GG-CNN
/// weights, default `$FUSEBOT_MODELS`, else the per-user models directory). Returns `{"result": ..., "log": [...]}`: the step log
/// `fusebot run` writes to `log.jsonl` (header, one record per step, the result), parsed. A
/// Python policy's exception is raised again here. The GIL is released while the simulator
/// runs (and taken back for each `choose`).
#[pyfunction]
#[pyo3(signature = (scenario, policy, seed = None, config = None, analytic = false, models = None))]
pub fn run_episode<'py>(
    py: Python<'py>,
    scenario: &Scenario,
    policy: &Bound<'py, PyAny>,
    seed: Option<u64>,
    config: Option<PathBuf>,
    analytic: bool,
    models: Option<PathBuf>,
) -> PyResult<Bound<'py, PyDict>> {
    let mut spec = scenario.spec.clone();
    if let Some(s) = seed {
        spec.seed = s;
    }
    let mut config = run_config(config, analytic, models, None, None)?;
    let perceiver = perceiver(&mut config)?;
    let raised = RaisedSlot::default();
    let mut contender = contender(policy, spec.seed, &config, &raised)?;
    let settings = SearchSettings::from_config(&config);
    let mut log = EpisodeLog::default();
    let result = py
        .detach(|| sim_run_episode(&spec, &mut contender, &perceiver, &settings, &mut log))
        .map_err(|e| raised_or(&raised, fusebot_error(e)))?;
    log.finish(&result);
    let d = PyDict::new(py);
    let lines = json_lines(py, &log.lines)?;
    d.set_item("result", lines.get_item(lines.len() - 1)?)?;
    d.set_item("log", lines)?;
    Ok(d)
}

/// One benchmark trial, as `fusebot bench` runs and records it: the scene `seed` of the cell
/// `cell` (`SUITE/CELL`, e.g. `"table1/untagged"`), searched by `policy` (a name or a
/// `fusebot.Policy`), with the suite's burial and no faults unless given. Returns the record
/// `fusebot bench` appends to `results.jsonl` (docs/formats.md, "Benchmark outputs"), as a
/// dict. A Python policy's exception is raised again here.
#[pyfunction]
#[pyo3(signature = (cell, seed, policy, config = None, analytic = false, models = None, burial = "paper", faults = None))]
#[allow(clippy::too_many_arguments)]
pub fn run_trial<'py>(
    py: Python<'py>,
    cell: &str,
    seed: u64,
    policy: &Bound<'py, PyAny>,
    config: Option<PathBuf>,
    analytic: bool,
    models: Option<PathBuf>,
    burial: &str,
    faults: Option<&str>,
) -> PyResult<Bound<'py, PyAny>> {
    let (suite, name) = cell.split_once('/').ok_or_else(|| {
        bad(format!(
            "cell {cell:?}: expected SUITE/CELL, e.g. table1/untagged"
        ))
    })?;
    let cells = suite_cells(suite).map_err(fusebot_error)?;
    let cell = cells
        .into_iter()
        .find(|c| c.name == name)
        .ok_or_else(|| bad(format!("cell {cell:?}: suite {suite} has no cell `{name}`")))?;
    let mut config = run_config(config, analytic, models, None, None)?;
    let perceiver = perceiver(&mut config)?;
    let raised = RaisedSlot::default();
    let mut contender = contender(policy, seed, &config, &raised)?;
    let opts = BenchOptions {
        suite: suite.to_owned(),
        trials: 1,
        seed,
        jobs: 1,
        shard: None,
        policies: None,
        out: PathBuf::new(),
        logs: false,
        config,
        burial: match burial {
            "paper" => Burial::Paper,
            "deep" => Burial::Deep,
            other => {
                return Err(bad(format!(
                    "burial {other:?}: expected \"paper\" or \"deep\""
                )));
            }
        },
        faults: match faults {
            Some(f) => FaultSpec::parse(f).map_err(|e| bad(format!("faults {f:?}: {e}")))?,
            None => FaultSpec::default(),
        },
        inputs: Vec::new(),
    };
    let trial = Trial {
        cell,
        scene_seed: seed,
        policy: contender.name().to_owned(),
    };
    let record = py
        .detach(|| run_trial_with(&trial, &mut contender, &perceiver, &opts, None))
        .map_err(fusebot_error)?;
    if let Some(e) = raised.lock().unwrap_or_else(|p| p.into_inner()).take() {
        return Err(e);
    }
    let text = serde_json::to_string(&record).expect("a record always serializes");
    py.import("json")?.call_method1("loads", (text,))
}
