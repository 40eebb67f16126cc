//! RFID reads on a ROS topic: `std_msgs/msg/String` messages whose `data` holds one read per
//! line, in the columns of `rfid.csv` in its order (without a header row):
//!
//! ```text
//! epc,antenna_x,antenna_y,antenna_z,range_m,phase_rad,frequency_hz,rssi_dbm,timestamp_s
//! ```
//!
//! The antenna position is in the world frame (metres), as in `rfid.csv`; a range read leaves
//! `phase_rad` and `frequency_hz` empty, a phase read leaves `range_m` empty, and trailing empty
//! cells may be left off (`E2801160600002,-0.2,-0.2,0.35,0.4123`). Blank lines, `#` lines and
//! a line that is the header itself are skipped. An empty `timestamp_s` is filled with the
//! message's log time (seconds since the Unix epoch).

use super::error::FieldError;
use super::messages::Stamp;
use crate::io::ScanError;
use crate::io::rfid_csv::parse_rfid_rows;
use crate::rf::RfidRead;
use std::path::Path;

/// The reads of one message's `data`, logged at `log_time`. An error names the line of `data`
/// (from 1) and the column at fault.
pub fn reads_of_message(data: &str, log_time: Stamp) -> Result<Vec<RfidRead>, FieldError> {
    let mut reads = parse_rfid_rows(Path::new("data"), data).map_err(|e| match e {
        ScanError::Field {
            field,
            value,
            reason,
            ..
        } => FieldError::new(format!("data: {field}"), value, reason),
        other => FieldError::new("data", "…", other.to_string()),
    })?;
    for r in &mut reads {
        r.timestamp_s.get_or_insert(log_time.seconds());
    }
    Ok(reads)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rf::Measurement;

    #[test]
    fn range_and_phase_lines_parse_and_empty_times_take_the_log_time() {
        let data = "# from the reader node\nE1,0.1,-0.2,0.35,0.41,,,-52.5,12.5\n\nE2,0,0,0.35,,2.88,902750000\nE3,0,0,0.4,0.3";
        let reads = reads_of_message(data, Stamp(1_700_000_000_500_000_000)).unwrap();
        assert_eq!(reads.len(), 3);
        assert_eq!(reads[0].measurement, Measurement::Range { range_m: 0.41 });
        assert_eq!(
            (reads[0].rssi_dbm, reads[0].timestamp_s),
            (Some(-52.5), Some(12.5))
        );
        assert!(matches!(reads[1].measurement, Measurement::Phase { .. }));
        assert_eq!(reads[2].timestamp_s, Some(1_700_000_000.5));
        let header = crate::io::rfid_csv::RFID_COLUMNS.join(",");
        assert_eq!(
            reads_of_message(&format!("{header}\nE1,0,0,0,1"), Stamp(0))
                .unwrap()
                .len(),
            1
        );
    }

    #[test]
    fn a_bad_cell_names_its_line_and_column() {
        let e = reads_of_message("E1,0,0,0.35,0.4\nE2,0,zero,0.35,0.4", Stamp(0)).unwrap_err();
        assert_eq!(e.field, "data: line 2, column antenna_y");
        assert_eq!(e.value, "\"zero\"");
        let e = reads_of_message("E1,0,0,0.35,0.4,,,,,9", Stamp(0)).unwrap_err();
        assert!(e.to_string().contains("10 cells"), "{e}");
    }
}
