//! One trial of the benchmark as stored: a [`TrialRecord`] per line of `results.jsonl`.
//!
//! The file is append-only JSON Lines. A run that is killed can leave its last line cut short;
//! [`read_jsonl`] ignores such a fragment (and [`read_jsonl_report`] counts it), and
//! [`append_jsonl`] removes it before appending, so a resumed run keeps the file one record per
//! line. Any other line that is not a record is an error naming the file and the line.

use std::fmt;
use std::fs::File;
use std::io::{Read, Seek, SeekFrom, Write};
use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::error::BenchError;

/// What one episode of one policy on one scene produced.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TrialRecord {
    /// The experiment: `"table1"`, `"table2"`, `"table3"`, `"fig6a"`, `"fig6b"`, `"fig6c"`.
    pub suite: String,
    /// The suite's condition, e.g. `"untagged"`, `"3x25"`, `"tags_1-2"`, `"same_pile"`.
    pub cell: String,
    /// The seed the scene was drawn from; the same seed in the same suite and cell is the same
    /// scene for every policy.
    pub scene_seed: u64,
    /// The policy: `"fusebot"`, `"xray"`, `"naive"`, `"largest-first"`, `"random"`, `"oracle"`.
    pub policy: String,
    /// Whether the target item itself carries a tag.
    pub target_tagged: bool,
    /// Tagged items in the scene.
    pub n_tags: usize,
    /// Tags the robot localized.
    pub n_localized: usize,
    /// Piles on the table.
    pub piles: usize,
    /// Items other than the target.
    pub distractors: usize,
    /// Whether the target was retrieved.
    pub success: bool,
    /// Grasp attempts made.
    pub actions: u32,
    /// Robot motion time including the scan, seconds (the paper's "search & retrieval time").
    pub time_s: f64,
    /// The part of `time_s` spent scanning, seconds.
    pub scan_time_s: f64,
    /// Why the episode failed: `"max_actions"`, `"empty_grasps"`, `"no_grasp"` or
    /// `"error: …"`; `None` (JSON `null`) on success.
    pub failure: Option<String>,
    /// Wall-clock compute time of the episode, seconds.
    pub compute_s: f64,
    /// What made the result besides the scene and the policy (grasp model, RF and target
    /// kernels, τ, burial, the configuration's hash); empty in records written before it was
    /// recorded.
    #[serde(flatten)]
    pub provenance: Provenance,
}

/// What made a trial's result besides its scene seed and its policy (the policy name is the
/// policy variant). Records of different provenance are never mixed in one results file.
#[derive(Debug, Clone, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(default)]
pub struct Provenance {
    /// The grasp-map model and how `g_i` is scored, e.g. `"ggcnn/calibrated-…"`,
    /// `"analytic/raw"`.
    pub grasp_model: String,
    /// The RF kernel model (`"occupancy"` or `"paper"`).
    pub rf_kernel: String,
    /// The target kernel model (`"fit"` or `"paper"`).
    pub target_kernel: String,
    /// The grasp-quality threshold τ, as text (`"0.8"`).
    pub tau: String,
    /// How the target is hidden (`"paper"` or `"deep"`).
    pub burial: String,
    /// The faults injected (fusebot-sim's `FaultSpec::name`: `"none"`, or e.g.
    /// `"tag_dropout=0.3"`); empty in records written before it was recorded.
    pub faults: String,
    /// The effective run configuration's hash
    /// ([`fusebot_core::config::RunConfig::hash`]: FNV-1a 64 of its canonical TOML, 16 hex
    /// digits); empty in records written before it was recorded.
    pub config_hash: String,
    /// The program's version ([`PROGRAM_VERSION`]); empty in records written before it was
    /// recorded.
    pub version: String,
    /// The commit the program was built from ([`PROGRAM_COMMIT`]: the checkout's HEAD when it
    /// was built, 12 hex digits, or `"unknown"`); empty in records written before it was
    /// recorded.
    pub commit: String,
}

/// The version of the program that writes records, `fusebot-bench`'s package version (the
/// workspace's).
pub const PROGRAM_VERSION: &str = env!("CARGO_PKG_VERSION");

