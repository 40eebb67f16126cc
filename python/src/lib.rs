//! `fusebot._fusebot`, the native half of the `fusebot` Python package (python/fusebot/ is the
//! other half): numpy arrays in and out, the GIL released while the library computes, and the
//! library's errors raised as `fusebot.FusebotError` (a `ValueError`) with the same message the
//! `fusebot` command prints (file, field, value).
//!
//! Frames and units are the library's: metres and radians; the world frame is z up with the
//! table top at z = 0; `T_world_camera` maps camera-frame points (OpenCV axes: x right, y down,
//! z forward) to the world frame; grids are C-ordered `(nx, ny, nz)` with voxel `(i, j, k)`
//! centred at `min + (i + ½, j + ½, k + ½) · resolution`.

mod arrays;
mod errors;
mod grid;
mod policy;
mod rf;
mod scan;
mod sim;
mod vision;

use pyo3::prelude::*;

/// The native module.
#[pymodule]
fn _fusebot(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("FusebotError", m.py().get_type::<errors::FusebotError>())?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add_class::<grid::VisibilityMap>()?;
    m.add_class::<rf::Tag>()?;
    m.add_class::<scan::Scan>()?;
    m.add_class::<sim::Scenario>()?;
    m.add_function(wrap_pyfunction!(rf::localize_columns, m)?)?;
    m.add_function(wrap_pyfunction!(grid::distribution, m)?)?;
    m.add_function(wrap_pyfunction!(vision::segment, m)?)?;
    m.add_function(wrap_pyfunction!(vision::grasp_maps, m)?)?;
    m.add_function(wrap_pyfunction!(scan::load_scan, m)?)?;
    m.add_function(wrap_pyfunction!(scan::plan, m)?)?;
    m.add_function(wrap_pyfunction!(scan::example_bag, m)?)?;
    m.add_function(wrap_pyfunction!(sim::run_episode, m)?)?;
    m.add_function(wrap_pyfunction!(sim::run_trial, m)?)?;
    Ok(())
}
