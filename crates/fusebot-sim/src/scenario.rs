//! The scenario spec: every knob of the paper's evaluation (§VII-A), as TOML.
//!
//! All lengths are metres, angles radians, times seconds, in the world frame (z up, the table
//! top at z = 0). Every field has a default, so an empty file is the default scenario:
//!
//! ```toml
//! seed = 0                 # overridden by `fusebot render --seed`
//! piles = 2                # 1 to 3
//! distractors = 20         # 10 to 45
//! tagged = 3               # tagged distractors, 0 to 10
//! nearest_tag = "any"      # "any" | "touching" | "same_pile" | "other_piles"
//! fully_occluded = true    # re-draw until no scan view shows 50 target pixels
//! burial = "paper"         # "paper": 1–4 items laid over the target | "deep": two thirds of its pile
//! max_attempts = 1000      # scene draws before giving up
//!
//! [target]
//! shape = "box"            # "box" | "flat_box" | "cylinder" | "capsule" | "ball" | "convex" | "random"
//! dims_m = [0.10, 0.06, 0.05]  # optional: bounding-box sides; random within 3–20 cm otherwise
//! tagged = false
//!
//! [faults]                 # injected faults, all 0 by default (see `fault.rs`)
//! tag_dropout = 0.0
//!
//! [dressing]               # robot base, wall, second table, bin, oblique views, D4xx sensor;
//! view_tilt_deg = 0.0      # all off by default (see `dressing.rs`)
//! ```
//!
//! ```
//! let spec = fusebot_sim::ScenarioSpec::from_toml_str("piles = 2\ndistractors = 25\n").unwrap();
//! assert_eq!((spec.piles, spec.distractors, spec.tagged), (2, 25, 3));
//! assert_eq!(fusebot_sim::ScenarioSpec::default().piles, 2);
//! assert!(fusebot_sim::ScenarioSpec::from_toml_str("piles = 7\n").is_err());
//! ```

use crate::dressing::DressingSpec;
use crate::fault::FaultSpec;
use serde::{Deserialize, Serialize};
use std::path::PathBuf;

/// The smallest item side the generator draws, metres.
pub const MIN_ITEM_SIDE_M: f64 = 0.03;
/// The largest item side the generator draws, metres.
pub const MAX_ITEM_SIDE_M: f64 = 0.20;

/// A scenario: how many piles and items, which are tagged, what the target is.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ScenarioSpec {
    /// Seed of every random choice of the episode (scene, sensor noise, grasp slip).
    pub seed: u64,
    /// Number of piles, 1 to 3.
    pub piles: usize,
    /// Number of distractor items (everything but the target), 10 to 45 (the paper: 10–40, and 42 in Fig. 6a).
    pub distractors: usize,
    /// Number of tagged distractors, 0 to 10 (the target's own tag is set in `target`).
    pub tagged: usize,
    /// Where the tagged distractor nearest to the target must be.
    pub nearest_tag: NearestTag,
    /// Re-draw scenes until the target is hidden from every scan view: none shows
    /// [`SEEN_TARGET_PX`] of its pixels.
    pub fully_occluded: bool,
    /// How the target is hidden when `fully_occluded` (see [`Burial`]).
    pub burial: Burial,
    /// How many scenes to draw before [`crate::SimError::NoValidScene`].
    pub max_attempts: usize,
    /// The target item.
    pub target: TargetShapeSpec,
    /// The table, the pile spots and the optional tray.
    pub table: TableSpec,
    /// The square scan of the wrist camera and antenna.
    pub scan: ScanSpec,
    /// Sensor noise.
    pub camera: CameraSpec,
    /// Physics settings.
    pub physics: PhysicsSpec,
    /// Optional folder of the user's own convex meshes (STL or OBJ).
    pub meshes: MeshSpec,
    /// The robot's motion-time model.
    pub timing: TimingSpec,
    /// Faults injected beyond the sensors' and the gripper's own noise (none by default).
    pub faults: FaultSpec,
    /// Scene dressing outside the workspace, oblique views and the D4xx sensor model (none by
    /// default; left out of the TOML when off, so undressed scenarios serialize as before).
    #[serde(skip_serializing_if = "DressingSpec::is_off")]
    pub dressing: DressingSpec,
}

impl Default for ScenarioSpec {
    fn default() -> Self {
        Self {
            seed: 0,
            piles: 2,
            distractors: 20,
            tagged: 3,
            nearest_tag: NearestTag::Any,
            fully_occluded: true,
            burial: Burial::Paper,
            max_attempts: 1000,
            target: TargetShapeSpec::default(),
            table: TableSpec::default(),
            scan: ScanSpec::default(),
            camera: CameraSpec::default(),
            physics: PhysicsSpec::default(),
            meshes: MeshSpec::default(),
            timing: TimingSpec::default(),
            faults: FaultSpec::default(),
            dressing: DressingSpec::default(),
        }
    }
}

