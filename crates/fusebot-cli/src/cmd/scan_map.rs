//! Shared steps of the mapping commands: open a scan, integrate its frames, gather its tags.

use anyhow::Context;
use fusebot_core::io::Scan;
use fusebot_core::io::rfid_csv::read_rfid_csv;
use fusebot_core::map::VisibilityMap;
use fusebot_core::rf::TagEstimate;
use fusebot_core::rf::{LocalizeParams, localize_all};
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

/// Opens `dir` and integrates all its frames' depth images (their colour images are not
/// opened). Before the map is allocated, the workspace grid is checked against the byte budget
/// at `bytes_per_voxel` (at least the map's own [`VisibilityMap::BYTES_PER_VOXEL`]): the
/// largest per-voxel array the command will allocate.
pub fn map_scan(dir: &Path, bytes_per_voxel: u64) -> anyhow::Result<MappedScan> {
    let scan = Scan::open(dir)?;
    scan.check_grid_bytes(bytes_per_voxel.max(VisibilityMap::BYTES_PER_VOXEL))?;
    let mut map = VisibilityMap::new(scan.config.workspace);
    let mut rays = 0;
    let mut integrate_s = 0.0;
    for frame in &scan.frames {
        let obs = scan.checked_depth_observation(frame)?;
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
    /// Neither rfid.csv nor tags.json.
    None,
    /// Localized now from rfid.csv.
    RfidCsv,
    /// Read from tags.json.
    TagsJson,
}

impl TagSource {
    /// A short name for reports.
    pub fn name(&self) -> &'static str {
        match self {
            Self::None => "none",
            Self::RfidCsv => "rfid.csv",
            Self::TagsJson => "tags.json",
        }
    }
}

/// The localized tags of a scan: localized from `rfid.csv` (with `params`) when present, else
/// read from `tags.json`; with `prefer_tags_json`, an existing `tags.json` wins over
/// `rfid.csv`. Tags that could not be localized are reported on stderr.
pub fn scan_tags(
    scan: &Scan,
    prefer_tags_json: bool,
    params: &LocalizeParams,
) -> anyhow::Result<(Vec<TagEstimate>, TagSource)> {
    let from_json = |scan: &Scan| -> anyhow::Result<Option<Vec<TagEstimate>>> {
        Ok(scan
            .read_tags()
            .context("reading the localized tags")?
            .map(|doc| doc.estimates()))
    };
    if prefer_tags_json && let Some(tags) = from_json(scan)? {
        return Ok((tags, TagSource::TagsJson));
    }
    if let Some(csv) = scan.rfid_csv()? {
        let reads = read_rfid_csv(&csv)?;
        let doc = localize_all(&reads, &scan.config.workspace, params);
        for u in &doc.unlocalized {
            eprintln!(
                "fusebot: warning: tag {} not localized: {}",
                u.epc, u.reason
            );
        }
        return Ok((doc.estimates(), TagSource::RfidCsv));
    }
    match from_json(scan)? {
        Some(tags) => Ok((tags, TagSource::TagsJson)),
        None => Ok((Vec::new(), TagSource::None)),
    }
}
