//! Logged grasp attempts: the features of a planned grasp and whether it lifted anything, read
//! from JSON Lines logs (the simulator's episode step logs, or a real robot's `attempt`
//! records; both described in `docs/formats.md`).

use super::features::GraspFeatures;
use serde::Deserialize;
use serde_json::Value;
use std::path::{Path, PathBuf};

/// One grasp attempt: what the robot saw of the planned grasp, and the outcome.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Attempt {
    /// The planned grasp's features.
    pub features: GraspFeatures,
    /// Whether the grasp lifted an item (any item: a distractor counts).
    pub lifted: bool,
}

/// The attempts read from one path.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct AttemptLog {
    /// The attempts, in file order then line order.
    pub attempts: Vec<Attempt>,
    /// The files read, in the order read (sorted for a directory).
    pub files: Vec<PathBuf>,
    /// Lines that are not attempts: other line kinds, blank lines, steps without a grasp or
    /// without `grasp.features`, and cut-short last lines.
    pub skipped_lines: usize,
    /// Of the skipped lines, the cut-short last lines (a file whose last line is not JSON and
    /// has no final newline: a run killed while writing).
    pub truncated_lines: usize,
}

/// Why logged attempts could not be read.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum AttemptsError {
    /// A file or directory could not be read.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file or directory.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// A directory holds no `.jsonl` file.
    #[error("{}: no .jsonl file in this directory", path.display())]
    NoLogs {
        /// The directory.
        path: PathBuf,
    },
    /// A line that is not JSON, or an attempt line with a field at fault.
    #[error("{}:{line}: {}{reason}", file.display(), if field.is_empty() { String::new() } else { format!("field `{field}`: ") })]
    Line {
        /// The file.
        file: PathBuf,
        /// The line number, from 1.
        line: usize,
        /// The field at fault (e.g. `grasp.features`, `lifted`; empty when the line is not JSON).
        field: String,
        /// What is wrong, with the value at fault.
        reason: String,
    },
}

/// Reads the attempts of a `.jsonl` file, or of every file ending `.jsonl` under a directory
/// (recursively, in sorted path order).
///
/// Lines of kind `"step"` with a non-null `grasp` holding `features` and lines of kind
/// `"attempt"` are attempts; every other line is skipped. A malformed line is an error naming
/// the file, the line and the field, except a cut-short last line, which is skipped.
pub fn read_attempts(path: &Path) -> Result<AttemptLog, AttemptsError> {
    let io = |p: &Path| {
        let p = p.to_path_buf();
        move |source| AttemptsError::Io { path: p, source }
    };
    let meta = std::fs::metadata(path).map_err(io(path))?;
    let files = if meta.is_dir() {
        let mut files = Vec::new();
        collect_jsonl(path, &mut files)?;
        if files.is_empty() {
            return Err(AttemptsError::NoLogs {
                path: path.to_path_buf(),
            });
        }
        files.sort();
        files
    } else {
        vec![path.to_path_buf()]
    };
    let mut log = AttemptLog::default();
    for file in files {
        let bytes = std::fs::read(&file).map_err(io(&file))?;
        read_lines(&file, &bytes, &mut log)?;
        log.files.push(file);
    }
    Ok(log)
}

fn collect_jsonl(dir: &Path, out: &mut Vec<PathBuf>) -> Result<(), AttemptsError> {
    let err = |source| AttemptsError::Io {
        path: dir.to_path_buf(),
        source,
    };
    for entry in std::fs::read_dir(dir).map_err(err)? {
        let path = entry.map_err(err)?.path();
        if path.is_dir() {
            collect_jsonl(&path, out)?;
        } else if path.extension().is_some_and(|e| e == "jsonl") {
            out.push(path);
        }
    }
    Ok(())
}

