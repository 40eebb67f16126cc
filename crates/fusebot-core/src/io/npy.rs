//! A small reader and writer of numpy's `.npy` format (versions 1–3, little-endian, C order).

use super::error::{ScanError, io_error, open_regular, write_bytes};
use super::limits::{MAX_NPY_DATA_BYTES, MAX_NPY_HEADER_BYTES};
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

/// What a `.npy` header declares, read before the array's body.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct NpyHeader {
    /// numpy's element type, e.g. `<f4` (one of the four this module reads).
    pub descr: String,
    /// The shape, outermost axis first.
    pub shape: Vec<usize>,
    /// Bytes per element.
    pub element_size: usize,
    /// Where the body starts in the file, bytes.
    pub data_offset: usize,
    /// The body's length, `element_size · Π shape`, bytes.
    pub data_len: u64,
}

/// A check of a `.npy` header, run before the array's body is read.
pub type HeaderCheck<'a> = &'a dyn Fn(&NpyHeader) -> Result<(), ScanError>;

/// The element size of a supported `descr`.
fn element_size(descr: &str) -> Option<usize> {
    match descr {
        "<f4" => Some(4),
        "<f8" => Some(8),
        "|u1" | "<u1" => Some(1),
        "<u2" => Some(2),
        _ => None,
    }
}

fn invalid(path: &Path, reason: &str) -> ScanError {
    ScanError::syntax(path, format!("not a valid .npy file: {reason}"))
}

/// Bytes before the header text: magic, version, header length.
fn preamble_len(path: &Path, bytes: &[u8]) -> Result<(usize, usize), ScanError> {
    if bytes.len() < 10 || &bytes[..6] != b"\x93NUMPY" {
        return Err(invalid(path, "missing the \\x93NUMPY magic"));
    }
    match bytes[6] {
        1 => Ok((u16::from_le_bytes([bytes[8], bytes[9]]) as usize, 10)),
        2 | 3 if bytes.len() >= 12 => Ok((
            u32::from_le_bytes([bytes[8], bytes[9], bytes[10], bytes[11]]) as usize,
            12,
        )),
        v => Err(invalid(path, &format!("unsupported format version {v}"))),
    }
}

/// Parses the header at the start of `bytes` (which must hold at least the whole header).
pub fn parse_header(path: &Path, bytes: &[u8]) -> Result<NpyHeader, ScanError> {
    let (header_len, start) = preamble_len(path, bytes)?;
    if header_len > MAX_NPY_HEADER_BYTES {
        return Err(ScanError::field(
            path,
            "header length",
            header_len,
            format!("an .npy header may be at most {MAX_NPY_HEADER_BYTES} bytes"),
        ));
    }
    let header = bytes
        .get(start..start + header_len)
        .and_then(|h| std::str::from_utf8(h).ok())
        .ok_or_else(|| invalid(path, "truncated header"))?;
    let descr =
        header_value(header, "descr").ok_or_else(|| invalid(path, "header has no 'descr'"))?;
    let descr = descr.trim_matches(|c| c == '\'' || c == '"');
    let element_size = element_size(descr).ok_or_else(|| {
        ScanError::field(
            path,
            "descr",
            descr,
            "supported element types are <f4, <f8, |u1 and <u2",
        )
    })?;
    let fortran = header_value(header, "fortran_order")
        .ok_or_else(|| invalid(path, "header has no 'fortran_order'"))?;
    if fortran.trim() != "False" {
        return Err(ScanError::field(
            path,
            "fortran_order",
            fortran.trim(),
            "only C-order arrays are supported",
        ));
    }
    let shape_str =
        header_value(header, "shape").ok_or_else(|| invalid(path, "header has no 'shape'"))?;
    let shape: Vec<usize> = shape_str
        .trim_matches(|c| c == '(' || c == ')')
        .split(',')
        .map(str::trim)
        .filter(|s| !s.is_empty())
        .map(|s| s.parse::<usize>())
        .collect::<Result<_, _>>()
        .map_err(|_| ScanError::field(path, "shape", shape_str, "expected a tuple of integers"))?;
    let data_len = shape
        .iter()
        .try_fold(element_size as u64, |a, &d| a.checked_mul(d as u64))
        .filter(|&n| n <= MAX_NPY_DATA_BYTES)
        .ok_or_else(|| {
            ScanError::field(
                path,
                "shape",
                shape_str,
                format!("an .npy array may hold at most {MAX_NPY_DATA_BYTES} bytes"),
            )
        })?;
    Ok(NpyHeader {
        descr: descr.to_owned(),
        shape,
        element_size,
        data_offset: start + header_len,
        data_len,
    })
}

/// Checks that a body of `body_len` bytes is exactly what the header declares: a shorter one
/// is truncated, a longer one has trailing bytes (numpy writes none).
fn check_body_len(path: &Path, h: &NpyHeader, body_len: u64) -> Result<(), ScanError> {
    if body_len == h.data_len {
        return Ok(());
    }
    let count = h.data_len / h.element_size as u64;
    let what = if body_len < h.data_len {
        "the array is truncated"
    } else {
        "trailing bytes after the array"
    };
    Err(invalid(
        path,
        &format!(
            "{what}: the header declares {count} elements of {} bytes ({} bytes), the file holds {body_len}",
            h.element_size, h.data_len
        ),
    ))
}

/// Reads a `.npy` file (a regular file; its size is checked against its header before the body
/// is read).
pub fn read(path: &Path) -> Result<NpyArray, ScanError> {
    read_checked(path, None)
}

