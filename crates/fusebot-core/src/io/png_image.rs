//! PNG images: 16-bit depth, 8/16-bit label images, 8-bit RGB.
//!
//! Every reader checks the image's size from its header before decoding a pixel: against
//! [`MAX_IMAGE_SIDE`] and [`MAX_IMAGE_PIXELS`] always, and against the size the caller
//! expects (the intrinsics' `width × height`) when it gives a [`SizeCheck`].

use super::error::{ScanError, open_regular, write_bytes};
use super::limits::{MAX_BINARY_BYTES, MAX_IMAGE_PIXELS, MAX_IMAGE_SIDE};
use super::output::Outputs;
use crate::image::{DepthImage, RgbImage};
use png::{BitDepth, ColorType};
use std::io::{BufRead, BufReader, Cursor, Seek};
use std::path::Path;

/// A check of an image's `(width, height)` in pixels, run on the PNG header before any pixel
/// is decoded (e.g. "must match `intrinsics.json`").
pub type SizeCheck<'a> = &'a dyn Fn(usize, usize) -> Result<(), ScanError>;

/// A decoded PNG's pixels in the file's own layout (16-bit samples as native `u16`).
struct Decoded {
    width: usize,
    height: usize,
    color: ColorType,
    depth: BitDepth,
    bytes: Vec<u8>,
}

/// Checks an image size declared by a file against [`MAX_IMAGE_SIDE`] and
/// [`MAX_IMAGE_PIXELS`]; `path` names the file in the error.
pub fn check_image_limits(path: &Path, width: usize, height: usize) -> Result<(), ScanError> {
    for (field, n) in [("width", width), ("height", height)] {
        if n > MAX_IMAGE_SIDE {
            return Err(ScanError::field(
                path,
                field,
                n,
                format!("an image side may be at most {MAX_IMAGE_SIDE} pixels"),
            ));
        }
    }
    if width.saturating_mul(height) > MAX_IMAGE_PIXELS {
        return Err(ScanError::field(
            path,
            "width × height",
            format!("{width}×{height}"),
            format!("an image may have at most {MAX_IMAGE_PIXELS} pixels"),
        ));
    }
    Ok(())
}

/// Where a PNG's bytes come from: a file (a regular file of at most [`MAX_BINARY_BYTES`]) or
/// bytes already in memory. `path` names the file in errors either way.
#[derive(Clone, Copy)]
enum Source<'a> {
    File,
    Bytes(&'a [u8]),
}

fn decode(
    path: &Path,
    source: Source<'_>,
    what: &str,
    expand: bool,
    check: Option<SizeCheck<'_>>,
) -> Result<Decoded, ScanError> {
    match source {
        Source::File => {
            let file = open_regular(path, what, MAX_BINARY_BYTES)?;
            decode_from(path, BufReader::new(file), expand, check)
        }
        Source::Bytes(bytes) => decode_from(path, Cursor::new(bytes), expand, check),
    }
}

fn decode_from<R: BufRead + Seek>(
    path: &Path,
    input: R,
    expand: bool,
    check: Option<SizeCheck<'_>>,
) -> Result<Decoded, ScanError> {
    let mut decoder = png::Decoder::new(input);
    if expand {
        decoder.set_transformations(png::Transformations::EXPAND | png::Transformations::STRIP_16);
    }
    let mut reader = decoder
        .read_info()
        .map_err(|e| ScanError::syntax(path, format!("invalid PNG: {e}")))?;
    let (width, height) = {
        let info = reader.info();
        check_palette(path, info)?;
        (info.width as usize, info.height as usize)
    };
    check_image_limits(path, width, height)?;
    if let Some(check) = check {
        check(width, height)?;
    }
    let size = reader
        .output_buffer_size()
        .ok_or_else(|| ScanError::syntax(path, "PNG image too large"))?;
    let mut bytes = vec![0u8; size];
    let frame = reader
        .next_frame(&mut bytes)
        .map_err(|e| ScanError::syntax(path, format!("invalid PNG: {e}")))?;
    bytes.truncate(frame.buffer_size());
    Ok(Decoded {
        width: frame.width as usize,
        height: frame.height as usize,
        color: frame.color_type,
        depth: frame.bit_depth,
        bytes,
    })
}