/// The fewest pixels of the target, in one image of the square scan, for the target to count as
/// seen there: the robot's detector's default (`[perception.target_color] min_area_px`), so a
/// scene is hidden from the scan exactly when that detector cannot call the target in sight.
pub const SEEN_TARGET_PX: usize = fusebot_core::vision::detect::DEFAULT_MIN_AREA_PX;

/// How the scene generator hides the target (with `fully_occluded`).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Burial {
    /// As the paper's experiments are set up by hand: 1 to [`MAX_PAPER_COVERS`] items laid over
    /// the target, one at a time, until nothing of it shows from above, then the rest of its
    /// pile around it (not on it); a scene whose pile still lets a scan view see the target is
    /// re-drawn.
    #[default]
    Paper,
    /// The generator before 2026-12-16: flat cover strips across the target and two thirds of
    /// its pile dropped over its footprint (scenes much deeper than the paper's).
    Deep,
}

impl Burial {
    /// The name used in scenario files and results (`"paper"`, `"deep"`).
    pub fn name(self) -> &'static str {
        match self {
            Self::Paper => "paper",
            Self::Deep => "deep",
        }
    }
}

/// The most items [`Burial::Paper`] lays over the target before it re-draws the scene.
pub const MAX_PAPER_COVERS: usize = 4;

/// The category of the tagged item nearest to the target (paper Fig. 6c).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum NearestTag {
    /// No constraint.
    Any,
    /// At least one tagged distractor touches the target.
    Touching,
    /// Tagged distractors in the target's pile, none touching it.
    SamePile,
    /// Tagged distractors only in other piles (needs `piles ≥ 2`).
    OtherPiles,
}

/// The primitive shapes items are drawn from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ShapeKind {
    /// A box (cereal box, book).
    Box,
    /// A flat box (tissue pack, gloves): one side 2–4 cm.
    FlatBox,
    /// A cylinder (bottle, can).
    Cylinder,
    /// A capsule.
    Capsule,
    /// A ball (skein of yarn), with damping so it comes to rest.
    Ball,
    /// A random convex hull.
    Convex,
    /// Drawn uniformly from the kinds above.
    Random,
}

/// The target's shape and size.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TargetShapeSpec {
    /// The shape kind.
    pub shape: ShapeKind,
    /// Bounding-box sides in metres (a box's sides; a cylinder's `[d, d, h]`; a ball's `[d, d, d]`;
    /// a capsule's `[d, d, length]`); random within 3–20 cm when absent.
    pub dims_m: Option<[f64; 3]>,
    /// Whether the target carries its own tag.
    pub tagged: bool,
}

impl Default for TargetShapeSpec {
    fn default() -> Self {
        Self {
            shape: ShapeKind::Box,
            dims_m: None,
            tagged: false,
        }
    }
}

/// The table and the pile spots.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TableSpec {
    /// Half extents of the table top in x and y around the world origin, metres.
    pub half_extent_m: [f64; 2],
    /// Radius of the disc around a pile's centre where its items are dropped, metres.
    pub pile_radius_m: f64,
    /// Pile centres are at least this far apart, metres.
    pub pile_spacing_m: f64,
    /// Pile centres lie within this half extent of the origin, metres.
    pub pile_area_half_m: f64,
    /// Walls around the table top (a tray) of this height, metres; none when absent.
    pub tray_height_m: Option<f64>,
}

impl Default for TableSpec {
    fn default() -> Self {
        Self {
            half_extent_m: [0.75, 0.75],
            pile_radius_m: 0.07,
            pile_spacing_m: 0.30,
            pile_area_half_m: 0.22,
            tray_height_m: None,
        }
    }
}

/// The square scan: the camera looks down from `height_m` and visits `stops_per_side` stops on
/// each side of a square of side `side_m` centred on the origin.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ScanSpec {
    /// Camera height above the table, metres.
    pub height_m: f64,
    /// Side of the square, metres.
    pub side_m: f64,
    /// Stops per side (the corners are shared), ≥ 1.
    pub stops_per_side: usize,
    /// The antenna's offset from the camera centre in the world frame, metres.
    pub antenna_offset_m: [f64; 3],
    /// Workspace (voxel grid) min corner written to scan.toml, metres.
    pub workspace_min_m: [f64; 3],
    /// Workspace max corner, metres.
    pub workspace_max_m: [f64; 3],
}

impl Default for ScanSpec {
    fn default() -> Self {
        Self {
            height_m: 0.75,
            side_m: 0.50,
            stops_per_side: 2,
            antenna_offset_m: [0.0, 0.05, 0.0],
            workspace_min_m: [-0.45, -0.45, 0.0],
            workspace_max_m: [0.45, 0.45, 0.25],
        }
    }
}

