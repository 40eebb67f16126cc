//! Frames that can only give garbage are refused (exit 2) with their likely cause: no valid
//! depth, depth in the wrong units, a pose whose rays all miss the workspace.

mod common;
use common::{fresh_dir, fusebot, write_plain_scan};

use fusebot_core::example::{SceneBox, render_boxes};
use fusebot_core::geometry::{CameraPose, Intrinsics};
use fusebot_core::grid::GridSpec;
use fusebot_core::io::pose::write_pose;
use fusebot_core::io::{ScanConfig, TargetSpec, npy};
use fusebot_core::{BoxDims, DepthImage, Observation};
use nalgebra::{Matrix3, Rotation3, UnitQuaternion, Vector3};
use std::path::{Path, PathBuf};

fn boxes() -> Vec<SceneBox> {
    vec![
        SceneBox::on_table(-0.08, -0.05, [0.05, 0.08, 0.05], [30, 200, 30]),
        SceneBox::on_table(0.08, 0.05, [0.04, 0.06, 0.04], [30, 30, 200]),
    ]
}

/// A camera at `centre` looking at the world origin, OpenCV axes (x right, y down).
fn looking_at_origin(centre: Vector3<f64>) -> CameraPose {
    let z = (-centre).normalize();
    let x = Vector3::x();
    let y = z.cross(&x);
    let r = Rotation3::from_matrix_unchecked(Matrix3::from_columns(&[x, y, z]));
    CameraPose::from_parts(centre, UnitQuaternion::from_rotation_matrix(&r))
}

/// A one-frame scan of two boxes from `pose` (depth stored with `depth_scale`), workspace
/// ±0.2 m × ±0.2 m × 0.2 m, target 5 × 8 × 5 cm; `edit` changes the frame before it is written.
fn write_one_frame_scan(
    dir: &Path,
    pose: &CameraPose,
    depth_scale: f64,
    edit: impl Fn(&mut Observation),
) {
    let mut obs = render_boxes(&Intrinsics::d415_default(), pose, &boxes());
    edit(&mut obs);
    let config = ScanConfig {
        workspace: GridSpec::from_bounds([-0.2, -0.2, 0.0], [0.2, 0.2, 0.2], 0.025).unwrap(),
        depth_scale,
        max_range: 2.0,
        target: Some(TargetSpec {
            dims: BoxDims::new([0.05, 0.08, 0.05]).unwrap(),
            epc: None,
        }),
        raw: serde_json::Value::Null,
    };
    write_plain_scan(dir, &config, &[obs]);
}

/// Replaces the scan's PNG depth by a float32 `.npy` holding `depth`.
fn as_npy(scan: &Path, depth: &DepthImage) -> PathBuf {
    let frames = scan.join("frames");
    std::fs::remove_file(frames.join("000.depth.png")).unwrap();
    let path = frames.join("000.depth.npy");
    npy::write(&path, &[depth.height(), depth.width()], depth.as_slice()).unwrap();
    path
}

/// Runs each of `segment`, `grasp-map`, `map` and `plan` on `scan` and checks that every one
/// exits 2 with a message containing all of `needles`.
fn all_refuse(dir: &Path, scan: &Path, needles: &[&str]) {
    let s = scan.to_str().unwrap();
    let out = |name: &str| dir.join(name).to_str().unwrap().to_owned();
    let runs: [Vec<String>; 4] = [
        vec![
            "segment".into(),
            s.into(),
            "--frame".into(),
            "0".into(),
            "--out".into(),
            out("l.png"),
        ],
        vec![
            "grasp-map".into(),
            s.into(),
            "--frame".into(),
            "0".into(),
            "--out-dir".into(),
            out("maps"),
            "--analytic".into(),
        ],
        vec!["map".into(), s.into(), "--out".into(), out("vis.npy")],
        vec![
            "plan".into(),
            s.into(),
            "--out".into(),
            out("d.json"),
            "--analytic".into(),
        ],
    ];
    for args in runs {
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        let o = fusebot(&args);
        let err = String::from_utf8_lossy(&o.stderr).into_owned();
        assert_eq!(o.status.code(), Some(2), "{}: {err}", args[0]);
        for n in needles {
            assert!(err.contains(n), "{}: no `{n}` in: {err}", args[0]);
        }
    }
}

fn top_down() -> CameraPose {
    CameraPose::looking_down(Vector3::new(0.0, 0.0, 0.7))
}