/// A palette (`PLTE`) of whole RGB entries, at most 256, and a transparency table (`tRNS`) no
/// longer than it: the `png` crate indexes both without checking them and panics on a palette
/// whose length is not a multiple of 3 (found by the `color_png` fuzz target).
fn check_palette(path: &Path, info: &png::Info<'_>) -> Result<(), ScanError> {
    let Some(palette) = info.palette.as_deref() else {
        return Ok(());
    };
    let n = palette.len();
    if n == 0 || n % 3 != 0 || n > 3 * 256 {
        return Err(ScanError::syntax(
            path,
            format!(
                "invalid PNG: a PLTE chunk of {n} bytes (a palette is 1 to 256 RGB entries, 3 bytes each)"
            ),
        ));
    }
    if info.color_type == ColorType::Indexed
        && let Some(trns) = info.trns.as_deref()
        && trns.len() > n / 3
    {
        return Err(ScanError::syntax(
            path,
            format!(
                "invalid PNG: a tRNS chunk of {} entries for a palette of {}",
                trns.len(),
                n / 3
            ),
        ));
    }
    Ok(())
}

fn bit_depth_number(d: BitDepth) -> u8 {
    match d {
        BitDepth::One => 1,
        BitDepth::Two => 2,
        BitDepth::Four => 4,
        BitDepth::Eight => 8,
        BitDepth::Sixteen => 16,
    }
}

fn color_name(c: ColorType) -> &'static str {
    match c {
        ColorType::Grayscale => "grayscale",
        ColorType::Rgb => "rgb",
        ColorType::Indexed => "indexed",
        ColorType::GrayscaleAlpha => "grayscale+alpha",
        ColorType::Rgba => "rgba",
    }
}

/// Reads a 16-bit greyscale PNG of raw values (big-endian in the file).
pub fn read_gray16(path: &Path, what: &str) -> Result<(usize, usize, Vec<u16>), ScanError> {
    read_gray16_checked(path, what, None)
}

/// [`read_gray16`], with the size checked from the header by `check` before decoding.
pub fn read_gray16_checked(
    path: &Path,
    what: &str,
    check: Option<SizeCheck<'_>>,
) -> Result<(usize, usize, Vec<u16>), ScanError> {
    gray16(path, Source::File, what, check)
}

/// Decodes a greyscale PNG; another colour type is an error saying `what` must be `kind`.
fn decode_grey(
    path: &Path,
    source: Source<'_>,
    what: &str,
    kind: &str,
    check: Option<SizeCheck<'_>>,
) -> Result<Decoded, ScanError> {
    let d = decode(path, source, what, false, check)?;
    if d.color != ColorType::Grayscale {
        return Err(ScanError::field(
            path,
            "color_type",
            color_name(d.color),
            format!("{what} must be {kind}"),
        ));
    }
    Ok(d)
}

/// 16-bit samples, big-endian in a PNG.
fn samples16(bytes: &[u8]) -> Vec<u16> {
    bytes
        .chunks_exact(2)
        .map(|c| u16::from_be_bytes([c[0], c[1]]))
        .collect()
}

fn gray16(
    path: &Path,
    source: Source<'_>,
    what: &str,
    check: Option<SizeCheck<'_>>,
) -> Result<(usize, usize, Vec<u16>), ScanError> {
    let d = decode_grey(path, source, what, "a single-channel greyscale PNG", check)?;
    if d.depth != BitDepth::Sixteen {
        return Err(ScanError::field(
            path,
            "bit_depth",
            bit_depth_number(d.depth),
            format!("{what} must be a 16-bit PNG"),
        ));
    }
    Ok((d.width, d.height, samples16(&d.bytes)))
}

