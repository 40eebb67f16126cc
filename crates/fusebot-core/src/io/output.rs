//! Outputs written whole or not at all, inside the directory they are named in.
//!
//! Every file a command writes goes through an [`Outputs`] set: each file is first written to a
//! hidden temporary file beside it (`.NAME.PID-N.tmp`, created exclusively, in the same
//! directory so that the rename stays on one file system) and only when the command has staged
//! all its files are they renamed into place, one `rename` each. A command killed before that
//! leaves the old files (or none) and at most a temporary file, never a truncated output; one
//! that fails drops its set, which removes its temporary files and the directories it created.
//!
//! Before anything is written, each output path is checked:
//!
//! - a **symbolic link** at the path is refused ([`OutputError::Symlink`]): an output is never
//!   written through a link (the rename would replace the link, not its target, but the rule is
//!   simpler: no output at a link). The directories above it may be links;
//! - a **directory**, FIFO, device or socket at the path is refused ([`OutputError::NotAFile`]);
//! - a path that is an **input** of the command ([`Outputs::protect`]) is refused
//!   ([`OutputError::OverwritesInput`]), and so is a path the set already writes
//!   ([`OutputError::WrittenTwice`]: a grid's `--out x.json` and its own sidecar `x.json`).
//!   Paths are compared after resolving the links and `..` of their directories (and, for an
//!   input, of the file itself), so two spellings of one file are one path.
//!
//! Atomicity is against a killed process, not a power failure: the files are not synced.

use std::fs::File;
use std::io::Write;
use std::path::{Component, Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

/// Why an output could not be written. Every variant names the path; the exit code of the
/// `fusebot` command is 2 for all of them.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum OutputError {
    /// The output path is a symbolic link.
    #[error("{path}: cannot write {what}: it is a symbolic link (to {target}); outputs are never written through a link: remove it or choose another path", path = .path.display(), target = .target.display())]
    Symlink {
        /// The output path.
        path: PathBuf,
        /// What the command writes there.
        what: String,
        /// Where the link points.
        target: PathBuf,
    },
    /// Something other than a regular file is at the output path.
    #[error("{path}: cannot write {what}: it is a {kind}", path = .path.display())]
    NotAFile {
        /// The output path.
        path: PathBuf,
        /// What the command writes there.
        what: String,
        /// What is there instead (`directory`, `FIFO`, …).
        kind: &'static str,
    },
    /// The output path is one of the command's inputs.
    #[error("{path}: cannot write {what}: it would overwrite {input}, an input of this command; choose another path", path = .path.display(), input = .input.display())]
    OverwritesInput {
        /// The output path.
        path: PathBuf,
        /// What the command writes there.
        what: String,
        /// The input, as the command was given it.
        input: PathBuf,
    },
    /// Two outputs of one command would be written to the same file.
    #[error("{path}: cannot write {what}: {other} goes to the same file {other_path}; choose another path", path = .path.display(), other_path = .other_path.display())]
    WrittenTwice {
        /// The output path.
        path: PathBuf,
        /// What the command writes there.
        what: String,
        /// The other output.
        other: String,
        /// The other output's path as given.
        other_path: PathBuf,
    },
    /// The operating system refused to create, write or rename the file.
    #[error("{path}: cannot write {what}: {source}", path = .path.display())]
    Write {
        /// The output path (or the directory that could not be created).
        path: PathBuf,
        /// What the command writes there.
        what: String,
        /// The operating system's reason.
        #[source]
        source: std::io::Error,
    },
}

impl OutputError {
    /// A [`OutputError::Write`].
    pub(crate) fn write(path: &Path, what: &str, source: std::io::Error) -> Self {
        Self::Write {
            path: path.to_owned(),
            what: what.to_owned(),
            source,
        }
    }

    /// A [`OutputError::Symlink`], naming where the link at `path` points.
    fn symlink(path: &Path, what: &str) -> Self {
        Self::Symlink {
            path: path.to_owned(),
            what: what.to_owned(),
            target: std::fs::read_link(path).unwrap_or_default(),
        }
    }

    /// The output path the error is about.
    pub fn path(&self) -> &Path {
        match self {
            Self::Symlink { path, .. }
            | Self::NotAFile { path, .. }
            | Self::OverwritesInput { path, .. }
            | Self::WrittenTwice { path, .. }
            | Self::Write { path, .. } => path,
        }
    }
}

