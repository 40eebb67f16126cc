//! `scan.toml`: the workspace, the camera's depth units and range, and the target.
//!
//! ```toml
//! [workspace]
//! min = [-0.5, -0.5, 0.0]    # world frame, metres
//! max = [0.5, 0.5, 0.5]
//! resolution = 0.025         # voxel edge, metres (default 0.025)
//!
//! [camera]
//! depth_scale = 0.001        # metres per unit of a 16-bit depth PNG (default 0.001)
//! max_range = 2.0            # metres; readings beyond mark free space only (default 2.0)
//!
//! [target]
//! dims_m = [0.10, 0.06, 0.04]  # bounding-box sides, metres
//! epc = "E200..."              # optional: the target is tagged
//! ```

use super::error::{ScanError, read_text, write_bytes};
use super::fields::{Doc, parse_toml, toml_float, toml_floats, toml_string};
use crate::catalog::{BoxDims, Epc};
use crate::grid::{GridError, GridSpec};
use std::path::Path;

/// Default voxel edge (the paper's), metres.
pub const DEFAULT_RESOLUTION: f64 = 0.025;
/// Default depth units: millimetres (RealSense D4xx).
pub const DEFAULT_DEPTH_SCALE: f64 = 0.001;
/// Default maximum sensor range, metres.
pub const DEFAULT_MAX_RANGE: f64 = 2.0;

/// What the robot is looking for.
#[derive(Debug, Clone, PartialEq)]
pub struct TargetSpec {
    /// The target's bounding box.
    pub dims: BoxDims,
    /// The target's own tag, when it is tagged.
    pub epc: Option<Epc>,
}

/// The contents of `scan.toml`.
#[derive(Debug, Clone, PartialEq)]
pub struct ScanConfig {
    /// The voxel grid over the workspace.
    pub workspace: GridSpec,
    /// Metres per unit of a 16-bit depth PNG.
    pub depth_scale: f64,
    /// Maximum usable depth reading, metres.
    pub max_range: f64,
    /// The target, when the file names one.
    pub target: Option<TargetSpec>,
    /// The whole document, for sections read by other modules (e.g. vision settings).
    pub raw: serde_json::Value,
}

/// Reads `scan.toml`.
pub fn read_scan_config(path: &Path) -> Result<ScanConfig, ScanError> {
    parse_scan_config(path, &read_text(path, "scan description (scan.toml)")?)
}

/// Parses the text of a `scan.toml`; `path` names the file in errors only.
pub fn parse_scan_config(path: &Path, text: &str) -> Result<ScanConfig, ScanError> {
    let value = parse_toml(path, text)?;
    let doc = Doc::new(path, &value);
    let ws = doc.table("workspace")?.ok_or_else(|| {
        doc.err(
            "workspace",
            "<missing>",
            "a [workspace] table with min and max is required",
        )
    })?;
    let min = ws.array::<3>("min")?;
    let max = ws.array::<3>("max")?;
    let resolution = ws.f64_or("resolution", DEFAULT_RESOLUTION)?;
    let workspace = GridSpec::from_bounds(min, max, resolution).map_err(|e| match e {
        GridError::Resolution(r) => ws.err("resolution", r, "must be a positive number of metres"),
        GridError::Empty { axis, min: lo, max: hi } => {
            ws.err("min", format!("{min:?}"), format!("min must be below max on every axis; axis {axis} has min {lo} >= max {hi} (max = {max:?})"))
        }
        other => ws.err("resolution", resolution, other.to_string()),
    })?;
    let (depth_scale, max_range) = match doc.table("camera")? {
        Some(cam) => (
            cam.positive_or("depth_scale", DEFAULT_DEPTH_SCALE)?,
            cam.positive_or("max_range", DEFAULT_MAX_RANGE)?,
        ),
        None => (DEFAULT_DEPTH_SCALE, DEFAULT_MAX_RANGE),
    };
    let target = match doc.table("target")? {
        None => None,
        Some(t) => {
            let dims = t.box_dims("dims_m")?;
            let epc = t
                .str_opt("epc")?
                .filter(|s| !s.is_empty())
                .map(|s| Epc(s.to_owned()));
            Some(TargetSpec { dims, epc })
        }
    };
    Ok(ScanConfig {
        workspace,
        depth_scale,
        max_range,
        target,
        raw: value,
    })
}

/// The TOML text of a scan description (only the fields this module knows). It reads back as
/// the same description: `min`, `resolution` and every other number are written exactly.
pub fn scan_config_toml(c: &ScanConfig) -> String {
    let ws = &c.workspace;
    let mut s = format!(
        "[workspace]\nmin = {}\nmax = {}\nresolution = {}\n\n[camera]\ndepth_scale = {}\nmax_range = {}\n",
        toml_floats(ws.min()),
        toml_floats(written_max(ws)),
        toml_float(ws.resolution()),
        toml_float(c.depth_scale),
        toml_float(c.max_range)
    );
    if let Some(t) = &c.target {
        s.push_str(&format!(
            "\n[target]\ndims_m = {}\n",
            toml_floats(t.dims.sides())
        ));
        if let Some(e) = &t.epc {
            s.push_str(&format!("epc = {}\n", toml_string(&e.0)));
        }
    }
    s
}

