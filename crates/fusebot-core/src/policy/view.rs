//! Where the wrist camera looks before each decision (paper §V, "a few additional points"):
//! when the workspace is larger than the camera's view, the occupancy distribution is clustered
//! and the camera moves over the cluster with the highest mean probability.
//!
//! Clusters are 8-connected groups of voxel columns whose probability mass (the sum of `P` over
//! the column) is at least [`CLUSTER_FRACTION`] of the largest column's. A cluster's mean is its
//! mass over its column count; the camera goes above its mass-weighted centroid, looking
//! straight down.

use crate::geometry::{CameraPose, Intrinsics};
use crate::grid::GridSpec;
use crate::occupancy::Distribution;
use nalgebra::Vector3;

/// Columns with at least this fraction of the largest column's mass belong to a cluster.
pub const CLUSTER_FRACTION: f64 = 0.25;

/// A cluster of the distribution's top-down projection (world frame, metres).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Region {
    /// Mass-weighted centroid, world x and y, metres.
    pub centre_xy: [f64; 2],
    /// Probability mass of the cluster.
    pub mass: f64,
    /// Mean mass per column.
    pub mean: f64,
    /// Columns in the cluster.
    pub columns: usize,
}

/// The cluster with the highest mean probability; `None` for an all-zero distribution.
pub fn most_likely_region(dist: &Distribution) -> Option<Region> {
    let grid = dist.grid();
    let spec = *grid.spec();
    let [nx, ny, nz] = spec.shape();
    let p = grid.as_slice();
    let column: Vec<f64> = (0..nx * ny)
        .map(|c| p[c * nz..(c + 1) * nz].iter().map(|&v| v as f64).sum())
        .collect();
    let peak = column.iter().cloned().fold(0.0, f64::max);
    if peak.is_nan() || peak <= 0.0 {
        return None;
    }
    let keep = |c: usize| column[c] >= CLUSTER_FRACTION * peak;
    let mut seen = vec![false; nx * ny];
    let mut best: Option<Region> = None;
    for start in 0..nx * ny {
        if seen[start] || !keep(start) {
            continue;
        }
        seen[start] = true;
        let mut stack = vec![start];
        let (mut mass, mut sx, mut sy, mut count) = (0.0, 0.0, 0.0, 0usize);
        while let Some(c) = stack.pop() {
            let (ix, iy) = (c / ny, c % ny);
            let m = column[c];
            mass += m;
            let centre = spec.centre(crate::grid::VoxelIndex { ix, iy, iz: 0 });
            sx += m * centre.x;
            sy += m * centre.y;
            count += 1;
            for dx in -1i64..=1 {
                for dy in -1i64..=1 {
                    let (jx, jy) = (ix as i64 + dx, iy as i64 + dy);
                    if jx < 0 || jy < 0 || jx >= nx as i64 || jy >= ny as i64 {
                        continue;
                    }
                    let n = jx as usize * ny + jy as usize;
                    if !seen[n] && keep(n) {
                        seen[n] = true;
                        stack.push(n);
                    }
                }
            }
        }
        let region = Region {
            centre_xy: [sx / mass, sy / mass],
            mass,
            mean: mass / count as f64,
            columns: count,
        };
        if best.is_none_or(|b| region.mean > b.mean) {
            best = Some(region);
        }
    }
    best
}

/// Whether a camera looking straight down from `home` sees the whole workspace's footprint on
/// the table (z = the workspace's floor).
pub fn sees_whole_workspace(
    home: &CameraPose,
    intrinsics: &Intrinsics,
    workspace: &GridSpec,
) -> bool {
    let c = home.centre_world();
    let height = c.z - workspace.min()[2];
    if height.is_nan() || height <= 0.0 {
        return false;
    }
    let half_w = 0.5 * intrinsics.width as f64 * height / intrinsics.fx;
    let half_h = 0.5 * intrinsics.height as f64 * height / intrinsics.fy;
    let (min, max) = (workspace.min(), workspace.max());
    c.x - half_w <= min[0]
        && c.x + half_w >= max[0]
        && c.y - half_h <= min[1]
        && c.y + half_h >= max[1]
}

