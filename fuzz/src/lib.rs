//! What the fuzz targets share: reading an input as text, the round-trip check of a format
//! with a writer, and the image-size cap that stands in for a scan's intrinsics.

use fusebot_core::io::ScanError;
use std::fmt::Debug;
use std::path::Path;

/// Parses `data` with `parse` (text readers see only UTF-8: the file readers refuse other
/// bytes before parsing). When it parses, what `write` makes of the value must parse again,
/// and `same` checks the two values agree. Any panic is a finding.
pub fn round_trip<T: Debug>(
    data: &[u8],
    parse: impl Fn(&str) -> Result<T, ScanError>,
    write: impl Fn(&T) -> String,
    same: impl Fn(&T, &T),
) {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    if let Ok(value) = parse(text) {
        let written = write(&value);
        let back = parse(&written)
            .unwrap_or_else(|e| panic!("what was written does not read back: {e}\n{written}"));
        same(&value, &back);
    }
}

/// A scan checks every image's header against its intrinsics before decoding; this cap
/// stands in for them (the example scan's 320 × 240 fits), so that inputs declaring the
/// largest image the limits allow do not each allocate 128 MB.
pub const MAX_PIXELS: usize = 1 << 17;

/// The check a reader runs on an image's header: at most [`MAX_PIXELS`].
pub fn size_cap(path: &Path) -> impl Fn(usize, usize) -> Result<(), ScanError> + '_ {
    move |w, h| {
        if w * h <= MAX_PIXELS {
            Ok(())
        } else {
            Err(ScanError::field(
                path,
                "width × height",
                w * h,
                "over the fuzz cap",
            ))
        }
    }
}
