//! A TOML parse or type error as a [`ScanError::Field`]: which dotted key it is about and the
//! value written there, from the error's position in the text.

use crate::io::ScanError;
use std::path::Path;

/// The dotted key and the written value of the `key = value` line holding byte `offset`,
/// within the last `[table]` header above it (a header line: the table and its header);
/// `None` for any other line.
fn key_at(text: &str, offset: usize) -> Option<(String, String)> {
    let mut table = String::new();
    let mut start = 0;
    for line in text.split_inclusive('\n') {
        let end = start + line.len();
        let trimmed = line.trim();
        if trimmed.starts_with('[') && !trimmed.starts_with("[[") {
            let header = trimmed.trim_start_matches('[');
            table = header
                .split(']')
                .next()
                .unwrap_or_default()
                .trim()
                .to_owned();
        }
        if (start..end).contains(&offset) {
            if trimmed.starts_with('[') {
                return Some((table, trimmed.to_owned()));
            }
            let (key, value) = trimmed.split_once('=')?;
            let key = key.trim().trim_matches('"');
            let value = value.split(" #").next().unwrap_or_default().trim();
            let field = if table.is_empty() {
                key.to_owned()
            } else {
                format!("{table}.{key}")
            };
            return Some((field, value.to_owned()));
        }
        start = end;
    }
    None
}

/// Keys that moved to another table, with where they are now.
const MOVED: [(&str, &str); 4] = [
    ("perception.analytic.max_opening_m", "gripper.max_opening_m"),
    (
        "perception.analytic.finger_thickness_m",
        "gripper.finger_thickness_m",
    ),
    ("perception.analytic.pad_width_m", "gripper.pad_width_m"),
    (
        "perception.analytic.grasp_depth_m",
        "gripper.grasp_depth_m (the fingers need grasp_depth_m - jaw_tolerance_m beside an item)",
    ),
];

/// `e`, an error of parsing `text` (the file `path`), naming the key and value it is about
/// when its position falls on a `key = value` line, else a [`ScanError::Syntax`]. A key that
/// moved says where to.
pub(super) fn toml_error(path: &Path, text: &str, e: &toml::de::Error) -> ScanError {
    let mut reason = e.message().trim().to_owned();
    match e.span().and_then(|s| key_at(text, s.start)) {
        Some((field, value)) => {
            if let Some((_, now)) = MOVED.iter().find(|(old, _)| *old == field) {
                reason = format!("{reason}; the gripper's dimensions moved to `[gripper]`: {now}");
            }
            ScanError::field(path, field, value, reason)
        }
        None => ScanError::syntax(path, format!("invalid run configuration: {e}")),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn key_at_names_the_table_and_the_key() {
        let text = "[policy]\ntau = 2 # high\n\n[perception.segment]\nmin_height_m = \"x\"\n";
        assert_eq!(
            key_at(text, 10),
            Some(("policy.tau".to_owned(), "2".to_owned()))
        );
        let at = text.find("min_height_m").unwrap() + 3;
        assert_eq!(
            key_at(text, at),
            Some((
                "perception.segment.min_height_m".to_owned(),
                "\"x\"".to_owned()
            ))
        );
        assert_eq!(
            key_at(text, 0),
            Some(("policy".to_owned(), "[policy]".to_owned()))
        );
        assert_eq!(key_at(text, text.find("\n\n").unwrap() + 1), None);
    }
}
