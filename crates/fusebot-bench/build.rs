//! Records the commit the simulator was built from (`FUSEBOT_COMMIT`, short hash or
//! `"unknown"` outside a git checkout), so every benchmark record can name it. A build from a
//! checkout whose tracked sources (`crates/`, `models/`, the workspace's `Cargo.toml` and
//! `Cargo.lock`) differ from that commit gets `-dirty` after the hash: its records were not
//! made by the commit alone.

use std::path::PathBuf;
use std::process::Command;

fn git(args: &[&str]) -> Option<String> {
    let out = Command::new("git").args(args).output().ok()?;
    if !out.status.success() {
        return None;
    }
    let text = String::from_utf8(out.stdout).ok()?;
    let text = text.trim();
    (!text.is_empty()).then(|| text.to_owned())
}

fn main() {
    let commit = match git(&["rev-parse", "--short=12", "HEAD"]) {
        Some(hash) => {
            let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..");
            let sources = ["crates", "models", "Cargo.toml", "Cargo.lock"].map(|p| root.join(p));
            for p in &sources {
                println!("cargo:rerun-if-changed={}", p.display());
            }
            let mut args = vec!["status", "--porcelain", "--untracked-files=no", "--"];
            let paths: Vec<String> = sources.iter().map(|p| p.display().to_string()).collect();
            args.extend(paths.iter().map(String::as_str));
            // `None` is a clean tree (git prints nothing) or a failed status (left unmarked).
            match git(&args) {
                Some(_) => format!("{hash}-dirty"),
                None => hash,
            }
        }
        None => "unknown".into(),
    };
    println!("cargo:rustc-env=FUSEBOT_COMMIT={commit}");
    // Rebuild when HEAD moves: HEAD itself (a branch switch) and the branch it names (a commit).
    if let Some(dir) = git(&["rev-parse", "--git-dir"]) {
        println!(
            "cargo:rerun-if-changed={}",
            PathBuf::from(&dir).join("HEAD").display()
        );
    }
    if let (Some(common), Some(head_ref)) = (
        git(&["rev-parse", "--git-common-dir"]),
        git(&["symbolic-ref", "-q", "HEAD"]),
    ) {
        // Only files that exist: cargo takes a missing one for a changed one and would rebuild
        // on every run (a fresh clone has its branch in `packed-refs` or in a loose file, and
        // not always both). A commit rewrites the loose file, `git pack-refs` removes it.
        let common = PathBuf::from(common);
        for file in [common.join(&head_ref), common.join("packed-refs")] {
            if file.exists() {
                println!("cargo:rerun-if-changed={}", file.display());
            }
        }
    }
    println!("cargo:rerun-if-changed=build.rs");
}
