//! Which MCAP files make up a bag.
//!
//! `fusebot import-bag BAG` takes an `.mcap` file or a rosbag2 directory. A directory is read
//! whole: a bag split by `ros2 bag record --max-bag-size` (or `--max-bag-duration`) is
//! `run_0.mcap`, `run_1.mcap`, … beside a `metadata.yaml` whose
//! `rosbag2_bagfile_information.relative_file_paths` lists them, and the files are read in
//! that order. Without `metadata.yaml`, every `*.mcap` file of the directory is read, in name
//! order with runs of digits compared by value (`run_2.mcap` before `run_10.mcap`). The
//! importer takes the messages of all files as one sequence and orders what it keeps by time
//! (see [`super::import`]), so the order of the files only decides between equal times.
//!
//! Only the keys the importer needs are read from `metadata.yaml` (as `ros2 bag record`
//! writes it, in YAML's block style): `version` (before version 4 the paths may be relative to
//! the bag directory's parent, as rosbag2 reads them; an absolute path is taken as it is), `storage_identifier` (must be `mcap`),
//! `compression_mode` (empty or `NONE`: file- and message-level compression are refused, MCAP's
//! own chunk compression is read) and `relative_file_paths`.

use super::error::BagError;
use crate::io::ScanError;
use crate::io::error::read_text;
use std::path::{Path, PathBuf};

/// The name of rosbag2's metadata file in a bag directory.
pub const METADATA_FILE: &str = "metadata.yaml";

/// The MCAP files of one bag, in the order they are read.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct BagFiles {
    /// What was asked for: the `.mcap` file or the rosbag2 directory.
    pub path: PathBuf,
    /// The MCAP files, in reading order (one, for a file).
    pub files: Vec<PathBuf>,
    /// The `metadata.yaml` the files were listed in, if any.
    pub metadata: Option<PathBuf>,
}

impl BagFiles {
    /// One MCAP file.
    pub fn single(file: &Path) -> Self {
        Self {
            path: file.to_owned(),
            files: vec![file.to_owned()],
            metadata: None,
        }
    }

    /// The `i`-th file (the bag itself for `i` beyond the list, which no caller passes).
    pub fn file(&self, i: usize) -> &Path {
        self.files.get(i).unwrap_or(&self.path)
    }

    /// Every file the bag is read from, `metadata.yaml` included: what an import's outputs
    /// must not overwrite.
    pub fn inputs(&self) -> impl Iterator<Item = &Path> {
        self.files
            .iter()
            .chain(self.metadata.as_ref())
            .map(PathBuf::as_path)
    }

    /// The files of `bag`: `bag` itself when it is not a directory (it is checked when it is
    /// read), else the files `metadata.yaml` lists or, without one (or without
    /// `relative_file_paths` in it), every `*.mcap` file in it (see the module documentation). A listed file that is missing or not a regular file, a
    /// `metadata.yaml` that cannot be read, and a directory without MCAP files are errors that
    /// name the file.
    pub fn locate(bag: &Path) -> Result<Self, BagError> {
        if !bag.is_dir() {
            return Ok(Self::single(bag));
        }
        let metadata = bag.join(METADATA_FILE);
        let listed = if metadata.exists() {
            let text = read_text(&metadata, "a rosbag2 metadata file")?;
            parse_metadata(&metadata, &text)?
        } else {
            Metadata::default()
        };
        if let Some(relative) = &listed.relative_file_paths {
            // Before version 4, rosbag2 wrote the paths relative to the bag's parent
            // (`run/run_0.db3`); a path that is not there is looked for in the bag itself.
            let old_style = listed.version.is_some_and(|v| v < 4);
            let files = relative
                .iter()
                .enumerate()
                .map(|(i, rel)| {
                    let file = match bag.parent() {
                        Some(parent) if old_style && parent.join(rel).exists() => parent.join(rel),
                        _ => bag.join(rel),
                    };
                    check_listed(&file, &metadata, i)?;
                    Ok(file)
                })
                .collect::<Result<Vec<_>, BagError>>()?;
            return Ok(Self {
                path: bag.to_owned(),
                files,
                metadata: Some(metadata),
            });
        }
        let entries = std::fs::read_dir(bag).map_err(|source| BagError::Io {
            path: bag.to_owned(),
            source,
        })?;
        let mut files = Vec::new();
        for entry in entries {
            let entry = entry.map_err(|source| BagError::Io {
                path: bag.to_owned(),
                source,
            })?;
            let path = entry.path();
            if path.extension().is_some_and(|x| x == "mcap") {
                files.push(path);
            }
        }
        if files.is_empty() {
            return Err(BagError::Scan(ScanError::missing(
                bag,
                "MCAP files (*.mcap) in the bag directory: only rosbag2's MCAP storage is read; convert a .db3 bag with `ros2 bag convert`",
            )));
        }
        files.sort_by(|a, b| {
            let name = |p: &Path| p.file_name().map(|n| n.to_string_lossy().into_owned());
            natural_order(&name(a).unwrap_or_default(), &name(b).unwrap_or_default())
        });
        Ok(Self {
            path: bag.to_owned(),
            files,
            metadata: None,
        })
    }
}

