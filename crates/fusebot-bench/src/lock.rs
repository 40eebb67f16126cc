//! The output directory's lock: one `fusebot bench` run at a time per `--out`.
//!
//! The lock is the file `OUT/.lock`, created with `create_new` (so exactly one process makes
//! it) and holding the holder's PID and start time as JSON,
//! `{"pid": 12345, "started_unix_s": 1797500000}`. [`OutLock`] removes it when dropped: at the
//! end of the run, on an error and on a panic; a run killed outright (a signal) leaves it
//! behind, and the next run takes over a lock whose PID no longer runs (Linux: no
//! `/proc/PID`), reporting the stale holder ([`OutLock::taken_over`]).

use crate::error::BenchError;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::{SystemTime, UNIX_EPOCH};

/// The lock file's name inside the output directory.
pub const LOCK_FILE: &str = ".lock";

/// Who holds (or held) a lock, as its file says.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct LockHolder {
    /// The holder's process id.
    pub pid: u32,
    /// When it took the lock, seconds since the Unix epoch (`None` if the file does not say).
    pub started_unix_s: Option<u64>,
}

impl std::fmt::Display for LockHolder {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "pid {}", self.pid)?;
        if let Some(t) = self.started_unix_s {
            let now = now_unix_s();
            write!(f, ", started {} s ago", now.saturating_sub(t))?;
        }
        Ok(())
    }
}

/// An exclusive lock on an output directory, held until dropped.
#[derive(Debug)]
pub struct OutLock {
    path: PathBuf,
    taken_over: Option<LockHolder>,
}

impl OutLock {
    /// Locks `dir` (created if missing) for this process. Fails with [`BenchError::Locked`]
    /// when a live process holds it, or when the lock file cannot be read as a holder (another
    /// run may be writing it); a lock whose process no longer runs is taken over.
    pub fn acquire(dir: &Path) -> Result<Self, BenchError> {
        std::fs::create_dir_all(dir).map_err(|source| BenchError::Io {
            path: dir.to_owned(),
            action: "create",
            source,
        })?;
        let path = dir.join(LOCK_FILE);
        let mut taken_over = None;
        // Twice at most: once more after removing a stale lock, in case another run took it
        // in between.
        for _ in 0..2 {
            match std::fs::OpenOptions::new()
                .write(true)
                .create_new(true)
                .open(&path)
            {
                Ok(mut file) => {
                    let text = format!(
                        "{{\"pid\": {}, \"started_unix_s\": {}}}\n",
                        std::process::id(),
                        now_unix_s()
                    );
                    if let Err(source) = file
                        .write_all(text.as_bytes())
                        .and_then(|()| file.sync_all())
                    {
                        // Not left behind half-written: it would name no holder.
                        let _ = std::fs::remove_file(&path);
                        return Err(BenchError::Io {
                            path,
                            action: "write",
                            source,
                        });
                    }
                    return Ok(Self { path, taken_over });
                }
                Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => {
                    let holder = read_holder(&path);
                    match holder {
                        Some(h) if !process_is_alive(h.pid) => {
                            match std::fs::remove_file(&path) {
                                Ok(()) => {}
                                Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
                                Err(source) => {
                                    return Err(BenchError::Io {
                                        path,
                                        action: "remove the stale lock",
                                        source,
                                    });
                                }
                            }
                            taken_over = Some(h);
                        }
                        _ => return Err(BenchError::Locked { path, holder }),
                    }
                }
                Err(source) => {
                    return Err(BenchError::Io {
                        path,
                        action: "create",
                        source,
                    });
                }
            }
        }
        let holder = read_holder(&path);
        Err(BenchError::Locked { path, holder })
    }

    /// The lock file.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// The holder of the stale lock this one replaced, if any (its process no longer ran).
    pub fn taken_over(&self) -> Option<LockHolder> {
        self.taken_over
    }
}

impl Drop for OutLock {
    /// Removes the lock file, unless it no longer names this process (someone removed it by
    /// hand and another run took the directory).
    fn drop(&mut self) {
        if read_holder(&self.path).is_some_and(|h| h.pid == std::process::id()) {
            let _ = std::fs::remove_file(&self.path);
        }
    }
}

/// The holder a lock file names, `None` if it cannot be read or has no `pid`.
fn read_holder(path: &Path) -> Option<LockHolder> {
    let text = std::fs::read_to_string(path).ok()?;
    let v: serde_json::Value = serde_json::from_str(&text).ok()?;
    let pid = u32::try_from(v.get("pid")?.as_u64()?).ok()?;
    Some(LockHolder {
        pid,
        started_unix_s: v.get("started_unix_s").and_then(serde_json::Value::as_u64),
    })
}

/// Whether process `pid` runs. On Linux, whether `/proc/PID` exists; elsewhere it is assumed
/// to run (a stale lock is then removed by hand).
fn process_is_alive(pid: u32) -> bool {
    if cfg!(target_os = "linux") {
        pid != 0 && Path::new("/proc").join(pid.to_string()).exists()
    } else {
        true
    }
}

fn now_unix_s() -> u64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map_or(0, |d| d.as_secs())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn temp(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("fusebot-lock-{}-{name}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        d
    }

    /// A fresh directory named after `name` whose lock file holds `text`.
    fn locked_by_hand(name: &str, text: &str) -> PathBuf {
        let dir = temp(name);
        std::fs::create_dir_all(&dir).unwrap();
        std::fs::write(dir.join(LOCK_FILE), text).unwrap();
        dir
    }

    #[test]
    fn a_second_lock_on_the_same_directory_is_refused_until_the_first_is_dropped() {
        let dir = temp("twice");
        let first = OutLock::acquire(&dir).unwrap();
        assert!(first.taken_over().is_none());
        let err = OutLock::acquire(&dir).unwrap_err();
        let BenchError::Locked { path, holder } = &err else {
            panic!("{err}");
        };
        assert_eq!(path, &dir.join(LOCK_FILE));
        assert_eq!(holder.map(|h| h.pid), Some(std::process::id()));
        drop(first);
        assert!(!dir.join(LOCK_FILE).exists());
        drop(OutLock::acquire(&dir).unwrap());
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn a_lock_of_a_dead_process_is_taken_over() {
        let dir = locked_by_hand("stale", "{\"pid\": 999999999}");
        let lock = OutLock::acquire(&dir).unwrap();
        assert_eq!(lock.taken_over().map(|h| h.pid), Some(999_999_999));
        assert_eq!(read_holder(lock.path()).unwrap().pid, std::process::id());
        drop(lock);
        assert!(!dir.join(LOCK_FILE).exists());
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn an_unreadable_lock_file_is_held() {
        let dir = locked_by_hand("garbled", "");
        let err = OutLock::acquire(&dir).unwrap_err();
        assert!(
            matches!(err, BenchError::Locked { holder: None, .. }),
            "{err}"
        );
        assert!(dir.join(LOCK_FILE).exists());
        let _ = std::fs::remove_dir_all(&dir);
    }
}
