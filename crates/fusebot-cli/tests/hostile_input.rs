//! Regression tests for hostile and corrupt input (issue 14, input side): every case exits 2
//! with the file, field and value named, quickly, without a panic, a huge allocation or a hang.

mod common;
use common::example_scan as example;

use std::path::Path;
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// Runs `fusebot` and fails the test (instead of hanging it) when the run takes more than
/// 60 s: a reader that blocks on a FIFO would never return.
fn run(args: &[&str]) -> Output {
    let mut child = Command::new(env!("CARGO_BIN_EXE_fusebot"))
        .args(args)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("run fusebot");
    let start = Instant::now();
    while child.try_wait().expect("wait").is_none() {
        if start.elapsed() > Duration::from_secs(60) {
            child.kill().ok();
            panic!("fusebot {args:?} did not finish within 60 s (blocked on input?)");
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    child.wait_with_output().expect("output")
}

/// Exit code 2, no panic, and every one of `needles` in the message.
fn assert_exit_2(r: &Output, needles: &[&str]) {
    let err = String::from_utf8_lossy(&r.stderr);
    assert_eq!(r.status.code(), Some(2), "stderr: {err}");
    assert!(!err.contains("panicked"), "{err}");
    for n in needles {
        assert!(err.contains(n), "message should name {n:?}: {err}");
    }
}

fn set_target_dims(scan: &Path, dims: &str) {
    let p = scan.join("scan.toml");
    let text = std::fs::read_to_string(&p).unwrap();
    let start = text.find("dims_m = ").unwrap();
    let end = start + text[start..].find('\n').unwrap();
    let text = format!("{}dims_m = {dims}{}", &text[..start], &text[end..]);
    std::fs::write(p, text).unwrap();
}

#[cfg(unix)]
fn mkfifo(p: &Path) {
    let _ = std::fs::remove_file(p);
    let ok = Command::new("mkfifo").arg(p).status().expect("mkfifo");
    assert!(ok.success());
}

/// A PNG of about 80 bytes whose header declares `width × height` and whose one IDAT chunk is
/// an empty zlib stream (no pixels).
fn header_only_png(
    width: u32,
    height: u32,
    depth: png::BitDepth,
    color: png::ColorType,
) -> Vec<u8> {
    let mut out = Vec::new();
    let mut enc = png::Encoder::new(&mut out, width, height);
    enc.set_color(color);
    enc.set_depth(depth);
    let mut writer = enc.write_header().unwrap();
    writer
        .write_chunk(png::chunk::IDAT, &[0x78, 0x9c, 0x03, 0, 0, 0, 0, 1])
        .unwrap();
    writer.finish().unwrap();
    out
}

#[test]
fn absurd_target_dims_exit_2_in_distribution_and_plan() {
    let scan = example("dims");
    let out = scan.parent().unwrap().join("out.json");
    for dims in ["[1e6, 1e6, 1e6]", "[1e308, 1e308, 1e308]"] {
        set_target_dims(&scan, dims);
        let r = run(&["distribution", s(&scan), "--out", s(&out)]);
        assert_exit_2(&r, &["scan.toml", "target.dims_m[0]", "at most"]);
        let r = run(&["plan", s(&scan), "--out", s(&out), "--analytic"]);
        assert_exit_2(&r, &["scan.toml", "target.dims_m[0]"]);
    }
    assert!(!out.exists());
}

#[test]
fn a_target_kernel_over_its_byte_budget_exits_2() {
    // Within the side bound, but a 5 m target at 5 mm is a kernel of radius 500 voxels.
    let scan = example("kernel");
    set_target_dims(&scan, "[5.0, 0.1, 0.1]");
    let p = scan.join("scan.toml");
    let text = std::fs::read_to_string(&p)
        .unwrap()
        .replace("resolution = 0.025", "resolution = 0.005");
    std::fs::write(&p, text).unwrap();
    let out = scan.parent().unwrap().join("p.npy");
    let r = run(&["distribution", s(&scan), "--out", s(&out)]);
    assert_exit_2(&r, &["target kernel", "dims_m", "0.005", "bytes"]);
}

#[test]
fn map_on_a_grid_just_under_the_voxel_limit_exits_2_before_allocating() {
    // 1 m³ at 1 mm: 1e9 voxels, under the 2^30 voxel limit, but 5 GB of map.
    let scan = example("bytes");
    std::fs::write(
        scan.join("scan.toml"),
        "[workspace]\nmin = [-0.5, -0.5, 0]\nmax = [0.5, 0.5, 1.0]\nresolution = 0.001\n",
    )
    .unwrap();
    let out = scan.parent().unwrap().join("vis.npy");
    let t = Instant::now();
    let r = run(&["map", s(&scan), "--out", s(&out)]);
    assert_exit_2(&r, &["scan.toml", "workspace.resolution", "0.001", "bytes"]);
    assert!(t.elapsed() < Duration::from_secs(20), "{:?}", t.elapsed());
}

#[test]
fn pngs_declaring_a_huge_size_exit_2_from_their_header() {
    let scan = example("pngbomb");
    let dir = scan.parent().unwrap();
    let frames = scan.join("frames");
    // Depth (map), colour (plan reads the planned frame's colour), masks (segment).
    let depth = std::fs::read(frames.join("000.depth.png")).unwrap();
    std::fs::write(
        frames.join("000.depth.png"),
        header_only_png(
            100_000,
            100_000,
            png::BitDepth::Sixteen,
            png::ColorType::Grayscale,
        ),
    )
    .unwrap();
    let r = run(&["map", s(&scan), "--out", s(&dir.join("v.npy"))]);
    assert_exit_2(&r, &["000.depth.png", "width", "100000"]);
    std::fs::write(frames.join("000.depth.png"), depth).unwrap();
    std::fs::write(
        frames.join("000.color.png"),
        header_only_png(320, 100_000, png::BitDepth::Eight, png::ColorType::Rgb),
    )
    .unwrap();
    let r = run(&[
        "plan",
        s(&scan),
        "--frame",
        "0",
        "--analytic",
        "--out",
        s(&dir.join("d.json")),
    ]);
    assert_exit_2(&r, &["000.color.png", "height", "100000"]);
    // Within the absolute cap but not the intrinsics' 320×240: refused before decoding.
    std::fs::write(
        frames.join("000.masks.png"),
        header_only_png(
            8000,
            6000,
            png::BitDepth::Sixteen,
            png::ColorType::Grayscale,
        ),
    )
    .unwrap();
    let r = run(&[
        "segment",
        s(&scan),
        "--frame",
        "0",
        "--out",
        s(&dir.join("m.png")),
    ]);
    assert_exit_2(&r, &["000.masks.png", "8000×6000", "320×240"]);
}

#[cfg(unix)]
#[test]
fn a_fifo_as_any_input_exits_2_without_blocking() {
    for name in [
        "scan.toml",
        "intrinsics.json",
        "frames/002.pose.json",
        "frames/002.depth.png",
        "rfid.csv",
        "catalog.toml",
    ] {
        let scan = example("fifo");
        mkfifo(&scan.join(name));
        let out = scan.parent().unwrap().join("p.npy");
        let r = run(&["distribution", s(&scan), "--out", s(&out)]);
        let file = name.rsplit('/').next().unwrap();
        assert_exit_2(&r, &[file, "FIFO"]);
    }
}

#[cfg(unix)]
#[test]
fn a_device_as_an_input_exits_2() {
    let scan = example("dev");
    let pose = scan.join("frames/001.pose.json");
    std::fs::remove_file(&pose).unwrap();
    std::os::unix::fs::symlink("/dev/zero", &pose).unwrap();
    let r = run(&[
        "map",
        s(&scan),
        "--out",
        s(&scan.parent().unwrap().join("v.npy")),
    ]);
    assert_exit_2(&r, &["001.pose.json", "character device"]);
}

#[test]
fn rfid_csv_that_is_a_directory_exits_2_not_zero_tags() {
    let scan = example("rfiddir");
    std::fs::remove_file(scan.join("rfid.csv")).unwrap();
    std::fs::create_dir(scan.join("rfid.csv")).unwrap();
    let dir = scan.parent().unwrap();
    let r = run(&["distribution", s(&scan), "--out", s(&dir.join("p.npy"))]);
    assert_exit_2(&r, &["rfid.csv", "directory"]);
    let r = run(&[
        "plan",
        s(&scan),
        "--analytic",
        "--out",
        s(&dir.join("d.json")),
    ]);
    assert_exit_2(&r, &["rfid.csv", "directory"]);
}

#[cfg(unix)]
#[test]
fn map_and_segment_open_neither_the_catalog_nor_colour_images() {
    let scan = example("unneeded");
    // A FIFO would block a reader and fails the regular-file check: either way, a command that
    // opened these would not exit 0.
    mkfifo(&scan.join("catalog.toml"));
    for f in std::fs::read_dir(scan.join("frames")).unwrap() {
        let p = f.unwrap().path();
        if p.to_str().unwrap().ends_with(".color.png") {
            mkfifo(&p);
        }
    }
    let dir = scan.parent().unwrap();
    let r = run(&["map", s(&scan), "--out", s(&dir.join("v.npy"))]);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let r = run(&[
        "segment",
        s(&scan),
        "--frame",
        "1",
        "--out",
        s(&dir.join("m.png")),
    ]);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
}

#[test]
fn two_files_for_one_frame_number_exit_2_naming_both() {
    let scan = example("dupframe");
    let f = scan.join("frames");
    std::fs::copy(f.join("001.depth.png"), f.join("1.depth.png")).unwrap();
    let r = run(&[
        "map",
        s(&scan),
        "--out",
        s(&scan.parent().unwrap().join("v.npy")),
    ]);
    assert_exit_2(&r, &["001.depth.png", "/1.depth.png", "frame number"]);
}

#[test]
fn unparsable_frame_names_exit_2_naming_the_file() {
    for bad in ["abc", "-1", "12345678901234567890123"] {
        let scan = example("badframe");
        let f = scan.join("frames");
        let name = format!("{bad}.depth.png");
        std::fs::copy(f.join("001.depth.png"), f.join(&name)).unwrap();
        let r = run(&[
            "map",
            s(&scan),
            "--out",
            s(&scan.parent().unwrap().join("v.npy")),
        ]);
        assert_exit_2(&r, &[&name, "frame number"]);
    }
}

#[test]
fn a_pose_with_both_matrix_and_translation_exits_2() {
    let scan = example("bothpose");
    std::fs::write(
        scan.join("frames/003.pose.json"),
        r#"{"matrix": [[1, 0, 0, 0], [0, -1, 0, 0], [0, 0, -1, 0.55], [0, 0, 0, 1]],
            "translation": [0.3, 0, 0.55], "rotation_xyzw": [1, 0, 0, 0]}"#,
    )
    .unwrap();
    let r = run(&[
        "map",
        s(&scan),
        "--out",
        s(&scan.parent().unwrap().join("v.npy")),
    ]);
    assert_exit_2(&r, &["003.pose.json", "translation", "not both"]);
}

#[test]
fn rfid_csv_duplicate_columns_and_extra_cells_exit_2() {
    let scan = example("csv");
    let csv = scan.join("rfid.csv");
    let text = std::fs::read_to_string(&csv).unwrap();
    let (header, rows) = text.split_once('\n').unwrap();
    std::fs::write(&csv, format!("{header},range_m\n{rows}")).unwrap();
    let out = scan.parent().unwrap().join("tags.json");
    let r = run(&["localize", s(&scan), "--out", s(&out)]);
    assert_exit_2(
        &r,
        &["rfid.csv", "header", "`range_m` appears more than once"],
    );
    let mut lines: Vec<String> = text.lines().map(str::to_owned).collect();
    lines[3].push_str(",9");
    std::fs::write(&csv, lines.join("\n")).unwrap();
    let r = run(&["localize", s(&scan), "--out", s(&out)]);
    assert_exit_2(&r, &["rfid.csv", "line 4", "10 cells"]);
}

#[test]
fn integer_and_padded_depth_npy_exit_2() {
    use fusebot_core::io::npy;
    let scan = example("npy");
    let f = scan.join("frames");
    std::fs::remove_file(f.join("002.depth.png")).unwrap();
    let p = f.join("002.depth.npy");
    let out = scan.parent().unwrap().join("v.npy");
    npy::write(&p, &[240, 320], &vec![500u16; 320 * 240]).unwrap();
    assert_exit_2(
        &run(&["map", s(&scan), "--out", s(&out)]),
        &["002.depth.npy", "descr", "<u2"],
    );
    npy::write(&p, &[240, 320], &vec![5u8; 320 * 240]).unwrap();
    assert_exit_2(
        &run(&["map", s(&scan), "--out", s(&out)]),
        &["002.depth.npy", "descr", "|u1"],
    );
    let mut bytes = npy::encode(&[240, 320], &vec![0.5f32; 320 * 240]);
    bytes.extend_from_slice(&[0; 4]);
    std::fs::write(&p, bytes).unwrap();
    assert_exit_2(
        &run(&["map", s(&scan), "--out", s(&out)]),
        &["002.depth.npy", "trailing bytes"],
    );
}
