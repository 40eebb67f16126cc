//! Reading numpy `.npz` archives saved without compression (`np.savez`), the layout of the
//! GG-CNN reference vector. Compressed archives (`np.savez_compressed`) are refused by name.

use crate::io::ScanError;
use crate::io::npy::{self, NpyArray};
use std::path::Path;

const LOCAL_HEADER: u32 = 0x0403_4b50;

fn u16_at(b: &[u8], at: usize) -> Option<u16> {
    Some(u16::from_le_bytes(b.get(at..at + 2)?.try_into().ok()?))
}

fn u32_at(b: &[u8], at: usize) -> Option<u32> {
    Some(u32::from_le_bytes(b.get(at..at + 4)?.try_into().ok()?))
}

/// The uncompressed size in a ZIP64 extended-information extra field (id 1), which numpy
/// writes for every member.
fn zip64_size(extra: &[u8]) -> Option<usize> {
    let mut at = 0;
    while at + 4 <= extra.len() {
        let id = u16_at(extra, at)?;
        let len = u16_at(extra, at + 2)? as usize;
        if id == 1 {
            let size = extra.get(at + 4..at + 12)?;
            return usize::try_from(u64::from_le_bytes(size.try_into().ok()?)).ok();
        }
        at += 4 + len;
    }
    None
}

/// Decodes every member of a stored (uncompressed) `.npz` archive, in archive order, as
/// `(name without ".npy", array)`.
pub fn decode_npz(path: &Path, bytes: &[u8]) -> Result<Vec<(String, NpyArray)>, ScanError> {
    let bad = |reason: String| ScanError::syntax(path, reason);
    let mut out = Vec::new();
    let mut at = 0;
    while u32_at(bytes, at) == Some(LOCAL_HEADER) {
        let truncated = || bad(format!("zip entry at byte {at} is truncated"));
        let flags = u16_at(bytes, at + 6).ok_or_else(truncated)?;
        let method = u16_at(bytes, at + 8).ok_or_else(truncated)?;
        let size = u32_at(bytes, at + 18).ok_or_else(truncated)? as usize;
        let name_len = u16_at(bytes, at + 26).ok_or_else(truncated)? as usize;
        let extra_len = u16_at(bytes, at + 28).ok_or_else(truncated)? as usize;
        let name_bytes = bytes
            .get(at + 30..at + 30 + name_len)
            .ok_or_else(truncated)?;
        let name = String::from_utf8_lossy(name_bytes).into_owned();
        if method != 0 {
            return Err(bad(format!(
                "member `{name}` is compressed (zip method {method}); save the archive with np.savez, not np.savez_compressed"
            )));
        }
        if flags & 0x08 != 0 {
            return Err(bad(format!(
                "member `{name}` uses a trailing data descriptor, which this reader does not handle"
            )));
        }
        let extra = bytes
            .get(at + 30 + name_len..at + 30 + name_len + extra_len)
            .ok_or_else(truncated)?;
        let size = if size == u32::MAX as usize {
            zip64_size(extra).ok_or_else(|| {
                bad(format!(
                    "member `{name}` has ZIP64 sizes but no ZIP64 extra field"
                ))
            })?
        } else {
            size
        };
        let start = at + 30 + name_len + extra_len;
        let data = bytes.get(start..start + size).ok_or_else(truncated)?;
        let array = npy::decode(path, data)?;
        let key = name.strip_suffix(".npy").unwrap_or(&name).to_owned();
        out.push((key, array));
        at = start + size;
    }
    if out.is_empty() {
        return Err(bad("not a zip (.npz) archive".to_owned()));
    }
    Ok(out)
}

/// Reads a stored `.npz` archive; see [`decode_npz`].
pub fn read_npz(path: &Path) -> Result<Vec<(String, NpyArray)>, ScanError> {
    let bytes = crate::io::error::read_bytes(path, "numpy archive (.npz)")?;
    decode_npz(path, &bytes)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Builds a stored zip of `.npy` members the way numpy's `savez` lays them out.
    fn stored_zip(members: &[(&str, Vec<u8>)]) -> Vec<u8> {
        let mut z = Vec::new();
        for (name, data) in members {
            z.extend_from_slice(&LOCAL_HEADER.to_le_bytes());
            z.extend_from_slice(&[20, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0]);
            z.extend_from_slice(&(data.len() as u32).to_le_bytes());
            z.extend_from_slice(&(data.len() as u32).to_le_bytes());
            z.extend_from_slice(&(name.len() as u16).to_le_bytes());
            z.extend_from_slice(&0u16.to_le_bytes());
            z.extend_from_slice(name.as_bytes());
            z.extend_from_slice(data);
        }
        z.extend_from_slice(&0x0201_4b50u32.to_le_bytes());
        z
    }

    #[test]
    fn stored_members_decode_in_order() {
        let a = npy::encode(&[2], &[1.5f32, -2.0]);
        let b = npy::encode(&[1, 3], &[1u8, 2, 3]);
        let z = stored_zip(&[("a.npy", a), ("b.npy", b)]);
        let got = decode_npz(Path::new("t.npz"), &z).unwrap();
        assert_eq!(got.len(), 2);
        assert_eq!(got[0].0, "a");
        assert_eq!(got[0].1.to_f32().unwrap(), vec![1.5, -2.0]);
        assert_eq!(got[1].0, "b");
        assert_eq!(got[1].1.shape, vec![1, 3]);
    }

    #[test]
    fn compressed_member_is_refused_by_name() {
        let a = npy::encode(&[1], &[1.0f32]);
        let mut z = stored_zip(&[("pos.npy", a)]);
        z[8] = 8; // method: deflate
        let err = decode_npz(Path::new("t.npz"), &z).unwrap_err().to_string();
        assert!(
            err.contains("pos.npy") && err.contains("savez_compressed"),
            "{err}"
        );
    }
}
