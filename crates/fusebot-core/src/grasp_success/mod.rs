//! Grasp-success models: the probability that a planned top-down grasp lifts its item, from
//! what the robot sees ([`GraspFeatures`]), calibrated to the world the robot acts in.
//!
//! - [`GraspSuccessModel`]: logistic regression over standardized features, saved as JSON.
//! - [`fit`]: fitting one to logged [`Attempt`]s ([`read_attempts`]).
//! - [`calibration`], [`auc`], [`brier`], [`log_loss`]: how well predictions match outcomes;
//!   [`reliability_diagram`]: the picture.
//!
//! ```
//! use fusebot_core::grasp_success::{calibration, auc};
//! let p = [0.1, 0.3, 0.8, 1.0];
//! let lifted = [false, true, true, true];
//! assert!((calibration(&p, &lifted, 2).ece - 0.2).abs() < 1e-12);
//! assert_eq!(auc(&p, &lifted), Some(1.0));
//! ```

mod attempts;
mod features;
mod fit;
mod metrics;
mod model;
mod predictor;
mod reliability;

pub use attempts::{Attempt, AttemptLog, AttemptsError, read_attempts};
pub use features::{FEATURE_NAMES, GraspFeatures};
pub use fit::{DEFAULT_L2, FitError, FitOptions, default_features, fit};
pub use metrics::{
    Calibration, CalibrationBin, LOG_LOSS_EPSILON, auc, brier, calibration, log_loss,
};
pub use model::{
    AT_IMAGE_BORDER, GraspSuccessModel, MODEL_FORMAT, ModelError, TrainedOn, is_feature_name,
    sigmoid,
};
pub use predictor::SuccessPredictor;
pub use reliability::{RELIABILITY_SIZE, ReliabilitySeries, reliability_diagram};
