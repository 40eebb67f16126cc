//! The X-Ray baseline (Danielczuk et al., 2020; paper §VII-B), vision only.
//!
//! X-Ray estimates a 2D occupancy distribution of the occluded target and removes the object
//! whose mask holds the most of it. Its network is trained on a label that we compute exactly
//! from the frame instead: for every placement of the target's footprint on the table (its
//! largest face down; positions on a `cell_m` lattice, `rotations` in-plane angles over 180°),
//! the placement counts if the observed surface is at least the target's height over the whole
//! footprint (the target would be fully hidden there). A top-down cell's occupancy is the number
//! of counted placements covering it. No grasp-quality term enters the choice.

use super::{Decision, Policy, PolicyError, Step, grasp_mask, grasp_target_in_sight, ratings};
use crate::catalog::BoxDims;
use crate::grid::GridSpec;
use crate::world_points::WorldPoints;
use std::collections::BTreeSet;

/// The X-Ray baseline's settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct XRay {
    /// Lattice of placements and of the top-down occupancy, metres.
    pub cell_m: f64,
    /// In-plane rotations of the footprint over 180°.
    pub rotations: usize,
}

impl Default for XRay {
    fn default() -> Self {
        Self {
            cell_m: 0.01,
            rotations: 8,
        }
    }
}

/// The top-down occupancy of X-Ray: placement counts on a lattice over the workspace's x–y
/// extent (world frame). Cell `(ix, iy)` has its centre at `min_xy + (i + 0.5) · cell_m`.
#[derive(Debug, Clone, PartialEq)]
pub struct PlacementMap {
    /// World x, y of the lattice's corner, metres.
    pub min_xy: [f64; 2],
    /// Cell side, metres.
    pub cell_m: f64,
    /// Cells along x and y.
    pub shape: [usize; 2],
    /// Counts, `ix · ny + iy`.
    pub counts: Vec<u32>,
}

impl PlacementMap {
    /// The cell holding world point (x, y).
    pub fn cell(&self, x: f64, y: f64) -> Option<usize> {
        let fx = ((x - self.min_xy[0]) / self.cell_m).floor();
        let fy = ((y - self.min_xy[1]) / self.cell_m).floor();
        if fx < 0.0 || fy < 0.0 || fx >= self.shape[0] as f64 || fy >= self.shape[1] as f64 {
            return None;
        }
        Some(fx as usize * self.shape[1] + fy as usize)
    }
}

/// The observed surface height (world z, metres) per cell from one frame's world points;
/// cells without a reading take the highest reading within two cells, else stay unknown (NaN).
fn height_map(points: &WorldPoints, min_xy: [f64; 2], cell: f64, shape: [usize; 2]) -> Vec<f64> {
    let [nx, ny] = shape;
    let mut h = vec![f64::NAN; nx * ny];
    let (w, ht) = points.size();
    for v in 0..ht {
        for u in 0..w {
            let Some(p) = points.at(u, v) else {
                continue;
            };
            let fx = ((p.x - min_xy[0]) / cell).floor();
            let fy = ((p.y - min_xy[1]) / cell).floor();
            if fx < 0.0 || fy < 0.0 || fx >= nx as f64 || fy >= ny as f64 {
                continue;
            }
            let c = fx as usize * ny + fy as usize;
            if h[c].is_nan() || h[c] < p.z {
                h[c] = p.z;
            }
        }
    }
    let known = h.clone();
    for ix in 0..nx {
        for iy in 0..ny {
            if !known[ix * ny + iy].is_nan() {
                continue;
            }
            let mut best = f64::NAN;
            for jx in ix.saturating_sub(2)..(ix + 3).min(nx) {
                for jy in iy.saturating_sub(2)..(iy + 3).min(ny) {
                    let k = known[jx * ny + jy];
                    if best.is_nan() || best < k {
                        best = k;
                    }
                }
            }
            h[ix * ny + iy] = best;
        }
    }
    h
}

/// The cell offsets of a `long × short` rectangle rotated by `angle` (radians), cell side `cell`.
fn footprint(long: f64, short: f64, angle: f64, cell: f64) -> Vec<(i64, i64)> {
    let (s, c) = angle.sin_cos();
    let reach = (0.5 * long.hypot(short) / cell).ceil() as i64;
    let mut out = Vec::new();
    for dx in -reach..=reach {
        for dy in -reach..=reach {
            let (x, y) = (dx as f64 * cell, dy as f64 * cell);
            let (a, b) = (x * c + y * s, -x * s + y * c);
            if a.abs() <= 0.5 * long && b.abs() <= 0.5 * short {
                out.push((dx, dy));
            }
        }
    }
    if out.is_empty() {
        out.push((0, 0));
    }
    out
}

