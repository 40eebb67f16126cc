//! Scene dressing: what a real frame holds beyond the pile (issue 12, item 4).
//!
//! A scenario's optional `[dressing]` table adds, outside the workspace box, static geometry a
//! robot cell has (the robot's base, a wall beyond the table, a second table beside it, a bin
//! whose walls surround the workspace), tilts the scan's views up to 65° from vertical, and can
//! switch the depth sensor to the D4xx-class model of [`crate::d4xx`]. Everything is off by
//! default, and a scenario without `[dressing]` (or with an all-default one) builds, renders and
//! serializes exactly as before: none of its random streams is touched.
//!
//! Frames and units: world frame (z up, table top at z = 0), metres; tilts in degrees from
//! vertical. Dressing geometry renders as background (instance id 0, the table's colour), is a
//! static collider of the physics, is never an item, never graspable, and lies outside the
//! scenario's workspace box (`scan.workspace_min_m`/`max_m`, checked by
//! [`DressingSpec::validate_against`]).
//!
//! ```toml
//! [dressing]
//! robot_base = true        # a 0.16 m wide, 0.20 m tall cylinder beyond the workspace's (−x, −y) corner
//! wall = true              # a wall beyond the table's +y edge, 1.4 m tall (from 0.8 m below the table)
//! second_table = true      # a table 0.08 m high beside the workspace's +x side
//! bin_height_m = 0.12      # bin walls of this height around the workspace (none when absent)
//! view_tilt_deg = 40.0     # scan views tilted this far from vertical, 0 to 65
//! sensor = "d4xx"          # "basic" (the default camera model) | "d4xx" (holes, flying pixels, quantization)
//! ```

use crate::d4xx::D4xxSpec;
use crate::robot::ScanPlan;
use crate::scenario::{ScenarioSpec, SpecError};
use crate::shapes::ItemShape;
use fusebot_core::CameraPose;
use nalgebra::{Unit, UnitQuaternion, Vector3};
use rapier3d::glamx::{Pose3, Quat, Vec3};
use serde::{Deserialize, Serialize};

/// The largest view tilt from vertical, degrees (issue 12: views up to 65°).
pub const MAX_VIEW_TILT_DEG: f64 = 65.0;
/// Radius of the robot's base, metres.
pub const ROBOT_BASE_RADIUS_M: f64 = 0.08;
/// Height of the robot's base above the table, metres.
pub const ROBOT_BASE_HEIGHT_M: f64 = 0.20;
/// Gap between the workspace box and every dressing piece, metres.
pub const CLEARANCE_M: f64 = 0.02;
/// Thickness of the bin's walls, metres.
pub const BIN_WALL_M: f64 = 0.015;
/// Height of the second table's top above ours, metres.
pub const SECOND_TABLE_HEIGHT_M: f64 = 0.08;

/// Which depth sensor model renders the frames.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SensorModel {
    /// The scenario's `[camera]` model alone (Gaussian noise growing with z², dropouts at
    /// edges and at random): what every benchmark so far used.
    #[default]
    Basic,
    /// `[camera]` plus the D4xx-class effects of [`crate::d4xx`]: holes (more at edges, on
    /// dark and on oblique surfaces), flying pixels at depth discontinuities and disparity
    /// quantization.
    D4xx,
}

