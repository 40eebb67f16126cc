//! How well predicted probabilities match outcomes: calibration (reliability bins and the
//! expected calibration error), ranking (AUC), and the Brier score and log loss.

use serde::Serialize;

/// One equal-width bin `[lower, upper)` of predictions (the last bin includes 1).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct CalibrationBin {
    /// The bin's lower edge.
    pub lower: f64,
    /// The bin's upper edge.
    pub upper: f64,
    /// How many predictions fell in the bin.
    pub count: usize,
    /// How many of those were positive (lifted).
    pub positives: usize,
    /// The bin's mean prediction (`None` when empty).
    pub mean_prediction: Option<f64>,
    /// The bin's fraction of positives (`None` when empty).
    pub observed_frequency: Option<f64>,
}

/// Reliability bins and the expected calibration error of a set of predictions.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Calibration {
    /// The expected calibration error `Σ_b (n_b / N) · |mean_prediction_b − observed_b|`
    /// (0 when there are no predictions).
    pub ece: f64,
    /// The equal-width bins over `[0, 1]`, from 0 up.
    pub bins: Vec<CalibrationBin>,
}

fn check_lengths(predictions: &[f64], outcomes: &[bool]) {
    assert_eq!(
        predictions.len(),
        outcomes.len(),
        "one outcome per prediction"
    );
}

/// Reliability bins over `[0, 1]` (`bins` of equal width; a prediction `p` falls in bin
/// `min(⌊p · bins⌋, bins − 1)`, values outside `[0, 1]` in the end bins) and the ECE.
///
/// # Panics
/// If `bins` is 0 or the slices differ in length.
pub fn calibration(predictions: &[f64], outcomes: &[bool], bins: usize) -> Calibration {
    assert!(bins > 0, "at least one bin");
    check_lengths(predictions, outcomes);
    let mut count = vec![0usize; bins];
    let mut positives = vec![0usize; bins];
    let mut sum = vec![0.0; bins];
    for (&p, &y) in predictions.iter().zip(outcomes) {
        let b = ((p.clamp(0.0, 1.0) * bins as f64) as usize).min(bins - 1);
        count[b] += 1;
        positives[b] += usize::from(y);
        sum[b] += p;
    }
    let n = predictions.len() as f64;
    let mut ece = 0.0;
    let bins: Vec<CalibrationBin> = (0..bins)
        .map(|b| {
            let (mean, observed) = if count[b] == 0 {
                (None, None)
            } else {
                let c = count[b] as f64;
                let mean = sum[b] / c;
                let observed = positives[b] as f64 / c;
                ece += c / n * (mean - observed).abs();
                (Some(mean), Some(observed))
            };
            CalibrationBin {
                lower: b as f64 / bins as f64,
                upper: (b + 1) as f64 / bins as f64,
                count: count[b],
                positives: positives[b],
                mean_prediction: mean,
                observed_frequency: observed,
            }
        })
        .collect();
    Calibration { ece, bins }
}

/// The area under the ROC curve: the probability that a random positive scores above a random
/// negative, ties counting ½ (the Mann–Whitney statistic). `None` without both classes.
///
/// # Panics
/// If the slices differ in length or a score is NaN.
pub fn auc(scores: &[f64], outcomes: &[bool]) -> Option<f64> {
    check_lengths(scores, outcomes);
    assert!(scores.iter().all(|s| !s.is_nan()), "scores must not be NaN");
    let positives = outcomes.iter().filter(|&&y| y).count();
    let negatives = outcomes.len() - positives;
    if positives == 0 || negatives == 0 {
        return None;
    }
    let mut order: Vec<usize> = (0..scores.len()).collect();
    order.sort_by(|&a, &b| scores[a].total_cmp(&scores[b]));
    // Sum of the positives' ranks (from 1), tied scores sharing their mean rank.
    let mut rank_sum = 0.0;
    let mut i = 0;
    while i < order.len() {
        let mut j = i;
        while j + 1 < order.len() && scores[order[j + 1]] == scores[order[i]] {
            j += 1;
        }
        let mean_rank = (i + j) as f64 / 2.0 + 1.0;
        let tied_positives = order[i..=j].iter().filter(|&&k| outcomes[k]).count();
        rank_sum += mean_rank * tied_positives as f64;
        i = j + 1;
    }
    let (p, q) = (positives as f64, negatives as f64);
    Some((rank_sum - p * (p + 1.0) / 2.0) / (p * q))
}

/// The Brier score: the mean of `(p − y)²` (NaN when empty).
///
/// # Panics
/// If the slices differ in length.
pub fn brier(predictions: &[f64], outcomes: &[bool]) -> f64 {
    check_lengths(predictions, outcomes);
    let mut s = 0.0;
    for (&p, &y) in predictions.iter().zip(outcomes) {
        s += (p - f64::from(u8::from(y))).powi(2);
    }
    s / predictions.len() as f64
}

