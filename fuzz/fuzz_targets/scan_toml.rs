//! The `scan.toml` reader on arbitrary text: a scan description or an error, never a panic.
//! What the writer makes of a description reads back as the same description.
#![no_main]

use fusebot_core::io::scan_config::{parse_scan_config, scan_config_toml};
use fusebot_fuzz::round_trip;
use libfuzzer_sys::fuzz_target;
use std::path::Path;

fuzz_target!(|data: &[u8]| {
    let path = Path::new("scan.toml");
    round_trip(
        data,
        |t| parse_scan_config(path, t),
        scan_config_toml,
        |a, b| {
            assert_eq!(a.workspace, b.workspace);
            assert_eq!(a.target, b.target);
            assert_eq!((a.depth_scale, a.max_range), (b.depth_scale, b.max_range));
        },
    );
});