/// The `[dressing]` table of a scenario (see the module docs). The default is no dressing.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DressingSpec {
    /// The robot's base: a vertical cylinder of radius [`ROBOT_BASE_RADIUS_M`] and height
    /// [`ROBOT_BASE_HEIGHT_M`] standing on the table beyond the workspace's (−x, −y) corner.
    pub robot_base: bool,
    /// A wall beyond the table's +y edge (2 cm thick, from 0.8 m below the table top to 0.6 m
    /// above it, 3 m wide), seen in oblique views.
    pub wall: bool,
    /// A second table beside the workspace's +x side: a 0.5 m × 0.8 m slab whose top is
    /// [`SECOND_TABLE_HEIGHT_M`] above ours.
    pub second_table: bool,
    /// Bin walls of this height (metres, in (0, 0.5]) around the workspace, their inner faces
    /// [`CLEARANCE_M`] outside it; none when absent. Items settle inside the bin.
    pub bin_height_m: Option<f64>,
    /// Every scan view tilted this far from vertical, degrees in [0, 65]: the camera orbits
    /// outwards (away from the origin, about the horizontal axis perpendicular to its stop's
    /// direction) around a look point on the table, which moves from under the stop (0°)
    /// towards the origin (the stop's xy times cos tilt), at the scan height's distance. The
    /// scene generator still hides the target from the untilted views (`fully_occluded`), so
    /// the tilt changes the views, not the pile.
    pub view_tilt_deg: f64,
    /// The depth sensor model.
    pub sensor: SensorModel,
    /// Settings of the D4xx model (used with `sensor = "d4xx"`).
    pub d4xx: D4xxSpec,
}

/// One piece of dressing geometry: its shape (body frame) and `T_world_piece`.
#[derive(Debug, Clone, PartialEq)]
pub struct Piece {
    /// What it is, for messages and tests (`"robot_base"`, `"wall"`, `"second_table"`, `"bin"`).
    pub name: &'static str,
    /// The shape in its local frame (boxes and a cylinder along local y).
    pub shape: ItemShape,
    /// `T_world_piece`, metres.
    pub pose_world: Pose3,
}

fn bad(field: &str, value: impl std::fmt::Debug, reason: &str) -> SpecError {
    crate::scenario::bad(&format!("dressing.{field}"), value, reason)
}

impl DressingSpec {
    /// Whether this is the default, no dressing at all (the scenario is then left as before).
    pub fn is_off(&self) -> bool {
        *self == Self::default()
    }

    /// A full dressing: robot base, wall, second table, a 0.12 m bin, the D4xx sensor and
    /// views tilted `view_tilt_deg` from vertical.
    pub fn full(view_tilt_deg: f64) -> Self {
        Self {
            robot_base: true,
            wall: true,
            second_table: true,
            bin_height_m: Some(0.12),
            view_tilt_deg,
            sensor: SensorModel::D4xx,
            d4xx: D4xxSpec::default(),
        }
    }

    /// Checks the ranges; field names in errors are dotted (`dressing.view_tilt_deg`).
    pub fn validate_against(&self, spec: &ScenarioSpec) -> Result<(), SpecError> {
        if !(0.0..=MAX_VIEW_TILT_DEG).contains(&self.view_tilt_deg) {
            return Err(bad(
                "view_tilt_deg",
                self.view_tilt_deg,
                "must be 0 to 65 degrees from vertical",
            ));
        }
        if let Some(h) = self.bin_height_m
            && !(h > 0.0 && h <= 0.5)
        {
            return Err(bad("bin_height_m", h, "must be in (0, 0.5] m"));
        }
        self.d4xx.validate().map_err(|e| SpecError {
            field: format!("dressing.d4xx.{}", e.field),
            ..e
        })?;
        let (lo, hi) = (spec.scan.workspace_min_m, spec.scan.workspace_max_m);
        let half = spec.table.half_extent_m;
        if self.bin_height_m.is_some()
            && (lo[0] - CLEARANCE_M - BIN_WALL_M < -half[0]
                || hi[0] + CLEARANCE_M + BIN_WALL_M > half[0]
                || lo[1] - CLEARANCE_M - BIN_WALL_M < -half[1]
                || hi[1] + CLEARANCE_M + BIN_WALL_M > half[1])
        {
            return Err(bad(
                "bin_height_m",
                self.bin_height_m,
                "the bin around the workspace box must fit on the table (table.half_extent_m)",
            ));
        }
        Ok(())
    }

