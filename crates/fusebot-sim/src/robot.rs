//! The robot: the square scan trajectory (paper §IV-A) and the motion-time model (Table II).
//!
//! All positions are world frame (z up, table at z = 0), metres; times are seconds.

use crate::scenario::{ScanSpec, TimingSpec};
use fusebot_core::{CameraPose, PointWorld};
use nalgebra::{Point3, Vector3};

/// Spacing of the antenna positions along the scan path at which the reader inventories, metres.
pub const ANTENNA_SPACING_M: f64 = 0.02;

/// One square scan: the camera stops and the antenna's path.
#[derive(Debug, Clone, PartialEq)]
pub struct ScanPlan {
    /// Camera poses `T_world_camera` at the stops, looking straight down, in visiting order.
    pub camera_poses: Vec<CameraPose>,
    /// Antenna phase-centre positions along the closed square, world frame, metres.
    pub antenna_path: Vec<PointWorld>,
    /// Length of the closed square path, metres.
    pub path_length_m: f64,
}

impl ScanPlan {
    /// The square of `spec.side_m` centred on the world origin at `spec.height_m` above the
    /// table, visited counter-clockwise from the (−x, −y) corner, with `stops_per_side` camera
    /// stops per side (starting at each corner) and the antenna offset from the camera centre by
    /// `antenna_offset_m`.
    pub fn square(spec: &ScanSpec) -> Self {
        let h = spec.side_m / 2.0;
        let corners = [
            Point3::new(-h, -h, spec.height_m),
            Point3::new(h, -h, spec.height_m),
            Point3::new(h, h, spec.height_m),
            Point3::new(-h, h, spec.height_m),
        ];
        let n = spec.stops_per_side;
        let mut camera_poses = Vec::new();
        let mut antenna_path = Vec::new();
        let offset = Vector3::from(spec.antenna_offset_m);
        let side = spec.side_m;
        let samples = ((side / ANTENNA_SPACING_M).ceil() as usize).max(1);
        for c in 0..4 {
            let (a, b) = (corners[c], corners[(c + 1) % 4]);
            let stops = if side > 0.0 { n } else { usize::from(c == 0) };
            for s in 0..stops {
                let p = a + (b - a) * (s as f64 / n as f64);
                camera_poses.push(CameraPose::looking_down(p.coords));
            }
            for s in 0..samples {
                let p = a + (b - a) * (s as f64 / samples as f64);
                antenna_path.push(p + offset);
            }
        }
        Self {
            camera_poses,
            antenna_path,
            path_length_m: 4.0 * side,
        }
    }
}

/// The arm's clock: where the wrist is and how much time has passed.
#[derive(Debug, Clone, PartialEq)]
pub struct MotionClock {
    timing: TimingSpec,
    wrist_world: PointWorld,
    elapsed_s: f64,
}

impl MotionClock {
    /// Starts at `home` (world frame, metres) at time 0.
    pub fn new(timing: TimingSpec, home: PointWorld) -> Self {
        Self {
            timing,
            wrist_world: home,
            elapsed_s: 0.0,
        }
    }

    /// Moves the wrist in a straight line to `p`; returns the seconds it took.
    pub fn move_to(&mut self, p: PointWorld) -> f64 {
        let dt = (p - self.wrist_world).norm() / self.timing.arm_speed_m_s;
        self.wrist_world = p;
        self.elapsed_s += dt;
        dt
    }

    /// Waits `dt` seconds in place.
    pub fn wait(&mut self, dt: f64) {
        self.elapsed_s += dt;
    }

    /// Seconds since the episode started.
    pub fn elapsed_s(&self) -> f64 {
        self.elapsed_s
    }

    /// The timing model.
    pub fn timing(&self) -> &TimingSpec {
        &self.timing
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn square_scan_has_stops_on_the_square_and_a_closed_path() {
        let spec = ScanSpec {
            side_m: 0.4,
            stops_per_side: 2,
            height_m: 0.6,
            ..Default::default()
        };
        let plan = ScanPlan::square(&spec);
        assert_eq!(plan.camera_poses.len(), 8);
        for p in &plan.camera_poses {
            let c = p.centre_world();
            assert!((c.z - 0.6).abs() < 1e-12);
            assert!((c.x.abs() - 0.2).abs() < 1e-12 || (c.y.abs() - 0.2).abs() < 1e-12);
        }
        assert_eq!(plan.antenna_path.len(), 80);
        assert!((plan.path_length_m - 1.6).abs() < 1e-12);
    }

    #[test]
    fn clock_counts_travel_at_arm_speed() {
        let mut c = MotionClock::new(TimingSpec::default(), Point3::new(0.0, 0.0, 0.5));
        let dt = c.move_to(Point3::new(0.5, 0.0, 0.5));
        assert!((dt - 2.0).abs() < 1e-12 && (c.elapsed_s() - 2.0).abs() < 1e-12);
    }
}
