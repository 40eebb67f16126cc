//! OMG CDR (XCDR1) decoding, as ROS 2's middlewares serialize messages into a bag.
//!
//! A serialized message starts with a 4-byte encapsulation header: a 2-byte representation
//! identifier (`00 01` CDR little-endian, `00 00` CDR big-endian) and 2 option bytes. The body
//! follows; every primitive is aligned to its own size (1, 2, 4 or 8 bytes) counted from the
//! start of the body, after the header. A string is a `u32` length that counts its closing NUL,
//! then the bytes and the NUL; a sequence is a `u32` element count, then the elements; a
//! fixed-size array is its elements alone.
//!
//! Every read checks the bytes left before it takes them, and a sequence's count is checked
//! against what is left before anything is allocated for it, so a corrupt or hostile message
//! is an error ([`CdrError`]), never a panic or a huge allocation.

/// What went wrong while decoding a message, and where.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum CdrError {
    /// The message ends before the field does.
    #[error("field `{field}`: the message ends at byte {len} of its body, {need} bytes short")]
    Truncated {
        /// The field being read.
        field: String,
        /// The body's length, bytes.
        len: usize,
        /// How many more bytes the field needed.
        need: usize,
    },
    /// The encapsulation header is not CDR (XCDR2 and parameter lists are not read).
    #[error(
        "field `encapsulation` = {value}: expected 00 01 (CDR little-endian) or 00 00 (CDR big-endian)"
    )]
    Encapsulation {
        /// The header's first bytes, in hex.
        value: String,
    },
    /// A field holds a value no message of the type can hold.
    #[error("field `{field}` = {value}: {reason}")]
    Invalid {
        /// The field.
        field: String,
        /// The value found.
        value: String,
        /// Why it is wrong.
        reason: String,
    },
}

impl CdrError {
    /// The field the error is about (`encapsulation` for a bad header).
    pub fn field(&self) -> &str {
        match self {
            Self::Truncated { field, .. } | Self::Invalid { field, .. } => field,
            Self::Encapsulation { .. } => "encapsulation",
        }
    }

    /// An [`CdrError::Invalid`].
    pub fn invalid(field: &str, value: impl ToString, reason: impl Into<String>) -> Self {
        Self::Invalid {
            field: field.to_owned(),
            value: value.to_string(),
            reason: reason.into(),
        }
    }
}

/// Reads the fields of one CDR-serialized message in order.
///
/// ```
/// use fusebot_core::io::bag::cdr::CdrReader;
/// // Header 00 01 00 00 (little-endian), a u8, then a u32 aligned to 4, then a string.
/// let bytes = [0, 1, 0, 0, 7, 0, 0, 0, 42, 0, 0, 0, 3, 0, 0, 0, b'h', b'i', 0];
/// let mut r = CdrReader::new(&bytes).unwrap();
/// assert_eq!(r.u8("a").unwrap(), 7);
/// assert_eq!(r.u32("b").unwrap(), 42);
/// assert_eq!(r.string("c").unwrap(), "hi");
/// ```
#[derive(Debug, Clone)]
pub struct CdrReader<'a> {
    body: &'a [u8],
    pos: usize,
    little_endian: bool,
}

impl<'a> CdrReader<'a> {
    /// A reader over a whole serialized message, header included.
    pub fn new(message: &'a [u8]) -> Result<Self, CdrError> {
        let Some((header, body)) = message.split_first_chunk::<4>() else {
            return Err(CdrError::Truncated {
                field: "encapsulation".into(),
                len: 0,
                need: 4 - message.len(),
            });
        };
        let little_endian = match [header[0], header[1]] {
            [0, 1] => true,
            [0, 0] => false,
            _ => {
                return Err(CdrError::Encapsulation {
                    value: format!("{:02x} {:02x}", header[0], header[1]),
                });
            }
        };
        Ok(Self {
            body,
            pos: 0,
            little_endian,
        })
    }

    /// Bytes of the body not read yet.
    pub fn remaining(&self) -> usize {
        self.body.len() - self.pos
    }

    /// Skips to the next multiple of `n` bytes from the start of the body.
    fn align(&mut self, n: usize, field: &str) -> Result<(), CdrError> {
        let pad = (n - self.pos % n) % n;
        self.take(pad, field).map(|_| ())
    }

