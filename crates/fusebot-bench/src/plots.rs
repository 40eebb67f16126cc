//! The benchmark's pictures as PNG-ready RGB images, drawn on fusebot-core's
//! [`Canvas`] (no plotting dependency):
//!
//! - [`actions_plot`]: in the manner of the paper's Fig. 6, one group of bars per cell, one bar
//!   per policy, the bar at the median actions of the successful trials and the whisker from
//!   p10 to p90;
//! - [`cdf_plot`]: per policy, the fraction of all trials that succeeded within k actions, for
//!   k = 0..=15.
//!
//! Both are [`PLOT_WIDTH`] × [`PLOT_HEIGHT`] pixels; data lines are at least 2 px thick.

use std::path::{Path, PathBuf};

use fusebot_core::image::RgbImage;
use fusebot_core::io::Outputs;
use fusebot_core::io::png_image::rgb_png_bytes;
use fusebot_core::viz::Canvas;

use crate::error::BenchError;
use crate::record::TrialRecord;
use crate::stats::Quantiles;
use crate::summary::first_appearance;

/// Width of every plot, pixels.
pub const PLOT_WIDTH: usize = 640;
/// Height of every plot, pixels.
pub const PLOT_HEIGHT: usize = 420;
/// The largest number of actions on the x axis of [`cdf_plot`] and the least top of the y axis
/// of [`actions_plot`].
pub const MAX_ACTIONS_SHOWN: u32 = 15;

/// The plots' background.
pub const BACKGROUND: [u8; 3] = [255, 255, 255];
const INK: [u8; 3] = [30, 30, 30];
const GRID: [u8; 3] = [225, 225, 225];
const FAINT: [u8; 3] = [120, 120, 120];
/// Thickness of axes, whiskers and curves, pixels.
const LINE: usize = 2;
/// Thickness of the CDF curves, pixels.
const CURVE: usize = 3;
/// Text scale of labels (each font cell 2 px: characters 8 px apart, 10 px tall).
const LABEL: usize = 2;
/// Height of one line of text at [`LABEL`] scale, pixels.
const LABEL_HEIGHT: usize = 5 * LABEL;

const GREEN: [u8; 3] = [44, 160, 44];
const BLUE: [u8; 3] = [31, 119, 180];
const ORANGE: [u8; 3] = [255, 127, 14];
const GREY: [u8; 3] = [127, 127, 127];
const PURPLE: [u8; 3] = [148, 103, 189];
const BROWN: [u8; 3] = [140, 86, 75];
/// Colours for policies without their own, in order of use.
const SPARE: [[u8; 3]; 6] = [
    PURPLE,
    BROWN,
    [227, 119, 194],
    [188, 189, 34],
    [23, 190, 207],
    [214, 39, 40],
];

/// The fixed colour of a known policy: fusebot green, xray blue, naive orange, oracle grey,
/// largest-first purple, random brown.
fn known_colour(policy: &str) -> Option<[u8; 3]> {
    Some(match policy {
        "fusebot" => GREEN,
        "xray" => BLUE,
        "naive" => ORANGE,
        "oracle" => GREY,
        "largest-first" => PURPLE,
        "random" => BROWN,
        _ => return None,
    })
}

/// One colour per policy: the known ones fixed, the others from the spare colours not already
/// taken in this plot (cycling if there are many).
fn policy_colours(policies: &[&str]) -> Vec<[u8; 3]> {
    let taken: Vec<[u8; 3]> = policies.iter().filter_map(|p| known_colour(p)).collect();
    let mut spare = SPARE.iter().copied().filter(|c| !taken.contains(c)).cycle();
    policies
        .iter()
        .map(|p| known_colour(p).or_else(|| spare.next()).unwrap_or(PURPLE))
        .collect()
}

/// The plotting area, pixels: x in `left..right`, y in `top..bottom` (the x axis is drawn just
/// below `bottom`).
#[derive(Debug, Clone, Copy)]
struct Frame {
    left: usize,
    top: usize,
    right: usize,
    bottom: usize,
}

impl Frame {
    fn width(&self) -> usize {
        self.right.saturating_sub(self.left).max(1)
    }

    fn height(&self) -> usize {
        self.bottom.saturating_sub(self.top).max(1)
    }

