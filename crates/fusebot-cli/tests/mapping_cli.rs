//! The mapping commands, driven as a user would: through the binary and the scan directory.

mod common;
use common::fusebot;

use fusebot_core::io::npy::{self, NpyData};
use std::path::Path;

use common::example_scan as example;

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

#[test]
fn map_writes_uint8_classes_with_a_sidecar() {
    let scan = example("map");
    let out = scan.parent().unwrap().join("vis.npy");
    let png = scan.parent().unwrap().join("vis.png");
    let r = fusebot(&["map", s(&scan), "--out", s(&out), "--png", s(&png)]);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let a = npy::read(&out).unwrap();
    assert_eq!(a.shape, vec![32, 24, 12]);
    let NpyData::U8(v) = a.data else {
        panic!("expected uint8")
    };
    let counts = [0u8, 1, 2].map(|c| v.iter().filter(|&&x| x == c).count());
    assert!(counts.iter().all(|&n| n > 0), "{counts:?}");
    assert_eq!(counts.iter().sum::<usize>(), v.len());
    let side: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.with_extension("json")).unwrap())
            .unwrap();
    assert_eq!(side["shape"], serde_json::json!([32, 24, 12]));
    assert_eq!(side["resolution"], serde_json::json!(0.025));
    assert_eq!(side["min"], serde_json::json!([-0.4, -0.3, 0.0]));
    assert!(std::fs::read(&png).unwrap().starts_with(b"\x89PNG"));
}

#[test]
fn distribution_sums_to_one_and_render_map_draws_it() {
    let scan = example("dist");
    let dir = scan.parent().unwrap();
    let out = dir.join("p.npy");
    let r = fusebot(&["distribution", s(&scan), "--out", s(&out)]);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let a = npy::read(&out).unwrap();
    let NpyData::F32(v) = a.data else {
        panic!("expected float32")
    };
    let sum: f64 = v.iter().map(|&p| p as f64).sum();
    assert!((sum - 1.0).abs() < 1e-5, "{sum}");
    assert!(v.iter().all(|&p| p >= 0.0));
    let pic = dir.join("p.png");
    let r = fusebot(&["render-map", s(&out), "--out", s(&pic)]);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    assert!(std::fs::read(&pic).unwrap().starts_with(b"\x89PNG"));
}

/// Runs `fusebot map` on a broken scan and checks: exit code 2, the message names `file` and
/// `field`, and nothing panicked.
fn assert_bad_input(scan: &Path, file: &str, field: &str) {
    let out = scan.parent().unwrap().join("vis.npy");
    let r = fusebot(&["map", s(scan), "--out", s(&out)]);
    let err = String::from_utf8_lossy(&r.stderr);
    assert_eq!(r.status.code(), Some(2), "stderr: {err}");
    assert!(err.contains(file), "message should name {file}: {err}");
    assert!(err.contains(field), "message should name {field}: {err}");
    assert!(!err.contains("panicked"), "{err}");
    assert!(!out.exists(), "no output on bad input");
}

#[test]
fn a_missing_file_is_named() {
    let scan = example("missing");
    std::fs::remove_file(scan.join("intrinsics.json")).unwrap();
    assert_bad_input(&scan, "intrinsics.json", "missing");
    let r = fusebot(&["map", "/nonexistent/scan", "--out", "/tmp/x.npy"]);
    assert_eq!(r.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&r.stderr).contains("/nonexistent/scan"));
}

#[test]
fn an_eight_bit_depth_png_is_rejected() {
    let scan = example("bitdepth");
    fusebot_core::io::png_image::write_gray8(
        &scan.join("frames/003.depth.png"),
        320,
        240,
        &vec![100u8; 320 * 240],
    )
    .unwrap();
    assert_bad_input(&scan, "003.depth.png", "bit_depth");
}

#[test]
fn nan_in_a_pose_is_named() {
    let scan = example("nan");
    std::fs::write(
        scan.join("frames/002.pose.json"),
        r#"{"translation": [0.1, NaN, 0.5], "rotation_xyzw": [1, 0, 0, 0]}"#,
    )
    .unwrap();
    assert_bad_input(&scan, "002.pose.json", "translation[1]");
}

#[test]
fn intrinsics_that_disagree_with_the_image_are_named() {
    let scan = example("size");
    let path = scan.join("intrinsics.json");
    let text = std::fs::read_to_string(&path)
        .unwrap()
        .replace("\"width\": 320", "\"width\": 640");
    std::fs::write(&path, text).unwrap();
    assert_bad_input(&scan, "intrinsics.json", "width");
}

