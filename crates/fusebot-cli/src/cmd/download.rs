//! One HTTP(S) download into a file, hashed (SHA-256) as it arrives and bounded in size.
//!
//! http:// always works; https:// needs the `https` feature of `fusebot-cli` (on by default:
//! rustls with the ring provider and the webpki root certificates). A status other than 2xx, a
//! body cut short of its `Content-Length`, a body over the limit, or a stall (no byte for
//! [`READ_TIMEOUT`]) is an error naming the address.

use sha2::{Digest, Sha256};
use std::io::{Read, Write};
use std::time::Duration;

/// The longest wait for a connection.
pub const CONNECT_TIMEOUT: Duration = Duration::from_secs(30);

/// The longest wait for the next bytes of a response.
pub const READ_TIMEOUT: Duration = Duration::from_secs(60);

/// Why a download failed; every variant names the address.
#[derive(Debug, thiserror::Error)]
pub enum DownloadError {
    /// The server answered with a status that is not success.
    #[error("{url}: HTTP status {status}")]
    Status {
        /// The address.
        url: String,
        /// The status code.
        status: u16,
    },
    /// More bytes than allowed.
    #[error("{url}: more than {limit} bytes (the manifest's max_bytes)")]
    TooLarge {
        /// The address.
        url: String,
        /// The limit, bytes.
        limit: u64,
    },
    /// The connection, the transfer or the file written failed.
    #[error("{url}: {reason}")]
    Transfer {
        /// The address.
        url: String,
        /// What failed.
        reason: String,
    },
}

/// What a download brought: its length and hash.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Downloaded {
    /// Bytes received.
    pub bytes: u64,
    /// SHA-256 of them, lowercase hex.
    pub sha256: String,
}

/// Lowercase hex SHA-256 of `bytes`.
pub fn sha256_hex(bytes: &[u8]) -> String {
    hex(&Sha256::digest(bytes))
}

fn hex(digest: &[u8]) -> String {
    digest.iter().map(|b| format!("{b:02x}")).collect()
}

/// The agent: no automatic status errors (they are reported here), bounded waits, and
/// https through rustls when the feature is on.
fn agent() -> ureq::Agent {
    let config = ureq::Agent::config_builder()
        .http_status_as_error(false)
        .timeout_connect(Some(CONNECT_TIMEOUT))
        .timeout_recv_response(Some(READ_TIMEOUT))
        .timeout_per_read(Some(READ_TIMEOUT))
        .user_agent(concat!("fusebot/", env!("CARGO_PKG_VERSION")));
    // rustls deprecates its ring provider for lacking post-quantum key exchange (which its
    // aws-lc-rs provider has, at the cost of a large C build); for fetching public weights
    // whose hash is pinned, classical TLS 1.2/1.3 is enough.
    #[cfg(feature = "https")]
    #[allow(deprecated)]
    let config = config.tls_config(
        ureq::tls::TlsConfig::builder()
            .provider(ureq::tls::TlsProvider::Rustls)
            .unversioned_rustls_crypto_provider(std::sync::Arc::new(
                rustls::crypto::ring::default_provider(),
            ))
            .build(),
    );
    config.build().into()
}

/// Downloads `url` into `out`, at most `limit` bytes, returning the length and hash.
pub fn download(url: &str, limit: u64, out: &mut impl Write) -> Result<Downloaded, DownloadError> {
    let transfer = |reason: String| DownloadError::Transfer {
        url: url.to_owned(),
        reason,
    };
    if cfg!(not(feature = "https")) && url.starts_with("https://") {
        return Err(transfer(
            "this fusebot was built without the `https` feature: only http:// addresses can \
             be fetched"
                .into(),
        ));
    }
    let mut response = agent()
        .get(url)
        .call()
        .map_err(|e| transfer(e.to_string()))?;
    let status = response.status().as_u16();
    if !(200..300).contains(&status) {
        return Err(DownloadError::Status {
            url: url.to_owned(),
            status,
        });
    }
    if response.body().content_length().is_some_and(|n| n > limit) {
        return Err(DownloadError::TooLarge {
            url: url.to_owned(),
            limit,
        });
    }
    let mut reader = response.body_mut().as_reader();
    let mut hasher = Sha256::new();
    let mut total = 0u64;
    let mut buf = vec![0u8; 64 << 10];
    loop {
        let n = reader
            .read(&mut buf)
            .map_err(|e| transfer(format!("the transfer failed after {total} bytes: {e}")))?;
        if n == 0 {
            break;
        }
        total += n as u64;
        if total > limit {
            return Err(DownloadError::TooLarge {
                url: url.to_owned(),
                limit,
            });
        }
        hasher.update(&buf[..n]);
        out.write_all(&buf[..n])
            .map_err(|e| transfer(format!("cannot write what was downloaded: {e}")))?;
    }
    out.flush()
        .map_err(|e| transfer(format!("cannot write what was downloaded: {e}")))?;
    Ok(Downloaded {
        bytes: total,
        sha256: hex(&hasher.finalize()),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sha256_matches_the_standard_vectors() {
        assert_eq!(
            sha256_hex(b""),
            "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855"
        );
        assert_eq!(
            sha256_hex(b"abc"),
            "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad"
        );
    }
}
