//! Robust losses for iteratively reweighted least squares: each gives the cost `ρ(r)` of a
//! residual and the weight `ρ'(r) / r` its normal equations use.

/// A robust loss on residuals in the solver's unit (metres for ranges, radians for phases).
///
/// In a run configuration: `{ kind = "squared" }`, `{ kind = "huber", scale = 0.3 }` or
/// `{ kind = "cauchy", scale = 0.03 }`.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum RobustLoss {
    /// Plain least squares, `ρ(r) = r² / 2`.
    Squared,
    /// Huber: quadratic within `scale` of zero, linear beyond.
    Huber {
        /// The transition, in the residual's unit.
        scale: f64,
    },
    /// Cauchy (Lorentzian): `ρ(r) = s²/2 · ln(1 + (r/s)²)`; large residuals have almost no
    /// pull, which suits the one-sided NLOS outliers of ranging.
    Cauchy {
        /// The scale `s`, in the residual's unit.
        scale: f64,
    },
}

impl RobustLoss {
    /// The cost of residual `r`.
    pub fn cost(&self, r: f64) -> f64 {
        match *self {
            Self::Squared => 0.5 * r * r,
            Self::Huber { scale } => {
                let a = r.abs();
                if a <= scale {
                    0.5 * r * r
                } else {
                    scale * (a - 0.5 * scale)
                }
            }
            Self::Cauchy { scale } => 0.5 * scale * scale * (r / scale).powi(2).ln_1p(),
        }
    }

    /// The IRLS weight of residual `r` (1 for small residuals, smaller for large ones).
    pub fn weight(&self, r: f64) -> f64 {
        match *self {
            Self::Squared => 1.0,
            Self::Huber { scale } => {
                let a = r.abs();
                if a <= scale { 1.0 } else { scale / a }
            }
            Self::Cauchy { scale } => 1.0 / (1.0 + (r / scale).powi(2)),
        }
    }

    /// Whether the loss's scale is usable (finite and positive).
    pub fn is_valid(&self) -> bool {
        match *self {
            Self::Squared => true,
            Self::Huber { scale } | Self::Cauchy { scale } => scale.is_finite() && scale > 0.0,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn weights_are_derivative_over_residual() {
        for loss in [
            RobustLoss::Squared,
            RobustLoss::Huber { scale: 0.02 },
            RobustLoss::Cauchy { scale: 0.02 },
        ] {
            for r in [-0.3, -0.01, 0.005, 0.05, 0.4] {
                let h = 1e-7;
                let d = (loss.cost(r + h) - loss.cost(r - h)) / (2.0 * h);
                assert!((d / r - loss.weight(r)).abs() < 1e-5, "{loss:?} {r}");
            }
        }
        assert!(RobustLoss::Cauchy { scale: 0.02 }.weight(0.5) < 0.01);
    }
}
