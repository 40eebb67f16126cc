//! Shared steps of the mapping commands: open a scan, integrate its frames, gather its tags.

use anyhow::Context;
use fusebot_core::io::Scan;
use fusebot_core::map::VisibilityMap;
use fusebot_core::rf::TagEstimate;
use std::path::Path;
use std::time::Instant;

/// A scan's visibility map and how long it took.
pub struct MappedScan {
    /// The opened scan.
    pub scan: Scan,
    /// The map after every frame.
    pub map: VisibilityMap,
    /// Total rays integrated.
    pub rays: usize,
    /// Seconds spent integrating (excluding file reading).
    pub integrate_s: f64,
}

/// Opens `dir` and integrates all its frames.
pub fn map_scan(dir: &Path) -> anyhow::Result<MappedScan> {
    let scan = Scan::open(dir)?;
    let mut map = VisibilityMap::new(scan.config.workspace);
    let mut rays = 0;
    let mut integrate_s = 0.0;
    for frame in &scan.frames {
        let obs = scan.observation(frame)?;
        let t = Instant::now();
        rays += map.integrate(&obs, scan.config.max_range).rays;
        integrate_s += t.elapsed().as_secs_f64();
    }
    Ok(MappedScan {
        scan,
        map,
        rays,
        integrate_s,
    })
}

/// Where the tag positions came from.
pub enum TagSource {
    /// No tags.json (and no localizer input).
    None,
    /// Read from tags.json.
    TagsJson,
}

impl TagSource {
    /// A short name for reports.
    pub fn name(&self) -> &'static str {
        match self {
            Self::None => "none",
            Self::TagsJson => "tags.json",
        }
    }
}

/// The localized tags of a scan: from `tags.json` when present.
pub fn scan_tags(scan: &Scan) -> anyhow::Result<(Vec<TagEstimate>, TagSource)> {
    match scan.read_tags().context("reading the localized tags")? {
        Some(doc) => Ok((doc.estimates(), TagSource::TagsJson)),
        None => Ok((Vec::new(), TagSource::None)),
    }
}
