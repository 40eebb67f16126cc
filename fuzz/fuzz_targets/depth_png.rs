//! The 16-bit depth PNG reader on arbitrary bytes: a depth image or an error, never a panic.
#![no_main]

use fusebot_core::io::png_image::parse_depth_png;
use fusebot_fuzz::size_cap;
use libfuzzer_sys::fuzz_target;
use std::path::Path;

fuzz_target!(|data: &[u8]| {
    let path = Path::new("frames/000.depth.png");
    if let Ok(depth) = parse_depth_png(path, data, 0.001, Some(&size_cap(path))) {
        assert_eq!(depth.as_slice().len(), depth.width() * depth.height());
        assert!(depth.as_slice().iter().all(|d| d.is_finite() && *d >= 0.0));
    }
});
