//! A ROS 2 bag to a scan directory (`fusebot import-bag`).
//!
//! The bag is read twice, message by message, so memory holds one image at a time (plus the
//! transforms, camera infos and RFID reads, which are small). A split bag's files
//! ([`BagFiles`]) are read one after another as one sequence of messages, and everything whose
//! order matters is ordered by time, so neither the order of the messages in a file nor where
//! the bag was split changes the scan:
//!
//! 1. every message of the topics read is decoded and checked (encodings, sizes, the tf tree);
//!    depth frames are ordered by their header stamp (then log time, then place in the
//!    sequence, so an unsorted bag gives the same scan), transforms and RFID reads by log time
//!    (then place), the camera info is the earliest logged; each frame's camera pose
//!    `T_world_camera` is looked up
//!    in the tf tree at its stamp, and each frame is given the colour image nearest in stamp
//!    (within [`ImportOptions::color_max_offset_s`]);
//! 2. the depth and colour pixels of the frames kept are converted and staged into the output
//!    set, with the poses, `intrinsics.json`, `scan.toml` and `rfid.csv`.
//!
//! Nothing is written before the whole bag has been checked, and nothing appears in the scan
//! directory before [`Outputs::commit`].
//!
//! Frames: ROS optical frames (`*_optical_frame`, REP 103) are OpenCV's camera frame (x right,
//! y down, z forward), the project's camera frame, so the pose of an image's `header.frame_id`
//! in the world frame is `T_world_camera` as it is; no axes are swapped. An image whose
//! `frame_id` does not end in `_optical_frame` is imported the same way, with a warning (a
//! body frame such as `camera_link`, x forward and z up, would give wrong poses).

use super::error::{BagError, FieldError};
use super::files::BagFiles;
use super::images::{self, IMPORTED_DEPTH_SCALE};
use super::messages::{CameraInfo, Image, Stamp, TfMessage, schema, string_data};
use super::rfid::reads_of_message;
use super::template::ScanTemplate;
use super::tf::TransformBuffer;
use crate::geometry::{CameraPose, Intrinsics};
use crate::io::Outputs;
use crate::io::intrinsics::intrinsics_json;
use crate::io::limits::{MAX_BINARY_BYTES, MAX_RFID_ROWS};
use crate::io::png_image::{gray16_png_bytes, rgb_png_bytes};
use crate::io::pose::pose_json;
use crate::io::rfid_csv::rfid_csv_text;
use crate::rf::RfidRead;
use std::collections::{BTreeMap, HashMap};
use std::path::{Path, PathBuf};

/// The RealSense ROS 2 driver's depth topic (`realsense2_camera`, camera `camera` in
/// namespace `camera`).
pub const DEFAULT_DEPTH_TOPIC: &str = "/camera/camera/depth/image_rect_raw";
/// The RealSense ROS 2 driver's depth camera info topic.
pub const DEFAULT_CAMERA_INFO_TOPIC: &str = "/camera/camera/depth/camera_info";
/// The RealSense ROS 2 driver's colour topic.
pub const DEFAULT_COLOR_TOPIC: &str = "/camera/camera/color/image_raw";
/// The RFID reads topic (`std_msgs/msg/String`, see [`super::rfid`]).
pub const DEFAULT_RFID_TOPIC: &str = "/rfid/reads";
/// The dynamic transforms.
pub const TF_TOPIC: &str = "/tf";
/// The static transforms.
pub const TF_STATIC_TOPIC: &str = "/tf_static";
/// How far a colour image's stamp may be from its depth frame's, seconds (under the 33 ms
/// between frames at 30 Hz).
pub const DEFAULT_COLOR_MAX_OFFSET_S: f64 = 0.02;
/// The largest MCAP record (or chunk, compressed or not) read, bytes.
pub const MAX_BAG_RECORD_BYTES: u64 = MAX_BINARY_BYTES;

