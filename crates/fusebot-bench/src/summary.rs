//! The benchmark's results as Markdown, one table per suite in the manner of the paper's
//! Tables I–III, followed by FuseBot's paired per-scene comparison with every other policy.

use std::collections::HashMap;
use std::collections::hash_map::Entry;
use std::fmt::{self, Write};

use crate::record::TrialRecord;
use crate::stats::{Quantiles, median, paired_bootstrap_ci, success_rate};

/// Resamples of the bootstrap interval of each paired difference.
pub const BOOTSTRAP_RESAMPLES: usize = 10_000;

/// The seed of every bootstrap in the summary, so the same records give the same text.
pub const BOOTSTRAP_SEED: u64 = 0x00f0_5eb0;

/// The policy the others are compared with when it ran in a cell.
pub const REFERENCE_POLICY: &str = "fusebot";

/// The distinct values of `items` in order of first appearance.
pub(crate) fn first_appearance<'a>(items: impl IntoIterator<Item = &'a str>) -> Vec<&'a str> {
    let mut seen = Vec::new();
    for item in items {
        if !seen.contains(&item) {
            seen.push(item);
        }
    }
    seen
}

/// A Markdown table cell: pipes escaped, line breaks flattened.
fn cell_text(text: &str) -> String {
    text.replace('|', "\\|").replace(['\n', '\r'], " ")
}

/// `value` with `decimals` decimals, without a minus sign on a value that rounds to zero.
fn fixed(value: f64, decimals: usize) -> String {
    let text = format!("{value:.decimals$}");
    match text.strip_prefix('-') {
        Some(rest) if rest.bytes().all(|b| b == b'0' || b == b'.') => rest.to_string(),
        _ => text,
    }
}

/// The three quantiles with `decimals` decimals, or dashes when there is no sample.
fn quantile_cells(q: Option<Quantiles>, decimals: usize) -> [String; 3] {
    match q {
        Some(q) => [
            fixed(q.p10, decimals),
            fixed(q.median, decimals),
            fixed(q.p90, decimals),
        ],
        None => ["–".into(), "–".into(), "–".into()],
    }
}

/// The Markdown summary of `records`: per suite, a table with one row per (cell, policy) —
/// trials, successes, success rate (%), actions p10 / median / p90 (one decimal) and
/// search & retrieval time p10 / median / p90 (whole seconds), the quantiles over successful
/// trials only — and the paired per-scene difference of actions between `fusebot` (else the
/// cell's first policy) and each other policy, on scenes where both succeeded: pairs, mean
/// difference, its bootstrap 95 % interval ([`BOOTSTRAP_RESAMPLES`] resamples,
/// [`BOOTSTRAP_SEED`]) and the ratio of the two medians.
///
/// Suites, cells and policies appear in the order they first appear in `records`; sort the
/// records first for a fixed layout. Percentiles use numpy's linear interpolation. No records
/// give a short "no trials" text.
pub fn summary_markdown(records: &[TrialRecord]) -> String {
    let mut out = String::new();
    // Writing into a String cannot fail.
    let _ = write_summary(&mut out, records);
    out
}

/// [`summary_markdown`] into `out`.
fn write_summary(out: &mut String, records: &[TrialRecord]) -> fmt::Result {
    writeln!(out, "# Benchmark summary")?;
    writeln!(out)?;
    if records.is_empty() {
        writeln!(out, "No trials: the results are empty.")?;
        return Ok(());
    }
    let suites = first_appearance(records.iter().map(|r| r.suite.as_str()));
    writeln!(
        out,
        "{} trials in {} suite{}: {}.",
        records.len(),
        suites.len(),
        if suites.len() == 1 { "" } else { "s" },
        suites
            .iter()
            .map(|s| cell_text(s))
            .collect::<Vec<_>>()
            .join(", ")
    )?;
    let mut provenances: Vec<&crate::record::Provenance> = Vec::new();
    for r in records {
        if !provenances.contains(&&r.provenance) {
            provenances.push(&r.provenance);
        }
    }
    writeln!(out)?;
    for p in provenances {
        writeln!(
            out,
            "Made with: {p}; the policy name is the policy variant."
        )?;
    }
    for suite in suites {
        let trials: Vec<&TrialRecord> = records.iter().filter(|r| r.suite == suite).collect();
        writeln!(out)?;
        write_suite(out, suite, &trials)?;
    }
    Ok(())
}

