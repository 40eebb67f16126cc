//! The `[vision]` table of `scan.toml`: perception settings ([`VisionSettings`]) read over
//! defaults or a run configuration's; every key is optional.
//!
//! ```toml
//! [vision]
//! target_hue = [[0, 10], [170, 180]]  # inclusive OpenCV hue ranges (0–180, units of 2°)
//! target_min_saturation = 120         # 0–255
//! target_min_value = 70               # 0–255
//! target_min_area = 50                # pixels: "in sight" at or above this
//! segment_min_height = 0.008          # metres above the table
//! segment_depth_jump = 0.01           # metres
//! segment_depth_jump_ratio = 0.015    # fraction of the depth
//! segment_crease_angle_deg = 40       # degrees
//! segment_wall_angle_deg = 60         # degrees: steeper surfaces are item sides
//! segment_min_area_m2 = 1.2e-4        # square metres (pixel footprints at their depth)
//! ```

use crate::io::Scan;
use crate::io::ScanError;
use crate::io::fields::Doc;
use crate::vision::VisionSettings;
use std::path::Path;

impl VisionSettings {
    /// The settings of a scan (defaults when `scan.toml` has no `[vision]` table).
    pub fn from_scan(scan: &Scan) -> Result<Self, ScanError> {
        Self::from_scan_over(scan, Self::default())
    }

    /// `base` (e.g. a run configuration's) with the keys of the scan's `[vision]` table over
    /// it.
    pub fn from_scan_over(scan: &Scan, base: Self) -> Result<Self, ScanError> {
        Self::from_document_over(&scan.root.join("scan.toml"), &scan.config.raw, base)
    }

    /// The settings in a parsed `scan.toml` document; `path` names the file in errors.
    pub fn from_document(path: &Path, document: &serde_json::Value) -> Result<Self, ScanError> {
        Self::from_document_over(path, document, Self::default())
    }

    /// `base` with the keys of a parsed `scan.toml` document's `[vision]` table over it.
    pub fn from_document_over(
        path: &Path,
        document: &serde_json::Value,
        base: Self,
    ) -> Result<Self, ScanError> {
        let mut s = base;
        let doc = Doc::new(path, document);
        let Some(v) = doc.table("vision")? else {
            return Ok(s);
        };
        if let Some(ranges) = v.get("target_hue") {
            let bad = || {
                v.err(
                    "target_hue",
                    ranges.to_string(),
                    "expected an array of [low, high] hue ranges within 0–180",
                )
            };
            let list = ranges.as_array().ok_or_else(bad)?;
            s.target.hue_ranges = list
                .iter()
                .map(|r| {
                    let pair = r.as_array().filter(|p| p.len() == 2).ok_or_else(bad)?;
                    let lo = pair[0].as_f64().ok_or_else(bad)?;
                    let hi = pair[1].as_f64().ok_or_else(bad)?;
                    if !(0.0..=180.0).contains(&lo) || !(lo..=180.0).contains(&hi) {
                        return Err(bad());
                    }
                    Ok([lo as f32, hi as f32])
                })
                .collect::<Result<_, _>>()?;
        }
        let in_255 = |key: &str, default: f32| -> Result<f32, ScanError> {
            let x = v.f64_or(key, default as f64)?;
            if (0.0..=255.0).contains(&x) {
                Ok(x as f32)
            } else {
                Err(v.err(key, x, "must lie within 0–255"))
            }
        };
        s.target.min_saturation = in_255("target_min_saturation", s.target.min_saturation)?;
        s.target.min_value = in_255("target_min_value", s.target.min_value)?;
        let count = |key: &str, default: usize| -> Result<usize, ScanError> {
            if v.get(key).is_some() {
                v.usize(key)
            } else {
                Ok(default)
            }
        };
        s.target.min_area = count("target_min_area", s.target.min_area)?;
        let p = &mut s.segment;
        p.min_height = v.positive_or("segment_min_height", p.min_height)?;
        p.depth_jump = v.positive_or("segment_depth_jump", p.depth_jump)?;
        p.depth_jump_ratio = v.f64_or("segment_depth_jump_ratio", p.depth_jump_ratio)?;
        if p.depth_jump_ratio < 0.0 {
            return Err(v.err(
                "segment_depth_jump_ratio",
                p.depth_jump_ratio,
                "must not be negative",
            ));
        }
        let crease = v.positive_or("segment_crease_angle_deg", p.crease_angle.to_degrees())?;
        if crease > 180.0 {
            return Err(v.err(
                "segment_crease_angle_deg",
                crease,
                "must be at most 180 degrees",
            ));
        }
        p.crease_angle = crease.to_radians();
        let wall = v.positive_or("segment_wall_angle_deg", p.wall_angle.to_degrees())?;
        if wall > 90.0 {
            return Err(v.err("segment_wall_angle_deg", wall, "must be at most 90 degrees"));
        }
        p.wall_angle = wall.to_radians();
        if let Some(old) = v.get("segment_min_area") {
            return Err(v.err(
                "segment_min_area",
                old.to_string(),
                "areas are metric now: use segment_min_area_m2 (square metres; default 1.2e-4, \
                 100 pixels at 0.67 m from a D415)",
            ));
        }
        p.min_area_m2 = v.positive_or("segment_min_area_m2", p.min_area_m2)?;
        Ok(s)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(text: &str) -> Result<VisionSettings, ScanError> {
        let path = Path::new("scan.toml");
        let value = crate::io::fields::parse_toml(path, text).unwrap();
        VisionSettings::from_document(path, &value)
    }

    #[test]
    fn absent_table_gives_the_defaults() {
        assert_eq!(
            parse("[camera]\ndepth_scale = 0.001\n").unwrap(),
            VisionSettings::default()
        );
    }

    #[test]
    fn settings_are_read_and_bad_values_named() {
        let s = parse(
            "[vision]\ntarget_hue = [[100, 130]]\ntarget_min_saturation = 90\ntarget_min_area = 7\nsegment_min_area_m2 = 4e-5\nsegment_crease_angle_deg = 30\n",
        )
        .unwrap();
        assert_eq!(s.target.hue_ranges, vec![[100.0, 130.0]]);
        assert_eq!((s.target.min_saturation, s.target.min_value), (90.0, 70.0));
        assert_eq!((s.target.min_area, s.segment.min_area_m2), (7, 4e-5));
        assert!((s.segment.crease_angle - 30f64.to_radians()).abs() < 1e-12);
        let err = parse("[vision]\ntarget_hue = [[10, 5]]\n")
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("vision.target_hue") && err.contains("scan.toml"),
            "{err}"
        );
        let err = parse("[vision]\nsegment_min_area = 100\n")
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("vision.segment_min_area") && err.contains("segment_min_area_m2"),
            "{err}"
        );
        let err = parse("[vision]\ntarget_min_value = 300\n")
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("vision.target_min_value") && err.contains("300"),
            "{err}"
        );
    }
}
