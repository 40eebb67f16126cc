//! The Foxglove messages a recording holds, laid out as Foxglove's JSON message encoding wants
//! them: field names as in Foxglove's published schemas, times as `{sec, nsec}`, `bytes` as
//! base64 strings, enumerations as their integer values. Lengths are metres, angles are
//! unit quaternions `{x, y, z, w}`, colours are RGBA in `[0, 1]`.
//!
//! Only the schemas and fields a recording writes are here; every field of each schema is
//! written (the unused primitive lists of a [`SceneEntity`] as empty lists).

use super::base64;
use serde::{Serialize, Serializer};

/// Serializes `bytes` as a base64 string (Foxglove's JSON `bytes`).
fn as_base64<S: Serializer>(bytes: &[u8], s: S) -> Result<S::Ok, S::Error> {
    s.serialize_str(&base64::encode(bytes))
}

/// A timestamp: whole seconds and nanoseconds since the recording's epoch.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub struct Time {
    /// Whole seconds.
    pub sec: u32,
    /// Nanoseconds, `0..1_000_000_000`.
    pub nsec: u32,
}

impl Time {
    /// The time `ns` nanoseconds after the epoch (seconds beyond `u32::MAX` saturate).
    pub fn from_ns(ns: u64) -> Self {
        Self {
            sec: u32::try_from(ns / 1_000_000_000).unwrap_or(u32::MAX),
            nsec: (ns % 1_000_000_000) as u32,
        }
    }
}

/// A span of time; [`Duration::FOREVER`] (zero) keeps an entity until it is replaced.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub struct Duration {
    /// Whole seconds.
    pub sec: i32,
    /// Nanoseconds, `0..1_000_000_000`.
    pub nsec: u32,
}

impl Duration {
    /// Zero: an entity that stays until replaced or deleted.
    pub const FOREVER: Self = Self { sec: 0, nsec: 0 };
}

/// A vector or point, metres.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Vector3 {
    /// x.
    pub x: f64,
    /// y.
    pub y: f64,
    /// z.
    pub z: f64,
}

impl Vector3 {
    /// `[x, y, z]` as a vector.
    pub fn new(v: [f64; 3]) -> Self {
        Self {
            x: v[0],
            y: v[1],
            z: v[2],
        }
    }
}

/// A rotation as a unit quaternion.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Quaternion {
    /// x.
    pub x: f64,
    /// y.
    pub y: f64,
    /// z.
    pub z: f64,
    /// w.
    pub w: f64,
}

impl Quaternion {
    /// No rotation.
    pub const IDENTITY: Self = Self {
        x: 0.0,
        y: 0.0,
        z: 0.0,
        w: 1.0,
    };

    /// The quaternion of a nalgebra rotation.
    pub fn of(q: &nalgebra::UnitQuaternion<f64>) -> Self {
        Self {
            x: q.i,
            y: q.j,
            z: q.k,
            w: q.w,
        }
    }
}

/// A position and orientation in the primitive's frame.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Pose {
    /// Position, metres.
    pub position: Vector3,
    /// Orientation.
    pub orientation: Quaternion,
}

impl Pose {
    /// At `p` (metres), not rotated.
    pub fn at(p: [f64; 3]) -> Self {
        Self {
            position: Vector3::new(p),
            orientation: Quaternion::IDENTITY,
        }
    }
}

/// An RGBA colour, each channel in `[0, 1]`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Color {
    /// Red.
    pub r: f64,
    /// Green.
    pub g: f64,
    /// Blue.
    pub b: f64,
    /// Opacity.
    pub a: f64,
}

impl Color {
    /// An 8-bit RGB colour with opacity `a`.
    pub fn rgb8(rgb: [u8; 3], a: f64) -> Self {
        Self {
            r: f64::from(rgb[0]) / 255.0,
            g: f64::from(rgb[1]) / 255.0,
            b: f64::from(rgb[2]) / 255.0,
            a,
        }
    }
}

/// A key and value of an entity's metadata.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct KeyValuePair {
    /// Key (unique within the entity).
    pub key: String,
    /// Value.
    pub value: String,
}

/// A box centred at `pose` with sides `size` (metres).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct CubePrimitive {
    /// Centre and orientation.
    pub pose: Pose,
    /// Sides along the pose's x, y and z, metres.
    pub size: Vector3,
    /// Colour.
    pub color: Color,
}

/// An ellipsoid centred at `pose` with diameters `size` (metres).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct SpherePrimitive {
    /// Centre and orientation (the axes of `size`).
    pub pose: Pose,
    /// Diameters along the pose's x, y and z, metres.
    pub size: Vector3,
    /// Colour.
    pub color: Color,
}

