//! The perception commands end to end: `segment`, `grasp-map`, `ggcnn`.

mod common;
use common::{fresh_dir, fusebot, write_plain_scan};

use fusebot_core::example::{SceneBox, camera_above, render_boxes};
use fusebot_core::geometry::Intrinsics;
use fusebot_core::grid::GridSpec;
use fusebot_core::io::png_image::{read_labels_png, write_gray16};
use fusebot_core::io::{ScanConfig, npy};
use std::path::Path;
use std::process::Output;

fn boxes() -> Vec<SceneBox> {
    vec![
        SceneBox::on_table(-0.12, -0.08, [0.05, 0.08, 0.05], [200, 30, 30]),
        SceneBox::on_table(0.1, 0.0, [0.04, 0.1, 0.04], [30, 200, 30]),
        SceneBox::on_table(0.0, 0.12, [0.06, 0.06, 0.07], [30, 30, 200]),
    ]
}

/// A one-frame scan of three boxes seen from 0.7 m above the table.
fn write_box_scan(dir: &Path) {
    write_scan_of(dir, &boxes());
}

/// A one-frame scan of `boxes` seen from 0.7 m above the table.
fn write_scan_of(dir: &Path, boxes: &[SceneBox]) {
    let obs = render_boxes(
        &Intrinsics::d415_default(),
        &camera_above([0.0, 0.0, 0.7]),
        boxes,
    );
    let config = ScanConfig {
        workspace: GridSpec::from_bounds([-0.3, -0.3, 0.0], [0.3, 0.3, 0.3], 0.025).unwrap(),
        depth_scale: 0.001,
        max_range: 2.0,
        target: None,
        raw: serde_json::Value::Null,
    };
    write_plain_scan(dir, &config, &[obs]);
}

