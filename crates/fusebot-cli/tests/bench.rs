//! `fusebot bench` and `fusebot run` end to end: outputs, resume, shards and merge, bad input.

mod common;
use common::{fresh_dir, fusebot, records};

use serde_json::Value;
use std::collections::BTreeSet;
use std::path::Path;

fn ok(args: &[&str]) -> String {
    let r = fusebot(args);
    assert!(
        r.status.success(),
        "{args:?}: {}\n{}",
        String::from_utf8_lossy(&r.stdout),
        String::from_utf8_lossy(&r.stderr)
    );
    String::from_utf8_lossy(&r.stdout).into_owned()
}

fn key(v: &Value) -> (String, String, u64, String) {
    (
        v["suite"].as_str().unwrap().to_owned(),
        v["cell"].as_str().unwrap().to_owned(),
        v["scene_seed"].as_u64().unwrap(),
        v["policy"].as_str().unwrap().to_owned(),
    )
}

#[test]
fn bench_on_three_trials_writes_results_summary_and_plots_and_resumes() {
    let out = fresh_dir("bench3");
    let o = out.to_str().unwrap();
    let args = [
        "bench",
        "table1",
        "--trials",
        "3",
        "--seed",
        "7",
        "--out",
        o,
        "--jobs",
        "2",
        "--analytic",
        "--quiet",
        "--policies",
        "fusebot,xray",
    ];
    let stdout = ok(&args);
    assert!(stdout.contains("## table1"), "{stdout}");
    let recs = records(&out);
    assert_eq!(recs.len(), 2 * 3 * 2, "2 cells × 3 scenes × 2 policies");
    for r in &recs {
        for field in [
            "suite",
            "scene_seed",
            "policy",
            "target_tagged",
            "n_tags",
            "success",
            "actions",
            "time_s",
        ] {
            assert!(!r[field].is_null(), "{field} missing in {r}");
        }
        assert_eq!(r["target_tagged"], r["cell"] == "tagged", "{r}");
        let a = r["actions"].as_u64().unwrap();
        assert!(a <= 15, "{r}");
        if r["success"] == true {
            assert!(a >= 1 && r["failure"].is_null(), "{r}");
        } else {
            assert!(r["failure"].is_string(), "{r}");
        }
    }
    // Paired: both policies met the same scenes.
    let seeds = |p: &str| -> BTreeSet<(String, u64)> {
        recs.iter()
            .filter(|r| r["policy"] == p)
            .map(|r| {
                (
                    r["cell"].as_str().unwrap().to_owned(),
                    r["scene_seed"].as_u64().unwrap(),
                )
            })
            .collect()
    };
    assert_eq!(seeds("fusebot"), seeds("xray"));
    assert_eq!(
        seeds("xray").iter().map(|s| s.1).collect::<BTreeSet<_>>(),
        [7, 8, 9].into()
    );
    let summary = std::fs::read_to_string(out.join("summary.md")).unwrap();
    assert!(summary.contains("| untagged | fusebot | 3 |"), "{summary}");
    assert!(summary.contains("fusebot − xray"), "{summary}");
    for f in ["table1_actions.png", "table1_cdf.png"] {
        assert!(std::fs::metadata(out.join(f)).unwrap().len() > 1000, "{f}");
    }
    let log = out.join("logs/table1/untagged/7_fusebot.jsonl");
    let lines: Vec<Value> = std::fs::read_to_string(&log)
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(lines.first().unwrap()["type"], "episode");
    assert_eq!(lines.last().unwrap()["type"], "result");
    let steps = lines.iter().filter(|l| l["type"] == "step").count() as u64;
    let first = recs
        .iter()
        .find(|r| r["cell"] == "untagged" && r["policy"] == "fusebot" && r["scene_seed"] == 7)
        .unwrap();
    assert!(steps >= first["actions"].as_u64().unwrap());

    // Every record names what made it.
    for r in &recs {
        assert!(
            r["grasp_model"]
                .as_str()
                .unwrap()
                .starts_with("analytic/calibrated-"),
            "{r}"
        );
        assert_eq!(r["rf_kernel"], "occupancy", "{r}");
        assert_eq!(r["target_kernel"], "paper", "{r}");
        assert_eq!(r["tau"], "0.8", "{r}");
        assert_eq!(r["burial"], "paper", "{r}");
    }
    assert!(
        summary.contains("Made with: grasp model analytic/calibrated-"),
        "{summary}"
    );
    // The step log carries what the robot saw of each grasp.
    let grasped: Vec<&Value> = lines
        .iter()
        .filter(|l| l["type"] == "step" && !l["grasp"].is_null())
        .collect();
    assert!(!grasped.is_empty());
    for l in grasped {
        let f = &l["grasp"]["features"];
        if !f.is_null() {
            assert!(
                f["jaw_clearance_m"].is_number() && f["mask_area_m2"].is_number(),
                "{l}"
            );
        }
    }

    // Resume: nothing runs again, nothing is lost.
    let again = ok(&args);
    assert!(again.contains("0 run now"), "{again}");
    assert_eq!(records(&out), recs);

    // Another configuration does not mix into the same results.
    let mut other = args.to_vec();
    other.extend(["--rf-kernel", "paper"]);
    let r = fusebot(&other);
    assert_eq!(r.status.code(), Some(2));
    let err = String::from_utf8_lossy(&r.stderr);
    assert!(
        err.contains("RF kernel occupancy") && err.contains("RF kernel paper"),
        "{err}"
    );
    assert_eq!(records(&out), recs);
    let mut other = args.to_vec();
    other.extend(["--target-kernel", "fit"]);
    let r = fusebot(&other);
    assert_eq!(r.status.code(), Some(2));
    let err = String::from_utf8_lossy(&r.stderr);
    assert!(
        err.contains("target kernel paper") && err.contains("target kernel fit"),
        "{err}"
    );
    assert_eq!(records(&out), recs);
}