/// One staged file: written to `temp`, renamed to `path` on commit.
#[derive(Debug)]
struct Staged {
    path: PathBuf,
    location: PathBuf,
    what: String,
    temp: Option<PathBuf>,
}

/// A set of output files written together: staged to temporary files by [`Outputs::put`],
/// renamed into place by [`Outputs::commit`]; dropped uncommitted, it removes what it staged.
#[derive(Debug, Default)]
pub struct Outputs {
    /// Inputs of the command: (resolved location, path as given).
    protected: Vec<(PathBuf, PathBuf)>,
    staged: Vec<Staged>,
    /// Directories this set created, in creation order.
    created_dirs: Vec<PathBuf>,
}

impl Outputs {
    /// An empty set protecting nothing.
    pub fn new() -> Self {
        Self::default()
    }

    /// An empty set protecting `inputs` ([`Outputs::protect`]).
    pub fn protecting<P: AsRef<Path>>(inputs: impl IntoIterator<Item = P>) -> Self {
        let mut o = Self::new();
        for p in inputs {
            o.protect(p.as_ref());
        }
        o
    }

    /// Marks `input` as an input of the command: no output of this set may be written there
    /// (the file a link points to counts, as does a file not yet there).
    pub fn protect(&mut self, input: &Path) {
        let location = std::fs::canonicalize(input).unwrap_or_else(|_| location(input));
        self.protected.push((location, input.to_owned()));
    }

    /// Checks that `path` may receive an output described as `what` (see the module
    /// documentation) without writing anything; returns its resolved location.
    pub fn check(&self, path: &Path, what: &str) -> Result<PathBuf, OutputError> {
        match std::fs::symlink_metadata(path) {
            Ok(meta) if meta.file_type().is_symlink() => {
                return Err(OutputError::symlink(path, what));
            }
            Ok(meta) if !meta.is_file() => {
                return Err(OutputError::NotAFile {
                    path: path.to_owned(),
                    what: what.to_owned(),
                    kind: super::error::file_kind(&meta),
                });
            }
            Ok(_) => {}
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
            Err(source) => return Err(OutputError::write(path, what, source)),
        }
        let here = location(path);
        if let Some((_, input)) = self.protected.iter().find(|(l, _)| *l == here) {
            return Err(OutputError::OverwritesInput {
                path: path.to_owned(),
                what: what.to_owned(),
                input: input.clone(),
            });
        }
        if let Some(other) = self.staged.iter().find(|s| s.location == here) {
            return Err(OutputError::WrittenTwice {
                path: path.to_owned(),
                what: what.to_owned(),
                other: other.what.clone(),
                other_path: other.path.clone(),
            });
        }
        Ok(here)
    }

    /// Checks `path` ([`Outputs::check`]) and writes `bytes` to a temporary file beside it,
    /// creating its directory if needed; the file appears at `path` on [`Outputs::commit`].
    pub fn put(&mut self, path: &Path, what: &str, bytes: &[u8]) -> Result<(), OutputError> {
        let mut file = self.stage_file(path, what)?;
        file.write_all(bytes)
            .map_err(|source| OutputError::write(path, what, source))
    }

    /// Checks `path` ([`Outputs::check`]) and opens the temporary file beside it for an output
    /// written as it is made (a recording), creating its directory if needed. The caller writes
    /// the file whole and closes it before [`Outputs::commit`] renames it to `path`; a set
    /// dropped uncommitted removes it. An unwritable path fails here, before anything is made.
    pub fn stage_file(&mut self, path: &Path, what: &str) -> Result<File, OutputError> {
        let here = self.check(path, what)?;
        let write_error = |source| OutputError::write(path, what, source);
        let name = path.file_name().ok_or_else(|| {
            write_error(std::io::Error::new(
                std::io::ErrorKind::InvalidInput,
                "the path names no file",
            ))
        })?;
        let dir = path.parent().unwrap_or(Path::new(""));
        self.create_dirs(dir, what)?;
        let temp = dir.join(temp_name(name));
        let file = File::options()
            .write(true)
            .create_new(true)
            .open(&temp)
            .map_err(write_error)?;
        self.staged.push(Staged {
            path: path.to_owned(),
            location: here,
            what: what.to_owned(),
            temp: Some(temp),
        });
        Ok(file)
    }