    /// The next `n` bytes, unaligned.
    fn take(&mut self, n: usize, field: &str) -> Result<&'a [u8], CdrError> {
        if n > self.remaining() {
            return Err(CdrError::Truncated {
                field: field.to_owned(),
                len: self.body.len(),
                need: n - self.remaining(),
            });
        }
        let bytes = &self.body[self.pos..self.pos + n];
        self.pos += n;
        Ok(bytes)
    }

    /// The next `N` bytes of a primitive of size `N`, aligned to `N`, in little-endian order.
    fn primitive<const N: usize>(&mut self, field: &str) -> Result<[u8; N], CdrError> {
        self.align(N, field)?;
        let mut b: [u8; N] = self.take(N, field)?.try_into().expect("N bytes taken");
        if !self.little_endian {
            b.reverse();
        }
        Ok(b)
    }

    /// A `uint8` (also `byte`, `char`).
    pub fn u8(&mut self, field: &str) -> Result<u8, CdrError> {
        Ok(self.take(1, field)?[0])
    }

    /// A `bool`: one byte, 0 or 1.
    pub fn bool(&mut self, field: &str) -> Result<bool, CdrError> {
        match self.u8(field)? {
            0 => Ok(false),
            1 => Ok(true),
            b => Err(CdrError::invalid(field, b, "a bool is 0 or 1")),
        }
    }

    /// A `uint32`.
    pub fn u32(&mut self, field: &str) -> Result<u32, CdrError> {
        Ok(u32::from_le_bytes(self.primitive(field)?))
    }

    /// An `int32`.
    pub fn i32(&mut self, field: &str) -> Result<i32, CdrError> {
        Ok(i32::from_le_bytes(self.primitive(field)?))
    }

    /// A `float64`.
    pub fn f64(&mut self, field: &str) -> Result<f64, CdrError> {
        Ok(f64::from_le_bytes(self.primitive(field)?))
    }

    /// A `float64[N]` fixed-size array.
    pub fn f64_array<const N: usize>(&mut self, field: &str) -> Result<[f64; N], CdrError> {
        let mut out = [0.0; N];
        for (i, x) in out.iter_mut().enumerate() {
            *x = self.f64(&format!("{field}[{i}]"))?;
        }
        Ok(out)
    }

    /// A sequence's element count, checked against the bytes left: `min_element_bytes` is the
    /// least one element takes, so a count that cannot fit is refused before any allocation.
    pub fn sequence_len(
        &mut self,
        field: &str,
        min_element_bytes: usize,
    ) -> Result<usize, CdrError> {
        let n = self.u32(field)? as usize;
        let need = n.saturating_mul(min_element_bytes);
        if need > self.remaining() {
            return Err(CdrError::invalid(
                field,
                format!("{n} elements"),
                format!(
                    "the message has {} bytes left, fewer than the {need} these take",
                    self.remaining()
                ),
            ));
        }
        Ok(n)
    }

    /// A `float64[]` sequence.
    pub fn f64_sequence(&mut self, field: &str) -> Result<Vec<f64>, CdrError> {
        let n = self.sequence_len(field, 8)?;
        (0..n).map(|i| self.f64(&format!("{field}[{i}]"))).collect()
    }

    /// A `uint8[]` sequence, borrowed from the message.
    pub fn bytes(&mut self, field: &str) -> Result<&'a [u8], CdrError> {
        let n = self.sequence_len(field, 1)?;
        self.take(n, field)
    }

    /// A `string`: UTF-8, its length counting the closing NUL (a length of 0, which some
    /// writers use for the empty string, is read as empty too).
    pub fn string(&mut self, field: &str) -> Result<&'a str, CdrError> {
        let n = self.sequence_len(field, 1)?;
        let bytes = self.take(n, field)?;
        let text = match bytes.split_last() {
            None => &[][..],
            Some((0, text)) => text,
            Some((last, _)) => {
                return Err(CdrError::invalid(
                    field,
                    format!("byte {last:#04x}"),
                    "a CDR string ends with a NUL byte",
                ));
            }
        };
        std::str::from_utf8(text).map_err(|e| {
            CdrError::invalid(
                field,
                format!("{:?}", String::from_utf8_lossy(text)),
                format!("not UTF-8: {e}"),
            )
        })
    }
}

/// Writes CDR little-endian messages: the inverse of [`CdrReader`], for building bags in tests
/// and tools (`rosbag2` writes the same bytes).
#[derive(Debug, Clone)]
pub struct CdrWriter {
    buf: Vec<u8>,
}

impl Default for CdrWriter {
    fn default() -> Self {
        Self::new()
    }
}

impl CdrWriter {
    /// A message with the little-endian CDR encapsulation header `00 01 00 00`.
    pub fn new() -> Self {
        Self {
            buf: vec![0, 1, 0, 0],
        }
    }

    fn align(&mut self, n: usize) {
        let pos = self.buf.len() - 4;
        let pad = (n - pos % n) % n;
        self.buf.extend(std::iter::repeat_n(0, pad));
    }

    /// A `uint8`.
    pub fn u8(&mut self, v: u8) -> &mut Self {
        self.buf.push(v);
        self
    }

    /// A `uint32`.
    pub fn u32(&mut self, v: u32) -> &mut Self {
        self.align(4);
        self.buf.extend(v.to_le_bytes());
        self
    }

    /// An `int32`.
    pub fn i32(&mut self, v: i32) -> &mut Self {
        self.align(4);
        self.buf.extend(v.to_le_bytes());
        self
    }

