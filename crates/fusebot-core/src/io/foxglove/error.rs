//! Why a Foxglove recording could not be written.

use crate::io::OutputError;
use std::path::PathBuf;

/// An error while writing a recording. Every variant names the recording's file.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum FoxgloveError {
    /// The recording's path cannot receive an output (a link, a directory, an input of the
    /// command, an unwritable directory).
    #[error(transparent)]
    Output(#[from] OutputError),
    /// The MCAP writer failed to start, to add a channel or to finish the file.
    #[error("{file}: cannot write the Foxglove recording: {source}", file = .file.display())]
    Mcap {
        /// The recording.
        file: PathBuf,
        /// What the MCAP writer said.
        #[source]
        source: Box<mcap::McapError>,
    },
    /// A message could not be written.
    #[error("{file}: cannot write step {step}'s message on {topic} to the Foxglove recording: {source}", file = .file.display())]
    Message {
        /// The recording.
        file: PathBuf,
        /// The message's topic.
        topic: &'static str,
        /// The step it belongs to.
        step: u32,
        /// What the MCAP writer said.
        #[source]
        source: Box<mcap::McapError>,
    },
    /// The finished recording could not be flushed to its file.
    #[error("{file}: cannot write the Foxglove recording: {source}", file = .file.display())]
    Io {
        /// The recording.
        file: PathBuf,
        /// The operating system's reason.
        #[source]
        source: std::io::Error,
    },
}
