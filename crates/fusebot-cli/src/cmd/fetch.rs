//! `fusebot models list` and `fusebot models fetch NAME [--dir DIR]`: the weights a user can
//! get, from their publisher's address, verified, converted to the format the library reads,
//! and put where the weights search ([`super::models`]) looks by default.
//!
//! A fetch holds the download in memory (at most the entry's `max_bytes`), checks the
//! download's SHA-256 when the manifest pins it, converts it (a `torch.save` checkpoint to
//! safetensors, [`fusebot_core::io::torch`] and [`fusebot_core::io::safetensors`]; a
//! safetensors file is only checked to be one), checks the written file's SHA-256 when pinned,
//! and only then writes the file (atomically, [`Outputs`]). A refused fetch writes nothing: no
//! partial or unverified file is ever left in the models directory.

use super::download::{self, DownloadError, sha256_hex};
use super::manifest::{Manifest, ModelEntry, SourceFormat};
use super::models::user_models_dir;
use crate::exit::BadInput;
use clap::{Parser, Subcommand};
use fusebot_core::io::Outputs;
use fusebot_core::io::{safetensors, torch};
use std::path::{Path, PathBuf};

/// `fusebot models`.
#[derive(Debug, Parser)]
pub struct Args {
    #[command(subcommand)]
    command: ModelsCommand,
    /// A model manifest (TOML) to use instead of the built-in one (default:
    /// $FUSEBOT_MODEL_MANIFEST, else the built-in models/manifest.toml).
    #[arg(long, global = true, value_name = "FILE")]
    manifest: Option<PathBuf>,
}

#[derive(Debug, Subcommand)]
enum ModelsCommand {
    /// The models that can be fetched: address, format, pinned hashes, and whether each is
    /// installed.
    List(ListArgs),
    /// Download a model, verify its SHA-256, convert it to safetensors, and put it in the
    /// models directory.
    Fetch(FetchArgs),
}

#[derive(Debug, Parser)]
struct ListArgs {
    /// The models directory to report on (default: the per-user one, where fetch puts them).
    #[arg(long, value_name = "DIR")]
    dir: Option<PathBuf>,
}

#[derive(Debug, Parser)]
struct FetchArgs {
    /// The model's name (see `fusebot models list`), e.g. ggcnn-cornell.
    name: String,
    /// Where to put it (default: the per-user models directory, which the weights search reads
    /// after --models and $FUSEBOT_MODELS).
    #[arg(long, value_name = "DIR")]
    dir: Option<PathBuf>,
    /// Download again even when a verified copy is already there.
    #[arg(long)]
    force: bool,
}

/// Why a fetch was refused after the download started; every variant names the address.
#[derive(Debug, thiserror::Error)]
pub enum FetchError {
    /// The transfer failed.
    #[error(transparent)]
    Download(#[from] DownloadError),
    /// A hash the manifest pins does not match.
    #[error(
        "{url}: SHA-256 of the {what} is {got}, but the manifest pins {expected}: refused, \
         nothing written"
    )]
    Hash {
        /// The address.
        url: String,
        /// `downloaded file` or `converted file`.
        what: &'static str,
        /// The pinned hash.
        expected: String,
        /// The hash of what came.
        got: String,
    },
    /// What came is not a file of the manifest's format.
    #[error(
        "{url}: the downloaded file is not a {format} file: {reason}; refused, nothing written"
    )]
    Convert {
        /// The address.
        url: String,
        /// The expected format.
        format: &'static str,
        /// Why it does not read as one.
        reason: String,
    },
}

/// Runs `fusebot models`.
pub fn run(a: Args) -> anyhow::Result<()> {
    let manifest = Manifest::load(a.manifest.as_deref())?;
    match a.command {
        ModelsCommand::List(l) => list(&manifest, l),
        ModelsCommand::Fetch(f) => fetch(&manifest, f),
    }
}

/// The models directory: `--dir`, else the per-user one.
fn models_dir(dir: Option<PathBuf>) -> Result<PathBuf, BadInput> {
    dir.or_else(user_models_dir).ok_or_else(|| {
        BadInput(
            "this platform has no per-user data directory (no home directory?): pass --dir DIR"
                .into(),
        )
    })
}

/// What is at `path`: `None` if nothing, else the file's SHA-256.
fn installed_hash(path: &Path) -> Option<String> {
    let meta = std::fs::symlink_metadata(path).ok()?;
    if !meta.is_file() {
        return Some("(not a regular file)".into());
    }
    std::fs::read(path).ok().map(|b| sha256_hex(&b))
}

