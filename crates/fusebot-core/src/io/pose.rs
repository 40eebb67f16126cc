//! Camera pose files: `T_world_camera` as JSON, either
//! `{"translation": [x, y, z], "rotation_xyzw": [x, y, z, w]}` (metres, unit quaternion) or
//! `{"matrix": [[r00, r01, r02, tx], …, [0, 0, 0, 1]]}` (4×4 row-major; a flat list of 16 also).

use super::error::{ScanError, read_text, write_bytes};
use super::fields::{Doc, as_finite, parse_json};
use crate::geometry::CameraPose;
use nalgebra::{Isometry3, Matrix3, Quaternion, Rotation3, Translation3, UnitQuaternion, Vector3};
use std::path::Path;

/// How far a quaternion's norm, or a matrix's rotation block, may be from a rotation before the
/// file is rejected instead of re-normalized.
const ROTATION_TOLERANCE: f64 = 1e-3;

/// Reads a pose file.
pub fn read_pose(path: &Path) -> Result<CameraPose, ScanError> {
    parse_pose(path, &read_text(path, "camera pose (T_world_camera)")?)
}

/// Parses the text of a pose file; `path` names the file in errors only.
pub fn parse_pose(path: &Path, text: &str) -> Result<CameraPose, ScanError> {
    let value = parse_json(path, text)?;
    pose_from_doc(Doc::new(path, &value))
}

/// Parses a pose document: `translation` + `rotation_xyzw`, or `matrix`, never both.
pub fn pose_from_doc(doc: Doc<'_>) -> Result<CameraPose, ScanError> {
    if doc.get("matrix").is_some() {
        if let Some(other) = ["translation", "rotation_xyzw"]
            .into_iter()
            .find(|k| doc.get(k).is_some())
        {
            return Err(doc.err(
                other,
                doc.require(other)?,
                "a pose has either `matrix` or `translation` + `rotation_xyzw`, not both",
            ));
        }
        return pose_from_matrix(doc);
    }
    if doc.get("translation").is_none() && doc.get("rotation_xyzw").is_none() {
        return Err(doc.err(
            "translation",
            "<missing>",
            "a pose needs `translation` + `rotation_xyzw`, or `matrix`",
        ));
    }
    let t = doc.array::<3>("translation")?;
    let q = doc.array::<4>("rotation_xyzw")?;
    let norm = (q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]).sqrt();
    if (norm - 1.0).abs() > ROTATION_TOLERANCE {
        return Err(doc.err(
            "rotation_xyzw",
            format!("{q:?}"),
            format!("not a unit quaternion (norm {norm:.6})"),
        ));
    }
    let rotation = UnitQuaternion::from_quaternion(Quaternion::new(q[3], q[0], q[1], q[2]));
    Ok(CameraPose::from_parts(Vector3::from(t), rotation))
}

fn pose_from_matrix(doc: Doc<'_>) -> Result<CameraPose, ScanError> {
    let v = doc.require("matrix")?;
    let flat: Vec<&serde_json::Value> = match v.as_array() {
        Some(rows)
            if rows.len() == 4
                && rows
                    .iter()
                    .all(|r| r.as_array().is_some_and(|r| r.len() == 4)) =>
        {
            rows.iter()
                .flat_map(|r| r.as_array().expect("checked").iter())
                .collect()
        }
        Some(flat) if flat.len() == 16 => flat.iter().collect(),
        _ => {
            return Err(doc.err(
                "matrix",
                v,
                "expected a 4×4 row-major matrix (4 rows of 4, or 16 numbers)",
            ));
        }
    };
    let mut m = [0.0f64; 16];
    for (i, e) in flat.iter().enumerate() {
        m[i] = as_finite(e).ok_or_else(|| {
            doc.err(
                &format!("matrix[{}][{}]", i / 4, i % 4),
                e,
                "expected a finite number",
            )
        })?;
    }
    let last = [m[12], m[13], m[14], m[15]];
    if last
        .iter()
        .zip([0.0, 0.0, 0.0, 1.0])
        .any(|(a, b)| (a - b).abs() > 1e-9)
    {
        return Err(doc.err(
            "matrix[3]",
            format!("{last:?}"),
            "the last row must be [0, 0, 0, 1]",
        ));
    }
    let r = Matrix3::new(m[0], m[1], m[2], m[4], m[5], m[6], m[8], m[9], m[10]);
    let off = (r.transpose() * r - Matrix3::identity()).abs().max();
    if off > ROTATION_TOLERANCE || r.determinant() < 0.0 {
        return Err(doc.err(
            "matrix",
            format!(
                "{:?}",
                [m[0], m[1], m[2], m[4], m[5], m[6], m[8], m[9], m[10]]
            ),
            "the upper-left 3×3 block is not a rotation",
        ));
    }
    let rotation = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix(&r));
    Ok(CameraPose::from_isometry(Isometry3::from_parts(
        Translation3::new(m[3], m[7], m[11]),
        rotation,
    )))
}

