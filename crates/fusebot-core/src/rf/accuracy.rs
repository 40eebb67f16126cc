//! The localization accuracy protocol: random tags under a square wrist scan, reads from the
//! [`ReaderModel`], and the 3D error of what the localizer reports.
//!
//! Defaults (issue 3): 1000 tags uniform in a 1 m × 1 m × 0.2 m volume on the table
//! (`x, y ∈ [−0.5, 0.5]`, `z ∈ [0, 0.2]`, world frame, metres), the antenna stopping 50 times
//! at equal arc-length steps along the perimeter of a 0.4 m × 0.4 m square centred over the
//! volume at z = 0.35 m; ranges: one read per stop; phases: 8 channels per stop. The
//! workspace handed to the localizer is the tag volume. Errors are split between tags under
//! the scan's footprint (`|x|, |y| ≤ 0.2` about its centre) and the others.

use super::localize::{LocalizeParams, Method, localize_tag};
use super::model::ReaderModel;
use crate::catalog::Epc;
use crate::geometry::PointWorld;
use crate::grid::GridSpec;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::collections::BTreeMap;
use std::time::Instant;

/// The protocol's geometry and size. Every default is stated on its field.
#[derive(Debug, Clone, PartialEq)]
pub struct AccuracyProtocol {
    /// Number of random tags. Default 1000.
    pub tags: usize,
    /// Lower corner of the tag volume, world frame, metres. Default `[−0.5, −0.5, 0]`.
    pub volume_min: [f64; 3],
    /// Upper corner of the tag volume, world frame, metres. Default `[0.5, 0.5, 0.2]`.
    pub volume_max: [f64; 3],
    /// Side of the square scan, metres. Default 0.4.
    pub scan_side_m: f64,
    /// Height of the scan plane, world z, metres. Default 0.35.
    pub scan_height_m: f64,
    /// Antenna stops along the square. Default 50.
    pub stops: usize,
    /// Channels read per stop on the phase path. Default 8.
    pub channels_per_stop: usize,
    /// Seed of every random choice. Default 1.
    pub seed: u64,
}

impl Default for AccuracyProtocol {
    fn default() -> Self {
        Self {
            tags: 1000,
            volume_min: [-0.5, -0.5, 0.0],
            volume_max: [0.5, 0.5, 0.2],
            scan_side_m: 0.4,
            scan_height_m: 0.35,
            stops: 50,
            channels_per_stop: 8,
            seed: 1,
        }
    }
}

/// `stops` antenna positions at equal arc-length steps along the perimeter of a square of
/// side `side_m` centred at `(centre_x, centre_y)` at height `z` (world frame, metres),
/// starting at the corner of lowest x and y and running counter-clockwise seen from above.
pub fn square_scan(centre_xy: [f64; 2], side_m: f64, z: f64, stops: usize) -> Vec<PointWorld> {
    let h = 0.5 * side_m;
    let corners = [
        [centre_xy[0] - h, centre_xy[1] - h],
        [centre_xy[0] + h, centre_xy[1] - h],
        [centre_xy[0] + h, centre_xy[1] + h],
        [centre_xy[0] - h, centre_xy[1] + h],
    ];
    (0..stops)
        .map(|i| {
            let s = 4.0 * i as f64 / stops as f64;
            let edge = (s.floor() as usize).min(3);
            let t = s - edge as f64;
            let (a, b) = (corners[edge], corners[(edge + 1) % 4]);
            PointWorld::new(a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1]), z)
        })
        .collect()
}

/// Linear-interpolation percentile of sorted values (numpy's default), `q` in `[0, 100]`;
/// NaN for an empty list.
pub fn percentile(sorted: &[f64], q: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    let pos = (q / 100.0).clamp(0.0, 1.0) * (sorted.len() - 1) as f64;
    let (lo, hi) = (pos.floor() as usize, pos.ceil() as usize);
    sorted[lo] + (pos - lo as f64) * (sorted[hi] - sorted[lo])
}

/// 3D errors of one group of tags.
#[derive(Debug, Clone, PartialEq)]
pub struct ErrorStats {
    /// Tags in the group.
    pub tags: usize,
    /// Tags the localizer gave a position for (the statistics are over these).
    pub localized: usize,
    /// Median 3D error, metres.
    pub median_m: f64,
    /// 90th-percentile 3D error, metres.
    pub p90_m: f64,
    /// Largest 3D error, metres.
    pub max_m: f64,
    /// Why the other tags were not localized: [`super::LocalizeError::kind`] → count.
    pub failures: BTreeMap<&'static str, usize>,
}

impl ErrorStats {
    fn of(tags: usize, mut errors: Vec<f64>, failures: BTreeMap<&'static str, usize>) -> Self {
        errors.sort_by(f64::total_cmp);
        Self {
            failures,
            tags,
            localized: errors.len(),
            median_m: percentile(&errors, 50.0),
            p90_m: percentile(&errors, 90.0),
            max_m: errors.last().copied().unwrap_or(f64::NAN),
        }
    }
}

