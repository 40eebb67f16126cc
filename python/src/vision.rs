//! `fusebot.segment` (depth instance masks inside the workspace box) and `fusebot.grasp_maps`
//! (per-pixel top-down grasp quality, angle and opening), on numpy frames.

use crate::arrays::{observation, to_numpy};
use crate::errors::{bad, fusebot_error};
use crate::rf::workspace_from;
use fusebot_core::Observation;
use fusebot_core::vision::grasp::{AnalyticParams, GraspEstimator, GraspMaps};
use fusebot_core::vision::{
    DepthSegmenter, SegmentParams, Segmenter, first_weights, user_models_dir, weights_in,
};
use numpy::ndarray::IxDyn;
use numpy::{PyArray, PyReadonlyArray2, PyReadonlyArray3};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::path::PathBuf;

/// The environment variable naming the models directory (or the GG-CNN weights file), as for
/// the `fusebot` command.
pub const MODELS_ENV: &str = "FUSEBOT_MODELS";

/// The grasp-map estimator: `"analytic"` (no weights), or `"ggcnn"` with the weights of
/// [`ggcnn_weights`].
pub fn estimator(model: &str, models: Option<PathBuf>) -> PyResult<GraspEstimator> {
    match model {
        "analytic" => Ok(GraspEstimator::Analytic(AnalyticParams::default())),
        "ggcnn" => GraspEstimator::ggcnn(&ggcnn_weights(models)?).map_err(fusebot_error),
        other => Err(bad(format!(
            "model {other:?}: expected \"analytic\" or \"ggcnn\""
        ))),
    }
}

/// The GG-CNN weights file: `models` (a directory or the file), else `$FUSEBOT_MODELS`, else
/// the per-user models directory that `fusebot models fetch ggcnn-cornell` fills. A place
/// named that holds no weights is an error, as for the command.
pub fn ggcnn_weights(models: Option<PathBuf>) -> PyResult<PathBuf> {
    let place = models.or_else(|| {
        std::env::var_os(MODELS_ENV)
            .filter(|p| !p.is_empty())
            .map(PathBuf::from)
    });
    let Some(place) = place else {
        let user = user_models_dir();
        if let Some(file) = first_weights(user.clone()) {
            return Ok(file);
        }
        return Err(bad(format!(
            "GG-CNN weights: none given and none in {}: run `fusebot models fetch ggcnn-cornell`, \
             pass models=DIR, set ${MODELS_ENV}, or use the analytic grasp model",
            user.map_or_else(
                || "the per-user models directory (this platform has none)".to_owned(),
                |u| u.display().to_string()
            )
        )));
    };
    let file = weights_in(&place);
    if !file.is_file() {
        return Err(bad(format!(
            "{}: no GG-CNN weights file there (`fusebot models fetch ggcnn-cornell` fetches it)",
            file.display()
        )));
    }
    Ok(file)
}

/// Grasp maps as a dict of float32 `(h, w)` arrays.
pub fn maps_dict<'py>(py: Python<'py>, maps: GraspMaps) -> PyResult<Bound<'py, PyDict>> {
    let shape = [maps.image_height, maps.image_width];
    let d = PyDict::new(py);
    d.set_item("quality", to_numpy(py, &shape, maps.quality))?;
    d.set_item("angle", to_numpy(py, &shape, maps.angle))?;
    d.set_item("width", to_numpy(py, &shape, maps.width))?;
    d.set_item("model", maps.model.name())?;
    Ok(d)
}

/// Segments `obs` from depth inside `workspace`.
pub fn segment_observation(
    py: Python<'_>,
    obs: &Observation,
    segmenter: &DepthSegmenter,
) -> PyResult<Vec<u16>> {
    let masks = py
        .detach(|| segmenter.segment(obs))
        .map_err(fusebot_error)?;
    Ok(masks.labels().to_vec())
}

/// Instance masks of one depth frame, uint16 `(h, w)`: 0 background (table, outside the
/// workspace box), 1..N the instances, as `fusebot segment --ignore-masks` writes them.
/// `depth`: float32 `(h, w)` metres; `K`: float64 `(3, 3)` pixels; `T`: float64 `(4, 4)`
/// `T_world_camera`; `workspace`: a `VisibilityMap`, a `Scan` or `(min, max, resolution)`
/// (world frame, metres). The GIL is released while it segments.
#[pyfunction]
#[pyo3(signature = (depth, K, T, workspace))]
#[allow(non_snake_case)]
pub fn segment<'py>(
    py: Python<'py>,
    depth: PyReadonlyArray2<'py, f32>,
    K: PyReadonlyArray2<'py, f64>,
    T: PyReadonlyArray2<'py, f64>,
    workspace: &Bound<'py, PyAny>,
) -> PyResult<Bound<'py, PyArray<u16, IxDyn>>> {
    let workspace = workspace_from(workspace)?;
    let obs = observation(&depth, &K, &T, None)?;
    let segmenter = DepthSegmenter::new(SegmentParams::default()).with_workspace(workspace);
    let labels = segment_observation(py, &obs, &segmenter)?;
    Ok(to_numpy(
        py,
        &[obs.depth.height(), obs.depth.width()],
        labels,
    ))
}

/// Grasp maps of one frame: `{"quality", "angle", "width"}` float32 `(h, w)` (quality in
/// [0, 1]; closing-axis angle in radians, the image's `(cos θ, −sin θ)` in `(u, v)`; opening
/// in pixels) and `"model"`. `model`: `"analytic"` (top-down heights, no weights; the default)
/// or `"ggcnn"` (weights from `models`, else `$FUSEBOT_MODELS`, else the per-user models directory
/// that `fusebot models fetch ggcnn-cornell` fills). `color` (uint8 `(h, w, 3)`)
/// is optional. The GIL is released while the maps are computed.
#[pyfunction]
#[pyo3(signature = (depth, K, T, color = None, model = "analytic", models = None))]
#[allow(non_snake_case)]
pub fn grasp_maps<'py>(
    py: Python<'py>,
    depth: PyReadonlyArray2<'py, f32>,
    K: PyReadonlyArray2<'py, f64>,
    T: PyReadonlyArray2<'py, f64>,
    color: Option<PyReadonlyArray3<'py, u8>>,
    model: &str,
    models: Option<PathBuf>,
) -> PyResult<Bound<'py, PyDict>> {
    let obs = observation(&depth, &K, &T, color.as_ref())?;
    let estimator = estimator(model, models)?;
    let maps = py
        .detach(|| estimator.grasp_maps(&obs))
        .map_err(fusebot_error)?;
    maps_dict(py, maps)
}
