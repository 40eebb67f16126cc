//! `fusebot import-bag` end to end: bags written in the test with the MCAP writer, imported,
//! then read by the other commands.

mod common;
use common::{fresh_dir, fusebot};

use fusebot_core::io::Scan;
use fusebot_core::io::bag::example::{ExampleRecording, example_recording, scan_files};
use fusebot_core::io::bag::writer::BagCompression;
use std::path::{Path, PathBuf};
use std::process::Output;

const TEMPLATE: &str = "[workspace]\nmin = [-0.3, -0.3, 0.0]\nmax = [0.4, 0.3, 0.3]\nresolution = 0.02\n\n[target]\ndims_m = [0.1, 0.06, 0.05]\n";

/// A fresh directory holding `run.mcap` (the recording) and `template.toml`.
fn bag_dir(name: &str, rec: &ExampleRecording, compression: BagCompression) -> PathBuf {
    let dir = fresh_dir(name);
    std::fs::write(dir.join("run.mcap"), rec.to_mcap(compression).unwrap()).unwrap();
    std::fs::write(dir.join("template.toml"), TEMPLATE).unwrap();
    dir
}

fn import(dir: &Path, bag: &Path, extra: &[&str]) -> Output {
    let template = dir.join("template.toml");
    let out = dir.join("scan");
    let mut args = vec![
        "import-bag",
        bag.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--scan-toml",
        template.to_str().unwrap(),
    ];
    args.extend(extra);
    fusebot(&args)
}

