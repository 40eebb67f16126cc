//! Writing ROS 2 bags (MCAP, as rosbag2 writes them: profile `ros2`, schemas `ros2msg`,
//! messages `cdr`), for tests and tools that need a recording without a robot. Messages are
//! written in the order given, so an unsorted bag is one written out of log-time order; a split
//! bag is several of them with a [`rosbag2_metadata_yaml`].

use super::messages::{CameraInfo, Image, TfMessage, schema, string_to_cdr};
use std::collections::{BTreeMap, HashMap};
use std::io::Cursor;

/// How the bag's chunks are compressed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BagCompression {
    /// Uncompressed chunks.
    None,
    /// zstd chunks (rosbag2's `--compression-format zstd` in MCAP storage).
    Zstd,
    /// lz4 chunks.
    Lz4,
}

/// A ROS 2 bag being written in memory.
pub struct BagWriter {
    writer: mcap::Writer<Cursor<Vec<u8>>>,
    channels: HashMap<String, u16>,
    messages: u32,
}

impl std::fmt::Debug for BagWriter {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("BagWriter")
            .field("channels", &self.channels)
            .finish_non_exhaustive()
    }
}

impl BagWriter {
    /// A new bag whose chunks (of at most `chunk_size` bytes before compression) are
    /// compressed as `compression`.
    pub fn new(compression: BagCompression, chunk_size: u64) -> Result<Self, mcap::McapError> {
        let compression = match compression {
            BagCompression::None => None,
            BagCompression::Zstd => Some(mcap::Compression::Zstd),
            BagCompression::Lz4 => Some(mcap::Compression::Lz4),
        };
        let writer = mcap::WriteOptions::new()
            .profile("ros2")
            .compression(compression)
            .chunk_size(Some(chunk_size))
            .create(Cursor::new(Vec::new()))?;
        Ok(Self {
            writer,
            channels: HashMap::new(),
            messages: 0,
        })
    }

    /// Writes one serialized message of type `schema_name` on `topic` at `log_time_ns`.
    pub fn raw(
        &mut self,
        topic: &str,
        schema_name: &str,
        log_time_ns: u64,
        data: &[u8],
    ) -> Result<(), mcap::McapError> {
        let channel = match self.channels.get(topic) {
            Some(&c) => c,
            None => {
                let text = format!("# {schema_name}, as rosbag2 stores its definition\n");
                let schema = self
                    .writer
                    .add_schema(schema_name, "ros2msg", text.as_bytes())?;
                let c = self
                    .writer
                    .add_channel(schema, topic, "cdr", &BTreeMap::new())?;
                self.channels.insert(topic.to_owned(), c);
                c
            }
        };
        self.messages = self.messages.wrapping_add(1);
        let sequence = self.messages;
        self.writer.write_to_known_channel(
            &mcap::records::MessageHeader {
                channel_id: channel,
                sequence,
                log_time: log_time_ns,
                publish_time: log_time_ns,
            },
            data,
        )
    }

    /// A `sensor_msgs/msg/Image`.
    pub fn image(
        &mut self,
        topic: &str,
        log_time_ns: u64,
        image: &Image<'_>,
    ) -> Result<(), mcap::McapError> {
        self.raw(topic, schema::IMAGE, log_time_ns, &image.to_cdr())
    }

    /// A `sensor_msgs/msg/CameraInfo`.
    pub fn camera_info(
        &mut self,
        topic: &str,
        log_time_ns: u64,
        info: &CameraInfo,
    ) -> Result<(), mcap::McapError> {
        self.raw(topic, schema::CAMERA_INFO, log_time_ns, &info.to_cdr())
    }

    /// A `tf2_msgs/msg/TFMessage` on `/tf` or `/tf_static`.
    pub fn tf(
        &mut self,
        topic: &str,
        log_time_ns: u64,
        tf: &TfMessage,
    ) -> Result<(), mcap::McapError> {
        self.raw(topic, schema::TF_MESSAGE, log_time_ns, &tf.to_cdr())
    }

    /// A `std_msgs/msg/String`.
    pub fn string(
        &mut self,
        topic: &str,
        log_time_ns: u64,
        data: &str,
    ) -> Result<(), mcap::McapError> {
        self.raw(topic, schema::STRING, log_time_ns, &string_to_cdr(data))
    }

    /// The finished bag's bytes.
    pub fn finish(mut self) -> Result<Vec<u8>, mcap::McapError> {
        self.writer.finish()?;
        Ok(self.writer.into_inner().into_inner())
    }
}

/// The `metadata.yaml` of a rosbag2 bag of MCAP `files` (names relative to the bag
/// directory), with the keys `fusebot import-bag` reads ([`super::files`]) in the layout
/// `ros2 bag record` writes: for building split bags in tests and tools.
pub fn rosbag2_metadata_yaml(files: &[&str]) -> String {
    let mut text = String::from(
        "rosbag2_bagfile_information:\n  version: 9\n  storage_identifier: mcap\n  compression_format: \"\"\n  compression_mode: \"\"\n  relative_file_paths:\n",
    );
    for f in files {
        text.push_str(&format!("    - {f}\n"));
    }
    text.push_str("  files:\n");
    for f in files {
        text.push_str(&format!("    - path: {f}\n"));
    }
    text
}