/// Refuses a file `metadata.yaml` lists that is not there or not a regular file.
fn check_listed(file: &Path, metadata: &Path, index: usize) -> Result<(), BagError> {
    let listed = |reason: String| BagError::ListedFile {
        path: file.to_owned(),
        metadata: metadata.to_owned(),
        index,
        reason,
    };
    match std::fs::metadata(file) {
        Ok(meta) if meta.is_file() => Ok(()),
        Ok(meta) => Err(listed(format!(
            "a {}, not an MCAP file",
            crate::io::error::file_kind(&meta)
        ))),
        Err(e) => Err(listed(e.to_string())),
    }
}

/// Names compared with runs of ASCII digits taken as numbers (`run_2` < `run_10`), then
/// byte for byte, so the order is total.
fn natural_order(a: &str, b: &str) -> std::cmp::Ordering {
    fn chunks(s: &str) -> Vec<(bool, &str)> {
        let mut out = Vec::new();
        let mut rest = s;
        while let Some(c) = rest.chars().next() {
            let digit = c.is_ascii_digit();
            let end = rest
                .find(|ch: char| ch.is_ascii_digit() != digit)
                .unwrap_or(rest.len());
            out.push((digit, &rest[..end]));
            rest = &rest[end..];
        }
        out
    }
    // A number by value: fewer digits (leading zeros aside) first, then digit by digit.
    let number = |s: &str| {
        let t = s.trim_start_matches('0');
        (t.len(), t.to_owned())
    };
    let (ca, cb) = (chunks(a), chunks(b));
    for (x, y) in ca.iter().zip(&cb) {
        let o = match (x.0, y.0) {
            (true, true) => number(x.1).cmp(&number(y.1)),
            _ => x.1.cmp(y.1),
        };
        if o.is_ne() {
            return o;
        }
    }
    ca.len().cmp(&cb.len()).then_with(|| a.cmp(b))
}

/// What the importer reads of `metadata.yaml`.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct Metadata {
    /// `version`, when given.
    pub version: Option<u32>,
    /// `relative_file_paths`, in order; `None` when the file has no such key (in block
    /// style), and then the directory's `*.mcap` files are read.
    pub relative_file_paths: Option<Vec<String>>,
}

