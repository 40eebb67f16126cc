//! Scan directories: the project's recorded-run format (see `docs/formats.md`).
//!
//! ```text
//! SCAN/
//!   scan.toml              workspace, camera depth units and range, target
//!   intrinsics.json        rs2_intrinsics
//!   frames/NNN.depth.png   16-bit depth in depth_scale units   (or NNN.depth.npy, float32 m)
//!   frames/NNN.color.png   optional 8-bit RGB, registered to depth
//!   frames/NNN.pose.json   T_world_camera
//!   catalog.toml           optional: tagged items
//!   tags.json              optional: localized tags
//!   rfid.csv               optional: raw RFID reads
//! ```

use super::catalog::{read_catalog, write_catalog};
use super::error::{ScanError, io_error};
use super::intrinsics::{read_intrinsics, write_intrinsics};
use super::npy;
use super::png_image::{read_depth_png, read_rgb_png, write_depth_png, write_rgb_png};
use super::pose::{read_pose, write_pose};
use super::scan_config::{ScanConfig, read_scan_config, write_scan_config};
use super::tags::{TagDocument, read_tags, write_tags};
use crate::catalog::Catalog;
use crate::geometry::Intrinsics;
use crate::image::DepthImage;
use crate::observation::Observation;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// Where a frame's depth values are stored.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum DepthFile {
    /// 16-bit PNG in units of `depth_scale` metres.
    Png(PathBuf),
    /// float32 `.npy` in metres.
    Npy(PathBuf),
}

impl DepthFile {
    /// The file's path.
    pub fn path(&self) -> &Path {
        match self {
            Self::Png(p) | Self::Npy(p) => p,
        }
    }
}

/// The files of one frame.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct FrameFiles {
    /// The frame number `NNN`.
    pub index: u32,
    /// The depth image.
    pub depth: DepthFile,
    /// `T_world_camera`.
    pub pose: PathBuf,
    /// The colour image, when present.
    pub color: Option<PathBuf>,
    /// An externally computed instance-mask image (`NNN.masks.png`), when present.
    pub masks: Option<PathBuf>,
}

/// An opened scan directory. Images are loaded on demand with [`Scan::observation`].
#[derive(Debug, Clone)]
pub struct Scan {
    /// The directory.
    pub root: PathBuf,
    /// `scan.toml`.
    pub config: ScanConfig,
    /// `intrinsics.json`.
    pub intrinsics: Intrinsics,
    /// The frames in increasing index order.
    pub frames: Vec<FrameFiles>,
    /// `catalog.toml` (empty when absent).
    pub catalog: Catalog,
}

impl Scan {
    /// Opens a scan directory: reads the descriptions and lists the frames, checking that each
    /// frame has a depth image and a pose.
    pub fn open(root: impl AsRef<Path>) -> Result<Self, ScanError> {
        let root = root.as_ref().to_owned();
        if !root.is_dir() {
            return Err(ScanError::missing(&root, "scan directory"));
        }
        let config = read_scan_config(&root.join("scan.toml"))?;
        let intrinsics = read_intrinsics(&root.join("intrinsics.json"))?;
        let catalog_path = root.join("catalog.toml");
        let catalog = if catalog_path.exists() {
            read_catalog(&catalog_path)?
        } else {
            Catalog::new()
        };
        let frames = list_frames(&root.join("frames"))?;
        Ok(Self {
            root,
            config,
            intrinsics,
            frames,
            catalog,
        })
    }

    /// `rfid.csv`, if the scan has raw reads.
    pub fn rfid_csv(&self) -> Option<PathBuf> {
        Some(self.root.join("rfid.csv")).filter(|p| p.is_file())
    }

    /// `tags.json`, if present.
    pub fn tags_json(&self) -> Option<PathBuf> {
        Some(self.root.join("tags.json")).filter(|p| p.is_file())
    }

    /// Reads `tags.json` if present.
    pub fn read_tags(&self) -> Result<Option<TagDocument>, ScanError> {
        self.tags_json().map(|p| read_tags(&p)).transpose()
    }

