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

use super::catalog::{catalog_toml, read_catalog};
use super::error::{ScanError, io_error, regular_file_len};
use super::intrinsics::{intrinsics_json, read_intrinsics};
use super::npy;
use super::output::Outputs;
use super::png_image::{
    SizeCheck, depth_png_bytes, read_depth_png_checked, read_rgb_png_checked, rgb_png_bytes,
};
use super::pose::{pose_json, read_pose};
use super::scan_config::{ScanConfig, read_scan_config, scan_config_toml};
use super::tags::{TagDocument, read_tags, tags_json};
use crate::catalog::Catalog;
use crate::geometry::Intrinsics;
use crate::grid::GridError;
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
}

impl Scan {
    /// Opens a scan directory: reads `scan.toml` and `intrinsics.json` and lists the frames,
    /// checking that each frame has a depth image and a pose. Nothing else is opened: the
    /// catalog, tags and images are read when asked for.
    pub fn open(root: impl AsRef<Path>) -> Result<Self, ScanError> {
        let root = root.as_ref().to_owned();
        if !root.is_dir() {
            return Err(ScanError::missing(&root, "scan directory"));
        }
        let config = read_scan_config(&root.join("scan.toml"))?;
        let intrinsics = read_intrinsics(&root.join("intrinsics.json"))?;
        let frames = list_frames(&root.join("frames"))?;
        Ok(Self {
            root,
            config,
            intrinsics,
            frames,
        })
    }

    /// Reads `catalog.toml`; an empty catalog when the scan has none.
    pub fn read_catalog(&self) -> Result<Catalog, ScanError> {
        match self.optional_file("catalog.toml", "item catalog")? {
            Some(p) => read_catalog(&p),
            None => Ok(Catalog::new()),
        }
    }

    /// `rfid.csv`, if the scan has raw reads. A path that exists but is not a regular file
    /// (a directory, a FIFO, a device) is an error, not "no reads".
    pub fn rfid_csv(&self) -> Result<Option<PathBuf>, ScanError> {
        self.optional_file("rfid.csv", "RFID reads (rfid.csv)")
    }

    /// `tags.json`, if present; like [`Self::rfid_csv`], a non-regular file is an error.
    pub fn tags_json(&self) -> Result<Option<PathBuf>, ScanError> {
        self.optional_file("tags.json", "localized tags")
    }

    /// Reads `tags.json` if present.
    pub fn read_tags(&self) -> Result<Option<TagDocument>, ScanError> {
        self.tags_json()?.map(|p| read_tags(&p)).transpose()
    }

    /// `root/name` when it exists, checked (from its metadata, without opening it) to be a
    /// regular file; `None` when nothing is there.
    fn optional_file(&self, name: &str, what: &str) -> Result<Option<PathBuf>, ScanError> {
        let p = self.root.join(name);
        match regular_file_len(&p, what, u64::MAX) {
            Ok(_) => Ok(Some(p)),
            Err(ScanError::Missing { .. }) => Ok(None),
            Err(e) => Err(e),
        }
    }

    /// Checks, before anything is allocated, that an array over the workspace grid of
    /// `bytes_per_voxel` bytes per voxel fits [`crate::grid::MAX_GRID_BYTES`]; the error names
    /// `scan.toml`'s `workspace.resolution`.
    pub fn check_grid_bytes(&self, bytes_per_voxel: u64) -> Result<(), ScanError> {
        let ws = &self.config.workspace;
        ws.check_bytes(bytes_per_voxel).map_err(|e| {
            let reason = match e {
                GridError::TooManyBytes { .. } => format!(
                    "{e}; use a coarser resolution or a smaller workspace (shape {:?})",
                    ws.shape()
                ),
                other => other.to_string(),
            };
            ScanError::field(
                &self.root.join("scan.toml"),
                "workspace.resolution",
                ws.resolution(),
                reason,
            )
        })
    }

