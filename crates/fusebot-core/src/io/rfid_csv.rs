//! `rfid.csv`: raw RFID reads, one per row, with a header row.
//!
//! Required columns: `epc, antenna_x, antenna_y, antenna_z` (world frame, metres) and either
//! `range_m` (time-of-flight range, metres) or `phase_rad, frequency_hz` (wrapped phase,
//! radians; carrier, hertz). Optional: `rssi_dbm, timestamp_s`. Columns may come in any order;
//! unknown columns are ignored. A row whose `range_m` is empty is read as a phase read, so one
//! file may hold both kinds.

use super::error::{ScanError, read_text_capped, write_bytes};
use super::limits::{MAX_RFID_CSV_BYTES, MAX_RFID_ROWS};
use crate::catalog::Epc;
use crate::rf::{Measurement, RfidRead};
use nalgebra::Point3;
use std::path::Path;

/// Splits one CSV line into fields (double-quoted fields may contain commas and `""`).
fn split_line(line: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut cur = String::new();
    let mut quoted = false;
    let mut chars = line.chars().peekable();
    while let Some(c) = chars.next() {
        match c {
            '"' if quoted && chars.peek() == Some(&'"') => {
                cur.push('"');
                chars.next();
            }
            '"' => quoted = !quoted,
            ',' if !quoted => out.push(std::mem::take(&mut cur)),
            _ => cur.push(c),
        }
    }
    out.push(cur);
    out.into_iter().map(|s| s.trim().to_owned()).collect()
}

/// Reads `rfid.csv` (a regular file of at most [`MAX_RFID_CSV_BYTES`]).
pub fn read_rfid_csv(path: &Path) -> Result<Vec<RfidRead>, ScanError> {
    let text = read_text_capped(path, "RFID reads (rfid.csv)", MAX_RFID_CSV_BYTES)?;
    parse_rfid_csv(path, &text)
}

/// Parses the text of an `rfid.csv`; `path` is used in errors only. A column named twice in
/// the header, a row with more cells than the header, or more than [`MAX_RFID_ROWS`] rows is
/// an error.
pub fn parse_rfid_csv(path: &Path, text: &str) -> Result<Vec<RfidRead>, ScanError> {
    parse_rfid_csv_limited(path, text, MAX_RFID_ROWS)
}

fn parse_rfid_csv_limited(
    path: &Path,
    text: &str,
    max_rows: usize,
) -> Result<Vec<RfidRead>, ScanError> {
    let mut lines = data_lines(text);
    let Some((_, header)) = lines.next() else {
        return Err(ScanError::field(
            path,
            "header",
            "<empty file>",
            "expected a header row naming the columns",
        ));
    };
    let columns = Columns::from_header(path, split_line(header.trim_start_matches('\u{feff}')))?;
    columns.read_rows(path, lines, max_rows)
}

/// The columns of `rfid.csv` in the order [`rfid_csv_text`] writes them (and `docs/formats.md`
/// lists them).
pub const RFID_COLUMNS: [&str; 9] = [
    "epc",
    "antenna_x",
    "antenna_y",
    "antenna_z",
    "range_m",
    "phase_rad",
    "frequency_hz",
    "rssi_dbm",
    "timestamp_s",
];

/// Parses rows of reads that come without a header row, in the columns of [`RFID_COLUMNS`] in
/// that order (trailing empty cells may be left off); a line that is that header itself, a
/// blank line or a `#` line is skipped. Errors name `path` and `line N, column C`, `N`
/// counting the lines of `text` from 1. For reads that arrive a few rows at a time (a ROS
/// topic, see [`crate::io::bag`]).
pub fn parse_rfid_rows(path: &Path, text: &str) -> Result<Vec<RfidRead>, ScanError> {
    let header = RFID_COLUMNS.join(",");
    let columns = Columns::from_header(path, RFID_COLUMNS.map(str::to_owned).to_vec())?;
    let rows = data_lines(text).filter(|(_, l)| l.trim() != header);
    columns.read_rows(path, rows, MAX_RFID_ROWS)
}

