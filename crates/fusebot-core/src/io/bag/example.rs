//! A small synthetic ROS 2 recording, as the RealSense driver, a robot's tf and an RFID reader
//! node would record it: for tests, documentation and trying `fusebot import-bag`.
//!
//! A 16×12 depth camera rides on an arm's `tool0` above a table, looking down; `base_link`
//! sits 0.1 m along the world's x axis (`/tf_static`), `tool0` moves over `base_link` through
//! three `/tf` samples one second apart (translation and yaw about the vertical), and the
//! RealSense chain `tool0 → camera_link → camera_depth_optical_frame` is static. Four depth
//! frames (three `16UC1`, the last `32FC1`), a camera info with each, three registered `rgb8`
//! colour frames and two messages of RFID reads. [`ExampleRecording::messages`] can be edited
//! (removed, reordered, replaced) before [`ExampleRecording::to_mcap`] writes the bag.

use super::cdr::CdrError;
use super::messages::{
    CameraInfo, Header, Image, Stamp, TfMessage, TransformStamped, schema, string_to_cdr,
};
use super::writer::{BagCompression, BagWriter};
use crate::geometry::Intrinsics;
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use std::path::Path;

/// One message of a recording.
#[derive(Debug, Clone, PartialEq)]
pub struct RecordedMessage {
    /// The topic.
    pub topic: String,
    /// The message type (`sensor_msgs/msg/Image`, …).
    pub schema: &'static str,
    /// Log time, nanoseconds since the Unix epoch.
    pub log_time_ns: u64,
    /// The CDR-serialized message.
    pub data: Vec<u8>,
}

/// The example recording and what an import of it must give.
#[derive(Debug, Clone)]
pub struct ExampleRecording {
    /// The messages, in log-time order.
    pub messages: Vec<RecordedMessage>,
    /// The depth camera.
    pub intrinsics: Intrinsics,
    /// The depth frames' header stamps, in order.
    pub depth_stamps: Vec<Stamp>,
    /// The RFID lines published, in log-time order, with their log times.
    pub rfid_lines: Vec<(Stamp, String)>,
}

/// The first `/tf` sample's stamp: 1 700 000 000 s after the epoch.
pub const EXAMPLE_T0: Stamp = Stamp(1_700_000_000_000_000_000);
/// The depth frames' offsets from [`EXAMPLE_T0`], nanoseconds.
const DEPTH_OFFSETS_NS: [i64; 4] = [0, 500_000_000, 1_250_000_000, 1_750_000_000];
/// The `/tf` samples of `base_link → tool0`: (offset from [`EXAMPLE_T0`] in ns, translation in
/// metres, yaw about `base_link`'s z in radians).
const TOOL_SAMPLES: [(i64, [f64; 3], f64); 3] = [
    (0, [0.0, 0.0, 0.6], 0.0),
    (1_000_000_000, [0.05, 0.0, 0.62], 0.2),
    (2_000_000_000, [0.1, 0.05, 0.6], 0.6),
];
/// The depth camera's optical frame.
pub const EXAMPLE_CAMERA_FRAME: &str = "camera_depth_optical_frame";

impl ExampleRecording {
    /// Every depth frame's reading at pixel (u, v), millimetres.
    pub fn depth_mm(u: usize, v: usize) -> u16 {
        (400 + u + 16 * v) as u16
    }

    /// The colour at pixel (u, v).
    pub fn rgb(u: usize, v: usize) -> [u8; 3] {
        [(u * 10) as u8, (v * 20) as u8, 7]
    }

    /// `T_world_camera` of the optical frame at `stamp` (inside the `/tf` history), computed
    /// in closed form: translation and yaw of `tool0` linear between samples.
    pub fn t_world_camera(stamp: Stamp) -> Isometry3<f64> {
        let t = stamp.0 - EXAMPLE_T0.0;
        let k = TOOL_SAMPLES
            .windows(2)
            .position(|w| t <= w[1].0)
            .unwrap_or(TOOL_SAMPLES.len() - 2);
        let ((t0, p0, y0), (t1, p1, y1)) = (TOOL_SAMPLES[k], TOOL_SAMPLES[k + 1]);
        let f = (t - t0) as f64 / (t1 - t0) as f64;
        let p = Vector3::from(p0).lerp(&Vector3::from(p1), f);
        let yaw = y0 + f * (y1 - y0);
        let t_world_base = Isometry3::translation(0.1, 0.0, 0.0);
        let t_base_tool = Isometry3::from_parts(Translation3::from(p), yaw_q(yaw));
        t_world_base * t_base_tool * t_tool_camera_link() * t_camera_link_optical()
    }

