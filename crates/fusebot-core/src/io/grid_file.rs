//! Grids on disk: a `.npy` array of shape `(nx, ny, nz)` plus a JSON sidecar with the same stem
//! (`p.npy` → `p.json`) holding `{"min": [x, y, z], "resolution": r, "shape": [nx, ny, nz]}`
//! (world frame, metres).

use super::error::{ScanError, read_text, write_bytes};
use super::fields::{Doc, parse_json};
use super::npy::{self, NpyElement};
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

/// Writes a grid as `.npy` with its JSON sidecar; `extra` fields are merged into the sidecar.
pub fn write_grid<T: NpyElement>(
    path: &Path,
    grid: &Grid<T>,
    extra: serde_json::Value,
) -> Result<PathBuf, ScanError> {
    npy::write(path, &grid.spec().shape(), grid.as_slice())?;
    let side = sidecar_path(path);
    write_bytes(
        &side,
        serde_json::to_string_pretty(&sidecar_json(grid.spec(), extra))
            .expect("json")
            .as_bytes(),
    )?;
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