    /// The static pieces of `spec`'s dressing, world frame, all outside the workspace box.
    pub fn pieces(&self, spec: &ScenarioSpec) -> Vec<Piece> {
        let (lo, hi) = (spec.scan.workspace_min_m, spec.scan.workspace_max_m);
        let table = spec.table.half_extent_m;
        let at =
            |x: f64, y: f64, z: f64| Pose3::from_translation(crate::convert::to_vec3([x, y, z]));
        let cuboid = |hx: f64, hy: f64, hz: f64| ItemShape::Box {
            half_m: [hx, hy, hz],
        };
        let mut out = Vec::new();
        if self.robot_base {
            let r = ROBOT_BASE_RADIUS_M;
            let off = 0.06 + r;
            out.push(Piece {
                name: "robot_base",
                shape: ItemShape::Cylinder {
                    radius_m: r,
                    half_height_m: ROBOT_BASE_HEIGHT_M / 2.0,
                },
                // The cylinder's axis is local y; turned upright.
                pose_world: Pose3::from_parts(
                    Vec3::new(
                        (lo[0] - off) as f32,
                        (lo[1] - off) as f32,
                        (ROBOT_BASE_HEIGHT_M / 2.0) as f32,
                    ),
                    Quat::from_rotation_x(std::f32::consts::FRAC_PI_2),
                ),
            });
        }
        if self.wall {
            let y = table[1].max(hi[1]) + CLEARANCE_M + 0.01;
            out.push(Piece {
                name: "wall",
                shape: cuboid(1.5, 0.01, 0.7),
                pose_world: at(0.5 * (lo[0] + hi[0]), y, -0.1),
            });
        }
        if self.second_table {
            let x0 = hi[0] + CLEARANCE_M;
            let h = SECOND_TABLE_HEIGHT_M;
            out.push(Piece {
                name: "second_table",
                shape: cuboid(0.25, 0.4, 0.5 * h + 0.025),
                pose_world: at(x0 + 0.25, 0.5 * (lo[1] + hi[1]), 0.5 * h - 0.025),
            });
        }
        if let Some(h) = self.bin_height_m {
            let t = BIN_WALL_M / 2.0;
            let c = CLEARANCE_M + t;
            let (cx, cy) = (0.5 * (lo[0] + hi[0]), 0.5 * (lo[1] + hi[1]));
            let (hx, hy) = (0.5 * (hi[0] - lo[0]) + c + t, 0.5 * (hi[1] - lo[1]) + c + t);
            for (x, y, sx, sy) in [
                (lo[0] - c, cy, t, hy),
                (hi[0] + c, cy, t, hy),
                (cx, lo[1] - c, hx, t),
                (cx, hi[1] + c, hx, t),
            ] {
                out.push(Piece {
                    name: "bin",
                    shape: cuboid(sx, sy, h / 2.0),
                    pose_world: at(x, y, h / 2.0),
                });
            }
        }
        out
    }
}

/// The scan plan of `spec`: the square scan ([`ScanPlan::square`]) with every camera pose
/// tilted by the dressing's `view_tilt_deg` (unchanged at 0°, bit for bit).
pub fn scan_plan(spec: &ScenarioSpec) -> ScanPlan {
    let mut plan = ScanPlan::square(&spec.scan);
    let tilt = spec.dressing.view_tilt_deg.to_radians();
    if tilt != 0.0 {
        for pose in &mut plan.camera_poses {
            *pose = tilted(pose, tilt);
        }
    }
    plan
}

