//! The `tags.json` reader on arbitrary text: a tag document or an error, never a panic. What
//! the writer makes of a document reads back as the same document.
#![no_main]

use fusebot_core::io::tags::{parse_tags, tags_json};
use fusebot_fuzz::round_trip;
use libfuzzer_sys::fuzz_target;
use std::path::Path;

fuzz_target!(|data: &[u8]| {
    let path = Path::new("tags.json");
    round_trip(
        data,
        |t| parse_tags(path, t),
        tags_json,
        |a, b| assert_eq!(a, b),
    );
});
