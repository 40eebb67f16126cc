//! Helpers shared by the CLI integration tests.
#![allow(dead_code)] // each test binary uses its own subset

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::atomic::{AtomicUsize, Ordering};

/// Runs the `fusebot` binary built for these tests.
pub fn fusebot(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_fusebot"))
        .args(args)
        .output()
        .expect("run fusebot")
}

/// The GG-CNN weights the tests use: `$FUSEBOT_MODELS`, else `shared/models` beside any
/// ancestor of this crate (the `shared/` folder next to the repository); `None` without them.
pub fn test_weights() -> Option<PathBuf> {
    let env = std::env::var_os("FUSEBOT_MODELS").map(PathBuf::from);
    let beside = Path::new(env!("CARGO_MANIFEST_DIR")).ancestors();
    fusebot_core::vision::first_weights(
        env.into_iter()
            .chain(beside.map(|a| a.join("shared/models"))),
    )
}

/// The arguments of a one-trial bench run (one largest-first trial of table3, scene `seed`)
/// into `out`, quiet and without step logs, with `extra` options after them.
pub fn one_trial_bench<'a>(out: &'a Path, seed: &'a str, extra: &[&'a str]) -> Vec<&'a str> {
    let mut args = vec![
        "bench",
        "table3",
        "--trials",
        "1",
        "--seed",
        seed,
        "--out",
        out.to_str().unwrap(),
        "--jobs",
        "1",
        "--quiet",
        "--no-logs",
        "--policies",
        "largest-first",
    ];
    args.extend(extra);
    args
}

/// The records of `DIR/results.jsonl`, in file order.
pub fn records(dir: &Path) -> Vec<serde_json::Value> {
    std::fs::read_to_string(dir.join("results.jsonl"))
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect()
}

/// `fusebot bench merge INPUTS... --out OUT`.
pub fn bench_merge(inputs: &[&Path], out: &Path) -> Output {
    let mut args = vec!["bench", "merge"];
    args.extend(inputs.iter().map(|p| p.to_str().unwrap()));
    args.extend(["--out", out.to_str().unwrap()]);
    fusebot(&args)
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
