//! Where the target's box fits in unobserved space (paper §IV-C, read as its text states it:
//! "the target's size constrains the potential regions it can occupy", "regions that can fit
//! the item of interest in more possible orientations will have voxels with higher weights").
//!
//! A *placement* is the target's box centred on a voxel centre, one of its three sides
//! vertical, turned about world z by one of [`YAW_STEPS`] angles over 180°. A placement *fits*
//! when every voxel lying wholly inside the box, and the voxel at its centre, is unobserved
//! (`C > 0`): a voxel the target fills cannot have been seen empty, nor as a surface unless the
//! target itself was seen. The box rests on or above the table (z = 0), to half a voxel. The
//! weight of a voxel is the number of fitting placements whose box holds its centre: the
//! probability, up to a constant, that the target occupies it when every placement is equally
//! likely a priori. A region thinner than the target gets no weight, the
//! edge of a pile less than its middle.
//!
//! The paper's Gaussian `k` ([`super::target_kernel`]) smooths the uncertainty instead; it
//! never removes a region the target cannot fit in. Both are kept ([`TargetKernelModel`]); the
//! paper's is the default.

use super::kernel::{KernelTooLarge, check_kernel_budget};
use crate::catalog::BoxDims;
use crate::grid::Grid;
use rayon::prelude::*;

/// In-plane yaw angles of a placement, evenly over 180° (a box is symmetric under a half turn).
pub const YAW_STEPS: usize = 8;

/// How the target's shape enters the distribution.
///
/// Serialized as `"fit"` or `"paper"`.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Hash, Default, serde::Serialize, serde::Deserialize,
)]
#[serde(rename_all = "snake_case")]
pub enum TargetKernelModel {
    /// The default, the paper's formula: `P ∝ max(0, U ⊛ k)` with the Gaussian target kernel
    /// `k`.
    #[default]
    Paper,
    /// `P ∝ n_fit · max(0, U)`, with `n_fit(v)` the number of placements of the target's box
    /// that fit in unobserved space and hold voxel `v` ([`fit_counts`]), and `U = C + R` (so the
    /// RF term lowers it where tagged items are). When no placement fits anywhere, the paper's
    /// convolution is used and the report says so. Not the default: one voxel that depth noise
    /// marks free inside a pile removes every placement through it (docs/results.md).
    Fit,
}

impl TargetKernelModel {
    /// Every model, the default first.
    pub const ALL: [TargetKernelModel; 2] = [TargetKernelModel::Paper, TargetKernelModel::Fit];

    /// The model's name, as serialized and as accepted by [`std::str::FromStr`].
    pub fn name(self) -> &'static str {
        match self {
            TargetKernelModel::Fit => "fit",
            TargetKernelModel::Paper => "paper",
        }
    }
}

impl std::fmt::Display for TargetKernelModel {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// A name that is not a [`TargetKernelModel`].
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("unknown target kernel model {value:?} (known: fit, paper)")]
pub struct UnknownTargetKernelModel {
    /// The name given.
    pub value: String,
}

impl std::str::FromStr for TargetKernelModel {
    type Err = UnknownTargetKernelModel;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Self::ALL
            .into_iter()
            .find(|m| m.name() == s)
            .ok_or_else(|| UnknownTargetKernelModel { value: s.into() })
    }
}

/// One orientation of the box in voxel offsets.
#[derive(Debug, Clone, PartialEq)]
struct Placement {
    /// Horizontal offsets of the columns whose voxels must be unobserved (wholly inside the
    /// box's footprint, and the centre column).
    required_xy: Vec<(i64, i64)>,
    /// Layers above and below the centre that must be unobserved.
    required_half_z: i64,
    /// Horizontal offsets of the columns whose centre lies in the footprint.
    covered_xy: Vec<(i64, i64)>,
    /// Layers above and below the centre whose centre lies in the box.
    covered_half_z: i64,
    /// Half the vertical side, metres: the box rests on or above the table (z = 0), to half a
    /// voxel.
    half_height_m: f64,
}

const EPS: f64 = 1e-9;