/// What to read from the bag.
#[derive(Debug, Clone, PartialEq)]
pub struct ImportOptions {
    /// Depth images (`sensor_msgs/msg/Image`: `16UC1`, `mono16` or `32FC1`).
    pub depth_topic: String,
    /// The depth camera's `sensor_msgs/msg/CameraInfo`.
    pub camera_info_topic: String,
    /// Colour images registered to depth (`rgb8` or `bgr8`); `None` reads none.
    pub color_topic: Option<String>,
    /// RFID reads (`std_msgs/msg/String`); `None` reads none.
    pub rfid_topic: Option<String>,
    /// The world frame of the poses; `None`: the root of the first depth frame's tf tree.
    pub world_frame: Option<String>,
    /// How far a colour image's stamp may be from its depth frame's, seconds.
    pub color_max_offset_s: f64,
    /// Keep every `every`-th depth frame (1: all), counted in stamp order from the first.
    pub every: usize,
}

impl Default for ImportOptions {
    /// The RealSense driver's topics, colour and RFID included, the root frame as world.
    fn default() -> Self {
        Self {
            depth_topic: DEFAULT_DEPTH_TOPIC.into(),
            camera_info_topic: DEFAULT_CAMERA_INFO_TOPIC.into(),
            color_topic: Some(DEFAULT_COLOR_TOPIC.into()),
            rfid_topic: Some(DEFAULT_RFID_TOPIC.into()),
            world_frame: None,
            color_max_offset_s: DEFAULT_COLOR_MAX_OFFSET_S,
            every: 1,
        }
    }
}

/// What an import wrote.
#[derive(Debug, Clone, PartialEq)]
pub struct ImportReport {
    /// Depth frames written.
    pub frames: usize,
    /// Depth messages in the bag.
    pub depth_messages: usize,
    /// Frames written with a colour image.
    pub color_frames: usize,
    /// RFID reads written to `rfid.csv`.
    pub rfid_reads: usize,
    /// The world frame of the poses.
    pub world_frame: String,
    /// The first frame's camera frame (`header.frame_id`).
    pub camera_frame: String,
    /// The first and last frames' stamps.
    pub stamps: (Stamp, Stamp),
    /// Things worth knowing that did not stop the import.
    pub warnings: Vec<String>,
}

/// One image message's metadata, from the first pass.
#[derive(Debug, Clone)]
struct ImageMeta {
    /// Index in the bag's sequence of messages (its files one after another).
    index: usize,
    /// Which of the bag's files holds it.
    file: usize,
    log_time: Stamp,
    stamp: Stamp,
    frame_id: String,
    width: u32,
    height: u32,
}

impl ImageMeta {
    fn of(at: MessageAt, log_time: Stamp, image: &Image<'_>) -> Self {
        Self {
            index: at.index,
            file: at.file,
            log_time,
            stamp: image.header.stamp,
            frame_id: image.header.frame_id.clone(),
            width: image.width,
            height: image.height,
        }
    }
}

/// What the first pass gathers.
#[derive(Debug, Default)]
struct Gathered {
    depth: Vec<ImageMeta>,
    color: Vec<ImageMeta>,
    /// The earliest logged camera info (the first of those logged at once), its log time
    /// and place.
    info: Option<(Stamp, MessageAt, CameraInfo)>,
    /// (log time, where, static, message).
    tf: Vec<(Stamp, MessageAt, bool, TfMessage)>,
    /// (log time, index, reads).
    rfid: Vec<(Stamp, usize, Vec<RfidRead>)>,
    /// Every topic: (schema name, messages).
    topics: BTreeMap<String, (String, usize)>,
}

/// One depth frame to write.
#[derive(Debug, Clone)]
struct Frame {
    depth: ImageMeta,
    pose: CameraPose,
    /// Sequence index of its colour image.
    color: Option<usize>,
}

/// Where a message is: its index in the bag's sequence of messages and the file holding it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct MessageAt {
    index: usize,
    file: usize,
}

