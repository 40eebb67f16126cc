//! Frames, poses and the pinhole camera.
//!
//! Conventions (DESIGN.md §3): metres and radians throughout. The world frame is right-handed
//! with z up and the table top at z = 0. The camera frame is OpenCV's: x right, y down, z
//! forward along the optical axis. A [`CameraPose`] is `T_world_camera`, the transform that
//! maps a point expressed in the camera frame to the world frame.

use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};

/// A point in the world frame, in metres.
pub type PointWorld = Point3<f64>;

/// The camera's pose in the world: `T_world_camera` (camera frame → world frame).
///
/// `pose.camera_to_world(p_camera)` gives a world-frame point; the translation is the camera
/// centre in world coordinates (metres).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CameraPose {
    t_world_camera: Isometry3<f64>,
}

impl CameraPose {
    /// Builds a pose from `T_world_camera`.
    pub fn from_isometry(t_world_camera: Isometry3<f64>) -> Self {
        Self { t_world_camera }
    }

    /// Builds a pose from the camera centre in the world frame (metres) and the rotation from
    /// camera to world axes.
    pub fn from_parts(
        centre_world: Vector3<f64>,
        rotation_world_camera: UnitQuaternion<f64>,
    ) -> Self {
        Self::from_isometry(Isometry3::from_parts(
            Translation3::from(centre_world),
            rotation_world_camera,
        ))
    }

    /// A camera at `centre_world` looking straight down (optical axis = −z of the world), with
    /// the image's x axis along world +x and the image's y axis along world −y.
    pub fn looking_down(centre_world: Vector3<f64>) -> Self {
        // Camera axes in world coordinates: x_c = +x_w, y_c = −y_w, z_c = −z_w (a rotation of π
        // about the world x axis).
        let rotation = UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI);
        Self::from_parts(centre_world, rotation)
    }

    /// `T_world_camera` as an isometry.
    pub fn isometry(&self) -> &Isometry3<f64> {
        &self.t_world_camera
    }

    /// The camera centre in the world frame (metres).
    pub fn centre_world(&self) -> PointWorld {
        Point3::from(self.t_world_camera.translation.vector)
    }

    /// Maps a camera-frame point (metres) to the world frame.
    pub fn camera_to_world(&self, point_camera: &Point3<f64>) -> PointWorld {
        self.t_world_camera * point_camera
    }

    /// Maps a world-frame point (metres) to the camera frame.
    pub fn world_to_camera(&self, point_world: &PointWorld) -> Point3<f64> {
        self.t_world_camera.inverse_transform_point(point_world)
    }
}

/// A pixel position: column `u`, row `v` (image coordinates, the pixel (u, v) has its centre at
/// the integer coordinates, as in RealSense's `rs2_deproject_pixel_to_point`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct Pixel {
    /// Column, 0 at the left.
    pub u: usize,
    /// Row, 0 at the top.
    pub v: usize,
}

/// Pinhole intrinsics in RealSense's `rs2_intrinsics` naming. Focal lengths and principal point
/// are in pixels. Lens distortion coefficients are kept but not applied (RealSense D4xx depth
/// streams report zero distortion).
#[derive(Debug, Clone, PartialEq)]
pub struct Intrinsics {
    /// Image width in pixels.
    pub width: usize,
    /// Image height in pixels.
    pub height: usize,
    /// Focal length along x, pixels.
    pub fx: f64,
    /// Focal length along y, pixels.
    pub fy: f64,
    /// Principal point column, pixels.
    pub ppx: f64,
    /// Principal point row, pixels.
    pub ppy: f64,
    /// Distortion model name as the file gave it (`"none"` when absent).
    pub model: String,
    /// Distortion coefficients as the file gave them (five zeros when absent).
    pub coeffs: [f64; 5],
}

impl Intrinsics {
    /// A distortion-free pinhole camera.
    pub fn pinhole(width: usize, height: usize, fx: f64, fy: f64, ppx: f64, ppy: f64) -> Self {
        Self {
            width,
            height,
            fx,
            fy,
            ppx,
            ppy,
            model: "none".to_owned(),
            coeffs: [0.0; 5],
        }
    }

    /// The D415-like default of the simulator: 640×480, fx = fy = 615, centred.
    pub fn d415_default() -> Self {
        Self::pinhole(640, 480, 615.0, 615.0, 319.5, 239.5)
    }

    /// The intrinsic matrix `K = [fx 0 ppx; 0 fy ppy; 0 0 1]`, row-major, pixels (as
    /// ROS's `CameraInfo.k` and Foxglove's `CameraCalibration.K`).
    pub fn camera_matrix(&self) -> [f64; 9] {
        [
            self.fx, 0.0, self.ppx, 0.0, self.fy, self.ppy, 0.0, 0.0, 1.0,
        ]
    }

    /// The projection matrix `P = [K | 0]` of a single camera, row-major 3 × 4, pixels.
    pub fn projection_matrix(&self) -> [f64; 12] {
        let k = self.camera_matrix();
        [
            k[0], k[1], k[2], 0.0, k[3], k[4], k[5], 0.0, k[6], k[7], k[8], 0.0,
        ]
    }

    /// The camera-frame point at `depth` metres (along the optical axis) behind pixel (u, v).
    pub fn deproject(&self, u: f64, v: f64, depth: f64) -> Point3<f64> {
        Point3::new(
            (u - self.ppx) / self.fx * depth,
            (v - self.ppy) / self.fy * depth,
            depth,
        )
    }

    /// The image coordinates (u, v) of a camera-frame point, or `None` behind the camera.
    pub fn project(&self, point_camera: &Point3<f64>) -> Option<(f64, f64)> {
        if point_camera.z <= 0.0 {
            return None;
        }
        Some((
            self.fx * point_camera.x / point_camera.z + self.ppx,
            self.fy * point_camera.y / point_camera.z + self.ppy,
        ))
    }

    /// The pixel containing image coordinates (u, v), if inside the image.
    pub fn pixel_at(&self, u: f64, v: f64) -> Option<Pixel> {
        let (ur, vr) = (u.round(), v.round());
        if ur < 0.0 || vr < 0.0 || ur >= self.width as f64 || vr >= self.height as f64 {
            return None;
        }
        Some(Pixel {
            u: ur as usize,
            v: vr as usize,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn looking_down_maps_optical_axis_to_minus_z() {
        let pose = CameraPose::looking_down(Vector3::new(0.1, 0.2, 0.8));
        let p = pose.camera_to_world(&Point3::new(0.0, 0.0, 0.5));
        assert!((p - Point3::new(0.1, 0.2, 0.3)).norm() < 1e-12);
        // Image x is world +x, image y is world −y.
        let px = pose.camera_to_world(&Point3::new(1.0, 0.0, 0.0));
        assert!((px - Point3::new(1.1, 0.2, 0.8)).norm() < 1e-12);
        let py = pose.camera_to_world(&Point3::new(0.0, 1.0, 0.0));
        assert!((py - Point3::new(0.1, -0.8, 0.8)).norm() < 1e-12);
    }

    #[test]
    fn deproject_then_project_round_trips() {
        let k = Intrinsics::d415_default();
        let p = k.deproject(100.0, 400.0, 0.7);
        let (u, v) = k.project(&p).unwrap();
        assert!((u - 100.0).abs() < 1e-9 && (v - 400.0).abs() < 1e-9);
    }
}
