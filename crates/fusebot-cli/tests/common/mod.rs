//! Helpers shared by the CLI integration tests.
#![allow(dead_code)] // each test binary uses its own subset

use std::path::PathBuf;
use std::process::{Command, Output};
use std::sync::atomic::{AtomicUsize, Ordering};

/// Runs the `fusebot` binary built for these tests.
pub fn fusebot(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_fusebot"))
        .args(args)
        .output()
        .expect("run fusebot")
}

/// A new, empty directory under the system's temp dir, unique per process and call.
pub fn fresh_dir(name: &str) -> PathBuf {
    static N: AtomicUsize = AtomicUsize::new(0);
    let d = std::env::temp_dir().join(format!(
        "fusebot-cli-{}-{}-{name}",
        std::process::id(),
        N.fetch_add(1, Ordering::Relaxed)
    ));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// `fusebot example --out DIR/scan` into a fresh directory named after `name`; returns the scan.
pub fn example_scan(name: &str) -> PathBuf {
    let root = fresh_dir(name);
    let scan = root.join("scan");
    let out = fusebot(&["example", "--out", scan.to_str().unwrap()]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    scan
}

/// Writes a scan directory of `observations` with `config`, no catalog and no tags.
pub fn write_plain_scan(
    dir: &std::path::Path,
    config: &fusebot_core::io::ScanConfig,
    observations: &[fusebot_core::Observation],
) {
    fusebot_core::io::write_scan(
        dir,
        &fusebot_core::io::ScanContents {
            config,
            observations,
            catalog: &fusebot_core::Catalog::new(),
            tags: None,
        },
    )
    .unwrap();
}