/// The commit the program was built from (see [`Provenance::commit`]).
pub const PROGRAM_COMMIT: &str = env!("FUSEBOT_COMMIT");

impl fmt::Display for Provenance {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let or_none = |s: &str| {
            if s.is_empty() {
                "(not recorded)".to_owned()
            } else {
                s.to_owned()
            }
        };
        write!(
            f,
            "grasp model {}, RF kernel {}, target kernel {}, tau {}, burial {}, faults {}, \
             configuration {}, fusebot {} (commit {})",
            or_none(&self.grasp_model),
            or_none(&self.rf_kernel),
            or_none(&self.target_kernel),
            or_none(&self.tau),
            or_none(&self.burial),
            or_none(&self.faults),
            or_none(&self.config_hash),
            or_none(&self.version),
            or_none(&self.commit)
        )
    }
}

/// What identifies a trial: the same key twice in one results file is the same trial run twice.
#[derive(Debug, Clone, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct TrialKey {
    /// The experiment.
    pub suite: String,
    /// The suite's condition.
    pub cell: String,
    /// The scene's seed.
    pub scene_seed: u64,
    /// The policy.
    pub policy: String,
}

impl fmt::Display for TrialKey {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{}/{}/{}/{}",
            self.suite, self.cell, self.scene_seed, self.policy
        )
    }
}

impl TrialRecord {
    /// The trial's identity (suite, cell, scene seed, policy).
    pub fn key(&self) -> TrialKey {
        TrialKey {
            suite: self.suite.clone(),
            cell: self.cell.clone(),
            scene_seed: self.scene_seed,
            policy: self.policy.clone(),
        }
    }

    /// The first time field that JSON could not store (NaN or infinite), if any.
    fn non_finite_field(&self) -> Option<(&'static str, f64)> {
        [
            ("time_s", self.time_s),
            ("scan_time_s", self.scan_time_s),
            ("compute_s", self.compute_s),
        ]
        .into_iter()
        .find(|(_, v)| !v.is_finite())
    }
}

/// The records of a results file and how many cut-short lines were ignored.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct JsonlContents {
    /// The records, in file order.
    pub records: Vec<TrialRecord>,
    /// Lines ignored because a killed run left them cut short (0 or 1: only the last line can
    /// be).
    pub truncated_lines: usize,
}

/// How a line that is not a record fails.
enum LineError {
    /// The line is the beginning of a record that ends too early (a cut-short write).
    CutShort(String),
    /// Anything else.
    Invalid(String),
}

/// Parses one line (without its newline).
fn parse_line(bytes: &[u8]) -> Result<TrialRecord, LineError> {
    let text = match std::str::from_utf8(bytes) {
        Ok(text) => text,
        // `error_len() == None`: the bytes end inside a character.
        Err(e) if e.error_len().is_none() => {
            return Err(LineError::CutShort(format!("not UTF-8 text: {e}")));
        }
        Err(e) => return Err(LineError::Invalid(format!("not UTF-8 text: {e}"))),
    };
    serde_json::from_str(text).map_err(|e| {
        if e.is_eof() {
            LineError::CutShort(format!("not a trial record: {e}"))
        } else {
            LineError::Invalid(format!("not a trial record: {e}"))
        }
    })
}

/// Whether a line holds nothing but whitespace.
fn is_blank(bytes: &[u8]) -> bool {
    bytes.iter().all(u8::is_ascii_whitespace)
}

/// A line without its trailing carriage return (files edited on Windows).
fn without_cr(bytes: &[u8]) -> &[u8] {
    bytes.strip_suffix(b"\r").unwrap_or(bytes)
}

