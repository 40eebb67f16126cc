//! A small reader and writer of numpy's `.npy` format (versions 1–3, little-endian, C order).

use super::error::{ScanError, read_bytes, write_bytes};
use std::path::Path;

/// The element types this crate reads and writes.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub enum NpyData {
    /// `<f4`
    F32(Vec<f32>),
    /// `<f8`
    F64(Vec<f64>),
    /// `|u1`
    U8(Vec<u8>),
    /// `<u2`
    U16(Vec<u16>),
}

/// An n-dimensional array as stored in a `.npy` file.
#[derive(Debug, Clone, PartialEq)]
pub struct NpyArray {
    /// The shape, outermost axis first.
    pub shape: Vec<usize>,
    /// The values in C order.
    pub data: NpyData,
}

/// Types that can be written to `.npy`.
pub trait NpyElement: Copy {
    /// numpy's `descr` string.
    const DESCR: &'static str;
    /// Appends the little-endian bytes.
    fn put(self, out: &mut Vec<u8>);
}

impl NpyElement for f32 {
    const DESCR: &'static str = "<f4";
    fn put(self, out: &mut Vec<u8>) {
        out.extend_from_slice(&self.to_le_bytes());
    }
}
impl NpyElement for f64 {
    const DESCR: &'static str = "<f8";
    fn put(self, out: &mut Vec<u8>) {
        out.extend_from_slice(&self.to_le_bytes());
    }
}
impl NpyElement for u8 {
    const DESCR: &'static str = "|u1";
    fn put(self, out: &mut Vec<u8>) {
        out.push(self);
    }
}
impl NpyElement for u16 {
    const DESCR: &'static str = "<u2";
    fn put(self, out: &mut Vec<u8>) {
        out.extend_from_slice(&self.to_le_bytes());
    }
}

/// Encodes an array as `.npy` version 1.0 bytes. `data.len()` must equal the product of `shape`.
pub fn encode<T: NpyElement>(shape: &[usize], data: &[T]) -> Vec<u8> {
    assert_eq!(
        shape.iter().product::<usize>(),
        data.len(),
        "npy shape does not match the data"
    );
    let dims: Vec<String> = shape.iter().map(|d| d.to_string()).collect();
    let shape_str = if dims.len() == 1 {
        format!("({},)", dims[0])
    } else {
        format!("({})", dims.join(", "))
    };
    let mut header = format!(
        "{{'descr': '{}', 'fortran_order': False, 'shape': {}, }}",
        T::DESCR,
        shape_str
    );
    let unpadded = 10 + header.len() + 1;
    header.push_str(&" ".repeat((64 - unpadded % 64) % 64));
    header.push('\n');
    let mut out = Vec::with_capacity(10 + header.len() + std::mem::size_of_val(data));
    out.extend_from_slice(b"\x93NUMPY\x01\x00");
    out.extend_from_slice(&(header.len() as u16).to_le_bytes());
    out.extend_from_slice(header.as_bytes());
    for &x in data {
        x.put(&mut out);
    }
    out
}

/// Writes an array to a `.npy` file.
pub fn write<T: NpyElement>(path: &Path, shape: &[usize], data: &[T]) -> Result<(), ScanError> {
    write_bytes(path, &encode(shape, data))
}

/// Reads a `.npy` file.
pub fn read(path: &Path) -> Result<NpyArray, ScanError> {
    decode(path, &read_bytes(path, "npy array")?)
}