fn read_lines(file: &Path, bytes: &[u8], log: &mut AttemptLog) -> Result<(), AttemptsError> {
    let ends_with_newline = bytes.last() == Some(&b'\n');
    let lines: Vec<&[u8]> = bytes.split(|&b| b == b'\n').collect();
    // `split` yields an empty piece after a final newline: not a line.
    let n = if ends_with_newline {
        lines.len() - 1
    } else {
        lines.len()
    };
    for (i, raw) in lines[..n].iter().enumerate() {
        let number = i + 1;
        let raw = raw.strip_suffix(b"\r").unwrap_or(raw);
        if raw.iter().all(u8::is_ascii_whitespace) {
            log.skipped_lines += 1;
            continue;
        }
        let value: Value = match serde_json::from_slice(raw) {
            Ok(v) => v,
            Err(_) if number == n && !ends_with_newline => {
                log.skipped_lines += 1;
                log.truncated_lines += 1;
                continue;
            }
            Err(e) => {
                return Err(AttemptsError::Line {
                    file: file.to_path_buf(),
                    line: number,
                    field: String::new(),
                    reason: format!("not JSON: {e}"),
                });
            }
        };
        match parse_attempt(&value) {
            Ok(Some(a)) => log.attempts.push(a),
            Ok(None) => log.skipped_lines += 1,
            Err((field, reason)) => {
                return Err(AttemptsError::Line {
                    file: file.to_path_buf(),
                    line: number,
                    field,
                    reason,
                });
            }
        }
    }
    Ok(())
}

