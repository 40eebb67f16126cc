//! safetensors files of float32 tensors: the format the GG-CNN weights are read in
//! ([`crate::vision::GgCnn::load`]) and the one `fusebot models fetch` converts to.
//!
//! A file is an 8-byte little-endian header length `n`, `n` bytes of JSON header, then the
//! tensors' raw little-endian bytes. The header maps each name to `{"dtype", "shape",
//! "data_offsets": [begin, end]}` (byte offsets into the data) and may hold `__metadata__`.
//!
//! [`write`] makes the file byte for byte the way the reference `ggcnn_cornell.safetensors`
//! is laid out: the tensors in the order given, their data back to back in that order, the
//! header compact JSON (no spaces, keys `dtype`, `shape`, `data_offsets` in that order), no
//! `__metadata__`, padded with spaces to a multiple of 8 bytes. [`read`] returns the tensors in
//! the order of their data, so `write(read(f)) == f` for such a file.

use super::torch::NamedTensor;

/// Why bytes are not a safetensors file of float32 tensors (or tensors cannot be written as
/// one).
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{0}")]
pub struct SafetensorsError(pub String);

/// Parses a safetensors file whose tensors are all little-endian float32, in the order of their
/// data offsets.
pub fn read(bytes: &[u8]) -> Result<Vec<NamedTensor>, SafetensorsError> {
    let bad = |reason: String| SafetensorsError(reason);
    let len_bytes: [u8; 8] = bytes
        .get(..8)
        .and_then(|b| b.try_into().ok())
        .ok_or_else(|| bad("shorter than a safetensors header".into()))?;
    let header_len = u64::from_le_bytes(len_bytes);
    let header = usize::try_from(header_len)
        .ok()
        .and_then(|n| bytes.get(8..8usize.checked_add(n)?))
        .ok_or_else(|| {
            bad(format!(
                "header length {header_len} runs past the end of the file"
            ))
        })?;
    let data = &bytes[8 + header.len()..];
    let header: serde_json::Value = serde_json::from_slice(header)
        .map_err(|e| bad(format!("safetensors header is not JSON: {e}")))?;
    let entries = header
        .as_object()
        .ok_or_else(|| bad("safetensors header is not a JSON object".into()))?;
    let mut out = Vec::new();
    for (name, entry) in entries {
        if name == "__metadata__" {
            continue;
        }
        let dtype = entry
            .get("dtype")
            .and_then(|d| d.as_str())
            .unwrap_or("<missing>");
        if dtype != "F32" {
            return Err(bad(format!(
                "tensor `{name}` has dtype {dtype}, expected F32"
            )));
        }
        let shape: Vec<usize> = entry
            .get("shape")
            .and_then(|s| s.as_array())
            .and_then(|s| s.iter().map(|d| d.as_u64().map(|d| d as usize)).collect())
            .ok_or_else(|| bad(format!("tensor `{name}` has no valid shape")))?;
        let offsets: Vec<usize> = entry
            .get("data_offsets")
            .and_then(|s| s.as_array())
            .and_then(|s| s.iter().map(|d| d.as_u64().map(|d| d as usize)).collect())
            .filter(|o: &Vec<usize>| o.len() == 2 && o[0] <= o[1])
            .ok_or_else(|| bad(format!("tensor `{name}` has no valid data_offsets")))?;
        let raw = data
            .get(offsets[0]..offsets[1])
            .ok_or_else(|| bad(format!("tensor `{name}` lies outside the file")))?;
        let count = shape.iter().try_fold(1usize, |n, &d| n.checked_mul(d));
        if count.and_then(|c| c.checked_mul(4)) != Some(raw.len()) {
            return Err(bad(format!(
                "tensor `{name}` holds {} bytes for shape {shape:?}",
                raw.len()
            )));
        }
        let values = raw
            .chunks_exact(4)
            .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
            .collect();
        out.push((
            offsets[0],
            NamedTensor {
                name: name.clone(),
                shape,
                values,
            },
        ));
    }
    out.sort_by_key(|(begin, _)| *begin);
    Ok(out.into_iter().map(|(_, t)| t).collect())
}