/// Decodes `.npy` bytes; `path` is only used in errors.
pub fn decode(path: &Path, bytes: &[u8]) -> Result<NpyArray, ScanError> {
    let bad = |reason: &str| ScanError::syntax(path, format!("not a valid .npy file: {reason}"));
    if bytes.len() < 10 || &bytes[..6] != b"\x93NUMPY" {
        return Err(bad("missing the \\x93NUMPY magic"));
    }
    let (header_len, start) = match bytes[6] {
        1 => (u16::from_le_bytes([bytes[8], bytes[9]]) as usize, 10),
        2 | 3 if bytes.len() >= 12 => (
            u32::from_le_bytes([bytes[8], bytes[9], bytes[10], bytes[11]]) as usize,
            12,
        ),
        v => return Err(bad(&format!("unsupported format version {v}"))),
    };
    let header = bytes
        .get(start..start + header_len)
        .and_then(|h| std::str::from_utf8(h).ok())
        .ok_or_else(|| bad("truncated header"))?;
    let descr = header_value(header, "descr").ok_or_else(|| bad("header has no 'descr'"))?;
    let descr = descr.trim_matches(|c| c == '\'' || c == '"');
    let fortran = header_value(header, "fortran_order")
        .ok_or_else(|| bad("header has no 'fortran_order'"))?;
    if fortran.trim() != "False" {
        return Err(ScanError::field(
            path,
            "fortran_order",
            fortran.trim(),
            "only C-order arrays are supported",
        ));
    }
    let shape_str = header_value(header, "shape").ok_or_else(|| bad("header has no 'shape'"))?;
    let shape: Vec<usize> = shape_str
        .trim_matches(|c| c == '(' || c == ')')
        .split(',')
        .map(str::trim)
        .filter(|s| !s.is_empty())
        .map(|s| s.parse::<usize>())
        .collect::<Result<_, _>>()
        .map_err(|_| ScanError::field(path, "shape", shape_str, "expected a tuple of integers"))?;
    let count = shape
        .iter()
        .try_fold(1usize, |a, &d| a.checked_mul(d))
        .ok_or_else(|| bad("shape overflows"))?;
    let body = &bytes[start + header_len..];
    let need = |size: usize| -> Result<&[u8], ScanError> {
        count
            .checked_mul(size)
            .and_then(|n| body.get(..n))
            .ok_or_else(|| {
                bad(&format!(
                    "expected {count} elements of {size} bytes, file holds {} bytes",
                    body.len()
                ))
            })
    };
    let data = match descr {
        "<f4" => NpyData::F32(
            need(4)?
                .chunks_exact(4)
                .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
                .collect(),
        ),
        "<f8" => NpyData::F64(
            need(8)?
                .chunks_exact(8)
                .map(|c| f64::from_le_bytes(c.try_into().expect("8 bytes")))
                .collect(),
        ),
        "|u1" | "<u1" => NpyData::U8(need(1)?.to_vec()),
        "<u2" => NpyData::U16(
            need(2)?
                .chunks_exact(2)
                .map(|c| u16::from_le_bytes([c[0], c[1]]))
                .collect(),
        ),
        other => {
            return Err(ScanError::field(
                path,
                "descr",
                other,
                "supported element types are <f4, <f8, |u1 and <u2",
            ));
        }
    };
    Ok(NpyArray { shape, data })
}

/// The text of `'key': value` in a header dict, up to the next top-level comma.
fn header_value<'h>(header: &'h str, key: &str) -> Option<&'h str> {
    let at = header
        .find(&format!("'{key}'"))
        .or_else(|| header.find(&format!("\"{key}\"")))?;
    let rest = &header[at + key.len() + 2..];
    let rest = rest.trim_start().strip_prefix(':')?.trim_start();
    let mut depth = 0i32;
    for (i, c) in rest.char_indices() {
        match c {
            '(' => depth += 1,
            ')' => depth -= 1,
            ',' | '}' if depth == 0 => return Some(rest[..i].trim()),
            _ => {}
        }
    }
    None
}

impl NpyArray {
    /// The values as `f32` (f64 arrays are narrowed); `None` for integer arrays.
    pub fn to_f32(&self) -> Option<Vec<f32>> {
        match &self.data {
            NpyData::F32(v) => Some(v.clone()),
            NpyData::F64(v) => Some(v.iter().map(|&x| x as f32).collect()),
            _ => None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trips_every_type() {
        let p = Path::new("x.npy");
        let a = decode(p, &encode(&[2, 3], &[1.5f32, 2.0, -3.0, 0.0, 1e-9, 7.0])).unwrap();
        assert_eq!(a.shape, vec![2, 3]);
        assert_eq!(a.data, NpyData::F32(vec![1.5, 2.0, -3.0, 0.0, 1e-9, 7.0]));
        let b = decode(p, &encode(&[4], &[1u8, 2, 0, 255])).unwrap();
        assert_eq!(b.data, NpyData::U8(vec![1, 2, 0, 255]));
        let c = decode(p, &encode(&[1, 1, 2], &[65535u16, 3])).unwrap();
        assert_eq!(
            (c.shape, c.data),
            (vec![1, 1, 2], NpyData::U16(vec![65535, 3]))
        );
    }

    #[test]
    fn header_is_padded_to_64_bytes() {
        let bytes = encode(&[40, 40, 20], &vec![0u8; 32000]);
        let header_len = u16::from_le_bytes([bytes[8], bytes[9]]) as usize;
        assert_eq!((10 + header_len) % 64, 0);
        assert_eq!(bytes[10 + header_len - 1], b'\n');
    }

    #[test]
    fn truncated_data_is_an_error() {
        let mut bytes = encode(&[10], &[0f32; 10]);
        bytes.truncate(bytes.len() - 4);
        assert!(decode(Path::new("t.npy"), &bytes).is_err());
        assert!(decode(Path::new("t.npy"), b"garbage").is_err());
    }
}
