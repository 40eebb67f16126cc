//! The error every reader of a scan directory returns: it names the file, and where one is at
//! fault, the field and the value.

use std::path::{Path, PathBuf};

/// A problem with an input file. Every variant names the file; `Field` also names the field
/// (dotted path, e.g. `workspace.min[2]`) and the offending value.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ScanError {
    /// A required file or directory does not exist.
    #[error("{path}: missing {what}", path = .path.display())]
    Missing {
        /// The path looked for.
        path: PathBuf,
        /// What it should have held.
        what: String,
    },
    /// The file exists but could not be read.
    #[error("{path}: cannot read: {source}", path = .path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The OS error.
        #[source]
        source: std::io::Error,
    },
    /// The file is not valid TOML, JSON, CSV, PNG or NPY.
    #[error("{path}: {reason}", path = .path.display())]
    Syntax {
        /// The file.
        path: PathBuf,
        /// What the parser said.
        reason: String,
    },
    /// A field has a missing, ill-typed or out-of-range value.
    #[error("{path}: field `{field}` = {value}: {reason}", path = .path.display())]
    Field {
        /// The file.
        path: PathBuf,
        /// The field, as a dotted path.
        field: String,
        /// The value found (`<missing>` when absent).
        value: String,
        /// Why it is wrong.
        reason: String,
    },
}

impl ScanError {
    /// A `Field` error.
    pub fn field(
        path: &Path,
        field: impl Into<String>,
        value: impl ToString,
        reason: impl Into<String>,
    ) -> Self {
        Self::Field {
            path: path.to_owned(),
            field: field.into(),
            value: value.to_string(),
            reason: reason.into(),
        }
    }

    /// A `Syntax` error.
    pub fn syntax(path: &Path, reason: impl ToString) -> Self {
        Self::Syntax {
            path: path.to_owned(),
            reason: reason.to_string(),
        }
    }

    /// A `Missing` error.
    pub fn missing(path: &Path, what: impl Into<String>) -> Self {
        Self::Missing {
            path: path.to_owned(),
            what: what.into(),
        }
    }

    /// The same error with its field named inside `prefix` (`dims_m` → `item[2].dims_m`), for
    /// readers of nested tables; other variants are unchanged.
    pub fn within(self, prefix: &str) -> Self {
        match self {
            Self::Field {
                path,
                field,
                value,
                reason,
            } => Self::Field {
                path,
                field: format!("{prefix}.{field}"),
                value,
                reason,
            },
            other => other,
        }
    }

    /// The file the error is about.
    pub fn path(&self) -> &Path {
        match self {
            Self::Missing { path, .. }
            | Self::Io { path, .. }
            | Self::Syntax { path, .. }
            | Self::Field { path, .. } => path,
        }
    }
}

/// Reads a whole file, mapping a missing file to [`ScanError::Missing`].
pub fn read_bytes(path: &Path, what: &str) -> Result<Vec<u8>, ScanError> {
    std::fs::read(path).map_err(|source| io_error(path, what, source))
}

/// Reads a whole UTF-8 file, mapping a missing file to [`ScanError::Missing`].
pub fn read_text(path: &Path, what: &str) -> Result<String, ScanError> {
    let bytes = read_bytes(path, what)?;
    String::from_utf8(bytes).map_err(|e| ScanError::syntax(path, format!("not UTF-8 text: {e}")))
}

/// Maps an I/O error on `path`: not-found becomes [`ScanError::Missing`].
pub fn io_error(path: &Path, what: &str, source: std::io::Error) -> ScanError {
    if source.kind() == std::io::ErrorKind::NotFound {
        ScanError::missing(path, what)
    } else {
        ScanError::Io {
            path: path.to_owned(),
            source,
        }
    }
}

/// Writes a file, creating its parent directory.
pub fn write_bytes(path: &Path, bytes: &[u8]) -> Result<(), ScanError> {
    if let Some(parent) = path.parent().filter(|p| !p.as_os_str().is_empty()) {
        std::fs::create_dir_all(parent).map_err(|source| ScanError::Io {
            path: parent.to_owned(),
            source,
        })?;
    }
    std::fs::write(path, bytes).map_err(|source| ScanError::Io {
        path: path.to_owned(),
        source,
    })
}