/// The attempt of one parsed log line; `Ok(None)` for a line that is not an attempt;
/// `Err((field, reason))` for an attempt line with a field at fault.
fn parse_attempt(value: &Value) -> Result<Option<Attempt>, (String, String)> {
    let kind = value.get("type").and_then(Value::as_str);
    let (features, field) = match kind {
        Some("step") => match value.get("grasp").and_then(|g| g.get("features")) {
            None | Some(Value::Null) => return Ok(None),
            Some(f) => (f, "grasp.features"),
        },
        Some("attempt") => match value.get("features") {
            Some(f) => (f, "features"),
            None => return Err(("features".into(), "missing".into())),
        },
        _ => return Ok(None),
    };
    let features =
        GraspFeatures::deserialize(features).map_err(|e| (field.to_string(), e.to_string()))?;
    let lifted = match (kind, value.get("lifted")) {
        (Some("step"), Some(Value::String(s))) => match s.as_str() {
            "nothing" => false,
            "distractor" | "target" => true,
            _ => {
                return Err((
                    "lifted".into(),
                    format!("{s:?}: expected \"nothing\", \"distractor\" or \"target\""),
                ));
            }
        },
        (Some("attempt"), Some(Value::Bool(b))) => *b,
        (_, got) => {
            let expected = if kind == Some("step") {
                "\"nothing\", \"distractor\" or \"target\""
            } else {
                "true or false"
            };
            let got = got.map_or("missing".to_string(), Value::to_string);
            return Err(("lifted".into(), format!("{got}: expected {expected}")));
        }
    };
    Ok(Some(Attempt { features, lifted }))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn features_json(clearance: f64) -> String {
        format!(
            r#"{{"map_quality":0.5,"jaw_clearance_m":{clearance},"chord_width_m":0.04,"width_margin_m":0.04,"covered_fraction":0.0,"higher_neighbours":0,"mask_area_m2":0.003,"top_height_m":0.05,"height_above_jaws_m":0.02,"centre_offset_m":0.001,"roundness":0.8,"valid_depth_fraction":1.0,"at_image_border":false}}"#
        )
    }

    fn step(clearance: f64, lifted: &str) -> String {
        format!(
            r#"{{"type":"step","step":1,"reason":"x","grasp":{{"label":3,"pixel":[1,2],"quality":0.5,"features":{}}},"lifted":"{lifted}","masks":[]}}"#,
            features_json(clearance)
        )
    }

    fn temp(name: &str) -> PathBuf {
        let d =
            std::env::temp_dir().join(format!("fusebot-attempts-{}-{name}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    #[test]
    fn steps_and_attempt_records_are_read_and_the_rest_skipped() {
        let d = temp("kinds");
        let text = [
            r#"{"type":"episode","policy":"fusebot"}"#.to_string(),
            step(0.01, "nothing"),
            step(0.02, "distractor"),
            r#"{"type":"step","step":3,"grasp":null,"lifted":null}"#.to_string(),
            r#"{"type":"step","step":4,"grasp":{"label":1},"lifted":"target"}"#.to_string(),
            String::new(),
            format!(
                r#"{{"type":"attempt","features":{},"lifted":true}}"#,
                features_json(0.03)
            ),
            step(0.04, "target"),
            r#"{"type":"result","success":true}"#.to_string(),
        ]
        .join("\n");
        let f = d.join("log.jsonl");
        std::fs::write(&f, text + "\n").unwrap();
        let log = read_attempts(&f).unwrap();
        let got: Vec<(f64, bool)> = log
            .attempts
            .iter()
            .map(|a| (a.features.jaw_clearance_m, a.lifted))
            .collect();
        assert_eq!(
            got,
            [(0.01, false), (0.02, true), (0.03, true), (0.04, true)]
        );
        assert_eq!(log.skipped_lines, 5);
        assert_eq!(log.truncated_lines, 0);
        assert_eq!(log.files, [f]);
    }

    #[test]
    fn a_cut_short_last_line_is_skipped() {
        let d = temp("cut");
        let f = d.join("log.jsonl");
        let cut = step(0.02, "target");
        let text = format!("{}\n{}", step(0.01, "nothing"), &cut[..cut.len() / 2]);
        std::fs::write(&f, text).unwrap();
        let log = read_attempts(&f).unwrap();
        assert_eq!(log.attempts.len(), 1);
        assert_eq!((log.skipped_lines, log.truncated_lines), (1, 1));
    }

    #[test]
    fn a_malformed_middle_line_names_the_file_and_line() {
        let d = temp("bad");
        let f = d.join("log.jsonl");
        let cut = step(0.02, "target");
        let text = format!(
            "{}\n{}\n{}\n",
            step(0.01, "nothing"),
            &cut[..cut.len() / 2],
            step(0.03, "nothing")
        );
        std::fs::write(&f, text).unwrap();
        match read_attempts(&f) {
            Err(AttemptsError::Line { file, line, .. }) => {
                assert_eq!((file, line), (f.clone(), 2));
            }
            other => panic!("{other:?}"),
        }
        // A cut-short last line that did get its newline is malformed too.
        std::fs::write(&f, format!("{}\n", &cut[..cut.len() / 2])).unwrap();
        assert!(matches!(
            read_attempts(&f),
            Err(AttemptsError::Line { line: 1, .. })
        ));
    }

    #[test]
    fn a_bad_field_is_named() {
        let d = temp("field");
        let f = d.join("log.jsonl");
        let no_roundness = step(0.01, "nothing").replace(r#""roundness":0.8,"#, "");
        std::fs::write(&f, format!("{}\n{no_roundness}\n", step(0.0, "target"))).unwrap();
        let msg = read_attempts(&f).unwrap_err().to_string();
        assert!(
            msg.contains("log.jsonl:2")
                && msg.contains("grasp.features")
                && msg.contains("roundness"),
            "{msg}"
        );
        std::fs::write(&f, step(0.01, "dropped") + "\n").unwrap();
        let msg = read_attempts(&f).unwrap_err().to_string();
        assert!(msg.contains("`lifted`") && msg.contains("dropped"), "{msg}");
        let record = format!(
            r#"{{"type":"attempt","features":{},"lifted":"yes"}}"#,
            features_json(0.0)
        );
        std::fs::write(&f, record + "\n").unwrap();
        let msg = read_attempts(&f).unwrap_err().to_string();
        assert!(msg.contains("`lifted`") && msg.contains("\"yes\""), "{msg}");
    }

    #[test]
    fn a_directory_is_read_recursively_in_sorted_order() {
        let d = temp("dir");
        std::fs::create_dir_all(d.join("b/inner")).unwrap();
        std::fs::write(d.join("b/inner/z.jsonl"), step(0.03, "nothing") + "\n").unwrap();
        std::fs::write(d.join("b/a.jsonl"), step(0.02, "nothing") + "\n").unwrap();
        std::fs::write(d.join("a.jsonl"), step(0.01, "target") + "\n").unwrap();
        std::fs::write(d.join("notes.txt"), "not a log").unwrap();
        let log = read_attempts(&d).unwrap();
        let got: Vec<f64> = log
            .attempts
            .iter()
            .map(|a| a.features.jaw_clearance_m)
            .collect();
        assert_eq!(got, [0.01, 0.02, 0.03]);
        assert_eq!(log.files.len(), 3);
        assert!(matches!(
            read_attempts(&d.join("b/none")),
            Err(AttemptsError::Io { .. })
        ));
        let empty = temp("empty");
        assert!(matches!(
            read_attempts(&empty),
            Err(AttemptsError::NoLogs { .. })
        ));
    }
}