    /// The output paths staged so far, as given.
    pub fn paths(&self) -> impl Iterator<Item = &Path> {
        self.staged.iter().map(|s| s.path.as_path())
    }

    /// Renames every staged file into place, in the order staged; returns their paths.
    pub fn commit(mut self) -> Result<Vec<PathBuf>, OutputError> {
        for s in &mut self.staged {
            let temp = s.temp.take().expect("each file is renamed once");
            if let Err(source) = std::fs::rename(&temp, &s.path) {
                let _ = std::fs::remove_file(&temp);
                return Err(OutputError::write(&s.path, &s.what, source));
            }
        }
        self.created_dirs.clear();
        Ok(self.staged.iter().map(|s| s.path.clone()).collect())
    }

    /// Creates `dir` and its missing ancestors, remembering each one created.
    fn create_dirs(&mut self, dir: &Path, what: &str) -> Result<(), OutputError> {
        let missing: Vec<&Path> = dir
            .ancestors()
            .take_while(|d| !d.as_os_str().is_empty() && std::fs::symlink_metadata(d).is_err())
            .collect();
        for d in missing.into_iter().rev() {
            match std::fs::create_dir(d) {
                Ok(()) => self.created_dirs.push(d.to_owned()),
                Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => {}
                Err(source) => return Err(OutputError::write(d, what, source)),
            }
        }
        Ok(())
    }
}

impl Drop for Outputs {
    fn drop(&mut self) {
        for s in &self.staged {
            if let Some(temp) = &s.temp {
                let _ = std::fs::remove_file(temp);
            }
        }
        // Only empty directories go: `remove_dir` refuses the others.
        for d in self.created_dirs.iter().rev() {
            let _ = std::fs::remove_dir(d);
        }
    }
}

/// Writes one file atomically: [`Outputs::put`] then [`Outputs::commit`], protecting nothing.
pub fn write_file(path: &Path, what: &str, bytes: &[u8]) -> Result<(), OutputError> {
    let mut o = Outputs::new();
    o.put(path, what, bytes)?;
    o.commit().map(|_| ())
}

/// Opens `path` for appending whole lines (read and write, created if missing), refusing a
/// symbolic link or anything but a regular file there, as [`Outputs::check`] does. On Unix the
/// opened file is checked to be the one at `path`, so a link swapped in meanwhile is refused.
pub fn open_for_append(path: &Path, what: &str) -> Result<File, OutputError> {
    Outputs::new().check(path, what)?;
    let write_error = |source| OutputError::write(path, what, source);
    let file = File::options()
        .read(true)
        .write(true)
        .create(true)
        .truncate(false)
        .open(path)
        .map_err(write_error)?;
    #[cfg(unix)]
    {
        use std::os::unix::fs::MetadataExt;
        let opened = file.metadata().map_err(write_error)?;
        let here = std::fs::symlink_metadata(path).map_err(write_error)?;
        if (opened.dev(), opened.ino()) != (here.dev(), here.ino()) {
            return Err(OutputError::symlink(path, what));
        }
    }
    Ok(file)
}

/// A hidden temporary name beside `name`, unique in this process.
fn temp_name(name: &std::ffi::OsStr) -> std::ffi::OsString {
    static N: AtomicU64 = AtomicU64::new(0);
    let mut t = std::ffi::OsString::from(".");
    t.push(name);
    t.push(format!(
        ".{}-{}.tmp",
        std::process::id(),
        N.fetch_add(1, Ordering::Relaxed)
    ));
    t
}