/// Reads the keys of `rosbag2_bagfile_information` the importer needs from the text of
/// `metadata.yaml` at `path` (see the module documentation). Keys it does not find are `None`
/// (a file without them lists no files); a key it finds with a value it cannot follow is an
/// error naming the file, the key and the value.
pub fn parse_metadata(path: &Path, text: &str) -> Result<Metadata, ScanError> {
    const TOP: &str = "rosbag2_bagfile_information";
    let field = |key: &str, value: &str, reason: &str| {
        ScanError::field(path, format!("{TOP}.{key}"), value, reason)
    };
    let lines: Vec<(usize, usize, &str)> = text
        .lines()
        .enumerate()
        .map(|(n, l)| (n + 1, indent(l), strip_comment(l).trim_end()))
        .filter(|(_, _, l)| !l.trim().is_empty() && !matches!(l.trim(), "---" | "..."))
        .collect();
    let mut out = Metadata::default();
    let Some(top) = lines
        .iter()
        .position(|(_, ind, l)| *ind == 0 && l.trim() == format!("{TOP}:"))
    else {
        return Ok(out);
    };
    let body: Vec<_> = lines[top + 1..]
        .iter()
        .take_while(|(_, ind, _)| *ind > 0)
        .copied()
        .collect();
    let Some(&(_, key_indent, _)) = body.first() else {
        return Ok(out);
    };
    let mut paths = None;
    let mut i = 0;
    while i < body.len() {
        let (line_no, ind, line) = body[i];
        i += 1;
        if ind != key_indent {
            continue;
        }
        let Some((key, value)) = line.trim().split_once(':') else {
            return Err(ScanError::syntax(
                path,
                format!(
                    "line {line_no}: expected `key: value`, found {:?}",
                    line.trim()
                ),
            ));
        };
        let value = value.trim();
        match key.trim() {
            "version" => {
                out.version = Some(
                    value
                        .parse()
                        .map_err(|_| field("version", value, "expected a whole number"))?,
                );
            }
            "storage_identifier" => {
                let id = scalar(value).map_err(|r| field(key, value, &r))?;
                if id != "mcap" {
                    return Err(field(
                        "storage_identifier",
                        &format!("{id:?}"),
                        "only rosbag2's MCAP storage is read; convert the bag with `ros2 bag convert`",
                    ));
                }
            }
            "compression_mode" => {
                let mode = scalar(value).map_err(|r| field(key, value, &r))?;
                if !(mode.is_empty() || mode.eq_ignore_ascii_case("none")) {
                    return Err(field(
                        "compression_mode",
                        &format!("{mode:?}"),
                        "rosbag2's file and message compression are not read (MCAP's chunk compression, `ros2 bag record --storage-preset-profile zstd_fast`, is); decompress the bag with `ros2 bag convert`",
                    ));
                }
            }
            "relative_file_paths" => {
                let mut list = Vec::new();
                if value.is_empty() {
                    // A block sequence: `- item` lines at this indentation or deeper.
                    while let Some(&(n, item_indent, item)) = body.get(i) {
                        let item = item.trim();
                        let Some(rest) = item.strip_prefix('-') else {
                            break;
                        };
                        if item_indent < key_indent || !(rest.is_empty() || rest.starts_with(' ')) {
                            break;
                        }
                        let name = scalar(rest.trim()).map_err(|r| {
                            field(
                                &format!("relative_file_paths[{}]", list.len()),
                                rest.trim(),
                                &format!("line {n}: {r}"),
                            )
                        })?;
                        list.push(name);
                        i += 1;
                    }
                } else if let Some(inner) =
                    value.strip_prefix('[').and_then(|v| v.strip_suffix(']'))
                {
                    // A flow sequence of plain or quoted names without commas in them.
                    for (k, item) in inner.split(',').map(str::trim).enumerate() {
                        if item.is_empty() && inner.trim().is_empty() {
                            break;
                        }
                        list.push(
                            scalar(item).map_err(|r| {
                                field(&format!("relative_file_paths[{k}]"), item, &r)
                            })?,
                        );
                    }
                } else {
                    return Err(field(
                        "relative_file_paths",
                        value,
                        "expected a list of the bag's files",
                    ));
                }
                for (k, name) in list.iter().enumerate() {
                    if name.is_empty() {
                        return Err(field(
                            &format!("relative_file_paths[{k}]"),
                            "\"\"",
                            "a file name cannot be empty",
                        ));
                    }
                }
                paths = Some(list);
            }
            _ => {}
        }
    }
    match paths {
        Some(list) if list.is_empty() => {
            Err(field("relative_file_paths", "[]", "the bag lists no files"))
        }
        paths => {
            out.relative_file_paths = paths;
            Ok(out)
        }
    }
}

