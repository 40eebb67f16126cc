//! The range of every value of a [`RunConfig`]: the first value out of range, by its dotted key.

use super::RunConfig;
use crate::rf::localize::RobustLoss;
use std::f64::consts::{FRAC_PI_2, PI};
use std::fmt::Display;

/// A value out of range.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct Problem {
    /// The dotted key, e.g. `policy.tau`.
    pub field: String,
    /// The value, as written back.
    pub value: String,
    /// The allowed range.
    pub reason: String,
}

type Checked = Result<(), Problem>;

fn require(ok: bool, field: &str, value: impl Display, reason: &str) -> Checked {
    if ok {
        Ok(())
    } else {
        Err(Problem {
            field: field.to_owned(),
            value: value.to_string(),
            reason: reason.to_owned(),
        })
    }
}

/// A finite `x` with `lo < x ≤ hi` (`lo ≤ x` when `closed`).
fn real(field: &str, x: f64, lo: f64, closed: bool, hi: f64) -> Checked {
    let above = if closed { x >= lo } else { x > lo };
    let reason = match (closed, hi.is_finite()) {
        (true, true) => format!("must be a number in [{lo}, {hi}]"),
        (false, true) => format!("must be a number in ({lo}, {hi}]"),
        (true, false) => format!("must be a finite number of at least {lo}"),
        (false, false) => format!("must be a finite number greater than {lo}"),
    };
    require(x.is_finite() && above && x <= hi, field, x, &reason)
}

fn positive(field: &str, x: f64) -> Checked {
    real(field, x, 0.0, false, f64::INFINITY)
}

fn non_negative(field: &str, x: f64) -> Checked {
    real(field, x, 0.0, true, f64::INFINITY)
}

fn count(field: &str, n: usize, lo: usize, hi: usize) -> Checked {
    require(
        (lo..=hi).contains(&n),
        field,
        n,
        &format!("must be a whole number from {lo} to {hi}"),
    )
}

fn loss(field: &str, l: &RobustLoss) -> Checked {
    match *l {
        RobustLoss::Squared => Ok(()),
        RobustLoss::Huber { scale } | RobustLoss::Cauchy { scale } => {
            positive(&format!("{field}.scale"), scale)
        }
    }
}