/// Reads a 16-bit depth PNG and scales it to metres (`value · depth_scale`; 0 stays "no reading").
pub fn read_depth_png(path: &Path, depth_scale: f64) -> Result<DepthImage, ScanError> {
    read_depth_png_checked(path, depth_scale, None)
}

/// [`read_depth_png`], with the size checked from the header by `check` before decoding.
pub fn read_depth_png_checked(
    path: &Path,
    depth_scale: f64,
    check: Option<SizeCheck<'_>>,
) -> Result<DepthImage, ScanError> {
    depth_png(path, Source::File, depth_scale, check)
}

/// [`read_depth_png_checked`] on the bytes of a PNG file already in memory; `path` names the
/// file in errors only.
pub fn parse_depth_png(
    path: &Path,
    bytes: &[u8],
    depth_scale: f64,
    check: Option<SizeCheck<'_>>,
) -> Result<DepthImage, ScanError> {
    depth_png(path, Source::Bytes(bytes), depth_scale, check)
}

fn depth_png(
    path: &Path,
    source: Source<'_>,
    depth_scale: f64,
    check: Option<SizeCheck<'_>>,
) -> Result<DepthImage, ScanError> {
    let (w, h, raw) = gray16(path, source, "depth image", check)?;
    let data = raw
        .iter()
        .map(|&v| (v as f64 * depth_scale) as f32)
        .collect();
    Ok(DepthImage::new(w, h, data).expect("decoded size matches"))
}

/// Reads a label image (8- or 16-bit greyscale; 0 = background).
pub fn read_labels_png(path: &Path, what: &str) -> Result<(usize, usize, Vec<u16>), ScanError> {
    read_labels_png_checked(path, what, None)
}

/// [`read_labels_png`], with the size checked from the header by `check` before decoding.
pub fn read_labels_png_checked(
    path: &Path,
    what: &str,
    check: Option<SizeCheck<'_>>,
) -> Result<(usize, usize, Vec<u16>), ScanError> {
    labels_png(path, Source::File, what, check)
}

/// [`read_labels_png_checked`] on the bytes of a PNG file already in memory; `path` names the
/// file in errors only.
pub fn parse_labels_png(
    path: &Path,
    bytes: &[u8],
    what: &str,
    check: Option<SizeCheck<'_>>,
) -> Result<(usize, usize, Vec<u16>), ScanError> {
    labels_png(path, Source::Bytes(bytes), what, check)
}

fn labels_png(
    path: &Path,
    source: Source<'_>,
    what: &str,
    check: Option<SizeCheck<'_>>,
) -> Result<(usize, usize, Vec<u16>), ScanError> {
    let d = decode_grey(path, source, what, "a greyscale label PNG", check)?;
    let labels = match d.depth {
        BitDepth::Sixteen => samples16(&d.bytes),
        BitDepth::Eight => d.bytes.iter().map(|&b| b as u16).collect(),
        other => {
            return Err(ScanError::field(
                path,
                "bit_depth",
                bit_depth_number(other),
                format!("{what} must be an 8- or 16-bit PNG"),
            ));
        }
    };
    Ok((d.width, d.height, labels))
}

/// Reads a colour PNG as 8-bit RGB (palette and greyscale are expanded, alpha dropped, 16-bit
/// samples reduced to 8).
pub fn read_rgb_png(path: &Path) -> Result<RgbImage, ScanError> {
    read_rgb_png_checked(path, None)
}

/// [`read_rgb_png`], with the size checked from the header by `check` before decoding.
pub fn read_rgb_png_checked(
    path: &Path,
    check: Option<SizeCheck<'_>>,
) -> Result<RgbImage, ScanError> {
    rgb_png(path, Source::File, check)
}