    /// The row of `value` on an axis from 0 (at `bottom`) to `max` (at `top`), clamped.
    fn row(&self, value: f64, max: f64) -> usize {
        let fraction = if max > 0.0 {
            (value / max).clamp(0.0, 1.0)
        } else {
            0.0
        };
        self.bottom - (fraction * self.height() as f64).round() as usize
    }
}

/// Text centred on column `x`.
fn centred_text(canvas: &mut Canvas, x: usize, y: usize, text: &str, scale: usize, rgb: [u8; 3]) {
    let half = Canvas::text_width(text, scale) / 2;
    canvas.text(x.saturating_sub(half), y, text, scale, rgb);
}

/// A horizontal line from column `x0` to `x1` (either order), `thick` rows centred on `y`.
fn horizontal(canvas: &mut Canvas, x0: usize, x1: usize, y: usize, thick: usize, rgb: [u8; 3]) {
    let (a, b) = (x0.min(x1), x0.max(x1));
    canvas.fill(a, y.saturating_sub(thick / 2), b - a + 1, thick, rgb);
}

/// A vertical line from row `y0` to `y1` (either order), `thick` columns centred on `x`.
fn vertical(canvas: &mut Canvas, x: usize, y0: usize, y1: usize, thick: usize, rgb: [u8; 3]) {
    let (a, b) = (y0.min(y1), y0.max(y1));
    canvas.fill(x.saturating_sub(thick / 2), a, thick, b - a + 1, rgb);
}

/// What a legend entry's key looks like.
#[derive(Debug, Clone, Copy)]
enum Key {
    /// A filled square (bars).
    Square,
    /// A short thick line (curves).
    Line,
}

/// The title, a note to its right and the legend; returns the frame below them, with the y
/// axis label drawn above the frame's top left.
fn heading(
    canvas: &mut Canvas,
    title: &str,
    note: &str,
    y_label: &str,
    legend: &[(String, [u8; 3])],
    key: Key,
) -> Frame {
    let left = 64;
    let right = PLOT_WIDTH - 24;
    canvas.text(left, 10, title, 3, INK);
    let note_x = left + Canvas::text_width(title, 3) + 16;
    canvas.text(note_x, 18, note, 1, FAINT);

    let swatch = 12;
    let mut x = left;
    let mut y = 36;
    for (name, rgb) in legend {
        let width = swatch + 6 + Canvas::text_width(name, LABEL) + 18;
        if x > left && x + width > PLOT_WIDTH - 8 {
            x = left;
            y += 18;
        }
        match key {
            Key::Square => canvas.fill(x, y, swatch, LABEL_HEIGHT, *rgb),
            Key::Line => horizontal(canvas, x, x + swatch, y + LABEL_HEIGHT / 2, CURVE, *rgb),
        }
        canvas.text(x + swatch + 6, y, name, LABEL, INK);
        x += width;
    }
    let legend_bottom = y + LABEL_HEIGHT;
    canvas.text(8, legend_bottom + 10, y_label, LABEL, INK);
    Frame {
        left,
        top: legend_bottom + 30,
        right,
        bottom: PLOT_HEIGHT - 48,
    }
}

/// The axes, the x axis label and the y ticks (with light grid lines) at `ticks` (value,
/// label) on an axis from 0 to `max`.
fn axes(
    canvas: &mut Canvas,
    frame: Frame,
    max: f64,
    ticks: &[(f64, Option<String>)],
    x_label: &str,
) {
    for (value, label) in ticks {
        let y = frame.row(*value, max);
        if let Some(label) = label {
            if *value > 0.0 {
                horizontal(canvas, frame.left, frame.right, y, 1, GRID);
            }
            let width = Canvas::text_width(label, LABEL);
            canvas.text(
                frame.left.saturating_sub(LINE + 10 + width),
                y.saturating_sub(LABEL_HEIGHT / 2),
                label,
                LABEL,
                INK,
            );
            horizontal(
                canvas,
                frame.left - LINE - 7,
                frame.left - LINE,
                y,
                LINE,
                INK,
            );
        } else {
            horizontal(
                canvas,
                frame.left - LINE - 4,
                frame.left - LINE,
                y,
                LINE,
                INK,
            );
        }
    }
    canvas.fill(
        frame.left - LINE,
        frame.top,
        LINE,
        frame.height() + LINE + 1,
        INK,
    );
    canvas.fill(
        frame.left - LINE,
        frame.bottom + 1,
        frame.width() + LINE,
        LINE,
        INK,
    );
    centred_text(
        canvas,
        frame.left + frame.width() / 2,
        frame.bottom + 28,
        x_label,
        LABEL,
        INK,
    );
}

