//! The ROS 2 messages `fusebot import-bag` reads, decoded from CDR ([`super::cdr`]) field by
//! field in their `.msg` order, and encoded back (for building bags in tests and tools).
//!
//! - `sensor_msgs/msg/Image` ([`Image`]): depth and colour frames;
//! - `sensor_msgs/msg/CameraInfo` ([`CameraInfo`]): the depth camera's intrinsics;
//! - `tf2_msgs/msg/TFMessage` ([`TfMessage`]): transforms on `/tf` and `/tf_static`;
//! - `std_msgs/msg/String` ([`string_data`]): RFID reads.
//!
//! Times are ROS times ([`Stamp`], nanoseconds since the Unix epoch); lengths are metres.

use super::cdr::{CdrError, CdrReader, CdrWriter};

/// The schema names (`package/msg/Type`) of the messages read.
pub mod schema {
    /// `sensor_msgs/msg/Image`.
    pub const IMAGE: &str = "sensor_msgs/msg/Image";
    /// `sensor_msgs/msg/CameraInfo`.
    pub const CAMERA_INFO: &str = "sensor_msgs/msg/CameraInfo";
    /// `tf2_msgs/msg/TFMessage`.
    pub const TF_MESSAGE: &str = "tf2_msgs/msg/TFMessage";
    /// `std_msgs/msg/String`.
    pub const STRING: &str = "std_msgs/msg/String";
}

/// A ROS time (`builtin_interfaces/msg/Time`), as nanoseconds since the Unix epoch.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct Stamp(pub i64);

impl Stamp {
    /// From the message's `sec` and `nanosec` fields.
    pub fn from_parts(sec: i32, nanosec: u32) -> Self {
        Self(sec as i64 * 1_000_000_000 + nanosec as i64)
    }

    /// Seconds since the epoch, as the float nearest `sec.nanosec` (to about 0.2 µs in this
    /// century): whole seconds and the fraction are converted apart, so 1700000001.6 s prints
    /// as such.
    pub fn seconds(self) -> f64 {
        let (sec, nanos) = (
            self.0.div_euclid(1_000_000_000),
            self.0.rem_euclid(1_000_000_000),
        );
        sec as f64 + nanos as f64 * 1e-9
    }

    /// The `sec` and `nanosec` fields, when the time fits them.
    pub fn to_parts(self) -> Option<(i32, u32)> {
        let sec = i32::try_from(self.0.div_euclid(1_000_000_000)).ok()?;
        Some((sec, self.0.rem_euclid(1_000_000_000) as u32))
    }
}

impl std::fmt::Display for Stamp {
    /// `1700000000.250000000 s`: seconds with every nanosecond.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let sign = if self.0 < 0 { "-" } else { "" };
        let n = self.0.unsigned_abs();
        write!(f, "{sign}{}.{:09} s", n / 1_000_000_000, n % 1_000_000_000)
    }
}

/// `std_msgs/msg/Header`.
#[derive(Debug, Clone, PartialEq)]
pub struct Header {
    /// When the data was taken.
    pub stamp: Stamp,
    /// The frame the data is expressed in (a camera's optical frame, for images).
    pub frame_id: String,
}

impl Header {
    fn read(r: &mut CdrReader<'_>, field: &str) -> Result<Self, CdrError> {
        let sec = r.i32(&format!("{field}.stamp.sec"))?;
        let nanosec = r.u32(&format!("{field}.stamp.nanosec"))?;
        if nanosec >= 1_000_000_000 {
            return Err(CdrError::invalid(
                &format!("{field}.stamp.nanosec"),
                nanosec,
                "must be below 1000000000",
            ));
        }
        let frame_id = r.string(&format!("{field}.frame_id"))?.to_owned();
        Ok(Self {
            stamp: Stamp::from_parts(sec, nanosec),
            frame_id,
        })
    }

    fn write(&self, w: &mut CdrWriter) {
        let (sec, nanosec) = self.stamp.to_parts().unwrap_or((0, 0));
        w.i32(sec).u32(nanosec).string(&self.frame_id);
    }
}

/// `sensor_msgs/msg/Image`, its pixels borrowed from the message.
#[derive(Debug, Clone, PartialEq)]
pub struct Image<'a> {
    /// Stamp and optical frame.
    pub header: Header,
    /// Rows.
    pub height: u32,
    /// Columns.
    pub width: u32,
    /// Pixel encoding (`16UC1`, `32FC1`, `mono16`, `rgb8`, `bgr8`, …).
    pub encoding: String,
    /// Whether multi-byte pixels are big-endian.
    pub is_bigendian: bool,
    /// Bytes per row.
    pub step: u32,
    /// The pixels, row after row.
    pub data: &'a [u8],
}

