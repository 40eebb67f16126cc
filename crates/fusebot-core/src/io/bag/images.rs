//! `sensor_msgs/msg/Image` pixels to the scan's images: depth to 16-bit millimetres, colour
//! to 8-bit RGB.
//!
//! Depth encodings (REP 118): `16UC1` and `mono16` are millimetres, copied as they are (so the
//! scan's `depth_scale` is 0.001); `32FC1` is metres, rounded to the millimetre, and NaN,
//! infinite, zero or negative values, like values beyond 65.535 m, become 0 ("no reading").
//! Colour encodings: `rgb8` and `bgr8`. Any other encoding is refused. `is_bigendian` is
//! honoured for the multi-byte encodings; `step` (bytes per row) may exceed the pixels' bytes
//! (padding), and `data` must hold exactly `step × height` bytes.

use super::error::FieldError;
use super::messages::Image;
use crate::image::RgbImage;
use crate::io::limits::{MAX_IMAGE_PIXELS, MAX_IMAGE_SIDE};

/// Metres per unit of the depth PNGs the importer writes: millimetres.
pub const IMPORTED_DEPTH_SCALE: f64 = 0.001;

/// How a depth image's pixels are stored.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DepthEncoding {
    /// `16UC1` or `mono16`: unsigned 16-bit millimetres.
    Millimetres16,
    /// `32FC1`: 32-bit float metres.
    Metres32,
}

impl DepthEncoding {
    /// The encoding of `name`, if it is a depth encoding the importer reads.
    pub fn from_name(name: &str) -> Option<Self> {
        match name {
            "16UC1" | "mono16" => Some(Self::Millimetres16),
            "32FC1" => Some(Self::Metres32),
            _ => None,
        }
    }

    fn bytes_per_pixel(self) -> usize {
        match self {
            Self::Millimetres16 => 2,
            Self::Metres32 => 4,
        }
    }
}

/// The depth encodings read, for messages.
pub const DEPTH_ENCODINGS: &str = "16UC1 (millimetres), mono16 (millimetres) or 32FC1 (metres)";
/// The colour encodings read, for messages.
pub const COLOR_ENCODINGS: &str = "rgb8 or bgr8";

/// Checks a depth image's encoding, size and layout without converting it.
pub fn check_depth(image: &Image<'_>) -> Result<DepthEncoding, FieldError> {
    let encoding = DepthEncoding::from_name(&image.encoding).ok_or_else(|| {
        FieldError::new(
            "encoding",
            format!("{:?}", image.encoding),
            format!("a depth image must be {DEPTH_ENCODINGS}"),
        )
    })?;
    check_layout(image, encoding.bytes_per_pixel())?;
    Ok(encoding)
}

/// The depth image in millimetres, row-major, 0 = no reading.
pub fn depth_millimetres(image: &Image<'_>) -> Result<Vec<u16>, FieldError> {
    let encoding = check_depth(image)?;
    let big = image.is_bigendian;
    let pixels = rows(image, encoding.bytes_per_pixel());
    Ok(match encoding {
        DepthEncoding::Millimetres16 => pixels
            .map(|b| {
                let b = [b[0], b[1]];
                if big {
                    u16::from_be_bytes(b)
                } else {
                    u16::from_le_bytes(b)
                }
            })
            .collect(),
        DepthEncoding::Metres32 => pixels
            .map(|b| {
                let b = [b[0], b[1], b[2], b[3]];
                let metres = if big {
                    f32::from_be_bytes(b)
                } else {
                    f32::from_le_bytes(b)
                };
                millimetres(metres)
            })
            .collect(),
    })
}

/// A depth in metres as whole millimetres; 0 for no reading or beyond the 16-bit range.
fn millimetres(metres: f32) -> u16 {
    let mm = (metres as f64 / IMPORTED_DEPTH_SCALE).round();
    if metres.is_finite() && metres > 0.0 && mm <= u16::MAX as f64 {
        mm as u16
    } else {
        0
    }
}

/// Checks a colour image's encoding, size and layout without converting it.
pub fn check_color(image: &Image<'_>) -> Result<(), FieldError> {
    if !matches!(image.encoding.as_str(), "rgb8" | "bgr8") {
        return Err(FieldError::new(
            "encoding",
            format!("{:?}", image.encoding),
            format!("a colour image must be {COLOR_ENCODINGS}"),
        ));
    }
    check_layout(image, 3)
}

/// The colour image as RGB.
pub fn rgb(image: &Image<'_>) -> Result<RgbImage, FieldError> {
    check_color(image)?;
    let bgr = image.encoding == "bgr8";
    let data: Vec<u8> = rows(image, 3)
        .flat_map(|p| {
            if bgr {
                [p[2], p[1], p[0]]
            } else {
                [p[0], p[1], p[2]]
            }
        })
        .collect();
    Ok(RgbImage::new(image.width as usize, image.height as usize, data).expect("size checked"))
}