/// [`read_rgb_png_checked`] on the bytes of a PNG file already in memory; `path` names the
/// file in errors only.
pub fn parse_rgb_png(
    path: &Path,
    bytes: &[u8],
    check: Option<SizeCheck<'_>>,
) -> Result<RgbImage, ScanError> {
    rgb_png(path, Source::Bytes(bytes), check)
}

fn rgb_png(
    path: &Path,
    source: Source<'_>,
    check: Option<SizeCheck<'_>>,
) -> Result<RgbImage, ScanError> {
    let d = decode(path, source, "colour image", true, check)?;
    let px = d.width * d.height;
    let rgb: Vec<u8> = match d.color {
        ColorType::Rgb => d.bytes,
        ColorType::Rgba => d
            .bytes
            .chunks_exact(4)
            .flat_map(|c| [c[0], c[1], c[2]])
            .collect(),
        ColorType::Grayscale => d.bytes.iter().flat_map(|&g| [g, g, g]).collect(),
        ColorType::GrayscaleAlpha => d
            .bytes
            .chunks_exact(2)
            .flat_map(|c| [c[0], c[0], c[0]])
            .collect(),
        ColorType::Indexed => {
            return Err(ScanError::field(
                path,
                "color_type",
                "indexed",
                "palette could not be expanded",
            ));
        }
    };
    if rgb.len() != 3 * px {
        return Err(ScanError::syntax(
            path,
            "PNG pixel data has an unexpected size",
        ));
    }
    Ok(RgbImage::new(d.width, d.height, rgb).expect("size checked"))
}

fn encode(
    width: usize,
    height: usize,
    color: ColorType,
    depth: BitDepth,
    data: &[u8],
) -> Result<Vec<u8>, png::EncodingError> {
    let mut out = Vec::new();
    {
        let mut enc = png::Encoder::new(&mut out, width as u32, height as u32);
        enc.set_color(color);
        enc.set_depth(depth);
        enc.set_compression(png::Compression::Fast);
        let mut writer = enc.write_header()?;
        writer.write_image_data(data)?;
        writer.finish()?;
    }
    Ok(out)
}

/// An encoding error named after the file it was meant for.
fn encoded(path: &Path, r: Result<Vec<u8>, png::EncodingError>) -> Result<Vec<u8>, ScanError> {
    r.map_err(|e| ScanError::syntax(path, format!("cannot encode PNG: {e}")))
}

/// A 16-bit greyscale PNG of raw values, encoded for `path` (named by an encoding error).
pub fn gray16_png_bytes(
    path: &Path,
    width: usize,
    height: usize,
    values: &[u16],
) -> Result<Vec<u8>, ScanError> {
    let bytes: Vec<u8> = values.iter().flat_map(|v| v.to_be_bytes()).collect();
    encoded(
        path,
        encode(
            width,
            height,
            ColorType::Grayscale,
            BitDepth::Sixteen,
            &bytes,
        ),
    )
}

/// Writes a 16-bit greyscale PNG of raw values ([`gray16_png_bytes`]).
pub fn write_gray16(
    path: &Path,
    width: usize,
    height: usize,
    values: &[u16],
) -> Result<(), ScanError> {
    write_bytes(path, &gray16_png_bytes(path, width, height, values)?)
}

/// A depth image as a 16-bit PNG in units of `depth_scale` metres (values are rounded;
/// depths beyond the 16-bit range and non-finite values become 0, "no reading"), encoded for
/// `path`.
pub fn depth_png_bytes(
    path: &Path,
    depth: &DepthImage,
    depth_scale: f64,
) -> Result<Vec<u8>, ScanError> {
    let raw: Vec<u16> = depth
        .as_slice()
        .iter()
        .map(|&d| {
            let v = (d as f64 / depth_scale).round();
            if DepthImage::is_valid(d) && v <= u16::MAX as f64 {
                v as u16
            } else {
                0
            }
        })
        .collect();
    gray16_png_bytes(path, depth.width(), depth.height(), &raw)
}