/// The smallest distance from 0 and 1 [`log_loss`] clips predictions to.
pub const LOG_LOSS_EPSILON: f64 = 1e-15;

/// The mean negative log-likelihood `−mean(y ln p + (1 − y) ln(1 − p))`, natural log, with `p`
/// clipped to `[ε, 1 − ε]` ([`LOG_LOSS_EPSILON`]) (NaN when empty).
///
/// # Panics
/// If the slices differ in length.
pub fn log_loss(predictions: &[f64], outcomes: &[bool]) -> f64 {
    check_lengths(predictions, outcomes);
    let mut s = 0.0;
    for (&p, &y) in predictions.iter().zip(outcomes) {
        let p = p.clamp(LOG_LOSS_EPSILON, 1.0 - LOG_LOSS_EPSILON);
        s -= if y { p.ln() } else { (1.0 - p).ln() };
    }
    s / predictions.len() as f64
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grasp_success::fit::tests::synthetic;
    use crate::grasp_success::fit::{FitOptions, fit};

    #[test]
    fn ece_by_hand() {
        // Bins of width 0.5: [0.1, 0.3] with outcomes (no, yes): mean 0.2, observed 0.5;
        // [0.8, 1.0] with (yes, yes): mean 0.9, observed 1.
        // ECE = 0.5 · 0.3 + 0.5 · 0.1 = 0.2.
        let c = calibration(&[0.1, 0.3, 0.8, 1.0], &[false, true, true, true], 2);
        assert!((c.ece - 0.2).abs() < 1e-12, "{}", c.ece);
        assert_eq!(c.bins[0].count, 2);
        assert_eq!(c.bins[0].positives, 1);
        assert!((c.bins[0].mean_prediction.unwrap() - 0.2).abs() < 1e-12);
        assert_eq!(c.bins[0].observed_frequency, Some(0.5));
        assert_eq!(c.bins[1].count, 2, "p = 1 falls in the last bin");
        assert_eq!((c.bins[1].lower, c.bins[1].upper), (0.5, 1.0));
        // Empty bins have no mean and do not count.
        let c = calibration(&[0.05, 0.05], &[false, false], 10);
        assert!((c.ece - 0.05).abs() < 1e-12);
        assert_eq!(c.bins[5].mean_prediction, None);
        assert_eq!(calibration(&[], &[], 4).ece, 0.0);
    }

    #[test]
    fn auc_by_hand_with_ties() {
        // Positives 0.8, 0.4; negatives 0.4, 0.1. Pairs: (0.8>0.4) 1, (0.8>0.1) 1,
        // (0.4=0.4) ½, (0.4>0.1) 1: 3.5 / 4.
        let a = auc(&[0.8, 0.4, 0.4, 0.1], &[true, true, false, false]).unwrap();
        assert!((a - 0.875).abs() < 1e-12, "{a}");
        assert_eq!(auc(&[0.1, 0.9], &[false, true]), Some(1.0));
        assert_eq!(auc(&[0.1, 0.9], &[true, false]), Some(0.0));
        assert_eq!(auc(&[0.5, 0.5, 0.5], &[true, false, true]), Some(0.5));
        assert_eq!(auc(&[0.5, 0.7], &[true, true]), None);
    }

    #[test]
    fn brier_and_log_loss_by_hand() {
        let p = [0.9, 0.2];
        let y = [true, false];
        assert!((brier(&p, &y) - (0.01 + 0.04) / 2.0).abs() < 1e-12);
        let expected = -(0.9f64.ln() + 0.8f64.ln()) / 2.0;
        assert!((log_loss(&p, &y) - expected).abs() < 1e-12);
        // A confident miss is clipped, not infinite.
        assert!((log_loss(&[0.0], &[true]) + LOG_LOSS_EPSILON.ln()).abs() < 1e-9);
    }

    #[test]
    fn a_model_is_calibrated_on_its_own_training_data() {
        let attempts = synthetic(3000, 21);
        let m = fit(&attempts, &FitOptions::default()).unwrap();
        let p: Vec<f64> = attempts.iter().map(|a| m.predict(&a.features)).collect();
        let y: Vec<bool> = attempts.iter().map(|a| a.lifted).collect();
        let c = calibration(&p, &y, 10);
        assert!(c.ece < 0.03, "ece {}", c.ece);
        let a = auc(&p, &y).unwrap();
        assert!(a > 0.75, "auc {a}");
        // A constant prediction at the base rate ranks nothing.
        let rate = y.iter().filter(|&&v| v).count() as f64 / y.len() as f64;
        assert_eq!(auc(&vec![rate; y.len()], &y), Some(0.5));
        assert!(brier(&p, &y) < brier(&vec![rate; y.len()], &y));
    }
}
