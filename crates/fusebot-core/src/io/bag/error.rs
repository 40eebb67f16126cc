//! The error of reading a bag: it names the bag, and where one is at fault, the topic, the
//! message (by its log time), the field and the value.

use super::cdr::CdrError;
use super::messages::Stamp;
use super::tf::TfError;
use crate::io::{OutputError, ScanError};
use std::path::PathBuf;

/// A field of a message at fault: which field, what it held, why that is wrong.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("field `{field}` = {value}: {reason}")]
pub struct FieldError {
    /// The field, as a dotted path (`header.frame_id`, `k[0]`, `data: line 2, column range_m`).
    pub field: String,
    /// The value found.
    pub value: String,
    /// Why it is wrong.
    pub reason: String,
}

impl FieldError {
    /// A field error.
    pub fn new(field: impl Into<String>, value: impl ToString, reason: impl Into<String>) -> Self {
        Self {
            field: field.into(),
            value: value.to_string(),
            reason: reason.into(),
        }
    }
}

impl BagError {
    /// A [`BagError::Message`].
    pub fn message(
        path: &std::path::Path,
        topic: &str,
        log_time: Stamp,
        error: FieldError,
    ) -> Self {
        Self::Message {
            path: path.to_owned(),
            topic: topic.to_owned(),
            log_time,
            error: Box::new(error),
        }
    }

    /// A [`BagError::Topic`].
    pub fn topic(path: &std::path::Path, topic: &str, error: FieldError) -> Self {
        Self::Topic {
            path: path.to_owned(),
            topic: topic.to_owned(),
            error: Box::new(error),
        }
    }
}

impl From<OutputError> for BagError {
    fn from(e: OutputError) -> Self {
        Self::Scan(e.into())
    }
}

impl From<CdrError> for FieldError {
    fn from(e: CdrError) -> Self {
        match e {
            CdrError::Truncated { field, len, need } => Self::new(
                field,
                format!("<{len}-byte message body>"),
                format!("the message ends {need} bytes short of the field"),
            ),
            CdrError::Encapsulation { value } => Self::new(
                "encapsulation",
                value,
                "expected 00 01 (CDR little-endian) or 00 00 (CDR big-endian)",
            ),
            CdrError::Invalid {
                field,
                value,
                reason,
            } => Self::new(field, value, reason),
        }
    }
}

/// Why a bag could not be imported (its parts boxed: errors are rare and large). Every
/// variant but `Scan` names the bag, or the file of a split bag at fault; `Scan` is a
/// problem of the `scan.toml` template, of a split bag's `metadata.yaml` or of an output file. The `fusebot` command exits 2
/// for all of them.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum BagError {
    /// The bag cannot be opened or read.
    #[error("{path}: cannot read the bag: {source}", path = .path.display())]
    Io {
        /// The bag.
        path: PathBuf,
        /// The operating system's reason.
        #[source]
        source: std::io::Error,
    },
    /// A file that a split bag's `metadata.yaml` lists is missing or not a regular file.
    #[error("{path}: cannot read this file of the bag, listed in {metadata} (relative_file_paths[{index}]): {reason}", path = .path.display(), metadata = .metadata.display())]
    ListedFile {
        /// The file looked for.
        path: PathBuf,
        /// The `metadata.yaml` that lists it.
        metadata: PathBuf,
        /// Its place in `relative_file_paths`, from 0.
        index: usize,
        /// Why it cannot be read.
        reason: String,
    },
    /// The bag is not a readable MCAP file (bad magic, a corrupt record or chunk, a chunk
    /// compression other than zstd and lz4).
    #[error("{path}: not a readable MCAP file: {source}", path = .path.display())]
    Mcap {
        /// The bag.
        path: PathBuf,
        /// What the MCAP reader said.
        #[source]
        source: Box<mcap::McapError>,
    },
    /// A topic's channel is not the message type or encoding the importer reads.
    #[error("{path}: topic `{topic}`: {error}", path = .path.display())]
    Topic {
        /// The bag.
        path: PathBuf,
        /// The topic.
        topic: String,
        /// The channel's field at fault (`schema`, `message_encoding`).
        error: Box<FieldError>,
    },
    /// A required topic has no messages.
    #[error("{path}: no messages on topic `{topic}` ({what}); the bag's topics: {topics}", path = .path.display())]
    MissingTopic {
        /// The bag.
        path: PathBuf,
        /// The topic.
        topic: String,
        /// What it should have carried.
        what: String,
        /// The topics the bag has, with their message types.
        topics: String,
    },
    /// A message's field at fault.
    #[error("{path}: topic `{topic}`, message at log time {log_time}: {error}", path = .path.display())]
    Message {
        /// The bag.
        path: PathBuf,
        /// The topic.
        topic: String,
        /// The message's log time.
        log_time: Stamp,
        /// The field at fault.
        error: Box<FieldError>,
    },
    /// A transform of a `/tf` or `/tf_static` message that cannot join the tf tree.
    #[error("{path}: topic `{topic}`, message at log time {log_time}, transforms[{index}]: {source}", path = .path.display())]
    Transform {
        /// The bag.
        path: PathBuf,
        /// `/tf` or `/tf_static`.
        topic: String,
        /// The message's log time.
        log_time: Stamp,
        /// The transform's index in the message.
        index: usize,
        /// Why it was refused.
        #[source]
        source: Box<TfError>,
    },
    /// A depth frame's camera pose cannot be found in the tf tree.
    #[error("{path}: depth frame {frame:03} (topic `{topic}`, stamp {stamp}): no pose of `{camera_frame}` in {world}: {source}", path = .path.display(), world = .world_frame.as_deref().map_or("the root of its tf tree".to_owned(), |w| format!("`{w}`")))]
    Pose {
        /// The bag.
        path: PathBuf,
        /// The depth topic.
        topic: String,
        /// The frame number in the scan.
        frame: usize,
        /// The image's header stamp.
        stamp: Stamp,
        /// The image's `header.frame_id`.
        camera_frame: String,
        /// The world frame (`None`: the root of the camera frame's tree was asked for).
        world_frame: Option<String>,
        /// What the lookup said.
        #[source]
        source: Box<TfError>,
    },
    /// The bag changed between the importer's two passes over it.
    #[error("{path}: the bag changed while it was read (message {index} differs between two passes); import it again", path = .path.display())]
    Changed {
        /// The bag.
        path: PathBuf,
        /// The message's index in file order.
        index: usize,
    },
    /// A scan file could not be written (or the template was at fault).
    #[error(transparent)]
    Scan(#[from] ScanError),
}
