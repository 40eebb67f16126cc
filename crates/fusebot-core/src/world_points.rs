//! The world point of every pixel of one frame, computed once: what the perception's cover
//! graph and every mask's grasp read, instead of each deprojecting the pixels it visits
//! again (a mask grasp's surface search visits each pixel near its jaws many times).

use crate::geometry::PointWorld;
use crate::observation::Observation;
use rayon::prelude::*;

/// Every pixel's world point (metres, world frame) of one frame, row-major `(v, u)`.
#[derive(Debug, Clone)]
pub struct WorldPoints {
    width: usize,
    height: usize,
    /// `[x, y, z]`; x is NaN where the pixel has no depth reading.
    points: Vec<[f64; 3]>,
}

impl WorldPoints {
    /// The points of `obs`: at every pixel exactly [`Observation::point_world`].
    pub fn of(obs: &Observation) -> Self {
        let (width, height) = (obs.depth.width(), obs.depth.height());
        let points = (0..width * height)
            .into_par_iter()
            .map(|i| {
                obs.point_world(i % width, i / width)
                    .map_or([f64::NAN; 3], |p| [p.x, p.y, p.z])
            })
            .collect();
        Self {
            width,
            height,
            points,
        }
    }

    /// The world point seen at pixel `(u, v)`; `None` outside the image or where the depth is
    /// invalid.
    pub fn at(&self, u: usize, v: usize) -> Option<PointWorld> {
        if u >= self.width || v >= self.height {
            return None;
        }
        let [x, y, z] = self.points[v * self.width + u];
        (!x.is_nan()).then(|| PointWorld::new(x, y, z))
    }

    /// The world height (z, metres) at row-major pixel index `i`, NaN without a reading.
    /// Panics outside the image.
    pub fn z(&self, i: usize) -> f64 {
        let [x, _, z] = self.points[i];
        if x.is_nan() { f64::NAN } else { z }
    }

    /// The frame's size `(width, height)`, pixels.
    pub fn size(&self) -> (usize, usize) {
        (self.width, self.height)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::example::{SceneBox, camera_above, render_boxes};
    use crate::geometry::Intrinsics;

    #[test]
    fn every_pixel_is_the_observations_own_point() {
        let mut obs = render_boxes(
            &Intrinsics::d415_default(),
            &camera_above([0.05, -0.02, 0.7]),
            &[SceneBox::on_table(
                0.0,
                0.0,
                [0.05, 0.1, 0.05],
                [200, 30, 30],
            )],
        );
        obs.depth.set(5, 7, 0.0);
        let points = WorldPoints::of(&obs);
        assert_eq!(points.size(), (640, 480));
        for v in 0..480 {
            for u in 0..640 {
                assert_eq!(points.at(u, v), obs.point_world(u, v), "({u}, {v})");
                let z = obs.point_world(u, v).map_or(f64::NAN, |p| p.z);
                let i = v * 640 + u;
                assert!(points.z(i) == z || (z.is_nan() && points.z(i).is_nan()));
            }
        }
        assert_eq!(points.at(5, 7), None);
        assert_eq!(points.at(640, 0), None);
        assert_eq!(points.at(0, 480), None);
    }
}
