//! The RF kernel of one localized tag (paper §IV-B):
//! `m(p) = −exp(−‖p − p_tag‖² / d_s) / sqrt(π d_s)` for `‖p − p_tag‖ ≤ d_l`, else 0, with `d_s`,
//! `d_l` the shortest and longest side of the tagged item's box, in metres (distances in metres,
//! squared distances in m², as the paper writes it). The paper's `‖·‖² ≤ d_l` mask is read as the
//! sphere of radius `d_l` (its text: "masked with a sphere whose radius is equal to the longest
//! dimension").

use crate::catalog::BoxDims;
use crate::geometry::PointWorld;
use crate::grid::Grid;

/// The negative kernel of a tagged item around its tag.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RfKernel {
    /// The tag position, world frame, metres.
    pub tag: PointWorld,
    /// Shortest box side `d_s`, metres.
    pub d_s: f64,
    /// Longest box side `d_l` (the mask radius), metres.
    pub d_l: f64,
}

impl RfKernel {
    /// The kernel of an item with box `dims` whose tag is at `tag`.
    pub fn new(tag: PointWorld, dims: &BoxDims) -> Self {
        Self {
            tag,
            d_s: dims.shortest(),
            d_l: dims.longest(),
        }
    }

    /// `m(p)` at a world point (≤ 0).
    pub fn value_at(&self, p: &PointWorld) -> f64 {
        let r2 = (p - self.tag).norm_squared();
        if r2.sqrt() > self.d_l {
            0.0
        } else {
            -(-r2 / self.d_s).exp() / (std::f64::consts::PI * self.d_s).sqrt()
        }
    }

    /// Adds `scale · m` at every voxel centre of `grid` within the mask sphere.
    pub fn add_to(&self, grid: &mut Grid<f32>, scale: f64) {
        let spec = *grid.spec();
        let res = spec.resolution();
        let min = spec.min();
        let shape = spec.shape();
        let range = |a: usize| {
            let lo = ((self.tag[a] - self.d_l - min[a]) / res - 0.5)
                .floor()
                .max(0.0) as usize;
            let hi = ((self.tag[a] + self.d_l - min[a]) / res - 0.5)
                .ceil()
                .max(-1.0);
            let hi = (hi as i64 + 1).clamp(0, shape[a] as i64) as usize;
            lo.min(hi)..hi
        };
        let (rx, ry, rz) = (range(0), range(1), range(2));
        let data = grid.as_mut_slice();
        for ix in rx {
            for iy in ry.clone() {
                for iz in rz.clone() {
                    let v = crate::grid::VoxelIndex { ix, iy, iz };
                    let m = self.value_at(&spec.centre(v));
                    if m != 0.0 {
                        data[spec.flat(v)] += (scale * m) as f32;
                    }
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grid::GridSpec;
    use nalgebra::Point3;

    #[test]
    fn values_match_hand_computation() {
        // d_s = 0.05, d_l = 0.2: at the tag −1/sqrt(0.05π) = −2.5231; at 0.1 m
        // −exp(−0.01/0.05)/sqrt(0.05π) = −0.81873 · 2.5231 = −2.0658; beyond 0.2 m zero.
        let k = RfKernel::new(Point3::origin(), &BoxDims::new([0.2, 0.05, 0.1]).unwrap());
        assert!((k.value_at(&Point3::origin()) + 2.523_133).abs() < 1e-5);
        assert!((k.value_at(&Point3::new(0.1, 0.0, 0.0)) + 2.065_773).abs() < 1e-5);
        assert!(
            (k.value_at(&Point3::new(0.0, 0.2, 0.0)) + 2.523_133 * (-0.8f64).exp()).abs() < 1e-5
        );
        assert_eq!(k.value_at(&Point3::new(0.0, 0.0, 0.2001)), 0.0);
    }

    #[test]
    fn add_to_covers_exactly_the_sphere() {
        let spec = GridSpec::from_bounds([-0.5; 3], [0.5; 3], 0.05).unwrap();
        let mut g = Grid::filled(spec, 0.0f32);
        let k = RfKernel::new(
            Point3::new(0.012, -0.031, 0.2),
            &BoxDims::new([0.1, 0.04, 0.15]).unwrap(),
        );
        k.add_to(&mut g, 1.0);
        for v in spec.voxels() {
            let want = k.value_at(&spec.centre(v)) as f32;
            assert_eq!(*g.get(v), want, "{v:?}");
        }
    }
}