/// One suite's trials, indexed for pairing: the first trial of each (cell, scene, policy).
struct SuiteTrials<'a> {
    /// Every trial of the suite, in input order.
    trials: &'a [&'a TrialRecord],
    /// Cells in first-appearance order.
    cells: Vec<&'a str>,
    /// Policies in first-appearance order (over the whole suite).
    policies: Vec<&'a str>,
    /// The first trial of each (cell, scene seed, policy).
    first: HashMap<(&'a str, u64, &'a str), &'a TrialRecord>,
    /// Trials that repeat an earlier (cell, scene seed, policy).
    repeats: usize,
}

impl<'a> SuiteTrials<'a> {
    fn new(trials: &'a [&'a TrialRecord]) -> Self {
        let mut first = HashMap::new();
        let mut repeats = 0;
        for r in trials {
            let key = (r.cell.as_str(), r.scene_seed, r.policy.as_str());
            match first.entry(key) {
                Entry::Occupied(_) => repeats += 1,
                Entry::Vacant(slot) => {
                    slot.insert(*r);
                }
            }
        }
        Self {
            trials,
            cells: first_appearance(trials.iter().map(|r| r.cell.as_str())),
            policies: first_appearance(trials.iter().map(|r| r.policy.as_str())),
            first,
            repeats,
        }
    }

    /// The trials of one (cell, policy), in input order.
    fn of(&self, cell: &str, policy: &str) -> Vec<&'a TrialRecord> {
        self.trials
            .iter()
            .copied()
            .filter(|r| r.cell == cell && r.policy == policy)
            .collect()
    }

    /// The policies that ran in `cell`, in the suite's order.
    fn policies_in(&self, cell: &str) -> Vec<&'a str> {
        self.policies
            .iter()
            .copied()
            .filter(|p| self.trials.iter().any(|r| r.cell == cell && r.policy == *p))
            .collect()
    }

    /// (reference actions, other actions) on the scenes of `cell` where both succeeded, in
    /// order of the reference's trials.
    fn successful_pairs(&self, cell: &str, reference: &str, other: &str) -> Vec<(f64, f64)> {
        let seeds = first_seeds(self.trials.iter().copied().filter(|r| r.cell == cell));
        seeds
            .into_iter()
            .filter_map(|seed| {
                let a = self.first.get(&(cell, seed, reference))?;
                let b = self.first.get(&(cell, seed, other))?;
                (a.success && b.success).then_some((f64::from(a.actions), f64::from(b.actions)))
            })
            .collect()
    }
}

/// The distinct scene seeds of `trials` in order of first appearance.
fn first_seeds<'a>(trials: impl Iterator<Item = &'a TrialRecord>) -> Vec<u64> {
    let mut seeds = Vec::new();
    for r in trials {
        if !seeds.contains(&r.scene_seed) {
            seeds.push(r.scene_seed);
        }
    }
    seeds
}

/// One suite's heading, table and paired comparison.
fn write_suite(out: &mut String, suite: &str, trials: &[&TrialRecord]) -> fmt::Result {
    let index = SuiteTrials::new(trials);
    writeln!(out, "## {}", cell_text(suite))?;
    writeln!(out)?;
    writeln!(
        out,
        "| cell | policy | trials | successes | success (%) | actions p10 | actions median | actions p90 | time p10 (s) | time median (s) | time p90 (s) |"
    )?;
    writeln!(
        out,
        "|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|"
    )?;
    for cell in &index.cells {
        for policy in index.policies_in(cell) {
            let runs = index.of(cell, policy);
            let successes: Vec<&TrialRecord> = runs.iter().copied().filter(|r| r.success).collect();
            let rate = success_rate(runs.iter().map(|r| r.success))
                .map_or_else(|| "–".to_string(), |f| fixed(100.0 * f, 1));
            let actions: Vec<f64> = successes.iter().map(|r| f64::from(r.actions)).collect();
            let times: Vec<f64> = successes.iter().map(|r| r.time_s).collect();
            let [a10, a50, a90] = quantile_cells(Quantiles::of(&actions), 1);
            let [t10, t50, t90] = quantile_cells(Quantiles::of(&times), 0);
            writeln!(
                out,
                "| {} | {} | {} | {} | {rate} | {a10} | {a50} | {a90} | {t10} | {t50} | {t90} |",
                cell_text(cell),
                cell_text(policy),
                runs.len(),
                successes.len(),
            )?;
        }
    }
    writeln!(out)?;
    writeln!(
        out,
        "Actions (grasp attempts) and time (robot motion, incl. the scan for policies that use it) are p10 / median / p90 over successful trials only; failed trials count in the success rate."
    )?;
    if index.repeats > 0 {
        writeln!(out)?;
        writeln!(
            out,
            "Note: {} trial{} repeat an earlier (cell, scene, policy); they count in the table, the pairing below uses the first of each.",
            index.repeats,
            if index.repeats == 1 { "" } else { "s" }
        )?;
    }
    write_paired(out, &index)
}