/// X-Ray's occupancy of the frame whose world points are `points` ([`WorldPoints::of`]) for
/// a target of `dims` over `workspace`'s x–y extent.
pub fn placement_counts(
    points: &WorldPoints,
    workspace: &GridSpec,
    dims: &BoxDims,
    cell_m: f64,
    rotations: usize,
) -> PlacementMap {
    let (min, max) = (workspace.min(), workspace.max());
    let cell = if cell_m > 0.0 { cell_m } else { 0.01 };
    let shape = [
        (((max[0] - min[0]) / cell).ceil() as usize).max(1),
        (((max[1] - min[1]) / cell).ceil() as usize).max(1),
    ];
    let [nx, ny] = shape;
    let h = height_map(points, [min[0], min[1]], cell, shape);
    let mut sides = dims.sides();
    sides.sort_by(|a, b| b.total_cmp(a));
    let [long, short, tall] = sides;
    let floor = min[2].max(0.0);
    let mut counts = vec![0u32; nx * ny];
    for r in 0..rotations.max(1) {
        let angle = r as f64 * std::f64::consts::PI / rotations.max(1) as f64;
        let offsets = footprint(long, short, angle, cell);
        for ix in 0..nx as i64 {
            for iy in 0..ny as i64 {
                let hidden = offsets.iter().all(|&(dx, dy)| {
                    let (jx, jy) = (ix + dx, iy + dy);
                    jx >= 0
                        && jy >= 0
                        && jx < nx as i64
                        && jy < ny as i64
                        && h[jx as usize * ny + jy as usize] >= floor + tall
                });
                if hidden {
                    for &(dx, dy) in &offsets {
                        counts[(ix + dx) as usize * ny + (iy + dy) as usize] += 1;
                    }
                }
            }
        }
    }
    PlacementMap {
        min_xy: [min[0], min[1]],
        cell_m: cell,
        shape,
        counts,
    }
}

impl Policy for XRay {
    fn name(&self) -> &'static str {
        "xray"
    }

    /// It reads mask shapes and grasps, never the per-pixel grasp maps.
    fn reads_grasp_maps(&self) -> bool {
        false
    }

    fn uses_scan(&self) -> bool {
        false
    }

    fn decide(&mut self, step: &Step<'_>) -> Result<Decision, PolicyError> {
        let p = step.perception;
        let map = placement_counts(
            &p.points,
            step.belief.workspace(),
            &step.belief.target().dims,
            self.cell_m,
            self.rotations,
        );
        // Each mask sums the occupancy of the distinct cells its pixels stand on.
        let mut cells: Vec<BTreeSet<usize>> = vec![BTreeSet::new(); p.masks.count()];
        let labels = p.masks.labels();
        let (w, _) = p.points.size();
        for (i, &l) in labels.iter().enumerate() {
            if l == 0 {
                continue;
            }
            let Some(q) = p.points.at(i % w, i / w) else {
                continue;
            };
            if let Some(c) = map.cell(q.x, q.y) {
                cells[l as usize - 1].insert(c);
            }
        }
        let scores: Vec<Option<f64>> = cells
            .iter()
            .map(|cs| Some(cs.iter().map(|&c| map.counts[c] as f64).sum()))
            .collect();
        let rated = ratings(p, &scores);
        if let Some(d) = grasp_target_in_sight(step, &rated, super::TargetRule::Uncover) {
            return Ok(d);
        }
        // The largest sum; ties (e.g. nothing could hide the target) to the larger mask. With
        // the memory of failed grasps on, masks whose grasp would repeat one that just lifted
        // nothing are passed over (unless every mask's is).
        let best =
            p.choosable(&rated)
                .into_iter()
                .fold(None::<&super::MaskRating>, |b, r| match b {
                    Some(b) if (b.score, b.pixels) >= (r.score, r.pixels) => Some(b),
                    _ => Some(r),
                });
        Ok(match best {
            Some(r) => grasp_mask(step, r.label, "largest occupancy sum", rated),
            None => Decision::stop("no masks in this frame", rated),
        })
    }
}