    /// Every file of the scan a command may read, present or not: `scan.toml`,
    /// `intrinsics.json`, `catalog.toml`, `tags.json`, `rfid.csv` and each frame's files. The
    /// commands protect them from their outputs ([`Outputs::protect`]).
    pub fn files(&self) -> Vec<PathBuf> {
        let mut files: Vec<PathBuf> = SCAN_FILES.iter().map(|n| self.root.join(n)).collect();
        for f in &self.frames {
            files.push(f.depth.path().to_owned());
            files.push(f.pose.clone());
            files.extend(f.color.iter().cloned());
            files.extend(f.masks.iter().cloned());
        }
        files
    }

    /// The frame with number `index`.
    pub fn frame(&self, index: u32) -> Option<&FrameFiles> {
        self.frames.iter().find(|f| f.index == index)
    }

    /// Loads one frame's images and pose, checking their sizes against the intrinsics (from
    /// each file's header, before its pixels are decoded).
    pub fn observation(&self, frame: &FrameFiles) -> Result<Observation, ScanError> {
        self.load(frame, true)
    }

    /// Loads one frame's depth image and pose only: its colour image is not opened (for
    /// commands that use depth alone, such as mapping and depth segmentation).
    pub fn depth_observation(&self, frame: &FrameFiles) -> Result<Observation, ScanError> {
        self.load(frame, false)
    }

