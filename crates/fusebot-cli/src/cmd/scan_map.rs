//! Shared steps of the mapping commands: open a scan, integrate its frames, gather its tags
//! (the library's [`fusebot_core::plan::map_scan`] and [`fusebot_core::plan::scan_tags`]), with
//! the tags that could not be localized reported on stderr.

use fusebot_core::io::Scan;
use fusebot_core::plan::TagsError;
use fusebot_core::rf::{LocalizeParams, TagEstimate};

pub use fusebot_core::plan::{TagSource, map_scan};

/// The localized tags of a scan: localized from `rfid.csv` (with `params`) when present, else
/// read from `tags.json`; with `prefer_tags_json`, an existing `tags.json` wins over
/// `rfid.csv`. Tags that could not be localized are reported on stderr.
pub fn scan_tags(
    scan: &Scan,
    prefer_tags_json: bool,
    params: &LocalizeParams,
) -> anyhow::Result<(Vec<TagEstimate>, TagSource)> {
    let found =
        fusebot_core::plan::scan_tags(scan, prefer_tags_json, params).map_err(tags_error)?;
    for u in &found.unlocalized {
        eprintln!(
            "fusebot: warning: tag {} not localized: {}",
            u.epc, u.reason
        );
    }
    Ok((found.tags, found.source))
}

/// A tags error with its file error in the chain (exit 2), as the message it always had.
pub fn tags_error(e: TagsError) -> anyhow::Error {
    match e {
        TagsError::TagsJson(s) => anyhow::Error::new(s).context("reading the localized tags"),
        TagsError::Reads(s) => anyhow::Error::new(s),
        other => anyhow::Error::new(other),
    }
}