/// The lines of `text` that hold data, with their 0-based line index: not blank, not `#`.
fn data_lines(text: &str) -> impl Iterator<Item = (usize, &str)> {
    text.lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty() && !l.trim_start().starts_with('#'))
}

/// Where each column of a header is.
struct Columns {
    header: Vec<String>,
    epc: usize,
    antenna: [usize; 3],
    range: Option<usize>,
    phase: Option<usize>,
    freq: Option<usize>,
    rssi: Option<usize>,
    time: Option<usize>,
}

impl Columns {
    /// Finds the columns of a header row, refusing a column named twice or a missing one.
    fn from_header(path: &Path, header: Vec<String>) -> Result<Self, ScanError> {
        for (i, name) in header.iter().enumerate() {
            if !name.is_empty() && header[..i].contains(name) {
                return Err(ScanError::field(
                    path,
                    "header",
                    header.join(","),
                    format!("column `{name}` appears more than once"),
                ));
            }
        }
        let col = |name: &str| header.iter().position(|h| h == name);
        let need = |name: &str| {
            col(name).ok_or_else(|| {
                ScanError::field(
                    path,
                    "header",
                    header.join(","),
                    format!("required column `{name}` is missing"),
                )
            })
        };
        let epc = need("epc")?;
        let antenna = [need("antenna_x")?, need("antenna_y")?, need("antenna_z")?];
        let (range, phase, freq) = (col("range_m"), col("phase_rad"), col("frequency_hz"));
        if range.is_none() && (phase.is_none() || freq.is_none()) {
            return Err(ScanError::field(
                path,
                "header",
                header.join(","),
                "need a `range_m` column, or both `phase_rad` and `frequency_hz`",
            ));
        }
        let (rssi, time) = (col("rssi_dbm"), col("timestamp_s"));
        Ok(Self {
            header,
            epc,
            antenna,
            range,
            phase,
            freq,
            rssi,
            time,
        })
    }

    /// Reads data rows (0-based line index, text), at most `max_rows` of them.
    fn read_rows<'t>(
        &self,
        path: &Path,
        lines: impl Iterator<Item = (usize, &'t str)>,
        max_rows: usize,
    ) -> Result<Vec<RfidRead>, ScanError> {
        let mut reads = Vec::new();
        for (i, line) in lines {
            let lineno = i + 1;
            if reads.len() == max_rows {
                return Err(ScanError::field(
                    path,
                    format!("line {lineno}"),
                    format!("row {}", max_rows + 1),
                    format!("more than {max_rows} rows of reads"),
                ));
            }
            reads.push(self.read_row(path, lineno, line)?);
        }
        Ok(reads)
    }

    /// Reads the row on line `lineno` (1-based).
    fn read_row(&self, path: &Path, lineno: usize, line: &str) -> Result<RfidRead, ScanError> {
        let header = &self.header;
        let fields = split_line(line);
        if fields.len() > header.len() {
            return Err(ScanError::field(
                path,
                format!("line {lineno}"),
                format!("{} cells", fields.len()),
                format!("the header names {} columns", header.len()),
            ));
        }
        let at = |c: usize| fields.get(c).map(String::as_str).unwrap_or("");
        let bad = |c: usize, reason: &str| {
            ScanError::field(
                path,
                format!("line {lineno}, column {}", header[c]),
                format!("{:?}", at(c)),
                reason.to_owned(),
            )
        };
        let number = |c: usize| -> Result<f64, ScanError> {
            at(c)
                .parse::<f64>()
                .ok()
                .filter(|x| x.is_finite())
                .ok_or_else(|| bad(c, "expected a finite number"))
        };
        let optional = |c: Option<usize>| -> Result<Option<f64>, ScanError> {
            match c {
                Some(c) if !at(c).is_empty() => number(c).map(Some),
                _ => Ok(None),
            }
        };
        if at(self.epc).is_empty() {
            return Err(bad(self.epc, "the EPC is empty"));
        }
        let [ax, ay, az] = self.antenna;
        let antenna = Point3::new(number(ax)?, number(ay)?, number(az)?);
        let measurement = match self.range.filter(|&c| !at(c).is_empty()) {
            Some(c) => {
                let r = number(c)?;
                if r < 0.0 {
                    return Err(bad(c, "a range cannot be negative"));
                }
                Measurement::Range { range_m: r }
            }
            None => match (self.phase, self.freq) {
                (Some(p), Some(f)) => {
                    let frequency_hz = number(f)?;
                    if frequency_hz <= 0.0 {
                        return Err(bad(f, "the frequency must be positive"));
                    }
                    Measurement::Phase {
                        phase_rad: number(p)?,
                        frequency_hz,
                    }
                }
                _ => {
                    return Err(bad(
                        self.range.unwrap_or(self.epc),
                        "the row has no range_m and the file has no phase columns",
                    ));
                }
            },
        };
        Ok(RfidRead {
            epc: Epc(at(self.epc).to_owned()),
            antenna_world: antenna,
            measurement,
            rssi_dbm: optional(self.rssi)?,
            timestamp_s: optional(self.time)?,
        })
    }
}