    /// Edits every image on `topic` in place (its encoding, header, …; its pixels are borrowed
    /// and stay); returns how many there were.
    pub fn edit_images(
        &mut self,
        topic: &str,
        mut edit: impl FnMut(&mut Image<'_>),
    ) -> Result<usize, CdrError> {
        self.edit(topic, |data| {
            let mut image = Image::from_cdr(data)?;
            edit(&mut image);
            Ok(image.to_cdr())
        })
    }

    /// Edits every transform message on `topic` (`/tf` or `/tf_static`) in place; returns how
    /// many there were.
    pub fn edit_transforms(
        &mut self,
        topic: &str,
        mut edit: impl FnMut(&mut TfMessage),
    ) -> Result<usize, CdrError> {
        self.edit(topic, |data| {
            let mut tf = TfMessage::from_cdr(data)?;
            edit(&mut tf);
            Ok(tf.to_cdr())
        })
    }

    fn edit(
        &mut self,
        topic: &str,
        mut edit: impl FnMut(&[u8]) -> Result<Vec<u8>, CdrError>,
    ) -> Result<usize, CdrError> {
        let mut n = 0;
        for m in self.messages.iter_mut().filter(|m| m.topic == topic) {
            m.data = edit(&m.data)?;
            n += 1;
        }
        Ok(n)
    }

    /// Writes the messages, in their current order, as an MCAP bag.
    pub fn to_mcap(&self, compression: BagCompression) -> Result<Vec<u8>, mcap::McapError> {
        Ok(self
            .to_split_mcap(compression, 1, |_| 0)?
            .pop()
            .unwrap_or_default())
    }

    /// Writes the messages, in their current order, as the `files` MCAP files of a split bag:
    /// each message into the file `file_of` gives it (below `files`; a larger number is taken
    /// as the last file). Every file has its own schemas and channels, as rosbag2 writes them.
    pub fn to_split_mcap(
        &self,
        compression: BagCompression,
        files: usize,
        file_of: impl Fn(&RecordedMessage) -> usize,
    ) -> Result<Vec<Vec<u8>>, mcap::McapError> {
        // Small chunks, so that the bag has several and messages cross chunk boundaries.
        let mut writers = (0..files.max(1))
            .map(|_| BagWriter::new(compression, 4096))
            .collect::<Result<Vec<_>, _>>()?;
        let last = writers.len() - 1;
        for m in &self.messages {
            writers[file_of(m).min(last)].raw(&m.topic, m.schema, m.log_time_ns, &m.data)?;
        }
        writers.into_iter().map(BagWriter::finish).collect()
    }
}

/// Every file of the scan directory `root` and of its `frames/`, by path relative to `root`
/// (`frames/000.depth.png`), with its bytes, in name order: for checking that two imports
/// gave the same scan, byte for byte.
pub fn scan_files(root: &Path) -> std::io::Result<Vec<(String, Vec<u8>)>> {
    let mut out = Vec::new();
    for dir in [root.to_owned(), root.join("frames")] {
        for e in std::fs::read_dir(&dir)? {
            let p = e?.path();
            if p.is_file() {
                let rel = p.strip_prefix(root).unwrap_or(&p).display().to_string();
                out.push((rel, std::fs::read(&p)?));
            }
        }
    }
    out.sort();
    Ok(out)
}

fn yaw_q(yaw: f64) -> UnitQuaternion<f64> {
    UnitQuaternion::from_axis_angle(&Vector3::z_axis(), yaw)
}

/// `tool0 → camera_link`: 5 cm below the tool, `camera_link`'s x (forward) pointing down.
fn t_tool_camera_link() -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::new(0.0, 0.0, -0.05),
        UnitQuaternion::from_axis_angle(&Vector3::y_axis(), std::f64::consts::FRAC_PI_2),
    )
}

/// `camera_link → camera_depth_optical_frame`: the REP 103 body-to-optical rotation
/// (roll −π/2, yaw −π/2), as the RealSense driver publishes it.
fn t_camera_link_optical() -> Isometry3<f64> {
    use std::f64::consts::FRAC_PI_2;
    Isometry3::from_parts(
        Translation3::identity(),
        UnitQuaternion::from_euler_angles(-FRAC_PI_2, 0.0, -FRAC_PI_2),
    )
}

fn transform(parent: &str, child: &str, stamp: Stamp, t: &Isometry3<f64>) -> TransformStamped {
    let q = t.rotation.into_inner();
    TransformStamped {
        header: Header {
            stamp,
            frame_id: parent.into(),
        },
        child_frame_id: child.into(),
        translation: t.translation.vector.into(),
        rotation_xyzw: [q.i, q.j, q.k, q.w],
    }
}

fn message(topic: &str, schema: &'static str, log_time: Stamp, data: Vec<u8>) -> RecordedMessage {
    RecordedMessage {
        topic: topic.into(),
        schema,
        log_time_ns: log_time.0 as u64,
        data,
    }
}

