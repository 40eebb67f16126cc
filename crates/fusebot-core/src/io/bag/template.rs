//! The `scan.toml` template of an import: what a bag cannot tell (the workspace box, the
//! target, the sensor's usable range) comes from a `scan.toml` the user writes, checked as
//! every `scan.toml` is. The imported scan's `scan.toml` is that file with `[camera]
//! depth_scale` set to the importer's millimetres; its other tables (`[vision]`, …) and
//! top-level keys are copied as they are.

use super::images::IMPORTED_DEPTH_SCALE;
use crate::io::ScanError;
use crate::io::scan_config::{ScanConfig, parse_scan_config, read_scan_config, scan_config_toml};
use std::path::{Path, PathBuf};

/// The tables of `scan.toml` the importer writes itself (from [`ScanConfig`]).
const OWN_TABLES: [&str; 3] = ["workspace", "camera", "target"];

/// The sides (x, y, z) of the workspace an import without a template writes, metres: a table
/// area a wrist camera's scan covers, and the height of a pile on it.
pub const DEFAULT_WORKSPACE_SIZE_M: [f64; 3] = [0.8, 0.6, 0.3];

/// A checked `scan.toml` template.
#[derive(Debug, Clone)]
pub struct ScanTemplate {
    /// The file it was read from (named in errors).
    pub path: PathBuf,
    /// Its contents.
    pub config: ScanConfig,
}

impl ScanTemplate {
    /// Reads and checks a template (a `scan.toml`: `[workspace]` is required).
    pub fn read(path: &Path) -> Result<Self, ScanError> {
        Ok(Self {
            path: path.to_owned(),
            config: read_scan_config(path)?,
        })
    }

    /// A template from a `scan.toml`'s text; `path` names it in errors only.
    pub fn parse(path: &Path, text: &str) -> Result<Self, ScanError> {
        Ok(Self {
            path: path.to_owned(),
            config: parse_scan_config(path, text)?,
        })
    }

    /// The template of an import given none: a workspace of [`DEFAULT_WORKSPACE_SIZE_M`]
    /// (x, y, z) centred in x and y on `centre_xy` (world frame, metres; the importer passes the
    /// cameras' mean position) from the table top z = 0 up, at the default resolution, the
    /// default range and no target. Its `path` names it in messages as `(default workspace)`.
    /// Fails (naming the box) only when the box is not a valid workspace, e.g. for cameras
    /// beyond the range of a double.
    pub fn default_around(centre_xy: [f64; 2]) -> Result<Self, ScanError> {
        let [sx, sy, sz] = DEFAULT_WORKSPACE_SIZE_M;
        let [cx, cy] = centre_xy;
        let text = format!(
            "[workspace]\nmin = [{:?}, {:?}, 0.0]\nmax = [{:?}, {:?}, {sz:?}]\n",
            cx - sx / 2.0,
            cy - sy / 2.0,
            cx + sx / 2.0,
            cy + sy / 2.0,
        );
        Self::parse(Path::new("(default workspace)"), &text)
    }

    /// The template's `camera.depth_scale` when it sets one that the importer replaces.
    pub fn replaced_depth_scale(&self) -> Option<f64> {
        let given = self.config.raw.get("camera")?.get("depth_scale")?;
        (given.as_f64() != Some(IMPORTED_DEPTH_SCALE)).then_some(self.config.depth_scale)
    }

    /// The imported scan's configuration: the template's, in millimetres.
    pub fn imported_config(&self) -> ScanConfig {
        let mut config = self.config.clone();
        config.depth_scale = IMPORTED_DEPTH_SCALE;
        config
    }

    /// The text of the imported scan's `scan.toml` (see the module documentation). It reads
    /// back as [`ScanTemplate::imported_config`].
    pub fn imported_scan_toml(&self) -> Result<String, ScanError> {
        let (mut keys, mut tables) = (toml::Table::new(), toml::Table::new());
        if let Some(doc) = self.config.raw.as_object() {
            for (k, v) in doc
                .iter()
                .filter(|(k, _)| !OWN_TABLES.contains(&k.as_str()))
            {
                let v = toml::Value::try_from(v).map_err(|e| {
                    ScanError::field(&self.path, k, v, format!("cannot copy it: {e}"))
                })?;
                if v.is_table() {
                    tables.insert(k.clone(), v);
                } else {
                    keys.insert(k.clone(), v);
                }
            }
        }
        let toml = |t: &toml::Table| {
            toml::to_string(t)
                .map_err(|e| ScanError::syntax(&self.path, format!("cannot copy: {e}")))
        };
        let mut text = toml(&keys)?;
        if !text.is_empty() {
            text.push('\n');
        }
        text.push_str(&scan_config_toml(&self.imported_config()));
        if !tables.is_empty() {
            text.push('\n');
            text.push_str(&toml(&tables)?);
        }
        Ok(text)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_template_is_copied_with_millimetre_depth_and_its_other_tables() {
        let text = "name = \"bench 3\"\n[workspace]\nmin = [-0.4, -0.3, 0.0]\nmax = [0.4, 0.3, 0.3]\nresolution = 0.02\n[camera]\ndepth_scale = 0.0001\nmax_range = 1.5\n[target]\ndims_m = [0.1, 0.06, 0.05]\nepc = \"E2\"\n[vision]\nmin_area_px = 40\n[vision.colour]\nhue = 0.5\n";
        let t = ScanTemplate::parse(Path::new("tpl.toml"), text).unwrap();
        assert_eq!(t.replaced_depth_scale(), Some(0.0001));
        let out = t.imported_scan_toml().unwrap();
        let back = parse_scan_config(Path::new("scan.toml"), &out).unwrap();
        assert_eq!(back.depth_scale, IMPORTED_DEPTH_SCALE);
        assert_eq!(back.max_range, 1.5);
        assert_eq!(back.workspace, t.config.workspace);
        assert_eq!(back.target, t.config.target);
        assert_eq!(back.raw["vision"]["min_area_px"], 40);
        assert_eq!(back.raw["vision"]["colour"]["hue"], 0.5);
        assert_eq!(back.raw["name"], "bench 3");
        let plain = ScanTemplate::parse(
            Path::new("tpl.toml"),
            "[workspace]\nmin = [0, 0, 0]\nmax = [1, 1, 1]\n",
        )
        .unwrap();
        assert_eq!(plain.replaced_depth_scale(), None);
    }

    #[test]
    fn the_default_template_is_a_box_around_the_cameras_without_a_target() {
        let t = ScanTemplate::default_around([0.5, -0.1]).unwrap();
        assert!(ScanTemplate::default_around([f64::MAX, 0.0]).is_err());
        let back =
            parse_scan_config(Path::new("scan.toml"), &t.imported_scan_toml().unwrap()).unwrap();
        let (lo, hi) = (back.workspace.min(), back.workspace.max());
        assert!(
            (lo[0] - 0.1).abs() < 1e-9 && (lo[1] + 0.4).abs() < 1e-9,
            "{lo:?}"
        );
        assert!(
            (hi[0] - 0.9).abs() < 1e-9 && (hi[2] - 0.3).abs() < 1e-9,
            "{hi:?}"
        );
        assert_eq!(lo[2], 0.0);
        assert_eq!(back.target, None);
        assert_eq!(t.replaced_depth_scale(), None);
    }

    #[test]
    fn a_template_without_a_workspace_is_refused_by_name() {
        let e = ScanTemplate::parse(
            Path::new("tpl.toml"),
            "[target]\ndims_m = [0.1, 0.1, 0.1]\n",
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("tpl.toml") && e.contains("workspace"), "{e}");
    }
}
