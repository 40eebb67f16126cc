//! The JSON Schemas a recording stores with its channels (MCAP schema encoding `jsonschema`),
//! one per Foxglove schema name. Foxglove recognizes a channel by its schema's name; the
//! documents here describe the fields of [`super::messages`] as written (every field
//! required), so a reader can check a message against its channel's schema.

use serde_json::{Map, Value, json};

/// The Foxglove schemas a recording writes, by name.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Schema {
    /// `foxglove.RawImage`.
    RawImage,
    /// `foxglove.CameraCalibration`.
    CameraCalibration,
    /// `foxglove.PointCloud`.
    PointCloud,
    /// `foxglove.SceneUpdate`.
    SceneUpdate,
    /// `foxglove.FrameTransform`.
    FrameTransform,
    /// `foxglove.Log`.
    Log,
}

impl Schema {
    /// Every schema.
    pub const ALL: [Schema; 6] = [
        Schema::RawImage,
        Schema::CameraCalibration,
        Schema::PointCloud,
        Schema::SceneUpdate,
        Schema::FrameTransform,
        Schema::Log,
    ];

    /// The name Foxglove recognizes (`foxglove.RawImage`, …).
    pub fn name(self) -> &'static str {
        match self {
            Self::RawImage => "foxglove.RawImage",
            Self::CameraCalibration => "foxglove.CameraCalibration",
            Self::PointCloud => "foxglove.PointCloud",
            Self::SceneUpdate => "foxglove.SceneUpdate",
            Self::FrameTransform => "foxglove.FrameTransform",
            Self::Log => "foxglove.Log",
        }
    }

    /// The JSON Schema document.
    pub fn document(self) -> Value {
        match self {
            Self::RawImage => object(
                "foxglove.RawImage",
                [
                    ("timestamp", time()),
                    ("frame_id", string()),
                    ("width", uint()),
                    ("height", uint()),
                    ("encoding", string()),
                    ("step", uint()),
                    ("data", bytes()),
                ],
            ),
            Self::CameraCalibration => object(
                "foxglove.CameraCalibration",
                [
                    ("timestamp", time()),
                    ("frame_id", string()),
                    ("width", uint()),
                    ("height", uint()),
                    ("distortion_model", string()),
                    ("D", array(number())),
                    ("K", fixed_array(number(), 9)),
                    ("R", fixed_array(number(), 9)),
                    ("P", fixed_array(number(), 12)),
                ],
            ),
            Self::PointCloud => object(
                "foxglove.PointCloud",
                [
                    ("timestamp", time()),
                    ("frame_id", string()),
                    ("pose", pose()),
                    ("point_stride", uint()),
                    (
                        "fields",
                        array(object(
                            "foxglove.PackedElementField",
                            [("name", string()), ("offset", uint()), ("type", uint())],
                        )),
                    ),
                    ("data", bytes()),
                ],
            ),
            Self::SceneUpdate => object(
                "foxglove.SceneUpdate",
                [
                    (
                        "deletions",
                        array(object(
                            "foxglove.SceneEntityDeletion",
                            [("timestamp", time()), ("type", uint()), ("id", string())],
                        )),
                    ),
                    ("entities", array(scene_entity())),
                ],
            ),
            Self::FrameTransform => object(
                "foxglove.FrameTransform",
                [
                    ("timestamp", time()),
                    ("parent_frame_id", string()),
                    ("child_frame_id", string()),
                    ("translation", vector3()),
                    ("rotation", quaternion()),
                ],
            ),
            Self::Log => object(
                "foxglove.Log",
                [
                    ("timestamp", time()),
                    ("level", uint()),
                    ("message", string()),
                    ("name", string()),
                    ("file", string()),
                    ("line", uint()),
                ],
            ),
        }
    }

    /// The document as the bytes stored in the MCAP schema record.
    pub fn bytes(self) -> Vec<u8> {
        serde_json::to_vec(&self.document()).expect("a schema always serializes")
    }
}