impl<'a> Image<'a> {
    /// Decodes a serialized `sensor_msgs/msg/Image`.
    pub fn from_cdr(message: &'a [u8]) -> Result<Self, CdrError> {
        let mut r = CdrReader::new(message)?;
        let header = Header::read(&mut r, "header")?;
        let height = r.u32("height")?;
        let width = r.u32("width")?;
        let encoding = r.string("encoding")?.to_owned();
        let is_bigendian = r.u8("is_bigendian")? != 0;
        let step = r.u32("step")?;
        let data = r.bytes("data")?;
        Ok(Self {
            header,
            height,
            width,
            encoding,
            is_bigendian,
            step,
            data,
        })
    }

    /// The serialized message.
    pub fn to_cdr(&self) -> Vec<u8> {
        let mut w = CdrWriter::new();
        self.header.write(&mut w);
        w.u32(self.height)
            .u32(self.width)
            .string(&self.encoding)
            .u8(self.is_bigendian as u8)
            .u32(self.step)
            .bytes(self.data);
        w.finish()
    }
}

/// `sensor_msgs/msg/CameraInfo`: the fields the importer uses (and the ones before them).
#[derive(Debug, Clone, PartialEq)]
pub struct CameraInfo {
    /// Stamp and optical frame.
    pub header: Header,
    /// Rows of the calibrated images.
    pub height: u32,
    /// Columns of the calibrated images.
    pub width: u32,
    /// `plumb_bob`, `rational_polynomial`, `equidistant`, … (empty when uncalibrated).
    pub distortion_model: String,
    /// The distortion coefficients `D`.
    pub d: Vec<f64>,
    /// The intrinsic matrix `K`, row-major: `[fx, 0, cx, 0, fy, cy, 0, 0, 1]`, pixels.
    pub k: [f64; 9],
    /// The rectification rotation `R`, row-major.
    pub r: [f64; 9],
    /// The projection matrix `P` (3×4), row-major.
    pub p: [f64; 12],
}

impl CameraInfo {
    /// Decodes a serialized `sensor_msgs/msg/CameraInfo` (binning and region of interest,
    /// which follow `P`, are not read).
    pub fn from_cdr(message: &[u8]) -> Result<Self, CdrError> {
        let mut r = CdrReader::new(message)?;
        let header = Header::read(&mut r, "header")?;
        let height = r.u32("height")?;
        let width = r.u32("width")?;
        let distortion_model = r.string("distortion_model")?.to_owned();
        let d = r.f64_sequence("d")?;
        let k = r.f64_array::<9>("k")?;
        let rect = r.f64_array::<9>("r")?;
        let p = r.f64_array::<12>("p")?;
        Ok(Self {
            header,
            height,
            width,
            distortion_model,
            d,
            k,
            r: rect,
            p,
        })
    }

    /// The serialized message (binning 0, an empty region of interest).
    pub fn to_cdr(&self) -> Vec<u8> {
        let mut w = CdrWriter::new();
        self.header.write(&mut w);
        w.u32(self.height)
            .u32(self.width)
            .string(&self.distortion_model)
            .u32(self.d.len() as u32)
            .f64s(&self.d)
            .f64s(&self.k)
            .f64s(&self.r)
            .f64s(&self.p);
        // binning_x, binning_y, roi {x_offset, y_offset, height, width, do_rectify}.
        w.u32(0).u32(0).u32(0).u32(0).u32(0).u32(0).u8(0);
        w.finish()
    }
}

/// `geometry_msgs/msg/TransformStamped`: `T_parent_child`, the pose of `child_frame_id` in
/// `header.frame_id` (it maps child-frame coordinates to parent-frame coordinates).
#[derive(Debug, Clone, PartialEq)]
pub struct TransformStamped {
    /// Stamp and parent frame.
    pub header: Header,
    /// The child frame.
    pub child_frame_id: String,
    /// The child frame's origin in the parent frame, metres.
    pub translation: [f64; 3],
    /// The rotation from child to parent axes, as a quaternion `[x, y, z, w]`.
    pub rotation_xyzw: [f64; 4],
}

