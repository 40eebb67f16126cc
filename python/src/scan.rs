//! `fusebot.load_scan` and `fusebot.Scan` (a recorded scan directory, docs/formats.md), and
//! `fusebot.plan` (the next grasp, the same document as `fusebot plan`'s `decision.json`).

use crate::arrays::{k_matrix, pose_matrix, to_numpy};
use crate::errors::{bad, fusebot_error};
use crate::grid::{VisibilityMap, spec_dict};
use crate::rf::{Localized, Tag, catalog_dict, target_dict};
use crate::vision::{ggcnn_weights, maps_dict};
use fusebot_core::Observation;
use fusebot_core::config::RunConfig;
use fusebot_core::io::{self, FrameFiles, ScanError, TargetSpec};
use fusebot_core::plan::{PlanFrame, find_frame, map_scan, scan_tags};
use fusebot_core::vision::grasp::GraspEstimator;
use fusebot_core::vision::{DepthSegmenter, GraspModel, Segmenter, VisionSettings, segment_frame};
use numpy::ndarray::IxDyn;
use numpy::{PyArray, PyArray2};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use std::path::PathBuf;

/// An opened scan directory: `scan.toml`, `intrinsics.json` and the list of frames are read;
/// images, reads, the catalog and tags are read when asked for. Frames and units: depth in
/// metres, `K` in pixels, poses `T_world_camera` (camera frame, OpenCV axes, to world frame,
/// z up, metres).
#[pyclass(module = "fusebot._fusebot", frozen)]
pub struct Scan {
    pub(crate) scan: io::Scan,
}

impl Scan {
    /// The frame numbered `index`.
    fn files(&self, index: u32) -> PyResult<&FrameFiles> {
        find_frame(&self.scan, index).map_err(fusebot_error)
    }

    /// The frame's observation (colour too when `color`), checked as `fusebot` checks it.
    fn observation(&self, index: u32, color: bool) -> PyResult<Observation> {
        let f = self.files(index)?;
        if color {
            self.scan.checked_observation(f)
        } else {
            self.scan.checked_depth_observation(f)
        }
        .map_err(fusebot_error)
    }

    /// The scan's `[target]`, or the error `fusebot plan` gives without it.
    pub fn target(&self) -> PyResult<TargetSpec> {
        self.scan.config.target.clone().ok_or_else(|| {
            fusebot_error(ScanError::field(
                &self.scan.root.join("scan.toml"),
                "target.dims_m",
                "<missing>",
                "the distribution needs the target's size: add [target] dims_m = [a, b, c]",
            ))
        })
    }
}

#[pymethods]
impl Scan {
    /// The scan directory.
    #[getter]
    fn root(&self) -> PathBuf {
        self.scan.root.clone()
    }

    /// The frame numbers, increasing.
    #[getter]
    fn frames(&self) -> Vec<u32> {
        self.scan.frames.iter().map(|f| f.index).collect()
    }

