//! Voxel traversal of one ray segment (3D DDA, Amanatides & Woo), with OctoMap's
//! `computeRayKeys` semantics: every voxel the segment passes fully through is visited, the
//! voxel containing the end point is not, and ties between axes break toward x, then y, then z
//! exactly as OctoMap's traversal does.

use crate::grid::GridSpec;

/// How a traced segment ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SegmentEnd {
    /// The segment's end lies inside the grid, in the voxel with this flat index.
    InGrid(usize),
    /// The segment ends outside the grid (or never entered it).
    Outside,
}

/// Visits the flat index of every grid voxel that the segment `origin → end` (world frame,
/// metres) traverses before the voxel containing `end`, in order from the origin. Voxels outside
/// the grid are skipped; the traversal is clipped to the grid box first.
#[inline]
pub fn trace_segment(
    spec: &GridSpec,
    origin: [f64; 3],
    end: [f64; 3],
    visit: impl FnMut(usize),
) -> SegmentEnd {
    let g = GridUnits::new(spec);
    let o = g.units_of(origin);
    let e = g.units_of(end);
    g.trace(o, e, visit)
}

/// `floor(x)` as an integer without a libm call (baseline x86-64 has no rounding instruction);
/// saturates far outside the `i64` range, which the callers clamp anyway.
#[inline]
pub(crate) fn floor_i64(x: f64) -> i64 {
    let t = x as i64;
    if (t as f64) > x {
        t.saturating_sub(1)
    } else {
        t
    }
}

/// A grid's geometry in voxel units, precomputed for tracing many rays.
#[derive(Debug, Clone, Copy)]
pub(crate) struct GridUnits {
    min: [f64; 3],
    inv_res: f64,
    n: [f64; 3],
    shape: [usize; 3],
    strides: [i64; 3],
}

impl GridUnits {
    pub(crate) fn new(spec: &GridSpec) -> Self {
        let shape = spec.shape();
        Self {
            min: spec.min(),
            inv_res: 1.0 / spec.resolution(),
            n: shape.map(|s| s as f64),
            shape,
            strides: [(shape[1] * shape[2]) as i64, shape[2] as i64, 1],
        }
    }

    /// A world point (metres) in voxel units: voxel `i` spans `[i, i + 1)` on each axis.
    #[inline]
    pub(crate) fn units_of(&self, p: [f64; 3]) -> [f64; 3] {
        [
            (p[0] - self.min[0]) * self.inv_res,
            (p[1] - self.min[1]) * self.inv_res,
            (p[2] - self.min[2]) * self.inv_res,
        ]
    }

    /// The flat index of the voxel holding `e` (voxel units), if it is inside the grid.
    #[inline]
    pub(crate) fn flat_of(&self, e: [f64; 3]) -> Option<usize> {
        let (n, shape) = (self.n, self.shape);
        let inside = (e[0] >= 0.0) & (e[0] < n[0]) & (e[1] >= 0.0) & (e[1] < n[1]);
        // Through i64: a float-to-unsigned conversion costs a branch sequence on x86-64.
        (inside & (e[2] >= 0.0) & (e[2] < n[2])).then(|| {
            ((e[0] as i64 as usize) * shape[1] + e[1] as i64 as usize) * shape[2]
                + e[2] as i64 as usize
        })
    }

    /// The grid's shape, voxels along x, y, z.
    pub(crate) fn shape(&self) -> [usize; 3] {
        self.shape
    }