/// Reads a results file, one [`TrialRecord`] per line, and says how many cut-short lines were
/// ignored.
///
/// Blank lines are skipped. A last line with no newline that is the beginning of a record cut
/// short (what a killed run leaves) is ignored and counted in
/// [`JsonlContents::truncated_lines`]. Any other line that is not a record is a
/// [`BenchError::BadLine`] with its 1-based line number.
pub fn read_jsonl_report(path: impl AsRef<Path>) -> Result<JsonlContents, BenchError> {
    let path = path.as_ref();
    let bytes = std::fs::read(path).map_err(|source| BenchError::Io {
        path: path.to_path_buf(),
        action: "read",
        source,
    })?;
    let unterminated = !bytes.is_empty() && bytes.last() != Some(&b'\n');
    let lines: Vec<&[u8]> = bytes.split(|b| *b == b'\n').collect();
    let last = lines.len().saturating_sub(1);
    let mut contents = JsonlContents::default();
    for (i, line) in lines.iter().enumerate() {
        let line = without_cr(line);
        if is_blank(line) {
            continue;
        }
        match parse_line(line) {
            Ok(record) => contents.records.push(record),
            Err(LineError::CutShort(_)) if unterminated && i == last => {
                contents.truncated_lines += 1;
            }
            Err(LineError::CutShort(reason) | LineError::Invalid(reason)) => {
                return Err(BenchError::BadLine {
                    path: path.to_path_buf(),
                    line: i + 1,
                    reason,
                });
            }
        }
    }
    Ok(contents)
}

/// Reads a results file, one [`TrialRecord`] per line, in file order.
///
/// The same as [`read_jsonl_report`] without the count of ignored cut-short lines; use that one
/// to warn about a killed run.
pub fn read_jsonl(path: impl AsRef<Path>) -> Result<Vec<TrialRecord>, BenchError> {
    read_jsonl_report(path).map(|contents| contents.records)
}

/// Where the file's last line starts (just after its last newline, or 0).
fn last_line_start(file: &mut File, len: u64) -> std::io::Result<u64> {
    const CHUNK: u64 = 4096;
    let mut buf = [0u8; CHUNK as usize];
    let mut end = len;
    while end > 0 {
        let start = end.saturating_sub(CHUNK);
        let n = (end - start) as usize;
        file.seek(SeekFrom::Start(start))?;
        file.read_exact(&mut buf[..n])?;
        if let Some(pos) = buf[..n].iter().rposition(|b| *b == b'\n') {
            return Ok(start + pos as u64 + 1);
        }
        end = start;
    }
    Ok(0)
}

/// Makes the file end with a newline before appending: a cut-short last record (a killed run)
/// is cut off, anything else unterminated gets its newline.
fn end_last_line(file: &mut File) -> std::io::Result<()> {
    let len = file.seek(SeekFrom::End(0))?;
    if len == 0 {
        return Ok(());
    }
    let mut last = [0u8; 1];
    file.seek(SeekFrom::Start(len - 1))?;
    file.read_exact(&mut last)?;
    if last[0] == b'\n' {
        return Ok(());
    }
    let start = last_line_start(file, len)?;
    let mut tail = Vec::new();
    file.seek(SeekFrom::Start(start))?;
    file.read_to_end(&mut tail)?;
    let tail = without_cr(&tail);
    let cut_short = !is_blank(tail) && matches!(parse_line(tail), Err(LineError::CutShort(_)));
    if cut_short {
        file.set_len(start)?;
        file.seek(SeekFrom::Start(start))?;
    } else {
        file.seek(SeekFrom::End(0))?;
        file.write_all(b"\n")?;
    }
    Ok(())
}