/// The tick step (1, 2, 5, 10, 20, 50, …) that keeps labels at least 14 px apart on an axis
/// of `max` units over `pixels` rows.
fn label_step(max: u32, pixels: usize) -> u32 {
    let per_unit = pixels as f64 / f64::from(max.max(1));
    let mut decade = 1u32;
    loop {
        for multiplier in [1, 2, 5] {
            let step = decade.saturating_mul(multiplier);
            if f64::from(step) * per_unit >= 14.0 || step >= max || step == u32::MAX {
                return step;
            }
        }
        decade = decade.saturating_mul(10);
    }
}

/// Integer ticks 0..=max, labelled every [`label_step`].
fn integer_ticks(max: u32, pixels: usize) -> Vec<(f64, Option<String>)> {
    let step = label_step(max, pixels);
    let marks_every_unit = pixels as f64 / f64::from(max.max(1)) >= 4.0;
    (0..=max)
        .filter(|v| marks_every_unit || v % step == 0)
        .map(|v| (f64::from(v), (v % step == 0).then(|| v.to_string())))
        .collect()
}

/// The trials of `suite`, its cells and its policies, in first-appearance order.
fn suite_trials<'a>(
    records: &'a [TrialRecord],
    suite: &str,
) -> Option<(Vec<&'a TrialRecord>, Vec<&'a str>, Vec<&'a str>)> {
    let trials: Vec<&TrialRecord> = records.iter().filter(|r| r.suite == suite).collect();
    if trials.is_empty() {
        return None;
    }
    let cells = first_appearance(trials.iter().map(|r| r.cell.as_str()));
    let policies = first_appearance(trials.iter().map(|r| r.policy.as_str()));
    Some((trials, cells, policies))
}

/// Bars of median actions of successful trials per (cell, policy) of `suite`, with p10–p90
/// whiskers, in the manner of the paper's Fig. 6: cells along the x axis in first-appearance
/// order, one coloured bar per policy (fusebot green, xray blue, naive orange, oracle grey,
/// others purple, brown, …), a legend and integer y ticks 0..=15 (higher if a p90 is).
/// A policy that ran in a cell without a success gets "n/a" instead of a bar.
///
/// [`PLOT_WIDTH`] × [`PLOT_HEIGHT`] pixels; `None` if `suite` has no trials.
pub fn actions_plot(records: &[TrialRecord], suite: &str) -> Option<RgbImage> {
    let (trials, cells, policies) = suite_trials(records, suite)?;
    let colours = policy_colours(&policies);

    // Per cell, per policy: None = did not run; Some(None) = ran, never succeeded.
    let stats: Vec<Vec<Option<Option<Quantiles>>>> = cells
        .iter()
        .map(|cell| {
            policies
                .iter()
                .map(|policy| {
                    let runs: Vec<&&TrialRecord> = trials
                        .iter()
                        .filter(|r| r.cell == *cell && r.policy == *policy)
                        .collect();
                    if runs.is_empty() {
                        return None;
                    }
                    let actions: Vec<f64> = runs
                        .iter()
                        .filter(|r| r.success)
                        .map(|r| f64::from(r.actions))
                        .collect();
                    Some(Quantiles::of(&actions))
                })
                .collect()
        })
        .collect();
    let highest = stats
        .iter()
        .flatten()
        .flatten()
        .flatten()
        .map(|q| q.p90)
        .fold(0.0, f64::max);
    let mut max = MAX_ACTIONS_SHOWN;
    if highest > f64::from(max) {
        max = (highest.ceil() as u32).div_ceil(5) * 5;
    }

    let mut canvas = Canvas::new(PLOT_WIDTH, PLOT_HEIGHT, BACKGROUND);
    let legend: Vec<(String, [u8; 3])> = policies
        .iter()
        .zip(&colours)
        .map(|(p, c)| (p.to_string(), *c))
        .collect();
    let frame = heading(
        &mut canvas,
        suite,
        "bars: median of successful trials, whiskers: p10-p90",
        "actions",
        &legend,
        Key::Square,
    );
    let ticks = integer_ticks(max, frame.height());
    axes(&mut canvas, frame, f64::from(max), &ticks, "cell");

    let group = frame.width() / cells.len();
    let pad = group / 8;
    let slot = (group.saturating_sub(2 * pad) / policies.len()).max(1);
    let bar = (slot * 4 / 5).max(LINE);
    for (g, (cell, per_policy)) in cells.iter().zip(&stats).enumerate() {
        let group_left = frame.left + g * group;
        let scale = if Canvas::text_width(cell, LABEL) <= group.saturating_sub(4) {
            LABEL
        } else {
            1
        };
        centred_text(
            &mut canvas,
            group_left + group / 2,
            frame.bottom + 8,
            cell,
            scale,
            INK,
        );
        for (p, (entry, colour)) in per_policy.iter().zip(&colours).enumerate() {
            let centre = group_left + pad + p * slot + slot / 2;
            match entry {
                None => {}
                Some(None) => centred_text(
                    &mut canvas,
                    centre,
                    frame.bottom.saturating_sub(9),
                    "n/a",
                    1,
                    *colour,
                ),
                Some(Some(q)) => {
                    let top = frame.row(q.median, f64::from(max));
                    let x = centre.saturating_sub(bar / 2);
                    canvas.fill(x, top, bar, frame.bottom + 1 - top, *colour);
                    let (hi, lo) = (
                        frame.row(q.p90, f64::from(max)),
                        frame.row(q.p10, f64::from(max)),
                    );
                    vertical(&mut canvas, centre, hi, lo, LINE, INK);
                    let cap = (bar / 2).clamp(LINE, 8);
                    horizontal(
                        &mut canvas,
                        centre - cap.min(centre),
                        centre + cap,
                        hi,
                        LINE,
                        INK,
                    );
                    horizontal(
                        &mut canvas,
                        centre - cap.min(centre),
                        centre + cap,
                        lo,
                        LINE,
                        INK,
                    );
                }
            }
        }
    }
    Some(canvas.into_image())
}

