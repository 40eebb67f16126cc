//! Imports of bags built in the test with the MCAP writer ([`super::example`]).

use super::example::{
    EXAMPLE_CAMERA_FRAME, ExampleRecording, RecordedMessage, example_depth_image, example_recording,
};
use super::messages::{Stamp, schema};
use super::writer::BagCompression;
use super::{BagError, ImportOptions, ScanTemplate, TfError, import_bag};
use crate::io::Scan;
use crate::io::png_image::read_gray16;
use crate::io::rfid_csv::read_rfid_csv;
use crate::rf::Measurement;
use std::path::{Path, PathBuf};

const DEPTH: &str = "/camera/camera/depth/image_rect_raw";
const COLOR: &str = "/camera/camera/color/image_raw";
const TEMPLATE: &str = "[workspace]\nmin = [-0.3, -0.3, 0.0]\nmax = [0.4, 0.3, 0.3]\nresolution = 0.02\n\n[target]\ndims_m = [0.1, 0.06, 0.05]\n";

fn temp_dir(name: &str) -> PathBuf {
    static N: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
    let d = std::env::temp_dir().join(format!(
        "fusebot-bag-{}-{}-{name}",
        std::process::id(),
        N.fetch_add(1, std::sync::atomic::Ordering::Relaxed)
    ));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Writes `rec` as a bag in a fresh directory and imports it into `DIR/scan`.
fn import(
    name: &str,
    rec: &ExampleRecording,
    compression: BagCompression,
    options: &ImportOptions,
) -> (PathBuf, Result<super::ImportReport, BagError>) {
    let dir = temp_dir(name);
    let bag = dir.join("run.mcap");
    std::fs::write(&bag, rec.to_mcap(compression).unwrap()).unwrap();
    let template = ScanTemplate::parse(&dir.join("template.toml"), TEMPLATE).unwrap();
    let root = dir.join("scan");
    let r = import_bag(&bag, Some(&template), &root, options);
    (root, r)
}

fn import_err(name: &str, rec: &ExampleRecording) -> String {
    let (root, r) = import(name, rec, BagCompression::None, &ImportOptions::default());
    let e = r.unwrap_err().to_string();
    assert!(!root.exists(), "a failed import wrote {}", root.display());
    e
}

/// `rec` imported from one uncompressed file: the scan directory and its files.
fn reference_scan(name: &str, rec: &ExampleRecording) -> (PathBuf, Vec<(String, Vec<u8>)>) {
    let (root, r) = import(name, rec, BagCompression::None, &ImportOptions::default());
    r.unwrap();
    let files = files(&root);
    (root, files)
}

/// Every file of a scan directory, by path relative to it, with its bytes.
fn files(root: &Path) -> Vec<(String, Vec<u8>)> {
    super::example::scan_files(root).unwrap()
}

#[test]
fn a_good_bag_becomes_a_scan_with_interpolated_poses_depth_colour_and_reads() {
    let rec = example_recording();
    let (root, r) = import(
        "good",
        &rec,
        BagCompression::None,
        &ImportOptions::default(),
    );
    let report = r.unwrap();
    assert_eq!(
        (report.frames, report.depth_messages, report.color_frames),
        (4, 4, 3)
    );
    assert_eq!(report.world_frame, "world");
    assert_eq!(report.camera_frame, EXAMPLE_CAMERA_FRAME);
    assert_eq!(report.rfid_reads, 3);
    assert_eq!(report.stamps, (rec.depth_stamps[0], rec.depth_stamps[3]));
    // The fourth frame has no colour within 20 ms: said, not refused.
    assert!(
        report.warnings.iter().any(|w| w.contains("1 of 4 frames")),
        "{:?}",
        report.warnings
    );

    let scan = Scan::open(&root).unwrap();
    assert_eq!(scan.config.depth_scale, 0.001);
    assert_eq!(scan.config.workspace.resolution(), 0.02);
    assert!(scan.config.target.is_some());
    assert_eq!(scan.intrinsics, rec.intrinsics);
    assert_eq!(scan.frames.len(), 4);
    for (n, f) in scan.frames.iter().enumerate() {
        let obs = scan.checked_observation(f).unwrap();
        let want = ExampleRecording::t_world_camera(rec.depth_stamps[n]);
        let got = obs.pose.isometry();
        assert!(
            (got.translation.vector - want.translation.vector).norm() < 1e-9,
            "frame {n}: {got} vs {want}"
        );
        assert!(got.rotation.angle_to(&want.rotation) < 1e-9, "frame {n}");
        // The camera looks down: its optical axis is world −z.
        let axis = got.rotation * nalgebra::Vector3::z();
        assert!((axis.z + 1.0).abs() < 1e-9, "{axis}");
        // 16UC1 copied, 32FC1 rounded back to the same millimetres.
        let (w, h, raw) = read_gray16(f.depth.path(), "depth").unwrap();
        assert_eq!((w, h), (16, 12));
        for v in 0..h {
            for u in 0..w {
                assert_eq!(
                    raw[v * w + u],
                    ExampleRecording::depth_mm(u, v),
                    "frame {n} ({u}, {v})"
                );
            }
        }
        match &obs.color {
            Some(c) => assert_eq!(c.at(3, 2), ExampleRecording::rgb(3, 2)),
            None => assert_eq!(n, 3),
        }
    }
    // The second frame (0.5 s) is half-way between the first two tf samples.
    let mid = scan.observation(&scan.frames[1]).unwrap().pose;
    assert!(
        (mid.centre_world().x - (0.1 + 0.025)).abs() < 1e-9,
        "{:?}",
        mid.centre_world()
    );

    let reads = read_rfid_csv(&root.join("rfid.csv")).unwrap();
    assert_eq!(reads.len(), 3);
    assert_eq!(reads[0].epc.0, "E2801160600002");
    assert_eq!(reads[0].measurement, Measurement::Range { range_m: 0.4123 });
    assert_eq!(reads[1].rssi_dbm, Some(-60.4));
    assert_eq!(
        reads[2].measurement,
        Measurement::Phase {
            phase_rad: 2.8812,
            frequency_hz: 902_750_000.0
        }
    );
    // The phase read had no timestamp: it takes its message's log time.
    assert_eq!(reads[2].timestamp_s, Some(rec.rfid_lines[1].0.seconds()));
    std::fs::remove_dir_all(root.parent().unwrap()).ok();
}

#[test]
fn an_unsorted_bag_and_compressed_bags_give_the_same_scan() {
    let rec = example_recording();
    let (sorted, want) = reference_scan("sorted", &rec);
    let mut shuffled = rec.clone();
    shuffled.messages.reverse();
    shuffled.messages.swap(1, 7);
    let cases = [
        ("unsorted", &shuffled, BagCompression::None),
        ("zstd", &rec, BagCompression::Zstd),
        ("lz4", &rec, BagCompression::Lz4),
        ("unsorted-lz4", &shuffled, BagCompression::Lz4),
    ];
    for (name, rec, compression) in cases {
        let (root, r) = import(name, rec, compression, &ImportOptions::default());
        r.unwrap_or_else(|e| panic!("{name}: {e}"));
        assert_eq!(files(&root), want, "{name}");
        std::fs::remove_dir_all(root.parent().unwrap()).ok();
    }
    std::fs::remove_dir_all(sorted.parent().unwrap()).ok();
}

#[test]
fn a_broken_tf_chain_names_the_frames_and_their_roots() {
    let mut rec = example_recording();
    // Without tool0 → camera_link the camera's tree stops at camera_link.
    rec.edit_transforms("/tf_static", |tf| {
        tf.transforms.retain(|t| t.child_frame_id != "camera_link")
    })
    .unwrap();
    let options = ImportOptions {
        world_frame: Some("world".into()),
        ..ImportOptions::default()
    };
    let (root, r) = import("broken", &rec, BagCompression::None, &options);
    let e = r.unwrap_err();
    assert!(
        matches!(&e, BagError::Pose { source, .. } if matches!(**source, TfError::BrokenChain { .. })),
        "{e}"
    );
    let e = e.to_string();
    assert!(
        e.contains("run.mcap")
            && e.contains("depth frame 000")
            && e.contains("`world`")
            && e.contains(&format!("`{EXAMPLE_CAMERA_FRAME}`"))
            && e.contains("root `camera_link`"),
        "{e}"
    );
    assert!(!root.exists());
    // Without --world-frame the root of the camera's tree is the world: a valid, if useless,
    // choice that the report names.
    let (root, r) = import(
        "broken-root",
        &rec,
        BagCompression::None,
        &ImportOptions::default(),
    );
    assert_eq!(r.unwrap().world_frame, "camera_link");
    std::fs::remove_dir_all(root.parent().unwrap()).ok();
}

#[test]
fn a_frame_outside_the_tf_history_names_its_stamp_and_the_range() {
    let mut rec = example_recording();
    let late = Stamp(super::example::EXAMPLE_T0.0 + 2_500_000_000);
    rec.messages.push(RecordedMessage {
        topic: DEPTH.into(),
        schema: schema::IMAGE,
        log_time_ns: late.0 as u64,
        data: example_depth_image(late, "16UC1", &rec.intrinsics),
    });
    let e = import_err("late", &rec);
    assert!(
        e.contains("depth frame 004")
            && e.contains("1700000002.500000000 s")
            && e.contains("`base_link` -> `tool0`")
            && e.contains("from 1700000000.000000000 s to 1700000002.000000000 s"),
        "{e}"
    );
}

#[test]
fn a_wrong_encoding_names_the_topic_field_and_value() {
    let mut rec = example_recording();
    rec.edit_images(DEPTH, |i| i.encoding = "8UC3".into())
        .unwrap();
    let e = import_err("encoding", &rec);
    assert!(
        e.contains("topic `/camera/camera/depth/image_rect_raw`")
            && e.contains("field `encoding` = \"8UC3\"")
            && e.contains("16UC1"),
        "{e}"
    );
    let mut rec = example_recording();
    rec.edit_images(COLOR, |i| i.encoding = "rgba8".into())
        .unwrap();
    let e = import_err("color-encoding", &rec);
    assert!(
        e.contains("/camera/camera/color/image_raw")
            && e.contains("\"rgba8\"")
            && e.contains("rgb8 or bgr8"),
        "{e}"
    );
}

#[test]
fn unregistered_colour_is_refused_unless_colour_is_left_out() {
    let mut rec = example_recording();
    rec.edit_images(COLOR, |i| {
        i.header.frame_id = "camera_color_optical_frame".into()
    })
    .unwrap();
    let e = import_err("unregistered", &rec);
    assert!(
        e.contains("header.frame_id")
            && e.contains("camera_color_optical_frame")
            && e.contains("aligned_depth_to_color"),
        "{e}"
    );
    let options = ImportOptions {
        color_topic: None,
        ..ImportOptions::default()
    };
    let (root, r) = import("no-color", &rec, BagCompression::None, &options);
    assert_eq!(r.unwrap().color_frames, 0);
    std::fs::remove_dir_all(root.parent().unwrap()).ok();
}

#[test]
fn missing_topics_and_disagreeing_camera_info_are_named() {
    let mut rec = example_recording();
    rec.messages.retain(|m| !m.topic.ends_with("camera_info"));
    let e = import_err("no-info", &rec);
    assert!(
        e.contains("no messages on topic `/camera/camera/depth/camera_info`")
            && e.contains(
                "`/camera/camera/depth/image_rect_raw` (sensor_msgs/msg/Image, 4 messages)"
            ),
        "{e}"
    );
    let mut rec = example_recording();
    rec.messages.retain(|m| !m.topic.starts_with("/tf"));
    let e = import_err("no-tf", &rec);
    assert!(e.contains("no messages on topic `/tf`"), "{e}");
    let mut rec = example_recording();
    let last = rec
        .messages
        .iter()
        .rposition(|m| m.topic.ends_with("camera_info"))
        .unwrap();
    let mut info = super::messages::CameraInfo::from_cdr(&rec.messages[last].data).unwrap();
    info.width = 32;
    rec.messages[last].data = info.to_cdr();
    let e = import_err("info-width", &rec);
    assert!(e.contains("field `width` = 32") && e.contains("16"), "{e}");
}

#[test]
fn every_nth_frame_and_a_chosen_world_frame() {
    let rec = example_recording();
    let options = ImportOptions {
        every: 2,
        world_frame: Some("base_link".into()),
        ..ImportOptions::default()
    };
    let (root, r) = import("every", &rec, BagCompression::Zstd, &options);
    let report = r.unwrap();
    assert_eq!((report.frames, report.depth_messages), (2, 4));
    let scan = Scan::open(&root).unwrap();
    let pose = scan.observation(&scan.frames[1]).unwrap().pose;
    let want = ExampleRecording::t_world_camera(rec.depth_stamps[2]);
    // In base_link, 0.1 m behind the world's x.
    assert!((pose.centre_world().x - (want.translation.vector.x - 0.1)).abs() < 1e-9);
    std::fs::remove_dir_all(root.parent().unwrap()).ok();
}

#[test]
fn a_corrupt_bag_or_a_bad_rfid_line_is_an_error_not_a_panic() {
    let dir = temp_dir("corrupt");
    let template = ScanTemplate::parse(&dir.join("t.toml"), TEMPLATE).unwrap();
    let bag = dir.join("bad.mcap");
    let good = example_recording().to_mcap(BagCompression::Zstd).unwrap();
    for cut in [0, 8, 100, good.len() / 2, good.len() - 9] {
        std::fs::write(&bag, &good[..cut]).unwrap();
        let e = import_bag(
            &bag,
            Some(&template),
            &dir.join("scan"),
            &ImportOptions::default(),
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("bad.mcap"), "{cut}: {e}");
    }
    let mut flipped = good.clone();
    for i in (40..flipped.len() - 40).step_by(97) {
        flipped[i] ^= 0x5a;
    }
    std::fs::write(&bag, &flipped).unwrap();
    assert!(
        import_bag(
            &bag,
            Some(&template),
            &dir.join("scan"),
            &ImportOptions::default()
        )
        .is_err()
    );
    let e = import_bag(
        &dir.join("none.mcap"),
        Some(&template),
        &dir.join("scan"),
        &ImportOptions::default(),
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("none.mcap"), "{e}");
    assert!(!dir.join("scan").exists());
    std::fs::remove_dir_all(dir).ok();

    let mut rec = example_recording();
    let m = rec
        .messages
        .iter_mut()
        .find(|m| m.topic == "/rfid/reads")
        .unwrap();
    m.data = super::messages::string_to_cdr("E1,0,0,0.35,0.4\nE2,0,0,high,0.4");
    let e = import_err("rfid", &rec);
    assert!(
        e.contains("topic `/rfid/reads`")
            && e.contains("data: line 2, column antenna_z")
            && e.contains("\"high\""),
        "{e}"
    );
}

/// Which file of a split bag a message goes to.
type FileOf<'a> = dyn Fn(&RecordedMessage) -> usize + 'a;

/// The example's first `/tf` stamp, nanoseconds.
const EXAMPLE_T0_NS: i64 = super::example::EXAMPLE_T0.0;

/// Writes `rec` as a split bag `DIR/run/run_K.mcap` (K below `files`, each message in
/// `file_of`'s file), with a `metadata.yaml` listing them in `listed` order when given.
fn split_bag(
    name: &str,
    rec: &ExampleRecording,
    files: usize,
    file_of: impl Fn(&RecordedMessage) -> usize,
    listed: Option<&[usize]>,
) -> PathBuf {
    let dir = temp_dir(name);
    let bag = dir.join("run");
    std::fs::create_dir(&bag).unwrap();
    let parts = rec
        .to_split_mcap(BagCompression::Zstd, files, file_of)
        .unwrap();
    for (k, bytes) in parts.iter().enumerate() {
        std::fs::write(bag.join(format!("run_{k}.mcap")), bytes).unwrap();
    }
    if let Some(order) = listed {
        let names: Vec<String> = order.iter().map(|k| format!("run_{k}.mcap")).collect();
        let names: Vec<&str> = names.iter().map(String::as_str).collect();
        std::fs::write(
            bag.join("metadata.yaml"),
            super::writer::rosbag2_metadata_yaml(&names),
        )
        .unwrap();
    }
    bag
}

fn import_dir(bag: &Path) -> Result<super::ImportReport, BagError> {
    let template = ScanTemplate::parse(&bag.join("template.toml"), TEMPLATE).unwrap();
    import_bag(
        bag,
        Some(&template),
        &bag.parent().unwrap().join("scan"),
        &ImportOptions::default(),
    )
}

#[test]
fn a_split_bag_reads_as_the_one_file_it_was_split_from() {
    let rec = example_recording();
    let (one, want) = reference_scan("unsplit", &rec);
    // As `ros2 bag record --max-bag-size` splits: by log time, here between the second and
    // third depth frames (so the first two frames interpolate between a /tf sample in the
    // first file and one in the second).
    let mid = (EXAMPLE_T0_NS + 1_000_000_000) as u64;
    let by_time = |m: &RecordedMessage| usize::from(m.log_time_ns > mid);
    // Every transform in the second file, every image (and the rest) in the first.
    let tf_apart = |m: &RecordedMessage| usize::from(m.topic.starts_with("/tf"));
    // Without metadata.yaml: name order; with one, its order, whichever it is.
    let cases: [(&str, &FileOf<'_>, Option<&[usize]>); 4] = [
        ("split-listed", &by_time, Some(&[0, 1])),
        ("split-unlisted", &by_time, None),
        ("tf-apart", &tf_apart, Some(&[0, 1])),
        ("tf-apart-listed-first", &tf_apart, Some(&[1, 0])),
    ];
    for (name, file_of, listed) in cases {
        let bag = split_bag(name, &rec, 2, file_of, listed);
        let report = import_dir(&bag).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert_eq!((report.frames, report.rfid_reads), (4, 3), "{name}");
        let root = bag.parent().unwrap().join("scan");
        assert_eq!(files(&root), want, "{name}");
        std::fs::remove_dir_all(bag.parent().unwrap()).ok();
    }
    // The split really is in the middle of the image stream, and the files hold what the
    // cases say.
    let parts = rec.to_split_mcap(BagCompression::None, 2, by_time).unwrap();
    let depth_in = |bytes: &[u8]| {
        mcap::MessageStream::new(bytes)
            .unwrap()
            .filter(|m| m.as_ref().unwrap().channel.topic == DEPTH)
            .count()
    };
    assert_eq!((depth_in(&parts[0]), depth_in(&parts[1])), (2, 2));
    std::fs::remove_dir_all(one.parent().unwrap()).ok();
}

#[test]
fn a_file_a_split_bag_lists_that_is_missing_or_corrupt_is_named() {
    let rec = example_recording();
    let by_half = |m: &RecordedMessage| usize::from(m.log_time_ns > (EXAMPLE_T0_NS as u64));
    // metadata.yaml lists a third file that is not there.
    let bag = split_bag("missing", &rec, 2, by_half, Some(&[0, 1]));
    std::fs::write(
        bag.join("metadata.yaml"),
        super::writer::rosbag2_metadata_yaml(&["run_0.mcap", "run_1.mcap", "run_2.mcap"]),
    )
    .unwrap();
    let e = import_dir(&bag).unwrap_err();
    assert!(matches!(e, BagError::ListedFile { index: 2, .. }), "{e:?}");
    let e = e.to_string();
    assert!(
        e.contains("run/run_2.mcap")
            && e.contains("metadata.yaml")
            && e.contains("relative_file_paths[2]"),
        "{e}"
    );
    assert!(!bag.parent().unwrap().join("scan").exists());
    // The second file cut short: the error names it, not the first.
    let bytes = std::fs::read(bag.join("run_1.mcap")).unwrap();
    std::fs::write(bag.join("run_1.mcap"), &bytes[..bytes.len() / 2]).unwrap();
    std::fs::write(
        bag.join("metadata.yaml"),
        super::writer::rosbag2_metadata_yaml(&["run_0.mcap", "run_1.mcap"]),
    )
    .unwrap();
    let e = import_dir(&bag).unwrap_err().to_string();
    assert!(
        e.contains("run/run_1.mcap") && e.contains("not a readable MCAP file"),
        "{e}"
    );
    // A bad message in the second file names that file.
    std::fs::write(bag.join("run_1.mcap"), &bytes).unwrap();
    let mut bad = rec.clone();
    bad.edit_images(DEPTH, |i| {
        if i.header.stamp.0 > EXAMPLE_T0_NS {
            i.encoding = "8UC3".into()
        }
    })
    .unwrap();
    for (k, part) in bad
        .to_split_mcap(BagCompression::Zstd, 2, by_half)
        .unwrap()
        .iter()
        .enumerate()
    {
        std::fs::write(bag.join(format!("run_{k}.mcap")), part).unwrap();
    }
    let e = import_dir(&bag).unwrap_err().to_string();
    assert!(
        e.contains("run/run_1.mcap") && e.contains("field `encoding` = \"8UC3\""),
        "{e}"
    );
    // A directory without MCAP files, or with only a sqlite3 bag's metadata.
    let empty = bag.parent().unwrap().join("empty");
    std::fs::create_dir(&empty).unwrap();
    let e = import_dir(&empty).unwrap_err().to_string();
    assert!(
        e.contains("empty") && e.contains("*.mcap") && e.contains("ros2 bag convert"),
        "{e}"
    );
    std::fs::write(
        empty.join("metadata.yaml"),
        "rosbag2_bagfile_information:\n  storage_identifier: sqlite3\n  relative_file_paths:\n    - empty_0.db3\n",
    )
    .unwrap();
    let e = import_dir(&empty).unwrap_err().to_string();
    assert!(
        e.contains("metadata.yaml") && e.contains("\"sqlite3\""),
        "{e}"
    );
    std::fs::remove_dir_all(bag.parent().unwrap()).ok();
}
