//! `fusebot import-bag BAG.mcap --out SCAN --scan-toml TEMPLATE`: a ROS 2 bag (rosbag2's MCAP
//! storage) to a scan directory that every other command reads
//! (`fusebot_core::io::bag`; docs/formats.md, "ROS 2 bags in").

use super::example::{commit_scan, refuse_non_empty};
use crate::exit::BadInput;
use fusebot_core::io::Outputs;
use fusebot_core::io::bag::import::{
    DEFAULT_CAMERA_INFO_TOPIC, DEFAULT_COLOR_MAX_OFFSET_S, DEFAULT_COLOR_TOPIC,
    DEFAULT_DEPTH_TOPIC, DEFAULT_RFID_TOPIC,
};
use fusebot_core::io::bag::{BagFiles, ImportOptions, ScanTemplate, stage_import};
use std::path::PathBuf;

/// Arguments of `fusebot import-bag`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The bag: an MCAP file, or a rosbag2 directory (every file its metadata.yaml lists, in
    /// that order; without one, every *.mcap file in name order), read as one recording.
    pub bag: PathBuf,
    /// Output scan directory (created if missing; must be empty or absent unless --force).
    #[arg(long)]
    pub out: PathBuf,
    /// What a bag cannot tell: a scan.toml whose [workspace] (required), [camera] max_range,
    /// [target] and other tables are copied; [camera] depth_scale is set to 0.001. Without it:
    /// a 0.8 × 0.6 × 0.3 m workspace centred under the cameras, no [target] (with a warning).
    #[arg(long, value_name = "FILE")]
    pub scan_toml: Option<PathBuf>,
    /// Depth images (sensor_msgs/msg/Image: 16UC1 or mono16 millimetres, 32FC1 metres).
    #[arg(long, default_value = DEFAULT_DEPTH_TOPIC)]
    pub depth_topic: String,
    /// The depth camera's sensor_msgs/msg/CameraInfo (K gives intrinsics.json).
    #[arg(long, default_value = DEFAULT_CAMERA_INFO_TOPIC)]
    pub camera_info_topic: String,
    /// Colour images registered to depth (rgb8 or bgr8); absent from the bag: no colour.
    #[arg(long, default_value = DEFAULT_COLOR_TOPIC)]
    pub color_topic: String,
    /// Read no colour images.
    #[arg(long)]
    pub no_color: bool,
    /// RFID reads: std_msgs/msg/String, one rfid.csv row per line; absent: no rfid.csv.
    #[arg(long, default_value = DEFAULT_RFID_TOPIC)]
    pub rfid_topic: String,
    /// Read no RFID reads.
    #[arg(long)]
    pub no_rfid: bool,
    /// The frame of the poses (z up, the table top at z = 0); default: the root of the depth
    /// camera's tf tree.
    #[arg(long, value_name = "FRAME")]
    pub world_frame: Option<String>,
    /// How far a colour image's stamp may be from its depth frame's, seconds.
    #[arg(long, value_name = "SECONDS", default_value_t = DEFAULT_COLOR_MAX_OFFSET_S)]
    pub color_max_offset: f64,
    /// Keep every N-th depth frame, in stamp order from the first.
    #[arg(long, value_name = "N", default_value_t = 1,
          value_parser = clap::value_parser!(u32).range(1..))]
    pub every: u32,
    /// Write into a non-empty directory, replacing the scan there: its scan files are
    /// replaced, those of the old scan the new one lacks are removed, other files stay.
    #[arg(long)]
    pub force: bool,
}

/// Runs `fusebot import-bag`.
pub fn run(a: Args) -> anyhow::Result<()> {
    if !(a.color_max_offset.is_finite() && a.color_max_offset >= 0.0) {
        return Err(BadInput(format!(
            "--color-max-offset {}: expected a non-negative number of seconds",
            a.color_max_offset
        ))
        .into());
    }
    let bag = BagFiles::locate(&a.bag)?;
    refuse_non_empty(&a.out, a.force)?;
    let template = a.scan_toml.as_deref().map(ScanTemplate::read).transpose()?;
    let options = ImportOptions {
        depth_topic: a.depth_topic,
        camera_info_topic: a.camera_info_topic,
        color_topic: (!a.no_color).then_some(a.color_topic),
        rfid_topic: (!a.no_rfid).then_some(a.rfid_topic),
        world_frame: a.world_frame,
        color_max_offset_s: a.color_max_offset,
        every: a.every as usize,
    };
    let mut outputs = Outputs::protecting(bag.inputs().chain(a.scan_toml.as_deref()));
    let report = stage_import(&mut outputs, &bag, template.as_ref(), &a.out, &options)?;
    commit_scan(outputs, &a.out)?;
    for w in &report.warnings {
        eprintln!("fusebot: warning: {w}");
    }
    println!(
        "wrote {}: {} frames (of {} depth messages{}), {} with colour, {} RFID reads; poses of `{}` in `{}` from {} to {}",
        a.out.display(),
        report.frames,
        report.depth_messages,
        match bag.files.len() {
            1 => String::new(),
            n => format!(" in {n} files"),
        },
        report.color_frames,
        report.rfid_reads,
        report.camera_frame,
        report.world_frame,
        report.stamps.0,
        report.stamps.1
    );
    Ok(())
}