/// Reads the files of `files` (see [`BagFiles::locate`]), stages the scan directory `root`
/// into `out` (see the module documentation) and reports what it holds. Nothing is renamed
/// into place: the caller commits `out`, which should protect the bag's files.
pub fn stage_import(
    out: &mut Outputs,
    files: &BagFiles,
    template: Option<&ScanTemplate>,
    root: &Path,
    options: &ImportOptions,
) -> Result<ImportReport, BagError> {
    let mut warnings = Vec::new();
    let bag = files.path.as_path();
    let g = gather(files, options)?;
    let missing = |topic: &str, what: &str| BagError::MissingTopic {
        path: bag.to_owned(),
        topic: topic.to_owned(),
        what: what.to_owned(),
        topics: topic_list(&g.topics),
    };
    if g.depth.is_empty() {
        return Err(missing(
            &options.depth_topic,
            "depth images, sensor_msgs/msg/Image",
        ));
    }
    let Some((info_log_time, info_place, info)) = &g.info else {
        return Err(missing(
            &options.camera_info_topic,
            "the depth camera's sensor_msgs/msg/CameraInfo",
        ));
    };
    let info_file = files.file(info_place.file);
    let info_error =
        |error| BagError::message(info_file, &options.camera_info_topic, *info_log_time, error);
    let intrinsics = intrinsics_of(info, &mut warnings).map_err(info_error)?;

    let tf = transform_buffer(files, g.tf)?;
    if tf.is_empty() {
        return Err(missing(
            TF_TOPIC,
            "the camera poses: tf2_msgs/msg/TFMessage on /tf or /tf_static",
        ));
    }
    let mut depth = g.depth;
    let depth_messages = depth.len();
    depth.sort_by_key(|d| (d.stamp, d.log_time, d.index));
    let depth: Vec<ImageMeta> = depth.into_iter().step_by(options.every.max(1)).collect();
    check_sizes(files, options, &depth, &intrinsics)?;
    let camera_frame = depth[0].frame_id.clone();
    let world_frame = match &options.world_frame {
        Some(w) => w.clone(),
        None => tf
            .root_of(&camera_frame)
            .map_err(|source| pose_error(bag, options, &depth[0], 0, None, source))?,
    };
    warnings.extend(optical_frame_warnings(&depth));
    let mut color = g.color;
    color.sort_by_key(|c| (c.stamp, c.log_time, c.index));
    let frames = posed_frames(files, options, &tf, &world_frame, depth, &color)?;
    let color_frames = frames.iter().filter(|f| f.color.is_some()).count();
    if let Some(topic) = &options.color_topic
        && !color.is_empty()
        && color_frames < frames.len()
    {
        warnings.push(format!(
            "{} of {} frames have no colour image on `{topic}` within {} s of their stamp",
            frames.len() - color_frames,
            frames.len(),
            options.color_max_offset_s
        ));
    }
    let reads = rfid_reads(bag, options, g.rfid)?;
    let default_template;
    let template = match template {
        Some(t) => t,
        None => {
            let n = frames.len() as f64;
            let (sx, sy) = frames.iter().fold((0.0, 0.0), |(x, y), f| {
                let c = f.pose.centre_world();
                (x + c.x, y + c.y)
            });
            default_template = ScanTemplate::default_around([sx / n, sy / n])?;
            let w = &default_template.config.workspace;
            warnings.push(format!(
                "no --scan-toml: scan.toml gets a {:?} m workspace from {} to {} (world frame `{world_frame}`), centred under the cameras, and no [target]; edit it or import again with --scan-toml",
                super::template::DEFAULT_WORKSPACE_SIZE_M,
                millimetres(w.min()),
                millimetres(w.max()),
            ));
            &default_template
        }
    };
    if let Some(scale) = template.replaced_depth_scale() {
        warnings.push(format!(
            "{}: camera.depth_scale = {scale} is replaced by {IMPORTED_DEPTH_SCALE} (the imported depth PNGs are in millimetres)",
            template.path.display()
        ));
    }

    write_frames(out, files, root, options, &frames)?;
    let what = "a scan file";
    out.put(
        &root.join("scan.toml"),
        what,
        template.imported_scan_toml()?.as_bytes(),
    )?;
    out.put(
        &root.join("intrinsics.json"),
        what,
        intrinsics_json(&intrinsics).as_bytes(),
    )?;
    if !reads.is_empty() {
        out.put(
            &root.join("rfid.csv"),
            what,
            rfid_csv_text(&reads).as_bytes(),
        )?;
    }
    Ok(ImportReport {
        frames: frames.len(),
        depth_messages,
        color_frames,
        rfid_reads: reads.len(),
        world_frame,
        camera_frame,
        stamps: (
            frames[0].depth.stamp,
            frames.last().expect("at least one frame").depth.stamp,
        ),
        warnings,
    })
}

