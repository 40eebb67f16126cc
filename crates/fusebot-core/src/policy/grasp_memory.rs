//! The robot's memory of grasps that lifted nothing. A grasp that failed on a scene it barely
//! changed, planned again from the same view, comes out the same: same centre, same closing
//! axis, and mostly the same outcome (the jaws meet the same neighbour, the item is buried by
//! the same load). So while nothing has been lifted since, a mask whose planned grasp repeats a
//! remembered failure (centre within [`REPEAT_RADIUS_M`] horizontally, closing axis within
//! [`REPEAT_YAW_RAD`]) is treated as infeasible: its `g_i` is 0 and the policies' rules for
//! infeasible masks apply (remove what blocks it, or take another mask). Lifting anything
//! changes the pile, and the memory is cleared.
//!
//! The memory also feeds the grasp-success model, whether or not repeats are ruled out: a
//! grasp that repeats a failure (`repeats_failure`), and one that repeats a failure in which
//! the gripper closed on nothing (`repeats_unheld_failure`: the failures that stay, a jaw on a
//! neighbour or an item wider than the opening; a slip, held and lost, is drawn again).
//!
//! World frame, metres and radians. The memory holds only what the robot did, whether its
//! gripper came up empty and whether it had closed on something: no simulator state.

use super::PlannedGrasp;
use crate::geometry::PointWorld;
use std::f64::consts::PI;

/// Two grasp centres closer than this (horizontally, metres) are the same grasp.
pub const REPEAT_RADIUS_M: f64 = 0.02;
/// Two closing axes closer than this (radians, modulo a half turn) are the same grasp.
pub const REPEAT_YAW_RAD: f64 = 20.0 * PI / 180.0;

/// One grasp that lifted nothing.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FailedGrasp {
    /// The grasp centre, world frame, metres.
    pub position_world: PointWorld,
    /// The closing axis's angle about world +z from world +x, radians.
    pub yaw_rad: f64,
    /// Whether the gripper had closed on an item (`None`: the robot cannot tell).
    pub held: Option<bool>,
}

/// The grasps that lifted nothing since something was last lifted.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct FailedGrasps {
    attempts: Vec<FailedGrasp>,
}

impl FailedGrasps {
    /// Remembers a grasp that lifted nothing, with whether the gripper had closed on an item
    /// (`None`: the robot cannot tell).
    pub fn record(&mut self, grasp: &PlannedGrasp, held: Option<bool>) {
        self.attempts.push(FailedGrasp {
            position_world: grasp.grasp.centre_world,
            yaw_rad: grasp.grasp.yaw_rad,
            held,
        });
    }

    /// Forgets every failure (something was lifted: the pile has changed).
    pub fn clear(&mut self) {
        self.attempts.clear();
    }

    /// The failures remembered, oldest first.
    pub fn attempts(&self) -> &[FailedGrasp] {
        &self.attempts
    }

    /// Whether a grasp centred at `position_world` with closing-axis angle `yaw_rad` repeats a
    /// remembered failure.
    pub fn repeats(&self, position_world: &PointWorld, yaw_rad: f64) -> bool {
        self.attempts
            .iter()
            .any(|f| f.is_repeated_by(position_world, yaw_rad))
    }

    /// Whether a grasp centred at `position_world` with closing-axis angle `yaw_rad` repeats a
    /// remembered failure in which the gripper closed on nothing (`held` is `Some(false)`): the
    /// failures that stay (a jaw on a neighbour, an item wider than the opening), unlike a
    /// slip, which a repeat draws again.
    pub fn repeats_unheld(&self, position_world: &PointWorld, yaw_rad: f64) -> bool {
        self.attempts
            .iter()
            .any(|f| f.held == Some(false) && f.is_repeated_by(position_world, yaw_rad))
    }
}

impl FailedGrasp {
    /// Whether a grasp centred at `position_world` with closing-axis angle `yaw_rad` is this
    /// one again ([`REPEAT_RADIUS_M`], [`REPEAT_YAW_RAD`]).
    fn is_repeated_by(&self, position_world: &PointWorld, yaw_rad: f64) -> bool {
        let d = (self.position_world.x - position_world.x)
            .hypot(self.position_world.y - position_world.y);
        // The closing axis is a line: angles a half turn apart are the same axis.
        let dy = (self.yaw_rad - yaw_rad).rem_euclid(PI);
        d < REPEAT_RADIUS_M && dy.min(PI - dy) < REPEAT_YAW_RAD
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_grasp_repeats_a_failure_near_it_with_a_like_axis_until_cleared() {
        let mut m = FailedGrasps::default();
        let p = PointWorld::new(0.10, 0.20, 0.05);
        assert!(!m.repeats(&p, 0.3));
        m.attempts.push(FailedGrasp {
            position_world: p,
            yaw_rad: 0.3,
            held: None,
        });
        // 1.5 cm away and 10° off, at another height: the same grasp.
        let near = PointWorld::new(0.112, 0.209, 0.09);
        assert!(m.repeats(&near, 0.3 + 10f64.to_radians()));
        // The same axis a half turn round.
        assert!(m.repeats(&p, 0.3 + PI));
        assert!(m.repeats(&p, 0.3 - PI + 0.1));
        // 3 cm away, or the axis 45° off: another grasp.
        assert!(!m.repeats(&PointWorld::new(0.13, 0.20, 0.05), 0.3));
        assert!(!m.repeats(&p, 0.3 + 45f64.to_radians()));
        // Whether the gripper held something is not known: no unheld failure to repeat.
        assert!(!m.repeats_unheld(&p, 0.3));
        m.clear();
        assert!(!m.repeats(&p, 0.3));
        assert!(m.attempts().is_empty());
    }

    #[test]
    fn only_a_failure_that_held_nothing_counts_as_an_unheld_repeat() {
        let mut m = FailedGrasps::default();
        let (a, b) = (
            PointWorld::new(0.1, 0.0, 0.05),
            PointWorld::new(-0.1, 0.0, 0.05),
        );
        for (p, held) in [(a, Some(true)), (b, Some(false))] {
            m.attempts.push(FailedGrasp {
                position_world: p,
                yaw_rad: 0.0,
                held,
            });
        }
        assert!(m.repeats(&a, 0.0) && m.repeats(&b, 0.0));
        assert!(!m.repeats_unheld(&a, 0.0), "a slip is drawn again");
        assert!(m.repeats_unheld(&b, 0.0));
        assert!(!m.repeats_unheld(&b, 1.0), "another axis is another grasp");
    }
}