/// `LinePrimitive.type`: individual segments `0-1, 2-3, …`.
pub const LINE_LIST: u8 = 2;

/// Lines through points (metres, in the pose's frame).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LinePrimitive {
    /// How the points join ([`LINE_LIST`]).
    #[serde(rename = "type")]
    pub kind: u8,
    /// Origin of the points.
    pub pose: Pose,
    /// Thickness, metres (`scale_invariant` false) or pixels (true).
    pub thickness: f64,
    /// Whether `thickness` is in screen pixels.
    pub scale_invariant: bool,
    /// The points.
    pub points: Vec<Vector3>,
    /// One colour for every segment.
    pub color: Color,
    /// Per-point colours (empty: `color`).
    pub colors: Vec<Color>,
    /// Indices into `points` (empty: in order).
    pub indices: Vec<u32>,
}

/// A text label.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TextPrimitive {
    /// Centre of the text.
    pub pose: Pose,
    /// Whether it always faces the viewer.
    pub billboard: bool,
    /// Height of a line of text, metres (`scale_invariant` false) or pixels (true).
    pub font_size: f64,
    /// Whether `font_size` is in screen pixels.
    pub scale_invariant: bool,
    /// Colour.
    pub color: Color,
    /// The text.
    pub text: String,
}

/// A list of primitives of a kind a recording never draws (arrows, cylinders, triangles,
/// models): always empty, written as `[]`.
pub type Unused = [(); 0];

/// One visual element of a 3D scene, its primitives in frame `frame_id`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SceneEntity {
    /// When it was made.
    pub timestamp: Time,
    /// The frame its primitives' poses are in (`world` throughout a recording).
    pub frame_id: String,
    /// Identifier: an entity replaces the earlier one with the same id on its topic.
    pub id: String,
    /// How long it stays ([`Duration::FOREVER`]: until replaced).
    pub lifetime: Duration,
    /// Whether it follows `frame_id` as that frame moves.
    pub frame_locked: bool,
    /// What it shows, as text (counts, thresholds, probabilities).
    pub metadata: Vec<KeyValuePair>,
    /// Unused.
    pub arrows: Unused,
    /// Boxes.
    pub cubes: Vec<CubePrimitive>,
    /// Ellipsoids.
    pub spheres: Vec<SpherePrimitive>,
    /// Unused.
    pub cylinders: Unused,
    /// Lines.
    pub lines: Vec<LinePrimitive>,
    /// Unused.
    pub triangles: Unused,
    /// Labels.
    pub texts: Vec<TextPrimitive>,
    /// Unused.
    pub models: Unused,
}

impl SceneEntity {
    /// An empty entity `id` in the world frame at `timestamp`, shown until replaced.
    pub fn new(timestamp: Time, id: impl Into<String>) -> Self {
        Self {
            timestamp,
            frame_id: super::WORLD_FRAME.to_owned(),
            id: id.into(),
            lifetime: Duration::FOREVER,
            frame_locked: false,
            metadata: Vec::new(),
            arrows: [],
            cubes: Vec::new(),
            spheres: Vec::new(),
            cylinders: [],
            lines: Vec::new(),
            triangles: [],
            texts: Vec::new(),
            models: [],
        }
    }

    /// Adds a metadata pair.
    pub fn with_meta(mut self, key: &str, value: impl ToString) -> Self {
        self.metadata.push(KeyValuePair {
            key: key.to_owned(),
            value: value.to_string(),
        });
        self
    }
}

/// `SceneEntityDeletion.type`: delete every entity of the topic older than the deletion.
pub const DELETE_ALL: u8 = 1;

/// Removes entities published before `timestamp`.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct SceneEntityDeletion {
    /// Entities older than this go.
    pub timestamp: Time,
    /// `0` (the entity `id`) or [`DELETE_ALL`].
    #[serde(rename = "type")]
    pub kind: u8,
    /// The entity to delete when `kind` is 0.
    pub id: String,
}

impl SceneEntityDeletion {
    /// Deletes every entity of the topic older than `timestamp`.
    pub fn all(timestamp: Time) -> Self {
        Self {
            timestamp,
            kind: DELETE_ALL,
            id: String::new(),
        }
    }
}

/// `foxglove.SceneUpdate`: deletions, then new or replacing entities.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SceneUpdate {
    /// Deletions, applied first.
    pub deletions: Vec<SceneEntityDeletion>,
    /// Entities added or replaced.
    pub entities: Vec<SceneEntity>,
}

