//! Output safety (issue 14): outputs are replaced by a rename, never written through a
//! symbolic link, never over an input of the command or over each other, nothing is left
//! behind by a command that fails, and a scan is never written over another one's frames.

mod common;
use common::{example_scan, fresh_dir, fusebot, one_trial_bench};

use std::path::{Path, PathBuf};
use std::process::Output;

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn assert_ok(o: &Output) {
    assert!(o.status.success(), "{}", stderr(o));
}

/// Asserts exit 2 and that stderr holds every needle; returns stderr.
fn assert_refused(o: &Output, needles: &[&str]) -> String {
    let e = stderr(o);
    assert_eq!(o.status.code(), Some(2), "{e}");
    for n in needles {
        assert!(e.contains(n), "`{n}` not in: {e}");
    }
    e
}

/// The names in `dir`, sorted (hidden temporary files included).
fn entries(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

/// A file outside every output directory, holding `text`, and a symbolic link to it at `link`.
#[cfg(unix)]
fn link_outside(root: &Path, link: &Path, text: &str) -> PathBuf {
    let target = root.join("outside.txt");
    std::fs::write(&target, text).unwrap();
    std::os::unix::fs::symlink(&target, link).unwrap();
    target
}

#[test]
fn map_replaces_its_outputs_by_rename_never_rewriting_them_in_place() {
    // A hard link shares the file's contents: written in place (what a kill could cut short),
    // the link would see the new bytes; replaced by a rename, it keeps the old ones.
    let scan = example_scan("rename");
    let out = fresh_dir("rename-out");
    let (npy, png) = (out.join("vis.npy"), out.join("vis.png"));
    for p in [&npy, &out.join("vis.json"), &png] {
        std::fs::write(p, "old").unwrap();
    }
    std::fs::hard_link(&npy, out.join("npy.link")).unwrap();
    std::fs::hard_link(&png, out.join("png.link")).unwrap();
    assert_ok(&fusebot(&[
        "map",
        s(&scan),
        "--out",
        s(&npy),
        "--png",
        s(&png),
    ]));
    assert_eq!(std::fs::read(out.join("npy.link")).unwrap(), b"old");
    assert_eq!(std::fs::read(out.join("png.link")).unwrap(), b"old");
    assert!(std::fs::read(&npy).unwrap().starts_with(b"\x93NUMPY"));
    // No temporary file is left beside them.
    assert_eq!(
        entries(&out),
        ["npy.link", "png.link", "vis.json", "vis.npy", "vis.png"]
    );
}

#[cfg(unix)]
#[test]
fn map_refuses_to_write_through_a_symlink() {
    let scan = example_scan("link-map");
    let out = fresh_dir("link-map-out");
    let npy = out.join("vis.npy");
    let target = link_outside(&out, &npy, "keep");
    let r = fusebot(&["map", s(&scan), "--out", s(&npy)]);
    assert_refused(&r, &[s(&npy), "symbolic link", "cannot write"]);
    assert_eq!(std::fs::read_to_string(&target).unwrap(), "keep");
    // The sidecar too.
    std::fs::remove_file(&npy).unwrap();
    let side = out.join("vis.json");
    std::os::unix::fs::symlink(&target, &side).unwrap();
    let r = fusebot(&["map", s(&scan), "--out", s(&npy)]);
    assert_refused(&r, &[s(&side), "symbolic link"]);
    assert_eq!(std::fs::read_to_string(&target).unwrap(), "keep");
    assert!(!npy.exists(), "no map without its sidecar");
}

#[cfg(unix)]
#[test]
fn a_symlink_inside_an_out_directory_is_refused() {
    let scan = example_scan("link-dir");
    let out = fresh_dir("link-dir-out");
    let link = out.join("000.points.bin");
    let target = link_outside(&out, &link, "keep");
    let r = fusebot(&["export-points", s(&scan), "--out", s(&out)]);
    assert_refused(&r, &[s(&link), "symbolic link"]);
    assert_eq!(std::fs::read_to_string(&target).unwrap(), "keep");
    assert!(!out.join("001.points.bin").exists(), "nothing written");
}

#[test]
fn map_refuses_an_out_whose_sidecar_is_the_scans_intrinsics() {
    let scan = example_scan("sidecar-input");
    let intrinsics = scan.join("intrinsics.json");
    let before = std::fs::read(&intrinsics).unwrap();
    let out = scan.join("intrinsics.npy");
    let r = fusebot(&["map", s(&scan), "--out", s(&out)]);
    // Both paths: the sidecar written and the input it would overwrite (the same file here).
    let e = assert_refused(&r, &[s(&out), s(&intrinsics), "an input of this command"]);
    assert!(e.contains("sidecar"), "{e}");
    assert_eq!(std::fs::read(&intrinsics).unwrap(), before);
    assert!(!out.exists());
}

#[test]
fn an_out_that_is_its_own_sidecar_is_refused() {
    let scan = example_scan("own-sidecar");
    let out = fresh_dir("own-sidecar-out");
    let grid = out.join("x.json");
    let r = fusebot(&["distribution", s(&scan), "--out", s(&grid)]);
    assert_refused(&r, &[s(&grid), "sidecar", "goes to the same file"]);
    assert!(entries(&out).is_empty(), "{:?}", entries(&out));
}

#[test]
fn an_output_over_an_input_is_refused_naming_both() {
    // localize: its own rfid.csv.
    let scan = example_scan("over-input");
    let rfid = scan.join("rfid.csv");
    let before = std::fs::read(&rfid).unwrap();
    let r = fusebot(&["localize", s(&scan), "--out", s(&rfid)]);
    assert_refused(&r, &[s(&rfid), "an input of this command"]);
    assert_eq!(std::fs::read(&rfid).unwrap(), before);
    // A spelling through `..` is the same file.
    let frames = scan.join("frames");
    let pose = frames.join("../frames/000.pose.json");
    let r = fusebot(&["plan", s(&scan), "--analytic", "--out", s(&pose)]);
    assert_refused(&r, &["000.pose.json", "an input of this command"]);
    assert!(
        std::fs::read_to_string(frames.join("000.pose.json"))
            .unwrap()
            .contains("translation")
    );
    // grasp-model fit: the log it reads.
    let dir = fresh_dir("over-input-log");
    let log = dir.join("attempts.jsonl");
    std::fs::write(&log, attempts_log()).unwrap();
    let r = fusebot(&["grasp-model", "fit", s(&log), "--out", s(&log)]);
    assert_refused(&r, &[s(&log), "an input of this command"]);
    assert_eq!(std::fs::read_to_string(&log).unwrap(), attempts_log());
}

/// Four plain attempt records, two lifted and two not.
fn attempts_log() -> String {
    (0..4)
        .map(|i| {
            format!(
                "{{\"type\": \"attempt\", \"lifted\": {}, \"features\": {{\"map_quality\": null, \
                 \"jaw_clearance_m\": {}, \"chord_width_m\": 0.05, \"width_margin_m\": 0.03, \
                 \"covered_fraction\": {}, \"higher_neighbours\": 1, \"mask_area_m2\": 0.004, \
                 \"top_height_m\": 0.09, \"height_above_jaws_m\": 0.03, \"centre_offset_m\": 0.004, \
                 \"roundness\": 0.6, \"valid_depth_fraction\": 0.97, \"at_image_border\": false}}}}\n",
                i % 2 == 0,
                0.01 * i as f64,
                0.2 * i as f64
            )
        })
        .collect()
}

#[test]
fn map_with_a_png_that_is_a_directory_leaves_nothing_and_says_cannot_write() {
    let scan = example_scan("png-dir");
    let out = fresh_dir("png-dir-out");
    let dir = out.join("picture");
    std::fs::create_dir(&dir).unwrap();
    let r = fusebot(&[
        "map",
        s(&scan),
        "--out",
        s(&out.join("vis.npy")),
        "--png",
        s(&dir),
    ]);
    let e = assert_refused(&r, &[s(&dir), "cannot write", "directory"]);
    assert!(!e.contains("cannot read"), "{e}");
    assert_eq!(
        entries(&out),
        ["picture"],
        "no .npy, .json or temporary file"
    );
    // An output in a directory to be created leaves no empty directory behind either.
    let r = fusebot(&[
        "map",
        s(&scan),
        "--out",
        s(&out.join("new/vis.npy")),
        "--png",
        s(&dir),
    ]);
    assert_refused(&r, &["cannot write"]);
    assert_eq!(entries(&out), ["picture"]);
}

/// Adds a ninth frame (a copy of frame 0) to `scan`, as an older, longer scan would have.
fn add_stale_frame(scan: &Path, depth_ext: &str) {
    let f = scan.join("frames");
    std::fs::copy(
        f.join(format!("000.depth.{depth_ext}")),
        f.join(format!("099.depth.{depth_ext}")),
    )
    .unwrap();
    std::fs::copy(f.join("000.pose.json"), f.join("099.pose.json")).unwrap();
    std::fs::write(scan.join("tags.json"), "{\"tags\": []}").unwrap();
}

#[test]
fn render_refuses_a_non_empty_directory_and_force_replaces_the_old_scan() {
    let root = fresh_dir("render-force");
    let scan = root.join("scan");
    assert_ok(&fusebot(&["render", "--seed", "4", "--out", s(&scan)]));
    let frames = fusebot_core::io::Scan::open(&scan).unwrap().frames.len();
    add_stale_frame(&scan, "png");
    std::fs::write(scan.join("notes.txt"), "mine").unwrap();
    let r = fusebot(&["render", "--seed", "5", "--out", s(&scan)]);
    assert_refused(&r, &[s(&scan), "not empty", "--force"]);
    assert!(
        scan.join("frames/099.depth.png").exists(),
        "refused: nothing changed"
    );
    assert_ok(&fusebot(&[
        "render",
        "--seed",
        "5",
        "--force",
        "--out",
        s(&scan),
    ]));
    let after = fusebot_core::io::Scan::open(&scan).unwrap();
    assert_eq!(
        after.frames.len(),
        frames,
        "the old scan's extra frame is gone"
    );
    assert!(
        !scan.join("tags.json").exists(),
        "the old scan's tags are gone"
    );
    assert!(scan.join("truth.json").exists());
    assert_eq!(
        std::fs::read_to_string(scan.join("notes.txt")).unwrap(),
        "mine"
    );
}

#[test]
fn example_force_removes_the_old_scans_extra_frames() {
    let scan = example_scan("example-force");
    let frames = fusebot_core::io::Scan::open(&scan).unwrap().frames.len();
    add_stale_frame(&scan, "png");
    std::fs::write(scan.join("truth.json"), "{}").unwrap();
    let r = fusebot(&["example", "--out", s(&scan)]);
    assert_refused(&r, &["not empty"]);
    assert_ok(&fusebot(&["example", "--force", "--out", s(&scan)]));
    assert_eq!(
        fusebot_core::io::Scan::open(&scan).unwrap().frames.len(),
        frames
    );
    assert!(
        !scan.join("truth.json").exists(),
        "another scan's ground truth is gone"
    );
}

#[cfg(unix)]
#[test]
fn bench_refuses_a_symlinked_results_file() {
    let out = fresh_dir("bench-link");
    let results = out.join("results.jsonl");
    let target = link_outside(&out, &results, "");
    let r = fusebot(&one_trial_bench(&out, "3", &[]));
    assert_refused(&r, &[s(&results), "symbolic link"]);
    assert_eq!(std::fs::read_to_string(&target).unwrap(), "");
}

#[test]
fn bench_merge_is_contained_atomic_and_never_over_its_inputs() {
    let root = fresh_dir("merge-safety");
    let shard = root.join("shard");
    assert_ok(&fusebot(&one_trial_bench(&shard, "3", &[])));
    let results = shard.join("results.jsonl");
    let before = std::fs::read(&results).unwrap();
    // Into its own input.
    let r = common::bench_merge(&[&shard], &shard);
    assert_refused(&r, &[s(&results), "an input of this command"]);
    assert_eq!(std::fs::read(&results).unwrap(), before);
    // Reports are replaced by a rename: a hard link keeps the old summary.
    let merged = root.join("merged");
    assert_ok(&common::bench_merge(&[&shard], &merged));
    std::fs::write(merged.join("summary.md"), "old").unwrap();
    std::fs::hard_link(merged.join("summary.md"), root.join("summary.link")).unwrap();
    assert_ok(&common::bench_merge(&[&shard], &merged));
    assert_eq!(
        std::fs::read_to_string(root.join("summary.link")).unwrap(),
        "old"
    );
    assert!(
        std::fs::read_to_string(merged.join("summary.md"))
            .unwrap()
            .contains("table3")
    );
    // Never through a link.
    #[cfg(unix)]
    {
        let summary = merged.join("summary.md");
        std::fs::remove_file(&summary).unwrap();
        let target = link_outside(&root, &summary, "keep");
        let r = common::bench_merge(&[&shard], &merged);
        assert_refused(&r, &[s(&summary), "symbolic link"]);
        assert_eq!(std::fs::read_to_string(&target).unwrap(), "keep");
    }
}