/// [`read`], with `check` run on the header before the body is read (e.g. the shape must be
/// the intrinsics' `(height, width)`).
pub fn read_checked(path: &Path, check: Option<HeaderCheck<'_>>) -> Result<NpyArray, ScanError> {
    use std::io::Read;
    let what = "npy array";
    let limit = MAX_NPY_DATA_BYTES + 12 + MAX_NPY_HEADER_BYTES as u64;
    let mut file = open_regular(path, what, limit)?;
    let len = file
        .metadata()
        .map_err(|source| io_error(path, what, source))?
        .len();
    let read_more = |file: &mut std::fs::File, buf: &mut Vec<u8>, n: u64| {
        file.take(n)
            .read_to_end(buf)
            .map_err(|source| io_error(path, what, source))
    };
    let mut bytes = Vec::new();
    read_more(&mut file, &mut bytes, 12)?;
    let (header_len, start) = preamble_len(path, &bytes)?;
    let header_end = (start + header_len.min(MAX_NPY_HEADER_BYTES + 1)) as u64;
    let rest = header_end.saturating_sub(bytes.len() as u64);
    read_more(&mut file, &mut bytes, rest)?;
    let header = checked_header(path, &bytes, len, check)?;
    bytes.reserve_exact(header.data_len as usize);
    let wanted = (header.data_offset as u64 + header.data_len).saturating_sub(bytes.len() as u64);
    // One byte more than declared, so that a file grown since its size was checked is caught.
    read_more(&mut file, &mut bytes, wanted + 1)?;
    decode_parsed(path, &header, &bytes)
}

/// The header at the start of `bytes`, checked against a file of `file_len` bytes (the body
/// must be exactly what it declares) and then by `check`.
fn checked_header(
    path: &Path,
    bytes: &[u8],
    file_len: u64,
    check: Option<HeaderCheck<'_>>,
) -> Result<NpyHeader, ScanError> {
    let header = parse_header(path, bytes)?;
    check_body_len(
        path,
        &header,
        file_len.saturating_sub(header.data_offset as u64),
    )?;
    if let Some(check) = check {
        check(&header)?;
    }
    Ok(header)
}

/// Decodes `.npy` bytes; `path` is only used in errors. The bytes must end with the array.
pub fn decode(path: &Path, bytes: &[u8]) -> Result<NpyArray, ScanError> {
    decode_checked(path, bytes, None)
}

/// [`decode`], with `check` run on the header before the body is decoded, as
/// [`read_checked`] does.
pub fn decode_checked(
    path: &Path,
    bytes: &[u8],
    check: Option<HeaderCheck<'_>>,
) -> Result<NpyArray, ScanError> {
    let header = checked_header(path, bytes, bytes.len() as u64, check)?;
    decode_parsed(path, &header, bytes)
}

fn decode_parsed(path: &Path, header: &NpyHeader, bytes: &[u8]) -> Result<NpyArray, ScanError> {
    let body = bytes.get(header.data_offset..).unwrap_or(&[]);
    check_body_len(path, header, body.len() as u64)?;
    let data = match header.descr.as_str() {
        "<f4" => NpyData::F32(
            body.chunks_exact(4)
                .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
                .collect(),
        ),
        "<f8" => NpyData::F64(
            body.chunks_exact(8)
                .map(|c| f64::from_le_bytes(c.try_into().expect("8 bytes")))
                .collect(),
        ),
        "<u2" => NpyData::U16(
            body.chunks_exact(2)
                .map(|c| u16::from_le_bytes([c[0], c[1]]))
                .collect(),
        ),
        _ => NpyData::U8(body.to_vec()),
    };
    Ok(NpyArray {
        shape: header.shape.clone(),
        data,
    })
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
    fn trailing_bytes_after_the_array_are_refused() {
        let mut bytes = encode(&[2], &[1f32, 2.0]);
        bytes.push(0);
        let e = decode(Path::new("t.npy"), &bytes).unwrap_err().to_string();
        assert!(e.contains("t.npy") && e.contains("trailing bytes"), "{e}");
        let dir = std::env::temp_dir().join(format!("fusebot-npytrail-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("000.depth.npy");
        std::fs::write(&p, &bytes).unwrap();
        let e = read(&p).unwrap_err().to_string();
        assert!(
            e.contains("000.depth.npy") && e.contains("trailing bytes"),
            "{e}"
        );
        bytes.truncate(bytes.len() - 2);
        std::fs::write(&p, &bytes).unwrap();
        let e = read(&p).unwrap_err().to_string();
        assert!(e.contains("truncated"), "{e}");
        std::fs::remove_dir_all(dir).ok();
    }

    #[test]
    fn a_huge_declared_shape_is_refused_from_the_header() {
        let mut bytes = encode(&[2], &[1f32, 2.0]);
        let text = String::from_utf8_lossy(&bytes[10..]).replace("(2,)", "(9999999999,)");
        bytes.truncate(10);
        bytes[8..10].copy_from_slice(&(text.len() as u16).to_le_bytes());
        bytes.extend_from_slice(text.as_bytes());
        let e = decode(Path::new("big.npy"), &bytes)
            .unwrap_err()
            .to_string();
        assert!(e.contains("`shape`") && e.contains("9999999999"), "{e}");
    }

    #[test]
    fn truncated_data_is_an_error() {
        let mut bytes = encode(&[10], &[0f32; 10]);
        bytes.truncate(bytes.len() - 4);
        assert!(decode(Path::new("t.npy"), &bytes).is_err());
        assert!(decode(Path::new("t.npy"), b"garbage").is_err());
    }
}
