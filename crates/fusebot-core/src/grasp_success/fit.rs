//! Fitting a [`GraspSuccessModel`] to logged attempts: L2-penalized logistic regression by
//! Newton's method (iteratively reweighted least squares) with a backtracking line search.
//!
//! The objective, over standardized features `x̃_ij = (x_ij − mean_j) / scale_j` (mean and
//! population standard deviation of the training set; scale 1 where the deviation is 0):
//!
//! `J(b, w) = (1/N) Σ_i [log(1 + e^{z_i}) − y_i z_i] + (λ/2) Σ_j w_j²`, `z_i = b + Σ_j w_j x̃_ij`,
//!
//! so `λ` does not grow with the number of attempts and the bias is not penalized. Every sum
//! runs in input order: the same attempts in the same order give the same bits. The model
//! keeps each feature's training range, to which it clamps what it is asked about.

use super::attempts::Attempt;
use super::features::FEATURE_NAMES;
use super::model::{
    AT_IMAGE_BORDER, GraspSuccessModel, ModelError, TrainedOn, feature_column, feature_row, sigmoid,
};
use nalgebra::{DMatrix, DVector};

/// The default L2 penalty on the standardized weights.
pub const DEFAULT_L2: f64 = 1e-2;

/// The default feature set: every name of [`FEATURE_NAMES`] except `map_quality` and
/// `has_map_quality` (so a model needs no grasp-map network) and `repeats_failure`, plus
/// `at_image_border`; `repeats_unheld_failure` is in it. `repeats_failure` is left out
/// because what a repeat of a failed grasp does depends on why the first one failed, which
/// the flag does not say: fitted with it, the model learnt the repeats of the training
/// policies (which fail again) and under-predicted the repeats of the policies that act on it
/// (which mostly repeat a grasp that slipped, and lift as often as a first attempt);
/// `docs/results.md`, fifth session. `--features` takes it. `repeats_unheld_failure` (the
/// repeats of failures in which the gripper held nothing) says what `repeats_failure` does
/// not, and is calibrated on the acting policies' repeats too (`docs/results.md`, sixth
/// session).
pub fn default_features() -> Vec<String> {
    FEATURE_NAMES
        .iter()
        .filter(|n| !matches!(**n, "map_quality" | "has_map_quality" | "repeats_failure"))
        .map(|n| n.to_string())
        .chain(std::iter::once(AT_IMAGE_BORDER.to_string()))
        .collect()
}

/// How to fit.
#[derive(Debug, Clone, PartialEq)]
pub struct FitOptions {
    /// The feature names (of [`FEATURE_NAMES`] and `at_image_border`); default
    /// [`default_features`].
    pub features: Vec<String>,
    /// The L2 penalty `λ` on the standardized weights (not on the bias); default
    /// [`DEFAULT_L2`].
    pub l2: f64,
    /// The most Newton iterations; default 50.
    pub max_iterations: usize,
    /// Converged when every component of the objective's gradient is at most this; default
    /// 1e-10.
    pub tolerance: f64,
    /// The log files the attempts came from, recorded in [`TrainedOn::sources`] (sorted).
    pub sources: Vec<String>,
    /// The command line, recorded in [`TrainedOn::command`].
    pub command: String,
}

impl Default for FitOptions {
    fn default() -> Self {
        Self {
            features: default_features(),
            l2: DEFAULT_L2,
            max_iterations: 50,
            tolerance: 1e-10,
            sources: Vec::new(),
            command: String::new(),
        }
    }
}

