//! Stable fingerprints of text: the same bytes give the same 64-bit value on every machine and
//! in every version, so results can name what made them (a model file, a run configuration).

/// FNV-1a, 64 bit (offset basis `0xcbf29ce484222325`, prime `0x100000001b3`), of `bytes`.
///
/// ```
/// assert_eq!(fusebot_core::fingerprint::fnv1a64(b""), 0xcbf2_9ce4_8422_2325);
/// assert_eq!(fusebot_core::fingerprint::fnv1a64(b"a"), 0xaf63_dc4c_8601_ec8c);
/// ```
pub fn fnv1a64(bytes: &[u8]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for &b in bytes {
        h ^= u64::from(b);
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}
