//! The first steps of every command on a recorded scan: open it, integrate its frames into a
//! visibility map, gather its tags.

use crate::io::rfid_csv::read_rfid_csv;
use crate::io::{Scan, ScanError, UnlocalizedTag};
use crate::map::VisibilityMap;
use crate::rf::TagEstimate;
use crate::rf::{LocalizeParams, localize_all};
use std::path::Path;
use std::time::Instant;

/// A scan's visibility map and how long it took.
#[derive(Debug)]
pub struct MappedScan {
    /// The opened scan.
    pub scan: Scan,
    /// The map after every frame (world frame, the scan's workspace grid).
    pub map: VisibilityMap,
    /// Total rays integrated.
    pub rays: usize,
    /// Seconds spent integrating (excluding file reading).
    pub integrate_s: f64,
}

/// Opens `dir` and integrates all its frames' depth images (their colour images are not
/// opened). Before the map is allocated, the workspace grid is checked against the byte budget
/// at `bytes_per_voxel` (at least the map's own [`VisibilityMap::BYTES_PER_VOXEL`]): the
/// largest per-voxel array the caller will allocate.
pub fn map_scan(dir: &Path, bytes_per_voxel: u64) -> Result<MappedScan, ScanError> {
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
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TagSource {
    /// Neither rfid.csv nor tags.json.
    None,
    /// Localized now from rfid.csv.
    RfidCsv,
    /// Read from tags.json.
    TagsJson,
}

impl TagSource {
    /// A short name for reports (`decision.json`'s `distribution.tag_source`).
    pub fn name(&self) -> &'static str {
        match self {
            Self::None => "none",
            Self::RfidCsv => "rfid.csv",
            Self::TagsJson => "tags.json",
        }
    }
}

/// A scan's localized tags.
#[derive(Debug, Clone)]
pub struct ScanTags {
    /// The tag estimates (world frame, metres).
    pub tags: Vec<TagEstimate>,
    /// Where they came from.
    pub source: TagSource,
    /// The tags of `rfid.csv` that could not be localized, with why.
    pub unlocalized: Vec<UnlocalizedTag>,
}

/// Why a scan's tags could not be gathered.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum TagsError {
    /// `tags.json` could not be read.
    #[error("reading the localized tags")]
    TagsJson(#[source] ScanError),
    /// `rfid.csv` could not be read.
    #[error(transparent)]
    Reads(ScanError),
}

impl TagsError {
    /// The file error underneath.
    pub fn scan_error(&self) -> &ScanError {
        match self {
            Self::TagsJson(e) | Self::Reads(e) => e,
        }
    }
}

/// The localized tags of a scan: localized from `rfid.csv` (with `params`) when present, else
/// read from `tags.json`; with `prefer_tags_json`, an existing `tags.json` wins over
/// `rfid.csv`.
pub fn scan_tags(
    scan: &Scan,
    prefer_tags_json: bool,
    params: &LocalizeParams,
) -> Result<ScanTags, TagsError> {
    let from_json = |scan: &Scan| -> Result<Option<Vec<TagEstimate>>, TagsError> {
        Ok(scan
            .read_tags()
            .map_err(TagsError::TagsJson)?
            .map(|doc| doc.estimates()))
    };
    let found = |tags, source| ScanTags {
        tags,
        source,
        unlocalized: Vec::new(),
    };
    if prefer_tags_json && let Some(tags) = from_json(scan)? {
        return Ok(found(tags, TagSource::TagsJson));
    }
    if let Some(csv) = scan.rfid_csv().map_err(TagsError::Reads)? {
        let reads = read_rfid_csv(&csv).map_err(TagsError::Reads)?;
        let doc = localize_all(&reads, &scan.config.workspace, params);
        return Ok(ScanTags {
            tags: doc.estimates(),
            source: TagSource::RfidCsv,
            unlocalized: doc.unlocalized,
        });
    }
    Ok(match from_json(scan)? {
        Some(tags) => found(tags, TagSource::TagsJson),
        None => found(Vec::new(), TagSource::None),
    })
}
