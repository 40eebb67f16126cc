//! The robot's parallel-jaw gripper: one description of its jaws, shared by perception (the
//! analytic grasp maps), the policies' mask grasps, and the simulator's grasp execution, which
//! also reads its slip and load limits.
//!
//! The gripper approaches straight down with its jaws open to `max_opening_m`, descends until
//! the pads reach `grasp_depth_m` below the item's top (or half the item's height, when that is
//! less), and closes. A jaw descending beside the item may come to rest on something up to
//! `jaw_tolerance_m` above that height (the fingers' compliance), so the surface beside an item
//! must lie [`GripperSpec::jaw_clearance_m`] below its top for a jaw to reach. Lengths in
//! metres. The defaults are a Robotiq 2F-85.
//!
//! ```
//! use fusebot_core::gripper::GripperSpec;
//! let g = GripperSpec::default();
//! assert_eq!(g.max_opening_m, 0.085);
//! assert!((g.jaw_clearance_m() - 0.025).abs() < 1e-12);
//! ```

use serde::{Deserialize, Serialize};

/// The widest jaw opening of the default gripper (Robotiq 2F-85), metres.
pub const ROBOTIQ_2F85_MAX_OPENING_M: f64 = 0.085;

/// A top-down parallel-jaw gripper (`[gripper]` of a run configuration). Lengths in metres.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct GripperSpec {
    /// The widest jaw opening, metres. Every grasp opens fully before it closes. Default 0.085.
    pub max_opening_m: f64,
    /// Width of a jaw's pad across the closing axis, metres. Default 0.022.
    pub pad_width_m: f64,
    /// Thickness of a jaw along the closing axis, metres. Default 0.012.
    pub finger_thickness_m: f64,
    /// How far below an item's top the pads close, metres (at most half the item's height).
    /// Default 0.03.
    pub grasp_depth_m: f64,
    /// How far above the closing height a descending jaw may meet another surface and still
    /// close, metres (less than `grasp_depth_m`). Default 0.005.
    pub jaw_tolerance_m: f64,
    /// A grasp fails when the mass resting on the item exceeds this multiple of its own (the
    /// simulator's physics). Default 1.5.
    pub max_load_ratio: f64,
    /// `[gripper.slip]`: how likely a held item slips while lifting (the simulator's physics).
    pub slip: SlipSpec,
}

impl Default for GripperSpec {
    fn default() -> Self {
        Self {
            max_opening_m: ROBOTIQ_2F85_MAX_OPENING_M,
            pad_width_m: 0.022,
            finger_thickness_m: 0.012,
            grasp_depth_m: 0.03,
            jaw_tolerance_m: 0.005,
            max_load_ratio: 1.5,
            slip: SlipSpec::default(),
        }
    }
}

impl GripperSpec {
    /// How far below an item's top the surface beside it must lie for a jaw to descend there,
    /// metres: `grasp_depth_m − jaw_tolerance_m`.
    pub fn jaw_clearance_m(&self) -> f64 {
        self.grasp_depth_m - self.jaw_tolerance_m
    }

    /// Half the pad width, metres: how far across the closing axis a jaw reaches.
    pub fn pad_half_width_m(&self) -> f64 {
        0.5 * self.pad_width_m
    }

    /// Distance from the grasp centre to a fully open jaw's centre line, metres:
    /// `max_opening_m / 2 + finger_thickness_m / 2`.
    pub fn open_jaw_offset_m(&self) -> f64 {
        0.5 * (self.max_opening_m + self.finger_thickness_m)
    }

    /// The first field out of range, with its dotted key (under `[gripper]`), its value and
    /// the rule it breaks.
    pub fn check(&self) -> Result<(), GripperFieldError> {
        let bad = |field: &'static str, value: f64, rule: &'static str| {
            Err(GripperFieldError { field, value, rule })
        };
        for (field, value) in [
            ("max_opening_m", self.max_opening_m),
            ("pad_width_m", self.pad_width_m),
            ("finger_thickness_m", self.finger_thickness_m),
            ("grasp_depth_m", self.grasp_depth_m),
            ("max_load_ratio", self.max_load_ratio),
        ] {
            if !(value.is_finite() && value > 0.0) {
                return bad(field, value, "must be a positive number");
            }
        }
        if self.max_opening_m > 0.5 {
            return bad("max_opening_m", self.max_opening_m, "must be at most 0.5 m");
        }
        if !(self.jaw_tolerance_m >= 0.0 && self.jaw_tolerance_m < self.grasp_depth_m) {
            return bad(
                "jaw_tolerance_m",
                self.jaw_tolerance_m,
                "must be at least 0 and less than grasp_depth_m",
            );
        }
        self.slip.check()
    }
}