fn text(o: &Output) -> String {
    format!(
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

/// Without `--scan-toml` the import still gives a scan: a default workspace under the cameras,
/// no target, and a warning that says so.
#[test]
fn a_bag_imported_without_a_template_gets_a_default_workspace_under_the_cameras() {
    let dir = bag_dir("no-template", &example_recording(), BagCompression::None);
    let out = dir.join("scan");
    let o = fusebot(&[
        "import-bag",
        dir.join("run.mcap").to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(
        stderr.contains("no --scan-toml") && stderr.contains("no [target]"),
        "{stderr}"
    );
    let scan = Scan::open(&out).unwrap();
    assert_eq!(scan.frames.len(), 4);
    assert_eq!(scan.config.target, None);
    let (lo, hi) = (scan.config.workspace.min(), scan.config.workspace.max());
    assert!(
        (hi[0] - lo[0] - 0.8).abs() < 0.03 && lo[2] == 0.0,
        "{lo:?} {hi:?}"
    );
    let vis = dir.join("vis.npy");
    let o = fusebot(&["map", out.to_str().unwrap(), "--out", vis.to_str().unwrap()]);
    assert!(o.status.success(), "{}", text(&o));
}

#[test]
fn an_imported_bag_is_a_scan_that_map_localize_and_segment_read() {
    let dir = bag_dir("ok", &example_recording(), BagCompression::Zstd);
    let o = import(&dir, &dir.join("run.mcap"), &[]);
    assert!(o.status.success(), "{}", text(&o));
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(
        stdout.contains("4 frames (of 4 depth messages), 3 with colour, 3 RFID reads")
            && stdout.contains("poses of `camera_depth_optical_frame` in `world`"),
        "{stdout}"
    );
    // The frame without colour is reported on stderr.
    assert!(String::from_utf8_lossy(&o.stderr).contains("warning: 1 of 4 frames"));
    let scan = dir.join("scan");
    assert_eq!(Scan::open(&scan).unwrap().frames.len(), 4);
    let s = scan.to_str().unwrap();
    let vis = dir.join("vis.npy");
    let o = fusebot(&["map", s, "--out", vis.to_str().unwrap()]);
    assert!(o.status.success(), "{}", text(&o));
    let o = fusebot(&[
        "localize",
        s,
        "--out",
        dir.join("tags.json").to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", text(&o));
    assert!(text(&o).contains("3 reads"), "{}", text(&o));
    let labels = dir.join("labels.png");
    let o = fusebot(&[
        "segment",
        s,
        "--frame",
        "0",
        "--out",
        labels.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", text(&o));
    std::fs::remove_dir_all(dir).ok();
}

#[test]
fn a_rosbag2_directory_with_one_mcap_file_is_read_and_flags_apply() {
    let dir = bag_dir("dir", &example_recording(), BagCompression::Lz4);
    let bag = dir.join("rosbag2_2026_12_17");
    std::fs::create_dir(&bag).unwrap();
    std::fs::rename(dir.join("run.mcap"), bag.join("rosbag2_2026_12_17_0.mcap")).unwrap();
    std::fs::write(
        bag.join("metadata.yaml"),
        "rosbag2_bagfile_information: {}\n",
    )
    .unwrap();
    let o = import(
        &dir,
        &bag,
        &[
            "--every",
            "2",
            "--no-color",
            "--no-rfid",
            "--world-frame",
            "base_link",
        ],
    );
    assert!(o.status.success(), "{}", text(&o));
    assert!(
        text(&o).contains("2 frames (of 4 depth messages), 0 with colour, 0 RFID reads")
            && text(&o).contains("in `base_link`"),
        "{}",
        text(&o)
    );
    assert!(!dir.join("scan/rfid.csv").exists());
    assert!(!dir.join("scan/frames/000.color.png").exists());
    // A second import over it needs --force; with it, the old scan's extra frames go.
    let o = import(&dir, &bag, &[]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("not empty"), "{}", text(&o));
    let o = import(&dir, &bag, &["--force", "--every", "3"]);
    assert!(o.status.success(), "{}", text(&o));
    assert_eq!(Scan::open(dir.join("scan")).unwrap().frames.len(), 2);
    assert!(!dir.join("scan/frames/002.depth.png").exists());
    std::fs::remove_dir_all(dir).ok();
}

#[test]
fn bad_bags_and_arguments_exit_2_naming_what_is_at_fault() {
    let expect_2 = |o: &Output, needles: &[&str]| {
        assert_eq!(o.status.code(), Some(2), "{}", text(o));
        let stderr = String::from_utf8_lossy(&o.stderr);
        for n in needles {
            assert!(stderr.contains(n), "{n:?} not in {stderr}");
        }
    };
    // A depth image in an encoding the importer does not read.
    let mut rec = example_recording();
    rec.edit_images("/camera/camera/depth/image_rect_raw", |i| {
        i.encoding = "bgr8".into()
    })
    .unwrap();
    let dir = bag_dir("encoding", &rec, BagCompression::None);
    expect_2(
        &import(&dir, &dir.join("run.mcap"), &[]),
        &[
            "run.mcap",
            "/camera/camera/depth/image_rect_raw",
            "field `encoding` = \"bgr8\"",
        ],
    );
    assert!(!dir.join("scan").exists());

    // A tf tree cut between the arm and the camera.
    let mut rec = example_recording();
    rec.edit_transforms("/tf_static", |tf| {
        tf.transforms.retain(|t| t.child_frame_id != "camera_link")
    })
    .unwrap();
    let dir = bag_dir("chain", &rec, BagCompression::None);
    expect_2(
        &import(&dir, &dir.join("run.mcap"), &["--world-frame", "world"]),
        &[
            "no chain of transforms joins `world` and `camera_depth_optical_frame`",
            "root `camera_link`",
        ],
    );

    // Arguments: a template without [workspace], a missing bag, an input as output (no
    // template at all is a default workspace: its own test above).
    let dir = bag_dir("args", &example_recording(), BagCompression::None);
    let bag = dir.join("run.mcap");
    std::fs::write(
        dir.join("template.toml"),
        "[target]\ndims_m = [0.1, 0.1, 0.1]\n",
    )
    .unwrap();
    expect_2(&import(&dir, &bag, &[]), &["template.toml", "workspace"]);
    std::fs::write(dir.join("template.toml"), TEMPLATE).unwrap();
    expect_2(&import(&dir, &dir.join("none.mcap"), &[]), &["none.mcap"]);
    std::fs::write(dir.join("not.mcap"), "not a bag").unwrap();
    expect_2(
        &import(&dir, &dir.join("not.mcap"), &[]),
        &["not.mcap", "not a readable MCAP file"],
    );
    // The template as the new scan's scan.toml: refused, the template kept.
    std::fs::create_dir(dir.join("scan")).unwrap();
    std::fs::copy(dir.join("template.toml"), dir.join("scan/scan.toml")).unwrap();
    let tpl = dir.join("scan/scan.toml");
    let o = fusebot(&[
        "import-bag",
        bag.to_str().unwrap(),
        "--out",
        dir.join("scan").to_str().unwrap(),
        "--scan-toml",
        tpl.to_str().unwrap(),
        "--force",
    ]);
    expect_2(&o, &["an input of this command"]);
    assert_eq!(std::fs::read_to_string(&tpl).unwrap(), TEMPLATE);
    assert!(!dir.join("scan/frames").exists());
    std::fs::remove_dir_all(dir).ok();
}

/// A bag `ros2 bag record --max-bag-size` split into two files (tf in the first, the images
/// split between them) imports as the one file it was split from; a listed file that is gone
/// is named.
#[test]
fn a_split_rosbag2_directory_is_read_whole() {
    use fusebot_core::io::bag::writer::rosbag2_metadata_yaml;
    let rec = example_recording();
    let dir = bag_dir("split", &rec, BagCompression::Zstd);
    let o = import(&dir, &dir.join("run.mcap"), &[]);
    assert!(o.status.success(), "{}", text(&o));
    std::fs::rename(dir.join("scan"), dir.join("whole")).unwrap();
    let bag = dir.join("run");
    std::fs::create_dir(&bag).unwrap();
    // Split after the second depth frame: every transform is logged before it but one.
    let third = rec
        .messages
        .iter()
        .filter(|m| m.topic == "/camera/camera/depth/image_rect_raw")
        .nth(2)
        .unwrap()
        .log_time_ns;
    let parts = rec
        .to_split_mcap(BagCompression::Lz4, 2, |m| {
            usize::from(m.log_time_ns >= third)
        })
        .unwrap();
    for (k, bytes) in parts.iter().enumerate() {
        std::fs::write(bag.join(format!("run_{k}.mcap")), bytes).unwrap();
    }
    std::fs::write(
        bag.join("metadata.yaml"),
        rosbag2_metadata_yaml(&["run_0.mcap", "run_1.mcap"]),
    )
    .unwrap();
    let o = import(&dir, &bag, &[]);
    assert!(o.status.success(), "{}", text(&o));
    assert!(
        text(&o).contains("4 frames (of 4 depth messages in 2 files), 3 with colour, 3 RFID reads"),
        "{}",
        text(&o)
    );
    assert_eq!(Scan::open(dir.join("scan")).unwrap().frames.len(), 4);
    assert_eq!(
        scan_files(&dir.join("scan")).unwrap(),
        scan_files(&dir.join("whole")).unwrap()
    );
    // The second file gone: exit 2, naming it and the metadata that lists it.
    std::fs::remove_file(bag.join("run_1.mcap")).unwrap();
    let o = import(&dir, &bag, &["--force"]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(
        text(&o).contains("run_1.mcap") && text(&o).contains("metadata.yaml"),
        "{}",
        text(&o)
    );
    std::fs::remove_dir_all(dir).ok();
}
