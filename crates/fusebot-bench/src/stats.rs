//! The statistics the benchmark reports: numpy-style percentiles, the (p10, median, p90)
//! triple, success rates and a deterministic paired bootstrap.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// The `q`-th percentile of `values` (any order), `q` in 0..=100, interpolated linearly between
/// the two nearest order statistics — numpy's default, `np.percentile(values, q)`.
///
/// `None` when `values` is empty, holds a NaN, or `q` is outside 0..=100.
pub fn percentile(values: &[f64], q: f64) -> Option<f64> {
    if values.iter().any(|v| v.is_nan()) {
        return None;
    }
    let mut sorted = values.to_vec();
    sorted.sort_by(f64::total_cmp);
    percentile_of_sorted(&sorted, q)
}

/// [`percentile`] of values already sorted ascending, without NaN.
fn percentile_of_sorted(sorted: &[f64], q: f64) -> Option<f64> {
    if sorted.is_empty() || !(0.0..=100.0).contains(&q) {
        return None;
    }
    // numpy: virtual index (q / 100) · (n − 1), then a + (b − a)·t between its neighbours.
    let h = (q / 100.0) * (sorted.len() - 1) as f64;
    let below = h.floor() as usize;
    let above = h.ceil() as usize;
    let (a, b) = (sorted[below], sorted[above]);
    if a == b {
        return Some(a);
    }
    let t = h - below as f64;
    // numpy measures from the nearer end, which keeps the result exact at t = 1.
    Some(if t >= 0.5 {
        b - (b - a) * (1.0 - t)
    } else {
        a + (b - a) * t
    })
}

/// The median (50th percentile, numpy's interpolation) of `values`; `None` as [`percentile`].
pub fn median(values: &[f64]) -> Option<f64> {
    percentile(values, 50.0)
}

/// The arithmetic mean; `None` for no values.
pub fn mean(values: &[f64]) -> Option<f64> {
    if values.is_empty() {
        None
    } else {
        Some(values.iter().sum::<f64>() / values.len() as f64)
    }
}

/// The 10th, 50th and 90th percentiles of a sample (numpy's linear interpolation), in the
/// sample's units.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Quantiles {
    /// 10th percentile.
    pub p10: f64,
    /// 50th percentile.
    pub median: f64,
    /// 90th percentile.
    pub p90: f64,
    /// Sample size.
    pub n: usize,
}

impl Quantiles {
    /// The quantiles of `values` (any order); `None` when empty or holding a NaN.
    pub fn of(values: &[f64]) -> Option<Self> {
        if values.iter().any(|v| v.is_nan()) {
            return None;
        }
        let mut sorted = values.to_vec();
        sorted.sort_by(f64::total_cmp);
        Some(Self {
            p10: percentile_of_sorted(&sorted, 10.0)?,
            median: percentile_of_sorted(&sorted, 50.0)?,
            p90: percentile_of_sorted(&sorted, 90.0)?,
            n: sorted.len(),
        })
    }
}

/// The fraction (0..=1) of `outcomes` that are successes; `None` for no outcomes.
pub fn success_rate(outcomes: impl IntoIterator<Item = bool>) -> Option<f64> {
    let (successes, trials) = outcomes
        .into_iter()
        .fold((0usize, 0usize), |(s, n), ok| (s + usize::from(ok), n + 1));
    (trials > 0).then(|| successes as f64 / trials as f64)
}

/// Bootstraps `statistic` of `diffs`: its value on the sample and the 2.5th and 97.5th
/// percentiles of its value on `resamples` resamples drawn with replacement.
fn bootstrap(
    diffs: &[f64],
    resamples: usize,
    seed: u64,
    statistic: fn(&mut [f64]) -> f64,
) -> Option<(f64, f64, f64)> {
    if diffs.is_empty() || resamples == 0 || diffs.iter().any(|d| !d.is_finite()) {
        return None;
    }
    let estimate = statistic(&mut diffs.to_vec());
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut sample = vec![0.0; diffs.len()];
    let mut values: Vec<f64> = (0..resamples)
        .map(|_| {
            for s in sample.iter_mut() {
                *s = diffs[rng.random_range(0..diffs.len())];
            }
            statistic(&mut sample)
        })
        .collect();
    values.sort_by(f64::total_cmp);
    let lo = percentile_of_sorted(&values, 2.5)?;
    let hi = percentile_of_sorted(&values, 97.5)?;
    Some((estimate, lo, hi))
}

/// The mean of finite values (never called on an empty slice).
fn mean_in_place(values: &mut [f64]) -> f64 {
    values.iter().sum::<f64>() / values.len() as f64
}

/// The median of finite values (never called on an empty slice); sorts them.
fn median_in_place(values: &mut [f64]) -> f64 {
    values.sort_by(f64::total_cmp);
    percentile_of_sorted(values, 50.0).unwrap_or(f64::NAN)
}

/// The mean of paired differences `diffs` (e.g. FuseBot's actions minus another policy's, scene
/// by scene) and the percentile 95 % bootstrap interval of that mean: `(mean, lo, hi)` in the
/// units of `diffs`.
///
/// `resamples` resamples of `diffs.len()` pairs drawn with replacement; the draw is
/// deterministic (ChaCha8 seeded from `seed`), so the same input gives the same interval. The
/// interval ends are numpy-style 2.5th and 97.5th percentiles of the resampled means. `None`
/// when `diffs` is empty, holds a non-finite value, or `resamples` is 0.
pub fn paired_bootstrap_ci(diffs: &[f64], resamples: usize, seed: u64) -> Option<(f64, f64, f64)> {
    bootstrap(diffs, resamples, seed, mean_in_place)
}

