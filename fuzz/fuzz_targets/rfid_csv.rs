//! The `rfid.csv` reader on arbitrary text: reads or an error, never a panic. What the
//! writer makes of the reads reads back as the same reads.
#![no_main]

use fusebot_core::io::rfid_csv::{parse_rfid_csv, rfid_csv_text};
use fusebot_fuzz::round_trip;
use libfuzzer_sys::fuzz_target;
use std::path::Path;

fuzz_target!(|data: &[u8]| {
    let path = Path::new("rfid.csv");
    round_trip(
        data,
        |t| parse_rfid_csv(path, t),
        |r| rfid_csv_text(r),
        |a, b| assert_eq!(a, b),
    );
});