fn opt(x: Option<f64>) -> String {
    x.map(|v| v.to_string()).unwrap_or_default()
}

/// The CSV text of a list of reads, with every column (empty where a read has no value).
pub fn rfid_csv_text(reads: &[RfidRead]) -> String {
    let mut out = RFID_COLUMNS.join(",");
    out.push('\n');
    for r in reads {
        let a = r.antenna_world;
        let (range, phase, freq) = match r.measurement {
            Measurement::Range { range_m } => (Some(range_m), None, None),
            Measurement::Phase {
                phase_rad,
                frequency_hz,
            } => (None, Some(phase_rad), Some(frequency_hz)),
        };
        // Quoted where a bare EPC would split the row or make it a comment line.
        let epc = if r.epc.0.contains([',', '"']) || r.epc.0.trim_start().starts_with('#') {
            format!("\"{}\"", r.epc.0.replace('"', "\"\""))
        } else {
            r.epc.0.clone()
        };
        out.push_str(&format!(
            "{epc},{},{},{},{},{},{},{},{}\n",
            a.x,
            a.y,
            a.z,
            opt(range),
            opt(phase),
            opt(freq),
            opt(r.rssi_dbm),
            opt(r.timestamp_s)
        ));
    }
    out
}

/// Writes `rfid.csv`.
pub fn write_rfid_csv(path: &Path, reads: &[RfidRead]) -> Result<(), ScanError> {
    write_bytes(path, rfid_csv_text(reads).as_bytes())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trips_both_kinds() {
        let reads = vec![
            RfidRead {
                epc: Epc("E2,00".into()),
                antenna_world: Point3::new(0.1, -0.2, 0.35),
                measurement: Measurement::Range { range_m: 0.4 },
                rssi_dbm: Some(-55.5),
                timestamp_s: None,
            },
            RfidRead {
                epc: Epc("E3".into()),
                antenna_world: Point3::new(0.0, 0.0, 0.35),
                measurement: Measurement::Phase {
                    phase_rad: 1.25,
                    frequency_hz: 915e6,
                },
                rssi_dbm: None,
                timestamp_s: Some(2.0),
            },
        ];
        let back = parse_rfid_csv(Path::new("rfid.csv"), &rfid_csv_text(&reads)).unwrap();
        assert_eq!(back, reads);
    }

    #[test]
    fn an_epc_starting_with_a_hash_is_written_quoted_not_as_a_comment() {
        // Was written bare, so the row read back as a comment line and the read was lost.
        let reads = vec![RfidRead {
            epc: Epc("#E2".into()),
            antenna_world: Point3::new(0.0, 0.0, 0.35),
            measurement: Measurement::Range { range_m: 0.4 },
            rssi_dbm: None,
            timestamp_s: None,
        }];
        let text = rfid_csv_text(&reads);
        assert_eq!(
            parse_rfid_csv(Path::new("rfid.csv"), &text).unwrap(),
            reads,
            "{text}"
        );
    }

    #[test]
    fn unknown_columns_are_ignored_and_bad_cells_are_named() {
        let ok = "antenna_z,epc,antenna_x,antenna_y,range_m,gain\n0.35,A,0,0,0.3,9\n";
        assert_eq!(parse_rfid_csv(Path::new("rfid.csv"), ok).unwrap().len(), 1);
        let bad = "epc,antenna_x,antenna_y,antenna_z,range_m\nA,0,0,0.35,0.3\nB,0,zero,0.35,0.3\n";
        let e = parse_rfid_csv(Path::new("rfid.csv"), bad)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("line 3") && e.contains("antenna_y") && e.contains("zero"),
            "{e}"
        );
        let missing = "epc,antenna_x,antenna_y,antenna_z\nA,0,0,0\n";
        assert!(parse_rfid_csv(Path::new("rfid.csv"), missing).is_err());
    }

    #[test]
    fn phase_files_crlf_and_comments_parse() {
        let text = "# reader export\r\nepc,antenna_x,antenna_y,antenna_z,phase_rad,frequency_hz\r\n\r\nA,0.1,0,0.35,7.0,902750000\r\n";
        let reads = parse_rfid_csv(Path::new("rfid.csv"), text).unwrap();
        assert_eq!(reads.len(), 1);
        assert_eq!(
            reads[0].measurement,
            Measurement::Phase {
                phase_rad: 7.0,
                frequency_hz: 902.75e6
            }
        );
        assert_eq!(reads[0].rssi_dbm, None);
    }

    #[test]
    fn a_duplicate_column_is_an_error() {
        let text = "epc,antenna_x,antenna_y,antenna_z,range_m,range_m\nA,0,0,0.35,0.3,0.4\n";
        let e = parse_rfid_csv(Path::new("rfid.csv"), text)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("rfid.csv") && e.contains("header") && e.contains("`range_m` appears"),
            "{e}"
        );
    }

    #[test]
    fn a_row_with_extra_cells_names_its_line() {
        let text = "epc,antenna_x,antenna_y,antenna_z,range_m\nA,0,0,0.35,0.3\nB,0,0,0.35,0.3,9\n";
        let e = parse_rfid_csv(Path::new("rfid.csv"), text)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("rfid.csv") && e.contains("line 3") && e.contains("6 cells"),
            "{e}"
        );
    }

    #[test]
    fn rows_beyond_the_row_cap_are_an_error() {
        let text =
            "epc,antenna_x,antenna_y,antenna_z,range_m\nA,0,0,0.35,0.3\n# c\nB,0,0,0.35,0.3\n";
        let p = Path::new("rfid.csv");
        assert_eq!(parse_rfid_csv_limited(p, text, 2).unwrap().len(), 2);
        let e = parse_rfid_csv_limited(p, text, 1).unwrap_err().to_string();
        assert!(
            e.contains("line 4") && e.contains("more than 1 rows"),
            "{e}"
        );
    }

    #[test]
    fn bad_phase_rows_name_line_and_column() {
        let err = |text: &str| {
            parse_rfid_csv(Path::new("rfid.csv"), text)
                .unwrap_err()
                .to_string()
        };
        let head = "epc,antenna_x,antenna_y,antenna_z,phase_rad,frequency_hz\n";
        let e = err(&format!(
            "{head}A,0,0,0.35,1.0,915e6\nA,0,0,0.35,nan,915e6\n"
        ));
        assert!(e.contains("line 3, column phase_rad"), "{e}");
        let e = err(&format!("{head}A,0,0,0.35,1.0,-915e6\n"));
        assert!(
            e.contains("line 2, column frequency_hz") && e.contains("positive"),
            "{e}"
        );
        let e = err(&format!("{head}A,0,0\n"));
        assert!(e.contains("line 2, column antenna_z"), "{e}");
        let e = err("antenna_x,antenna_y,antenna_z,range_m\n0,0,0,1\n");
        assert!(e.contains("`epc` is missing"), "{e}");
        let e = err("epc,antenna_x,antenna_y,antenna_z,range_m\nA,0,0,0.35,-0.1\n");
        assert!(
            e.contains("line 2, column range_m") && e.contains("negative"),
            "{e}"
        );
    }
}