/// As [`paired_bootstrap_ci`] for the median of the paired differences: `(median, lo, hi)`.
pub fn paired_bootstrap_median_ci(
    diffs: &[f64],
    resamples: usize,
    seed: u64,
) -> Option<(f64, f64, f64)> {
    bootstrap(diffs, resamples, seed, median_in_place)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: f64, b: f64) -> bool {
        (a - b).abs() < 1e-12
    }

    #[test]
    fn percentile_matches_numpy_linear() {
        let x = [4.0, 1.0, 3.0, 2.0]; // unsorted on purpose
        // Virtual index (q/100)·3: p10 → 0.3, p50 → 1.5, p90 → 2.7.
        assert!(close(percentile(&x, 10.0).expect("p10"), 1.3));
        assert!(close(percentile(&x, 50.0).expect("p50"), 2.5));
        assert!(close(percentile(&x, 90.0).expect("p90"), 3.7));
        assert_eq!(percentile(&x, 0.0), Some(1.0));
        assert_eq!(percentile(&x, 100.0), Some(4.0));
        // Five values, index (q/100)·4: p10 → 0.4 between 1 and 2; p90 → 3.6 between 7 and 20.
        let y = [1.0, 2.0, 5.0, 7.0, 20.0];
        assert!(close(percentile(&y, 10.0).expect("p10"), 1.4));
        assert_eq!(percentile(&y, 50.0), Some(5.0));
        assert!(close(percentile(&y, 90.0).expect("p90"), 14.8));
        // Ties.
        assert_eq!(percentile(&[2.0, 2.0, 2.0], 37.0), Some(2.0));
    }

    #[test]
    fn percentile_edge_cases() {
        assert_eq!(percentile(&[7.5], 10.0), Some(7.5));
        assert_eq!(percentile(&[7.5], 90.0), Some(7.5));
        assert_eq!(percentile(&[], 50.0), None);
        assert_eq!(percentile(&[1.0, 2.0], -1.0), None);
        assert_eq!(percentile(&[1.0, 2.0], 100.5), None);
        assert_eq!(percentile(&[1.0, 2.0], f64::NAN), None);
        assert_eq!(percentile(&[1.0, f64::NAN], 50.0), None);
        assert_eq!(median(&[3.0, 1.0]), Some(2.0));
        assert_eq!(mean(&[]), None);
        assert_eq!(mean(&[1.0, 2.0, 6.0]), Some(3.0));
    }

    #[test]
    fn quantiles_triple() {
        let q = Quantiles::of(&[1.0, 2.0, 3.0, 4.0]).expect("quantiles");
        assert!(close(q.p10, 1.3) && close(q.median, 2.5) && close(q.p90, 3.7));
        assert_eq!(q.n, 4);
        assert_eq!(Quantiles::of(&[]), None);
        let one = Quantiles::of(&[5.0]).expect("one value");
        assert_eq!((one.p10, one.median, one.p90, one.n), (5.0, 5.0, 5.0, 1));
    }

    #[test]
    fn success_rate_fraction() {
        assert_eq!(success_rate([true, false, true, true]), Some(0.75));
        assert_eq!(success_rate([false]), Some(0.0));
        assert_eq!(success_rate(std::iter::empty()), None);
    }

    #[test]
    fn bootstrap_is_deterministic_and_brackets_the_mean() {
        let diffs = [-3.0, -1.0, 0.0, -2.0, 1.0, -4.0, -1.0, -2.0];
        let a = paired_bootstrap_ci(&diffs, 2000, 42).expect("interval");
        let b = paired_bootstrap_ci(&diffs, 2000, 42).expect("interval");
        assert_eq!(a, b);
        let (m, lo, hi) = a;
        assert!(close(m, -1.5));
        assert!(lo <= m && m <= hi && lo < hi, "{a:?}");
        assert!(lo >= -4.0 && hi <= 1.0);
        let c = paired_bootstrap_ci(&diffs, 2000, 43).expect("interval");
        assert!(close(c.0, m));
        assert_ne!(c, a, "another seed draws other resamples");
    }

    #[test]
    fn bootstrap_interval_narrows_with_more_data() {
        let few = [-3.0, -1.0, 0.0, -2.0, 1.0, -4.0, -1.0, -2.0];
        let many: Vec<f64> = few.iter().copied().cycle().take(few.len() * 16).collect();
        let (_, lo_few, hi_few) = paired_bootstrap_ci(&few, 4000, 7).expect("interval");
        let (m, lo_many, hi_many) = paired_bootstrap_ci(&many, 4000, 7).expect("interval");
        assert!(close(m, -1.5));
        assert!(lo_many <= m && m <= hi_many);
        assert!(hi_many - lo_many < 0.5 * (hi_few - lo_few));
    }

    #[test]
    fn bootstrap_edge_cases() {
        assert_eq!(paired_bootstrap_ci(&[], 100, 1), None);
        assert_eq!(paired_bootstrap_ci(&[1.0], 0, 1), None);
        assert_eq!(paired_bootstrap_ci(&[1.0, f64::INFINITY], 10, 1), None);
        assert_eq!(paired_bootstrap_ci(&[2.0], 50, 1), Some((2.0, 2.0, 2.0)));
    }

    #[test]
    fn median_bootstrap() {
        let diffs = [-3.0, -1.0, 0.0, -2.0, 1.0, -4.0, -1.0, -2.0, -1.0];
        let (m, lo, hi) = paired_bootstrap_median_ci(&diffs, 2000, 5).expect("interval");
        assert_eq!(m, -1.0);
        assert!(lo <= m && m <= hi);
        assert_eq!(
            paired_bootstrap_median_ci(&diffs, 2000, 5),
            Some((m, lo, hi))
        );
        assert_eq!(paired_bootstrap_median_ci(&[], 10, 5), None);
    }
}