/// What one run of the protocol measured.
#[derive(Debug, Clone, PartialEq)]
pub struct AccuracyReport {
    /// Which localizer.
    pub method: Method,
    /// Tags under the scan's footprint.
    pub under_footprint: ErrorStats,
    /// Tags outside it.
    pub outside_footprint: ErrorStats,
    /// Wall-clock localization time per tag on one thread, seconds (read simulation excluded).
    pub seconds_per_tag: f64,
}

/// Runs the protocol for one method with the reader `model` and localizer `params`.
pub fn run_accuracy(
    protocol: &AccuracyProtocol,
    model: &ReaderModel,
    params: &LocalizeParams,
    method: Method,
) -> AccuracyReport {
    let (lo, hi) = (protocol.volume_min, protocol.volume_max);
    let workspace = GridSpec::from_bounds(lo, hi, 0.025)
        .or_else(|_| GridSpec::from_bounds(lo, hi, (hi[0] - lo[0]).abs().max(1e-3)))
        .expect("the protocol's tag volume must be a non-empty box");
    let centre = [0.5 * (lo[0] + hi[0]), 0.5 * (lo[1] + hi[1])];
    let stops = square_scan(
        centre,
        protocol.scan_side_m,
        protocol.scan_height_m,
        protocol.stops,
    );
    let mut rng = ChaCha8Rng::seed_from_u64(protocol.seed);
    let (mut under, mut outside) = (Vec::new(), Vec::new());
    let (mut n_under, mut n_outside) = (0, 0);
    let (mut f_under, mut f_outside) = (BTreeMap::new(), BTreeMap::new());
    let mut busy = 0.0;
    let half = 0.5 * protocol.scan_side_m;
    for i in 0..protocol.tags {
        let tag = PointWorld::new(
            rng.random_range(lo[0]..hi[0]),
            rng.random_range(lo[1]..hi[1]),
            rng.random_range(lo[2]..hi[2]),
        );
        let epc = Epc(format!("T{i:05}"));
        let reads = match method {
            Method::Range => model.range_reads(&epc, &tag, &stops, 0.1, &mut rng),
            Method::Phase => {
                let offsets = model.draw_phase_offsets(&mut rng);
                model.phase_reads(
                    &epc,
                    &tag,
                    &stops,
                    protocol.channels_per_stop,
                    &offsets,
                    0.1,
                    &mut rng,
                )
            }
        };
        let t0 = Instant::now();
        let result = localize_tag(&reads, &workspace, params);
        busy += t0.elapsed().as_secs_f64();
        let is_under = (tag.x - centre[0]).abs() <= half && (tag.y - centre[1]).abs() <= half;
        let (count, errors, failures) = if is_under {
            (&mut n_under, &mut under, &mut f_under)
        } else {
            (&mut n_outside, &mut outside, &mut f_outside)
        };
        *count += 1;
        match result {
            Ok(s) => errors.push((s.position - tag).norm()),
            Err(e) => *failures.entry(e.kind()).or_insert(0) += 1,
        }
    }
    AccuracyReport {
        method,
        under_footprint: ErrorStats::of(n_under, under, f_under),
        outside_footprint: ErrorStats::of(n_outside, outside, f_outside),
        seconds_per_tag: busy / protocol.tags.max(1) as f64,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn square_scan_walks_the_perimeter() {
        let s = square_scan([0.0, 0.0], 0.4, 0.35, 8);
        assert_eq!(s.len(), 8);
        assert!((s[0] - PointWorld::new(-0.2, -0.2, 0.35)).norm() < 1e-12);
        assert!((s[1] - PointWorld::new(0.0, -0.2, 0.35)).norm() < 1e-12);
        assert!((s[2] - PointWorld::new(0.2, -0.2, 0.35)).norm() < 1e-12);
        assert!((s[7] - PointWorld::new(-0.2, 0.0, 0.35)).norm() < 1e-12);
    }

    #[test]
    fn percentile_matches_numpy_linear() {
        let v = [1.0, 2.0, 3.0, 4.0];
        assert_eq!(percentile(&v, 50.0), 2.5);
        assert!((percentile(&v, 90.0) - 3.7).abs() < 1e-12);
        assert!(percentile(&[], 50.0).is_nan());
    }

    #[test]
    fn small_range_run_meets_the_footprint_goal() {
        let protocol = AccuracyProtocol {
            tags: 60,
            ..Default::default()
        };
        let r = run_accuracy(
            &protocol,
            &ReaderModel::default(),
            &LocalizeParams::default(),
            Method::Range,
        );
        assert_eq!(r.under_footprint.tags + r.outside_footprint.tags, 60);
        assert!(r.under_footprint.localized > 0);
        assert!(r.under_footprint.median_m < 0.02, "{r:?}");
    }
}