/// The bytes of a safetensors file holding `tensors` as float32, in the order given (see the
/// module docs for the exact layout). Fails on a repeated name, a name `__metadata__`, or a
/// tensor whose values do not fill its shape.
pub fn write(tensors: &[NamedTensor]) -> Result<Vec<u8>, SafetensorsError> {
    let mut header = String::from("{");
    let mut offset = 0usize;
    let mut seen = std::collections::HashSet::new();
    for (i, t) in tensors.iter().enumerate() {
        if t.name == "__metadata__" || !seen.insert(t.name.as_str()) {
            return Err(SafetensorsError(format!(
                "tensor name `{}` is repeated or reserved",
                t.name
            )));
        }
        let count = t.shape.iter().try_fold(1usize, |n, &d| n.checked_mul(d));
        if count != Some(t.values.len()) {
            return Err(SafetensorsError(format!(
                "tensor `{}` has {} values for shape {:?}",
                t.name,
                t.values.len(),
                t.shape
            )));
        }
        let end = offset + 4 * t.values.len();
        if i > 0 {
            header.push(',');
        }
        let name = serde_json::to_string(&t.name).map_err(|e| SafetensorsError(e.to_string()))?;
        let shape: Vec<String> = t.shape.iter().map(usize::to_string).collect();
        header.push_str(&format!(
            "{name}:{{\"dtype\":\"F32\",\"shape\":[{}],\"data_offsets\":[{offset},{end}]}}",
            shape.join(",")
        ));
        offset = end;
    }
    header.push('}');
    while !header.len().is_multiple_of(8) {
        header.push(' ');
    }
    let mut out = Vec::with_capacity(8 + header.len() + offset);
    out.extend((header.len() as u64).to_le_bytes());
    out.extend(header.as_bytes());
    for t in tensors {
        out.extend(t.values.iter().flat_map(|v| v.to_le_bytes()));
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn t(name: &str, shape: &[usize], values: &[f32]) -> NamedTensor {
        NamedTensor {
            name: name.into(),
            shape: shape.to_vec(),
            values: values.to_vec(),
        }
    }

    #[test]
    fn what_is_written_reads_back_in_order() {
        let tensors = vec![
            t("z.weight", &[2, 1], &[1.0, -2.5]),
            t("a.bias", &[1], &[f32::MIN_POSITIVE]),
            t("scalar \"q\"", &[], &[3.0]),
        ];
        let bytes = write(&tensors).unwrap();
        let header_len = u64::from_le_bytes(bytes[..8].try_into().unwrap()) as usize;
        assert!(header_len.is_multiple_of(8));
        assert!(bytes[8..8 + header_len].starts_with(b"{\"z.weight\":{\"dtype\":\"F32\""));
        assert_eq!(read(&bytes).unwrap(), tensors);
    }

    #[test]
    fn bad_tensors_are_not_written() {
        assert!(write(&[t("a", &[2], &[1.0])]).is_err());
        assert!(write(&[t("a", &[1], &[1.0]), t("a", &[1], &[1.0])]).is_err());
        assert!(write(&[t("__metadata__", &[1], &[1.0])]).is_err());
    }

    #[test]
    fn bad_files_are_refused_not_panicked_on() {
        let good = write(&[t("a", &[2], &[1.0, 2.0])]).unwrap();
        for n in 0..good.len() {
            assert!(read(&good[..n]).is_err(), "{n} bytes read");
        }
        let mut huge = good.clone();
        huge[..8].copy_from_slice(&u64::MAX.to_le_bytes());
        assert!(read(&huge).unwrap_err().0.contains("runs past"));
    }

    /// The reference GG-CNN file, read and written again, is the same bytes: the converter of
    /// `fusebot models fetch` writes what the library's pinned hash expects.
    #[test]
    fn the_reference_ggcnn_file_is_rewritten_byte_for_byte() {
        let Some(path) = crate::vision::ggcnn::tests::test_weights() else {
            eprintln!("SKIPPED: shared/models/ggcnn_cornell.safetensors not found");
            return;
        };
        let bytes = std::fs::read(&path).unwrap();
        let tensors = read(&bytes).unwrap();
        assert_eq!(tensors.len(), 20);
        assert_eq!(tensors[0].name, "conv1.weight");
        assert!(
            write(&tensors).unwrap() == bytes,
            "{} differs",
            path.display()
        );
    }
}