    /// The workspace grid: `min`, `max` (world frame, metres), `resolution` (metres), `shape`.
    #[getter]
    fn workspace<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        spec_dict(py, &self.scan.config.workspace)
    }

    /// The maximum usable depth reading, metres.
    #[getter]
    fn max_range(&self) -> f64 {
        self.scan.config.max_range
    }

    /// The target (`{"dims_m": (a, b, c), "epc": str | None}`), or None when `scan.toml` has
    /// no `[target]`.
    #[getter]
    fn target_spec<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyDict>>> {
        self.scan
            .config
            .target
            .as_ref()
            .map(|t| target_dict(py, t))
            .transpose()
    }

    /// The intrinsics as `K`, float64 `(3, 3)`, pixels.
    #[getter]
    #[allow(non_snake_case)]
    fn K<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        let k = k_matrix(&self.scan.intrinsics);
        PyArray2::from_vec2(py, &k.map(|r| r.to_vec())).expect("3 rows of 3")
    }

    /// The image size `(width, height)`, pixels.
    #[getter]
    fn image_size(&self) -> (usize, usize) {
        (self.scan.intrinsics.width, self.scan.intrinsics.height)
    }

    /// Frame `index`'s depth, float32 `(h, w)`, metres (0: no reading).
    fn depth<'py>(&self, py: Python<'py>, index: u32) -> PyResult<Bound<'py, PyArray<f32, IxDyn>>> {
        let obs = self.observation(index, false)?;
        let shape = [obs.depth.height(), obs.depth.width()];
        Ok(to_numpy(py, &shape, obs.depth.as_slice().to_vec()))
    }

    /// Frame `index`'s colour, uint8 `(h, w, 3)` RGB, or None when it has none.
    fn color<'py>(
        &self,
        py: Python<'py>,
        index: u32,
    ) -> PyResult<Option<Bound<'py, PyArray<u8, IxDyn>>>> {
        let obs = self.observation(index, true)?;
        Ok(obs.color.map(|c| {
            let shape = [c.height(), c.width(), 3];
            to_numpy(py, &shape, c.as_bytes().to_vec())
        }))
    }

    /// Frame `index`'s pose `T_world_camera`, float64 `(4, 4)`.
    fn pose<'py>(&self, py: Python<'py>, index: u32) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let p = io::pose::read_pose(&self.files(index)?.pose).map_err(fusebot_error)?;
        Ok(PyArray2::from_vec2(py, &pose_matrix(&p).map(|r| r.to_vec())).expect("4 rows of 4"))
    }

    /// The visibility map of every frame, as `fusebot map` makes it. The GIL is released
    /// while the frames are read and integrated.
    fn map(&self, py: Python<'_>) -> PyResult<VisibilityMap> {
        let root = self.scan.root.clone();
        let m = py
            .detach(|| map_scan(&root, fusebot_core::map::VisibilityMap::BYTES_PER_VOXEL))
            .map_err(fusebot_error)?;
        Ok(VisibilityMap {
            frames: m.scan.frames.len(),
            map: m.map,
        })
    }

    /// The raw RFID reads of `rfid.csv` as columns (`epc`, `antenna_x`, `antenna_y`,
    /// `antenna_z` in metres, world frame; `range_m` in metres, or `phase_rad` in radians and
    /// `frequency_hz`; NaN where a read has no such value), or None without `rfid.csv`.
    fn reads<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyDict>>> {
        let Some(csv) = self.scan.rfid_csv().map_err(fusebot_error)? else {
            return Ok(None);
        };
        let reads = io::rfid_csv::read_rfid_csv(&csv).map_err(fusebot_error)?;
        let nan = f64::NAN;
        let column = |f: &dyn Fn(&fusebot_core::rf::RfidRead) -> f64| -> Vec<f64> {
            reads.iter().map(f).collect()
        };
        use fusebot_core::rf::Measurement;
        let d = PyDict::new(py);
        d.set_item(
            "epc",
            reads.iter().map(|r| r.epc.0.clone()).collect::<Vec<_>>(),
        )?;
        d.set_item(
            "antenna_x",
            to_numpy(py, &[reads.len()], column(&|r| r.antenna_world.x)),
        )?;
        d.set_item(
            "antenna_y",
            to_numpy(py, &[reads.len()], column(&|r| r.antenna_world.y)),
        )?;
        d.set_item(
            "antenna_z",
            to_numpy(py, &[reads.len()], column(&|r| r.antenna_world.z)),
        )?;
        let range = column(&|r| match r.measurement {
            Measurement::Range { range_m } => range_m,
            Measurement::Phase { .. } => nan,
        });
        let phase = column(&|r| match r.measurement {
            Measurement::Phase { phase_rad, .. } => phase_rad,
            Measurement::Range { .. } => nan,
        });
        let freq = column(&|r| match r.measurement {
            Measurement::Phase { frequency_hz, .. } => frequency_hz,
            Measurement::Range { .. } => nan,
        });
        d.set_item("range_m", to_numpy(py, &[reads.len()], range))?;
        d.set_item("phase_rad", to_numpy(py, &[reads.len()], phase))?;
        d.set_item("frequency_hz", to_numpy(py, &[reads.len()], freq))?;
        d.set_item(
            "rssi_dbm",
            to_numpy(py, &[reads.len()], column(&|r| r.rssi_dbm.unwrap_or(nan))),
        )?;
        d.set_item(
            "timestamp_s",
            to_numpy(
                py,
                &[reads.len()],
                column(&|r| r.timestamp_s.unwrap_or(nan)),
            ),
        )?;
        Ok(Some(d))
    }

    /// The catalog of tagged items, `{epc: (a, b, c)}` box sides in metres (empty without
    /// `catalog.toml`).
    fn catalog<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        catalog_dict(py, &self.scan.read_catalog().map_err(fusebot_error)?)
    }

    /// The scan's tags as `fusebot distribution` and `fusebot plan` take them: localized from
    /// `rfid.csv` when present, else read from `tags.json` (with `prefer_tags_json`, an
    /// existing `tags.json` wins). Returns `(tags, unlocalized)` with `(epc, reason)` pairs.
    #[pyo3(signature = (prefer_tags_json = false))]
    fn tags(&self, py: Python<'_>, prefer_tags_json: bool) -> PyResult<Localized> {
        let found = py
            .detach(|| scan_tags(&self.scan, prefer_tags_json, &Default::default()))
            .map_err(fusebot_error)?;
        Ok((
            found.tags.into_iter().map(Tag::from_estimate).collect(),
            found
                .unlocalized
                .into_iter()
                .map(|u| (u.epc.0, u.reason))
                .collect(),
        ))
    }

    /// Frame `index`'s instance masks, uint16 `(h, w)`, as `fusebot segment` writes them:
    /// the frame's `NNN.masks.png` when it has one (unless `ignore_masks`), else depth
    /// segmentation inside the workspace with the scan's `[vision]` settings.
    #[pyo3(signature = (index, ignore_masks = false))]
    fn segment<'py>(
        &self,
        py: Python<'py>,
        index: u32,
        ignore_masks: bool,
    ) -> PyResult<Bound<'py, PyArray<u16, IxDyn>>> {
        let files = self.files(index)?;
        let obs = self.observation(index, false)?;
        let settings = VisionSettings::from_scan(&self.scan).map_err(fusebot_error)?;
        let segmenter =
            DepthSegmenter::new(settings.segment).with_workspace(self.scan.config.workspace);
        let masks = py
            .detach(|| {
                if ignore_masks {
                    segmenter.segment(&obs)
                } else {
                    segment_frame(files, &obs, &segmenter).map(|(m, _)| m)
                }
            })
            .map_err(fusebot_error)?;
        Ok(to_numpy(
            py,
            &[masks.height(), masks.width()],
            masks.labels().to_vec(),
        ))
    }

    /// Frame `index`'s grasp maps, as `fusebot grasp-map` writes them (see
    /// `fusebot.grasp_maps`).
    #[pyo3(signature = (index, model = "analytic", models = None))]
    fn grasp_maps<'py>(
        &self,
        py: Python<'py>,
        index: u32,
        model: &str,
        models: Option<PathBuf>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let obs = self.observation(index, true)?;
        let estimator = crate::vision::estimator(model, models)?;
        let maps = py
            .detach(|| estimator.grasp_maps(&obs))
            .map_err(fusebot_error)?;
        maps_dict(py, maps)
    }

    fn __repr__(&self) -> String {
        format!(
            "Scan({:?}, frames={})",
            self.scan.root.display().to_string(),
            self.scan.frames.len()
        )
    }
}

