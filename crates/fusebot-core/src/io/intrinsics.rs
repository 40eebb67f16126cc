//! Camera intrinsics files in RealSense's `rs2_intrinsics` naming:
//! `{"width", "height", "fx", "fy", "ppx", "ppy", "model"?, "coeffs"?}` (pixels).

use super::error::{ScanError, read_text, write_bytes};
use super::fields::{Doc, parse_json};
use crate::geometry::Intrinsics;
use std::path::Path;

/// Reads `intrinsics.json`.
pub fn read_intrinsics(path: &Path) -> Result<Intrinsics, ScanError> {
    parse_intrinsics(
        path,
        &read_text(path, "camera intrinsics (rs2_intrinsics JSON)")?,
    )
}

/// Parses the text of an `intrinsics.json`; `path` names the file in errors only.
pub fn parse_intrinsics(path: &Path, text: &str) -> Result<Intrinsics, ScanError> {
    let value = parse_json(path, text)?;
    let doc = Doc::new(path, &value);
    let width = doc.usize("width")?;
    let height = doc.usize("height")?;
    if width == 0 || height == 0 {
        return Err(doc.err(
            if width == 0 { "width" } else { "height" },
            0,
            "must be at least 1 pixel",
        ));
    }
    // Every image of the scan is checked against this size before it is decoded, so the size
    // itself must be one the readers would accept.
    super::png_image::check_image_limits(path, width, height)?;
    let fx = doc.f64("fx")?;
    let fy = doc.f64("fy")?;
    for (name, f) in [("fx", fx), ("fy", fy)] {
        if !(f > 0.0 && f.is_finite()) {
            return Err(doc.err(name, f, "focal length must be positive and finite"));
        }
    }
    let ppx = doc.f64("ppx")?;
    let ppy = doc.f64("ppy")?;
    for (name, c) in [("ppx", ppx), ("ppy", ppy)] {
        if !c.is_finite() {
            return Err(doc.err(name, c, "principal point must be finite"));
        }
    }
    let model = doc.str_opt("model")?.unwrap_or("none").to_owned();
    let coeffs = if doc.get("coeffs").is_some() {
        doc.array::<5>("coeffs")?
    } else {
        [0.0; 5]
    };
    Ok(Intrinsics {
        width,
        height,
        fx,
        fy,
        ppx,
        ppy,
        model,
        coeffs,
    })
}

/// The text of `intrinsics.json`.
pub fn intrinsics_json(k: &Intrinsics) -> String {
    let doc = serde_json::json!({
        "width": k.width, "height": k.height, "fx": k.fx, "fy": k.fy, "ppx": k.ppx, "ppy": k.ppy,
        "model": k.model, "coeffs": k.coeffs,
    });
    serde_json::to_string_pretty(&doc).expect("json")
}

/// Writes `intrinsics.json`.
pub fn write_intrinsics(path: &Path, k: &Intrinsics) -> Result<(), ScanError> {
    write_bytes(path, intrinsics_json(k).as_bytes())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn intrinsics_beyond_the_image_limits_are_refused() {
        let dir = std::env::temp_dir().join(format!("fusebot-intr-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("intrinsics.json");
        std::fs::write(
            &p,
            r#"{"width": 100000, "height": 480, "fx": 600, "fy": 600, "ppx": 320, "ppy": 240}"#,
        )
        .unwrap();
        let e = read_intrinsics(&p).unwrap_err().to_string();
        assert!(
            e.contains("intrinsics.json") && e.contains("`width`") && e.contains("100000"),
            "{e}"
        );
        std::fs::remove_dir_all(dir).ok();
    }
}
