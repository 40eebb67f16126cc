//! The error every reader of a scan directory (and every writer of its files) returns: it names
//! the file, and where one is at fault, the field and the value.

use super::limits::{MAX_BINARY_BYTES, MAX_TEXT_BYTES};
use super::output::OutputError;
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
    /// An output could not be written ([`super::output`]); boxed, as it is large and rare.
    #[error(transparent)]
    Output(Box<OutputError>),
}

impl From<OutputError> for ScanError {
    fn from(e: OutputError) -> Self {
        Self::Output(Box::new(e))
    }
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
            Self::Output(e) => e.path(),
        }
    }
}

/// What kind of file system object `meta` describes, for an error message.
pub(crate) fn file_kind(meta: &std::fs::Metadata) -> &'static str {
    let t = meta.file_type();
    if t.is_dir() {
        return "directory";
    }
    #[cfg(unix)]
    {
        use std::os::unix::fs::FileTypeExt;
        if t.is_fifo() {
            return "FIFO";
        }
        if t.is_char_device() {
            return "character device";
        }
        if t.is_block_device() {
            return "block device";
        }
        if t.is_socket() {
            return "socket";
        }
    }
    "special file"
}

/// The size of `path` if it is a regular file (symbolic links are followed), checked against
/// `limit` bytes. A directory, FIFO, device or socket is a [`ScanError::Field`] on
/// `file type`, checked from the metadata before anything is opened, so a FIFO never blocks.
pub fn regular_file_len(path: &Path, what: &str, limit: u64) -> Result<u64, ScanError> {
    let meta = std::fs::metadata(path).map_err(|source| io_error(path, what, source))?;
    check_regular(path, what, &meta)?;
    let len = meta.len();
    if len > limit {
        return Err(too_large(path, what, len, limit));
    }
    Ok(len)
}

fn check_regular(path: &Path, what: &str, meta: &std::fs::Metadata) -> Result<(), ScanError> {
    if meta.is_file() {
        Ok(())
    } else {
        Err(ScanError::field(
            path,
            "file type",
            file_kind(meta),
            format!("the {what} must be a regular file"),
        ))
    }
}

fn too_large(path: &Path, what: &str, len: u64, limit: u64) -> ScanError {
    ScanError::field(
        path,
        "file size",
        format!("{len} bytes"),
        format!("larger than the {limit}-byte limit for the {what}"),
    )
}

/// Opens a regular file of at most `limit` bytes (see [`regular_file_len`]); the opened file
/// is checked again, so a file swapped for another kind in between is refused too.
pub fn open_regular(path: &Path, what: &str, limit: u64) -> Result<std::fs::File, ScanError> {
    regular_file_len(path, what, limit)?;
    let file = std::fs::File::open(path).map_err(|source| io_error(path, what, source))?;
    let meta = file
        .metadata()
        .map_err(|source| io_error(path, what, source))?;
    check_regular(path, what, &meta)?;
    if meta.len() > limit {
        return Err(too_large(path, what, meta.len(), limit));
    }
    Ok(file)
}

/// Reads a whole regular file of at most `limit` bytes, mapping a missing file to
/// [`ScanError::Missing`]. Never reads more than `limit + 1` bytes, even from a file that
/// grows while it is read.
pub fn read_bytes_capped(path: &Path, what: &str, limit: u64) -> Result<Vec<u8>, ScanError> {
    use std::io::Read;
    let file = open_regular(path, what, limit)?;
    let mut bytes = Vec::new();
    file.take(limit.saturating_add(1))
        .read_to_end(&mut bytes)
        .map_err(|source| io_error(path, what, source))?;
    if bytes.len() as u64 > limit {
        return Err(too_large(path, what, bytes.len() as u64, limit));
    }
    Ok(bytes)
}

/// Reads a whole binary file of at most [`MAX_BINARY_BYTES`] (see [`read_bytes_capped`]).
pub fn read_bytes(path: &Path, what: &str) -> Result<Vec<u8>, ScanError> {
    read_bytes_capped(path, what, MAX_BINARY_BYTES)
}

/// Reads a whole UTF-8 file of at most `limit` bytes (see [`read_bytes_capped`]).
pub fn read_text_capped(path: &Path, what: &str, limit: u64) -> Result<String, ScanError> {
    let bytes = read_bytes_capped(path, what, limit)?;
    String::from_utf8(bytes).map_err(|e| ScanError::syntax(path, format!("not UTF-8 text: {e}")))
}

/// Reads a whole UTF-8 text input of at most [`MAX_TEXT_BYTES`] (see [`read_bytes_capped`]).
pub fn read_text(path: &Path, what: &str) -> Result<String, ScanError> {
    read_text_capped(path, what, MAX_TEXT_BYTES)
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

/// Writes a file atomically, creating its parent directory ([`super::output::write_file`]).
pub fn write_bytes(path: &Path, bytes: &[u8]) -> Result<(), ScanError> {
    Ok(super::output::write_file(path, "the file", bytes)?)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn temp_dir(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("fusebot-read-{}-{name}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    #[test]
    fn a_directory_is_not_read_as_a_file() {
        let d = temp_dir("dir");
        let e = read_text(&d, "scan description").unwrap_err().to_string();
        assert!(
            e.contains("file type") && e.contains("directory") && e.contains("fusebot-read"),
            "{e}"
        );
        std::fs::remove_dir_all(d).ok();
    }

    #[cfg(unix)]
    #[test]
    fn a_fifo_is_refused_without_blocking() {
        let d = temp_dir("fifo");
        let p = d.join("scan.toml");
        let ok = std::process::Command::new("mkfifo")
            .arg(&p)
            .status()
            .unwrap();
        assert!(ok.success());
        // Opening a FIFO for reading blocks until a writer comes: the check must come first.
        let e = read_text(&p, "scan description").unwrap_err().to_string();
        assert!(e.contains("scan.toml") && e.contains("FIFO"), "{e}");
        std::fs::remove_dir_all(d).ok();
    }

    #[cfg(unix)]
    #[test]
    fn a_device_is_refused() {
        let e = read_bytes(Path::new("/dev/zero"), "depth image")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("/dev/zero") && e.contains("character device"),
            "{e}"
        );
    }

    #[test]
    fn a_text_file_over_its_cap_is_refused_by_size() {
        let d = temp_dir("big");
        let p = d.join("pose.json");
        std::fs::write(&p, vec![b' '; 101]).unwrap();
        let e = read_text_capped(&p, "camera pose", 100)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("pose.json") && e.contains("file size") && e.contains("101 bytes"),
            "{e}"
        );
        assert_eq!(read_text_capped(&p, "camera pose", 101).unwrap().len(), 101);
        std::fs::remove_dir_all(d).ok();
    }
}
