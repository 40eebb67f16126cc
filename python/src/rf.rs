//! `fusebot.Tag` and `fusebot.localize`: RFID reads (antenna positions in the world frame with
//! a range or a phase and frequency per read) to tag positions; the catalog and target
//! descriptions the distribution needs.

use crate::errors::{bad, fusebot_error};
use crate::grid::VisibilityMap;
use crate::scan::Scan;
use fusebot_core::io::TargetSpec;
use fusebot_core::io::rfid_csv::{RFID_COLUMNS, parse_rfid_csv};
use fusebot_core::rf::{LocalizeParams, TagEstimate, localize_all};
use fusebot_core::{BoxDims, Catalog, CatalogItem, Epc, GridSpec, PointWorld};
use nalgebra::Matrix3;
use numpy::PyArray2;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::fmt::Write;
use std::path::Path;

/// A localized RFID tag: `epc`, `position` (world frame, metres), `covariance` (3 × 3, m², or
/// None), and what the localizer reports (`reads`, `residual_rms_m`, `method`).
#[pyclass(module = "fusebot._fusebot", frozen)]
#[derive(Clone)]
pub struct Tag {
    pub(crate) estimate: TagEstimate,
    reads: Option<usize>,
    residual_rms_m: Option<f64>,
    method: Option<String>,
}

impl Tag {
    /// A tag from the library's record.
    pub fn from_record(r: &fusebot_core::io::TagRecord) -> Self {
        Self {
            estimate: r.estimate.clone(),
            reads: r.reads,
            residual_rms_m: r.residual_rms_m,
            method: r.method.clone(),
        }
    }

    /// A tag from an estimate alone.
    pub fn from_estimate(estimate: TagEstimate) -> Self {
        Self {
            estimate,
            reads: None,
            residual_rms_m: None,
            method: None,
        }
    }
}

#[pymethods]
impl Tag {
    /// `Tag(epc, position, covariance=None)`: a tag at `position` (world frame, metres) with
    /// an optional position covariance (3 × 3, m²).
    #[new]
    #[pyo3(signature = (epc, position, covariance = None))]
    fn new(epc: String, position: [f64; 3], covariance: Option<[[f64; 3]; 3]>) -> PyResult<Self> {
        if position.iter().any(|x| !x.is_finite()) {
            return Err(bad(format!(
                "Tag {epc}: field `position` = {position:?}: must be finite (metres)"
            )));
        }
        let covariance = covariance.map(|c| Matrix3::from_fn(|i, j| c[i][j]));
        if let Some(c) = &covariance
            && (c.iter().any(|x| !x.is_finite()) || (c - c.transpose()).abs().max() > 1e-12)
        {
            return Err(bad(format!(
                "Tag {epc}: field `covariance` = {:?}: must be a finite symmetric 3 × 3 matrix (m²)",
                c.as_slice()
            )));
        }
        Ok(Self::from_estimate(TagEstimate {
            epc: Epc(epc),
            position: PointWorld::new(position[0], position[1], position[2]),
            covariance,
        }))
    }

    /// The tag's EPC.
    #[getter]
    fn epc(&self) -> &str {
        &self.estimate.epc.0
    }

    /// Position in the world frame, metres.
    #[getter]
    fn position(&self) -> (f64, f64, f64) {
        let p = self.estimate.position;
        (p.x, p.y, p.z)
    }

    /// Position covariance in the world frame, float64 (3, 3), m²; None when unknown.
    #[getter]
    fn covariance<'py>(&self, py: Python<'py>) -> Option<Bound<'py, PyArray2<f64>>> {
        self.estimate.covariance.map(|c| {
            let rows: Vec<Vec<f64>> = (0..3)
                .map(|i| (0..3).map(|j| c[(i, j)]).collect())
                .collect();
            PyArray2::from_vec2(py, &rows).expect("3 rows of 3")
        })
    }

    /// Reads the solution used (None when not reported).
    #[getter]
    fn reads(&self) -> Option<usize> {
        self.reads
    }

    /// RMS residual of the fit, metres (None when not reported).
    #[getter]
    fn residual_rms_m(&self) -> Option<f64> {
        self.residual_rms_m
    }

    /// The localizer that produced it (`"range"`, `"phase"`; None when not reported).
    #[getter]
    fn method(&self) -> Option<&str> {
        self.method.as_deref()
    }

    fn __repr__(&self) -> String {
        let p = self.estimate.position;
        format!(
            "Tag(epc={:?}, position=({}, {}, {}))",
            self.estimate.epc.0, p.x, p.y, p.z
        )
    }
}

/// Localized tags and the tags that could not be localized, as `(epc, reason)`.
pub type Localized = (Vec<Tag>, Vec<(String, String)>);

/// The workspace grid of a `VisibilityMap`, a `Scan`, or a `(min, max, resolution)` triple
/// (world frame, metres).
pub fn workspace_from(w: &Bound<'_, PyAny>) -> PyResult<GridSpec> {
    if let Ok(v) = w.cast::<VisibilityMap>() {
        return Ok(*v.borrow().map.spec());
    }
    if let Ok(s) = w.cast::<Scan>() {
        return Ok(s.get().scan.config.workspace);
    }
    let (min, max, resolution): ([f64; 3], [f64; 3], f64) = w.extract().map_err(|_| {
        bad("workspace: expected a VisibilityMap, a Scan or (min, max, resolution) in metres")
    })?;
    GridSpec::from_bounds(min, max, resolution).map_err(fusebot_error)
}