/// The first value of `c` out of range.
pub(super) fn check(c: &RunConfig) -> Checked {
    let p = &c.perception;
    let t = &p.target_color;
    for (i, [lo, hi]) in t.hue_ranges.iter().enumerate() {
        require(
            (0.0..=180.0).contains(lo) && (*lo..=180.0).contains(hi),
            &format!("perception.target_color.hue_ranges[{i}]"),
            format!("[{lo}, {hi}]"),
            "must be [low, high] with 0 <= low <= high <= 180",
        )?;
    }
    let f = "perception.target_color.";
    real(
        &format!("{f}min_saturation"),
        t.min_saturation.into(),
        0.0,
        true,
        255.0,
    )?;
    real(
        &format!("{f}min_value"),
        t.min_value.into(),
        0.0,
        true,
        255.0,
    )?;
    let s = &p.segment;
    let f = "perception.segment.";
    positive(&format!("{f}min_height_m"), s.min_height)?;
    positive(&format!("{f}depth_jump_m"), s.depth_jump)?;
    non_negative(&format!("{f}depth_jump_ratio"), s.depth_jump_ratio)?;
    real(
        &format!("{f}crease_angle_rad"),
        s.crease_angle,
        0.0,
        false,
        PI,
    )?;
    positive(&format!("{f}normal_step_m"), s.normal_step_m)?;
    non_negative(&format!("{f}normal_smooth_m"), s.normal_smooth_m)?;
    positive(&format!("{f}min_area_m2"), s.min_area_m2)?;
    real(
        &format!("{f}wall_angle_rad"),
        s.wall_angle,
        0.0,
        false,
        FRAC_PI_2,
    )?;
    non_negative(&format!("{f}hole_fill_max_m2"), s.hole_fill_max_m2)?;
    non_negative(&format!("{f}fragment_border_m"), s.fragment_border_m)?;
    real(
        &format!("{f}fragment_angle_rad"),
        s.fragment_angle,
        0.0,
        true,
        FRAC_PI_2,
    )?;
    non_negative(&format!("{f}fragment_offset_m"), s.fragment_offset_m)?;
    non_negative(&format!("{f}fragment_flatness_m"), s.fragment_flatness_m)?;
    positive(&format!("{f}plane_band_m"), s.plane_band)?;
    positive(&format!("{f}plane_inlier_m"), s.plane_inlier)?;
    count(
        &format!("{f}plane_iterations"),
        s.plane_iterations,
        1,
        100_000,
    )?;
    real(
        &format!("{f}plane_max_tilt_rad"),
        s.plane_max_tilt,
        0.0,
        true,
        FRAC_PI_2,
    )?;
    real(
        &format!("{f}plane_min_support"),
        s.plane_min_support,
        0.0,
        true,
        1.0,
    )?;
    let a = &p.analytic;
    let f = "perception.analytic.";
    for (key, x) in [
        ("edge_drop_m", a.edge_drop),
        ("flatness_sigma_m", a.flatness_sigma),
        ("flatness_radius_m", a.flatness_radius),
        ("face_tolerance_m", a.face_tolerance),
    ] {
        positive(&format!("{f}{key}"), x)?;
    }
    non_negative(&format!("{f}margin_m"), a.margin)?;
    non_negative(&format!("{f}min_height_m"), a.min_height)?;
    count(&format!("{f}angles"), a.angles, 1, 180)?;
    count(&format!("{f}pad_lines"), a.pad_lines, 1, 100)?;
    count(&format!("{f}stride_px"), a.stride, 1, 64)?;
    let q = &c.policy;
    real("policy.tau", q.tau, 0.0, true, 1.0)?;
    real("policy.gamma", q.gamma, 0.0, false, 1.0)?;
    real(
        "policy.lookahead_min_success",
        q.lookahead_min_success,
        0.0,
        false,
        1.0,
    )?;
    real("map.resolution_m", c.map.resolution_m, 0.005, true, 0.2)?;
    let l = &c.localize;
    positive("localize.min_spread_m", l.min_spread_m)?;
    non_negative("localize.workspace_margin_m", l.workspace_margin_m)?;
    let r = &l.range;
    loss("localize.range.loss", &r.loss)?;
    positive("localize.range.sigma_m", r.sigma_m)?;
    positive("localize.range.outlier_k", r.outlier_k)?;
    count("localize.range.min_reads", r.min_reads, 4, 1_000_000)?;
    real(
        "localize.range.min_inlier_fraction",
        r.min_inlier_fraction,
        0.0,
        false,
        1.0,
    )?;
    positive("localize.range.max_residual_rms_m", r.max_residual_rms_m)?;
    count(
        "localize.range.max_iterations",
        r.max_iterations,
        1,
        100_000,
    )?;
    let h = &l.phase;
    positive("localize.phase.coarse_step_m", h.coarse_step_m)?;
    count("localize.phase.candidates", h.candidates, 1, 1_000)?;
    loss("localize.phase.loss", &h.loss)?;
    count(
        "localize.phase.min_differences",
        h.min_differences,
        1,
        1_000_000,
    )?;
    positive(
        "localize.phase.max_residual_rms_rad",
        h.max_residual_rms_rad,
    )?;
    count(
        "localize.phase.max_iterations",
        h.max_iterations,
        1,
        100_000,
    )?;
    let e = &c.episode;
    require(
        e.max_actions >= 1,
        "episode.max_actions",
        e.max_actions,
        "must be at least 1",
    )?;
    require(
        e.max_empty_grasps >= 1,
        "episode.max_empty_grasps",
        e.max_empty_grasps,
        "must be at least 1",
    )?;
    c.gripper.check().map_err(|e| Problem {
        field: format!("gripper.{}", e.field),
        value: e.value.to_string(),
        reason: e.rule.to_owned(),
    })
}
