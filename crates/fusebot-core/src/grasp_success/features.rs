//! What the robot sees of one planned top-down grasp, as numbers a grasp-success model can
//! weigh. Every feature is computed from the frame the grasp was planned on (depth, pose,
//! intrinsics, the instance masks and the grasp maps), and one from the robot's memory of its
//! own grasps (`repeats_failure`): nothing here needs a simulator.
//!
//! Lengths are metres, heights are world z (the table top at z = 0), areas m².

use serde::{Deserialize, Serialize};

/// The features of one planned grasp on one mask.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GraspFeatures {
    /// The best grasp-map quality inside the mask (GG-CNN's or the analytic model's raw
    /// output, clipped to `[0, 2]`); `None` when no grasp map was computed.
    pub map_quality: Option<f64>,
    /// The smallest clearance over the jaw sample points of the chosen closing axis: the
    /// mask's top minus the jaw depth minus the surface height where a jaw descends, metres
    /// (positive: clear; negative: a jaw would land on something), clipped to `[-0.1, 0.1]`.
    pub jaw_clearance_m: f64,
    /// The mask's chord under the jaw pads along the chosen closing axis, metres.
    pub chord_width_m: f64,
    /// The gripper's opening minus the chord, metres (negative: too wide to close around).
    pub width_margin_m: f64,
    /// The fraction of the mask's outline that runs under a higher neighbouring mask.
    pub covered_fraction: f64,
    /// How many distinct neighbouring masks are higher than this one across its outline.
    pub higher_neighbours: u32,
    /// The mask's area on the item's surface, m² (each pixel's footprint at its depth).
    pub mask_area_m2: f64,
    /// The mask's highest point above the table, metres.
    pub top_height_m: f64,
    /// The mask's top minus the highest surface around it where the jaws descend, metres.
    pub height_above_jaws_m: f64,
    /// Distance from the mask's centroid to the chosen grasp centre, metres.
    pub centre_offset_m: f64,
    /// The mask's minor over major spread (square root of the eigenvalue ratio of its
    /// world x–y covariance), in `[0, 1]`.
    pub roundness: f64,
    /// The fraction of the mask's pixels with a valid depth reading.
    pub valid_depth_fraction: f64,
    /// Whether the mask touches the image border (the item may continue out of view).
    pub at_image_border: bool,
    /// Whether the grasp repeats one that lifted nothing since the robot last lifted anything
    /// (centre and closing axis alike, [`crate::policy::grasp_memory`]). Optional in a file
    /// (absent: `false`).
    #[serde(default)]
    pub repeats_failure: bool,
    /// Whether the grasp repeats, in the same sense, a failure in which the gripper had closed
    /// on nothing ([`crate::search::GraspReport::held`] `Some(false)`): a jaw landed on
    /// something or the item was wider than the opening, which a repeat meets again. Optional
    /// in a file (absent: `false`).
    #[serde(default)]
    pub repeats_unheld_failure: bool,
}

/// The names of the numeric inputs [`GraspFeatures::values`] gives, in order. Three are derived
/// from the fields rather than stored: `has_map_quality` (1 when `map_quality` is present),
/// `jaw_blocked` (1 when `jaw_clearance_m` is negative: a jaw would land on something higher
/// than the grasp height) and `over_opening_m` (how far the chord exceeds the opening,
/// `max(0, −width_margin_m)`). A parallel-jaw grasp has hard limits, a jaw landing on a
/// neighbour or a chord wider than the jaws open, that a weight on the raw clearance or margin
/// can only approximate: over the clear grasps' range the clearance barely matters, past 0 it
/// decides. The last two, `repeats_failure` and `repeats_unheld_failure`, are the stored flags
/// as 0 or 1, which nothing in one frame shows: a grasp that failed for a reason that stays
/// (the jaws met a neighbour, the item is too wide) mostly fails again on the unchanged pile,
/// one that slipped mostly does not. The first flag does not say which, and is not a default
/// feature; the second marks the repeats of failures in which the gripper closed on nothing,
/// and is ([`super::default_features`]).
pub const FEATURE_NAMES: [&str; 17] = [
    "map_quality",
    "has_map_quality",
    "jaw_clearance_m",
    "chord_width_m",
    "width_margin_m",
    "covered_fraction",
    "higher_neighbours",
    "mask_area_m2",
    "top_height_m",
    "height_above_jaws_m",
    "centre_offset_m",
    "roundness",
    "valid_depth_fraction",
    "jaw_blocked",
    "over_opening_m",
    "repeats_failure",
    "repeats_unheld_failure",
];

