//! Where the GG-CNN weights of a caller-named place are: the file [`WEIGHTS_FILE`] of a models
//! directory, or a weights file itself. Nothing is searched: the caller lists the places in its
//! own order of preference (the `fusebot` binary: `--models`, `$FUSEBOT_MODELS`, the per-user
//! models directory, `shared/models` beside its checkout) and [`super::ggcnn::GgCnn::load`]
//! loads the file found.

use std::path::{Path, PathBuf};

/// The file name of the weights inside a models directory.
pub const WEIGHTS_FILE: &str = "ggcnn_cornell.safetensors";

/// The weights file of `dir_or_file`: [`WEIGHTS_FILE`] inside it when it is a directory, else
/// the path itself. Nothing is searched; the file may not exist.
pub fn weights_in(dir_or_file: &Path) -> PathBuf {
    if dir_or_file.is_dir() {
        dir_or_file.join(WEIGHTS_FILE)
    } else {
        dir_or_file.to_owned()
    }
}

/// The per-user models directory, where `fusebot models fetch` puts the weights and where the
/// command and the Python package look after a place named explicitly and `$FUSEBOT_MODELS`:
/// `fusebot/models` in the platform's per-user data directory (`$XDG_DATA_HOME`, else
/// `~/.local/share`, on Linux; `~/Library/Application Support` on macOS; `%APPDATA%` on
/// Windows). `None` when the platform has none (no home directory).
pub fn user_models_dir() -> Option<PathBuf> {
    dirs::data_dir().map(|d| d.join("fusebot").join("models"))
}

/// The weights file of the first of `places` (models directories or weights files, in the
/// caller's order of preference) that holds one ([`weights_in`]); `None` if none does.
pub fn first_weights(places: impl IntoIterator<Item = PathBuf>) -> Option<PathBuf> {
    places
        .into_iter()
        .map(|p| weights_in(&p))
        .find(|f| f.is_file())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_directory_names_its_weights_file_and_a_file_itself() {
        let dir = std::env::temp_dir().join(format!("fusebot-weights-{}", std::process::id()));
        let (empty, models) = (dir.join("empty"), dir.join("models"));
        std::fs::create_dir_all(&empty).unwrap();
        std::fs::create_dir_all(&models).unwrap();
        let file = models.join(WEIGHTS_FILE);
        std::fs::write(&file, b"").unwrap();
        assert_eq!(weights_in(&models), file);
        assert_eq!(weights_in(&file), file);
        assert_eq!(
            weights_in(&dir.join("absent.safetensors")),
            dir.join("absent.safetensors")
        );
        // The first place that holds a file, in the caller's order; none when none does.
        let places = [
            dir.join("absent"),
            empty.clone(),
            models.clone(),
            file.clone(),
        ];
        assert_eq!(first_weights(places), Some(file.clone()));
        assert_eq!(first_weights([empty, dir.join("absent")]), None);
        std::fs::remove_dir_all(dir).ok();
    }
}
