//! `fusebot localize SCAN [--out tags.json]`: `rfid.csv` → `tags.json`, and
//! `fusebot localize-accuracy`: the localization accuracy protocol.
//!
//! `localize` needs only `SCAN/scan.toml` (for the workspace box) and `SCAN/rfid.csv`; depth
//! frames and intrinsics are not read.

use crate::exit::BadInput;
use fusebot_core::io::Outputs;
use fusebot_core::io::scan_config::read_scan_config;
use fusebot_core::io::tags::tags_json;
use fusebot_core::rf::accuracy::{AccuracyProtocol, AccuracyReport, run_accuracy};
use fusebot_core::rf::localize::{LocalizeParams, Method, localize_all};
use fusebot_core::rf::model::ReaderModel;
use std::path::PathBuf;

/// Arguments of `fusebot localize`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The scan directory (reads `scan.toml` and `rfid.csv` only).
    pub scan: PathBuf,
    /// Where to write the localized tags (default `SCAN/tags.json`).
    #[arg(long)]
    pub out: Option<PathBuf>,
}

/// Localizes every tag of a scan's `rfid.csv` and writes `tags.json`.
pub fn run(a: Args) -> anyhow::Result<()> {
    if !a.scan.is_dir() {
        return Err(BadInput(format!("{}: missing scan directory", a.scan.display())).into());
    }
    let inputs = [a.scan.join("scan.toml"), a.scan.join("rfid.csv")];
    let config = read_scan_config(&inputs[0])?;
    let reads = fusebot_core::io::rfid_csv::read_rfid_csv(&inputs[1])?;
    let doc = localize_all(&reads, &config.workspace, &LocalizeParams::default());
    let out = a.out.unwrap_or_else(|| a.scan.join("tags.json"));
    let mut outputs = Outputs::protecting(&inputs);
    outputs.put(&out, "the localized tags", tags_json(&doc).as_bytes())?;
    outputs.commit()?;
    println!(
        "{} reads: {} tags localized, {} not localized -> {}",
        reads.len(),
        doc.tags.len(),
        doc.unlocalized.len(),
        out.display()
    );
    for u in &doc.unlocalized {
        println!("  {}: {}", u.epc, u.reason);
    }
    Ok(())
}

/// Arguments of `fusebot localize-accuracy`.
#[derive(Debug, clap::Args)]
pub struct AccuracyArgs {
    /// Number of random tags.
    #[arg(long, default_value_t = 1000)]
    pub tags: usize,
    /// Seed of the tag positions and the reader noise.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Which path to measure: range, phase or both.
    #[arg(long, default_value = "both")]
    pub method: String,
}

fn describe(r: &AccuracyReport) -> String {
    let row = |name: &str, s: &fusebot_core::rf::accuracy::ErrorStats| {
        let failures: Vec<String> = s.failures.iter().map(|(k, n)| format!("{n} {k}")).collect();
        let failures = if failures.is_empty() {
            String::new()
        } else {
            format!(" (not localized: {})", failures.join(", "))
        };
        format!(
            "  {name:<17} {:>4} tags, {:>4} localized: median {:.2} cm, p90 {:.2} cm, max {:.2} cm{failures}\n",
            s.tags,
            s.localized,
            100.0 * s.median_m,
            100.0 * s.p90_m,
            100.0 * s.max_m
        )
    };
    format!(
        "{} path: {:.3} ms per tag (one thread)\n{}{}",
        r.method.as_str(),
        1e3 * r.seconds_per_tag,
        row("under footprint", &r.under_footprint),
        row("outside footprint", &r.outside_footprint)
    )
}

/// Runs the accuracy protocol with the default reader model and localizer settings and prints
/// the median and 90th-percentile 3D errors.
pub fn run_accuracy_cmd(a: AccuracyArgs) -> anyhow::Result<()> {
    let methods = match a.method.as_str() {
        "range" => vec![Method::Range],
        "phase" => vec![Method::Phase],
        "both" => vec![Method::Range, Method::Phase],
        other => {
            return Err(
                BadInput(format!("--method {other:?}: expected range, phase or both")).into(),
            );
        }
    };
    let protocol = AccuracyProtocol {
        tags: a.tags,
        seed: a.seed,
        ..Default::default()
    };
    println!(
        "{} tags in [{:?}, {:?}] m; {} stops on a {} m square at z = {} m; {} channels per stop (phase); seed {}",
        protocol.tags,
        protocol.volume_min,
        protocol.volume_max,
        protocol.stops,
        protocol.scan_side_m,
        protocol.scan_height_m,
        protocol.channels_per_stop,
        protocol.seed
    );
    for m in methods {
        let r = run_accuracy(
            &protocol,
            &ReaderModel::default(),
            &LocalizeParams::default(),
            m,
        );
        print!("{}", describe(&r));
    }
    Ok(())
}