/// An object with `properties`, all of them required.
fn object<const N: usize>(title: &str, properties: [(&str, Value); N]) -> Value {
    let required: Vec<&str> = properties.iter().map(|(k, _)| *k).collect();
    let props: Map<String, Value> = properties
        .into_iter()
        .map(|(k, v)| (k.to_owned(), v))
        .collect();
    json!({"title": title, "type": "object", "properties": props, "required": required})
}

fn string() -> Value {
    json!({"type": "string"})
}

fn number() -> Value {
    json!({"type": "number"})
}

fn boolean() -> Value {
    json!({"type": "boolean"})
}

fn uint() -> Value {
    json!({"type": "integer", "minimum": 0})
}

fn bytes() -> Value {
    json!({"type": "string", "contentEncoding": "base64"})
}

fn array(items: Value) -> Value {
    json!({"type": "array", "items": items})
}

fn fixed_array(items: Value, n: usize) -> Value {
    json!({"type": "array", "items": items, "minItems": n, "maxItems": n})
}

fn time() -> Value {
    object(
        "time",
        [
            ("sec", uint()),
            (
                "nsec",
                json!({"type": "integer", "minimum": 0, "maximum": 999_999_999}),
            ),
        ],
    )
}

fn duration() -> Value {
    object(
        "duration",
        [
            ("sec", json!({"type": "integer"})),
            (
                "nsec",
                json!({"type": "integer", "minimum": 0, "maximum": 999_999_999}),
            ),
        ],
    )
}

fn vector3() -> Value {
    object(
        "foxglove.Vector3",
        [("x", number()), ("y", number()), ("z", number())],
    )
}

fn quaternion() -> Value {
    object(
        "foxglove.Quaternion",
        [
            ("x", number()),
            ("y", number()),
            ("z", number()),
            ("w", number()),
        ],
    )
}

fn pose() -> Value {
    object(
        "foxglove.Pose",
        [("position", vector3()), ("orientation", quaternion())],
    )
}

fn color() -> Value {
    object(
        "foxglove.Color",
        [
            ("r", number()),
            ("g", number()),
            ("b", number()),
            ("a", number()),
        ],
    )
}

/// A primitive of a pose, a `size` vector and a colour (cubes, spheres).
fn sized(title: &str) -> Value {
    object(
        title,
        [("pose", pose()), ("size", vector3()), ("color", color())],
    )
}

fn scene_entity() -> Value {
    // Lists a recording leaves empty: any item is accepted.
    let unused = || array(json!({"type": "object"}));
    object(
        "foxglove.SceneEntity",
        [
            ("timestamp", time()),
            ("frame_id", string()),
            ("id", string()),
            ("lifetime", duration()),
            ("frame_locked", boolean()),
            (
                "metadata",
                array(object(
                    "foxglove.KeyValuePair",
                    [("key", string()), ("value", string())],
                )),
            ),
            ("arrows", unused()),
            ("cubes", array(sized("foxglove.CubePrimitive"))),
            ("spheres", array(sized("foxglove.SpherePrimitive"))),
            ("cylinders", unused()),
            (
                "lines",
                array(object(
                    "foxglove.LinePrimitive",
                    [
                        ("type", uint()),
                        ("pose", pose()),
                        ("thickness", number()),
                        ("scale_invariant", boolean()),
                        ("points", array(vector3())),
                        ("color", color()),
                        ("colors", array(color())),
                        ("indices", array(uint())),
                    ],
                )),
            ),
            ("triangles", unused()),
            (
                "texts",
                array(object(
                    "foxglove.TextPrimitive",
                    [
                        ("pose", pose()),
                        ("billboard", boolean()),
                        ("font_size", number()),
                        ("scale_invariant", boolean()),
                        ("color", color()),
                        ("text", string()),
                    ],
                )),
            ),
            ("models", unused()),
        ],
    )
}