/// The number of leading spaces.
fn indent(line: &str) -> usize {
    line.len() - line.trim_start_matches(' ').len()
}

/// The line without a `#` comment (a `#` at the start or after a space, outside quotes).
fn strip_comment(line: &str) -> &str {
    let mut quote = None;
    let mut previous = ' ';
    for (i, c) in line.char_indices() {
        match quote {
            Some(q) if c == q => quote = None,
            Some(_) => {}
            None if c == '"' || c == '\'' => quote = Some(c),
            None if c == '#' && previous.is_whitespace() => return &line[..i],
            None => {}
        }
        previous = c;
    }
    line
}

/// A YAML scalar: plain, `'single'` (`''` is a quote) or `"double"` quoted (with `\"`, `\\`,
/// `\/`, `\t` and `\n` escapes).
fn scalar(value: &str) -> Result<String, String> {
    if let Some(inner) = value.strip_prefix('\'') {
        let inner = inner
            .strip_suffix('\'')
            .ok_or("a single-quoted name must end with '")?;
        return Ok(inner.replace("''", "'"));
    }
    if let Some(inner) = value.strip_prefix('"') {
        let inner = inner
            .strip_suffix('"')
            .ok_or("a double-quoted name must end with \"")?;
        let mut out = String::new();
        let mut chars = inner.chars();
        while let Some(c) = chars.next() {
            if c != '\\' {
                out.push(c);
                continue;
            }
            match chars.next() {
                Some('"') => out.push('"'),
                Some('\\') => out.push('\\'),
                Some('/') => out.push('/'),
                Some('t') => out.push('\t'),
                Some('n') => out.push('\n'),
                other => {
                    return Err(format!(
                        "the escape \\{} is not read",
                        other.map(String::from).unwrap_or_default()
                    ));
                }
            }
        }
        return Ok(out);
    }
    if value.starts_with(['[', '{', '&', '*', '!', '|', '>']) {
        return Err("expected a plain or quoted name".into());
    }
    Ok(value.to_owned())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The `metadata.yaml` of a two-file split bag, as `ros2 bag record` (Jazzy) writes it.
    pub(crate) const SPLIT_METADATA: &str = r#"rosbag2_bagfile_information:
  version: 9
  storage_identifier: mcap
  duration:
    nanoseconds: 1750000000
  starting_time:
    nanoseconds_since_epoch: 1699999999000000000
  message_count: 17
  topics_with_message_count:
    - topic_metadata:
        name: /tf
        type: tf2_msgs/msg/TFMessage
        serialization_format: cdr
        offered_qos_profiles:
          - history: keep_last
            depth: 100
        type_description_hash: RIHS01_e369
      message_count: 3
  compression_format: ""
  compression_mode: ""
  relative_file_paths:
    - run_0.mcap
    - run_1.mcap
  files:
    - path: run_0.mcap
      starting_time:
        nanoseconds_since_epoch: 1699999999000000000
      duration:
        nanoseconds: 1000000000
      message_count: 9
    - path: run_1.mcap
      starting_time:
        nanoseconds_since_epoch: 1700000001000000000
      duration:
        nanoseconds: 750000000
      message_count: 8
  custom_data: ~
  ros_distro: jazzy
"#;

    #[test]
    fn a_split_bags_metadata_lists_its_files_in_order() {
        let m = parse_metadata(Path::new("metadata.yaml"), SPLIT_METADATA).unwrap();
        assert_eq!(m.version, Some(9));
        assert_eq!(m.relative_file_paths.unwrap(), ["run_0.mcap", "run_1.mcap"]);
    }

    #[test]
    fn flow_lists_quotes_comments_and_unindented_items_read_too() {
        let p = Path::new("metadata.yaml");
        let text = "rosbag2_bagfile_information:\n  version: 5\n  relative_file_paths: ['a b.mcap', \"c.mcap\"]  # two\n";
        assert_eq!(
            parse_metadata(p, text)
                .unwrap()
                .relative_file_paths
                .unwrap(),
            ["a b.mcap", "c.mcap"]
        );
        let text = "# made by hand\nrosbag2_bagfile_information:\n  relative_file_paths:\n  - 'it''s.mcap'\n  - \"x\\\"y.mcap\"\n  storage_identifier: mcap\n";
        assert_eq!(
            parse_metadata(p, text)
                .unwrap()
                .relative_file_paths
                .unwrap(),
            ["it's.mcap", "x\"y.mcap"]
        );
    }

    #[test]
    fn metadata_the_importer_cannot_follow_is_refused_with_the_key_and_value() {
        let p = Path::new("bag/metadata.yaml");
        let err = |text: &str| parse_metadata(p, text).unwrap_err().to_string();
        // No list: the directory's files are read.
        for text in [
            "version: 5\n",
            "rosbag2_bagfile_information: {}\n",
            "rosbag2_bagfile_information:\n  version: 5\n",
        ] {
            assert_eq!(
                parse_metadata(p, text).unwrap().relative_file_paths,
                None,
                "{text}"
            );
        }
        // Each text, and what its error names.
        let cases: [(&str, &[&str]); 5] = [
            (
                "rosbag2_bagfile_information:\n  storage_identifier: sqlite3\n  relative_file_paths:\n    - a.db3\n",
                &["storage_identifier", "\"sqlite3\"", "ros2 bag convert"],
            ),
            (
                "rosbag2_bagfile_information:\n  compression_mode: FILE\n  compression_format: zstd\n  relative_file_paths:\n    - a.mcap.zstd\n",
                &["compression_mode", "\"FILE\""],
            ),
            (
                "rosbag2_bagfile_information:\n  relative_file_paths: []\n",
                &["no files"],
            ),
            (
                "rosbag2_bagfile_information:\n  version: five\n  relative_file_paths:\n    - a.mcap\n",
                &["rosbag2_bagfile_information.version", "five"],
            ),
            (
                "rosbag2_bagfile_information:\n  relative_file_paths:\n    - \"a.mcap\n",
                &["relative_file_paths[0]", "line 3"],
            ),
        ];
        for (text, needles) in cases {
            let e = err(text);
            for n in needles {
                assert!(e.contains(n) && e.contains("bag/metadata.yaml"), "{n}: {e}");
            }
        }
    }

    #[test]
    fn names_order_with_numbers_by_value() {
        let mut names = vec![
            "run_10.mcap",
            "run_2.mcap",
            "run_0.mcap",
            "a.mcap",
            "run_02.mcap",
        ];
        names.sort_by(|a, b| natural_order(a, b));
        assert_eq!(
            names,
            [
                "a.mcap",
                "run_0.mcap",
                "run_02.mcap",
                "run_2.mcap",
                "run_10.mcap"
            ]
        );
    }

    #[test]
    fn any_text_is_metadata_or_an_error() {
        let p = Path::new("metadata.yaml");
        for n in 0..SPLIT_METADATA.len() {
            if SPLIT_METADATA.is_char_boundary(n) {
                let _ = parse_metadata(p, &SPLIT_METADATA[..n]);
            }
        }
        for junk in [
            "rosbag2_bagfile_information:\n  relative_file_paths:\n    -",
            "rosbag2_bagfile_information:\n  relative_file_paths: [",
            "rosbag2_bagfile_information:\n  relative_file_paths: \"\\",
            "rosbag2_bagfile_information:\n\t- x",
        ] {
            let _ = parse_metadata(p, junk);
        }
    }
}