fn text(o: &Output) -> String {
    format!(
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

fn p(path: &Path) -> &str {
    path.to_str().unwrap()
}

#[test]
fn segment_writes_one_label_per_box() {
    let dir = fresh_dir("segment");
    let scan = dir.join("scan");
    write_box_scan(&scan);
    let out = dir.join("labels.png");
    let o = fusebot(&["segment", p(&scan), "--frame", "0", "--out", p(&out)]);
    assert!(o.status.success(), "{}", text(&o));
    let (w, h, labels) = read_labels_png(&out, "labels").unwrap();
    assert_eq!((w, h), (640, 480));
    let max = *labels.iter().max().unwrap();
    assert_eq!(max, 3, "{}", text(&o));
    assert!(text(&o).contains("depth segmentation"));
    std::fs::remove_dir_all(dir).ok();
}

#[test]
fn segment_prefers_external_masks() {
    let dir = fresh_dir("external");
    let scan = dir.join("scan");
    write_box_scan(&scan);
    let mut labels = vec![0u16; 640 * 480];
    labels[..1000].fill(5);
    write_gray16(&scan.join("frames/000.masks.png"), 640, 480, &labels).unwrap();
    let out = dir.join("labels.png");
    let o = fusebot(&["segment", p(&scan), "--frame", "0", "--out", p(&out)]);
    assert!(o.status.success(), "{}", text(&o));
    assert!(text(&o).contains("external masks"), "{}", text(&o));
    let (_, _, got) = read_labels_png(&out, "labels").unwrap();
    assert_eq!(got.iter().filter(|&&l| l == 1).count(), 1000);
    assert_eq!(*got.iter().max().unwrap(), 1);
    // --ignore-masks segments from depth again.
    let o = fusebot(&[
        "segment",
        p(&scan),
        "--frame",
        "0",
        "--out",
        p(&out),
        "--ignore-masks",
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let (_, _, got) = read_labels_png(&out, "labels").unwrap();
    assert_eq!(*got.iter().max().unwrap(), 3);
    std::fs::remove_dir_all(dir).ok();
}

#[test]
fn a_missing_frame_is_bad_input() {
    let dir = fresh_dir("noframe");
    let scan = dir.join("scan");
    write_box_scan(&scan);
    let out = dir.join("x.png");
    for args in [
        vec!["segment", p(&scan), "--frame", "7", "--out", p(&out)],
        vec!["grasp-map", p(&scan), "--frame", "7", "--out-dir", p(&dir)],
    ] {
        let o = fusebot(&args);
        assert_eq!(o.status.code(), Some(2), "{}", text(&o));
        assert!(text(&o).contains("no frame 007"), "{}", text(&o));
    }
    std::fs::remove_dir_all(dir).ok();
}

/// `fusebot grasp-map SCAN --frame 0 --out-dir OUT --analytic`, which must succeed.
fn analytic_grasp_map(scan: &Path, out: &Path) -> Output {
    let o = fusebot(&[
        "grasp-map",
        p(scan),
        "--frame",
        "0",
        "--out-dir",
        p(out),
        "--analytic",
    ]);
    assert!(o.status.success(), "{}", text(&o));
    o
}

#[test]
fn grasp_map_analytic_writes_full_frame_maps() {
    let dir = fresh_dir("analytic");
    let scan = dir.join("scan");
    write_box_scan(&scan);
    let out = dir.join("maps");
    let o = analytic_grasp_map(&scan, &out);
    assert!(text(&o).contains("grasp model: analytic"), "{}", text(&o));
    for name in ["quality", "angle", "width"] {
        let a = npy::read(&out.join(format!("{name}.npy"))).unwrap();
        assert_eq!(a.shape, vec![480, 640], "{name}");
    }
    let q = npy::read(&out.join("quality.npy"))
        .unwrap()
        .to_f32()
        .unwrap();
    assert!(q.iter().cloned().fold(0.0f32, f32::max) > 0.8);
    assert!(out.join("overlay.png").is_file());
    std::fs::remove_dir_all(dir).ok();
}

#[test]
fn grasp_map_reports_no_grasp_on_an_empty_table() {
    let dir = fresh_dir("empty-table");
    let scan = dir.join("scan");
    write_scan_of(&scan, &[]);
    let out = dir.join("maps");
    let o = analytic_grasp_map(&scan, &out);
    assert!(
        text(&o).contains("no grasp: no mask inside the workspace")
            && !text(&o).contains("(u 0, v 0)"),
        "{}",
        text(&o)
    );
    std::fs::remove_dir_all(dir).ok();
}

#[test]
fn grasp_map_finds_the_ggcnn_weights_and_says_so() {
    let dir = fresh_dir("ggcnn-map");
    let scan = dir.join("scan");
    write_box_scan(&scan);
    let out = dir.join("maps");
    let o = fusebot(&["grasp-map", p(&scan), "--frame", "0", "--out-dir", p(&out)]);
    assert!(o.status.success(), "{}", text(&o));
    let t = text(&o);
    if t.contains("grasp model: analytic") {
        eprintln!("SKIPPED: GG-CNN weights not found; the fallback ran: {t}");
        return;
    }
    assert!(t.contains("grasp model: ggcnn"), "{t}");
    let a = npy::read(&out.join("quality.npy")).unwrap();
    assert_eq!(a.shape, vec![480, 640]);
    // Quality within [0, 1], and the best grasp lies on a box, not on the table.
    assert!(a.to_f32().unwrap().iter().all(|q| (0.0..=1.0).contains(q)));
    let at = t.split("best grasp at (u ").nth(1).expect("a best grasp");
    let (u, rest) = at.split_once(", v ").unwrap();
    let v = rest.split(')').next().unwrap();
    let (u, v): (usize, usize) = (u.parse().unwrap(), v.parse().unwrap());
    let labels_png = dir.join("labels.png");
    let o = fusebot(&["segment", p(&scan), "--frame", "0", "--out", p(&labels_png)]);
    assert!(o.status.success(), "{}", text(&o));
    let (w, _, labels) = read_labels_png(&labels_png, "labels").unwrap();
    assert!(
        labels[v * w + u] > 0,
        "best grasp ({u}, {v}) off the masks: {t}"
    );
    // An explicit models path without weights is an input error, not a silent fallback.
    let o = fusebot(&[
        "grasp-map",
        p(&scan),
        "--frame",
        "0",
        "--out-dir",
        p(&out),
        "--models",
        "/nonexistent",
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    std::fs::remove_dir_all(dir).ok();
}

#[test]
fn ggcnn_command_reproduces_the_reference_vector() {
    let Some(weights) = common::test_weights() else {
        eprintln!("SKIPPED: GG-CNN weights not found (set FUSEBOT_MODELS)");
        return;
    };
    let reference = weights.with_file_name("ggcnn_reference.npz");
    let arrays = fusebot_core::io::npz::read_npz(&reference).unwrap();
    let get = |name: &str| {
        arrays
            .iter()
            .find(|(n, _)| n == name)
            .unwrap()
            .1
            .to_f32()
            .unwrap()
    };
    let dir = fresh_dir("ggcnn");
    let input = dir.join("x.npy");
    npy::write(&input, &[300, 300], &get("input")).unwrap();
    let out = dir.join("out");
    let o = fusebot(&["ggcnn", "--input", p(&input), "--out-dir", p(&out)]);
    assert!(o.status.success(), "{}", text(&o));
    for name in ["pos", "cos", "sin", "width"] {
        let ours = npy::read(&out.join(format!("{name}.npy"))).unwrap();
        assert_eq!(ours.shape, vec![300, 300]);
        let worst = ours
            .to_f32()
            .unwrap()
            .iter()
            .zip(get(name))
            .map(|(a, b)| (a - b).abs())
            .fold(0.0f32, f32::max);
        assert!(worst <= 1e-4, "{name}: {worst}");
    }
    // A wrong shape is bad input.
    npy::write(&input, &[10, 10], &[0.0f32; 100]).unwrap();
    let o = fusebot(&["ggcnn", "--input", p(&input), "--out-dir", p(&out)]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    std::fs::remove_dir_all(dir).ok();
}