/// A looking-down pose tilted `tilt` radians from vertical: its look point on the table is the
/// point under it moved towards the origin (xy · cos tilt), and the camera sits at the pose's
/// height from it, rotated outwards about the horizontal axis perpendicular to the stop's
/// direction from the origin (+x for a stop at the origin).
fn tilted(pose: &CameraPose, tilt: f64) -> CameraPose {
    let c = pose.centre_world();
    let horizontal = Vector3::new(c.x, c.y, 0.0);
    let out = if horizontal.norm() > 1e-9 {
        horizontal.normalize()
    } else {
        Vector3::x()
    };
    let look = horizontal * tilt.cos();
    let eye = look + c.z * (out * tilt.sin() + Vector3::z() * tilt.cos());
    let axis = Unit::new_normalize(Vector3::z().cross(&out));
    let rotation = UnitQuaternion::from_axis_angle(&axis, tilt) * pose.isometry().rotation;
    CameraPose::from_parts(eye, rotation)
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Point3;

    #[test]
    fn pieces_lie_outside_the_workspace_box() {
        let spec = ScenarioSpec {
            dressing: DressingSpec::full(30.0),
            ..Default::default()
        };
        let (lo, hi) = (spec.scan.workspace_min_m, spec.scan.workspace_max_m);
        let pieces = spec.dressing.pieces(&spec);
        assert_eq!(pieces.len(), 3 + 4);
        for p in &pieces {
            let mesh = p.shape.local_mesh();
            for v in mesh.vertices_in(&p.pose_world) {
                let inside = (0..3).all(|a| {
                    let x = v.to_array()[a] as f64;
                    x > lo[a] - 1e-6 && x < hi[a] + 1e-6
                });
                assert!(
                    !inside,
                    "{} has a vertex {v:?} inside the workspace",
                    p.name
                );
            }
            // Not even the box between its vertices: every piece is separated from the
            // workspace along some axis.
            let vs = mesh.vertices_in(&p.pose_world);
            let separated = (0..3).any(|a| {
                let (mn, mx) = vs.iter().fold((f64::MAX, f64::MIN), |(mn, mx), v| {
                    let x = v.to_array()[a] as f64;
                    (mn.min(x), mx.max(x))
                });
                mx < lo[a] || mn > hi[a]
            });
            assert!(separated, "{} overlaps the workspace box", p.name);
        }
    }

    #[test]
    fn zero_tilt_keeps_the_square_scan_and_a_tilt_looks_from_the_side() {
        let spec = ScenarioSpec::default();
        assert_eq!(scan_plan(&spec), ScanPlan::square(&spec.scan));
        let tilted_spec = ScenarioSpec {
            dressing: DressingSpec {
                view_tilt_deg: 65.0,
                ..Default::default()
            },
            ..Default::default()
        };
        for (p, q) in scan_plan(&tilted_spec)
            .camera_poses
            .iter()
            .zip(&ScanPlan::square(&spec.scan).camera_poses)
        {
            // The optical axis (camera +z) is 65° from straight down.
            let axis = p.isometry().rotation * Vector3::z();
            let angle = (-axis.z).acos().to_degrees();
            assert!((angle - 65.0).abs() < 1e-6, "{angle}");
            // It passes through the look point on the table, at the scan height's distance.
            let q = q.centre_world();
            let look = Point3::new(q.x, q.y, 0.0) * 65f64.to_radians().cos();
            let eye = p.centre_world();
            assert!(((eye - look).norm() - spec.scan.height_m).abs() < 1e-9);
            let along = (look - eye).normalize();
            assert!((along - axis).norm() < 1e-9);
        }
    }

    #[test]
    fn out_of_range_dressing_names_the_field() {
        let e = ScenarioSpec::from_toml_str("[dressing]\nview_tilt_deg = 70.0\n").unwrap_err();
        assert_eq!(e.field, "dressing.view_tilt_deg");
        let e = ScenarioSpec::from_toml_str("[dressing]\nbin_height_m = -1.0\n").unwrap_err();
        assert_eq!(e.field, "dressing.bin_height_m");
        let e = ScenarioSpec::from_toml_str("[dressing]\nsensor = \"kinect\"\n").unwrap_err();
        assert!(e.reason.contains("kinect"), "{e}");
        let spec = ScenarioSpec::from_toml_str(
            "[dressing]\nrobot_base = true\nsensor = \"d4xx\"\nview_tilt_deg = 30\n",
        )
        .unwrap();
        assert!(spec.dressing.robot_base && spec.dressing.sensor == SensorModel::D4xx);
    }
}