/// Why a model could not be fitted.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum FitError {
    /// No attempts to fit to.
    #[error("no grasp attempts to fit to")]
    NoAttempts,
    /// Every attempt had the same outcome.
    #[error(
        "all {attempts} attempts {}: a success model needs both outcomes",
        if *lifted { "lifted something" } else { "lifted nothing" }
    )]
    OneClass {
        /// How many attempts.
        attempts: usize,
        /// Their one outcome.
        lifted: bool,
    },
    /// An option is out of range or a feature name is unknown.
    #[error("option `{option}` = {value}: {reason}")]
    Option {
        /// The option (`features`, `l2`, `max_iterations`, `tolerance`).
        option: &'static str,
        /// The value at fault.
        value: String,
        /// What is wrong.
        reason: String,
    },
    /// An attempt has a feature that is not a finite number.
    #[error("attempt {attempt}: feature `{feature}` = {value} is not finite")]
    NonFinite {
        /// Index of the attempt.
        attempt: usize,
        /// The feature.
        feature: String,
        /// Its value.
        value: f64,
    },
    /// Newton's method stopped before the gradient was below the tolerance (try a larger
    /// `l2`: without a penalty, separable data has no finite optimum).
    #[error(
        "not converged after {iterations} iterations: largest gradient component {gradient:e} (try a larger l2)"
    )]
    NotConverged {
        /// Iterations run.
        iterations: usize,
        /// The largest gradient component at the end.
        gradient: f64,
    },
    /// The fitted numbers did not make a valid model.
    #[error(transparent)]
    Model(#[from] ModelError),
}

/// The objective `J` and the standardized design at parameters `theta = [b, w…]`.
struct Problem<'a> {
    rows: &'a [Vec<f64>],
    y: &'a [f64],
    l2: f64,
}

impl Problem<'_> {
    fn z(&self, theta: &[f64], row: &[f64]) -> f64 {
        let mut z = theta[0];
        for (w, x) in theta[1..].iter().zip(row) {
            z += w * x;
        }
        z
    }

    fn objective(&self, theta: &[f64]) -> f64 {
        let n = self.rows.len() as f64;
        let mut loss = 0.0;
        for (row, &y) in self.rows.iter().zip(self.y) {
            let z = self.z(theta, row);
            let softplus = if z > 0.0 {
                z + (-z).exp().ln_1p()
            } else {
                z.exp().ln_1p()
            };
            loss += softplus - y * z;
        }
        let mut penalty = 0.0;
        for w in &theta[1..] {
            penalty += w * w;
        }
        loss / n + 0.5 * self.l2 * penalty
    }

    /// The gradient and Hessian of `J`.
    fn derivatives(&self, theta: &[f64]) -> (DVector<f64>, DMatrix<f64>) {
        let k = theta.len();
        let n = self.rows.len() as f64;
        let mut g = DVector::zeros(k);
        let mut h = DMatrix::zeros(k, k);
        let mut x = vec![1.0; k];
        for (row, &y) in self.rows.iter().zip(self.y) {
            x[1..].copy_from_slice(row);
            let p = sigmoid(self.z(theta, row));
            let r = p - y;
            let s = p * (1.0 - p);
            for a in 0..k {
                g[a] += r * x[a];
                for b in 0..=a {
                    h[(a, b)] += s * x[a] * x[b];
                }
            }
        }
        for a in 0..k {
            g[a] /= n;
            for b in 0..=a {
                h[(a, b)] /= n;
                h[(b, a)] = h[(a, b)];
            }
            if a > 0 {
                g[a] += self.l2 * theta[a];
                h[(a, a)] += self.l2;
            }
        }
        (g, h)
    }
}

fn max_abs(v: &DVector<f64>) -> f64 {
    v.iter().fold(0.0, |m, x| m.max(x.abs()))
}