/// The view over the most likely region at `home`'s height, or `home` itself when it already
/// sees the whole workspace or the distribution is empty.
pub fn view_over_most_likely_region(
    dist: &Distribution,
    home: &CameraPose,
    intrinsics: &Intrinsics,
) -> (CameraPose, Option<Region>) {
    let workspace = dist.grid().spec();
    if sees_whole_workspace(home, intrinsics, workspace) {
        return (*home, None);
    }
    match most_likely_region(dist) {
        Some(r) => {
            let z = home.centre_world().z;
            (
                CameraPose::looking_down(Vector3::new(r.centre_xy[0], r.centre_xy[1], z)),
                Some(r),
            )
        }
        None => (*home, None),
    }
}

/// The view of a policy that moves the camera over the most likely region of its belief's
/// distribution when `move_camera`, else `home`.
pub fn region_view(
    move_camera: bool,
    belief: &super::Belief,
    home: &CameraPose,
    intrinsics: &Intrinsics,
) -> Result<CameraPose, super::PolicyError> {
    if !move_camera {
        return Ok(*home);
    }
    let (dist, _) = belief.distribution()?;
    Ok(view_over_most_likely_region(dist, home, intrinsics).0)
}

/// The view of a policy that keeps the camera over where the target was last seen
/// (`sighting`, when the policy follows one and has a sighting), else [`region_view`].
pub fn sighting_or_region_view(
    sighting: Option<&TargetSighting>,
    move_camera: bool,
    belief: &super::Belief,
    home: &CameraPose,
    intrinsics: &Intrinsics,
) -> Result<CameraPose, super::PolicyError> {
    match sighting.and_then(|s| s.view(home)) {
        Some(v) => Ok(v),
        None => region_view(move_camera, belief, home, intrinsics),
    }
}

/// Where the target was last seen (world x, y, metres): once identified, the search is over
/// (paper §V: FuseBot "proceeds to grasping the target"), so the camera stays over it instead of
/// following the distribution, which does not know about the sighting.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct TargetSighting(Option<[f64; 2]>);

impl TargetSighting {
    /// Remembers where this frame sees the target: its mask's centroid, or, when the target
    /// is in sight outside every mask (at the image's border, say), the centroid of its pixels
    /// ([`super::Perception::target_centroid`]), so the next view is centred on it.
    pub fn update(&mut self, perception: &super::Perception) {
        let seen = match super::target_mask(perception) {
            Some(t) => perception.centroid_of(t),
            None => perception.target_centroid(),
        };
        if let Some(c) = seen {
            self.0 = Some(c);
        }
    }

    /// Where the target was last seen.
    pub fn last_seen(&self) -> Option<[f64; 2]> {
        self.0
    }

    /// The camera over the last sighting at `home`'s height, looking down; `None` before one.
    pub fn view(&self, home: &CameraPose) -> Option<CameraPose> {
        let [x, y] = self.0?;
        Some(CameraPose::looking_down(nalgebra::Vector3::new(
            x,
            y,
            home.centre_world().z,
        )))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grid::{Grid, VoxelIndex};

    #[test]
    fn the_cluster_with_the_highest_mean_wins_over_the_larger_one() {
        let spec = GridSpec::from_bounds([-0.5, -0.5, 0.0], [0.5, 0.5, 0.1], 0.05).unwrap();
        let mut w = Grid::filled(spec, 0f32);
        // A wide, flat cluster near (−0.3, −0.3) and a small, peaked one at (0.275, 0.275).
        for ix in 2..6 {
            for iy in 2..6 {
                *w.get_mut(VoxelIndex { ix, iy, iz: 0 }) = 1.0;
            }
        }
        *w.get_mut(VoxelIndex {
            ix: 15,
            iy: 15,
            iz: 1,
        }) = 1.2;
        let d = Distribution::from_weights(w).unwrap();
        let r = most_likely_region(&d).unwrap();
        assert_eq!(r.columns, 1);
        assert!((r.centre_xy[0] - 0.275).abs() < 1e-9 && (r.centre_xy[1] - 0.275).abs() < 1e-9);
        let home = CameraPose::looking_down(Vector3::new(0.0, 0.0, 0.65));
        let k = Intrinsics::d415_default();
        let (pose, region) = view_over_most_likely_region(&d, &home, &k);
        assert!(region.is_some());
        assert!((pose.centre_world().x - 0.275).abs() < 1e-9);
        assert!((pose.centre_world().z - 0.65).abs() < 1e-12);
        // From high enough the whole workspace is in view: no move.
        let high = CameraPose::looking_down(Vector3::new(0.0, 0.0, 2.0));
        assert_eq!(view_over_most_likely_region(&d, &high, &k).0, high);
    }
}
