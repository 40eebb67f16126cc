//! The model manifest: what `fusebot models` can fetch, from where, in which format, and the
//! SHA-256 hashes known for it.
//!
//! The built-in manifest is `models/manifest.toml`, compiled into the binary. `--manifest
//! FILE`, else `$FUSEBOT_MODEL_MANIFEST`, replaces it (a mirror, or the tests' loopback
//! server). A hash the project does not know is left out, never guessed; every entry pins at
//! least one of `download_sha256` (the bytes downloaded) and `sha256` (the file written).

use crate::exit::BadInput;
use serde::Deserialize;
use std::path::Path;

/// The environment variable naming a manifest to use instead of the built-in one.
pub const MANIFEST_ENV: &str = "FUSEBOT_MODEL_MANIFEST";

/// The built-in manifest.
const BUILTIN: &str = include_str!("../../../../models/manifest.toml");

/// The largest manifest file read, bytes.
const MAX_MANIFEST_BYTES: u64 = 1 << 20;

/// The default download limit of an entry without `max_bytes`: 1 GiB.
pub const DEFAULT_MAX_BYTES: u64 = 1 << 30;

/// The publisher's format of a model file.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum SourceFormat {
    /// A `torch.save` zip checkpoint (a state_dict or a whole module), converted to
    /// safetensors ([`fusebot_core::io::torch`]).
    Torch,
    /// A safetensors file of float32 tensors, used as downloaded.
    Safetensors,
}

impl SourceFormat {
    /// How `models list` names it.
    pub fn describe(self) -> &'static str {
        match self {
            SourceFormat::Torch => "torch.save checkpoint (zip), converted to safetensors",
            SourceFormat::Safetensors => "safetensors, used as downloaded",
        }
    }
}

/// One model the manifest offers.
#[derive(Debug, Clone, PartialEq, Eq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ModelEntry {
    /// The name `fusebot models fetch` takes (lowercase letters, digits, `-`, `_`, `.`).
    pub name: String,
    /// One line on what it is.
    #[serde(default)]
    pub description: String,
    /// The publisher's address (`http://` or `https://`).
    pub url: String,
    /// The publisher's format.
    pub format: SourceFormat,
    /// The file name written into the models directory.
    pub file: String,
    /// SHA-256 (lowercase hex) of the bytes downloaded, when known.
    pub download_sha256: Option<String>,
    /// SHA-256 (lowercase hex) of the file written (after conversion), when known.
    pub sha256: Option<String>,
    /// The most bytes downloaded before the fetch gives up (default [`DEFAULT_MAX_BYTES`]).
    pub max_bytes: Option<u64>,
    /// The licence of the weights, shown by `models list`.
    #[serde(default)]
    pub licence: String,
}

impl ModelEntry {
    /// The download limit, bytes.
    pub fn max_bytes(&self) -> u64 {
        self.max_bytes.unwrap_or(DEFAULT_MAX_BYTES)
    }
}

/// The models on offer, in the manifest's order.
#[derive(Debug, Clone, PartialEq, Eq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Manifest {
    /// The entries (`[[model]]` tables).
    #[serde(rename = "model", default)]
    pub models: Vec<ModelEntry>,
    /// Where it was read from, for messages (not a field of the file).
    #[serde(skip)]
    pub source: String,
}

impl Manifest {
    /// The manifest to use: `explicit` (from `--manifest`), else [`MANIFEST_ENV`], else the
    /// built-in one.
    pub fn load(explicit: Option<&Path>) -> Result<Self, BadInput> {
        let env = std::env::var_os(MANIFEST_ENV).filter(|p| !p.is_empty());
        let path = explicit.map(Path::to_owned).or(env.map(Into::into));
        let Some(path) = path else {
            return Self::parse(BUILTIN, "the built-in manifest (models/manifest.toml)");
        };
        let what = path.display().to_string();
        let size = std::fs::metadata(&path)
            .map_err(|e| BadInput(format!("{what}: cannot read the model manifest: {e}")))?
            .len();
        if size > MAX_MANIFEST_BYTES {
            return Err(BadInput(format!(
                "{what}: {size} bytes, more than the {MAX_MANIFEST_BYTES} a manifest may hold"
            )));
        }
        let text = std::fs::read_to_string(&path)
            .map_err(|e| BadInput(format!("{what}: cannot read the model manifest: {e}")))?;
        Self::parse(&text, &what)
    }

