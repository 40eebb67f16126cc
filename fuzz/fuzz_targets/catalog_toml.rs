//! The `catalog.toml` reader on arbitrary text: a catalog or an error, never a panic. What
//! the writer makes of a catalog reads back as the same catalog.
#![no_main]

use fusebot_core::io::catalog::{catalog_toml, parse_catalog};
use fusebot_fuzz::round_trip;
use libfuzzer_sys::fuzz_target;
use std::path::Path;

fuzz_target!(|data: &[u8]| {
    let path = Path::new("catalog.toml");
    round_trip(
        data,
        |t| parse_catalog(path, t),
        catalog_toml,
        |a, b| assert_eq!(a, b),
    );
});