/// Depth and colour noise of the D415-like camera.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CameraSpec {
    /// Depth noise σ = `depth_noise_per_m2 · z²` (metres, z in metres).
    pub depth_noise_per_m2: f64,
    /// A pixel whose 4-neighbour depths differ by more than this is an edge, metres.
    pub edge_threshold_m: f64,
    /// Probability that an edge pixel reads nothing.
    pub edge_dropout: f64,
    /// Probability that any other pixel reads nothing.
    pub random_dropout: f64,
    /// Readings beyond this are dropped, metres.
    pub max_range_m: f64,
    /// σ of the additive colour noise, 8-bit levels.
    pub color_noise: f64,
}

impl Default for CameraSpec {
    fn default() -> Self {
        Self {
            // RealSense D4xx RMS error ≈ subpixel · z² / (f · baseline) = 0.08 / (615 · 0.055).
            depth_noise_per_m2: 0.0024,
            edge_threshold_m: 0.02,
            edge_dropout: 0.5,
            random_dropout: 0.002,
            max_range_m: 2.0,
            color_noise: 2.0,
        }
    }
}

/// Physics settings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PhysicsSpec {
    /// Time step, seconds.
    pub dt_s: f64,
    /// Steps between two drops into the same pile.
    pub steps_between_drops: usize,
    /// Step cap of one settling; a pile still moving after it is an error.
    pub max_settle_steps: usize,
    /// Friction coefficient of every contact.
    pub friction: f64,
    /// Item density, kg/m³.
    pub density: f64,
}

impl Default for PhysicsSpec {
    fn default() -> Self {
        Self {
            dt_s: 1.0 / 60.0,
            steps_between_drops: 8,
            max_settle_steps: 4000,
            friction: 0.8,
            density: 400.0,
        }
    }
}

/// The user's own convex meshes.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MeshSpec {
    /// A folder of `.stl` / `.obj` files (metres or millimetres; scaled into 3–20 cm).
    pub dir: Option<PathBuf>,
    /// Fraction of distractors drawn from the folder, in `[0, 1]`.
    pub fraction: f64,
}

/// The robot's motion-time model (paper Table II).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TimingSpec {
    /// Cartesian speed of the wrist between poses, m/s.
    pub arm_speed_m_s: f64,
    /// Time to descend, close, lift and drop one grasp, seconds.
    pub grasp_s: f64,
    /// Dwell at each scan stop (image capture, RFID inventory), seconds.
    pub scan_stop_s: f64,
}

impl Default for TimingSpec {
    fn default() -> Self {
        Self {
            arm_speed_m_s: 0.25,
            grasp_s: 6.0,
            scan_stop_s: 0.5,
        }
    }
}

/// A scenario that cannot be built: the field at fault, its value and why.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("scenario field `{field}` = {value}: {reason}")]
pub struct SpecError {
    /// The dotted field name.
    pub field: String,
    /// The offending value as text.
    pub value: String,
    /// What is wrong.
    pub reason: String,
}

/// A [`SpecError`] for `field` (dotted) holding `value`.
pub(crate) fn bad(field: &str, value: impl std::fmt::Debug, reason: &str) -> SpecError {
    SpecError {
        field: field.to_owned(),
        value: format!("{value:?}"),
        reason: reason.to_owned(),
    }
}

impl ScenarioSpec {
    /// Parses and validates a TOML scenario.
    pub fn from_toml_str(text: &str) -> Result<Self, SpecError> {
        let spec: Self = toml::from_str(text).map_err(|e| SpecError {
            field: "<toml>".into(),
            value: String::new(),
            reason: e.to_string(),
        })?;
        spec.validate()?;
        Ok(spec)
    }

    /// The scenario as TOML text (round-trips through [`ScenarioSpec::from_toml_str`]).
    pub fn to_toml_string(&self) -> String {
        toml::to_string(self).expect("a scenario always serializes")
    }