#[test]
fn merge_refuses_results_of_different_configurations() {
    let root = fresh_dir("mixed");
    let a = root.join("a");
    let b = root.join("b");
    let run = |dir: &Path, extra: &[&str]| {
        ok(&common::one_trial_bench(dir, "3", extra));
    };
    run(&a, &[]);
    run(&b, &["--tau", "0.5"]);
    let merged = root.join("merged");
    let r = common::bench_merge(&[&a, &b], &merged);
    assert_eq!(r.status.code(), Some(2));
    let err = String::from_utf8_lossy(&r.stderr);
    assert!(err.contains("tau 0.5") && err.contains("tau 0.8"), "{err}");
    assert!(!merged.join("results.jsonl").exists());
}

#[test]
fn records_name_the_program_version_and_commit_and_merge_refuses_mixed_versions() {
    let root = fresh_dir("versions");
    let a = root.join("a");
    let b = root.join("b");
    ok(&common::one_trial_bench(&a, "3", &[]));
    ok(&common::one_trial_bench(&b, "4", &[]));
    let text = std::fs::read_to_string(b.join("results.jsonl")).unwrap();
    let record: serde_json::Value = serde_json::from_str(text.lines().next().unwrap()).unwrap();
    assert_eq!(record["version"], env!("CARGO_PKG_VERSION"), "{record}");
    let commit = record["commit"].as_str().unwrap();
    let hash = commit.strip_suffix("-dirty").unwrap_or(commit);
    assert!(
        commit == "unknown" || (hash.len() == 12 && hash.chars().all(|c| c.is_ascii_hexdigit())),
        "{commit}"
    );
    // Records another version of the program wrote are not joined with these.
    let older = text.replace(
        &format!("\"version\":\"{}\"", env!("CARGO_PKG_VERSION")),
        "\"version\":\"0.0.1\"",
    );
    assert_ne!(older, text);
    std::fs::write(b.join("results.jsonl"), older).unwrap();
    let merged = root.join("merged");
    let r = common::bench_merge(&[&a, &b], &merged);
    assert_eq!(r.status.code(), Some(2));
    let err = String::from_utf8_lossy(&r.stderr);
    assert!(
        err.contains("fusebot 0.0.1")
            && err.contains(&format!("fusebot {}", env!("CARGO_PKG_VERSION"))),
        "{err}"
    );
    assert!(!merged.join("results.jsonl").exists());
}