/// The paired comparison of one suite: reference minus each other policy, cell by cell.
fn write_paired(out: &mut String, index: &SuiteTrials<'_>) -> fmt::Result {
    let mut rows = Vec::new();
    for cell in &index.cells {
        let policies = index.policies_in(cell);
        let Some(reference) = policies
            .iter()
            .copied()
            .find(|p| *p == REFERENCE_POLICY)
            .or_else(|| policies.first().copied())
        else {
            continue;
        };
        for other in policies.iter().copied().filter(|p| *p != reference) {
            let pairs = index.successful_pairs(cell, reference, other);
            let diffs: Vec<f64> = pairs.iter().map(|(a, b)| a - b).collect();
            let (mean, interval) =
                match paired_bootstrap_ci(&diffs, BOOTSTRAP_RESAMPLES, BOOTSTRAP_SEED) {
                    Some((m, lo, hi)) => {
                        (fixed(m, 2), format!("[{}, {}]", fixed(lo, 2), fixed(hi, 2)))
                    }
                    None => ("–".into(), "–".into()),
                };
            let ours: Vec<f64> = pairs.iter().map(|(a, _)| *a).collect();
            let theirs: Vec<f64> = pairs.iter().map(|(_, b)| *b).collect();
            let ratio = match (median(&ours), median(&theirs)) {
                (Some(a), Some(b)) if b > 0.0 => fixed(a / b, 2),
                _ => "–".into(),
            };
            rows.push(format!(
                "| {} | {} − {} | {} | {mean} | {interval} | {ratio} |",
                cell_text(cell),
                cell_text(reference),
                cell_text(other),
                pairs.len(),
            ));
        }
    }
    writeln!(out)?;
    if rows.is_empty() {
        writeln!(out, "One policy per cell: no paired comparison.")?;
        return Ok(());
    }
    writeln!(
        out,
        "Paired difference in actions per scene (same scene seed), on scenes where both policies succeeded:"
    )?;
    writeln!(out)?;
    writeln!(
        out,
        "| cell | difference | pairs | mean (actions) | 95 % interval | median ratio |"
    )?;
    writeln!(out, "|---|---|---:|---:|---:|---:|")?;
    for row in rows {
        writeln!(out, "{row}")?;
    }
    writeln!(out)?;
    writeln!(
        out,
        "Negative means the first policy needed fewer grasps. Interval: percentile bootstrap of the mean, {BOOTSTRAP_RESAMPLES} resamples. Median ratio: the first policy's median actions over the second's, on the same pairs."
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    fn trial(
        cell: &str,
        seed: u64,
        policy: &str,
        actions: Option<u32>,
        time_s: f64,
    ) -> TrialRecord {
        TrialRecord {
            suite: "table1".into(),
            cell: cell.into(),
            scene_seed: seed,
            policy: policy.into(),
            target_tagged: cell == "tagged",
            n_tags: 3,
            n_localized: 3,
            piles: 1,
            distractors: 20,
            success: actions.is_some(),
            actions: actions.unwrap_or(15),
            time_s,
            scan_time_s: 20.0,
            failure: actions.is_none().then(|| "max_actions".to_string()),
            compute_s: 0.5,
            provenance: Default::default(),
        }
    }

    /// Four untagged scenes: fusebot 1, 2, 3, 4 actions; xray 2, 4, 6 and a failure.
    fn hand_made() -> Vec<TrialRecord> {
        let mut records = Vec::new();
        for (seed, (f, x)) in [(1, 2), (2, 4), (3, 6), (4, 0)].into_iter().enumerate() {
            let seed = seed as u64 + 1;
            records.push(trial(
                "untagged",
                seed,
                "fusebot",
                Some(f),
                40.0 + 10.0 * f64::from(f),
            ));
            let x = (x > 0).then_some(x);
            records.push(trial(
                "untagged",
                seed,
                "xray",
                x,
                50.0 + 10.0 * f64::from(x.unwrap_or(0)),
            ));
        }
        records
    }

    #[test]
    fn empty_input_says_no_trials() {
        let text = summary_markdown(&[]);
        assert!(text.contains("No trials"), "{text}");
    }

    #[test]
    fn table_rows_have_rates_and_quantiles() {
        let text = summary_markdown(&hand_made());
        assert!(text.contains("## table1"), "{text}");
        // fusebot: 4/4; actions 1,2,3,4 → p10 1.3, median 2.5, p90 3.7; time 50..80 → 53, 65, 77.
        assert!(
            text.contains(
                "| untagged | fusebot | 4 | 4 | 100.0 | 1.3 | 2.5 | 3.7 | 53 | 65 | 77 |"
            ),
            "{text}"
        );
        // xray: 3/4; actions 2,4,6 → p10 2.4, median 4.0, p90 5.6; time 70,90,110 → 74, 90, 106.
        assert!(
            text.contains("| untagged | xray | 4 | 3 | 75.0 | 2.4 | 4.0 | 5.6 | 74 | 90 | 106 |"),
            "{text}"
        );
        assert!(text.contains("successful trials only"), "{text}");
    }

    #[test]
    fn paired_comparison_uses_scenes_both_solved() {
        let text = summary_markdown(&hand_made());
        // Pairs (1,2), (2,4), (3,6): differences −1, −2, −3, mean −2; medians 2 / 4 = 0.50.
        let row = text
            .lines()
            .find(|l| l.starts_with("| untagged | fusebot − xray |"))
            .unwrap_or_else(|| panic!("no paired row in {text}"));
        assert!(row.contains("| 3 | -2.00 |"), "{row}");
        assert!(row.ends_with("| 0.50 |"), "{row}");
        // The bootstrap interval of three differences lies within their range, around the mean.
        let interval = row
            .split('[')
            .nth(1)
            .and_then(|rest| rest.split(']').next())
            .unwrap_or_else(|| panic!("no interval in {row}"));
        let ends: Vec<f64> = interval
            .split(", ")
            .map(|v| {
                v.parse()
                    .unwrap_or_else(|_| panic!("bad interval {interval}"))
            })
            .collect();
        assert_eq!(ends.len(), 2, "{row}");
        assert!(
            -3.0 <= ends[0] && ends[0] < -2.0 && -2.0 < ends[1] && ends[1] <= -1.0,
            "{row}"
        );
        // The text is deterministic.
        assert_eq!(text, summary_markdown(&hand_made()));
    }

    #[test]
    fn order_is_first_appearance_and_reference_falls_back() {
        let records = vec![
            trial("tagged", 1, "naive", Some(5), 90.0),
            trial("tagged", 1, "oracle", Some(1), 30.0),
            trial("untagged", 1, "oracle", Some(2), 35.0),
        ];
        let text = summary_markdown(&records);
        let tagged = text.find("| tagged | naive |").expect("tagged row");
        let untagged = text.find("| untagged | oracle |").expect("untagged row");
        assert!(tagged < untagged);
        assert!(
            text.contains("| tagged | naive − oracle | 1 | 4.00 |"),
            "{text}"
        );
    }

    #[test]
    fn policy_without_success_does_not_panic() {
        let records = vec![
            trial("3x25", 1, "fusebot", Some(3), 60.0),
            trial("3x25", 1, "random", None, 300.0),
            trial("3x25", 2, "random", None, 300.0),
        ];
        let text = summary_markdown(&records);
        assert!(
            text.contains("| 3x25 | random | 2 | 0 | 0.0 | – | – | – | – | – | – |"),
            "{text}"
        );
        assert!(
            text.contains("| 3x25 | fusebot − random | 0 | – | – | – |"),
            "{text}"
        );
    }

    #[test]
    fn repeats_are_noted_and_single_policy_has_no_comparison() {
        let records = vec![
            trial("all", 1, "fusebot", Some(3), 60.0),
            trial("all", 1, "fusebot", Some(5), 60.0),
        ];
        let text = summary_markdown(&records);
        assert!(text.contains("1 trial repeat"), "{text}");
        assert!(text.contains("no paired comparison"), "{text}");
        assert!(
            text.contains("| all | fusebot | 2 | 2 | 100.0 | 3.2 | 4.0 | 4.8 |"),
            "{text}"
        );
    }

    #[test]
    fn fixed_has_no_negative_zero() {
        assert_eq!(fixed(-0.004, 2), "0.00");
        assert_eq!(fixed(-0.4, 0), "0");
        assert_eq!(fixed(-1.26, 1), "-1.3");
        assert_eq!(fixed(2.0, 1), "2.0");
    }
}