    /// Checks every knob's range (paper §VII-A).
    pub fn validate(&self) -> Result<(), SpecError> {
        if !(1..=3).contains(&self.piles) {
            return Err(bad("piles", self.piles, "must be 1 to 3"));
        }
        if !(10..=45).contains(&self.distractors) {
            return Err(bad(
                "distractors",
                self.distractors,
                "must be 10 to 45 (the paper: 10 to 40, and 42 in Fig. 6a)",
            ));
        }
        if self.tagged > 10 || self.tagged > self.distractors {
            return Err(bad(
                "tagged",
                self.tagged,
                "must be 0 to 10 and at most `distractors`",
            ));
        }
        if self.nearest_tag != NearestTag::Any && self.tagged == 0 {
            return Err(bad(
                "nearest_tag",
                self.nearest_tag,
                "needs at least one tagged distractor",
            ));
        }
        if self.nearest_tag == NearestTag::OtherPiles && self.piles < 2 {
            return Err(bad("nearest_tag", self.nearest_tag, "needs piles ≥ 2"));
        }
        if self.max_attempts == 0 {
            return Err(bad("max_attempts", self.max_attempts, "must be ≥ 1"));
        }
        if let Err(e) = self.faults.validate() {
            return Err(SpecError {
                field: format!("faults.{}", e.field),
                value: e.value,
                reason: e.reason,
            });
        }
        if let Some(d) = self.target.dims_m {
            if d.iter().any(|s| !s.is_finite() || *s < 0.01 || *s > 0.25) {
                return Err(bad("target.dims_m", d, "every side must be 1–25 cm"));
            }
            if self.target.shape == ShapeKind::Random {
                return Err(bad(
                    "target.dims_m",
                    d,
                    "needs a concrete `target.shape`, not \"random\"",
                ));
            }
        }
        let t = &self.table;
        if t.half_extent_m.iter().any(|h| !(*h > 0.1)) {
            return Err(bad(
                "table.half_extent_m",
                t.half_extent_m,
                "must be > 0.1 m",
            ));
        }
        if !(t.pile_radius_m > 0.0) || !(t.pile_spacing_m > 0.0) || !(t.pile_area_half_m > 0.0) {
            return Err(bad(
                "table.pile_radius_m",
                t.pile_radius_m,
                "pile radius, spacing and area must be positive",
            ));
        }
        if let Some(h) = t.tray_height_m
            && !(h > 0.0)
        {
            return Err(bad("table.tray_height_m", h, "must be positive"));
        }
        let s = &self.scan;
        if !(s.height_m > 0.1) || !(s.side_m >= 0.0) || s.stops_per_side == 0 {
            return Err(bad(
                "scan.height_m",
                s.height_m,
                "height must exceed 0.1 m, side be ≥ 0 and stops_per_side ≥ 1",
            ));
        }
        if (0..3).any(|i| !(s.workspace_min_m[i] < s.workspace_max_m[i])) {
            return Err(bad(
                "scan.workspace_min_m",
                s.workspace_min_m,
                "must be below workspace_max_m on every axis",
            ));
        }
        let c = &self.camera;
        if !(c.depth_noise_per_m2 >= 0.0)
            || !(0.0..=1.0).contains(&c.edge_dropout)
            || !(0.0..=1.0).contains(&c.random_dropout)
            || !(c.max_range_m > 0.0)
            || !(c.color_noise >= 0.0)
        {
            return Err(bad(
                "camera",
                c,
                "noise ≥ 0, dropouts in [0, 1], max range > 0",
            ));
        }
        let p = &self.physics;
        if !(p.dt_s > 0.0 && p.dt_s <= 0.05) || p.max_settle_steps == 0 {
            return Err(bad(
                "physics.dt_s",
                p.dt_s,
                "must be in (0, 0.05] s with max_settle_steps ≥ 1",
            ));
        }
        if !(p.friction >= 0.0) || !(p.density > 0.0) {
            return Err(bad(
                "physics.density",
                p.density,
                "density > 0, friction ≥ 0",
            ));
        }
        if !(0.0..=1.0).contains(&self.meshes.fraction) {
            return Err(bad(
                "meshes.fraction",
                self.meshes.fraction,
                "must be in [0, 1]",
            ));
        }
        self.dressing.validate_against(self)?;
        let tm = &self.timing;
        if !(tm.arm_speed_m_s > 0.0) || !(tm.grasp_s >= 0.0) || !(tm.scan_stop_s >= 0.0) {
            return Err(bad(
                "timing.arm_speed_m_s",
                tm.arm_speed_m_s,
                "speed > 0, durations ≥ 0",
            ));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_round_trips_through_toml() {
        let spec = ScenarioSpec {
            piles: 3,
            nearest_tag: NearestTag::OtherPiles,
            ..Default::default()
        };
        let back = ScenarioSpec::from_toml_str(&spec.to_toml_string()).unwrap();
        assert_eq!(back, spec);
    }

    #[test]
    fn errors_name_the_field() {
        let e = ScenarioSpec::from_toml_str("distractors = 3\n").unwrap_err();
        assert_eq!(e.field, "distractors");
        let e =
            ScenarioSpec::from_toml_str("piles = 1\nnearest_tag = \"other_piles\"\n").unwrap_err();
        assert_eq!(e.field, "nearest_tag");
        let e = ScenarioSpec::from_toml_str("pilez = 2\n").unwrap_err();
        assert!(e.reason.contains("pilez"), "{e}");
    }
}
