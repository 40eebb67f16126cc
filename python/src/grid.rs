//! `fusebot.VisibilityMap` (the paper's §IV-A visual uncertainty map) and
//! `fusebot.distribution` (§IV-B/C, the target's 3D occupancy distribution).

use crate::arrays::{observation, to_numpy};
use crate::errors::{bad, fusebot_error};
use crate::rf::{Tag, catalog_from, target_from};
use fusebot_core::io::Outputs;
use fusebot_core::io::grid_file::stage_grid;
use fusebot_core::io::scan_config::DEFAULT_MAX_RANGE;
use fusebot_core::map;
use fusebot_core::occupancy::{DistributionModels, compute_distribution_with};
use fusebot_core::{Grid, GridSpec};
use numpy::ndarray::IxDyn;
use numpy::{PyArray, PyReadonlyArray2};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use serde_json::json;
use std::path::PathBuf;

/// A 3D visibility map over a box of the world frame: every voxel unobserved, free or
/// surface, fused over depth frames with OctoMap's log-odds (docs/architecture.md).
///
/// `VisibilityMap(min, max, resolution)`: the box `[min, max]` (world frame, metres, z up with
/// the table top at z = 0) cut into cubes of `resolution` metres; voxel `(i, j, k)` is centred
/// at `min + (i + ½, j + ½, k + ½) · resolution`.
#[pyclass(module = "fusebot._fusebot")]
pub struct VisibilityMap {
    pub(crate) map: map::VisibilityMap,
    /// Frames integrated (the `frames` field of the saved sidecar).
    pub(crate) frames: usize,
}

impl VisibilityMap {
    /// The spec as `(min, resolution, shape)`.
    fn spec(&self) -> &GridSpec {
        self.map.spec()
    }
}

/// A grid's spec as a Python dict (`min`, `max` in metres, world frame; `resolution`, metres;
/// `shape`, voxels).
pub fn spec_dict<'py>(py: Python<'py>, spec: &GridSpec) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("min", spec.min().to_vec())?;
    d.set_item("max", spec.max().to_vec())?;
    d.set_item("resolution", spec.resolution())?;
    d.set_item("shape", spec.shape().to_vec())?;
    Ok(d)
}

/// A grid as a numpy array of shape `(nx, ny, nz)`, handed over without a copy.
pub fn grid_to_numpy<'py, T: numpy::Element>(
    py: Python<'py>,
    grid: Grid<T>,
) -> Bound<'py, PyArray<T, IxDyn>> {
    let shape = grid.spec().shape();
    to_numpy(py, &shape, grid.into_vec())
}

#[pymethods]
impl VisibilityMap {
    #[new]
    fn new(min: [f64; 3], max: [f64; 3], resolution: f64) -> PyResult<Self> {
        let spec = GridSpec::from_bounds(min, max, resolution).map_err(fusebot_error)?;
        spec.check_bytes(map::VisibilityMap::BYTES_PER_VOXEL)
            .map_err(fusebot_error)?;
        Ok(Self {
            map: map::VisibilityMap::new(spec),
            frames: 0,
        })
    }

    /// Integrates one depth frame. `depth`: float32 `(h, w)`, metres along the optical axis (0
    /// or NaN: no reading); `K`: float64 `(3, 3)` pinhole intrinsics, pixels;
    /// `T_world_camera`: float64 `(4, 4)`, camera frame (OpenCV axes) to world frame, metres.
    /// Readings farther than `max_range` metres from the camera only clear space. Returns the
    /// rays integrated. The GIL is released while the frame is integrated.
    #[pyo3(signature = (depth, K, T_world_camera, max_range = DEFAULT_MAX_RANGE))]
    #[allow(non_snake_case)]
    fn integrate(
        &mut self,
        py: Python<'_>,
        depth: PyReadonlyArray2<'_, f32>,
        K: PyReadonlyArray2<'_, f64>,
        T_world_camera: PyReadonlyArray2<'_, f64>,
        max_range: f64,
    ) -> PyResult<usize> {
        if !(max_range.is_finite() && max_range > 0.0) {
            return Err(bad(format!(
                "max_range = {max_range}: must be a positive number of metres"
            )));
        }
        let obs = observation(&depth, &K, &T_world_camera, None)?;
        let map = &mut self.map;
        let rays = py.detach(|| map.integrate(&obs, max_range).rays);
        self.frames += 1;
        Ok(rays)
    }