/// Per policy of `suite`, the empirical CDF of actions over all its trials: at k the fraction
/// of trials that succeeded within at most k actions (failed trials never arrive), drawn as a
/// step curve for k = 0..=15, with y from 0 to 1, ticks, and a legend with each policy's
/// successes over trials.
///
/// [`PLOT_WIDTH`] × [`PLOT_HEIGHT`] pixels; `None` if `suite` has no trials.
pub fn cdf_plot(records: &[TrialRecord], suite: &str) -> Option<RgbImage> {
    let (trials, _, policies) = suite_trials(records, suite)?;
    let colours = policy_colours(&policies);
    let kmax = MAX_ACTIONS_SHOWN;
    let curves: Vec<(Vec<f64>, usize, usize)> = policies
        .iter()
        .map(|policy| {
            let runs: Vec<&&TrialRecord> = trials.iter().filter(|r| r.policy == *policy).collect();
            let n = runs.len().max(1) as f64;
            let levels = (0..=kmax)
                .map(|k| runs.iter().filter(|r| r.success && r.actions <= k).count() as f64 / n)
                .collect();
            (
                levels,
                runs.iter().filter(|r| r.success).count(),
                runs.len(),
            )
        })
        .collect();

    let mut canvas = Canvas::new(PLOT_WIDTH, PLOT_HEIGHT, BACKGROUND);
    let legend: Vec<(String, [u8; 3])> = policies
        .iter()
        .zip(&colours)
        .zip(&curves)
        .map(|((p, c), (_, successes, n))| (format!("{p} {successes}/{n}"), *c))
        .collect();
    let frame = heading(
        &mut canvas,
        suite,
        "fraction of all trials retrieved within k actions",
        "success within k",
        &legend,
        Key::Line,
    );
    let ticks: Vec<(f64, Option<String>)> = (0..=10)
        .map(|i| {
            let v = f64::from(i) / 10.0;
            (v, (i % 2 == 0).then(|| format!("{v:.1}")))
        })
        .collect();
    axes(&mut canvas, frame, 1.0, &ticks, "actions k");

    // k sits at the middle of its 1/(kmax+1) share of the width.
    let share = frame.width() as f64 / f64::from(kmax + 1);
    let column = |k: f64| frame.left + ((k + 0.5) * share).round() as usize;
    for k in (0..=kmax).step_by(if share >= 20.0 { 1 } else { 5 }) {
        let x = column(f64::from(k));
        vertical(
            &mut canvas,
            x,
            frame.bottom + 1,
            frame.bottom + 5,
            LINE,
            INK,
        );
        centred_text(&mut canvas, x, frame.bottom + 8, &k.to_string(), LABEL, INK);
    }
    // The first policy is drawn last, on top.
    for ((levels, _, _), colour) in curves.iter().zip(&colours).rev() {
        let mut x = frame.left;
        let mut y = frame.row(0.0, 1.0);
        for (k, level) in levels.iter().enumerate() {
            let step_x = column(k as f64);
            let step_y = frame.row(*level, 1.0);
            horizontal(&mut canvas, x, step_x, y, CURVE, *colour);
            vertical(&mut canvas, step_x, y, step_y, CURVE, *colour);
            x = step_x;
            y = step_y;
        }
        horizontal(&mut canvas, x, frame.right, y, CURVE, *colour);
    }
    Some(canvas.into_image())
}

