//! Analytic depth rendering of axis-aligned boxes standing on the table, for tests, benchmarks
//! and examples that need a frame with known objects and no simulator.

use crate::geometry::{CameraPose, Intrinsics};
use crate::image::{DepthImage, RgbImage};
use crate::observation::Observation;
use nalgebra::{Point3, Vector3};

/// An axis-aligned box in the world frame, metres; `min[2] ≥ 0` (on or above the table).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WorldBox {
    /// The lowest corner, world frame, metres.
    pub min: [f64; 3],
    /// The highest corner, world frame, metres.
    pub max: [f64; 3],
    /// The box's colour in the rendered RGB image.
    pub color: [u8; 3],
}

impl WorldBox {
    /// A box resting on the table: centre `(x, y)` and sides `size` (x, y, z), metres.
    pub fn on_table(x: f64, y: f64, size: [f64; 3], color: [u8; 3]) -> Self {
        Self {
            min: [x - size[0] / 2.0, y - size[1] / 2.0, 0.0],
            max: [x + size[0] / 2.0, y + size[1] / 2.0, size[2]],
            color,
        }
    }

    /// The ray parameter at which `origin + t · dir` enters the box, if it does for t > 0.
    fn entry(&self, origin: &Point3<f64>, dir: &Vector3<f64>) -> Option<f64> {
        let (mut t0, mut t1) = (0.0f64, f64::INFINITY);
        for a in 0..3 {
            if dir[a].abs() < 1e-15 {
                if origin[a] < self.min[a] || origin[a] > self.max[a] {
                    return None;
                }
                continue;
            }
            let (ta, tb) = (
                (self.min[a] - origin[a]) / dir[a],
                (self.max[a] - origin[a]) / dir[a],
            );
            t0 = t0.max(ta.min(tb));
            t1 = t1.min(ta.max(tb));
        }
        (t0 <= t1 && t0 > 0.0).then_some(t0)
    }
}

/// Renders depth (metres along the optical axis) and colour of `boxes` on a grey table at
/// z = 0 seen by a camera with `intrinsics` at `pose`. Pixels whose ray misses everything
/// (looks above the horizon) get no reading.
pub fn render_boxes(intrinsics: &Intrinsics, pose: &CameraPose, boxes: &[WorldBox]) -> Observation {
    let (w, h) = (intrinsics.width, intrinsics.height);
    let mut depth = DepthImage::empty(w, h);
    let mut color = RgbImage::black(w, h);
    let origin = pose.centre_world();
    let rotation = pose.isometry().rotation;
    for v in 0..h {
        for u in 0..w {
            // Camera-frame ray with unit z: the ray parameter is the depth itself.
            let dir = rotation * intrinsics.deproject(u as f64, v as f64, 1.0).coords;
            let mut best: Option<(f64, [u8; 3])> = None;
            if dir.z < 0.0 {
                best = Some((-origin.z / dir.z, [128, 128, 128]));
            }
            for b in boxes {
                if let Some(t) = b.entry(&origin, &dir)
                    && best.is_none_or(|(bt, _)| t < bt)
                {
                    best = Some((t, b.color));
                }
            }
            if let Some((t, c)) = best {
                depth.set(u, v, t as f32);
                color.set(u, v, c);
            }
        }
    }
    Observation {
        depth,
        color: Some(color),
        intrinsics: intrinsics.clone(),
        pose: *pose,
    }
}

/// A camera at `centre_world` (metres) looking straight down, as
/// [`CameraPose::looking_down`], for callers without nalgebra.
pub fn camera_above(centre_world: [f64; 3]) -> CameraPose {
    CameraPose::looking_down(Vector3::from(centre_world))
}