/// Each pixel's bytes, row after row, skipping each row's padding.
fn rows<'a>(image: &'a Image<'_>, bytes_per_pixel: usize) -> impl Iterator<Item = &'a [u8]> {
    let (w, step) = (image.width as usize, image.step as usize);
    image
        .data
        .chunks_exact(step.max(1))
        .flat_map(move |row| row[..w * bytes_per_pixel].chunks_exact(bytes_per_pixel))
}

/// The size and layout checks of an image of `bytes_per_pixel` bytes per pixel.
fn check_layout(image: &Image<'_>, bytes_per_pixel: usize) -> Result<(), FieldError> {
    let (w, h) = (image.width as usize, image.height as usize);
    for (field, n) in [("width", w), ("height", h)] {
        if n == 0 {
            return Err(FieldError::new(
                field,
                0,
                "an image must have at least 1 pixel",
            ));
        }
        if n > MAX_IMAGE_SIDE {
            return Err(FieldError::new(
                field,
                n,
                format!("an image side may be at most {MAX_IMAGE_SIDE} pixels"),
            ));
        }
    }
    if w * h > MAX_IMAGE_PIXELS {
        return Err(FieldError::new(
            "width × height",
            format!("{w}×{h}"),
            format!("an image may have at most {MAX_IMAGE_PIXELS} pixels"),
        ));
    }
    let row = w * bytes_per_pixel;
    let step = image.step as usize;
    if step < row {
        return Err(FieldError::new(
            "step",
            step,
            format!("a row of {w} {} pixels takes {row} bytes", image.encoding),
        ));
    }
    let need = step as u64 * h as u64;
    if image.data.len() as u64 != need {
        return Err(FieldError::new(
            "data",
            format!("{} bytes", image.data.len()),
            format!("expected step × height = {step} × {h} = {need} bytes"),
        ));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::bag::messages::{Header, Stamp};

    fn image<'a>(encoding: &str, w: u32, h: u32, step: u32, data: &'a [u8]) -> Image<'a> {
        Image {
            header: Header {
                stamp: Stamp(0),
                frame_id: "camera_depth_optical_frame".into(),
            },
            height: h,
            width: w,
            encoding: encoding.into(),
            is_bigendian: false,
            step,
            data,
        }
    }

    #[test]
    fn sixteen_bit_depth_is_copied_and_padding_skipped() {
        // 2×2 pixels, rows padded to 6 bytes.
        let data = [
            0xe8, 0x03, 0x00, 0x00, 0xff, 0xff, 0x01, 0x00, 0xff, 0xff, 0xff, 0xff,
        ];
        assert_eq!(
            depth_millimetres(&image("16UC1", 2, 2, 6, &data)).unwrap(),
            [1000, 0, 1, 65535]
        );
        let mut big = image("mono16", 2, 2, 6, &data);
        big.is_bigendian = true;
        assert_eq!(depth_millimetres(&big).unwrap(), [0xe803, 0, 0x0100, 65535]);
    }

    #[test]
    fn float_depth_is_rounded_to_millimetres_and_non_readings_are_zero() {
        let metres = [
            0.5f32,
            1.2344,
            f32::NAN,
            -1.0,
            0.0,
            70.0,
            f32::INFINITY,
            65.535,
        ];
        let data: Vec<u8> = metres.iter().flat_map(|m| m.to_le_bytes()).collect();
        assert_eq!(
            depth_millimetres(&image("32FC1", 8, 1, 32, &data)).unwrap(),
            [500, 1234, 0, 0, 0, 0, 0, 65535]
        );
    }

    #[test]
    fn wrong_encodings_and_layouts_name_the_field() {
        let data = [0u8; 12];
        let e = check_depth(&image("rgb8", 2, 2, 6, &data)).unwrap_err();
        assert_eq!(e.field, "encoding");
        assert!(
            e.value.contains("rgb8") && e.reason.contains("16UC1"),
            "{e}"
        );
        let e = check_depth(&image("16UC1", 4, 2, 6, &data)).unwrap_err();
        assert_eq!((e.field.as_str(), e.value.as_str()), ("step", "6"));
        let e = check_depth(&image("16UC1", 2, 4, 4, &data)).unwrap_err();
        assert_eq!(e.field, "data");
        let e = check_depth(&image("16UC1", 0, 3, 4, &data)).unwrap_err();
        assert_eq!(e.field, "width");
        let e = check_depth(&image("16UC1", 20_000, 1, 40_000, &data)).unwrap_err();
        assert_eq!(e.field, "width");
        let e = check_color(&image("32FC1", 1, 1, 4, &data[..4])).unwrap_err();
        assert!(e.to_string().contains("rgb8 or bgr8"), "{e}");
    }

    #[test]
    fn bgr_is_swapped_to_rgb() {
        let data = [1, 2, 3, 4, 5, 6];
        assert_eq!(
            rgb(&image("rgb8", 2, 1, 6, &data)).unwrap().as_bytes(),
            &data
        );
        assert_eq!(
            rgb(&image("bgr8", 2, 1, 6, &data)).unwrap().as_bytes(),
            &[3, 2, 1, 6, 5, 4]
        );
    }
}