/// A suite name made safe as a file name: characters other than ASCII letters, digits, `-`,
/// `_` and `.` become `_`; an empty or dots-only name becomes `suite`.
fn file_stem(suite: &str) -> String {
    let stem: String = suite
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || matches!(c, '-' | '_' | '.') {
                c
            } else {
                '_'
            }
        })
        .collect();
    if stem.chars().all(|c| c == '.') {
        "suite".to_string()
    } else {
        stem
    }
}

/// Stages into `out`, for every suite in `records` (first-appearance order),
/// `DIR/<suite>_actions.png` ([`actions_plot`]) and `DIR/<suite>_cdf.png` ([`cdf_plot`]);
/// returns the files staged. Characters of a suite name unsafe in a file name become `_`.
pub fn stage_plots(
    records: &[TrialRecord],
    out: &mut Outputs,
    dir: &Path,
) -> Result<Vec<PathBuf>, BenchError> {
    let mut written = Vec::new();
    for suite in first_appearance(records.iter().map(|r| r.suite.as_str())) {
        let stem = file_stem(suite);
        let pictures = [
            ("actions", actions_plot(records, suite)),
            ("cdf", cdf_plot(records, suite)),
        ];
        for (kind, image) in pictures {
            let Some(image) = image else { continue };
            let path = dir.join(format!("{stem}_{kind}.png"));
            let bytes = rgb_png_bytes(&path, &image).map_err(|e| BenchError::Picture {
                path: path.clone(),
                reason: e.to_string(),
            })?;
            out.put(&path, "a plot", &bytes)?;
            written.push(path);
        }
    }
    Ok(written)
}