/// The text of a pose file, `{"translation", "rotation_xyzw"}`, as [`write_pose`] writes it.
pub fn pose_json(pose: &CameraPose) -> String {
    let iso = pose.isometry();
    let t = iso.translation.vector;
    let q = iso.rotation.quaternion().coords; // (i, j, k, w)
    let doc = serde_json::json!({
        "translation": [t.x, t.y, t.z],
        "rotation_xyzw": [q.x, q.y, q.z, q.w],
    });
    serde_json::to_string_pretty(&doc).expect("json")
}

/// Writes a pose as `{"translation", "rotation_xyzw"}`.
pub fn write_pose(path: &Path, pose: &CameraPose) -> Result<(), ScanError> {
    write_bytes(path, pose_json(pose).as_bytes())
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    fn parse(v: serde_json::Value) -> Result<CameraPose, ScanError> {
        pose_from_doc(Doc::new(Path::new("frames/000.pose.json"), &v))
    }

    #[test]
    fn quaternion_and_matrix_agree() {
        let a =
            parse(json!({"translation": [0.1, 0.2, 0.6], "rotation_xyzw": [1.0, 0.0, 0.0, 0.0]}))
                .unwrap();
        let b = parse(
            json!({"matrix": [[1, 0, 0, 0.1], [0, -1, 0, 0.2], [0, 0, -1, 0.6], [0, 0, 0, 1]]}),
        )
        .unwrap();
        let p = nalgebra::Point3::new(0.3, -0.2, 0.5);
        assert!((a.camera_to_world(&p) - b.camera_to_world(&p)).norm() < 1e-12);
    }

    #[test]
    fn nan_is_named() {
        let v = parse_json(
            Path::new("p.json"),
            r#"{"translation": [NaN, 0, 0], "rotation_xyzw": [0, 0, 0, 1]}"#,
        )
        .unwrap();
        let err = pose_from_doc(Doc::new(Path::new("p.json"), &v))
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("translation[0]") && err.contains("NaN") && err.contains("p.json"),
            "{err}"
        );
    }

    #[test]
    fn a_pose_with_both_matrix_and_translation_is_an_error() {
        let e = parse(json!({
            "matrix": [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]],
            "translation": [0.5, 0, 0], "rotation_xyzw": [0, 0, 0, 1]}))
        .unwrap_err()
        .to_string();
        assert!(
            e.contains("000.pose.json") && e.contains("translation") && e.contains("not both"),
            "{e}"
        );
        let e = parse(json!({
            "matrix": [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]],
            "rotation_xyzw": [0, 0, 0, 1]}))
        .unwrap_err()
        .to_string();
        assert!(e.contains("rotation_xyzw"), "{e}");
    }

    #[test]
    fn bad_rotations_are_rejected() {
        assert!(parse(json!({"translation": [0, 0, 0], "rotation_xyzw": [0, 0, 0, 2]})).is_err());
        assert!(
            parse(json!({"matrix": [[2, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]}))
                .is_err()
        );
        assert!(parse(json!({"matrix": [1, 2, 3]})).is_err());
        assert!(parse(json!({})).is_err());
    }
}
