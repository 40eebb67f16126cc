//! The error type of the perception module: it names what was wrong (a size, a model file).

use crate::io::ScanError;
use std::path::PathBuf;

/// A perception failure. Sizes are in pixels.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum VisionError {
    /// An image does not have the size the frame's intrinsics (or another image) say.
    #[error("{what} is {found_width}×{found_height} pixels, expected {width}×{height}")]
    Size {
        /// Which image.
        what: String,
        /// Expected width, pixels.
        width: usize,
        /// Expected height, pixels.
        height: usize,
        /// Width found, pixels.
        found_width: usize,
        /// Height found, pixels.
        found_height: usize,
    },
    /// A frame needs a colour image and has none.
    #[error("{0}: the frame has no colour image")]
    NoColor(String),
    /// The GG-CNN weights are missing, unreadable or not the expected network.
    #[error("{path}: {reason}", path = .path.display())]
    Model {
        /// The weights file (or the directory searched).
        path: PathBuf,
        /// What is wrong.
        reason: String,
    },
    /// An input file is at fault (masks image, reference vector, settings in `scan.toml`).
    #[error(transparent)]
    Scan(#[from] ScanError),
}

impl VisionError {
    /// A [`VisionError::Size`] for `what`, comparing `(width, height)` pairs in pixels.
    pub fn size(what: impl Into<String>, expected: (usize, usize), found: (usize, usize)) -> Self {
        Self::Size {
            what: what.into(),
            width: expected.0,
            height: expected.1,
            found_width: found.0,
            found_height: found.1,
        }
    }

    /// A [`VisionError::Model`].
    pub fn model(path: impl Into<PathBuf>, reason: impl Into<String>) -> Self {
        Self::Model {
            path: path.into(),
            reason: reason.into(),
        }
    }
}