/// Writes the plots of [`stage_plots`] into `dir` (created if needed), all at once; returns
/// the files written.
pub fn write_plots(
    records: &[TrialRecord],
    dir: impl AsRef<Path>,
) -> Result<Vec<PathBuf>, BenchError> {
    let mut out = Outputs::new();
    let written = stage_plots(records, &mut out, dir.as_ref())?;
    out.commit()?;
    Ok(written)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn trial(
        suite: &str,
        cell: &str,
        seed: u64,
        policy: &str,
        actions: Option<u32>,
    ) -> TrialRecord {
        TrialRecord {
            suite: suite.into(),
            cell: cell.into(),
            scene_seed: seed,
            policy: policy.into(),
            target_tagged: false,
            n_tags: 2,
            n_localized: 2,
            piles: 1,
            distractors: 20,
            success: actions.is_some(),
            actions: actions.unwrap_or(15),
            time_s: 60.0,
            scan_time_s: 20.0,
            failure: actions.is_none().then(|| "max_actions".to_string()),
            compute_s: 0.1,
            provenance: Default::default(),
        }
    }

    fn fig6() -> Vec<TrialRecord> {
        let mut records = Vec::new();
        for (c, cell) in ["tags_0", "tags_1-2", "tags_3-5", "tags_6-9"]
            .iter()
            .enumerate()
        {
            for seed in 0..6u64 {
                let base = 2 + c as u32 + (seed % 3) as u32;
                records.push(trial("fig6a", cell, seed, "fusebot", Some(base)));
                records.push(trial(
                    "fig6a",
                    cell,
                    seed,
                    "xray",
                    (seed != 5).then_some(base + 3),
                ));
                records.push(trial("fig6a", cell, seed, "naive", Some(base + 6)));
                records.push(trial("fig6a", cell, seed, "oracle", Some(1)));
            }
        }
        records
    }

    fn count(image: &RgbImage, rgb: [u8; 3]) -> usize {
        let mut n = 0;
        for y in 0..image.height() {
            for x in 0..image.width() {
                n += usize::from(image.at(x, y) == rgb);
            }
        }
        n
    }

    fn drawn(image: &RgbImage) -> usize {
        image.width() * image.height() - count(image, BACKGROUND)
    }

    #[test]
    fn actions_plot_draws_bars_in_policy_colours() {
        let image = actions_plot(&fig6(), "fig6a").expect("a plot");
        assert_eq!((image.width(), image.height()), (PLOT_WIDTH, PLOT_HEIGHT));
        assert!(drawn(&image) > 5000);
        for colour in [GREEN, BLUE, ORANGE, GREY] {
            assert!(count(&image, colour) > 200, "{colour:?} missing");
        }
        assert!(actions_plot(&fig6(), "table1").is_none());
    }

    #[test]
    fn cdf_plot_draws_curves() {
        let image = cdf_plot(&fig6(), "fig6a").expect("a plot");
        assert_eq!((image.width(), image.height()), (PLOT_WIDTH, PLOT_HEIGHT));
        for colour in [GREEN, BLUE, ORANGE, GREY] {
            assert!(count(&image, colour) > 200, "{colour:?} missing");
        }
        assert!(cdf_plot(&[], "fig6a").is_none());
    }

    #[test]
    fn policy_without_success_and_large_actions_do_not_panic() {
        let records = vec![
            trial("table2", "3x42", 1, "random", None),
            trial("table2", "3x42", 2, "random", None),
            trial("table2", "3x42", 1, "largest-first", Some(40)),
            trial(
                "table2",
                "a very long cell name indeed",
                1,
                "mystery",
                Some(0),
            ),
        ];
        for image in [
            actions_plot(&records, "table2"),
            cdf_plot(&records, "table2"),
        ] {
            let image = image.expect("a plot");
            assert_eq!((image.width(), image.height()), (PLOT_WIDTH, PLOT_HEIGHT));
            assert!(drawn(&image) > 1000);
        }
    }

    #[test]
    fn many_policies_and_cells_fit() {
        let mut records = Vec::new();
        for cell in 0..9 {
            for (p, policy) in [
                "fusebot",
                "xray",
                "naive",
                "largest-first",
                "random",
                "oracle",
                "other",
            ]
            .iter()
            .enumerate()
            {
                records.push(trial(
                    "fig6c",
                    &format!("c{cell}"),
                    1,
                    policy,
                    Some(p as u32 + 1),
                ));
            }
        }
        let image = actions_plot(&records, "fig6c").expect("a plot");
        assert_eq!((image.width(), image.height()), (PLOT_WIDTH, PLOT_HEIGHT));
        assert!(count(&image, PURPLE) > 0 && count(&image, BROWN) > 0);
        assert!(cdf_plot(&records, "fig6c").is_some());
    }

    #[test]
    fn colours_are_fixed_for_known_policies() {
        assert_eq!(
            policy_colours(&["oracle", "fusebot", "x", "y"]),
            vec![GREY, GREEN, PURPLE, BROWN]
        );
        assert_eq!(policy_colours(&["random", "x"]), vec![BROWN, PURPLE]);
    }

    #[test]
    fn label_steps() {
        assert_eq!(label_step(15, 280), 1);
        assert_eq!(label_step(40, 280), 2);
        assert_eq!(label_step(100, 280), 5);
        assert_eq!(label_step(1000, 280), 50);
    }

    #[test]
    fn write_plots_writes_two_pngs_per_suite() {
        let dir = std::env::temp_dir().join(format!("fusebot-bench-plots-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let mut records = fig6();
        records.push(trial("../table3", "same_pile", 1, "fusebot", Some(2)));
        let written = write_plots(&records, &dir).expect("write");
        let names: Vec<String> = written
            .iter()
            .filter_map(|p| p.file_name().map(|n| n.to_string_lossy().into_owned()))
            .collect();
        assert_eq!(
            names,
            [
                "fig6a_actions.png",
                "fig6a_cdf.png",
                ".._table3_actions.png",
                ".._table3_cdf.png"
            ]
        );
        for path in &written {
            assert_eq!(path.parent(), Some(dir.as_path()));
            let image = fusebot_core::io::png_image::read_rgb_png(path).expect("read back");
            assert_eq!((image.width(), image.height()), (PLOT_WIDTH, PLOT_HEIGHT));
        }
        assert!(write_plots(&[], &dir).expect("nothing to write").is_empty());
        let _ = std::fs::remove_dir_all(&dir);
    }
}