/// The orientations of a box of `dims` on a grid of `resolution` metres: every side up, every
/// yaw, each counted once even where two look alike on the grid (a uniform prior over
/// orientations).
fn placements(dims: &BoxDims, resolution: f64) -> Vec<Placement> {
    let sides = dims.sides();
    let mut out: Vec<Placement> = Vec::new();
    for (up, &h) in sides.iter().enumerate() {
        let [l, w] = match up {
            0 => [sides[1], sides[2]],
            1 => [sides[0], sides[2]],
            _ => [sides[0], sides[1]],
        };
        // Whole voxels inside half a side: (k + 1/2)·res ≤ side/2.
        let required_half_z = ((h / (2.0 * resolution) - 0.5 + EPS).floor() as i64).max(0);
        let covered_half_z = (h / (2.0 * resolution) + EPS).floor() as i64;
        for r in 0..YAW_STEPS {
            let yaw = r as f64 * std::f64::consts::PI / YAW_STEPS as f64;
            let (s, c) = yaw.sin_cos();
            // Whether the offset (x, y) from the box's centre, metres, is in its footprint.
            let inside = |x: f64, y: f64| {
                let (u, v) = (c * x + s * y, -s * x + c * y);
                u.abs() <= l / 2.0 + EPS && v.abs() <= w / 2.0 + EPS
            };
            let reach = ((l.hypot(w) / 2.0) / resolution).ceil() as i64 + 1;
            let mut required_xy = vec![(0, 0)];
            let mut covered_xy = vec![(0, 0)];
            for dx in -reach..=reach {
                for dy in -reach..=reach {
                    if (dx, dy) == (0, 0) {
                        continue;
                    }
                    let (x, y) = (dx as f64 * resolution, dy as f64 * resolution);
                    if inside(x, y) {
                        covered_xy.push((dx, dy));
                    }
                    let half = resolution / 2.0;
                    let whole = [(-1.0, -1.0), (-1.0, 1.0), (1.0, -1.0), (1.0, 1.0)]
                        .iter()
                        .all(|&(a, b)| inside(x + a * half, y + b * half));
                    if whole {
                        required_xy.push((dx, dy));
                    }
                }
            }
            let p = Placement {
                required_xy,
                required_half_z,
                covered_xy,
                covered_half_z,
                half_height_m: h / 2.0,
            };
            out.push(p);
        }
    }
    out
}

