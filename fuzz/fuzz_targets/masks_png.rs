//! The instance-mask PNG reader (8- or 16-bit labels) on arbitrary bytes, then the
//! renumbering into instances: masks or an error, never a panic.
#![no_main]

use fusebot_core::io::png_image::parse_labels_png;
use fusebot_core::vision::InstanceMasks;
use fusebot_fuzz::size_cap;
use libfuzzer_sys::fuzz_target;
use std::path::Path;

fuzz_target!(|data: &[u8]| {
    let path = Path::new("frames/000.masks.png");
    let check = size_cap(path);
    if let Ok((w, h, labels)) = parse_labels_png(path, data, "instance masks", Some(&check)) {
        assert_eq!(labels.len(), w * h);
        let masks = InstanceMasks::from_labels(w, h, labels).expect("size matches");
        assert!(masks.count() <= w * h);
    }
});