impl GraspFeatures {
    /// The features as numbers, in [`FEATURE_NAMES`] order (`at_image_border` is read by
    /// [`GraspFeatures::value`] as `"at_image_border"`).
    pub fn values(&self) -> [f64; 17] {
        [
            self.map_quality.unwrap_or(0.0),
            f64::from(u8::from(self.map_quality.is_some())),
            self.jaw_clearance_m,
            self.chord_width_m,
            self.width_margin_m,
            self.covered_fraction,
            f64::from(self.higher_neighbours),
            self.mask_area_m2,
            self.top_height_m,
            self.height_above_jaws_m,
            self.centre_offset_m,
            self.roundness,
            self.valid_depth_fraction,
            f64::from(u8::from(self.jaw_clearance_m < 0.0)),
            (-self.width_margin_m).max(0.0),
            f64::from(u8::from(self.repeats_failure)),
            f64::from(u8::from(self.repeats_unheld_failure)),
        ]
    }

    /// One feature by name (the names of [`FEATURE_NAMES`] and `"at_image_border"`); `None` for
    /// an unknown name.
    pub fn value(&self, name: &str) -> Option<f64> {
        if name == "at_image_border" {
            return Some(f64::from(u8::from(self.at_image_border)));
        }
        let i = FEATURE_NAMES.iter().position(|n| *n == name)?;
        Some(self.values()[i])
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grasp_success::fit::tests::random_features;
    use rand::SeedableRng;

    fn features(jaw_clearance_m: f64, width_margin_m: f64) -> GraspFeatures {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
        GraspFeatures {
            map_quality: None,
            jaw_clearance_m,
            width_margin_m,
            ..random_features(&mut rng)
        }
    }

    #[test]
    fn the_derived_inputs_mark_a_blocked_jaw_and_a_chord_past_the_opening() {
        let clear = features(0.004, 0.01);
        assert_eq!(clear.value("jaw_blocked"), Some(0.0));
        assert_eq!(clear.value("over_opening_m"), Some(0.0));
        assert_eq!(clear.value("has_map_quality"), Some(0.0));
        let blocked = features(-0.004, -0.02);
        assert_eq!(blocked.value("jaw_blocked"), Some(1.0));
        assert_eq!(blocked.value("over_opening_m"), Some(0.02));
        // Exactly at the jaws' depth a jaw lands on nothing higher than the grasp.
        assert_eq!(features(0.0, 0.0).value("jaw_blocked"), Some(0.0));
        assert_eq!(FEATURE_NAMES.len(), blocked.values().len());
        assert_eq!(blocked.value("jaw_width"), None);
        assert_eq!(blocked.value("repeats_failure"), Some(0.0));
        let again = GraspFeatures {
            repeats_failure: true,
            ..blocked
        };
        assert_eq!(again.value("repeats_failure"), Some(1.0));
        assert_eq!(again.value("repeats_unheld_failure"), Some(0.0));
    }

    #[test]
    fn a_file_without_the_repeat_flag_reads_as_a_first_attempt() {
        let f = features(0.01, 0.02);
        let mut json = serde_json::to_value(f).unwrap();
        assert_eq!(json["repeats_failure"], serde_json::json!(false));
        json.as_object_mut().unwrap().remove("repeats_failure");
        json.as_object_mut()
            .unwrap()
            .remove("repeats_unheld_failure");
        let back: GraspFeatures = serde_json::from_value(json).unwrap();
        assert_eq!(back, f);
    }
}
