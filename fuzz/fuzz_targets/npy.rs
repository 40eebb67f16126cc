//! The `.npy` reader on arbitrary bytes, both as a generic array (grids) and as a depth
//! frame: an array or an error, never a panic. A decoded array encodes back to bytes that
//! decode to the same array.
#![no_main]

use fusebot_core::io::npy::{self, NpyData};
use fusebot_core::io::scan::parse_depth_npy;
use libfuzzer_sys::fuzz_target;
use std::path::Path;

fn encode(a: &npy::NpyArray) -> Vec<u8> {
    match &a.data {
        NpyData::F32(v) => npy::encode(&a.shape, v),
        NpyData::F64(v) => npy::encode(&a.shape, v),
        NpyData::U8(v) => npy::encode(&a.shape, v),
        NpyData::U16(v) => npy::encode(&a.shape, v),
        _ => unreachable!("a type the reader does not produce"),
    }
}

fuzz_target!(|data: &[u8]| {
    let path = Path::new("grid.npy");
    if let Ok(a) = npy::decode(path, data) {
        // Written bytes are compared, not values, so that NaN compares equal to itself.
        let bytes = encode(&a);
        let back = npy::decode(path, &bytes).expect("an encoded array decodes");
        assert_eq!(back.shape, a.shape);
        assert_eq!(encode(&back), bytes);
    }
    if let Ok(depth) = parse_depth_npy(Path::new("frames/000.depth.npy"), data, None) {
        assert_eq!(depth.as_slice().len(), depth.width() * depth.height());
        assert!(depth.as_slice().iter().all(|d| d.is_finite() && *d >= 0.0));
    }
});