/// A depth image of the example's pattern at `stamp`, in `encoding` (`16UC1` or `32FC1`).
pub fn example_depth_image(stamp: Stamp, encoding: &str, k: &Intrinsics) -> Vec<u8> {
    let (w, h) = (k.width, k.height);
    let pixels = (0..h).flat_map(|v| (0..w).map(move |u| ExampleRecording::depth_mm(u, v)));
    let (data, bpp): (Vec<u8>, u32) = if encoding == "32FC1" {
        // 0.2 mm over the millimetre: rounds back to it.
        let metres = pixels.flat_map(|mm| ((mm as f32 + 0.2) / 1000.0).to_le_bytes());
        (metres.collect(), 4)
    } else {
        (pixels.flat_map(u16::to_le_bytes).collect(), 2)
    };
    Image {
        header: Header {
            stamp,
            frame_id: EXAMPLE_CAMERA_FRAME.into(),
        },
        height: h as u32,
        width: w as u32,
        encoding: encoding.into(),
        is_bigendian: false,
        step: w as u32 * bpp,
        data: &data,
    }
    .to_cdr()
}

/// The example recording (see the module documentation).
pub fn example_recording() -> ExampleRecording {
    let k = Intrinsics::pinhole(16, 12, 12.0, 12.5, 7.5, 5.5);
    let at = |offset_ns: i64| Stamp(EXAMPLE_T0.0 + offset_ns);
    let latency = 2_000_000;
    let mut messages = Vec::new();
    let statics = TfMessage {
        transforms: vec![
            transform(
                "world",
                "base_link",
                at(0),
                &Isometry3::translation(0.1, 0.0, 0.0),
            ),
            transform("tool0", "camera_link", at(0), &t_tool_camera_link()),
            transform(
                "camera_link",
                EXAMPLE_CAMERA_FRAME,
                at(0),
                &t_camera_link_optical(),
            ),
        ],
    };
    messages.push(message(
        "/tf_static",
        schema::TF_MESSAGE,
        at(-1_000_000_000),
        statics.to_cdr(),
    ));
    for (t, p, yaw) in TOOL_SAMPLES {
        let iso = Isometry3::from_parts(Translation3::from(Vector3::from(p)), yaw_q(yaw));
        let tf = TfMessage {
            transforms: vec![transform("base_link", "tool0", at(t), &iso)],
        };
        messages.push(message(
            "/tf",
            schema::TF_MESSAGE,
            at(t + latency),
            tf.to_cdr(),
        ));
    }
    let info = CameraInfo {
        header: Header {
            stamp: at(0),
            frame_id: EXAMPLE_CAMERA_FRAME.into(),
        },
        height: k.height as u32,
        width: k.width as u32,
        distortion_model: "plumb_bob".into(),
        d: vec![0.0; 5],
        k: k.camera_matrix(),
        r: [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0],
        p: k.projection_matrix(),
    };
    let color_data: Vec<u8> = (0..k.height)
        .flat_map(|v| (0..k.width).flat_map(move |u| ExampleRecording::rgb(u, v)))
        .collect();
    let mut depth_stamps = Vec::new();
    for (n, offset) in DEPTH_OFFSETS_NS.into_iter().enumerate() {
        let stamp = at(offset);
        depth_stamps.push(stamp);
        let encoding = if n == 3 { "32FC1" } else { "16UC1" };
        let depth = example_depth_image(stamp, encoding, &k);
        messages.push(message(
            "/camera/camera/depth/image_rect_raw",
            schema::IMAGE,
            at(offset + latency),
            depth,
        ));
        let mut info = info.clone();
        info.header.stamp = stamp;
        messages.push(message(
            "/camera/camera/depth/camera_info",
            schema::CAMERA_INFO,
            at(offset + latency),
            info.to_cdr(),
        ));
        if n < 3 {
            // 1 ms after the depth frame, as the unsynchronized streams of a RealSense are.
            let color = Image {
                header: Header {
                    stamp: at(offset + 1_000_000),
                    frame_id: EXAMPLE_CAMERA_FRAME.into(),
                },
                height: k.height as u32,
                width: k.width as u32,
                encoding: "rgb8".into(),
                is_bigendian: false,
                step: 3 * k.width as u32,
                data: &color_data,
            };
            messages.push(message(
                "/camera/camera/color/image_raw",
                schema::IMAGE,
                at(offset + 1_000_000 + latency),
                color.to_cdr(),
            ));
        }
    }
    let rfid_lines = vec![
        (
            at(600_000_000),
            "E2801160600002,0.1,-0.05,0.5,0.4123,,,-52.1,1700000000.6\nE2801160600003,0.1,-0.05,0.5,0.38,,,-60.4,1700000000.6".to_owned(),
        ),
        (
            at(1_600_000_000),
            "# hopping channel 3\nE2801160600002,0.15,0.0,0.52,,2.8812,902750000,-55.0".to_owned(),
        ),
    ];
    for (t, data) in &rfid_lines {
        messages.push(message(
            "/rfid/reads",
            schema::STRING,
            *t,
            string_to_cdr(data),
        ));
    }
    messages.sort_by_key(|m| m.log_time_ns);
    ExampleRecording {
        messages,
        intrinsics: k,
        depth_stamps,
        rfid_lines,
    }
}