    /// Parses and checks a manifest; `source` names it in errors.
    pub fn parse(text: &str, source: &str) -> Result<Self, BadInput> {
        let mut m: Manifest = toml::from_str(text)
            .map_err(|e| BadInput(format!("{source}: not a model manifest: {e}")))?;
        m.source = source.to_owned();
        let mut names = std::collections::HashSet::new();
        for (i, e) in m.models.iter().enumerate() {
            let field = |f: &str, v: &str, why: &str| {
                BadInput(format!("{source}: field `model[{i}].{f}` = {v:?}: {why}"))
            };
            let name_ok = !e.name.is_empty()
                && e.name
                    .chars()
                    .all(|c| c.is_ascii_lowercase() || c.is_ascii_digit() || "-_.".contains(c));
            if !name_ok {
                return Err(field(
                    "name",
                    &e.name,
                    "lowercase letters, digits, -, _ and .",
                ));
            }
            if !names.insert(e.name.as_str()) {
                return Err(field("name", &e.name, "named twice"));
            }
            if !(e.url.starts_with("http://") || e.url.starts_with("https://")) {
                return Err(field("url", &e.url, "an http:// or https:// address"));
            }
            let file_ok = !e.file.is_empty()
                && !e.file.starts_with('.')
                && !e.file.contains(['/', '\\'])
                && e.file.ends_with(".safetensors");
            if !file_ok {
                return Err(field(
                    "file",
                    &e.file,
                    "a plain file name ending in .safetensors (no folder, not hidden)",
                ));
            }
            for (f, h) in [
                ("download_sha256", &e.download_sha256),
                ("sha256", &e.sha256),
            ] {
                if let Some(h) = h
                    && !(h.len() == 64 && h.chars().all(|c| matches!(c, '0'..='9' | 'a'..='f')))
                {
                    return Err(field(f, h, "64 lowercase hexadecimal digits"));
                }
            }
            if e.download_sha256.is_none() && e.sha256.is_none() {
                return Err(field(
                    "sha256",
                    "<missing>",
                    "no hash is pinned: give download_sha256, sha256 or both",
                ));
            }
            if e.format == SourceFormat::Safetensors
                && let (Some(a), Some(b)) = (&e.download_sha256, &e.sha256)
                && a != b
            {
                return Err(field(
                    "sha256",
                    b,
                    "a safetensors file is used as downloaded, so it must equal download_sha256",
                ));
            }
            if e.max_bytes == Some(0) {
                return Err(field("max_bytes", "0", "at least 1"));
            }
        }
        Ok(m)
    }

    /// The entry named `name`; an unknown name lists the known ones.
    pub fn get(&self, name: &str) -> Result<&ModelEntry, BadInput> {
        self.models.iter().find(|e| e.name == name).ok_or_else(|| {
            let known: Vec<&str> = self.models.iter().map(|e| e.name.as_str()).collect();
            BadInput(format!(
                "no model named {name:?} in {} (it has: {})",
                self.source,
                if known.is_empty() {
                    "none".to_owned()
                } else {
                    known.join(", ")
                }
            ))
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_builtin_manifest_pins_the_reference_weights() {
        let m = Manifest::load(None).unwrap();
        let e = m.get("ggcnn-cornell").unwrap();
        assert_eq!(e.format, SourceFormat::Torch);
        assert_eq!(e.file, fusebot_core::vision::weights::WEIGHTS_FILE);
        assert_eq!(
            e.sha256.as_deref(),
            Some("e0a7e7e55b7d05f4089c9dcc6f9e3aa44ef7cec7427b208317c052057d8c6858")
        );
        // The publisher's own bytes were never hashed here: nothing is made up.
        assert_eq!(e.download_sha256, None);
        assert!(e.url.contains("9c1d1f11e74779ed0fe025a8a1785310614c0ea9"));
    }

    fn entry(extra: &str) -> String {
        format!(
            "[[model]]\nname = \"m\"\nurl = \"http://127.0.0.1:1/m\"\nformat = \"torch\"\n\
             file = \"m.safetensors\"\n{extra}\n"
        )
    }

    #[test]
    fn bad_entries_are_refused_by_field() {
        let h = "0".repeat(64);
        for (extra, field) in [
            (String::new(), "sha256"),
            (format!("sha256 = \"{}\"", "A".repeat(64)), "sha256"),
            (
                format!("download_sha256 = \"{}\"", &h[..10]),
                "download_sha256",
            ),
            (format!("sha256 = \"{h}\"\nmax_bytes = 0"), "max_bytes"),
            (format!("sha256 = \"{h}\"\nsize = 3"), "unknown field"),
        ] {
            let e = Manifest::parse(&entry(&extra), "t.toml").unwrap_err().0;
            assert!(e.contains(field), "{extra}: {e}");
        }
        let ok = entry(&format!("sha256 = \"{h}\""));
        assert!(Manifest::parse(&ok, "t.toml").is_ok());
        for (from, to, field) in [
            ("name = \"m\"", "name = \"M/\"", "name"),
            ("http://127.0.0.1:1/m", "ftp://x/m", "url"),
            ("\"m.safetensors\"", "\"../m.safetensors\"", "file"),
            ("\"m.safetensors\"", "\"m.pt\"", "file"),
        ] {
            let e = Manifest::parse(&ok.replace(from, to), "t.toml")
                .unwrap_err()
                .0;
            assert!(e.contains(&format!("model[0].{field}")), "{to}: {e}");
        }
        let twice = format!("{ok}{ok}");
        assert!(
            Manifest::parse(&twice, "t.toml")
                .unwrap_err()
                .0
                .contains("twice")
        );
        let m = Manifest::parse(&ok, "t.toml").unwrap();
        assert!(m.get("x").unwrap_err().0.contains("it has: m"));
    }
}
