//! The run configuration end to end: `fusebot config --default` round trips, `--config`
//! changes what runs and what is recorded, bad files are refused by file, field and value,
//! results of different configurations are never joined, and a GG-CNN run without weights
//! stops unless the configuration asks for the analytic model.

mod common;
use common::{fresh_dir, fusebot, records};

use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn text(o: &Output) -> String {
    format!(
        "{}\n{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

fn ok(args: &[&str]) -> String {
    let o = fusebot(args);
    assert!(o.status.success(), "{args:?}: {}", text(&o));
    String::from_utf8_lossy(&o.stdout).into_owned()
}

/// `fusebot` with `FUSEBOT_MODELS` set to `models`.
fn fusebot_with_models_env(models: &str, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_fusebot"))
        .args(args)
        .env("FUSEBOT_MODELS", models)
        .output()
        .expect("run fusebot")
}

/// Records without their compute time, which varies from run to run.
fn without_compute(mut recs: Vec<Value>) -> Vec<Value> {
    for r in &mut recs {
        r.as_object_mut().unwrap().remove("compute_s");
    }
    recs
}

/// One small bench run (one largest-first trial of table3) into `out` with `extra` options.
fn bench_args<'a>(out: &'a Path, extra: &[&'a str]) -> Vec<&'a str> {
    common::one_trial_bench(out, "11", extra)
}

fn write(dir: &Path, name: &str, contents: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, contents).unwrap();
    p
}

#[test]
fn the_default_configuration_fed_back_gives_identical_results() {
    let root = fresh_dir("config-default");
    let printed = ok(&["config", "--default"]);
    assert!(
        printed.contains("[policy]") && printed.contains("tau = 0.8"),
        "{printed}"
    );
    let file = write(&root, "default.toml", &printed);
    let f = file.to_str().unwrap();
    // `fusebot config FILE` reads it back to the same text.
    assert_eq!(ok(&["config", f]), printed);
    let (a, b) = (root.join("a"), root.join("b"));
    ok(&bench_args(&a, &[]));
    ok(&bench_args(&b, &["--config", f]));
    let (ra, rb) = (records(&a), records(&b));
    assert_eq!(without_compute(ra.clone()), without_compute(rb));
    let hash = ra[0]["config_hash"].as_str().unwrap();
    assert_eq!(hash.len(), 16, "{}", ra[0]);
    // The output directory holds the effective configuration, which reads back to the hash.
    let effective = a.join("config.toml");
    assert!(std::fs::read_to_string(&effective).unwrap().contains(hash));
    let summary = std::fs::read_to_string(a.join("summary.md")).unwrap();
    assert!(summary.contains("## Configuration") && summary.contains("[localize.range]"));
    let c = root.join("c");
    ok(&bench_args(&c, &["--config", effective.to_str().unwrap()]));
    assert_eq!(records(&c)[0]["config_hash"], hash);
}

#[test]
fn config_values_change_what_runs_and_what_is_recorded() {
    let root = fresh_dir("config-tau");
    let file = write(&root, "run.toml", "[policy]\ntau = 0.5\n");
    let out = root.join("out");
    ok(&bench_args(&out, &["--config", file.to_str().unwrap()]));
    let r = &records(&out)[0];
    assert_eq!(r["tau"], "0.5", "{r}");
    // A command-line option overrides the file.
    let out2 = root.join("out2");
    ok(&bench_args(
        &out2,
        &["--config", file.to_str().unwrap(), "--tau", "0.7"],
    ));
    let r2 = &records(&out2)[0];
    assert_eq!(r2["tau"], "0.7", "{r2}");
    assert_ne!(r["config_hash"], r2["config_hash"]);
    // `run` takes it too and writes what ran.
    let run = root.join("run");
    ok(&[
        "run",
        "table3/untagged",
        "--seed",
        "11",
        "--policy",
        "largest-first",
        "--no-pictures",
        "--config",
        file.to_str().unwrap(),
        "--out",
        run.to_str().unwrap(),
    ]);
    let effective = std::fs::read_to_string(run.join("config.toml")).unwrap();
    assert!(effective.contains("tau = 0.5"), "{effective}");
    assert!(
        effective.contains(r["config_hash"].as_str().unwrap()),
        "{effective}"
    );
}

#[test]
fn bad_configuration_files_are_refused_by_file_field_and_value() {
    let root = fresh_dir("config-bad");
    let out = root.join("out");
    for (contents, field, value) in [
        ("[policy]\ntua = 0.5\n", "tua", "0.5"),
        ("[policy]\ntau = 1.5\n", "policy.tau", "1.5"),
        ("[policy]\ntau = \"high\"\n", "policy.tau", "high"),
        (
            "[map]\nresolution_m = -0.025\n",
            "map.resolution_m",
            "-0.025",
        ),
        (
            "[perception.segment]\nmin_height_m = -1.0\n",
            "perception.segment.min_height_m",
            "-1",
        ),
        ("[episode]\nmax_actions = 0\n", "episode.max_actions", "0"),
    ] {
        let file = write(&root, "bad.toml", contents);
        let o = fusebot(&bench_args(&out, &["--config", file.to_str().unwrap()]));
        let t = text(&o);
        assert_eq!(o.status.code(), Some(2), "{contents}: {t}");
        assert!(
            t.contains("bad.toml") && t.contains(field) && t.contains(value),
            "{contents}: {t}"
        );
        assert!(!t.contains("panicked"), "{t}");
    }
    // Not a regular file, and a missing one.
    for path in [root.clone(), root.join("absent.toml")] {
        let o = fusebot(&["config", path.to_str().unwrap()]);
        assert_eq!(o.status.code(), Some(2), "{}", text(&o));
        assert!(text(&o).contains(path.to_str().unwrap()), "{}", text(&o));
    }
    assert!(!out.join("results.jsonl").exists());
}

#[test]
fn resume_and_merge_refuse_results_of_another_configuration() {
    let root = fresh_dir("config-mixed");
    let other = write(&root, "other.toml", "[episode]\nmax_actions = 12\n");
    let (a, b) = (root.join("a"), root.join("b"));
    ok(&bench_args(&a, &[]));
    ok(&bench_args(&b, &["--config", other.to_str().unwrap()]));
    let (ha, hb) = (
        records(&a)[0]["config_hash"].as_str().unwrap().to_owned(),
        records(&b)[0]["config_hash"].as_str().unwrap().to_owned(),
    );
    assert_ne!(ha, hb);
    // Resume into a with the other configuration.
    let before = records(&a);
    let o = fusebot(&bench_args(&a, &["--config", other.to_str().unwrap()]));
    let t = text(&o);
    assert_eq!(o.status.code(), Some(2), "{t}");
    assert!(t.contains(&ha) && t.contains(&hb), "{t}");
    assert_eq!(records(&a), before);
    // Merge a and b.
    let merged = root.join("merged");
    let o = common::bench_merge(&[&a, &b], &merged);
    let t = text(&o);
    assert_eq!(o.status.code(), Some(2), "{t}");
    assert!(t.contains(&ha) && t.contains(&hb), "{t}");
    assert!(!merged.join("results.jsonl").exists());
    // Records written before config_hash existed still load (and merge among themselves).
    let old = root.join("old");
    std::fs::create_dir_all(&old).unwrap();
    let mut r = before[0].clone();
    r.as_object_mut().unwrap().remove("config_hash");
    write(&old, "results.jsonl", &format!("{r}\n"));
    let merged_old = root.join("merged-old");
    let o = common::bench_merge(&[&old], &merged_old);
    assert!(o.status.success(), "{}", text(&o));
    assert_eq!(records(&merged_old)[0]["config_hash"], "");
}

#[test]
fn missing_ggcnn_weights_stop_the_run_unless_the_analytic_model_is_asked_for() {
    let root = fresh_dir("config-weights");
    let out = root.join("out");
    // Raw scoring reads the grasp maps' quality: GG-CNN is needed.
    let raw = bench_args(&out, &["--grasp-scoring", "raw"]);
    let o = fusebot_with_models_env("/nonexistent/models", &raw);
    let t = text(&o);
    assert_eq!(o.status.code(), Some(2), "{t}");
    assert!(
        t.contains("/nonexistent/models") && t.contains("GG-CNN"),
        "{t}"
    );
    let o = fusebot(&bench_args(
        &out,
        &["--grasp-scoring", "raw", "--models", "/nonexistent/models"],
    ));
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(!out.join("results.jsonl").exists());
    // The configuration asks for the analytic model: no weights are looked for.
    let analytic = write(
        &root,
        "analytic.toml",
        "[perception]\ngrasp_model = \"analytic\"\ngrasp_scoring = \"raw\"\n",
    );
    let o = fusebot_with_models_env(
        "/nonexistent/models",
        &bench_args(&out, &["--config", analytic.to_str().unwrap()]),
    );
    assert!(o.status.success(), "{}", text(&o));
    assert_eq!(records(&out)[0]["grasp_model"], "analytic/raw");
    // The shipped calibrated model does not read the maps' quality: no weights are needed.
    let calibrated = root.join("calibrated");
    let o = fusebot_with_models_env("/nonexistent/models", &bench_args(&calibrated, &[]));
    assert!(o.status.success(), "{}", text(&o));
    let effective = std::fs::read_to_string(calibrated.join("config.toml")).unwrap();
    assert!(
        effective.contains("grasp_model = \"analytic\""),
        "{effective}"
    );
}

#[test]
fn plan_takes_the_configuration_and_needs_weights_for_ggcnn() {
    let scan = common::example_scan("config-plan");
    let root = scan.parent().unwrap().to_owned();
    let out = root.join("decision.json");
    let (s, d) = (scan.to_str().unwrap(), out.to_str().unwrap());
    let o = fusebot_with_models_env("/nonexistent/models", &["plan", s, "--out", d]);
    let t = text(&o);
    assert_eq!(o.status.code(), Some(2), "{t}");
    assert!(t.contains("/nonexistent/models"), "{t}");
    assert!(!out.exists());
    let file = write(
        &root,
        "plan.toml",
        "[perception]\ngrasp_model = \"analytic\"\n[policy]\ntau = 0.6\ngamma = 0.9\n",
    );
    let f = file.to_str().unwrap();
    let o = fusebot_with_models_env(
        "/nonexistent/models",
        &["plan", s, "--out", d, "--config", f],
    );
    assert!(o.status.success(), "{}", text(&o));
    let decision: Value = serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap();
    assert_eq!(decision["grasp_model"], "analytic");
    assert_eq!(decision["tau"], 0.6);
    assert_eq!(decision["gamma"], 0.9);
    assert_eq!(decision["config_hash"].as_str().unwrap().len(), 16);
}