/// Reads `bag` (an MCAP file, or a rosbag2 directory of one or more: [`BagFiles::locate`])
/// into the scan directory `root` ([`stage_import`]) and commits it: every file appears at
/// once, or none. `root`'s other files are left as they are.
pub fn import_bag(
    bag: &Path,
    template: Option<&ScanTemplate>,
    root: &Path,
    options: &ImportOptions,
) -> Result<ImportReport, BagError> {
    let files = BagFiles::locate(bag)?;
    let mut out = Outputs::protecting(files.inputs().chain(template.map(|t| t.path.as_path())));
    let report = stage_import(&mut out, &files, template, root, options)?;
    out.commit()?;
    Ok(report)
}

/// A point as `[x, y, z]` in metres to the millimetre, for messages.
fn millimetres(p: [f64; 3]) -> String {
    format!("[{:.3}, {:.3}, {:.3}]", p[0], p[1], p[2])
}

/// Refuses depth frames whose size is not the camera info's.
fn check_sizes(
    files: &BagFiles,
    options: &ImportOptions,
    depth: &[ImageMeta],
    intrinsics: &Intrinsics,
) -> Result<(), BagError> {
    for d in depth {
        let (field, value, other) = if d.width as usize != intrinsics.width {
            ("width", d.width, intrinsics.width)
        } else if d.height as usize != intrinsics.height {
            ("height", d.height, intrinsics.height)
        } else {
            continue;
        };
        return Err(BagError::message(
            files.file(d.file),
            &options.depth_topic,
            d.log_time,
            FieldError::new(
                field,
                value,
                format!(
                    "the camera info on `{}` says {field} {other}: the depth images and their camera info must agree",
                    options.camera_info_topic
                ),
            ),
        ));
    }
    Ok(())
}

/// A warning for each depth `frame_id` that is not named as an optical frame.
fn optical_frame_warnings(depth: &[ImageMeta]) -> Vec<String> {
    let mut odd: Vec<&str> = depth
        .iter()
        .map(|d| d.frame_id.as_str())
        .filter(|f| !f.ends_with("_optical_frame"))
        .collect();
    odd.sort_unstable();
    odd.dedup();
    odd.into_iter()
        .map(|f| format!(
            "depth frame_id `{f}` is not an optical frame (`*_optical_frame`): its pose is taken as OpenCV's camera frame (x right, y down, z forward)"
        ))
        .collect()
}

/// The frames to write, numbered in `depth`'s order: each with its camera pose in
/// `world_frame` at its stamp and the colour image nearest in stamp (`color` sorted by stamp).
fn posed_frames(
    files: &BagFiles,
    options: &ImportOptions,
    tf: &TransformBuffer,
    world_frame: &str,
    depth: Vec<ImageMeta>,
    color: &[ImageMeta],
) -> Result<Vec<Frame>, BagError> {
    let max_offset = (options.color_max_offset_s.max(0.0) * 1e9).round() as i64;
    let mut frames = Vec::with_capacity(depth.len());
    for (n, d) in depth.into_iter().enumerate() {
        let pose = tf
            .lookup(world_frame, &d.frame_id, d.stamp)
            .map_err(|source| pose_error(&files.path, options, &d, n, Some(world_frame), source))?;
        let color = nearest(color, d.stamp, max_offset)
            .map(|c| check_registered(files, options, c, &d).map(|()| c.index))
            .transpose()?;
        frames.push(Frame {
            depth: d,
            pose: CameraPose::from_isometry(pose),
            color,
        });
    }
    Ok(frames)
}