#[test]
fn an_empty_workspace_and_a_zero_resolution_are_named() {
    let scan = example("workspace");
    let path = scan.join("scan.toml");
    let text = std::fs::read_to_string(&path).unwrap();
    std::fs::write(
        &path,
        text.replace("max = [0.4, 0.3, 0.3]", "max = [0.4, -0.3, 0.3]"),
    )
    .unwrap();
    assert_bad_input(&scan, "scan.toml", "workspace.min");
    std::fs::write(&path, text.replace("resolution = 0.025", "resolution = 0")).unwrap();
    assert_bad_input(&scan, "scan.toml", "workspace.resolution");
}

#[test]
fn a_depth_image_without_a_pose_is_named() {
    let scan = example("nopose");
    std::fs::remove_file(scan.join("frames/004.pose.json")).unwrap();
    assert_bad_input(&scan, "004.pose.json", "missing");
}

#[test]
fn a_float_depth_npy_frame_is_read_in_metres() {
    let scan = example("npy");
    let png = scan.join("frames/000.depth.png");
    let (w, h, raw) = fusebot_core::io::png_image::read_gray16(&png, "depth").unwrap();
    let metres: Vec<f32> = raw.iter().map(|&v| v as f32 * 0.001).collect();
    npy::write(&scan.join("frames/000.depth.npy"), &[h, w], &metres).unwrap();
    std::fs::remove_file(&png).unwrap();
    let dir = scan.parent().unwrap();
    let (a, b) = (dir.join("a.npy"), dir.join("b.npy"));
    assert!(fusebot(&["map", s(&scan), "--out", s(&a)]).status.success());
    // Same map as from the PNG it was made from.
    let orig = example("npy-orig");
    assert!(fusebot(&["map", s(&orig), "--out", s(&b)]).status.success());
    assert_eq!(npy::read(&a).unwrap(), npy::read(&b).unwrap());
}

#[test]
fn distribution_without_a_target_names_the_field() {
    let scan = example("notarget");
    let path = scan.join("scan.toml");
    let text = std::fs::read_to_string(&path).unwrap();
    let cut = text.find("[target]").unwrap();
    std::fs::write(&path, &text[..cut]).unwrap();
    let r = fusebot(&[
        "distribution",
        s(&scan),
        "--out",
        s(&scan.parent().unwrap().join("p.npy")),
    ]);
    let err = String::from_utf8_lossy(&r.stderr);
    assert_eq!(r.status.code(), Some(2), "{err}");
    assert!(
        err.contains("scan.toml") && err.contains("target.dims_m"),
        "{err}"
    );
}

#[test]
fn render_map_on_a_scan_draws_map_and_distribution() {
    let scan = example("render-scan");
    let out = scan.parent().unwrap().join("pictures");
    let r = fusebot(&["render-map", s(&scan), "--out", s(&out)]);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    for f in ["vis.png", "p.png"] {
        assert!(
            std::fs::read(out.join(f)).unwrap().starts_with(b"\x89PNG"),
            "{f}"
        );
    }
}

fn sidecar(npy_path: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(npy_path.with_extension("json")).unwrap())
        .unwrap()
}

#[test]
fn distribution_localizes_rfid_csv_unless_tags_json_is_asked_for() {
    let scan = example("tagsource");
    let dir = scan.parent().unwrap();
    let p = dir.join("p.npy");
    assert!(
        fusebot(&["distribution", s(&scan), "--out", s(&p)])
            .status
            .success()
    );
    let side = sidecar(&p);
    assert_eq!(side["tag_source"], "rfid.csv");
    assert_eq!(side["kernels"].as_array().unwrap().len(), 3);
    // A tags.json with a single tag is used only with --use-tags-json.
    std::fs::write(
        scan.join("tags.json"),
        r#"{"tags": [{"epc": "E200001", "position": [-0.24, 0.08, 0.04]}]}"#,
    )
    .unwrap();
    assert!(
        fusebot(&["distribution", s(&scan), "--out", s(&p)])
            .status
            .success()
    );
    assert_eq!(sidecar(&p)["tag_source"], "rfid.csv");
    assert!(
        fusebot(&["distribution", s(&scan), "--out", s(&p), "--use-tags-json"])
            .status
            .success()
    );
    let side = sidecar(&p);
    assert_eq!(side["tag_source"], "tags.json");
    assert_eq!(side["kernels"], serde_json::json!(["E200001"]));
}