    /// A `float64`.
    pub fn f64(&mut self, v: f64) -> &mut Self {
        self.align(8);
        self.buf.extend(v.to_le_bytes());
        self
    }

    /// A `float64` array or sequence body (write the count first for a sequence).
    pub fn f64s(&mut self, vs: &[f64]) -> &mut Self {
        for &v in vs {
            self.f64(v);
        }
        self
    }

    /// A `uint8[]` sequence.
    pub fn bytes(&mut self, v: &[u8]) -> &mut Self {
        self.u32(v.len() as u32);
        self.buf.extend_from_slice(v);
        self
    }

    /// A `string`.
    pub fn string(&mut self, s: &str) -> &mut Self {
        self.u32(s.len() as u32 + 1);
        self.buf.extend_from_slice(s.as_bytes());
        self.buf.push(0);
        self
    }

    /// The serialized message.
    pub fn finish(&self) -> Vec<u8> {
        self.buf.clone()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn primitives_align_from_the_start_of_the_body_not_the_header() {
        let mut w = CdrWriter::new();
        w.u8(1).f64(2.5).u8(3).u32(4).string("abc").i32(-5);
        let bytes = w.finish();
        // u8 at 0, f64 at 8, u8 at 16, u32 at 20, string length at 24, bytes 28..32, i32 at 32.
        assert_eq!(bytes.len(), 4 + 36);
        let mut r = CdrReader::new(&bytes).unwrap();
        assert_eq!(r.u8("a").unwrap(), 1);
        assert_eq!(r.f64("b").unwrap(), 2.5);
        assert_eq!(r.u8("c").unwrap(), 3);
        assert_eq!(r.u32("d").unwrap(), 4);
        assert_eq!(r.string("e").unwrap(), "abc");
        assert_eq!(r.i32("f").unwrap(), -5);
        assert_eq!(r.remaining(), 0);
    }

    #[test]
    fn big_endian_messages_read_too() {
        // A u32, 4 bytes of padding, then a float64 aligned to 8.
        let bytes = [
            0, 0, 0, 0, 0, 0, 1, 2, 0, 0, 0, 0, 0x40, 0x04, 0, 0, 0, 0, 0, 0,
        ];
        let mut r = CdrReader::new(&bytes).unwrap();
        assert_eq!(r.u32("n").unwrap(), 258);
        assert_eq!(r.f64("x").unwrap(), 2.5);
    }

    #[test]
    fn a_sequence_longer_than_the_message_is_refused_before_allocating() {
        let mut w = CdrWriter::new();
        w.u32(u32::MAX);
        let e = CdrReader::new(&w.finish())
            .unwrap()
            .f64_sequence("d")
            .unwrap_err();
        assert!(e.to_string().contains("field `d`"), "{e}");
        assert!(e.to_string().contains("4294967295 elements"), "{e}");
    }

    #[test]
    fn truncation_bad_headers_and_bad_strings_are_named() {
        let e = CdrReader::new(&[0, 1]).unwrap_err();
        assert!(e.to_string().contains("encapsulation"), "{e}");
        let e = CdrReader::new(&[0, 7, 0, 0]).unwrap_err();
        assert!(e.to_string().contains("00 07"), "{e}");
        let mut r = CdrReader::new(&[0, 1, 0, 0, 1, 2]).unwrap();
        let e = r.u32("height").unwrap_err().to_string();
        assert!(e.contains("height") && e.contains("2 bytes short"), "{e}");
        let mut r = CdrReader::new(&[0, 1, 0, 0, 2, 0, 0, 0, b'a', b'b']).unwrap();
        let e = r.string("frame_id").unwrap_err().to_string();
        assert!(e.contains("frame_id") && e.contains("NUL"), "{e}");
        let mut r = CdrReader::new(&[0, 1, 0, 0, 0, 0, 0, 0]).unwrap();
        assert_eq!(r.string("s").unwrap(), "");
        let mut r = CdrReader::new(&[0, 1, 0, 0, 2]).unwrap();
        assert!(r.bool("b").is_err());
    }

    #[test]
    fn any_bytes_decode_to_a_value_or_an_error() {
        // A cheap fuzz: every prefix of a message, and every single-byte corruption of it.
        let mut w = CdrWriter::new();
        w.string("frame")
            .u32(3)
            .f64s(&[1.0, 2.0, 3.0])
            .bytes(&[9; 5]);
        let good = w.finish();
        let read = |b: &[u8]| -> Result<(), CdrError> {
            let mut r = CdrReader::new(b)?;
            r.string("s")?;
            r.f64_sequence("d")?;
            r.bytes("b")?;
            Ok(())
        };
        read(&good).unwrap();
        for n in 0..good.len() {
            let _ = read(&good[..n]);
            for v in [0u8, 0x7f, 0xff] {
                let mut bad = good.clone();
                bad[n] = v;
                let _ = read(&bad);
            }
        }
    }
}