/// Every RFID read in log-time order (file order among equal times), at most
/// [`MAX_RFID_ROWS`].
fn rfid_reads(
    bag: &Path,
    options: &ImportOptions,
    mut messages: Vec<(Stamp, usize, Vec<RfidRead>)>,
) -> Result<Vec<RfidRead>, BagError> {
    messages.sort_by_key(|(log_time, index, _)| (*log_time, *index));
    let reads: Vec<RfidRead> = messages.into_iter().flat_map(|(_, _, r)| r).collect();
    if reads.len() > MAX_RFID_ROWS {
        return Err(BagError::topic(
            bag,
            options.rfid_topic.as_deref().unwrap_or_default(),
            FieldError::new(
                "data",
                format!("{} reads", reads.len()),
                format!("more than the {MAX_RFID_ROWS} rows rfid.csv may hold"),
            ),
        ));
    }
    Ok(reads)
}

fn pose_error(
    bag: &Path,
    options: &ImportOptions,
    d: &ImageMeta,
    frame: usize,
    world_frame: Option<&str>,
    source: super::tf::TfError,
) -> BagError {
    BagError::Pose {
        path: bag.to_owned(),
        topic: options.depth_topic.clone(),
        frame,
        stamp: d.stamp,
        camera_frame: d.frame_id.clone(),
        world_frame: world_frame.map(str::to_owned),
        source: Box::new(source),
    }
}

/// The colour image nearest in stamp to `stamp`, within `max_offset` nanoseconds (the earlier
/// of two as near).
fn nearest(color: &[ImageMeta], stamp: Stamp, max_offset: i64) -> Option<&ImageMeta> {
    let i = color.partition_point(|c| c.stamp < stamp);
    let candidates = [i.checked_sub(1).and_then(|j| color.get(j)), color.get(i)];
    candidates
        .into_iter()
        .flatten()
        .map(|c| (c.stamp.0.abs_diff(stamp.0), c))
        .filter(|(offset, _)| *offset <= max_offset.unsigned_abs())
        .min_by_key(|(offset, _)| *offset)
        .map(|(_, c)| c)
}

/// Refuses a colour image that is not registered to its depth frame: another optical frame,
/// or another size.
fn check_registered(
    files: &BagFiles,
    options: &ImportOptions,
    c: &ImageMeta,
    d: &ImageMeta,
) -> Result<(), BagError> {
    const HINT: &str = "colour must be registered to depth: record the driver's aligned depth (align_depth.enable:=true) and import it with --depth-topic /camera/camera/aligned_depth_to_color/image_raw --camera-info-topic /camera/camera/aligned_depth_to_color/camera_info, or leave colour out with --no-color";
    let error = if c.frame_id != d.frame_id {
        Some(FieldError::new(
            "header.frame_id",
            format!("{:?}", c.frame_id),
            format!(
                "the depth frame at {} is in `{}`; {HINT}",
                d.stamp, d.frame_id
            ),
        ))
    } else if (c.width, c.height) != (d.width, d.height) {
        Some(FieldError::new(
            "width × height",
            format!("{}×{}", c.width, c.height),
            format!("the depth images are {}×{}; {HINT}", d.width, d.height),
        ))
    } else {
        None
    };
    match error {
        None => Ok(()),
        Some(error) => Err(BagError::message(
            files.file(c.file),
            options.color_topic.as_deref().unwrap_or_default(),
            c.log_time,
            error,
        )),
    }
}

/// The bag's topics with their types and message counts, for an error message.
fn topic_list(topics: &BTreeMap<String, (String, usize)>) -> String {
    if topics.is_empty() {
        return "none (the bag holds no messages)".into();
    }
    topics
        .iter()
        .map(|(t, (schema, n))| format!("`{t}` ({schema}, {n} messages)"))
        .collect::<Vec<_>>()
        .join(", ")
}