    /// The frame with number `index`.
    pub fn frame(&self, index: u32) -> Option<&FrameFiles> {
        self.frames.iter().find(|f| f.index == index)
    }

    /// Loads one frame's images and pose, checking their sizes against the intrinsics.
    pub fn observation(&self, frame: &FrameFiles) -> Result<Observation, ScanError> {
        let depth = match &frame.depth {
            DepthFile::Png(p) => read_depth_png(p, self.config.depth_scale)?,
            DepthFile::Npy(p) => read_depth_npy(p)?,
        };
        self.check_size(frame.depth.path(), depth.width(), depth.height())?;
        let color = match &frame.color {
            Some(p) => {
                let c = read_rgb_png(p)?;
                self.check_size(p, c.width(), c.height())?;
                Some(c)
            }
            None => None,
        };
        let pose = read_pose(&frame.pose)?;
        Ok(Observation {
            depth,
            color,
            intrinsics: self.intrinsics.clone(),
            pose,
        })
    }

    /// Loads one frame as [`Scan::observation`] does and refuses it when it can only give
    /// garbage: no valid depth, depth in the wrong units, or a pose whose rays all miss the
    /// workspace ([`super::frame_check::check_frame`]).
    pub fn checked_observation(&self, frame: &FrameFiles) -> Result<Observation, ScanError> {
        let obs = self.observation(frame)?;
        super::frame_check::check_frame(frame, &obs, &self.config)?;
        Ok(obs)
    }

    /// Loads every frame.
    pub fn observations(&self) -> Result<Vec<Observation>, ScanError> {
        self.frames.iter().map(|f| self.observation(f)).collect()
    }

    fn check_size(&self, image: &Path, width: usize, height: usize) -> Result<(), ScanError> {
        let k = &self.intrinsics;
        let intr = self.root.join("intrinsics.json");
        if width != k.width {
            return Err(ScanError::field(
                &intr,
                "width",
                k.width,
                format!("{} is {width}×{height} pixels", image.display()),
            ));
        }
        if height != k.height {
            return Err(ScanError::field(
                &intr,
                "height",
                k.height,
                format!("{} is {width}×{height} pixels", image.display()),
            ));
        }
        Ok(())
    }
}

/// Reads a float32 (or float64) depth `.npy` in metres, shape `(height, width)`.
pub fn read_depth_npy(path: &Path) -> Result<DepthImage, ScanError> {
    let a = npy::read(path)?;
    let (h, w) = match a.shape.as_slice() {
        [h, w] => (*h, *w),
        [h, w, 1] => (*h, *w),
        other => {
            return Err(ScanError::field(
                path,
                "shape",
                format!("{other:?}"),
                "a depth array must be (height, width)",
            ));
        }
    };
    let data = a.to_f32().ok_or_else(|| {
        ScanError::field(
            path,
            "descr",
            format!("{:?}", std::mem::discriminant(&a.data)),
            "depth must be float32 metres",
        )
    })?;
    let data = data
        .into_iter()
        .map(|d| if DepthImage::is_valid(d) { d } else { 0.0 })
        .collect();
    Ok(DepthImage::new(w, h, data).expect("shape checked"))
}

/// Splits `NNN.kind.ext` into its number and `kind.ext`.
fn parse_frame_name(name: &str) -> Option<(u32, &str)> {
    let (num, rest) = name.split_once('.')?;
    if num.is_empty() || !num.bytes().all(|b| b.is_ascii_digit()) {
        return None;
    }
    Some((num.parse().ok()?, rest))
}

