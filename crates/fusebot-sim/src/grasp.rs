//! Top-down parallel-jaw grasps (a Robotiq 2F-85) decided by the simulator's geometry.
//!
//! A grasp is the planner's [`TopDownGrasp`]: the gripper descends vertically at its centre's
//! (x, y) with its jaws `opening_m` apart along the closing axis `(cos yaw, sin yaw, 0)` of the
//! world frame, and closes `depth_m` below the top of the item (at most half its height). The
//! grasp lifts the item first hit by the vertical ray at (x, y) when:
//! 1. the part of the item the closing pads meet (within the pads' band across the closing
//!    axis, above the grasp height) spans at most the opening and lies between the jaws;
//! 2. neither jaw, descending beside the item, hits another item more than the jaws' tolerance
//!    above the grasp height;
//! 3. the items resting on it weigh at most the gripper's `max_load_ratio` times the item;
//! 4. it does not slip. The slip probability ([`slip_probability`]) grows with what a robot
//!    could see of the grasp: the lever arm of the item's centre of mass about the line through
//!    the pads (an off-centre grip lets the item swing out), how little of the item the pads
//!    hold (a thin item or rim), and the load on the item.
//!
//! The gripper's dimensions and its slip and load limits are the simulator's
//! [`GripperSpec`] ([`Simulator::with_gripper`]; default a Robotiq 2F-85). The planner's own
//! quality estimate plays no part.

use crate::error::SimError;
use crate::physics::STATIC_USER_DATA;
use crate::sim::Simulator;
use fusebot_core::gripper::GripperSpec;
use fusebot_core::{Epc, TopDownGrasp};
use nalgebra::Point3;
use rand::Rng;
use rapier3d::glamx::Vec3;

/// What the jaws hold when a grasp would lift an item (slip aside): ground truth, for the
/// simulator's physics and [`Simulator::would_hold`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Hold {
    /// The object index the grasp takes.
    pub index: usize,
    /// The mass resting on the item over its own.
    pub load_ratio: f64,
    /// Horizontal distance from the item's centre of mass to the closing line, metres.
    pub lever_m: f64,
    /// How far down the item the pads hold it, metres (at most the gripper's grasp depth).
    pub contact_m: f64,
}

/// The probability that `gripper`, holding an item as `hold` describes, lets it slip while
/// lifting ([`fusebot_core::gripper::SlipSpec::probability`]).
pub(crate) fn slip_probability(gripper: &GripperSpec, hold: &Hold) -> f64 {
    gripper.slip.probability(
        hold.lever_m,
        hold.contact_m,
        gripper.grasp_depth_m,
        hold.load_ratio,
    )
}
/// A failed grasp shifts the item its jaws met by up to this, metres.
pub const DISTURB_SHIFT_M: f64 = 0.015;
/// … and turns it by up to this about the vertical, radians.
pub const DISTURB_YAW_RAD: f64 = 0.3;
/// Height of the wrist above the table while approaching a grasp, metres.
pub const APPROACH_HEIGHT_M: f64 = 0.35;

/// What a grasp brought up (the search loop's own type).
pub use fusebot_core::search::Lifted;

/// Why a grasp lifted nothing.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub enum GraspFailure {
    /// Only the table (or nothing) under the gripper.
    NothingThere,
    /// The item is wider along the closing axis than the opening, metres.
    TooWide {
        /// The item's extent along the closing axis, metres.
        width_m: f64,
    },
    /// The item sticks out past a jaw: the jaw lands on it.
    OffCentre,
    /// A jaw hit another item on its way down.
    JawBlocked,
    /// Too much rests on the item: the ratio of the mass on it to its own.
    Buried {
        /// Mass resting on it over its own mass.
        load_ratio: f64,
    },
    /// The item slipped out of the jaws.
    Slipped,
}

impl GraspFailure {
    /// The failure's short name, without its measurement: `nothing_there`, `too_wide`,
    /// `off_centre`, `jaw_blocked`, `buried` or `slipped`. The step logs' `grasp_failure`
    /// begins with it ([`crate::episode::failure_name`] adds the width or load ratio), and
    /// `fusebot perception-eval` counts its outcomes by it.
    pub fn name(&self) -> &'static str {
        match self {
            Self::NothingThere => "nothing_there",
            Self::TooWide { .. } => "too_wide",
            Self::OffCentre => "off_centre",
            Self::JawBlocked => "jaw_blocked",
            Self::Buried { .. } => "buried",
            Self::Slipped => "slipped",
        }
    }

    /// Whether a gripper that failed this way had closed on an item, as its object detection
    /// tells: it held the item and lost it on the way up when it slipped or a load held the
    /// item down; it closed on nothing when nothing was there, a jaw landed on the item or on
    /// a neighbour, or the item was wider than the opening.
    pub fn held(&self) -> bool {
        matches!(self, Self::Slipped | Self::Buried { .. })
    }
}