    /// Traces `o → e` given in voxel units.
    #[inline]
    pub(crate) fn trace(
        &self,
        o: [f64; 3],
        e: [f64; 3],
        mut visit: impl FnMut(usize),
    ) -> SegmentEnd {
        let n = self.n;
        let shape = self.shape;
        let end_state = match self.flat_of(e) {
            Some(i) => SegmentEnd::InGrid(i),
            None => SegmentEnd::Outside,
        };
        let d = [e[0] - o[0], e[1] - o[1], e[2] - o[2]];
        let inv = [1.0 / d[0], 1.0 / d[1], 1.0 / d[2]];
        // Clip the parameter interval [0, 1] to the grid box (slabs; a zero component gives
        // ±inf or NaN bounds, handled by the explicit check).
        let (mut t0, mut t1) = (0.0f64, 1.0f64);
        for a in 0..3 {
            if d[a] == 0.0 {
                if o[a] < 0.0 || o[a] >= n[a] {
                    return end_state;
                }
            } else {
                let (lo, hi) = if inv[a] > 0.0 {
                    (-o[a] * inv[a], (n[a] - o[a]) * inv[a])
                } else {
                    ((n[a] - o[a]) * inv[a], -o[a] * inv[a])
                };
                t0 = t0.max(lo);
                t1 = t1.min(hi);
            }
        }
        if t0 >= t1 {
            return end_state;
        }
        let mut idx = [0i64; 3];
        let mut step = [0i64; 3];
        let mut t_max = [f64::INFINITY; 3];
        let mut t_delta = [f64::INFINITY; 3];
        let mut stop = [0i64; 3];
        for a in 0..3 {
            let p = o[a] + t0 * d[a];
            let mut i = floor_i64(p);
            // On an integer boundary while moving down, the ray is already in the lower voxel.
            if d[a] < 0.0 && p == i as f64 && t0 > 0.0 {
                i -= 1;
            }
            idx[a] = i.clamp(0, shape[a] as i64 - 1);
            if d[a] > 0.0 {
                step[a] = 1;
                stop[a] = shape[a] as i64;
                t_max[a] = ((idx[a] + 1) as f64 - o[a]) * inv[a];
                t_delta[a] = inv[a];
            } else if d[a] < 0.0 {
                step[a] = -1;
                stop[a] = -1;
                t_max[a] = (idx[a] as f64 - o[a]) * inv[a];
                t_delta[a] = -inv[a];
            } else {
                stop[a] = i64::MIN;
            }
        }
        let [sx, sy, _] = self.strides;
        let mut flat = idx[0] * sx + idx[1] * sy + idx[2];
        let (mut ix, mut iy, mut iz) = (idx[0], idx[1], idx[2]);
        let (mut tx, mut ty, mut tz) = (t_max[0], t_max[1], t_max[2]);
        let (dfx, dfy, dfz) = (step[0] * sx, step[1] * sy, step[2]);
        loop {
            // OctoMap's choice of axis, including its tie-breaking toward z.
            if tx < ty && tx < tz {
                if tx > 1.0 {
                    return end_state;
                }
                visit(flat as usize);
                ix += step[0];
                if ix == stop[0] {
                    return end_state;
                }
                flat += dfx;
                tx += t_delta[0];
            } else if ty < tz && ty <= tx {
                if ty > 1.0 {
                    return end_state;
                }
                visit(flat as usize);
                iy += step[1];
                if iy == stop[1] {
                    return end_state;
                }
                flat += dfy;
                ty += t_delta[1];
            } else {
                if tz > 1.0 {
                    return end_state;
                }
                visit(flat as usize);
                iz += step[2];
                if iz == stop[2] {
                    return end_state;
                }
                flat += dfz;
                tz += t_delta[2];
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spec() -> GridSpec {
        GridSpec::from_bounds([0.0; 3], [1.0, 1.0, 1.0], 0.1).unwrap()
    }

    fn trace(o: [f64; 3], e: [f64; 3]) -> (Vec<[usize; 3]>, SegmentEnd) {
        let s = spec();
        let mut v = Vec::new();
        let end = trace_segment(&s, o, e, |i| {
            let x = s.unflat(i);
            v.push([x.ix, x.iy, x.iz]);
        });
        (v, end)
    }

    #[test]
    fn floor_i64_matches_floor() {
        for x in [-2.5, -2.0, -0.0, 0.0, 0.3, 1.0, 1.999_999, -1e-300, 7.0e12] {
            assert_eq!(floor_i64(x), x.floor() as i64, "{x}");
        }
        // Saturates, without overflowing, far outside the range.
        assert_eq!(floor_i64(f64::NEG_INFINITY), i64::MIN);
        assert_eq!(floor_i64(-1e300), i64::MIN);
        assert_eq!(floor_i64(f64::INFINITY), i64::MAX);
    }

    #[test]
    fn vertical_ray_visits_column_and_excludes_end_voxel() {
        let (v, end) = trace([0.55, 0.55, 1.5], [0.55, 0.55, 0.32]);
        let want: Vec<[usize; 3]> = (4..10).rev().map(|z| [5, 5, z]).collect();
        assert_eq!(v, want);
        assert_eq!(
            end,
            SegmentEnd::InGrid(spec().flat(crate::grid::VoxelIndex {
                ix: 5,
                iy: 5,
                iz: 3
            }))
        );
    }

    #[test]
    fn segment_that_misses_the_grid_visits_nothing() {
        let (v, end) = trace([-1.0, 0.5, 0.5], [-0.5, 2.0, 0.5]);
        assert!(v.is_empty());
        assert_eq!(end, SegmentEnd::Outside);
    }

    #[test]
    fn diagonal_ray_visits_face_connected_voxels() {
        let (v, _) = trace([0.05, 0.05, 0.05], [0.93, 0.71, 0.38]);
        assert_eq!(v[0], [0, 0, 0]);
        for w in v.windows(2) {
            let diff: usize = (0..3).map(|a| w[0][a].abs_diff(w[1][a])).sum();
            assert_eq!(diff, 1, "{:?}", w);
        }
        let last = *v.last().unwrap();
        let diff: usize = (0..3).map(|a| last[a].abs_diff([9, 7, 3][a])).sum();
        assert_eq!(diff, 1, "last visited {last:?} must touch the end voxel");
        assert!(!v.contains(&[9, 7, 3]));
    }
}
