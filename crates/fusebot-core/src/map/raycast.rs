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
    mut visit: impl FnMut(usize),
) -> SegmentEnd {
    let min = spec.min();
    let inv_res = 1.0 / spec.resolution();
    let shape = spec.shape();
    // Grid units: one voxel = 1.
    let o = [
        (origin[0] - min[0]) * inv_res,
        (origin[1] - min[1]) * inv_res,
        (origin[2] - min[2]) * inv_res,
    ];
    let e = [
        (end[0] - min[0]) * inv_res,
        (end[1] - min[1]) * inv_res,
        (end[2] - min[2]) * inv_res,
    ];
    let n = [shape[0] as f64, shape[1] as f64, shape[2] as f64];
    let inside = |p: &[f64; 3]| (0..3).all(|a| p[a] >= 0.0 && p[a] < n[a]);
    let end_state = if inside(&e) {
        SegmentEnd::InGrid((e[0] as usize * shape[1] + e[1] as usize) * shape[2] + e[2] as usize)
    } else {
        SegmentEnd::Outside
    };
    let d = [e[0] - o[0], e[1] - o[1], e[2] - o[2]];
    // Clip the parameter interval [0, 1] to the grid box.
    let (mut t0, mut t1) = (0.0f64, 1.0f64);
    for a in 0..3 {
        if d[a] == 0.0 {
            if o[a] < 0.0 || o[a] >= n[a] {
                return end_state;
            }
        } else {
            let inv = 1.0 / d[a];
            let (mut lo, mut hi) = ((0.0 - o[a]) * inv, (n[a] - o[a]) * inv);
            if lo > hi {
                std::mem::swap(&mut lo, &mut hi);
            }
            t0 = t0.max(lo);
            t1 = t1.min(hi);
        }
    }
    if t0 >= t1 {
        return end_state;
    }
    // The voxel where the clipped segment starts.
    let mut idx = [0i64; 3];
    let mut step = [0i64; 3];
    let mut t_max = [f64::INFINITY; 3];
    let mut t_delta = [f64::INFINITY; 3];
    for a in 0..3 {
        let p = o[a] + t0 * d[a];
        let mut i = p.floor() as i64;
        // On the entry face, floor can land just outside; the voxel is the one the ray enters.
        if d[a] < 0.0 && p == p.floor() && t0 > 0.0 {
            i -= 1;
        }
        idx[a] = i.clamp(0, shape[a] as i64 - 1);
        if d[a] > 0.0 {
            step[a] = 1;
            t_max[a] = ((idx[a] + 1) as f64 - o[a]) / d[a];
            t_delta[a] = 1.0 / d[a];
        } else if d[a] < 0.0 {
            step[a] = -1;
            t_max[a] = (idx[a] as f64 - o[a]) / d[a];
            t_delta[a] = -1.0 / d[a];
        }
    }
    let strides = [(shape[1] * shape[2]) as i64, shape[2] as i64, 1i64];
    let mut flat = idx[0] * strides[0] + idx[1] * strides[1] + idx[2];
    let limits = [shape[0] as i64, shape[1] as i64, shape[2] as i64];
    loop {
        // OctoMap's choice of axis, including its tie-breaking.
        let a = if t_max[0] < t_max[1] {
            if t_max[0] < t_max[2] { 0 } else { 2 }
        } else if t_max[1] < t_max[2] {
            1
        } else {
            2
        };
        let t_exit = t_max[a];
        if t_exit > 1.0 {
            // The segment ends inside this voxel: it is the end voxel, not traversed.
            return end_state;
        }
        visit(flat as usize);
        idx[a] += step[a];
        if idx[a] < 0 || idx[a] >= limits[a] {
            return end_state;
        }
        flat += step[a] * strides[a];
        t_max[a] += t_delta[a];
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