/// `tf2_msgs/msg/TFMessage`: a batch of transforms.
#[derive(Debug, Clone, PartialEq)]
pub struct TfMessage {
    /// The transforms, in message order.
    pub transforms: Vec<TransformStamped>,
}

impl TfMessage {
    /// The least bytes one serialized `TransformStamped` takes (two empty strings, seven
    /// `float64`), for checking a sequence's count before allocating.
    const MIN_TRANSFORM_BYTES: usize = 8 + 4 + 4 + 56;

    /// Decodes a serialized `tf2_msgs/msg/TFMessage`.
    pub fn from_cdr(message: &[u8]) -> Result<Self, CdrError> {
        let mut r = CdrReader::new(message)?;
        let n = r.sequence_len("transforms", Self::MIN_TRANSFORM_BYTES)?;
        let mut transforms = Vec::with_capacity(n);
        for i in 0..n {
            let f = format!("transforms[{i}]");
            let header = Header::read(&mut r, &format!("{f}.header"))?;
            let child_frame_id = r.string(&format!("{f}.child_frame_id"))?.to_owned();
            let translation = r.f64_array::<3>(&format!("{f}.transform.translation"))?;
            let rotation_xyzw = r.f64_array::<4>(&format!("{f}.transform.rotation"))?;
            transforms.push(TransformStamped {
                header,
                child_frame_id,
                translation,
                rotation_xyzw,
            });
        }
        Ok(Self { transforms })
    }

    /// The serialized message.
    pub fn to_cdr(&self) -> Vec<u8> {
        let mut w = CdrWriter::new();
        w.u32(self.transforms.len() as u32);
        for t in &self.transforms {
            t.header.write(&mut w);
            w.string(&t.child_frame_id)
                .f64s(&t.translation)
                .f64s(&t.rotation_xyzw);
        }
        w.finish()
    }
}

/// Decodes a serialized `std_msgs/msg/String`: its `data`.
pub fn string_data(message: &[u8]) -> Result<&str, CdrError> {
    CdrReader::new(message)?.string("data")
}