#[test]
fn shards_cover_the_plan_once_and_merge_into_one_summary() {
    let root = fresh_dir("shards");
    let mut all = Vec::new();
    for i in 0..2 {
        let d = root.join(format!("s{i}"));
        let shard = format!("{i}/2");
        ok(&[
            "bench",
            "table3",
            "--trials",
            "2",
            "--out",
            d.to_str().unwrap(),
            "--shard",
            &shard,
            "--analytic",
            "--quiet",
            "--no-logs",
        ]);
        let r = records(&d);
        assert_eq!(r.len(), 2, "shard {i}: 4 trials split in two");
        all.extend(r);
    }
    let keys: BTreeSet<_> = all.iter().map(key).collect();
    assert_eq!(keys.len(), 4, "no trial in two shards");
    let merged = root.join("merged");
    let s0 = root.join("s0");
    let s1 = root.join("s1");
    let stdout = ok(&[
        "bench",
        "merge",
        s0.to_str().unwrap(),
        s1.to_str().unwrap(),
        "--out",
        merged.to_str().unwrap(),
    ]);
    assert!(stdout.contains("merged 4 trials"), "{stdout}");
    let m: BTreeSet<_> = records(&merged).iter().map(key).collect();
    assert_eq!(m, keys);
    // Merging copies every record unchanged, every float to the last digit.
    let lines = |d: &Path| -> BTreeSet<String> {
        std::fs::read_to_string(d.join("results.jsonl"))
            .unwrap()
            .lines()
            .map(str::to_owned)
            .collect()
    };
    let shard_lines: BTreeSet<String> = lines(&s0).union(&lines(&s1)).cloned().collect();
    assert_eq!(lines(&merged), shard_lines);
    assert!(merged.join("summary.md").exists() && merged.join("table3_cdf.png").exists());
}

#[test]
fn run_writes_a_picture_per_step_and_the_log() {
    let out = fresh_dir("run");
    let args = [
        "run",
        "table1/untagged",
        "--seed",
        "2",
        "--policy",
        "xray",
        "--out",
        out.to_str().unwrap(),
        "--analytic",
    ];
    let stdout = ok(&args);
    assert!(stdout.starts_with("run xray seed 2:"), "{stdout}");
    // A picture an earlier, longer run left is removed by the next run into the directory.
    std::fs::write(out.join("step_99.png"), b"old").unwrap();
    std::fs::write(out.join("notes.txt"), b"mine").unwrap();
    ok(&args);
    assert!(!out.join("step_99.png").exists());
    assert!(out.join("notes.txt").exists(), "other files are kept");
    let log = std::fs::read_to_string(out.join("log.jsonl")).unwrap();
    let steps = log
        .lines()
        .filter(|l| l.contains("\"type\":\"step\""))
        .count();
    assert!(steps >= 1);
    for k in 1..=steps {
        assert!(out.join(format!("step_{k:02}.png")).exists(), "step {k}");
    }
    assert!(out.join("scenario.toml").exists());
}

#[test]
fn bad_bench_and_run_arguments_are_input_errors() {
    let out = fresh_dir("bad");
    let o = out.to_str().unwrap();
    for (args, needle) in [
        (
            vec!["bench", "table9", "--out", o],
            "unknown suite `table9`",
        ),
        (
            vec!["bench", "table1", "--out", o, "--shard", "2/2"],
            "shard `2/2`",
        ),
        (
            vec!["bench", "table1", "--out", o, "--policies", "magic"],
            "unknown policy `magic`",
        ),
        (
            vec!["bench", "table1", "--out", o, "--trials", "0"],
            "--trials",
        ),
        (vec!["run", "no/such", "--out", o], "no/such"),
        (
            vec!["run", "table1/untagged", "--policy", "magic", "--out", o],
            "magic",
        ),
    ] {
        let r = fusebot(&args);
        assert_eq!(r.status.code(), Some(2), "{args:?}");
        let err = String::from_utf8_lossy(&r.stderr);
        assert!(err.contains(needle), "{args:?}: {err}");
    }
}

/// `fusebot bench table1 --trials 1 --out DIR --policies xray --no-logs --quiet`.
fn bench_one_xray_trial(out: &Path) -> std::process::Output {
    fusebot(&[
        "bench",
        "table1",
        "--trials",
        "1",
        "--out",
        out.to_str().unwrap(),
        "--policies",
        "xray",
        "--no-logs",
        "--quiet",
    ])
}