/// Where `path` is: its directory with links and `..` resolved (as far as it exists; the rest
/// taken as written), joined with its file name, which is not resolved.
fn location(path: &Path) -> PathBuf {
    let absolute = std::path::absolute(path).unwrap_or_else(|_| path.to_owned());
    let (Some(dir), Some(name)) = (absolute.parent(), absolute.file_name()) else {
        return absolute;
    };
    // `out` stays canonical while it exists, so `..` is its real parent.
    let mut out = PathBuf::new();
    for c in dir.components() {
        match c {
            Component::ParentDir => {
                out.pop();
            }
            Component::CurDir => {}
            c => {
                out.push(c);
                if let Ok(real) = std::fs::canonicalize(&out) {
                    out = real;
                }
            }
        }
    }
    out.push(name);
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn temp_dir(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("fusebot-output-{}-{name}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    fn entries(d: &Path) -> Vec<String> {
        let mut v: Vec<String> = std::fs::read_dir(d)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        v.sort();
        v
    }

    #[test]
    fn staged_files_appear_only_on_commit() {
        let d = temp_dir("commit");
        let mut o = Outputs::new();
        o.put(&d.join("a.txt"), "a", b"new a").unwrap();
        o.put(&d.join("sub/b.txt"), "b", b"b").unwrap();
        assert!(!d.join("a.txt").exists());
        assert_eq!(o.commit().unwrap().len(), 2);
        assert_eq!(std::fs::read(d.join("a.txt")).unwrap(), b"new a");
        assert_eq!(std::fs::read(d.join("sub/b.txt")).unwrap(), b"b");
        assert_eq!(entries(&d), ["a.txt", "sub"]);
        std::fs::remove_dir_all(d).ok();
    }

    #[test]
    fn a_staged_file_written_as_it_goes_appears_on_commit_and_goes_with_a_dropped_set() {
        let d = temp_dir("stage");
        let mut o = Outputs::new();
        let mut f = o
            .stage_file(&d.join("rec/a.mcap"), "the recording")
            .unwrap();
        f.write_all(b"first ").unwrap();
        f.write_all(b"second").unwrap();
        drop(f);
        assert!(!d.join("rec/a.mcap").exists());
        o.commit().unwrap();
        assert_eq!(
            std::fs::read(d.join("rec/a.mcap")).unwrap(),
            b"first second"
        );
        let mut o = Outputs::new();
        let mut f = o
            .stage_file(&d.join("new/b.mcap"), "the recording")
            .unwrap();
        f.write_all(b"half").unwrap();
        drop(o);
        assert_eq!(entries(&d), ["rec"]);
        std::fs::remove_dir_all(d).ok();
    }

    #[test]
    fn a_dropped_set_leaves_nothing() {
        let d = temp_dir("drop");
        let mut o = Outputs::new();
        o.put(&d.join("new/deeper/a.txt"), "a", b"a").unwrap();
        let e = o.put(&d, "b", b"b").unwrap_err();
        assert!(
            matches!(
                e,
                OutputError::NotAFile {
                    kind: "directory",
                    ..
                }
            ),
            "{e}"
        );
        drop(o);
        assert!(entries(&d).is_empty(), "{:?}", entries(&d));
        std::fs::remove_dir_all(d).ok();
    }

    #[cfg(unix)]
    #[test]
    fn a_link_is_refused_and_its_target_untouched() {
        let d = temp_dir("link");
        let target = d.join("target.txt");
        std::fs::write(&target, "keep").unwrap();
        let link = d.join("out.txt");
        std::os::unix::fs::symlink(&target, &link).unwrap();
        let e = write_file(&link, "the output", b"x")
            .unwrap_err()
            .to_string();
        assert!(e.contains("out.txt") && e.contains("symbolic link"), "{e}");
        let e = open_for_append(&link, "results").unwrap_err().to_string();
        assert!(e.contains("symbolic link"), "{e}");
        assert_eq!(std::fs::read_to_string(&target).unwrap(), "keep");
        std::fs::remove_dir_all(d).ok();
    }

    #[test]
    fn inputs_and_repeated_paths_are_refused_by_location() {
        let d = temp_dir("inputs");
        std::fs::create_dir_all(d.join("scan")).unwrap();
        std::fs::write(d.join("scan/intrinsics.json"), "{}").unwrap();
        let mut o = Outputs::protecting([d.join("scan/intrinsics.json")]);
        let e = o
            .put(&d.join("scan/../scan/intrinsics.json"), "the sidecar", b"x")
            .unwrap_err();
        assert!(matches!(e, OutputError::OverwritesInput { .. }), "{e}");
        o.put(&d.join("x.json"), "the grid", b"1").unwrap();
        let e = o.put(&d.join("./x.json"), "its sidecar", b"2").unwrap_err();
        assert!(
            e.to_string().contains("the grid") && e.to_string().contains("its sidecar"),
            "{e}"
        );
        drop(o);
        assert_eq!(
            std::fs::read_to_string(d.join("scan/intrinsics.json")).unwrap(),
            "{}"
        );
        assert!(!d.join("x.json").exists());
        std::fs::remove_dir_all(d).ok();
    }
}
