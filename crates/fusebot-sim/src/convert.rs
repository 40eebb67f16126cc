//! Conversions between the physics' single-precision glam types (rapier's `glamx`) and the
//! library's double-precision nalgebra types and arrays, in one place.
//!
//! Both sides use the same world frame (z up, table top at z = 0, metres); a conversion only
//! changes the precision and the type, never the frame.

use fusebot_core::{CameraPose, PointWorld};
use rapier3d::glamx::{Pose3, Quat, Vec3};

/// A physics point or vector as `[x, y, z]` in double precision.
pub fn to_array(v: Vec3) -> [f64; 3] {
    [v.x as f64, v.y as f64, v.z as f64]
}

/// A physics point as a library world point.
pub fn to_point(v: Vec3) -> PointWorld {
    PointWorld::new(v.x as f64, v.y as f64, v.z as f64)
}

/// `[x, y, z]` in double precision as a physics vector (rounded to single precision).
pub fn to_vec3(p: [f64; 3]) -> Vec3 {
    Vec3::new(p[0] as f32, p[1] as f32, p[2] as f32)
}

/// A physics rotation as `[x, y, z, w]` in double precision.
pub fn quat_to_array(q: Quat) -> [f64; 4] {
    [q.x as f64, q.y as f64, q.z as f64, q.w as f64]
}

/// A camera pose `T_world_camera` as a physics pose (rounded to single precision and
/// renormalized).
pub fn to_pose3(pose: &CameraPose) -> Pose3 {
    let iso = pose.isometry();
    let t = iso.translation.vector;
    let q = iso.rotation.quaternion();
    Pose3::from_parts(
        to_vec3([t.x, t.y, t.z]),
        Quat::from_xyzw(q.i as f32, q.j as f32, q.k as f32, q.w as f32).normalize(),
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Isometry3, Translation3, UnitQuaternion};

    #[test]
    fn points_round_trip_at_single_precision() {
        let v = Vec3::new(0.125, -0.3, 1.0e-3);
        assert_eq!(to_vec3(to_array(v)), v);
        let p = to_point(v);
        assert_eq!([p.x, p.y, p.z], to_array(v));
    }

    #[test]
    fn a_camera_pose_moves_points_as_the_physics_pose_does() {
        let iso = Isometry3::from_parts(
            Translation3::new(0.1, -0.2, 0.6),
            UnitQuaternion::from_euler_angles(3.0, 0.2, -0.7),
        );
        let pose = CameraPose::from_isometry(iso);
        let g = to_pose3(&pose);
        let local = [0.05, -0.02, 0.4];
        let want = iso.transform_point(&nalgebra::Point3::from(local));
        let got = to_array(g.transform_point(to_vec3(local)));
        for c in 0..3 {
            assert!((got[c] - want[c]).abs() < 1e-6, "{got:?} vs {want:?}");
        }
        let q = quat_to_array(g.rotation);
        let n: f64 = q.iter().map(|x| x * x).sum();
        assert!((n - 1.0).abs() < 1e-6);
    }
}