/// For every voxel, the number of placements of the target's box (`dims`, metres) that fit in
/// the unobserved voxels of `uncertainty` (`C > 0`) and hold the voxel's centre. All zero when
/// the target fits nowhere. Fails before allocating when the box's offsets, as a kernel, would
/// exceed the kernel byte budget ([`super::MAX_KERNEL_BYTES`]).
pub fn fit_counts(uncertainty: &Grid<f32>, dims: &BoxDims) -> Result<Grid<u32>, KernelTooLarge> {
    let spec = *uncertainty.spec();
    let res = spec.resolution();
    let reach = |m: f64| ((m / 2.0 / res).ceil() as usize).saturating_add(1);
    let diagonal = dims.sides().iter().map(|s| s * s).sum::<f64>().sqrt();
    check_kernel_budget([reach(diagonal), reach(diagonal), reach(diagonal)])?;
    let [nx, ny, nz] = spec.shape();
    let c = uncertainty.as_slice();
    // Per voxel, the largest k with layers z−k ..= z+k of its column all unobserved; −1 when
    // the voxel itself is observed.
    let mut half_run = vec![-1i32; spec.len()];
    let mut up = vec![0i32; nz];
    for col in 0..nx * ny {
        let base = col * nz;
        let mut run = 0i32;
        for iz in (0..nz).rev() {
            run = if c[base + iz] > 0.0 { run + 1 } else { 0 };
            up[iz] = run;
        }
        let mut down = 0i32;
        for iz in 0..nz {
            down = if c[base + iz] > 0.0 { down + 1 } else { 0 };
            half_run[base + iz] = down.min(up[iz]) - 1;
        }
    }
    let at = |ix: i64, iy: i64, iz: usize| -> Option<usize> {
        (ix >= 0 && iy >= 0 && (ix as usize) < nx && (iy as usize) < ny)
            .then(|| (ix as usize * ny + iy as usize) * nz + iz)
    };
    // One orientation at a time (memory: one flag and one count per voxel): which placements
    // fit, in parallel, then the boxes of those that do, in order.
    let mut total = vec![0u32; spec.len()];
    for p in placements(dims, spec.resolution()) {
        let fits: Vec<bool> = (0..spec.len())
            .into_par_iter()
            .map(|i| {
                let (col, iz) = (i / nz, i % nz);
                let (ix, iy) = ((col / ny) as i64, (col % ny) as i64);
                let centre_z = spec.min()[2] + (iz as f64 + 0.5) * spec.resolution();
                centre_z - p.half_height_m >= -spec.resolution() / 2.0 - EPS
                    && p.required_xy.iter().all(|&(dx, dy)| {
                        at(ix + dx, iy + dy, iz)
                            .is_some_and(|j| i64::from(half_run[j]) >= p.required_half_z)
                    })
            })
            .collect();
        for (i, _) in fits.iter().enumerate().filter(|(_, f)| **f) {
            let (col, iz) = (i / nz, i % nz);
            let (ix, iy) = ((col / ny) as i64, (col % ny) as i64);
            for &(dx, dy) in &p.covered_xy {
                for dz in -p.covered_half_z..=p.covered_half_z {
                    let z = iz as i64 + dz;
                    if z < 0 || z >= nz as i64 {
                        continue;
                    }
                    if let Some(j) = at(ix + dx, iy + dy, z as usize) {
                        total[j] += 1;
                    }
                }
            }
        }
    }
    Ok(Grid::from_vec(spec, total).expect("one count per voxel"))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grid::GridSpec;

    fn spec() -> GridSpec {
        GridSpec::from_bounds([0.0, 0.0, 0.0], [0.5, 0.5, 0.25], 0.025).unwrap()
    }

    /// Unobserved where `hidden(x, y, z)` holds (voxel centres, metres).
    fn uncertainty(hidden: impl Fn(f64, f64, f64) -> bool) -> Grid<f32> {
        let spec = spec();
        let mut c = Grid::filled(spec, 0f32);
        for v in spec.voxels() {
            let p = spec.centre(v);
            if hidden(p.x, p.y, p.z) {
                *c.get_mut(v) = 1.0;
            }
        }
        c
    }

    #[test]
    fn a_layer_thinner_than_the_target_gets_no_weight() {
        // A hidden slab 2.5 cm thick; the target is a 10 cm cube: it fits nowhere.
        let c = uncertainty(|x, y, z| x < 0.3 && y < 0.3 && z < 0.025);
        let n = fit_counts(&c, &BoxDims::new([0.1, 0.1, 0.1]).unwrap()).unwrap();
        assert!(n.as_slice().iter().all(|&n| n == 0));
        // A 2 cm × 10 cm × 10 cm plate lies flat in it.
        let n = fit_counts(&c, &BoxDims::new([0.1, 0.1, 0.02]).unwrap()).unwrap();
        assert!(n.as_slice().iter().any(|&n| n > 0));
    }

    #[test]
    fn the_middle_of_a_hidden_block_outweighs_its_edge_and_far_observed_space_gets_nothing() {
        let c =
            uncertainty(|x, y, z| (0.1..0.4).contains(&x) && (0.1..0.4).contains(&y) && z < 0.1);
        let n = fit_counts(&c, &BoxDims::new([0.1, 0.05, 0.05]).unwrap()).unwrap();
        let spec = *c.spec();
        let count = |x: f64, y: f64, z: f64| {
            *n.get(spec.voxel_at(&nalgebra::Point3::new(x, y, z)).unwrap())
        };
        assert!(count(0.25, 0.25, 0.05) > count(0.11, 0.25, 0.05));
        assert!(count(0.11, 0.25, 0.05) > 0);
        assert_eq!(count(0.45, 0.45, 0.05), 0);
    }

    #[test]
    fn every_orientation_counts_once_even_for_a_cube() {
        let p = placements(&BoxDims::new([0.05, 0.05, 0.05]).unwrap(), 0.025);
        assert_eq!(p.len(), 3 * YAW_STEPS);
        assert_eq!(p[0], p[3 * YAW_STEPS - 1 - (YAW_STEPS - 1)]);
    }

    #[test]
    fn a_tiny_target_needs_only_its_centre_voxel() {
        let p = placements(&BoxDims::new([0.01, 0.01, 0.01]).unwrap(), 0.025);
        assert_eq!(p.len(), 3 * YAW_STEPS);
        assert!(p.iter().all(|q| q == &p[0]));
        assert_eq!(p[0].required_xy, vec![(0, 0)]);
        assert_eq!(p[0].required_half_z, 0);
    }

    /// The definition, voxel by voxel: every orientation, every voxel's eight corners tested
    /// against the box; voxels outside the grid count as observed.
    fn brute_force(c: &Grid<f32>, sides: [f64; 3]) -> Vec<u32> {
        let spec = *c.spec();
        let [nx, ny, nz] = spec.shape().map(|n| n as i64);
        let res = spec.resolution();
        let unknown = |ix: i64, iy: i64, iz: i64| {
            (0..nx).contains(&ix)
                && (0..ny).contains(&iy)
                && (0..nz).contains(&iz)
                && *c.get(crate::grid::VoxelIndex {
                    ix: ix as usize,
                    iy: iy as usize,
                    iz: iz as usize,
                }) > 0.0
        };
        let mut counts = vec![0u32; spec.len()];
        let reach = 8i64;
        for up in 0..3 {
            let h = sides[up];
            let others: Vec<f64> = (0..3).filter(|&i| i != up).map(|i| sides[i]).collect();
            let (l, w) = (others[0], others[1]);
            for r in 0..YAW_STEPS {
                let yaw = r as f64 * std::f64::consts::PI / YAW_STEPS as f64;
                let (s, co) = yaw.sin_cos();
                let inside = |x: f64, y: f64, z: f64| {
                    let (u, v) = (co * x + s * y, -s * x + co * y);
                    u.abs() <= l / 2.0 + EPS && v.abs() <= w / 2.0 + EPS && z.abs() <= h / 2.0 + EPS
                };
                for v in spec.voxels() {
                    let (cx, cy, cz) = (v.ix as i64, v.iy as i64, v.iz as i64);
                    let centre_z = spec.centre(v).z;
                    let mut fits = unknown(cx, cy, cz) && centre_z - h / 2.0 >= -res / 2.0 - EPS;
                    let mut covered = Vec::new();
                    for dx in -reach..=reach {
                        for dy in -reach..=reach {
                            for dz in -reach..=reach {
                                let (x, y, z) = (dx as f64 * res, dy as f64 * res, dz as f64 * res);
                                let whole = (0..8).all(|k| {
                                    let o = |bit: i32| if k & bit == 0 { -0.5 } else { 0.5 };
                                    inside(x + o(1) * res, y + o(2) * res, z + o(4) * res)
                                });
                                if whole && !unknown(cx + dx, cy + dy, cz + dz) {
                                    fits = false;
                                }
                                if inside(x, y, z) {
                                    covered.push((cx + dx, cy + dy, cz + dz));
                                }
                            }
                        }
                    }
                    if fits {
                        for (x, y, z) in covered {
                            if (0..nx).contains(&x) && (0..ny).contains(&y) && (0..nz).contains(&z)
                            {
                                counts[((x * ny + y) * nz + z) as usize] += 1;
                            }
                        }
                    }
                }
            }
        }
        counts
    }

    #[test]
    fn fit_counts_match_the_definition_voxel_by_voxel() {
        let spec = GridSpec::new([0.0, 0.0, 0.0], 0.01, [9, 8, 6]).unwrap();
        // A deterministic, irregular hidden region: a block with holes and a ledge.
        let mut c = Grid::filled(spec, 0f32);
        let mut state = 12345u64;
        for v in spec.voxels() {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            let hole = (state >> 33).is_multiple_of(13);
            if v.ix >= 1 && v.iy >= 1 && v.iz < 5 - v.ix / 4 && !hole {
                *c.get_mut(v) = 1.0;
            }
        }
        let sides = [0.047, 0.031, 0.023];
        let dims = BoxDims::new(sides).unwrap();
        let n = fit_counts(&c, &dims).unwrap();
        let expected = brute_force(&c, sides);
        assert!(
            expected.iter().any(|&n| n > 0),
            "the test region must hold the box"
        );
        assert_eq!(n.as_slice(), expected.as_slice());
    }

    #[test]
    fn a_box_too_large_for_the_kernel_budget_is_an_error() {
        let spec = GridSpec::new([0.0, 0.0, 0.0], 0.001, [4, 4, 4]).unwrap();
        let c = Grid::filled(spec, 1f32);
        assert!(fit_counts(&c, &BoxDims::new([4.0, 4.0, 4.0]).unwrap()).is_err());
    }

    #[test]
    fn names_round_trip() {
        for m in TargetKernelModel::ALL {
            assert_eq!(m.name().parse::<TargetKernelModel>().unwrap(), m);
        }
        assert!("gauss".parse::<TargetKernelModel>().is_err());
    }
}