#[test]
fn all_zero_depth_is_refused_naming_the_file() {
    let dir = fresh_dir("zero-depth");
    let scan = dir.join("scan");
    write_one_frame_scan(&scan, &top_down(), 0.001, |o| {
        o.depth = DepthImage::empty(o.depth.width(), o.depth.height())
    });
    all_refuse(&dir, &scan, &["000.depth.png", "no valid depth"]);
    std::fs::remove_dir_all(dir).ok();
}

#[test]
fn all_nan_npy_depth_is_refused_naming_the_file() {
    let dir = fresh_dir("nan-depth");
    let scan = dir.join("scan");
    write_one_frame_scan(&scan, &top_down(), 0.001, |_| {});
    let k = Intrinsics::d415_default();
    as_npy(
        &scan,
        &DepthImage::new(k.width, k.height, vec![f32::NAN; k.width * k.height]).unwrap(),
    );
    all_refuse(&dir, &scan, &["000.depth.npy", "no valid depth"]);
    std::fs::remove_dir_all(dir).ok();
}

#[test]
fn millimetres_in_a_float_npy_are_refused_with_a_hint_at_units() {
    let dir = fresh_dir("npy-mm");
    let scan = dir.join("scan");
    write_one_frame_scan(&scan, &top_down(), 0.001, |_| {});
    let obs = render_boxes(&Intrinsics::d415_default(), &top_down(), &boxes());
    let mm: Vec<f32> = obs.depth.as_slice().iter().map(|d| d * 1000.0).collect();
    as_npy(&scan, &DepthImage::new(640, 480, mm).unwrap());
    all_refuse(
        &dir,
        &scan,
        &["000.depth.npy", "max_range", "metres", "millimetres"],
    );
    std::fs::remove_dir_all(dir).ok();
}

#[test]
fn a_png_at_ten_times_the_scale_is_refused_with_a_hint_at_depth_scale() {
    let dir = fresh_dir("png-10x");
    let scan = dir.join("scan");
    // Written in units of 0.1 mm, read as millimetres: every reading 10× too far.
    write_one_frame_scan(&scan, &top_down(), 0.0001, |_| {});
    let toml = scan.join("scan.toml");
    let text = std::fs::read_to_string(&toml).unwrap();
    std::fs::write(
        &toml,
        text.replace("depth_scale = 0.0001", "depth_scale = 0.001"),
    )
    .unwrap();
    assert!(
        std::fs::read_to_string(&toml)
            .unwrap()
            .contains("depth_scale = 0.001")
    );
    all_refuse(&dir, &scan, &["000.depth.png", "max_range", "depth_scale"]);
    std::fs::remove_dir_all(dir).ok();
}

#[test]
fn an_opengl_pose_is_refused_suggesting_the_convention() {
    let dir = fresh_dir("opengl-pose");
    let scan = dir.join("scan");
    write_one_frame_scan(&scan, &top_down(), 0.001, |_| {});
    // The same camera in OpenGL axes (x right, y up, z backward): camera y and z flipped.
    let cv = top_down();
    let flip = UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI);
    let gl = CameraPose::from_parts(
        cv.isometry().translation.vector,
        cv.isometry().rotation * flip,
    );
    write_pose(&scan.join("frames/000.pose.json"), &gl).unwrap();
    all_refuse(
        &dir,
        &scan,
        &[
            "000.pose.json",
            "no ray reaches the workspace",
            "OpenGL",
            "T_camera_world",
        ],
    );
    std::fs::remove_dir_all(dir).ok();
}

#[test]
fn an_inverted_pose_is_refused_suggesting_the_convention() {
    let dir = fresh_dir("inverted-pose");
    let scan = dir.join("scan");
    let pose = looking_at_origin(Vector3::new(0.0, -0.6, 0.6));
    write_one_frame_scan(&scan, &pose, 0.001, |_| {});
    // The correct pose is accepted.
    let o = fusebot(&[
        "segment",
        scan.to_str().unwrap(),
        "--frame",
        "0",
        "--out",
        dir.join("l.png").to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let inverted = CameraPose::from_isometry(pose.isometry().inverse());
    write_pose(&scan.join("frames/000.pose.json"), &inverted).unwrap();
    all_refuse(
        &dir,
        &scan,
        &[
            "000.pose.json",
            "no ray reaches the workspace",
            "T_world_camera",
        ],
    );
    std::fs::remove_dir_all(dir).ok();
}
