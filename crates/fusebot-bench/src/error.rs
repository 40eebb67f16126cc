//! The benchmark bookkeeping's errors; each names the file (and line) and what was wrong.

use std::path::PathBuf;

/// What can go wrong while reading or writing benchmark results and pictures.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum BenchError {
    /// A file or directory could not be read, created or written.
    #[error("{path}: cannot {action}: {source}", path = .path.display())]
    Io {
        /// The file or directory.
        path: PathBuf,
        /// What was being done ("read", "append to", …).
        action: &'static str,
        /// The operating system's reason.
        #[source]
        source: std::io::Error,
    },
    /// A line of a JSONL results file is not a trial record.
    #[error("{path}:{line}: {reason}", path = .path.display())]
    BadLine {
        /// The file.
        path: PathBuf,
        /// The 1-based line number.
        line: usize,
        /// Why the line is rejected.
        reason: String,
    },
    /// A trial record cannot be stored as written (JSON has no NaN or infinity).
    #[error("trial {key}: {field} = {value} is not a finite number")]
    NonFinite {
        /// The trial, as `suite/cell/seed/policy`.
        key: String,
        /// The field.
        field: &'static str,
        /// Its value.
        value: f64,
    },
    /// A picture could not be encoded or written.
    #[error("{path}: cannot write the picture: {reason}", path = .path.display())]
    Picture {
        /// The file.
        path: PathBuf,
        /// Why.
        reason: String,
    },
    /// A suite name that does not exist.
    #[error("unknown suite `{name}` (known: {known})")]
    UnknownSuite {
        /// The name given.
        name: String,
        /// The known names.
        known: String,
    },
    /// A policy name that does not exist.
    #[error("unknown policy `{name}` (known: {known})")]
    UnknownPolicy {
        /// The name given.
        name: String,
        /// The known names.
        known: String,
    },
    /// Records of different provenance (grasp model, RF kernel, τ, burial) would be mixed.
    #[error("{path}: its trials were made with {existing}, the others with {requested}: results of different configurations are not mixed (use another output directory)", path = .path.display())]
    MixedProvenance {
        /// The results file (or input) holding the other records.
        path: PathBuf,
        /// What made the records of `path`.
        existing: String,
        /// What made the others.
        requested: String,
    },
    /// The output directory is locked by another run ([`crate::lock::OutLock`]).
    #[error("{path}: the output directory is in use by another `fusebot bench` run ({holder}): wait for it to finish or use another --out; if no run is using it, remove the lock file", path = .path.display(), holder = .holder.map_or_else(|| "holder unknown: the lock file names no pid".to_owned(), |h| h.to_string()))]
    Locked {
        /// The lock file.
        path: PathBuf,
        /// Who holds it, as the file says (`None` if it cannot be read).
        holder: Option<crate::lock::LockHolder>,
    },
    /// A shard that is not `i/n` with `i < n`.
    #[error("shard `{value}`: {reason}")]
    BadShard {
        /// The value given.
        value: String,
        /// Why.
        reason: String,
    },
    /// An output could not be written, or is refused: a symbolic link, a directory, an input
    /// ([`fusebot_core::io::output`]).
    #[error(transparent)]
    Output(#[from] fusebot_core::io::OutputError),
}
