//! The `intrinsics.json` reader on arbitrary text: intrinsics within the image limits or an
//! error, never a panic.
#![no_main]

use fusebot_core::io::intrinsics::parse_intrinsics;
use fusebot_core::io::limits::{MAX_IMAGE_PIXELS, MAX_IMAGE_SIDE};
use libfuzzer_sys::fuzz_target;
use std::path::Path;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    if let Ok(k) = parse_intrinsics(Path::new("intrinsics.json"), text) {
        assert!((1..=MAX_IMAGE_SIDE).contains(&k.width));
        assert!((1..=MAX_IMAGE_SIDE).contains(&k.height));
        assert!(k.width * k.height <= MAX_IMAGE_PIXELS);
        assert!(k.fx > 0.0 && k.fx.is_finite() && k.fy > 0.0 && k.fy.is_finite());
        assert!(k.ppx.is_finite() && k.ppy.is_finite());
    }
});