/// `foxglove.RawImage`: an uncompressed image in a camera's optical frame (OpenCV: x right,
/// y down, z forward).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RawImage {
    /// When it was taken.
    pub timestamp: Time,
    /// The camera's frame.
    pub frame_id: String,
    /// Width, pixels.
    pub width: u32,
    /// Height, pixels.
    pub height: u32,
    /// Pixel layout: `16UC1` (little-endian), `rgb8`, ….
    pub encoding: String,
    /// Bytes per row.
    pub step: u32,
    /// Pixels, row-major.
    #[serde(serialize_with = "as_base64")]
    pub data: Vec<u8>,
}

/// `foxglove.CameraCalibration`: the pinhole model of the images in `frame_id`.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[allow(non_snake_case)] // Foxglove's field names
pub struct CameraCalibration {
    /// When it applies.
    pub timestamp: Time,
    /// The camera's frame.
    pub frame_id: String,
    /// Width, pixels.
    pub width: u32,
    /// Height, pixels.
    pub height: u32,
    /// `plumb_bob`.
    pub distortion_model: String,
    /// Distortion coefficients `k1, k2, p1, p2, k3`.
    pub D: Vec<f64>,
    /// Intrinsic matrix, row-major, pixels.
    pub K: [f64; 9],
    /// Rectification (identity for a single camera), row-major.
    pub R: [f64; 9],
    /// Projection matrix, row-major 3 × 4, pixels.
    pub P: [f64; 12],
}

/// `PackedElementField.type` of a 32-bit float.
pub const FLOAT32: u8 = 7;
/// `PackedElementField.type` of an unsigned byte.
pub const UINT8: u8 = 1;

/// One field of each packed point.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct PackedElementField {
    /// `x`, `y`, `z`, `red`, `green`, `blue` or `alpha`.
    pub name: String,
    /// Byte offset within a point.
    pub offset: u32,
    /// Numeric type ([`FLOAT32`], [`UINT8`]).
    #[serde(rename = "type")]
    pub kind: u8,
}

/// `foxglove.PointCloud`: packed points in `frame_id`, placed by `pose`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PointCloud {
    /// When the points were seen.
    pub timestamp: Time,
    /// The frame of the points.
    pub frame_id: String,
    /// The points' origin in `frame_id`.
    pub pose: Pose,
    /// Bytes per point.
    pub point_stride: u32,
    /// The fields of each point.
    pub fields: Vec<PackedElementField>,
    /// The points, little-endian.
    #[serde(serialize_with = "as_base64")]
    pub data: Vec<u8>,
}

/// `foxglove.FrameTransform`: where `child_frame_id` is in `parent_frame_id` (the child's
/// origin and axes in the parent's; a point `p_child` maps to `R · p_child + t`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FrameTransform {
    /// From when it holds.
    pub timestamp: Time,
    /// The parent frame.
    pub parent_frame_id: String,
    /// The child frame.
    pub child_frame_id: String,
    /// The child's origin in the parent, metres.
    pub translation: Vector3,
    /// The child's axes in the parent.
    pub rotation: Quaternion,
}

/// `Log.level`: information.
pub const LOG_INFO: u8 = 2;

/// `foxglove.Log`: a line of text for the Log panel.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct Log {
    /// When it was said.
    pub timestamp: Time,
    /// Level ([`LOG_INFO`]).
    pub level: u8,
    /// The text.
    pub message: String,
    /// Who said it (`fusebot`).
    pub name: String,
    /// Source file (empty).
    pub file: String,
    /// Source line (0).
    pub line: u32,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn times_split_into_seconds_and_nanoseconds() {
        assert_eq!(
            Time::from_ns(12_345_678_901),
            Time {
                sec: 12,
                nsec: 345_678_901
            }
        );
        assert_eq!(Time::from_ns(u64::MAX).sec, u32::MAX);
    }

    #[test]
    fn an_entity_writes_every_primitive_list_and_bytes_as_base64() {
        let e = serde_json::to_value(SceneEntity::new(Time::from_ns(1), "x")).unwrap();
        for list in [
            "arrows",
            "cubes",
            "spheres",
            "cylinders",
            "lines",
            "triangles",
            "texts",
            "models",
            "metadata",
        ] {
            assert_eq!(e[list], serde_json::json!([]), "{list}");
        }
        assert_eq!(e["frame_id"], "world");
        assert_eq!(e["lifetime"], serde_json::json!({"sec": 0, "nsec": 0}));
        let image = RawImage {
            timestamp: Time::from_ns(0),
            frame_id: "camera".into(),
            width: 1,
            height: 1,
            encoding: "rgb8".into(),
            step: 3,
            data: b"foo".to_vec(),
        };
        let v = serde_json::to_value(image).unwrap();
        assert_eq!(v["data"], "Zm9v");
    }
}