/// Issue 14: two runs on one `--out` both appended the same trials. A run refuses a directory
/// whose `.lock` names a live process (here this test's own), and takes over one whose process
/// is gone.
#[test]
fn bench_refuses_an_output_directory_locked_by_a_live_run_and_takes_over_a_stale_lock() {
    let out = fresh_dir("bench-lock");
    let lock = out.join(".lock");
    let me = std::process::id();
    std::fs::write(&lock, format!("{{\"pid\": {me}, \"started_unix_s\": 0}}\n")).unwrap();
    let r = bench_one_xray_trial(&out);
    let stderr = String::from_utf8_lossy(&r.stderr);
    assert_eq!(r.status.code(), Some(2), "{stderr}");
    assert!(stderr.contains(lock.to_str().unwrap()), "{stderr}");
    assert!(stderr.contains(&format!("pid {me}")), "{stderr}");
    assert!(!out.join("results.jsonl").exists(), "nothing ran");
    assert!(lock.exists(), "the holder's lock is left alone");

    std::fs::write(&lock, "{\"pid\": 999999999, \"started_unix_s\": 0}\n").unwrap();
    let r = bench_one_xray_trial(&out);
    let stderr = String::from_utf8_lossy(&r.stderr);
    assert!(r.status.success(), "{stderr}");
    assert!(
        stderr.contains("warning") && stderr.contains("stale lock"),
        "{stderr}"
    );
    assert!(stderr.contains("pid 999999999"), "{stderr}");
    assert_eq!(records(&out).len(), 2, "both table1 cells ran");
    assert!(!lock.exists(), "the lock is removed at exit");
    let _ = std::fs::remove_dir_all(&out);
}

/// The lock is removed when the run fails too (here: results of another configuration).
#[test]
fn bench_removes_its_lock_when_the_run_fails() {
    let out = fresh_dir("bench-lock-error");
    std::fs::write(out.join("results.jsonl"), "not a record\nnor this\n").unwrap();
    let r = bench_one_xray_trial(&out);
    assert_eq!(
        r.status.code(),
        Some(2),
        "{}",
        String::from_utf8_lossy(&r.stderr)
    );
    assert!(!out.join(".lock").exists());
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn faults_are_injected_recorded_and_never_mixed() {
    let root = fresh_dir("faults");
    let out = root.join("dropout");
    ok(&common::one_trial_bench(
        &out,
        "3",
        &["--faults", "tag_dropout=1, dropped_frames=0.5"],
    ));
    let recs = records(&out);
    assert_eq!(recs[0]["faults"], "tag_dropout=1,dropped_frames=0.5");
    // Every tag is silent, so none is localized.
    assert_eq!(recs[0]["n_localized"], 0);
    // Resuming with other faults (or none) does not mix them.
    for other in [&["--faults", "extra_slip=0.1"][..], &[]] {
        let r = fusebot(&common::one_trial_bench(&out, "3", other));
        assert_eq!(r.status.code(), Some(2));
        let err = String::from_utf8_lossy(&r.stderr);
        assert!(
            err.contains("faults tag_dropout=1,dropped_frames=0.5"),
            "{err}"
        );
    }
    // A spec that cannot be used names the field and value.
    for (bad, field) in [
        ("tag_dropout=2", "tag_dropout"),
        ("holes=0.1", "holes"),
        ("depth_holes", "depth_holes"),
    ] {
        let r = fusebot(&common::one_trial_bench(
            &root.join("bad"),
            "3",
            &["--faults", bad],
        ));
        assert_eq!(r.status.code(), Some(2), "{bad}");
        let err = String::from_utf8_lossy(&r.stderr);
        assert!(err.contains(field), "{bad}: {err}");
    }
}

#[test]
fn run_logs_what_the_faults_left_it_unable_to_use() {
    let out = fresh_dir("run-faults");
    ok(&[
        "run",
        "table1/tagged",
        "--seed",
        "2",
        "--policy",
        "fusebot",
        "--out",
        out.to_str().unwrap(),
        "--analytic",
        "--no-pictures",
        "--faults",
        "tag_dropout=1,depth_holes=0.1",
    ]);
    let log = std::fs::read_to_string(out.join("log.jsonl")).unwrap();
    let lines: Vec<serde_json::Value> = log
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    let header = &lines[0];
    assert_eq!(header["faults"], "tag_dropout=1,depth_holes=0.1");
    assert_eq!(header["rfid_reads"], 0);
    let unread = header["tags_unread"].as_array().unwrap();
    assert!(!unread.is_empty(), "{header}");
    let steps: Vec<_> = lines.iter().filter(|l| l["type"] == "step").collect();
    assert!(!steps.is_empty());
    for s in steps {
        assert!(s["depth_missing"].as_f64().unwrap() >= 0.1, "{s}");
        assert_eq!(s["frames_dropped"], 0);
    }
    let scenario = std::fs::read_to_string(out.join("scenario.toml")).unwrap();
    assert!(
        scenario.contains("[faults]") && scenario.contains("tag_dropout = 1"),
        "{scenario}"
    );
}
