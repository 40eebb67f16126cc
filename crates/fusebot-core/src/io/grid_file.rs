//! Grids on disk: a `.npy` array of shape `(nx, ny, nz)` plus a JSON sidecar with the same stem
//! (`p.npy` → `p.json`) holding `{"min": [x, y, z], "resolution": r, "shape": [nx, ny, nz]}`
//! (world frame, metres).

use super::error::{ScanError, read_text};
use super::fields::{Doc, parse_json};
use super::npy::{self, NpyElement};
use super::output::Outputs;
use crate::grid::{Grid, GridSpec};
use std::path::{Path, PathBuf};

/// The sidecar path of a grid file: the same path with the extension `.json`.
pub fn sidecar_path(npy_path: &Path) -> PathBuf {
    npy_path.with_extension("json")
}

/// The sidecar document of a grid.
pub fn sidecar_json(spec: &GridSpec, extra: serde_json::Value) -> serde_json::Value {
    let mut doc = serde_json::json!({
        "min": spec.min(),
        "max": spec.max().map(|x| (x * 1e9).round() / 1e9),
        "resolution": spec.resolution(),
        "shape": spec.shape(),
        "order": "C",
        "frame": "world",
        "units": "m",
    });
    if let (Some(d), serde_json::Value::Object(e)) = (doc.as_object_mut(), extra) {
        d.extend(e);
    }
    doc
}

/// Stages a grid into `out` as `.npy` at `path` (described as `what` in errors) and its JSON
/// sidecar beside it; `extra` fields are merged into the sidecar. Returns the sidecar's path.
/// A `path` whose sidecar is itself (`x.json`, `x`) is refused, as is a sidecar over an input.
pub fn stage_grid<T: NpyElement>(
    out: &mut Outputs,
    path: &Path,
    what: &str,
    grid: &Grid<T>,
    extra: serde_json::Value,
) -> Result<PathBuf, ScanError> {
    out.put(
        path,
        what,
        &npy::encode(&grid.spec().shape(), grid.as_slice()),
    )?;
    let side = sidecar_path(path);
    let text = serde_json::to_string_pretty(&sidecar_json(grid.spec(), extra)).expect("json");
    out.put(
        &side,
        &format!("the JSON sidecar of {}", path.display()),
        text.as_bytes(),
    )?;
    Ok(side)
}

/// Writes a grid and its sidecar ([`stage_grid`]) together, atomically.
pub fn write_grid<T: NpyElement>(
    path: &Path,
    grid: &Grid<T>,
    extra: serde_json::Value,
) -> Result<PathBuf, ScanError> {
    let mut out = Outputs::new();
    let side = stage_grid(&mut out, path, "the grid", grid, extra)?;
    out.commit()?;
    Ok(side)
}

/// Reads a grid's sidecar.
pub fn read_sidecar(path: &Path) -> Result<GridSpec, ScanError> {
    let text = read_text(path, "grid sidecar")?;
    let v = parse_json(path, &text)?;
    let doc = Doc::new(path, &v);
    let min = doc.array::<3>("min")?;
    let resolution = doc.f64("resolution")?;
    let shape = doc.array::<3>("shape")?;
    let shape = shape.map(|s| s as usize);
    GridSpec::new(min, resolution, shape)
        .map_err(|e| doc.err("shape", format!("{shape:?}"), e.to_string()))
}

/// Reads a float32 grid written by [`write_grid`].
pub fn read_grid_f32(path: &Path) -> Result<Grid<f32>, ScanError> {
    let spec = read_sidecar(&sidecar_path(path))?;
    let a = npy::read(path)?;
    if a.shape != spec.shape() {
        return Err(ScanError::field(
            path,
            "shape",
            format!("{:?}", a.shape),
            format!("sidecar says {:?}", spec.shape()),
        ));
    }
    let data = a
        .to_f32()
        .ok_or_else(|| ScanError::field(path, "descr", "integer", "expected a float array"))?;
    Ok(Grid::from_vec(spec, data).expect("shape checked"))
}