/// Opens the scan directory `dir` (docs/formats.md, "Scan directories").
#[pyfunction]
pub fn load_scan(py: Python<'_>, dir: PathBuf) -> PyResult<Scan> {
    let scan = py.detach(|| io::Scan::open(&dir)).map_err(fusebot_error)?;
    Ok(Scan { scan })
}

/// The run configuration: the file `config` or the defaults, with the keyword options over
/// it, checked as `fusebot plan`'s options are.
pub fn run_config(
    config: Option<PathBuf>,
    analytic: bool,
    models: Option<PathBuf>,
    tau: Option<f64>,
    gamma: Option<f64>,
) -> PyResult<RunConfig> {
    let mut c = match &config {
        Some(p) => RunConfig::load(p).map_err(fusebot_error)?,
        None => RunConfig::default(),
    };
    if let Some(m) = models {
        c.perception.weights = Some(m);
    }
    if analytic {
        c.perception.grasp_model = GraspModel::Analytic;
    }
    if let Some(t) = tau {
        if !(t.is_finite() && (0.0..=1.0).contains(&t)) {
            return Err(bad(format!("tau {t}: must be in [0, 1]")));
        }
        c.policy.tau = t;
    }
    if let Some(g) = gamma {
        if !(g.is_finite() && g > 0.0 && g <= 1.0) {
            return Err(bad(format!("gamma {g}: must be in (0, 1]")));
        }
        c.policy.gamma = g;
    }
    Ok(c)
}