/// Why `value` does not fit `schema` (the subset of JSON Schema the documents here use:
/// `type`, `properties`, `required`, `items`, `minimum`, `maximum`, `minItems`, `maxItems`),
/// naming the path of the first misfit; `None` when it fits. For tests and tools that read a
/// recording back.
pub fn misfit(schema: &Value, value: &Value) -> Option<String> {
    misfit_at(schema, value, "$")
}

fn misfit_at(schema: &Value, value: &Value, path: &str) -> Option<String> {
    let kind_ok = match schema["type"].as_str() {
        Some("object") => value.is_object(),
        Some("array") => value.is_array(),
        Some("string") => value.is_string(),
        Some("number") => value.is_number(),
        Some("integer") => value.is_i64() || value.is_u64(),
        Some("boolean") => value.is_boolean(),
        _ => true,
    };
    if !kind_ok {
        return Some(format!("{path}: {value} is not of type {}", schema["type"]));
    }
    if let Some(x) = value.as_f64() {
        if schema["minimum"].as_f64().is_some_and(|m| x < m) {
            return Some(format!("{path}: {x} is below {}", schema["minimum"]));
        }
        if schema["maximum"].as_f64().is_some_and(|m| x > m) {
            return Some(format!("{path}: {x} is above {}", schema["maximum"]));
        }
    }
    if let Some(items) = value.as_array() {
        let n = items.len() as u64;
        if schema["minItems"].as_u64().is_some_and(|m| n < m)
            || schema["maxItems"].as_u64().is_some_and(|m| n > m)
        {
            return Some(format!("{path}: {n} items"));
        }
        return items
            .iter()
            .enumerate()
            .find_map(|(i, v)| misfit_at(&schema["items"], v, &format!("{path}[{i}]")));
    }
    if let Some(fields) = value.as_object() {
        if let Some(required) = schema["required"].as_array() {
            for r in required.iter().filter_map(Value::as_str) {
                if !fields.contains_key(r) {
                    return Some(format!("{path}: no field `{r}`"));
                }
            }
        }
        if let Some(props) = schema["properties"].as_object() {
            return fields.iter().find_map(|(k, v)| match props.get(k) {
                Some(s) => misfit_at(s, v, &format!("{path}.{k}")),
                None => Some(format!("{path}: field `{k}` is not in the schema")),
            });
        }
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_schema_is_titled_by_its_name_and_requires_its_fields() {
        for s in Schema::ALL {
            let d = s.document();
            assert_eq!(d["title"], s.name());
            let required = d["required"].as_array().unwrap();
            assert_eq!(required.len(), d["properties"].as_object().unwrap().len());
            assert!(s.name().starts_with("foxglove."));
            serde_json::from_slice::<Value>(&s.bytes()).unwrap();
        }
        let image = Schema::RawImage.document();
        for f in [
            "timestamp",
            "frame_id",
            "width",
            "height",
            "encoding",
            "step",
            "data",
        ] {
            assert!(image["required"].as_array().unwrap().contains(&json!(f)));
        }
    }

    #[test]
    fn misfits_name_the_path_and_the_reason() {
        let s = Schema::FrameTransform.document();
        let good = json!({
            "timestamp": {"sec": 1, "nsec": 2},
            "parent_frame_id": "world", "child_frame_id": "camera",
            "translation": {"x": 0.0, "y": 0.0, "z": 1.0},
            "rotation": {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0},
        });
        assert_eq!(misfit(&s, &good), None);
        let mut missing = good.clone();
        missing["rotation"].as_object_mut().unwrap().remove("w");
        assert_eq!(
            misfit(&s, &missing).unwrap(),
            "$.rotation: no field `w`".to_owned()
        );
        let mut bad_time = good.clone();
        bad_time["timestamp"]["nsec"] = json!(1_000_000_000u64);
        assert!(
            misfit(&s, &bad_time)
                .unwrap()
                .starts_with("$.timestamp.nsec")
        );
        let mut extra = good;
        extra["stamp"] = json!(0);
        assert!(misfit(&s, &extra).unwrap().contains("`stamp`"));
    }
}