#[test]
fn the_tagged_pile_loses_probability_to_the_untagged_one() {
    // The example buries the target in pile 1 (x < 0); pile 2 (x > 0) holds the tagged boxes.
    let scan = example("piles");
    let dir = scan.parent().unwrap();
    let run = |out: &Path, model: &str| {
        let r = fusebot(&[
            "distribution",
            s(&scan),
            "--out",
            s(out),
            "--rf-kernel",
            model,
        ]);
        assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    };
    let (with, with_paper) = (dir.join("with.npy"), dir.join("with-paper.npy"));
    run(&with, "occupancy");
    run(&with_paper, "paper");
    std::fs::remove_file(scan.join("rfid.csv")).unwrap();
    let without = dir.join("without.npy");
    run(&without, "occupancy");
    // Pile 2 spans x in [0.10, 0.30] m, y in [-0.04, 0.20] m: voxels ix 20..28, iy 10..20 of the
    // (32, 24, 12) grid whose min is (-0.4, -0.3, 0).
    let pile2 = |p: &Path| {
        let NpyData::F32(v) = npy::read(p).unwrap().data else {
            panic!()
        };
        let in_pile =
            |i: usize| (20..28).contains(&(i / (24 * 12))) && (10..20).contains(&(i / 12 % 24));
        v.iter()
            .enumerate()
            .filter(|(i, _)| in_pile(*i))
            .map(|(_, &x)| x as f64)
            .sum::<f64>()
    };
    // The paper's kernel (peak 2–4 against C = 1, 14–26 cm wide) clears most of the pile.
    assert!(
        pile2(&with_paper) < 0.5 * pile2(&without),
        "{} vs {}",
        pile2(&with_paper),
        pile2(&without)
    );
    // The occupancy kernel removes only where the three tagged boxes may be (at most 1/2 at a
    // tag, any orientation): about a fifth of the pile's mass.
    assert!(
        pile2(&with) < 0.9 * pile2(&without),
        "{} vs {}",
        pile2(&with),
        pile2(&without)
    );
    assert!(pile2(&with_paper) < pile2(&with));
}

/// `fusebot distribution SCAN --out OUT EXTRA…`, which must succeed; returns OUT's bytes.
fn distribution_bytes(scan: &Path, out: &Path, extra: &[&str]) -> Vec<u8> {
    let mut args = vec!["distribution", s(scan), "--out", s(out)];
    args.extend_from_slice(extra);
    let r = fusebot(&args);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    std::fs::read(out).unwrap()
}

/// `fusebot distribution SCAN --out DIR/bad.npy FLAG gaussian` exits 2 naming the flag and the
/// value, and writes nothing; returns stderr.
fn distribution_refuses_gaussian(scan: &Path, flag: &str) -> String {
    let bad = scan.parent().unwrap().join("bad.npy");
    let r = fusebot(&["distribution", s(scan), "--out", s(&bad), flag, "gaussian"]);
    let err = String::from_utf8_lossy(&r.stderr).into_owned();
    assert_eq!(r.status.code(), Some(2), "{err}");
    assert!(err.contains(flag) && err.contains("gaussian"), "{err}");
    assert!(!bad.exists());
    err
}

#[test]
fn the_rf_kernel_flag_picks_the_model_and_rejects_unknown_names() {
    let scan = example("rf-kernel");
    let dir = scan.parent().unwrap();
    let run = |out: &Path, extra: &[&str]| distribution_bytes(&scan, out, extra);
    let default = run(&dir.join("default.npy"), &[]);
    assert_eq!(sidecar(&dir.join("default.npy"))["rf_kernel"], "occupancy");
    let occupancy = run(&dir.join("occ.npy"), &["--rf-kernel", "occupancy"]);
    assert_eq!(default, occupancy);
    let paper = run(&dir.join("paper.npy"), &["--rf-kernel", "paper"]);
    assert_eq!(sidecar(&dir.join("paper.npy"))["rf_kernel"], "paper");
    assert_ne!(paper, occupancy, "the example has tags: the models differ");
    let err = distribution_refuses_gaussian(&scan, "--rf-kernel");
    assert!(err.contains("occupancy") && err.contains("paper"), "{err}");
}

#[test]
fn the_target_kernel_flag_picks_the_model_and_rejects_unknown_names() {
    let scan = example("target-kernel");
    let dir = scan.parent().unwrap();
    let run = |out: &Path, extra: &[&str]| distribution_bytes(&scan, out, extra);
    let default = run(&dir.join("default.npy"), &[]);
    assert_eq!(sidecar(&dir.join("default.npy"))["target_kernel"], "paper");
    let paper = run(&dir.join("paper.npy"), &["--target-kernel", "paper"]);
    assert_eq!(default, paper);
    let fit = run(&dir.join("fit.npy"), &["--target-kernel", "fit"]);
    let used = sidecar(&dir.join("fit.npy"))["target_kernel"].clone();
    assert!(used == "fit" || used == "paper", "{used}");
    if used == "fit" {
        assert_ne!(fit, paper);
    }
    distribution_refuses_gaussian(&scan, "--target-kernel");
}
