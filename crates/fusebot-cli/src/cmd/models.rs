//! Where the binary finds the GG-CNN weights (the library only loads a path it is given).
//!
//! In order: a place named explicitly (`--models`, else the run configuration's
//! `perception.weights`), else `$FUSEBOT_MODELS`, else the default: the per-user models
//! directory where `fusebot models fetch` puts them ([`user_models_dir`]:
//! `$XDG_DATA_HOME/fusebot/models`, by default `~/.local/share/fusebot/models` on Linux), then a
//! `shared/models` folder beside the current directory or any of its parents, then beside the
//! directory of the `fusebot` executable or any of its parents (a checkout's
//! `target/release/fusebot` finds the `shared/` folder next to the checkout). A place that is
//! named but holds no weights is an error, never a quiet fall-through to the next. Every
//! message about missing weights names the command that fetches them ([`FETCH_COMMAND`]).

use crate::exit::BadInput;
pub use fusebot_core::vision::weights::user_models_dir;
use fusebot_core::vision::weights::{WEIGHTS_FILE, first_weights, weights_in};
use std::path::{Path, PathBuf};

/// The environment variable naming the models directory (or the weights file itself).
pub const MODELS_ENV: &str = "FUSEBOT_MODELS";

/// The command that downloads the GG-CNN weights into the per-user models directory.
pub const FETCH_COMMAND: &str = "fusebot models fetch ggcnn-cornell";

/// The outcome of the search.
#[derive(Debug, Clone, PartialEq)]
pub enum Weights {
    /// The weights file.
    Found(PathBuf),
    /// Nothing was named and the default places hold no weights; what was searched, for the
    /// message.
    NotFound(String),
}

/// The folders the default search starts from (each and its parents get `shared/models`).
fn default_roots() -> Vec<PathBuf> {
    let cwd = std::env::current_dir().ok();
    let exe = std::env::current_exe()
        .ok()
        .and_then(|e| e.parent().map(Path::to_owned));
    let mut roots: Vec<PathBuf> = cwd.into_iter().collect();
    roots.extend(exe.filter(|e| !roots.contains(e)));
    roots
}

/// The directory `fusebot models fetch --dir` would fill for a named place: the place, or the
/// folder of a named `.safetensors` file.
fn fetch_dir(place: &Path) -> &Path {
    match place.parent() {
        Some(parent) if place.extension().is_some_and(|e| e == "safetensors") => parent,
        _ => place,
    }
}

/// Finds the weights: `explicit` (with how it was named, e.g. `"--models"`) first, then
/// [`MODELS_ENV`], then the default places (see the module docs).
pub fn find_weights(explicit: Option<(&Path, &str)>) -> Result<Weights, BadInput> {
    let env = std::env::var_os(MODELS_ENV).filter(|p| !p.is_empty());
    let named = explicit
        .map(|(p, how)| (p.to_owned(), how.to_owned()))
        .or_else(|| env.map(|p| (PathBuf::from(p), format!("${MODELS_ENV}"))));
    if let Some((place, how)) = named {
        let file = weights_in(&place);
        return if file.is_file() {
            Ok(Weights::Found(file))
        } else {
            Err(BadInput(format!(
                "{}: no GG-CNN weights here (named by {how}; expected {WEIGHTS_FILE} in a models \
                 directory, or the file itself; `{FETCH_COMMAND} --dir {}` puts them there)",
                file.display(),
                fetch_dir(&place).display()
            )))
        };
    }
    let user = user_models_dir();
    let roots = default_roots();
    let places = user.iter().cloned().chain(
        roots
            .iter()
            .flat_map(|r| r.ancestors().map(|a| a.join("shared/models"))),
    );
    Ok(match first_weights(places) {
        Some(file) => Weights::Found(file),
        None => Weights::NotFound(format!(
            "--models and ${MODELS_ENV} not set, no {WEIGHTS_FILE} in {}, and no \
             shared/models/{WEIGHTS_FILE} beside {} or any of their parents; `{FETCH_COMMAND}` \
             downloads them",
            user.as_deref().map_or_else(
                || "the per-user models directory (this platform has none)".to_owned(),
                |u| u.display().to_string()
            ),
            roots
                .iter()
                .map(|r| r.display().to_string())
                .collect::<Vec<_>>()
                .join(" or ")
        )),
    })
}

/// [`find_weights`] when the weights are required: not finding them is bad input that says
/// where the search looked and how to choose the analytic model instead.
pub fn require_weights(explicit: Option<(&Path, &str)>) -> Result<PathBuf, BadInput> {
    match find_weights(explicit)? {
        Weights::Found(file) => Ok(file),
        Weights::NotFound(looked) => Err(BadInput(format!(
            "the GG-CNN grasp model was asked for but its weights were not found ({looked}): \
             run `{FETCH_COMMAND}`, pass --models DIR, set {MODELS_ENV}, or use the analytic \
             model (--analytic, or perception.grasp_model = \"analytic\" in the run \
             configuration)"
        ))),
    }
}