/// A serialized `std_msgs/msg/String`.
pub fn string_to_cdr(data: &str) -> Vec<u8> {
    let mut w = CdrWriter::new();
    w.string(data);
    w.finish()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn header(sec: i32, nanosec: u32, frame: &str) -> Header {
        Header {
            stamp: Stamp::from_parts(sec, nanosec),
            frame_id: frame.into(),
        }
    }

    #[test]
    fn every_message_round_trips_through_cdr() {
        let pixels = [1u8, 2, 3, 4, 5, 6];
        let image = Image {
            header: header(1_700_000_000, 5, "camera_depth_optical_frame"),
            height: 1,
            width: 3,
            encoding: "16UC1".into(),
            is_bigendian: false,
            step: 6,
            data: &pixels,
        };
        let bytes = image.to_cdr();
        assert_eq!(Image::from_cdr(&bytes).unwrap(), image);
        let info = CameraInfo {
            header: header(1, 2, "cam"),
            height: 480,
            width: 640,
            distortion_model: "plumb_bob".into(),
            d: vec![0.1, 0.0, 0.0, 0.0, 0.0],
            k: [615.0, 0.0, 320.0, 0.0, 616.0, 240.0, 0.0, 0.0, 1.0],
            r: [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0],
            p: [
                615.0, 0.0, 320.0, 0.0, 0.0, 616.0, 240.0, 0.0, 0.0, 0.0, 1.0, 0.0,
            ],
        };
        assert_eq!(CameraInfo::from_cdr(&info.to_cdr()).unwrap(), info);
        let tf = TfMessage {
            transforms: vec![
                TransformStamped {
                    header: header(3, 4, "world"),
                    child_frame_id: "base".into(),
                    translation: [1.0, 2.0, 3.0],
                    rotation_xyzw: [0.0, 0.0, 0.0, 1.0],
                },
                TransformStamped {
                    header: header(3, 4, "base"),
                    child_frame_id: "tool0".into(),
                    translation: [0.5, 0.0, 0.25],
                    rotation_xyzw: [0.0, 0.0, 1.0, 0.0],
                },
            ],
        };
        assert_eq!(TfMessage::from_cdr(&tf.to_cdr()).unwrap(), tf);
        assert_eq!(string_data(&string_to_cdr("a,b\nc")).unwrap(), "a,b\nc");
    }

    /// The seeds of the `ros2_messages` fuzz target (`fuzz/corpus/ros2_messages/`): valid
    /// messages of every type read, by file name.
    fn fuzz_seeds() -> Vec<(String, Vec<u8>)> {
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../../fuzz/corpus/ros2_messages");
        let mut seeds: Vec<(String, Vec<u8>)> = std::fs::read_dir(&dir)
            .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
            .map(|e| {
                let p = e.unwrap().path();
                let name = p.file_name().unwrap().to_string_lossy().into_owned();
                (name, std::fs::read(&p).unwrap())
            })
            .collect();
        seeds.sort();
        seeds
    }

    /// Runs every decoder on `bytes`; whether each decoded.
    fn decode_all(bytes: &[u8]) -> [bool; 4] {
        [
            Image::from_cdr(bytes).is_ok(),
            CameraInfo::from_cdr(bytes).is_ok(),
            TfMessage::from_cdr(bytes).is_ok(),
            string_data(bytes).is_ok(),
        ]
    }

    #[test]
    fn the_fuzz_seeds_are_valid_messages_of_every_type() {
        let seeds = fuzz_seeds();
        for (prefix, decoder) in [("image", 0), ("camera_info", 1), ("tf", 2), ("string", 3)] {
            let of_type: Vec<_> = seeds.iter().filter(|(n, _)| n.contains(prefix)).collect();
            assert!(of_type.len() >= 2, "fewer than two {prefix} seeds");
            for (name, bytes) in of_type {
                assert!(decode_all(bytes)[decoder], "{name} does not decode");
            }
        }
    }

    #[test]
    fn every_truncation_of_a_message_is_an_error_of_its_decoder() {
        for (name, bytes) in fuzz_seeds() {
            let decoder = ["image", "camera_info", "tf", "string"]
                .iter()
                .position(|p| name.contains(p))
                .unwrap();
            for n in 0..bytes.len() {
                // A camera info's binning and region of interest are not read, and trailing
                // bytes of any message are ignored, so only cuts before the last field count.
                if decoder == 1 && n >= bytes.len() - 25 {
                    continue;
                }
                assert!(
                    !decode_all(&bytes[..n])[decoder],
                    "{name} cut to {n} of {} bytes decodes",
                    bytes.len()
                );
            }
        }
    }

    proptest::proptest! {
        #[test]
        fn random_bytes_decode_to_a_message_or_an_error(
            bytes in proptest::collection::vec(proptest::num::u8::ANY, 0..512),
            header in 0usize..3,
        ) {
            // With a valid CDR header half the time, so the decoders get past it.
            let mut bytes = bytes;
            if header > 0 && bytes.len() >= 4 {
                bytes[..4].copy_from_slice(if header == 1 { &[0, 1, 0, 0] } else { &[0, 0, 0, 0] });
            }
            let _ = decode_all(&bytes);
        }

        #[test]
        fn corrupted_seeds_decode_to_a_message_or_an_error(
            seed in 0usize..64,
            flips in proptest::collection::vec((0usize..4096, proptest::num::u8::ANY), 1..8),
        ) {
            let seeds = fuzz_seeds();
            let mut bytes = seeds[seed % seeds.len()].1.clone();
            for (at, v) in flips {
                let n = bytes.len();
                bytes[at % n] = v;
            }
            let _ = decode_all(&bytes);
        }
    }

    #[test]
    fn a_tf_message_with_a_huge_count_is_refused_before_allocating() {
        let mut w = CdrWriter::new();
        w.u32(100_000_000);
        let e = TfMessage::from_cdr(&w.finish()).unwrap_err().to_string();
        assert!(e.contains("transforms") && e.contains("100000000"), "{e}");
    }

    #[test]
    fn stamps_print_every_nanosecond() {
        assert_eq!(
            Stamp::from_parts(1_700_000_000, 250_000_000).to_string(),
            "1700000000.250000000 s"
        );
        assert_eq!(Stamp(-1).to_string(), "-0.000000001 s");
        assert_eq!(Stamp(-1).to_parts(), Some((-1, 999_999_999)));
        assert_eq!(
            Stamp(1_700_000_001_600_000_000).seconds().to_string(),
            "1700000001.6"
        );
    }

    #[test]
    fn a_nanosecond_field_beyond_a_second_is_refused() {
        let mut w = CdrWriter::new();
        w.i32(0).u32(1_000_000_000).string("x");
        let e = Image::from_cdr(&w.finish()).unwrap_err().to_string();
        assert!(e.contains("header.stamp.nanosec"), "{e}");
    }
}
