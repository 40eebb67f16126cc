//! The colour PNG reader (any colour type, expanded to 8-bit RGB) on arbitrary bytes: an
//! image or an error, never a panic.
#![no_main]

use fusebot_core::io::png_image::parse_rgb_png;
use fusebot_fuzz::size_cap;
use libfuzzer_sys::fuzz_target;
use std::path::Path;

fuzz_target!(|data: &[u8]| {
    let path = Path::new("frames/000.color.png");
    if let Ok(image) = parse_rgb_png(path, data, Some(&size_cap(path))) {
        assert_eq!(image.as_bytes().len(), 3 * image.width() * image.height());
    }
});