/// Writes a depth image as a 16-bit PNG ([`depth_png_bytes`]).
pub fn write_depth_png(path: &Path, depth: &DepthImage, depth_scale: f64) -> Result<(), ScanError> {
    write_bytes(path, &depth_png_bytes(path, depth, depth_scale)?)
}

/// An 8-bit RGB PNG, encoded for `path` (named by an encoding error).
pub fn rgb_png_bytes(path: &Path, image: &RgbImage) -> Result<Vec<u8>, ScanError> {
    encoded(
        path,
        encode(
            image.width(),
            image.height(),
            ColorType::Rgb,
            BitDepth::Eight,
            image.as_bytes(),
        ),
    )
}

/// Stages an 8-bit RGB PNG at `path` (described as `what` in errors) into `out`.
pub fn stage_rgb_png(
    out: &mut Outputs,
    path: &Path,
    what: &str,
    image: &RgbImage,
) -> Result<(), ScanError> {
    Ok(out.put(path, what, &rgb_png_bytes(path, image)?)?)
}

/// Writes an 8-bit RGB PNG ([`rgb_png_bytes`]).
pub fn write_rgb_png(path: &Path, image: &RgbImage) -> Result<(), ScanError> {
    write_bytes(path, &rgb_png_bytes(path, image)?)
}

