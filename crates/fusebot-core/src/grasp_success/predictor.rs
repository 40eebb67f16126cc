//! The seam between perception and a grasp-success model: anything that turns what the robot
//! sees of a planned grasp into the probability that it lifts the item.

use super::GraspFeatures;

/// A grasp-success predictor: the probability, in `[0, 1]`, that a planned top-down grasp
/// with these features lifts its item.
pub trait SuccessPredictor: Send + Sync + std::fmt::Debug {
    /// `P(lift | features)`, in `[0, 1]`.
    fn predict(&self, features: &GraspFeatures) -> f64;

    /// A short name recorded with every result (e.g. the model file's stem and its hash).
    fn name(&self) -> String;

    /// Whether [`SuccessPredictor::predict`] reads the grasp maps' quality
    /// ([`GraspFeatures::map_quality`]). The default is yes.
    fn reads_map_quality(&self) -> bool {
        true
    }
}

impl SuccessPredictor for super::GraspSuccessModel {
    fn predict(&self, features: &GraspFeatures) -> f64 {
        super::GraspSuccessModel::predict(self, features)
    }

    /// `calibrated-<16 hex digits>`: FNV-1a (64 bit) of the model's JSON text, so that two
    /// results name the same model exactly when they used the same file contents.
    fn name(&self) -> String {
        let h = crate::fingerprint::fnv1a64(self.to_json_string().as_bytes());
        format!("calibrated-{h:016x}")
    }

    /// Whether its features include `map_quality` or `has_map_quality`.
    fn reads_map_quality(&self) -> bool {
        self.features()
            .iter()
            .any(|f| f == "map_quality" || f == "has_map_quality")
    }
}