/// The result of [`Simulator::execute`].
#[derive(Debug, Clone, PartialEq)]
pub struct GraspOutcome {
    /// What came up.
    pub lifted: Lifted,
    /// Why nothing came up (`None` on success).
    pub failure: Option<GraspFailure>,
    /// Robot time the attempt took (travel, descent, close, lift), seconds.
    pub duration_s: f64,
    /// The EPC the wrist antenna reads from the lifted item when it carries a tag (a sensor
    /// reading, as a robot would get from its reader, not ground truth).
    pub lifted_tag: Option<Epc>,
}

/// The extent `[lo, hi]` along the closing axis `s` of the part of a convex item inside the
/// pads' band `|t| ≤ half_band` and above `z_min` (points as `[s, t, z]`, metres): the item's
/// vertices inside, plus where its edges cross the band's and the height's planes. Falls back
/// to all vertices when the section is empty.
fn jaw_section(pts: &[[f64; 3]], tris: &[[u32; 3]], half_band: f64, z_min: f64) -> (f64, f64) {
    let inside = |p: &[f64; 3]| p[1].abs() <= half_band + 1e-9 && p[2] >= z_min - 1e-9;
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    let mut take = |p: [f64; 3]| {
        if inside(&p) {
            lo = lo.min(p[0]);
            hi = hi.max(p[0]);
        }
    };
    for p in pts {
        take(*p);
    }
    for t in tris {
        for (a, b) in [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])] {
            let (a, b) = (pts[a as usize], pts[b as usize]);
            // Crossings of the planes t = ±half_band and z = z_min.
            for (axis, level) in [(1, half_band), (1, -half_band), (2, z_min)] {
                let (da, db) = (a[axis] - level, b[axis] - level);
                if da * db < 0.0 {
                    let f = da / (da - db);
                    take([0, 1, 2].map(|k| a[k] + f * (b[k] - a[k])));
                }
            }
        }
    }
    if lo > hi {
        for p in pts {
            lo = lo.min(p[0]);
            hi = hi.max(p[0]);
        }
    }
    (lo, hi)
}

impl Simulator {
    /// Executes a top-down grasp. A lifted item is removed and the pile re-settles; the clock
    /// advances by the travel to the grasp point and the grasp duration.
    pub fn execute(&mut self, grasp: &TopDownGrasp) -> Result<GraspOutcome, SimError> {
        if !(grasp.opening_m > 0.0 && grasp.opening_m <= self.gripper.max_opening_m) {
            return Err(SimError::InvalidGrasp {
                field: "opening_m",
                value: grasp.opening_m,
                reason: "must be in (0, gripper.max_opening_m] (0.085 m for a Robotiq 2F-85)",
            });
        }
        if !(grasp.depth_m > 0.0 && grasp.depth_m <= self.gripper.grasp_depth_m) {
            return Err(SimError::InvalidGrasp {
                field: "depth_m",
                value: grasp.depth_m,
                reason: "must be in (0, gripper.grasp_depth_m] (the pads' depth, 0.03 m by default)",
            });
        }
        if !grasp.yaw_rad.is_finite() {
            return Err(SimError::InvalidGrasp {
                field: "yaw_rad",
                value: grasp.yaw_rad,
                reason: "must be finite",
            });
        }
        let p = grasp.centre_world;
        if !(p.x.is_finite() && p.y.is_finite()) {
            return Err(SimError::InvalidGrasp {
                field: "centre_world",
                value: if p.x.is_finite() { p.y } else { p.x },
                reason: "x and y must be finite",
            });
        }
        let start = self.elapsed_s();
        self.clock.move_to(Point3::new(p.x, p.y, APPROACH_HEIGHT_M));
        self.clock.wait(self.spec.timing.grasp_s);
        let (lifted, failure, lifted_tag) = self.decide(grasp)?;
        Ok(GraspOutcome {
            lifted,
            failure,
            duration_s: self.elapsed_s() - start,
            lifted_tag,
        })
    }