/// Writes an 8-bit greyscale PNG.
pub fn write_gray8(
    path: &Path,
    width: usize,
    height: usize,
    values: &[u8],
) -> Result<(), ScanError> {
    let bytes = encoded(
        path,
        encode(width, height, ColorType::Grayscale, BitDepth::Eight, values),
    )?;
    write_bytes(path, &bytes)
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    #[test]
    fn a_palette_whose_length_is_not_whole_rgb_entries_is_an_error_not_a_panic() {
        // Found by the `color_png` fuzz target: a PLTE chunk of 265 bytes made the png crate
        // index past the palette's end.
        let bytes = include_bytes!("../../../../fuzz/corpus/color_png/seed-bad-plte-length");
        let p = Path::new("000.color.png");
        let e = parse_rgb_png(p, bytes, None).unwrap_err().to_string();
        assert!(
            e.contains("000.color.png") && e.contains("PLTE chunk of 265 bytes"),
            "{e}"
        );
        let e = parse_labels_png(p, bytes, "masks", None)
            .unwrap_err()
            .to_string();
        assert!(e.contains("PLTE"), "{e}");
    }

    #[test]
    fn depth_round_trips_in_millimetres() {
        let dir = std::env::temp_dir().join(format!("fusebot-png-{}", std::process::id()));
        let p = dir.join("d.png");
        let depth = DepthImage::new(3, 2, vec![0.0, 0.5, 1.234, 65.535, 0.001, f32::NAN]).unwrap();
        write_depth_png(&p, &depth, 0.001).unwrap();
        let back = read_depth_png(&p, 0.001).unwrap();
        let want = [0.0, 0.5, 1.234, 65.535, 0.001, 0.0];
        for (a, b) in back.as_slice().iter().zip(want) {
            assert!((a - b).abs() < 1e-6, "{a} vs {b}");
        }
        std::fs::remove_dir_all(dir).ok();
    }

    #[test]
    fn parsing_bytes_and_reading_the_file_agree() {
        let dir = std::env::temp_dir().join(format!("fusebot-pngbytes-{}", std::process::id()));
        let p = dir.join("000.depth.png");
        let depth = DepthImage::new(3, 2, vec![0.0, 0.5, 1.25, 2.0, 0.001, 0.3]).unwrap();
        write_depth_png(&p, &depth, 0.001).unwrap();
        let bytes = std::fs::read(&p).unwrap();
        assert_eq!(
            parse_depth_png(&p, &bytes, 0.001, None).unwrap(),
            read_depth_png(&p, 0.001).unwrap()
        );
        assert_eq!(
            parse_labels_png(&p, &bytes, "instance masks", None).unwrap(),
            read_labels_png(&p, "instance masks").unwrap()
        );
        let e = parse_depth_png(&p, &bytes[..bytes.len() / 2], 0.001, None)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("000.depth.png") && e.contains("invalid PNG"),
            "{e}"
        );
        std::fs::remove_dir_all(dir).ok();
    }

    /// A PNG of about 80 bytes whose header declares `width × height` and whose one IDAT
    /// chunk is an empty zlib stream: the header asks for gigabytes, the file holds no pixels.
    pub(crate) fn header_only_png(
        width: u32,
        height: u32,
        depth: BitDepth,
        color: ColorType,
    ) -> Vec<u8> {
        let mut out = Vec::new();
        let mut enc = png::Encoder::new(&mut out, width, height);
        enc.set_color(color);
        enc.set_depth(depth);
        let mut writer = enc.write_header().unwrap();
        writer
            .write_chunk(png::chunk::IDAT, &[0x78, 0x9c, 0x03, 0, 0, 0, 0, 1])
            .unwrap();
        writer.finish().unwrap();
        out
    }

    #[test]
    fn a_png_declaring_a_huge_size_is_refused_from_its_header() {
        let dir = std::env::temp_dir().join(format!("fusebot-pnghuge-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("000.depth.png");
        // 100 000 × 100 000 at 16 bits would be 20 GB: refused before any allocation.
        std::fs::write(
            &p,
            header_only_png(100_000, 100_000, BitDepth::Sixteen, ColorType::Grayscale),
        )
        .unwrap();
        let e = read_depth_png(&p, 0.001).unwrap_err().to_string();
        assert!(
            e.contains("000.depth.png") && e.contains("width") && e.contains("100000"),
            "{e}"
        );
        let c = dir.join("000.color.png");
        std::fs::write(
            &c,
            header_only_png(640, 100_000, BitDepth::Eight, ColorType::Rgb),
        )
        .unwrap();
        let e = read_rgb_png(&c).unwrap_err().to_string();
        assert!(e.contains("000.color.png") && e.contains("height"), "{e}");
        let m = dir.join("000.masks.png");
        std::fs::write(
            &m,
            header_only_png(9000, 9000, BitDepth::Eight, ColorType::Grayscale),
        )
        .unwrap();
        let e = read_labels_png(&m, "instance masks")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("width × height") && e.contains("9000×9000"),
            "{e}"
        );
        std::fs::remove_dir_all(dir).ok();
    }

    #[test]
    fn the_size_check_runs_before_decoding() {
        let dir = std::env::temp_dir().join(format!("fusebot-pngcheck-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("d.png");
        // Within the absolute cap but not the expected size; its pixel data is missing, so a
        // decode would fail with a different error.
        std::fs::write(
            &p,
            header_only_png(8000, 6000, BitDepth::Sixteen, ColorType::Grayscale),
        )
        .unwrap();
        let check = |w: usize, h: usize| {
            Err(ScanError::field(
                Path::new("intrinsics.json"),
                "width",
                640,
                format!("{w}×{h}"),
            ))
        };
        let e = read_depth_png_checked(&p, 0.001, Some(&check))
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("intrinsics.json") && e.contains("8000×6000"),
            "{e}"
        );
        std::fs::remove_dir_all(dir).ok();
    }

    #[test]
    fn eight_bit_depth_is_rejected_by_name() {
        let dir = std::env::temp_dir().join(format!("fusebot-png8-{}", std::process::id()));
        let p = dir.join("d.png");
        write_gray8(&p, 2, 2, &[1, 2, 3, 4]).unwrap();
        let err = read_depth_png(&p, 0.001).unwrap_err().to_string();
        assert!(
            err.contains("bit_depth") && err.contains('8') && err.contains("d.png"),
            "{err}"
        );
        std::fs::remove_dir_all(dir).ok();
    }
}