/// Fits a model to `attempts` (see the module docs for the objective).
pub fn fit(attempts: &[Attempt], options: &FitOptions) -> Result<GraspSuccessModel, FitError> {
    let bad = |option: &'static str, value: String, reason: &str| FitError::Option {
        option,
        value,
        reason: reason.to_string(),
    };
    if options.features.is_empty() {
        return Err(bad(
            "features",
            "[]".into(),
            "at least one feature is needed",
        ));
    }
    let mut columns = Vec::new();
    for name in &options.features {
        let Some(c) = feature_column(name) else {
            return Err(bad(
                "features",
                format!("{name:?}"),
                &format!(
                    "unknown feature (known: {}, {AT_IMAGE_BORDER})",
                    FEATURE_NAMES.join(", ")
                ),
            ));
        };
        if columns.contains(&c) {
            return Err(bad("features", format!("{name:?}"), "repeated feature"));
        }
        columns.push(c);
    }
    if !(options.l2.is_finite() && options.l2 >= 0.0) {
        return Err(bad("l2", options.l2.to_string(), "must be finite and ≥ 0"));
    }
    if options.max_iterations == 0 {
        return Err(bad("max_iterations", "0".into(), "must be at least 1"));
    }
    if !(options.tolerance.is_finite() && options.tolerance > 0.0) {
        return Err(bad(
            "tolerance",
            options.tolerance.to_string(),
            "must be finite and > 0",
        ));
    }
    if attempts.is_empty() {
        return Err(FitError::NoAttempts);
    }
    let successes = attempts.iter().filter(|a| a.lifted).count();
    if successes == 0 || successes == attempts.len() {
        return Err(FitError::OneClass {
            attempts: attempts.len(),
            lifted: successes > 0,
        });
    }

    // Raw inputs, checked finite; then the training set's mean and standard deviation.
    let k = columns.len();
    let mut raw = Vec::with_capacity(attempts.len());
    for (i, a) in attempts.iter().enumerate() {
        let all = feature_row(&a.features);
        let row: Vec<f64> = columns.iter().map(|&c| all[c]).collect();
        if let Some(j) = row.iter().position(|x| !x.is_finite()) {
            return Err(FitError::NonFinite {
                attempt: i,
                feature: options.features[j].clone(),
                value: row[j],
            });
        }
        raw.push(row);
    }
    let n = attempts.len() as f64;
    let mut mean = vec![0.0; k];
    for row in &raw {
        for (m, x) in mean.iter_mut().zip(row) {
            *m += x;
        }
    }
    mean.iter_mut().for_each(|m| *m /= n);
    // A constant feature's mean is its value exactly, so it standardizes to exactly 0 (and
    // keeps a weight of exactly 0) rather than to rounding noise.
    for (j, m) in mean.iter_mut().enumerate() {
        if raw.iter().all(|r| r[j] == raw[0][j]) {
            *m = raw[0][j];
        }
    }
    let mut var = vec![0.0; k];
    for row in &raw {
        for ((v, x), m) in var.iter_mut().zip(row).zip(&mean) {
            *v += (x - m).powi(2);
        }
    }
    let scale: Vec<f64> = var
        .iter()
        .zip(&mean)
        .map(|(v, m)| {
            let sd = (v / n).sqrt();
            // A constant feature's computed deviation is rounding noise: treat it as 0.
            if sd <= 1e-12 * m.abs().max(1.0) {
                1.0
            } else {
                sd
            }
        })
        .collect();
    let rows: Vec<Vec<f64>> = raw
        .iter()
        .map(|r| (0..k).map(|j| (r[j] - mean[j]) / scale[j]).collect())
        .collect();
    let y: Vec<f64> = attempts
        .iter()
        .map(|a| f64::from(u8::from(a.lifted)))
        .collect();
    let problem = Problem {
        rows: &rows,
        y: &y,
        l2: options.l2,
    };

    // Newton from the prior log-odds with zero weights.
    let rate = successes as f64 / n;
    let mut theta = vec![0.0; k + 1];
    theta[0] = (rate / (1.0 - rate)).ln();
    let mut converged = false;
    let mut iterations = 0;
    let mut gradient = f64::INFINITY;
    while iterations < options.max_iterations {
        let (g, mut h) = problem.derivatives(&theta);
        gradient = max_abs(&g);
        if gradient <= options.tolerance {
            converged = true;
            break;
        }
        iterations += 1;
        // A tiny ridge keeps the solve defined when a direction has no curvature (a constant
        // feature with l2 = 0); it changes the step, not the optimum.
        for a in 0..=k {
            h[(a, a)] += 1e-12;
        }
        let Some(chol) = h.cholesky() else {
            break;
        };
        let step = chol.solve(&g);
        let j0 = problem.objective(&theta);
        let slope = g.dot(&step);
        let newton: Vec<f64> = theta.iter().zip(step.iter()).map(|(p, d)| p - d).collect();
        // Near the optimum the decrease a Newton step makes (about slope / 2) is below what the
        // objective's rounding can show, and the Armijo test below would cut the step to
        // nothing. There the full step is taken when it shrinks the gradient.
        if slope.abs() <= 1e-12 * j0.abs().max(1.0) {
            let (g_newton, _) = problem.derivatives(&newton);
            if max_abs(&g_newton) < gradient {
                theta = newton;
                continue;
            }
        }
        let mut t = 1.0;
        let mut accepted = false;
        for _ in 0..40 {
            let trial: Vec<f64> = theta
                .iter()
                .zip(step.iter())
                .map(|(p, d)| p - t * d)
                .collect();
            if problem.objective(&trial) <= j0 - 1e-4 * t * slope {
                theta = trial;
                accepted = true;
                break;
            }
            t *= 0.5;
        }
        if !accepted {
            // No decrease is representable: the gradient is as small as rounding allows.
            let (g, _) = problem.derivatives(&theta);
            gradient = max_abs(&g);
            converged = gradient <= options.tolerance.max(1e-8);
            break;
        }
    }
    if !converged && iterations >= options.max_iterations {
        let (g, _) = problem.derivatives(&theta);
        gradient = max_abs(&g);
        converged = gradient <= options.tolerance;
    }
    if !converged {
        return Err(FitError::NotConverged {
            iterations,
            gradient,
        });
    }
    let mut sources = options.sources.clone();
    sources.sort();
    let (mut lo, mut hi) = (raw[0].clone(), raw[0].clone());
    for row in &raw {
        for j in 0..k {
            lo[j] = lo[j].min(row[j]);
            hi[j] = hi[j].max(row[j]);
        }
    }
    Ok(GraspSuccessModel::new(
        options.features.clone(),
        mean,
        scale,
        theta[1..].to_vec(),
        theta[0],
        options.l2,
        TrainedOn {
            attempts: attempts.len(),
            successes,
            sources,
            command: options.command.clone(),
        },
    )?
    .with_range(lo, hi)?)
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::grasp_success::features::GraspFeatures;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// Features with clearance, covered fraction and border drawn at random, the rest fixed.
    pub(crate) fn random_features(rng: &mut ChaCha8Rng) -> GraspFeatures {
        GraspFeatures {
            map_quality: Some(rng.random_range(0.0..1.0)),
            jaw_clearance_m: rng.random_range(-0.03..0.03),
            chord_width_m: 0.05,
            width_margin_m: 0.03,
            covered_fraction: rng.random_range(0.0..1.0),
            higher_neighbours: rng.random_range(0..3),
            mask_area_m2: 0.004,
            top_height_m: 0.08,
            height_above_jaws_m: 0.02,
            centre_offset_m: 0.003,
            roundness: 0.7,
            valid_depth_fraction: 1.0,
            at_image_border: rng.random_bool(0.3),
            repeats_failure: false,
            repeats_unheld_failure: false,
        }
    }

    /// Attempts drawn from a known logistic model: log-odds
    /// `0.3 + 100·clearance − 2·covered − 1·border`.
    pub(crate) fn synthetic(n: usize, seed: u64) -> Vec<Attempt> {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        (0..n)
            .map(|_| {
                let features = random_features(&mut rng);
                let z = 0.3 + 100.0 * features.jaw_clearance_m
                    - 2.0 * features.covered_fraction
                    - f64::from(u8::from(features.at_image_border));
                let lifted = rng.random_bool(sigmoid(z));
                Attempt { features, lifted }
            })
            .collect()
    }

    fn options(features: &[&str]) -> FitOptions {
        FitOptions {
            features: features.iter().map(|s| s.to_string()).collect(),
            ..FitOptions::default()
        }
    }

    #[test]
    fn fit_recovers_the_signs_and_sizes_of_known_weights() {
        let attempts = synthetic(4000, 11);
        let opts = options(&[
            "jaw_clearance_m",
            "covered_fraction",
            "at_image_border",
            "higher_neighbours",
        ]);
        let m = fit(&attempts, &opts).unwrap();
        // Standardized weights are raw weights times the feature's deviation.
        let raw: Vec<f64> = m
            .weights()
            .iter()
            .zip(m.scale())
            .map(|(w, s)| w / s)
            .collect();
        assert!((raw[0] - 100.0).abs() < 20.0, "clearance {raw:?}");
        assert!((raw[1] + 2.0).abs() < 0.5, "covered {raw:?}");
        assert!((raw[2] + 1.0).abs() < 0.35, "border {raw:?}");
        assert!(raw[3].abs() < 0.25, "unused feature {raw:?}");
        assert_eq!(m.trained_on().attempts, 4000);
    }

    #[test]
    fn a_blocked_jaw_is_learned_as_the_step_it_is() {
        // The world's rule: a jaw landing on something fails (5 % lift), a clear grasp lifts
        // in 80 % whatever its clearance. A weight on the raw clearance alone can only tilt a
        // line through the step; the derived `jaw_blocked` input takes it whole.
        let mut rng = ChaCha8Rng::seed_from_u64(17);
        let attempts: Vec<Attempt> = (0..3000)
            .map(|_| {
                let features = random_features(&mut rng);
                let p = if features.jaw_clearance_m < 0.0 {
                    0.05
                } else {
                    0.8
                };
                let lifted = rng.random_bool(p);
                Attempt { features, lifted }
            })
            .collect();
        let with = fit(&attempts, &options(&["jaw_clearance_m", "jaw_blocked"])).unwrap();
        let without = fit(&attempts, &options(&["jaw_clearance_m"])).unwrap();
        assert!(with.weights()[1] < -1.0, "{:?}", with.weights());
        let at = |m: &GraspSuccessModel, c: f64| {
            m.predict(&GraspFeatures {
                jaw_clearance_m: c,
                ..attempts[0].features
            })
        };
        // Just past the step and far from it, the step model is near the world's rates.
        for (c, p) in [(-0.002, 0.05), (-0.025, 0.05), (0.002, 0.8), (0.025, 0.8)] {
            assert!((at(&with, c) - p).abs() < 0.06, "{c}: {}", at(&with, c));
        }
        // The line misses by far more just past the step on one side or the other.
        let miss = (at(&without, -0.002) - 0.05)
            .abs()
            .max((at(&without, 0.002) - 0.8).abs());
        assert!(miss > 0.15, "{miss}");
    }

    #[test]
    fn the_repeat_flag_is_fitted_when_asked_for_and_is_not_a_default() {
        assert!(!default_features().iter().any(|f| f == "repeats_failure"));
        assert!(
            default_features()
                .iter()
                .any(|f| f == "repeats_unheld_failure")
        );
        // Repeats of a failure lift in 20 %, first attempts in 75 %.
        let mut rng = ChaCha8Rng::seed_from_u64(23);
        let attempts: Vec<Attempt> = (0..2000)
            .map(|_| {
                let features = GraspFeatures {
                    repeats_failure: rng.random_bool(0.2),
                    ..random_features(&mut rng)
                };
                let p = if features.repeats_failure { 0.2 } else { 0.75 };
                let lifted = rng.random_bool(p);
                Attempt { features, lifted }
            })
            .collect();
        let m = fit(&attempts, &options(&["repeats_failure"])).unwrap();
        let at = |repeats_failure: bool| {
            m.predict(&GraspFeatures {
                repeats_failure,
                ..attempts[0].features
            })
        };
        assert!((at(true) - 0.2).abs() < 0.05, "{}", at(true));
        assert!((at(false) - 0.75).abs() < 0.05, "{}", at(false));
    }

    #[test]
    fn the_same_attempts_give_the_same_bytes() {
        let attempts = synthetic(300, 5);
        let opts = FitOptions {
            sources: vec!["b.jsonl".into(), "a.jsonl".into()],
            command: "fusebot grasp-model fit".into(),
            ..FitOptions::default()
        };
        let a = fit(&attempts, &opts).unwrap().to_json_string();
        let b = fit(&attempts, &opts).unwrap().to_json_string();
        assert_eq!(a, b);
        let m = GraspSuccessModel::from_json_str(&a).unwrap();
        assert_eq!(m.trained_on().sources, ["a.jsonl", "b.jsonl"]);
        assert_eq!(m.features(), default_features().as_slice());
    }

    #[test]
    fn newton_converges_to_a_tight_tolerance_on_many_noisy_attempts() {
        // Every default feature drawn at random and a noisy outcome: near the optimum the
        // objective's rounding hides the decrease of a Newton step, which must still be taken.
        for seed in 0..12 {
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            let attempts: Vec<Attempt> = (0..2000)
                .map(|_| {
                    let features = GraspFeatures {
                        map_quality: Some(rng.random_range(0.0..2.0)),
                        jaw_clearance_m: rng.random_range(-0.1..0.1),
                        chord_width_m: rng.random_range(0.01..0.12),
                        width_margin_m: rng.random_range(-0.03..0.07),
                        covered_fraction: rng.random_range(0.0..1.0),
                        higher_neighbours: rng.random_range(0..5),
                        mask_area_m2: rng.random_range(0.0005..0.03),
                        top_height_m: rng.random_range(0.01..0.25),
                        height_above_jaws_m: rng.random_range(-0.05..0.15),
                        centre_offset_m: rng.random_range(0.0..0.05),
                        roundness: rng.random_range(0.05..1.0),
                        valid_depth_fraction: rng.random_range(0.5..1.0),
                        at_image_border: rng.random_bool(0.2),
                        repeats_failure: rng.random_bool(0.1),
                        repeats_unheld_failure: rng.random_bool(0.05),
                    };
                    let z = 1.0 + 20.0 * features.jaw_clearance_m - 1.5 * features.covered_fraction;
                    let lifted = rng.random_bool(sigmoid(z));
                    Attempt { features, lifted }
                })
                .collect();
            let opts = FitOptions {
                tolerance: 1e-12,
                ..FitOptions::default()
            };
            assert!(fit(&attempts, &opts).is_ok(), "seed {seed}");
        }
    }

    #[test]
    fn a_constant_feature_gets_scale_one_and_no_weight() {
        let attempts = synthetic(200, 3);
        let m = fit(&attempts, &options(&["jaw_clearance_m", "roundness"])).unwrap();
        assert_eq!((m.mean()[1], m.scale()[1]), (0.7, 1.0));
        assert_eq!(m.weights()[1], 0.0);
        // Even without a penalty.
        let mut opts = options(&["jaw_clearance_m", "roundness"]);
        opts.l2 = 0.0;
        assert!(fit(&attempts, &opts).is_ok());
    }

    #[test]
    fn the_fit_keeps_each_features_training_range_and_clamps_to_it() {
        let attempts = synthetic(200, 5);
        let m = fit(&attempts, &options(&["jaw_clearance_m", "roundness"])).unwrap();
        let row = |a: &Attempt| a.features.jaw_clearance_m;
        let lo = attempts.iter().map(row).fold(f64::INFINITY, f64::min);
        let hi = attempts.iter().map(row).fold(f64::NEG_INFINITY, f64::max);
        let (min, max) = m.range().expect("a fitted model has a range");
        assert_eq!((min, max), (&[lo, 0.7][..], &[hi, 0.7][..]));
        // Clearance carries a large positive weight: beyond the largest clearance seen, the
        // probability stops growing; below the smallest, it stops falling.
        let at = |c: f64| {
            m.predict(&GraspFeatures {
                jaw_clearance_m: c,
                ..attempts[0].features
            })
        };
        assert_eq!(at(hi + 0.05), at(hi));
        assert_eq!(at(lo - 0.05), at(lo));
        assert!(at(hi) > at(0.5 * (lo + hi)) && at(0.5 * (lo + hi)) > at(lo));
    }

    #[test]
    fn bad_inputs_are_refused() {
        let attempts = synthetic(50, 1);
        assert!(matches!(
            fit(&[], &FitOptions::default()),
            Err(FitError::NoAttempts)
        ));
        let all_lifted: Vec<Attempt> = attempts
            .iter()
            .map(|a| Attempt { lifted: true, ..*a })
            .collect();
        assert!(matches!(
            fit(&all_lifted, &FitOptions::default()),
            Err(FitError::OneClass {
                attempts: 50,
                lifted: true
            })
        ));
        let msg = fit(&attempts, &options(&["jaw_width"]))
            .unwrap_err()
            .to_string();
        assert!(msg.contains("\"jaw_width\""), "{msg}");
        let opts = FitOptions {
            l2: -1.0,
            ..FitOptions::default()
        };
        assert!(matches!(
            fit(&attempts, &opts),
            Err(FitError::Option { option: "l2", .. })
        ));
    }

    #[test]
    fn an_iteration_cap_too_small_is_reported() {
        let attempts = synthetic(200, 2);
        let mut opts = options(&["jaw_clearance_m"]);
        opts.max_iterations = 1;
        match fit(&attempts, &opts) {
            Err(FitError::NotConverged {
                iterations,
                gradient,
            }) => {
                assert_eq!(iterations, 1);
                assert!(gradient > opts.tolerance);
            }
            other => panic!("{other:?}"),
        }
    }
}