fn list_frames(dir: &Path) -> Result<Vec<FrameFiles>, ScanError> {
    let entries = std::fs::read_dir(dir).map_err(|e| io_error(dir, "frames directory", e))?;
    #[derive(Default)]
    struct Parts {
        png: Option<PathBuf>,
        npy: Option<PathBuf>,
        pose: Option<PathBuf>,
        color: Option<PathBuf>,
        masks: Option<PathBuf>,
    }
    let mut by_index: BTreeMap<u32, Parts> = BTreeMap::new();
    for entry in entries {
        let entry = entry.map_err(|e| io_error(dir, "frames directory", e))?;
        let name = entry.file_name();
        let Some(name) = name.to_str() else { continue };
        let Some((index, kind)) = parse_frame_name(name) else {
            continue;
        };
        let parts = by_index.entry(index).or_default();
        let path = entry.path();
        match kind {
            "depth.png" => parts.png = Some(path),
            "depth.npy" => parts.npy = Some(path),
            "pose.json" => parts.pose = Some(path),
            "color.png" => parts.color = Some(path),
            "masks.png" => parts.masks = Some(path),
            _ => {}
        }
    }
    let mut frames = Vec::new();
    for (index, p) in by_index {
        let depth = match (p.png, p.npy) {
            (Some(a), Some(b)) => {
                return Err(ScanError::field(
                    &a,
                    "depth",
                    b.display(),
                    "a frame has both a .depth.png and a .depth.npy; keep one",
                ));
            }
            (Some(a), None) => DepthFile::Png(a),
            (None, Some(b)) => DepthFile::Npy(b),
            (None, None) => {
                if let Some(pose) = p.pose {
                    return Err(ScanError::missing(
                        &pose.with_file_name(format!("{index:03}.depth.png")),
                        "depth image for this pose",
                    ));
                }
                continue;
            }
        };
        let pose = p.pose.ok_or_else(|| {
            ScanError::missing(
                &dir.join(format!("{}.pose.json", frame_stem(depth.path()))),
                "camera pose for this depth image",
            )
        })?;
        frames.push(FrameFiles {
            index,
            depth,
            pose,
            color: p.color,
            masks: p.masks,
        });
    }
    if frames.is_empty() {
        return Err(ScanError::missing(
            &dir.join("000.depth.png"),
            "depth frames (frames/NNN.depth.png or .depth.npy)",
        ));
    }
    Ok(frames)
}

fn frame_stem(path: &Path) -> String {
    let name = path.file_name().and_then(|n| n.to_str()).unwrap_or("");
    name.split('.').next().unwrap_or("").to_owned()
}

/// Everything needed to write a scan directory.
#[derive(Debug, Clone)]
pub struct ScanContents<'a> {
    /// `scan.toml`.
    pub config: &'a ScanConfig,
    /// The frames; all share the first frame's intrinsics.
    pub observations: &'a [Observation],
    /// `catalog.toml` (written when not empty).
    pub catalog: &'a Catalog,
    /// `tags.json` (written when given).
    pub tags: Option<&'a TagDocument>,
}

/// Writes a scan directory: `scan.toml`, `intrinsics.json`, `frames/NNN.{depth.png,color.png,
/// pose.json}`, and `catalog.toml`/`tags.json` when given. Depth goes to PNG in units of
/// `config.depth_scale`.
pub fn write_scan(root: &Path, contents: &ScanContents<'_>) -> Result<(), ScanError> {
    let first = contents
        .observations
        .first()
        .ok_or_else(|| ScanError::missing(&root.join("frames"), "at least one frame to write"))?;
    write_scan_config(&root.join("scan.toml"), contents.config)?;
    write_intrinsics(&root.join("intrinsics.json"), &first.intrinsics)?;
    for (i, obs) in contents.observations.iter().enumerate() {
        let frames = root.join("frames");
        write_depth_png(
            &frames.join(format!("{i:03}.depth.png")),
            &obs.depth,
            contents.config.depth_scale,
        )?;
        if let Some(c) = &obs.color {
            write_rgb_png(&frames.join(format!("{i:03}.color.png")), c)?;
        }
        write_pose(&frames.join(format!("{i:03}.pose.json")), &obs.pose)?;
    }
    if !contents.catalog.is_empty() {
        write_catalog(&root.join("catalog.toml"), contents.catalog)?;
    }
    if let Some(t) = contents.tags {
        write_tags(&root.join("tags.json"), t)?;
    }
    Ok(())
}