fn list(manifest: &Manifest, a: ListArgs) -> anyhow::Result<()> {
    let dir = models_dir(a.dir)?;
    println!("manifest: {}", manifest.source);
    println!("models directory: {}", dir.display());
    for e in &manifest.models {
        println!();
        println!("{}  {}", e.name, e.description);
        println!("  url:       {}", e.url);
        println!("  format:    {}", e.format.describe());
        println!("  writes:    {}", e.file);
        let pin = |h: &Option<String>, none: &str| match h {
            Some(h) => format!("{h} (pinned)"),
            None => format!("not pinned ({none})"),
        };
        println!(
            "  download:  sha256 {}",
            pin(
                &e.download_sha256,
                if e.sha256.is_some() {
                    "not known; the converted file's hash is checked"
                } else {
                    "not known"
                }
            )
        );
        println!(
            "  converted: sha256 {}",
            pin(&e.sha256, "not known; the download's hash is checked")
        );
        if !e.licence.is_empty() {
            println!("  licence:   {}", e.licence);
        }
        let target = dir.join(&e.file);
        let state = match (installed_hash(&target), &e.sha256) {
            (None, _) => format!("not installed (fusebot models fetch {})", e.name),
            (Some(got), Some(want)) if &got == want => format!("{} (verified)", target.display()),
            (Some(got), Some(_)) => format!(
                "{} (sha256 {got} differs from the pinned one: fetch again with --force)",
                target.display()
            ),
            (Some(got), None) => format!("{} (sha256 {got})", target.display()),
        };
        println!("  installed: {state}");
    }
    Ok(())
}

fn fetch(manifest: &Manifest, a: FetchArgs) -> anyhow::Result<()> {
    let entry = manifest.get(&a.name)?;
    let dir = models_dir(a.dir)?;
    let target = dir.join(&entry.file);
    if !a.force
        && let (Some(got), Some(want)) = (installed_hash(&target), &entry.sha256)
        && &got == want
    {
        println!(
            "{}: already there and verified (sha256 {got}); --force fetches it again",
            target.display()
        );
        return Ok(());
    }
    let mut out = Outputs::new();
    // Refuse an unwritable target (a link, a directory) before downloading.
    out.check(&target, "model weights")?;
    eprintln!("fetching {} from {}", entry.name, entry.url);
    let mut bytes = Vec::new();
    let got = download::download(&entry.url, entry.max_bytes(), &mut bytes)?;
    let (converted, tensors) = convert(entry, &bytes, &got.sha256)?;
    let converted_sha = sha256_hex(&converted);
    if let Some(want) = &entry.sha256
        && &converted_sha != want
    {
        return Err(FetchError::Hash {
            url: entry.url.clone(),
            what: "converted file",
            expected: want.clone(),
            got: converted_sha,
        }
        .into());
    }
    out.put(&target, "model weights", &converted)?;
    out.commit()?;
    println!(
        "{}: {} tensors, sha256 {converted_sha}{}",
        target.display(),
        tensors,
        if entry.sha256.is_some() {
            " (verified)"
        } else {
            ""
        }
    );
    println!(
        "  from {} ({} bytes, sha256 {}{})",
        entry.url,
        got.bytes,
        got.sha256,
        if entry.download_sha256.is_some() {
            ", verified"
        } else {
            ", not pinned"
        }
    );
    Ok(())
}

/// Checks the download's pinned hash and converts it: the file to write and its tensor count.
fn convert(
    entry: &ModelEntry,
    bytes: &[u8],
    download_sha: &str,
) -> Result<(Vec<u8>, usize), FetchError> {
    if let Some(want) = &entry.download_sha256
        && download_sha != want
    {
        return Err(FetchError::Hash {
            url: entry.url.clone(),
            what: "downloaded file",
            expected: want.clone(),
            got: download_sha.to_owned(),
        });
    }
    let refused = |format, reason: String| FetchError::Convert {
        url: entry.url.clone(),
        format,
        reason,
    };
    match entry.format {
        SourceFormat::Torch => {
            let tensors = torch::read_checkpoint(bytes)
                .map_err(|e| refused("PyTorch checkpoint", e.to_string()))?;
            if tensors.is_empty() {
                return Err(refused("PyTorch checkpoint", "it holds no tensors".into()));
            }
            let written = safetensors::write(&tensors)
                .map_err(|e| refused("PyTorch checkpoint", e.to_string()))?;
            Ok((written, tensors.len()))
        }
        SourceFormat::Safetensors => {
            let tensors =
                safetensors::read(bytes).map_err(|e| refused("safetensors", e.to_string()))?;
            Ok((bytes.to_vec(), tensors.len()))
        }
    }
}