    /// The object index hit first by a vertical ray at (x, y), and the hit height (metres).
    pub(crate) fn first_below(&self, x: f64, y: f64) -> Option<(u128, f64)> {
        const TOP: f32 = 3.0;
        self.physics
            .cast_ray(
                Vec3::new(x as f32, y as f32, TOP),
                Vec3::new(0.0, 0.0, -1.0),
                TOP + 1.0,
            )
            .map(|(u, toi)| (u, (TOP - toi) as f64))
    }

    /// A failed grasp whose jaws met an item disturbs it: the closing jaws or the slipping item
    /// shift it by up to [`DISTURB_SHIFT_M`] and turn it by up to [`DISTURB_YAW_RAD`], and the
    /// pile re-settles. (Without this a failed grasp would leave the scene exactly as it was.)
    fn disturb(&mut self, index: usize) -> Result<(), SimError> {
        let r = DISTURB_SHIFT_M * self.grasp_rng.random::<f64>().sqrt();
        let a = std::f64::consts::TAU * self.grasp_rng.random::<f64>();
        let yaw = DISTURB_YAW_RAD * (2.0 * self.grasp_rng.random::<f64>() - 1.0);
        let body = self.objects[index].body;
        self.physics.nudge(
            body,
            Vec3::new((r * a.cos()) as f32, (r * a.sin()) as f32, 0.005),
            yaw as f32,
        );
        self.settle_present("re-settling after a failed grasp")?;
        Ok(())
    }

    #[allow(clippy::type_complexity)]
    fn decide(
        &mut self,
        grasp: &TopDownGrasp,
    ) -> Result<(Lifted, Option<GraspFailure>, Option<Epc>), SimError> {
        let outcome = self.attempt(grasp)?;
        if let (Lifted::Nothing, Some(f), _) = &outcome
            && !matches!(f, GraspFailure::NothingThere)
            && let Some((hit, _)) = self.first_below(grasp.centre_world.x, grasp.centre_world.y)
            && hit != STATIC_USER_DATA
        {
            self.disturb(hit as usize)?;
        }
        Ok(outcome)
    }

    /// The id of the item `grasp` would hold by the simulator's geometry alone (slip aside), or
    /// why it would lift nothing: [`Simulator::execute`]'s checks without executing anything.
    /// Ground truth: the oracle plans with it; a policy must not see it.
    pub fn would_hold(&self, grasp: &TopDownGrasp) -> Result<u16, GraspFailure> {
        self.check(grasp).map(|hold| self.objects[hold.index].id)
    }