/// The slip model of the simulator's grasps (`[gripper.slip]`). The probability that a held
/// item slips is `base + per_lever_m · lever + shallow · (1 − contact / grasp_depth) +
/// per_load · load`, at most `max`, where `lever` is the horizontal distance (metres) from the
/// item's centre of mass to the line through the pads' centres, `contact` how far down the item
/// the pads hold it, and `load` the mass resting on it over its own. The defaults were
/// calibrated with the oracle alone on calibration seeds 1000–1059 (docs/results.md, "Scenes
/// and grasp physics"): its grasps then lift in 80–90 % of attempts.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SlipSpec {
    /// Slip probability of a centred grasp holding the full grasp depth of an unloaded item.
    /// Default 0.03.
    pub base: f64,
    /// Added probability per metre of lever arm. Default 4.0.
    pub per_lever_m: f64,
    /// Added probability when the pads hold none of the grasp depth, falling linearly to 0
    /// when they hold all of it. Default 0.15.
    pub shallow: f64,
    /// Added probability per unit of load ratio. Default 0.15.
    pub per_load: f64,
    /// The probability never exceeds this, in [0, 1]. Default 0.9.
    pub max: f64,
}

impl Default for SlipSpec {
    fn default() -> Self {
        Self {
            base: 0.03,
            per_lever_m: 4.0,
            shallow: 0.15,
            per_load: 0.15,
            max: 0.9,
        }
    }
}

impl SlipSpec {
    /// A slip model under which nothing ever slips (every probability 0): for scenarios that
    /// isolate the other failure modes.
    pub fn never() -> Self {
        Self {
            base: 0.0,
            per_lever_m: 0.0,
            shallow: 0.0,
            per_load: 0.0,
            max: 0.0,
        }
    }

    /// The slip probability of a hold with lever arm `lever_m` (metres), pads holding
    /// `contact_m` of `grasp_depth_m` (metres) and load ratio `load_ratio`.
    pub fn probability(
        &self,
        lever_m: f64,
        contact_m: f64,
        grasp_depth_m: f64,
        load_ratio: f64,
    ) -> f64 {
        let shallow = (1.0 - contact_m / grasp_depth_m).clamp(0.0, 1.0);
        (self.base
            + self.per_lever_m * lever_m
            + self.shallow * shallow
            + self.per_load * load_ratio)
            .min(self.max)
    }

    fn check(&self) -> Result<(), GripperFieldError> {
        for (field, value) in [
            ("slip.base", self.base),
            ("slip.per_lever_m", self.per_lever_m),
            ("slip.shallow", self.shallow),
            ("slip.per_load", self.per_load),
        ] {
            if !(value.is_finite() && value >= 0.0) {
                return Err(GripperFieldError {
                    field,
                    value,
                    rule: "must be a number at least 0",
                });
            }
        }
        if !(0.0..=1.0).contains(&self.max) {
            return Err(GripperFieldError {
                field: "slip.max",
                value: self.max,
                rule: "must be in [0, 1]",
            });
        }
        Ok(())
    }
}

/// A gripper field out of range.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("gripper.{field} = {value}: {rule}")]
pub struct GripperFieldError {
    /// The key under `[gripper]` (e.g. `slip.max`).
    pub field: &'static str,
    /// Its value.
    pub value: f64,
    /// What it must be.
    pub rule: &'static str,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_default_is_a_robotiq_2f85_and_is_valid() {
        let g = GripperSpec::default();
        assert_eq!(g.check(), Ok(()));
        assert_eq!(g.max_opening_m, ROBOTIQ_2F85_MAX_OPENING_M);
        assert!((g.open_jaw_offset_m() - 0.0485).abs() < 1e-12);
        assert!((g.pad_half_width_m() - 0.011).abs() < 1e-12);
    }

    #[test]
    fn fields_out_of_range_are_named() {
        let mut g = GripperSpec {
            jaw_tolerance_m: 0.04,
            ..GripperSpec::default()
        };
        assert_eq!(g.check().unwrap_err().field, "jaw_tolerance_m");
        g.jaw_tolerance_m = 0.0;
        g.slip.max = 1.5;
        let e = g.check().unwrap_err();
        assert_eq!(e.to_string(), "gripper.slip.max = 1.5: must be in [0, 1]");
        g.slip.max = 0.9;
        g.max_opening_m = f64::NAN;
        assert_eq!(g.check().unwrap_err().field, "max_opening_m");
    }

    #[test]
    fn slip_grows_with_lever_shallowness_and_load_up_to_its_cap() {
        let s = SlipSpec::default();
        let p0 = s.probability(0.0, 0.03, 0.03, 0.0);
        assert!((p0 - s.base).abs() < 1e-15);
        assert!(s.probability(0.02, 0.03, 0.03, 0.0) > p0);
        assert!(s.probability(0.0, 0.01, 0.03, 0.0) > p0);
        assert!(s.probability(0.0, 0.03, 0.03, 1.0) > p0);
        assert_eq!(s.probability(1.0, 0.0, 0.03, 2.0), s.max);
    }
}