/// The grasp-map estimator of `config`, which is made effective as `fusebot` makes it: the
/// analytic model when asked for or when `needs_quality` is false, else GG-CNN with its
/// weights (`perception.weights`, else `$FUSEBOT_MODELS`, else the per-user models directory)
/// found and recorded.
pub fn configured_estimator(
    config: &mut RunConfig,
    needs_quality: bool,
) -> PyResult<GraspEstimator> {
    let analytic = config.analytic_params();
    let p = &mut config.perception;
    if p.grasp_model == GraspModel::Analytic || !needs_quality {
        p.grasp_model = GraspModel::Analytic;
        return Ok(GraspEstimator::Analytic(analytic));
    }
    let file = ggcnn_weights(p.weights.clone())?;
    let estimator = GraspEstimator::ggcnn(&file).map_err(fusebot_error)?;
    p.weights = Some(file);
    Ok(estimator)
}

/// The next grasp on `scan` (a `Scan` or a directory), as `fusebot plan SCAN` decides it:
/// returns the document `decision.json` holds (docs/formats.md, "decision.json"), as a dict.
/// `frame`: the frame to plan on (default: the last); `config`: a run configuration file;
/// `analytic`: the analytic grasp maps instead of GG-CNN; `models`: the GG-CNN models
/// directory or file (default: `$FUSEBOT_MODELS`, else the per-user models directory that
/// `fusebot models fetch ggcnn-cornell` fills); `tau`, `gamma`: as `--tau`, `--gamma`.
/// Warnings (a frame without colour, tags not localized) are issued as Python warnings. The
/// GIL is released while it plans.
#[pyfunction]
#[pyo3(signature = (scan, frame = None, config = None, analytic = false, models = None, tau = None, gamma = None))]
#[allow(clippy::too_many_arguments)]
pub fn plan<'py>(
    py: Python<'py>,
    scan: &Bound<'py, PyAny>,
    frame: Option<u32>,
    config: Option<PathBuf>,
    analytic: bool,
    models: Option<PathBuf>,
    tau: Option<f64>,
    gamma: Option<f64>,
) -> PyResult<Bound<'py, PyAny>> {
    let root: PathBuf = match scan.cast::<Scan>() {
        Ok(s) => s.get().scan.root.clone(),
        Err(_) => scan
            .extract()
            .map_err(|_| bad("scan: expected a Scan or a scan directory"))?,
    };
    let mut config = run_config(config, analytic, models, tau, gamma)?;
    let prepared = py
        .detach(|| {
            let scan = fusebot_core::io::Scan::open(&root)?;
            PlanFrame::prepare(scan, frame, &config)
        })
        .map_err(fusebot_error)?;
    let estimator = configured_estimator(&mut config, true)?;
    let plan = py
        .detach(|| prepared.decide(estimator, &config))
        .map_err(fusebot_error)?;
    let warnings = py.import("warnings")?;
    for w in &plan.warnings {
        warnings.call_method1("warn", (w.as_str(),))?;
    }
    let text = serde_json::to_string(&plan.document).expect("json");
    py.import("json")?.call_method1("loads", (text,))
}

/// A list of dicts from JSON lines.
pub fn json_lines<'py>(py: Python<'py>, lines: &[String]) -> PyResult<Bound<'py, PyList>> {
    let json = py.import("json")?;
    let list = PyList::empty(py);
    for l in lines {
        list.append(json.call_method1("loads", (l.as_str(),))?)?;
    }
    Ok(list)
}

/// Writes the small synthetic ROS 2 recording of the library (a 16 × 12 depth camera on an
/// arm above a table: `/tf`, `/tf_static`, depth, colour and camera info on the RealSense
/// driver's default topics, and `/rfid/reads`) to `path` as an MCAP bag, for trying
/// `fusebot import-bag` and for tests.
#[pyfunction]
pub fn example_bag(path: PathBuf) -> PyResult<()> {
    let bytes = fusebot_core::io::bag::example::example_recording()
        .to_mcap(fusebot_core::io::bag::writer::BagCompression::Zstd)
        .map_err(fusebot_error)?;
    let mut out = fusebot_core::io::Outputs::new();
    out.put(&path, "the example bag", &bytes)
        .map_err(fusebot_error)?;
    out.commit().map_err(fusebot_error)?;
    Ok(())
}