    /// The voxel classes, uint8 `(nx, ny, nz)`: 0 unobserved, 1 free, 2 surface.
    fn classes<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray<u8, IxDyn>> {
        grid_to_numpy(py, self.map.classes())
    }

    /// The visual uncertainty `C`, float32 `(nx, ny, nz)`: 1 for unobserved voxels at or
    /// above the table, else 0.
    fn uncertainty<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray<f32, IxDyn>> {
        grid_to_numpy(py, self.map.uncertainty())
    }

    /// Voxel counts `(unobserved, free, surface)`.
    fn class_counts(&self) -> (usize, usize, usize) {
        let [u, f, s] = self.map.class_counts();
        (u, f, s)
    }

    /// The grid: `min`, `max` (world frame, metres), `resolution` (metres), `shape` (voxels).
    #[getter]
    fn grid<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        spec_dict(py, self.spec())
    }

    /// Frames integrated so far.
    #[getter]
    fn frames(&self) -> usize {
        self.frames
    }

    /// Writes the classes as `fusebot map --out PATH` does: a uint8 `.npy` and its JSON
    /// sidecar with the same stem (the grid's `min`, `resolution`, `shape`), byte for byte.
    /// Returns the sidecar's path.
    fn save(&self, py: Python<'_>, path: PathBuf) -> PyResult<PathBuf> {
        let classes = self.map.classes();
        let frames = self.frames;
        py.detach(|| {
            let mut out = Outputs::new();
            let side = stage_grid(
                &mut out,
                &path,
                "the map",
                &classes,
                json!({"kind": "visibility", "classes": {"0": "unobserved", "1": "free", "2": "surface"}, "frames": frames}),
            )?;
            out.commit()?;
            Ok::<_, fusebot_core::io::ScanError>(side)
        })
        .map_err(fusebot_error)
    }

    fn __repr__(&self) -> String {
        let s = self.spec();
        format!(
            "VisibilityMap(min={:?}, max={:?}, resolution={}, shape={:?}, frames={})",
            s.min(),
            s.max(),
            s.resolution(),
            s.shape(),
            self.frames
        )
    }
}

/// The target's occupancy distribution over `vis`'s grid, float32 `(nx, ny, nz)`, summing to
/// 1 (paper §IV-B/C). `tags`: localized `Tag`s; `catalog`: `{epc: (a, b, c)}` box sides in
/// metres of the tagged items; `target`: `{"dims_m": (a, b, c), "epc": str | None}`.
/// `rf_kernel`: `"occupancy"` (default) or `"paper"`; `target_kernel`: `"paper"` (default)
/// or `"fit"`. The GIL is released while it is computed.
#[pyfunction]
#[pyo3(signature = (vis, tags, catalog, target, rf_kernel = "occupancy", target_kernel = "paper"))]
pub fn distribution<'py>(
    py: Python<'py>,
    vis: &VisibilityMap,
    tags: Vec<PyRef<'py, Tag>>,
    catalog: &Bound<'py, PyAny>,
    target: &Bound<'py, PyAny>,
    rf_kernel: &str,
    target_kernel: &str,
) -> PyResult<Bound<'py, PyArray<f32, IxDyn>>> {
    let models = DistributionModels {
        rf_kernel: rf_kernel
            .parse()
            .map_err(|e| bad(format!("rf_kernel: {e}")))?,
        target_kernel: target_kernel
            .parse()
            .map_err(|e| bad(format!("target_kernel: {e}")))?,
    };
    let tags: Vec<_> = tags.iter().map(|t| t.estimate.clone()).collect();
    let catalog = catalog_from(catalog)?;
    let target = target_from(target)?;
    let uncertainty = vis.map.uncertainty();
    let (d, _) = py
        .detach(|| compute_distribution_with(&uncertainty, &tags, &catalog, &target, models))
        .map_err(fusebot_error)?;
    Ok(grid_to_numpy(py, d.into_grid()))
}