/// Appends one record as one line to a results file (created if missing) and flushes it.
///
/// If the file ends with a record cut short by a killed run, that fragment is removed first
/// (it is what [`read_jsonl`] would ignore); a complete but unterminated last line is kept and
/// terminated. A record with a NaN or infinite time is refused ([`BenchError::NonFinite`]):
/// JSON cannot hold it. A symbolic link (or anything but a regular file) at `path` is refused
/// ([`fusebot_core::io::output::open_for_append`]): results are never appended through a link.
pub fn append_jsonl(path: impl AsRef<Path>, record: &TrialRecord) -> Result<(), BenchError> {
    let path = path.as_ref();
    if let Some((field, value)) = record.non_finite_field() {
        return Err(BenchError::NonFinite {
            key: record.key().to_string(),
            field,
            value,
        });
    }
    let io_error = |source| BenchError::Io {
        path: path.to_path_buf(),
        action: "append to",
        source,
    };
    let mut line = serde_json::to_string(record).map_err(|e| io_error(std::io::Error::other(e)))?;
    line.push('\n');
    let mut file = fusebot_core::io::output::open_for_append(path, "the results")?;
    end_last_line(&mut file).map_err(io_error)?;
    file.write_all(line.as_bytes()).map_err(io_error)?;
    file.flush().map_err(io_error)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::PathBuf;

    fn record(seed: u64, policy: &str, success: bool) -> TrialRecord {
        TrialRecord {
            suite: "table1".into(),
            cell: "untagged".into(),
            scene_seed: seed,
            policy: policy.into(),
            target_tagged: false,
            n_tags: 3,
            n_localized: 2,
            piles: 1,
            distractors: 20,
            success,
            actions: 4,
            time_s: 61.5,
            scan_time_s: 20.25,
            failure: if success {
                None
            } else {
                Some("max_actions".into())
            },
            compute_s: 1.75,
            provenance: Default::default(),
        }
    }

    /// A fresh, empty directory for one test.
    fn scratch(name: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!(
            "fusebot-bench-record-{name}-{}",
            std::process::id()
        ));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).expect("create the scratch directory");
        dir
    }

    #[test]
    fn field_names_and_null_failure() {
        let json = serde_json::to_string(&record(7, "fusebot", true)).expect("serialize");
        for field in [
            "\"suite\":\"table1\"",
            "\"cell\":\"untagged\"",
            "\"scene_seed\":7",
            "\"policy\":\"fusebot\"",
            "\"target_tagged\":false",
            "\"n_tags\":3",
            "\"n_localized\":2",
            "\"piles\":1",
            "\"distractors\":20",
            "\"success\":true",
            "\"actions\":4",
            "\"time_s\":61.5",
            "\"scan_time_s\":20.25",
            "\"failure\":null",
            "\"compute_s\":1.75",
        ] {
            assert!(json.contains(field), "{field} missing from {json}");
        }
        let failed = serde_json::to_string(&record(7, "xray", false)).expect("serialize");
        assert!(failed.contains("\"failure\":\"max_actions\""));
    }

    #[test]
    fn times_round_trip_exactly_through_the_file() {
        // Every bit pattern of a double must survive write then read, so that merging shards
        // copies records unchanged (serde_json's fast float parser is off by one ulp on some).
        let dir = scratch("floats");
        let path = dir.join("results.jsonl");
        let mut state = 0x9e37_79b9_7f4a_7c15_u64;
        let mut next = || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            // Finite doubles between 2^-20 and 2^20, any mantissa.
            f64::from_bits((state & 0x000f_ffff_ffff_ffff) | ((1003 + state % 40) << 52))
        };
        let written: Vec<TrialRecord> = (0..3000)
            .map(|i| TrialRecord {
                time_s: next(),
                scan_time_s: next(),
                compute_s: next(),
                ..record(i, "fusebot", true)
            })
            .collect();
        for r in &written {
            append_jsonl(&path, r).expect("append");
        }
        let read = read_jsonl(&path).expect("read");
        for (w, r) in written.iter().zip(&read) {
            for (a, b) in [
                (w.time_s, r.time_s),
                (w.scan_time_s, r.scan_time_s),
                (w.compute_s, r.compute_s),
            ] {
                assert_eq!(a.to_bits(), b.to_bits(), "{a:e} read back as {b:e}");
            }
        }
        assert_eq!(read.len(), written.len());
    }

    #[test]
    fn key_identifies_the_trial() {
        let key = record(9, "xray", true).key();
        assert_eq!(key.to_string(), "table1/untagged/9/xray");
        assert_eq!(key, record(9, "xray", false).key());
        assert_ne!(key, record(9, "fusebot", true).key());
    }

    #[test]
    fn round_trip_with_blank_and_cut_short_last_line() {
        let dir = scratch("roundtrip");
        let path = dir.join("results.jsonl");
        let written = vec![record(1, "fusebot", true), record(1, "naive", false)];
        for r in &written {
            append_jsonl(&path, r).expect("append");
        }
        let contents = read_jsonl_report(&path).expect("read");
        assert_eq!(contents.records, written);
        assert_eq!(contents.truncated_lines, 0);

        // A blank line, then the first half of a record with no newline: a killed run.
        let full = serde_json::to_string(&record(2, "xray", true)).expect("serialize");
        let mut text = std::fs::read_to_string(&path).expect("read back");
        text.push('\n');
        text.push_str(&full[..full.len() / 2]);
        std::fs::write(&path, &text).expect("write");
        let contents = read_jsonl_report(&path).expect("cut-short last line is not an error");
        assert_eq!(contents.records, written);
        assert_eq!(contents.truncated_lines, 1);
        assert_eq!(read_jsonl(&path).expect("read"), written);

        // Appending after the kill removes the fragment and keeps one record per line.
        let resumed = record(2, "xray", true);
        append_jsonl(&path, &resumed).expect("append after kill");
        let contents = read_jsonl_report(&path).expect("read");
        assert_eq!(contents.truncated_lines, 0);
        assert_eq!(contents.records.len(), 3);
        assert_eq!(contents.records[2], resumed);
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn cut_inside_a_character_is_cut_short() {
        let dir = scratch("utf8");
        let path = dir.join("results.jsonl");
        let mut r = record(3, "fusebot", false);
        r.failure = Some("error: grasp réfusé".into());
        let full = serde_json::to_string(&r).expect("serialize");
        let cut = full.find('é').expect("the accent") + 1; // inside the two-byte 'é'
        std::fs::write(&path, &full.as_bytes()[..cut]).expect("write");
        let contents = read_jsonl_report(&path).expect("read");
        assert!(contents.records.is_empty());
        assert_eq!(contents.truncated_lines, 1);
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn bad_middle_line_names_its_line() {
        let dir = scratch("bad");
        let path = dir.join("results.jsonl");
        let good = serde_json::to_string(&record(1, "fusebot", true)).expect("serialize");
        let cut = &good[..good.len() / 2];
        for middle in ["{\"suite\": 3}", "not json", cut] {
            std::fs::write(&path, format!("{good}\n{middle}\n{good}\n")).expect("write");
            let err = read_jsonl(&path).expect_err("a bad middle line is an error");
            match &err {
                BenchError::BadLine { line, path: p, .. } => {
                    assert_eq!(*line, 2);
                    assert_eq!(p, &path);
                }
                other => panic!("unexpected error {other:?}"),
            }
            let message = err.to_string();
            assert!(message.contains("results.jsonl:2:"), "{message}");
        }
        // A terminated but cut-short last line was not written by a killed append: an error.
        std::fs::write(&path, format!("{good}\n{cut}\n")).expect("write");
        assert!(read_jsonl(&path).is_err());
        // An unterminated last line that is not the start of a record is an error too.
        std::fs::write(&path, format!("{good}\nnonsense")).expect("write");
        assert!(read_jsonl(&path).is_err());
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn complete_unterminated_last_line_is_kept() {
        let dir = scratch("unterminated");
        let path = dir.join("results.jsonl");
        let first = record(1, "fusebot", true);
        let text = serde_json::to_string(&first).expect("serialize");
        std::fs::write(&path, &text).expect("write");
        assert_eq!(read_jsonl(&path).expect("read"), vec![first.clone()]);
        let second = record(1, "oracle", true);
        append_jsonl(&path, &second).expect("append");
        assert_eq!(read_jsonl(&path).expect("read"), vec![first, second]);
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn missing_file_and_non_finite_times_are_errors() {
        let dir = scratch("errors");
        let missing = dir.join("absent.jsonl");
        assert!(matches!(
            read_jsonl(&missing),
            Err(BenchError::Io { action: "read", .. })
        ));
        let mut r = record(1, "fusebot", true);
        r.time_s = f64::NAN;
        let err = append_jsonl(dir.join("results.jsonl"), &r).expect_err("NaN is refused");
        assert!(err.to_string().contains("time_s"), "{err}");
        assert!(!dir.join("results.jsonl").exists());
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn empty_file_has_no_records() {
        let dir = scratch("empty");
        let path = dir.join("results.jsonl");
        std::fs::write(&path, "\n\n  \n").expect("write");
        let contents = read_jsonl_report(&path).expect("read");
        assert!(contents.records.is_empty());
        assert_eq!(contents.truncated_lines, 0);
        let _ = std::fs::remove_dir_all(&dir);
    }
}