    /// What a grasp would meet, by the simulator's geometry alone: what it would hold, or why it
    /// cannot lift anything (slip aside). Changes nothing.
    pub(crate) fn check(&self, grasp: &TopDownGrasp) -> Result<Hold, GraspFailure> {
        let (cx, cy) = (grasp.centre_world.x, grasp.centre_world.y);
        let Some((hit, _)) = self.first_below(cx, cy) else {
            return Err(GraspFailure::NothingThere);
        };
        if hit == STATIC_USER_DATA {
            return Err(GraspFailure::NothingThere);
        }
        let index = hit as usize;
        let obj = &self.objects[index];
        let pose = self.physics.pose(obj.body);
        let (dx, dy) = (grasp.yaw_rad.cos(), grasp.yaw_rad.sin());
        // Item vertices in grasp coordinates: s along the closing axis, t across it (both from
        // the grasp centre), z up.
        let pts: Vec<[f64; 3]> = obj
            .mesh
            .vertices
            .iter()
            .map(|v| {
                let w = pose.transform_point(Vec3::from_array(*v));
                let (x, y) = (w.x as f64 - cx, w.y as f64 - cy);
                [x * dx + y * dy, -x * dy + y * dx, w.z as f64]
            })
            .collect();
        let zmax = pts.iter().map(|p| p[2]).fold(f64::NEG_INFINITY, f64::max);
        let zmin = pts.iter().map(|p| p[2]).fold(f64::INFINITY, f64::min);
        let g = &self.gripper;
        // The jaws close this far down the item.
        let grasp_z = zmax - grasp.depth_m.min(0.5 * (zmax - zmin));
        // What the closing jaws meet: the item within the pads' band |t| ≤ pad_width / 2 and
        // above the grasp height.
        let (lo, hi) = jaw_section(&pts, &obj.mesh.triangles, 0.5 * g.pad_width_m, grasp_z);
        let width = hi - lo;
        let half = grasp.opening_m / 2.0;
        if width > grasp.opening_m {
            return Err(GraspFailure::TooWide { width_m: width });
        }
        if lo < -half || hi > half {
            return Err(GraspFailure::OffCentre);
        }
        // The jaws descend beside the item down to the grasp height.
        for side in [-1.0, 1.0] {
            let off = side * (half + 0.5 * g.finger_thickness_m);
            if let Some((other, z)) = self.first_below(cx + off * dx, cy + off * dy)
                && other != hit
                && other != STATIC_USER_DATA
                && z > grasp_z + g.jaw_tolerance_m
            {
                return Err(GraspFailure::JawBlocked);
            }
        }
        // Load: the mass of items in contact that rest on this one: their centre above this
        // item's centre and over its footprint (an item leaning on its side does not pin it).
        let own_mass = self.physics.mass(obj.body) as f64;
        let centre_z = pose.translation.z;
        let world = obj.mesh.vertices_in(&pose);
        let (lo, hi) = world.iter().fold(
            (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY)),
            |(lo, hi), p| (lo.min(*p), hi.max(*p)),
        );
        let load: f64 = self
            .physics
            .touching(obj.collider)
            .into_iter()
            .filter(|u| *u != STATIC_USER_DATA)
            .map(|u| &self.objects[u as usize])
            .filter(|o| {
                let c = self.physics.pose(o.body).translation;
                o.present
                    && c.z > centre_z + 0.005
                    && (lo.x..=hi.x).contains(&c.x)
                    && (lo.y..=hi.y).contains(&c.y)
            })
            .map(|o| self.physics.mass(o.body) as f64)
            .sum();
        let load_ratio = load / own_mass.max(1e-9);
        if load_ratio > g.max_load_ratio {
            return Err(GraspFailure::Buried { load_ratio });
        }
        let com = self.physics.center_of_mass(obj.body);
        let (x, y) = (com.x as f64 - cx, com.y as f64 - cy);
        Ok(Hold {
            index,
            load_ratio,
            lever_m: (-x * dy + y * dx).abs(),
            contact_m: zmax - grasp_z,
        })
    }

    #[allow(clippy::type_complexity)]
    fn attempt(
        &mut self,
        grasp: &TopDownGrasp,
    ) -> Result<(Lifted, Option<GraspFailure>, Option<Epc>), SimError> {
        let hold = match self.check(grasp) {
            Ok(hold) => hold,
            Err(f) => return Ok((Lifted::Nothing, Some(f), None)),
        };
        let index = hold.index;
        let p_slip = slip_probability(&self.gripper, &hold);
        // The physics' slip first, then the `extra_slip` fault from its own stream.
        if self.grasp_rng.random::<f64>() < p_slip || self.faults.slips() {
            return Ok((Lifted::Nothing, Some(GraspFailure::Slipped), None));
        }
        let lifted = if index == self.target {
            Lifted::Target
        } else {
            Lifted::Distractor
        };
        // A tag the `tag_dropout` fault silenced is not read from the lifted item either.
        let tag = self.objects[index]
            .tag
            .as_ref()
            .map(|(e, _, _)| e.clone())
            .filter(|e| self.faults.reads_tag(e));
        self.remove_and_settle(index)?;
        Ok((lifted, None, tag))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use fusebot_core::gripper::SlipSpec;

    #[test]
    fn slip_grows_with_the_lever_arm_a_shallow_hold_and_the_load() {
        let g = GripperSpec::default();
        let s = &g.slip;
        let centred = Hold {
            index: 0,
            load_ratio: 0.0,
            lever_m: 0.0,
            contact_m: g.grasp_depth_m,
        };
        assert_eq!(slip_probability(&g, &centred), s.base);
        let off = Hold {
            lever_m: 0.03,
            ..centred
        };
        assert!((slip_probability(&g, &off) - (s.base + 0.03 * s.per_lever_m)).abs() < 1e-12);
        let thin = Hold {
            contact_m: 0.5 * g.grasp_depth_m,
            ..centred
        };
        assert!((slip_probability(&g, &thin) - (s.base + 0.5 * s.shallow)).abs() < 1e-12);
        let loaded = Hold {
            load_ratio: 1.0,
            ..centred
        };
        assert!(slip_probability(&g, &loaded) > slip_probability(&g, &centred));
        let hopeless = Hold {
            lever_m: 1.0,
            load_ratio: 1.5,
            contact_m: 0.0,
            ..centred
        };
        assert_eq!(slip_probability(&g, &hopeless), s.max);
        // A scenario's own slip model is the one used.
        let sure = GripperSpec {
            slip: SlipSpec::never(),
            ..GripperSpec::default()
        };
        assert_eq!(slip_probability(&sure, &hopeless), 0.0);
    }
}