/// The `max` to write for a workspace grid: the first of `min + n·res` to the nanometre (it
/// carries float noise, 0.30000000000000004), `min + n·res` itself, and the middle of the
/// last voxel that reads back as the same grid. The last always does unless `min` dwarfs the
/// grid so much that float rounding moves it by half a voxel.
fn written_max(ws: &GridSpec) -> [f64; 3] {
    let max = ws.max();
    let nm = max.map(|x| (x * 1e9).round() / 1e9);
    let (min, res) = (ws.min(), ws.resolution());
    let mid = std::array::from_fn(|a| min[a] + (ws.shape()[a] as f64 - 0.5) * res);
    [nm, max, mid]
        .into_iter()
        .find(|m| GridSpec::from_bounds(min, *m, res).is_ok_and(|g| g == *ws))
        .unwrap_or(max)
}

/// Writes `scan.toml`.
pub fn write_scan_config(path: &Path, c: &ScanConfig) -> Result<(), ScanError> {
    write_bytes(path, scan_config_toml(c).as_bytes())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(text: &str) -> Result<ScanConfig, ScanError> {
        static N: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
        let n = N.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        let dir = std::env::temp_dir().join(format!("fusebot-cfg-{}-{n}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("scan.toml");
        std::fs::write(&p, text).unwrap();
        let r = read_scan_config(&p);
        std::fs::remove_dir_all(&dir).ok();
        r
    }

    #[test]
    fn defaults_apply() {
        let c = parse("[workspace]\nmin = [0, 0, 0]\nmax = [1, 1, 0.5]\n").unwrap();
        assert_eq!(c.workspace.shape(), [40, 40, 20]);
        assert_eq!((c.depth_scale, c.max_range), (0.001, 2.0));
        assert!(c.target.is_none());
    }

    #[test]
    fn empty_workspace_and_zero_resolution_are_named() {
        let e = parse("[workspace]\nmin = [0, 0, 1]\nmax = [1, 1, 0.5]\n")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("workspace.min") && e.contains("scan.toml"),
            "{e}"
        );
        let e = parse("[workspace]\nmin = [0, 0, 0]\nmax = [1, 1, 0.5]\nresolution = 0\n")
            .unwrap_err()
            .to_string();
        assert!(e.contains("workspace.resolution"), "{e}");
        let e = parse("[workspace]\nmin = [0, 0, nan]\nmax = [1, 1, 0.5]\n")
            .unwrap_err()
            .to_string();
        assert!(e.contains("workspace.min[2]"), "{e}");
    }

    #[test]
    fn absurd_target_dims_are_refused_at_parse_time() {
        for side in ["1e6", "1e308"] {
            let e = parse(&format!(
                "[workspace]\nmin = [0, 0, 0]\nmax = [1, 1, 0.5]\n[target]\ndims_m = [0.1, {side}, {side}]\n"
            ))
            .unwrap_err()
            .to_string();
            assert!(
                e.contains("scan.toml") && e.contains("target.dims_m[1]") && e.contains("at most"),
                "{e}"
            );
        }
        let e = parse(
            "[workspace]\nmin = [0, 0, 0]\nmax = [1, 1, 0.5]\n[target]\ndims_m = [0.1, 0, 0.1]\n",
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("target.dims_m") && e.contains("positive"), "{e}");
    }

    #[test]
    fn a_written_scan_toml_keeps_every_digit_and_escapes_the_epc() {
        // Was: min printed to the nanometre, 1e300 printed as an integer TOML cannot hold and
        // the EPC in Rust's escapes (`"\u{1}"`), which TOML refuses.
        let c = parse("[workspace]\nmin = [-0.1234567891234, 0, 0]\nmax = [0.3, 0.2, 0.1]\nresolution = 1e-2\n[camera]\ndepth_scale = 1e300\n[target]\ndims_m = [0.1, 0.05, 0.04]\nepc = \"E\\u0001\\\"x\"\n").unwrap();
        let text = scan_config_toml(&c);
        let back = parse(&text).unwrap_or_else(|e| panic!("{e}\n{text}"));
        assert_eq!(back.workspace, c.workspace, "{text}");
        assert_eq!(back.depth_scale, 1e300);
        assert_eq!(back.target, c.target);
        assert_eq!(back.target.unwrap().epc.unwrap().0, "E\u{1}\"x");
    }

    #[test]
    fn a_workspace_whose_max_to_the_nanometre_would_add_a_voxel_reads_back() {
        // At 0.1 mm voxels, half a nanometre of rounding is 5e-6 voxel: enough to add one.
        let spec = GridSpec::new([0.000_000_000_6, 0.0, 0.0], 1e-4, [3, 2, 2]).unwrap();
        let c = ScanConfig {
            workspace: spec,
            depth_scale: DEFAULT_DEPTH_SCALE,
            max_range: DEFAULT_MAX_RANGE,
            target: None,
            raw: serde_json::Value::Null,
        };
        assert_eq!(parse(&scan_config_toml(&c)).unwrap().workspace, spec);
    }

    #[test]
    fn round_trips() {
        let c = parse("[workspace]\nmin = [-0.5, -0.5, 0]\nmax = [0.5, 0.5, 0.3]\nresolution = 0.02\n[target]\ndims_m = [0.1, 0.05, 0.04]\nepc = \"E9\"\n").unwrap();
        let back = parse(&scan_config_toml(&c)).unwrap();
        assert_eq!(back.workspace, c.workspace);
        assert_eq!(back.target, c.target);
    }
}
