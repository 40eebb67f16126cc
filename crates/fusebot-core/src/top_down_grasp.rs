//! The one grasp every stage shares: a top-down parallel-jaw grasp in the world frame.
//!
//! Perception plans it (from a mask's shape, or from a grasp map's pixel lifted once with the
//! frame's depth and pose), the policies choose it, a [`crate::search::Robot`] executes it and
//! `decision.json` reports it. Pixel grasps ([`crate::vision::grasp::Grasp`]) exist only inside
//! `vision`, where the maps are.
//!
//! The gripper approaches straight down (world −z) over `centre_world`, its jaws open to
//! `opening_m` along the horizontal closing axis `(cos yaw, sin yaw, 0)`, and closes `depth_m`
//! below the top of the item under it. A parallel-jaw grasp's axis is a line, not a direction:
//! yaw is kept in (−π/2, π/2].
//!
//! ```
//! use fusebot_core::{PointWorld, TopDownGrasp};
//! let g = TopDownGrasp::new(PointWorld::new(0.1, 0.0, 0.05), 3.0, 0.085, 0.03);
//! assert!(g.yaw_rad > -std::f64::consts::FRAC_PI_2 && g.yaw_rad <= std::f64::consts::FRAC_PI_2);
//! assert_eq!(g.closing_axis_world().z, 0.0);
//! assert_eq!(TopDownGrasp::approach_world().z, -1.0);
//! ```

use crate::geometry::PointWorld;
use nalgebra::Vector3;
use std::f64::consts::{FRAC_PI_2, PI};

/// A top-down parallel-jaw grasp, world frame (metres, radians).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TopDownGrasp {
    /// The grasp centre, world frame, metres: x and y steer the descent; z is the surface the
    /// grasp was planned on (the depth point under the centre).
    pub centre_world: PointWorld,
    /// The closing axis's angle about world +z from world +x, radians, in (−π/2, π/2].
    pub yaw_rad: f64,
    /// Jaw opening before closing, metres.
    pub opening_m: f64,
    /// How far below the item's top the pads close, metres (a robot closes at most half the
    /// item's height down).
    pub depth_m: f64,
}

impl TopDownGrasp {
    /// A grasp at `centre_world` with its closing axis at `yaw_rad` (any angle: it is brought
    /// into (−π/2, π/2]; a non-finite angle is kept, for the executor to refuse).
    pub fn new(centre_world: PointWorld, yaw_rad: f64, opening_m: f64, depth_m: f64) -> Self {
        Self {
            centre_world,
            yaw_rad: line_angle(yaw_rad),
            opening_m,
            depth_m,
        }
    }

    /// A grasp whose closing axis is the horizontal part of `axis` (world frame); `None` when
    /// `axis` is vertical or not finite.
    pub fn along(
        centre_world: PointWorld,
        axis: &Vector3<f64>,
        opening_m: f64,
        depth_m: f64,
    ) -> Option<Self> {
        let flat = axis.x.hypot(axis.y);
        (flat.is_finite() && flat > 0.0)
            .then(|| Self::new(centre_world, axis.y.atan2(axis.x), opening_m, depth_m))
    }

    /// The jaws' closing axis, a horizontal unit vector in the world frame.
    pub fn closing_axis_world(&self) -> Vector3<f64> {
        let (s, c) = self.yaw_rad.sin_cos();
        Vector3::new(c, s, 0.0)
    }

    /// The approach direction, world frame: straight down.
    pub fn approach_world() -> Vector3<f64> {
        -Vector3::z()
    }
}

/// `a` brought into (−π/2, π/2] by whole turns of π (a line's angle); non-finite stays.
fn line_angle(a: f64) -> f64 {
    if !a.is_finite() {
        return a;
    }
    let r = a.rem_euclid(PI); // [0, π)
    if r > FRAC_PI_2 { r - PI } else { r }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn yaw_is_a_line_angle_and_the_axis_is_horizontal() {
        let c = PointWorld::new(0.0, 0.0, 0.0);
        for (yaw, want) in [
            (0.0, 0.0),
            (FRAC_PI_2, FRAC_PI_2),
            (-FRAC_PI_2, FRAC_PI_2),
            (PI, 0.0),
            (0.75 * PI, -0.25 * PI),
            (-0.75 * PI, 0.25 * PI),
            (2.5 * PI, FRAC_PI_2),
        ] {
            let g = TopDownGrasp::new(c, yaw, 0.08, 0.03);
            assert!((g.yaw_rad - want).abs() < 1e-12, "{yaw} -> {}", g.yaw_rad);
            let a = g.closing_axis_world();
            assert_eq!(a.z, 0.0);
            assert!((a.norm() - 1.0).abs() < 1e-12);
            // The same line as the yaw asked for.
            assert!((a.x * yaw.sin() - a.y * yaw.cos()).abs() < 1e-12);
        }
        assert!(TopDownGrasp::new(c, f64::NAN, 0.08, 0.03).yaw_rad.is_nan());
    }

    #[test]
    fn along_takes_the_horizontal_part_of_an_axis() {
        let c = PointWorld::new(0.1, 0.2, 0.05);
        let g = TopDownGrasp::along(c, &Vector3::new(1.0, 1.0, 5.0), 0.085, 0.03).unwrap();
        assert!((g.yaw_rad - 0.25 * PI).abs() < 1e-12);
        assert_eq!((g.centre_world, g.opening_m, g.depth_m), (c, 0.085, 0.03));
        assert!(TopDownGrasp::along(c, &Vector3::z(), 0.085, 0.03).is_none());
        assert!(TopDownGrasp::along(c, &Vector3::new(f64::NAN, 0.0, 0.0), 0.085, 0.03).is_none());
    }
}