/// One cell of `rfid.csv` for value `x` of column `name` (empty for None or NaN in an optional
/// column).
fn cell(out: &mut String, x: &Bound<'_, PyAny>) -> PyResult<()> {
    if x.is_none() {
        return Ok(());
    }
    if let Ok(s) = x.extract::<String>() {
        if s.contains([',', '\n', '"']) {
            return Err(bad(format!(
                "reads: value {s:?}: a cell may not hold , \" or a newline"
            )));
        }
        out.push_str(&s);
        return Ok(());
    }
    let v: f64 = x
        .extract()
        .map_err(|_| bad(format!("reads: value {x}: expected a number or a string")))?;
    if v.is_nan() {
        return Ok(());
    }
    write!(out, "{v}").expect("a String takes any write");
    Ok(())
}

/// `localize(columns, workspace)`: the reads as columns named as `rfid.csv`'s (`epc`,
/// `antenna_x`, `antenna_y`, `antenna_z`, `range_m` or `phase_rad` + `frequency_hz`, and
/// optionally `rssi_dbm`, `timestamp_s`), checked by the same reader as `rfid.csv`: an error
/// names the column and the row as `line N` (row N − 2 of the columns, counting from 0, the
/// header being line 1). Returns `(tags, unlocalized)`, `unlocalized` holding
/// `(epc, reason)`.
#[pyfunction]
pub fn localize_columns(
    py: Python<'_>,
    columns: &Bound<'_, PyDict>,
    workspace: &Bound<'_, PyAny>,
) -> PyResult<Localized> {
    let workspace = workspace_from(workspace)?;
    let mut names = Vec::new();
    let mut values: Vec<Vec<Bound<'_, PyAny>>> = Vec::new();
    for (k, v) in columns.iter() {
        let name: String = k
            .extract()
            .map_err(|_| bad(format!("reads: column name {k}: expected a string")))?;
        if !RFID_COLUMNS.contains(&name.as_str()) {
            continue;
        }
        let list: Vec<Bound<'_, PyAny>> = v
            .try_iter()
            .and_then(|it| it.collect::<PyResult<Vec<_>>>())
            .map_err(|_| bad(format!("reads: column `{name}`: expected a sequence")))?;
        names.push(name);
        values.push(list);
    }
    let rows = values.first().map_or(0, Vec::len);
    if let Some((n, v)) = names.iter().zip(&values).find(|(_, v)| v.len() != rows) {
        return Err(bad(format!(
            "reads: column `{n}` has {} rows, column `{}` {rows}",
            v.len(),
            names[0]
        )));
    }
    let mut text = names.join(",");
    text.push('\n');
    for r in 0..rows {
        for (c, v) in values.iter().enumerate() {
            if c > 0 {
                text.push(',');
            }
            cell(&mut text, &v[r])?;
        }
        text.push('\n');
    }
    let reads = parse_rfid_csv(Path::new("reads"), &text).map_err(fusebot_error)?;
    let doc = py.detach(|| localize_all(&reads, &workspace, &LocalizeParams::default()));
    Ok((
        doc.tags.iter().map(Tag::from_record).collect(),
        doc.unlocalized
            .iter()
            .map(|u| (u.epc.0.clone(), u.reason.clone()))
            .collect(),
    ))
}

/// Box sides, metres, checked.
fn box_dims(what: &str, sides: [f64; 3]) -> PyResult<BoxDims> {
    BoxDims::new(sides).ok_or_else(|| {
        bad(format!(
            "{what}: value {sides:?}: box sides must be positive and finite (metres)"
        ))
    })
}

/// The catalog from a `Scan` or `{epc: (a, b, c)}` (box sides, metres).
pub fn catalog_from(c: &Bound<'_, PyAny>) -> PyResult<Catalog> {
    if let Ok(s) = c.cast::<Scan>() {
        return s.get().scan.read_catalog().map_err(fusebot_error);
    }
    let map: std::collections::BTreeMap<String, [f64; 3]> = c.extract().map_err(|_| {
        bad("catalog: expected a Scan or {epc: (a, b, c)} with box sides in metres")
    })?;
    let mut catalog = Catalog::new();
    for (epc, sides) in map {
        let dims = box_dims(&format!("catalog[{epc:?}]"), sides)?;
        catalog.insert(CatalogItem {
            epc: Epc(epc),
            dims,
            name: None,
        });
    }
    Ok(catalog)
}

/// The target from a `Scan` (its `[target]`) or `{"dims_m": (a, b, c), "epc": str | None}`.
pub fn target_from(t: &Bound<'_, PyAny>) -> PyResult<TargetSpec> {
    if let Ok(s) = t.cast::<Scan>() {
        return s.get().target();
    }
    let d = t.cast::<PyDict>().map_err(|_| {
        bad("target: expected a Scan or {\"dims_m\": (a, b, c), \"epc\": str | None}")
    })?;
    let dims: [f64; 3] = d
        .get_item("dims_m")?
        .ok_or_else(|| bad("target: field `dims_m` is missing"))?
        .extract()
        .map_err(|_| bad("target: field `dims_m`: expected three numbers (metres)"))?;
    let epc: Option<String> = match d.get_item("epc")? {
        Some(e) if !e.is_none() => Some(
            e.extract()
                .map_err(|_| bad("target: field `epc`: expected a string"))?,
        ),
        _ => None,
    };
    Ok(TargetSpec {
        dims: box_dims("target.dims_m", dims)?,
        epc: epc.map(Epc),
    })
}

/// A target as a Python dict.
pub fn target_dict<'py>(py: Python<'py>, t: &TargetSpec) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("dims_m", t.dims.sides().to_vec())?;
    d.set_item("epc", t.epc.as_ref().map(|e| e.0.clone()))?;
    Ok(d)
}

/// A catalog as `{epc: (a, b, c)}`.
pub fn catalog_dict<'py>(py: Python<'py>, c: &Catalog) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    for item in c.iter() {
        d.set_item(&item.epc.0, item.dims.sides().to_vec())?;
    }
    Ok(d)
}