    fn load(&self, frame: &FrameFiles, with_color: bool) -> Result<Observation, ScanError> {
        let depth_path = frame.depth.path();
        let depth_size = |w: usize, h: usize| self.check_size(depth_path, w, h);
        let depth = match &frame.depth {
            DepthFile::Png(p) => {
                read_depth_png_checked(p, self.config.depth_scale, Some(&depth_size))?
            }
            DepthFile::Npy(p) => read_depth_npy_checked(p, Some(&depth_size))?,
        };
        let color = match &frame.color {
            Some(p) if with_color => {
                let color_size = |w: usize, h: usize| self.check_size(p, w, h);
                Some(read_rgb_png_checked(p, Some(&color_size))?)
            }
            _ => None,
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
        self.refuse_garbage(frame, self.observation(frame)?)
    }

    /// [`Scan::depth_observation`], refused as [`Scan::checked_observation`] is.
    pub fn checked_depth_observation(&self, frame: &FrameFiles) -> Result<Observation, ScanError> {
        self.refuse_garbage(frame, self.depth_observation(frame)?)
    }

    fn refuse_garbage(
        &self,
        frame: &FrameFiles,
        obs: Observation,
    ) -> Result<Observation, ScanError> {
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
    read_depth_npy_checked(path, None)
}

/// [`read_depth_npy`], with the element type, the shape and `check(width, height)` verified
/// from the header before the body is read. Integer arrays (`|u1`, `<u2`) are refused: a depth
/// `.npy` holds metres as floats.
pub fn read_depth_npy_checked(
    path: &Path,
    check: Option<SizeCheck<'_>>,
) -> Result<DepthImage, ScanError> {
    let header_check = |h: &npy::NpyHeader| check_depth_npy_header(path, h, check);
    depth_from_npy(path, npy::read_checked(path, Some(&header_check))?)
}

/// [`read_depth_npy_checked`] on the bytes of an `.npy` file already in memory; `path` names
/// the file in errors only.
pub fn parse_depth_npy(
    path: &Path,
    bytes: &[u8],
    check: Option<SizeCheck<'_>>,
) -> Result<DepthImage, ScanError> {
    let header_check = |h: &npy::NpyHeader| check_depth_npy_header(path, h, check);
    depth_from_npy(path, npy::decode_checked(path, bytes, Some(&header_check))?)
}

/// The element type, shape and size checks of a depth `.npy`, run on its header.
fn check_depth_npy_header(
    path: &Path,
    h: &npy::NpyHeader,
    check: Option<SizeCheck<'_>>,
) -> Result<(), ScanError> {
    if !matches!(h.descr.as_str(), "<f4" | "<f8") {
        return Err(ScanError::field(
            path,
            "descr",
            &h.descr,
            "depth must be float32 (or float64) metres, not integers",
        ));
    }
    let (w, h) = depth_npy_size(path, &h.shape)?;
    super::png_image::check_image_limits(path, w, h)?;
    match check {
        Some(check) => check(w, h),
        None => Ok(()),
    }
}

fn depth_from_npy(path: &Path, a: npy::NpyArray) -> Result<DepthImage, ScanError> {
    let (w, h) = depth_npy_size(path, &a.shape)?;
    let data = a.to_f32().ok_or_else(|| {
        ScanError::field(path, "descr", "integer", "depth must be float32 metres")
    })?;
    let data = data
        .into_iter()
        .map(|d| if DepthImage::is_valid(d) { d } else { 0.0 })
        .collect();
    Ok(DepthImage::new(w, h, data).expect("shape checked"))
}

/// `(width, height)` of a depth array of shape `(height, width)` or `(height, width, 1)`.
fn depth_npy_size(path: &Path, shape: &[usize]) -> Result<(usize, usize), ScanError> {
    match shape {
        [h, w] | [h, w, 1] => Ok((*w, *h)),
        other => Err(ScanError::field(
            path,
            "shape",
            format!("{other:?}"),
            "a depth array must be (height, width)",
        )),
    }
}

/// The files at the top of a scan directory.
pub const SCAN_FILES: [&str; 5] = [
    "scan.toml",
    "intrinsics.json",
    "catalog.toml",
    "tags.json",
    "rfid.csv",
];

/// The kinds of frame file a scan directory may hold, as `NNN.kind`.
const FRAME_KINDS: [&str; 5] = [
    "depth.png",
    "depth.npy",
    "pose.json",
    "color.png",
    "masks.png",
];

/// Splits a frame file's name `NNN.kind` into its number and kind. `Ok(None)` for a name that
/// is no frame file kind (other files may sit in `frames/`); an error naming the file for a
/// frame file whose number is not a plain decimal `u32` (`abc`, `-1`, `+1`, 23 digits).
fn parse_frame_name<'n>(path: &Path, name: &'n str) -> Result<Option<(u32, &'n str)>, ScanError> {
    let Some((num, kind)) = FRAME_KINDS.iter().find_map(|k| {
        name.strip_suffix(k)
            .and_then(|stem| stem.strip_suffix('.'))
            .map(|stem| (stem, *k))
    }) else {
        return Ok(None);
    };
    if num.is_empty() || !num.bytes().all(|b| b.is_ascii_digit()) {
        return Err(ScanError::field(
            path,
            "frame number",
            format!("{num:?}"),
            format!("a frame file is named NNN.{kind} with NNN a decimal number"),
        ));
    }
    let index = num.parse::<u32>().map_err(|_| {
        ScanError::field(
            path,
            "frame number",
            num,
            format!("a frame number may be at most {}", u32::MAX),
        )
    })?;
    Ok(Some((index, kind)))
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
    let mut paths = Vec::new();
    for entry in entries {
        paths.push(
            entry
                .map_err(|e| io_error(dir, "frames directory", e))?
                .path(),
        );
    }
    // Sorted, so that which of two clashing files an error names first does not depend on the
    // file system's order.
    paths.sort();
    let mut by_index: BTreeMap<u32, Parts> = BTreeMap::new();
    for path in paths {
        let name = path
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        let Some((index, kind)) = parse_frame_name(&path, &name)? else {
            continue;
        };
        let parts = by_index.entry(index).or_default();
        let slot = match kind {
            "depth.png" => &mut parts.png,
            "depth.npy" => &mut parts.npy,
            "pose.json" => &mut parts.pose,
            "color.png" => &mut parts.color,
            _ => &mut parts.masks,
        };
        if let Some(first) = slot {
            return Err(ScanError::field(
                first,
                "frame number",
                index,
                format!(
                    "{} has the same frame number; keep one of the two",
                    path.display()
                ),
            ));
        }
        *slot = Some(path);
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

/// Stages a scan directory into `out`: `scan.toml`, `intrinsics.json`,
/// `frames/NNN.{depth.png,color.png,pose.json}`, and `catalog.toml`/`tags.json` when given.
/// Depth goes to PNG in units of `config.depth_scale`.
pub fn stage_scan(
    out: &mut Outputs,
    root: &Path,
    contents: &ScanContents<'_>,
) -> Result<(), ScanError> {
    let first = contents
        .observations
        .first()
        .ok_or_else(|| ScanError::missing(&root.join("frames"), "at least one frame to write"))?;
    let what = "a scan file";
    let text = |out: &mut Outputs, name: &str, text: String| {
        out.put(&root.join(name), what, text.as_bytes())
    };
    text(out, "scan.toml", scan_config_toml(contents.config))?;
    text(out, "intrinsics.json", intrinsics_json(&first.intrinsics))?;
    let frames = root.join("frames");
    for (i, obs) in contents.observations.iter().enumerate() {
        let depth = frames.join(format!("{i:03}.depth.png"));
        let bytes = depth_png_bytes(&depth, &obs.depth, contents.config.depth_scale)?;
        out.put(&depth, what, &bytes)?;
        if let Some(c) = &obs.color {
            let color = frames.join(format!("{i:03}.color.png"));
            out.put(&color, what, &rgb_png_bytes(&color, c)?)?;
        }
        text(
            out,
            &format!("frames/{i:03}.pose.json"),
            pose_json(&obs.pose),
        )?;
    }
    if !contents.catalog.is_empty() {
        text(out, "catalog.toml", catalog_toml(contents.catalog))?;
    }
    if let Some(t) = contents.tags {
        text(out, "tags.json", tags_json(t))?;
    }
    Ok(())
}

/// Writes a scan directory ([`stage_scan`]): every file appears at once, or none.
pub fn write_scan(root: &Path, contents: &ScanContents<'_>) -> Result<(), ScanError> {
    let mut out = Outputs::new();
    stage_scan(&mut out, root, contents)?;
    out.commit()?;
    Ok(())
}

/// Removes the scan files of `root` that are not in `written`: a top-level [`SCAN_FILES`]
/// name or one of `also`, and every frame-numbered file of `frames/` (`NNN.anything`). For
/// writing a new scan over an old one: its frames and tags must not outlive it. Returns the
/// files removed; other files stay.
pub fn remove_stale_scan_files(
    root: &Path,
    written: &[PathBuf],
    also: &[&str],
) -> Result<Vec<PathBuf>, ScanError> {
    let mut candidates: Vec<PathBuf> = SCAN_FILES
        .iter()
        .chain(also)
        .map(|n| root.join(n))
        .collect();
    let frames = root.join("frames");
    if let Ok(entries) = std::fs::read_dir(&frames) {
        for entry in entries {
            let entry = entry.map_err(|e| io_error(&frames, "frames directory", e))?;
            let name = entry.file_name();
            let numbered = name
                .to_str()
                .and_then(|n| n.split_once('.'))
                .is_some_and(|(num, _)| !num.is_empty() && num.bytes().all(|b| b.is_ascii_digit()));
            if numbered {
                candidates.push(entry.path());
            }
        }
    }
    let mut removed = Vec::new();
    for p in candidates {
        let is_file = std::fs::symlink_metadata(&p).is_ok_and(|m| !m.is_dir());
        if is_file && !written.contains(&p) {
            std::fs::remove_file(&p).map_err(|source| {
                let what = "over the old scan (removing this file of it)";
                super::output::OutputError::write(&p, what, source)
            })?;
            removed.push(p);
        }
    }
    Ok(removed)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::CameraPose;
    use nalgebra::Vector3;

    /// A scan of `n` frames of 4×3 pixels, no colour, no catalog.
    fn tiny_scan(name: &str, n: usize) -> PathBuf {
        static N: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
        let root = std::env::temp_dir().join(format!(
            "fusebot-scan-{}-{}-{name}",
            std::process::id(),
            N.fetch_add(1, std::sync::atomic::Ordering::Relaxed)
        ));
        let _ = std::fs::remove_dir_all(&root);
        let k = Intrinsics::pinhole(4, 3, 4.0, 4.0, 1.5, 1.0);
        let depth = DepthImage::new(4, 3, vec![0.5; 12]).unwrap();
        let obs = Observation {
            depth,
            color: None,
            intrinsics: k,
            pose: CameraPose::looking_down(Vector3::new(0.0, 0.0, 0.6)),
        };
        let config = ScanConfig {
            workspace: crate::grid::GridSpec::from_bounds([-0.2; 3], [0.2; 3], 0.05).unwrap(),
            depth_scale: 0.001,
            max_range: 2.0,
            target: None,
            raw: serde_json::Value::Null,
        };
        let observations = vec![obs; n];
        let contents = ScanContents {
            config: &config,
            observations: &observations,
            catalog: &Catalog::new(),
            tags: None,
        };
        write_scan(&root, &contents).unwrap();
        root
    }

    fn open_err(root: &Path) -> String {
        Scan::open(root).unwrap_err().to_string()
    }

    #[test]
    fn two_files_for_one_frame_number_are_an_error_naming_both() {
        let root = tiny_scan("dup", 2);
        let f = root.join("frames");
        std::fs::copy(f.join("001.depth.png"), f.join("1.depth.png")).unwrap();
        let e = open_err(&root);
        assert!(
            e.contains("001.depth.png") && e.contains("1.depth.png") && e.contains("same frame"),
            "{e}"
        );
        std::fs::remove_dir_all(root).ok();
    }

    #[test]
    fn unparsable_frame_names_are_errors_naming_the_file() {
        for bad in ["abc", "-1", "12345678901234567890123", "+1", ""] {
            let root = tiny_scan("badname", 1);
            let f = root.join("frames");
            let name = format!("{bad}.depth.png");
            std::fs::copy(f.join("000.depth.png"), f.join(&name)).unwrap();
            let e = open_err(&root);
            assert!(
                e.contains(&name) && e.contains("frame number"),
                "{bad}: {e}"
            );
            std::fs::remove_dir_all(root).ok();
        }
        // Files of other kinds are not frame files and stay ignored.
        let root = tiny_scan("other", 1);
        std::fs::write(root.join("frames/notes.txt"), "x").unwrap();
        std::fs::write(root.join("frames/abc.instances.png"), "x").unwrap();
        assert_eq!(Scan::open(&root).unwrap().frames.len(), 1);
        std::fs::remove_dir_all(root).ok();
    }

    #[test]
    fn rfid_csv_that_is_a_directory_is_an_error_not_no_reads() {
        let root = tiny_scan("rfiddir", 1);
        let scan = Scan::open(&root).unwrap();
        assert_eq!(scan.rfid_csv().unwrap(), None);
        std::fs::create_dir(root.join("rfid.csv")).unwrap();
        let e = scan.rfid_csv().unwrap_err().to_string();
        assert!(e.contains("rfid.csv") && e.contains("directory"), "{e}");
        std::fs::create_dir(root.join("tags.json")).unwrap();
        assert!(scan.read_tags().is_err());
        std::fs::remove_dir_all(root).ok();
    }

    #[cfg(unix)]
    #[test]
    fn a_fifo_as_rfid_csv_or_catalog_is_an_error_without_blocking() {
        let root = tiny_scan("fifo", 1);
        for name in ["rfid.csv", "catalog.toml"] {
            let ok = std::process::Command::new("mkfifo")
                .arg(root.join(name))
                .status()
                .unwrap();
            assert!(ok.success());
        }
        let scan = Scan::open(&root).expect("open reads neither file");
        let e = scan.rfid_csv().unwrap_err().to_string();
        assert!(e.contains("rfid.csv") && e.contains("FIFO"), "{e}");
        let e = scan.read_catalog().unwrap_err().to_string();
        assert!(e.contains("catalog.toml") && e.contains("FIFO"), "{e}");
        std::fs::remove_dir_all(root).ok();
    }

    #[test]
    fn opening_a_scan_does_not_read_the_catalog_and_depth_loads_skip_colour() {
        let root = tiny_scan("lazy", 1);
        std::fs::write(root.join("catalog.toml"), "not toml [").unwrap();
        std::fs::write(root.join("frames/000.color.png"), "not a png").unwrap();
        let scan = Scan::open(&root).unwrap();
        let obs = scan.depth_observation(&scan.frames[0]).unwrap();
        assert!(obs.color.is_none());
        assert!(scan.observation(&scan.frames[0]).is_err());
        assert!(scan.read_catalog().is_err());
        std::fs::remove_dir_all(root).ok();
    }

    #[test]
    fn integer_depth_npy_is_refused_by_its_descr() {
        let root = tiny_scan("npyint", 1);
        let f = root.join("frames");
        std::fs::remove_file(f.join("000.depth.png")).unwrap();
        let p = f.join("000.depth.npy");
        npy::write(&p, &[3, 4], &[500u16; 12]).unwrap();
        let scan = Scan::open(&root).unwrap();
        let e = scan.observation(&scan.frames[0]).unwrap_err().to_string();
        assert!(
            e.contains("000.depth.npy") && e.contains("descr") && e.contains("<u2"),
            "{e}"
        );
        npy::write(&p, &[3, 4], &[5u8; 12]).unwrap();
        let e = scan.observation(&scan.frames[0]).unwrap_err().to_string();
        assert!(e.contains("|u1"), "{e}");
        npy::write(&p, &[3, 4], &[0.5f32; 12]).unwrap();
        assert!(scan.observation(&scan.frames[0]).is_ok());
        std::fs::remove_dir_all(root).ok();
    }

    #[test]
    fn depth_npy_bytes_parse_as_the_file_reads() {
        let dir = std::env::temp_dir().join(format!("fusebot-npybytes-{}", std::process::id()));
        let p = dir.join("000.depth.npy");
        let values = [0.5f32, f32::NAN, -1.0, 0.0, 1.25, 2.0];
        npy::write(&p, &[2, 3], &values).unwrap();
        let bytes = std::fs::read(&p).unwrap();
        let parsed = parse_depth_npy(&p, &bytes, None).unwrap();
        assert_eq!(parsed, read_depth_npy(&p).unwrap());
        assert_eq!(parsed.as_slice(), &[0.5, 0.0, 0.0, 0.0, 1.25, 2.0]);
        let e = parse_depth_npy(&p, &npy::encode(&[2, 3], &[1u16; 6]), None)
            .unwrap_err()
            .to_string();
        assert!(e.contains("000.depth.npy") && e.contains("<u2"), "{e}");
        std::fs::remove_dir_all(dir).ok();
    }

    #[test]
    fn a_depth_image_of_the_wrong_size_is_refused_before_decoding() {
        let root = tiny_scan("size", 1);
        // A header declaring 8000×6000 with no pixel data: only the header check can name it.
        let p = root.join("frames/000.depth.png");
        std::fs::write(
            &p,
            super::super::png_image::tests::header_only_png(
                8000,
                6000,
                png::BitDepth::Sixteen,
                png::ColorType::Grayscale,
            ),
        )
        .unwrap();
        let scan = Scan::open(&root).unwrap();
        let e = scan.observation(&scan.frames[0]).unwrap_err().to_string();
        assert!(
            e.contains("intrinsics.json") && e.contains("width") && e.contains("8000×6000"),
            "{e}"
        );
        std::fs::remove_dir_all(root).ok();
    }

    #[test]
    fn a_grid_over_the_byte_budget_names_the_resolution() {
        let root = tiny_scan("bytes", 1);
        std::fs::write(
            root.join("scan.toml"),
            "[workspace]\nmin = [0, 0, 0]\nmax = [1, 1, 1]\nresolution = 0.001\n",
        )
        .unwrap();
        let scan = Scan::open(&root).unwrap();
        let e = scan.check_grid_bytes(4).unwrap_err().to_string();
        assert!(
            e.contains("scan.toml") && e.contains("workspace.resolution") && e.contains("0.001"),
            "{e}"
        );
        std::fs::remove_dir_all(root).ok();
    }
}