/// Calls `each(at, message)` on every message of the bag: its files one after another (in
/// [`BagFiles::files`]' order), each in file order; `at.index` counts across files.
fn for_each_message(
    files: &BagFiles,
    mut each: impl FnMut(MessageAt, &mcap::Message<'_>) -> Result<(), BagError>,
) -> Result<(), BagError> {
    let mut index = 0;
    for (file, path) in files.files.iter().enumerate() {
        let io = |source| BagError::Io {
            path: path.to_owned(),
            source,
        };
        let meta = std::fs::metadata(path).map_err(io)?;
        if !meta.is_file() {
            return Err(BagError::Scan(crate::io::ScanError::field(
                path,
                "file type",
                crate::io::error::file_kind(&meta),
                "the bag must be a regular MCAP file",
            )));
        }
        let reader = std::fs::File::open(path).map_err(io)?;
        let options = mcap::sans_io::LinearReaderOptions::default()
            .with_record_length_limit(MAX_BAG_RECORD_BYTES as usize)
            .with_prevalidate_chunk_crcs(true);
        let reader =
            mcap::io::MessageReader::new_with_options(std::io::BufReader::new(reader), options);
        for message in reader {
            let message = message.map_err(|source| BagError::Mcap {
                path: path.to_owned(),
                source: Box::new(source),
            })?;
            each(MessageAt { index, file }, &message)?;
            index += 1;
        }
    }
    Ok(())
}

/// A message's log time as a ROS time.
fn log_time(m: &mcap::Message<'_>) -> Stamp {
    Stamp(i64::try_from(m.log_time).unwrap_or(i64::MAX))
}

/// Checks that a topic's channel carries CDR messages of `expected` (`package/msg/Type`).
fn check_channel(bag: &Path, channel: &mcap::Channel<'_>, expected: &str) -> Result<(), BagError> {
    let error = |error| BagError::topic(bag, &channel.topic, error);
    if channel.message_encoding != "cdr" {
        return Err(error(FieldError::new(
            "message_encoding",
            format!("{:?}", channel.message_encoding),
            "expected \"cdr\", as rosbag2 records ROS 2 messages",
        )));
    }
    if let Some(s) = &channel.schema
        && s.name != expected
    {
        return Err(error(FieldError::new(
            "schema",
            format!("{:?}", s.name),
            format!("the importer reads {expected} on this topic"),
        )));
    }
    Ok(())
}

/// The first pass: decodes and checks every message of the topics read.
fn gather(files: &BagFiles, options: &ImportOptions) -> Result<Gathered, BagError> {
    let mut g = Gathered::default();
    let color_topic = options.color_topic.as_deref();
    let rfid_topic = options.rfid_topic.as_deref();
    for_each_message(files, |place, m| {
        let bag = files.file(place.file);
        let topic = m.channel.topic.as_str();
        let entry = g.topics.entry(topic.to_owned()).or_insert_with(|| {
            let schema = m
                .channel
                .schema
                .as_ref()
                .map_or("no schema", |s| s.name.as_str());
            (schema.to_owned(), 0)
        });
        entry.1 += 1;
        let log_time = log_time(m);
        let at = |error| BagError::message(bag, topic, log_time, error);
        let data = m.data.as_ref();
        if topic == options.depth_topic {
            check_channel(bag, &m.channel, schema::IMAGE)?;
            let image = Image::from_cdr(data).map_err(|e| at(e.into()))?;
            images::check_depth(&image).map_err(at)?;
            g.depth.push(ImageMeta::of(place, log_time, &image));
        } else if Some(topic) == color_topic {
            check_channel(bag, &m.channel, schema::IMAGE)?;
            let image = Image::from_cdr(data).map_err(|e| at(e.into()))?;
            images::check_color(&image).map_err(at)?;
            g.color.push(ImageMeta::of(place, log_time, &image));
        } else if topic == options.camera_info_topic {
            check_channel(bag, &m.channel, schema::CAMERA_INFO)?;
            let info = CameraInfo::from_cdr(data).map_err(|e| at(e.into()))?;
            match &g.info {
                None => g.info = Some((log_time, place, info)),
                Some((first_time, _, first)) => {
                    same_camera(first, &info).map_err(|mut e| {
                        e.reason =
                            format!("{} (the camera info at log time {first_time})", e.reason);
                        at(e)
                    })?;
                    if log_time < *first_time {
                        g.info = Some((log_time, place, info));
                    }
                }
            }
        } else if topic == TF_TOPIC || topic == TF_STATIC_TOPIC {
            check_channel(bag, &m.channel, schema::TF_MESSAGE)?;
            let tf = TfMessage::from_cdr(data).map_err(|e| at(e.into()))?;
            g.tf.push((log_time, place, topic == TF_STATIC_TOPIC, tf));
        } else if Some(topic) == rfid_topic {
            check_channel(bag, &m.channel, schema::STRING)?;
            let text = string_data(data).map_err(|e| at(e.into()))?;
            let reads = reads_of_message(text, log_time).map_err(at)?;
            g.rfid.push((log_time, place.index, reads));
        }
        Ok(())
    })?;
    Ok(g)
}

/// Refuses a camera info that describes another camera than `first`.
fn same_camera(first: &CameraInfo, other: &CameraInfo) -> Result<(), FieldError> {
    let differs = |field: String, a: f64, b: f64| {
        FieldError::new(
            field,
            b,
            format!(
                "differs from the first camera info's {a}: the depth camera's calibration changed during the recording"
            ),
        )
    };
    if other.width != first.width {
        return Err(differs(
            "width".into(),
            first.width as f64,
            other.width as f64,
        ));
    }
    if other.height != first.height {
        return Err(differs(
            "height".into(),
            first.height as f64,
            other.height as f64,
        ));
    }
    for (i, (a, b)) in first.k.iter().zip(&other.k).enumerate() {
        if a.to_bits() != b.to_bits() {
            return Err(differs(format!("k[{i}]"), *a, *b));
        }
    }
    Ok(())
}

/// The intrinsics of a camera info: `K`'s focal lengths and principal point. Distortion is
/// kept in `model` and `coeffs` (the first five) but not applied, as for every scan.
fn intrinsics_of(info: &CameraInfo, warnings: &mut Vec<String>) -> Result<Intrinsics, FieldError> {
    let k = info.k;
    for (field, n) in [("width", info.width), ("height", info.height)] {
        if n == 0 {
            return Err(FieldError::new(
                field,
                0,
                "the camera info must give the image size",
            ));
        }
    }
    for (i, name) in [(0, "fx"), (4, "fy")] {
        if !(k[i].is_finite() && k[i] > 0.0) {
            return Err(FieldError::new(
                format!("k[{i}]"),
                k[i],
                format!("{name} must be positive and finite (an uncalibrated camera has K = 0)"),
            ));
        }
    }
    for i in [2, 5] {
        if !k[i].is_finite() {
            return Err(FieldError::new(
                format!("k[{i}]"),
                k[i],
                "the principal point must be finite",
            ));
        }
    }
    if k[1] != 0.0 {
        return Err(FieldError::new(
            "k[1]",
            k[1],
            "the pinhole model has no skew; K[1] must be 0",
        ));
    }
    let mut intrinsics = Intrinsics::pinhole(
        info.width as usize,
        info.height as usize,
        k[0],
        k[4],
        k[2],
        k[5],
    );
    crate::io::png_image::check_image_limits(
        Path::new("camera info"),
        intrinsics.width,
        intrinsics.height,
    )
    .map_err(|e| {
        FieldError::new(
            "width × height",
            format!("{}×{}", info.width, info.height),
            e.to_string(),
        )
    })?;
    if info.d.iter().any(|&c| c != 0.0) {
        intrinsics.model = if info.distortion_model.is_empty() {
            "unknown".into()
        } else {
            info.distortion_model.clone()
        };
        for (c, d) in intrinsics.coeffs.iter_mut().zip(&info.d) {
            *c = *d;
        }
        warnings.push(format!(
            "the depth camera has {} distortion {:?}: kept in intrinsics.json, not applied (depth is read as undistorted)",
            intrinsics.model, info.d
        ));
    }
    Ok(intrinsics)
}

/// The tf tree of the bag: its transforms inserted in log-time order (file order among equal
/// times), so a later sample at an equal stamp wins whatever the bag's order.
fn transform_buffer(
    files: &BagFiles,
    mut messages: Vec<(Stamp, MessageAt, bool, TfMessage)>,
) -> Result<TransformBuffer, BagError> {
    messages.sort_by_key(|(log_time, at, ..)| (*log_time, at.index));
    let mut tf = TransformBuffer::new();
    for (log_time, at, is_static, message) in &messages {
        for (i, t) in message.transforms.iter().enumerate() {
            tf.insert(t, *is_static)
                .map_err(|source| BagError::Transform {
                    path: files.file(at.file).to_owned(),
                    topic: if *is_static {
                        TF_STATIC_TOPIC
                    } else {
                        TF_TOPIC
                    }
                    .to_owned(),
                    log_time: *log_time,
                    index: i,
                    source: Box::new(source),
                })?;
        }
    }
    Ok(tf)
}

/// The second pass: converts and stages each frame's depth and colour image and its pose.
fn write_frames(
    out: &mut Outputs,
    files: &BagFiles,
    root: &Path,
    options: &ImportOptions,
    frames: &[Frame],
) -> Result<(), BagError> {
    let depth_of: HashMap<usize, usize> = frames
        .iter()
        .enumerate()
        .map(|(n, f)| (f.depth.index, n))
        .collect();
    let mut color_of: HashMap<usize, Vec<usize>> = HashMap::new();
    for (n, f) in frames.iter().enumerate() {
        if let Some(c) = f.color {
            color_of.entry(c).or_default().push(n);
        }
    }
    let what = "a scan file";
    let mut written = 0;
    let changed = |path: &Path, index| BagError::Changed {
        path: path.to_owned(),
        index,
    };
    for_each_message(files, |place, m| {
        let index = place.index;
        let bag = files.file(place.file);
        let changed = |index| changed(bag, index);
        let depth = depth_of.get(&index);
        let color = color_of.get(&index);
        if depth.is_none() && color.is_none() {
            return Ok(());
        }
        let image = Image::from_cdr(m.data.as_ref()).map_err(|_| changed(index))?;
        let at = |error| BagError::message(bag, &m.channel.topic, log_time(m), error);
        if let Some(&n) = depth {
            let meta = &frames[n].depth;
            if m.channel.topic != options.depth_topic || image.header.stamp != meta.stamp {
                return Err(changed(index));
            }
            let mm = images::depth_millimetres(&image).map_err(at)?;
            let path = frame_path(root, n, "depth.png");
            let png = gray16_png_bytes(&path, image.width as usize, image.height as usize, &mm)?;
            out.put(&path, what, &png)?;
            written += 1;
        }
        if let Some(ns) = color {
            if options.color_topic.as_deref() != Some(m.channel.topic.as_str()) {
                return Err(changed(index));
            }
            let rgb = images::rgb(&image).map_err(at)?;
            for n in ns {
                let path = frame_path(root, *n, "color.png");
                let png = rgb_png_bytes(&path, &rgb)?;
                out.put(&path, what, &png)?;
            }
        }
        Ok(())
    })?;
    if written != frames.len() {
        return Err(changed(&files.path, frames.len()));
    }
    for (n, f) in frames.iter().enumerate() {
        let path = frame_path(root, n, "pose.json");
        out.put(&path, what, pose_json(&f.pose).as_bytes())?;
    }
    Ok(())
}

/// `root/frames/NNN.kind`.
fn frame_path(root: &Path, frame: usize, kind: &str) -> PathBuf {
    root.join("frames").join(format!("{frame:03}.{kind}"))
}
