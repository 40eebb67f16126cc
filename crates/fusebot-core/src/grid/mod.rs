//! Axis-aligned voxel grids over the workspace.
//!
//! # Coordinate system
//! A grid covers the world-frame box `[min, min + shape · resolution)` with cubic voxels of
//! `resolution` metres. Voxel `(ix, iy, iz)` spans `min + i · resolution` to
//! `min + (i + 1) · resolution` on each axis, and its centre sits at
//! `min + (i + 0.5) · resolution`. Values are stored in C order, flat index
//! `(ix · ny + iy) · nz + iz`, so a saved grid loads in numpy with shape `(nx, ny, nz)`.

use crate::geometry::PointWorld;
use nalgebra::Point3;

/// Why a grid cannot be built.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum GridError {
    /// The resolution is not a positive finite number.
    #[error("resolution must be a positive finite number of metres, got {0}")]
    Resolution(f64),
    /// A bound is NaN or infinite.
    #[error("workspace bounds must be finite, got min {min:?} max {max:?}")]
    NonFinite {
        /// Lower corner.
        min: [f64; 3],
        /// Upper corner.
        max: [f64; 3],
    },
    /// `min >= max` on some axis.
    #[error(
        "workspace min must be below max on every axis, but axis {axis} has min {min} >= max {max}"
    )]
    Empty {
        /// The offending axis, `x`, `y` or `z`.
        axis: char,
        /// min on that axis.
        min: f64,
        /// max on that axis.
        max: f64,
    },
    /// The grid would have too many voxels to allocate.
    #[error("grid of {0} voxels is too large (limit {MAX_VOXELS})")]
    TooLarge(u128),
    /// A grid of this many voxels at this many bytes each exceeds [`MAX_GRID_BYTES`].
    #[error(
        "a grid of {voxels} voxels at {bytes_per_voxel} bytes per voxel needs {bytes} bytes, more than the limit of {MAX_GRID_BYTES} bytes"
    )]
    TooManyBytes {
        /// Voxels in the grid.
        voxels: u128,
        /// Bytes per voxel of the largest per-voxel array the caller will allocate.
        bytes_per_voxel: u64,
        /// `voxels · bytes_per_voxel`.
        bytes: u128,
    },
}

/// The largest grid this crate will describe (voxels). Allocation is bounded separately, in
/// bytes: see [`MAX_GRID_BYTES`] and [`GridSpec::check_bytes`].
pub const MAX_VOXELS: u128 = 1 << 30;

/// The most bytes one per-voxel array over a workspace may take: 1 GiB (a 4-byte-per-voxel
/// map of 268 million voxels, 0.65 m cubed at 1 mm).
pub const MAX_GRID_BYTES: u64 = 1 << 30;

/// The geometry of a voxel grid: lower corner, voxel size and shape. Always valid: the
/// resolution is positive and every axis has at least one voxel.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GridSpec {
    min: [f64; 3],
    resolution: f64,
    shape: [usize; 3],
}

/// Integer coordinates of a voxel in a grid.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct VoxelIndex {
    /// Index along x.
    pub ix: usize,
    /// Index along y.
    pub iy: usize,
    /// Index along z.
    pub iz: usize,
}

impl GridSpec {
    /// The grid covering `[min, max)` (world frame, metres) with voxels of `resolution` metres.
    /// Each axis gets `ceil((max − min) / resolution)` voxels (a length within 1e-6 voxel of a
    /// whole number is taken as that number), so the grid's upper corner may lie slightly past
    /// `max`.
    pub fn from_bounds(min: [f64; 3], max: [f64; 3], resolution: f64) -> Result<Self, GridError> {
        if !(resolution.is_finite() && resolution > 0.0) {
            return Err(GridError::Resolution(resolution));
        }
        if min.iter().chain(max.iter()).any(|v| !v.is_finite()) {
            return Err(GridError::NonFinite { min, max });
        }
        let mut shape = [0usize; 3];
        for a in 0..3 {
            if min[a] >= max[a] {
                return Err(GridError::Empty {
                    axis: ['x', 'y', 'z'][a],
                    min: min[a],
                    max: max[a],
                });
            }
            let n = (max[a] - min[a]) / resolution;
            let n = if (n - n.round()).abs() < 1e-6 {
                n.round()
            } else {
                n.ceil()
            };
            if n > MAX_VOXELS as f64 {
                return Err(GridError::TooLarge(u128::MAX));
            }
            shape[a] = (n as usize).max(1);
        }
        let total = shape.iter().map(|&n| n as u128).product::<u128>();
        if total > MAX_VOXELS {
            return Err(GridError::TooLarge(total));
        }
        Ok(Self {
            min,
            resolution,
            shape,
        })
    }

    /// A grid with the given lower corner, resolution and shape.
    pub fn new(min: [f64; 3], resolution: f64, shape: [usize; 3]) -> Result<Self, GridError> {
        let max = [
            min[0] + shape[0] as f64 * resolution,
            min[1] + shape[1] as f64 * resolution,
            min[2] + shape[2] as f64 * resolution,
        ];
        if shape.contains(&0) {
            let a = shape.iter().position(|&n| n == 0).unwrap_or(0);
            return Err(GridError::Empty {
                axis: ['x', 'y', 'z'][a],
                min: min[a],
                max: min[a],
            });
        }
        let spec = Self::from_bounds(min, max, resolution)?;
        Ok(Self { shape, ..spec })
    }

    /// Lower corner, world frame, metres.
    pub fn min(&self) -> [f64; 3] {
        self.min
    }

    /// Upper corner `min + shape · resolution`, world frame, metres.
    pub fn max(&self) -> [f64; 3] {
        std::array::from_fn(|a| self.min[a] + self.shape[a] as f64 * self.resolution)
    }

    /// Voxel edge length, metres.
    pub fn resolution(&self) -> f64 {
        self.resolution
    }

    /// Voxels per axis `(nx, ny, nz)`.
    pub fn shape(&self) -> [usize; 3] {
        self.shape
    }

    /// Total number of voxels.
    pub fn len(&self) -> usize {
        self.shape[0] * self.shape[1] * self.shape[2]
    }

    /// Checks, before anything is allocated, that an array over this grid of
    /// `bytes_per_voxel` bytes per voxel fits [`MAX_GRID_BYTES`].
    pub fn check_bytes(&self, bytes_per_voxel: u64) -> Result<(), GridError> {
        let voxels = self.len() as u128;
        let bytes = voxels.saturating_mul(bytes_per_voxel as u128);
        if bytes > MAX_GRID_BYTES as u128 {
            return Err(GridError::TooManyBytes {
                voxels,
                bytes_per_voxel,
                bytes,
            });
        }
        Ok(())
    }

    /// Always false: a valid grid has at least one voxel.
    pub fn is_empty(&self) -> bool {
        false
    }

    /// The C-order flat index of a voxel.
    #[inline]
    pub fn flat(&self, v: VoxelIndex) -> usize {
        (v.ix * self.shape[1] + v.iy) * self.shape[2] + v.iz
    }

    /// The voxel of a C-order flat index.
    #[inline]
    pub fn unflat(&self, i: usize) -> VoxelIndex {
        let iz = i % self.shape[2];
        let rest = i / self.shape[2];
        VoxelIndex {
            ix: rest / self.shape[1],
            iy: rest % self.shape[1],
            iz,
        }
    }

    /// The centre of a voxel, world frame, metres.
    pub fn centre(&self, v: VoxelIndex) -> PointWorld {
        Point3::new(
            self.min[0] + (v.ix as f64 + 0.5) * self.resolution,
            self.min[1] + (v.iy as f64 + 0.5) * self.resolution,
            self.min[2] + (v.iz as f64 + 0.5) * self.resolution,
        )
    }

    /// Whether voxels of layer `iz` have their centre below the table (z < 0): such voxels are
    /// never candidates for the target.
    pub fn layer_below_table(&self, iz: usize) -> bool {
        self.min[2] + (iz as f64 + 0.5) * self.resolution < 0.0
    }

    /// The voxel column `[ix, iy]` under or over world point `p` and `p`'s layer clamped into
    /// the grid (a point above the grid counts as the top layer, one below it as layer 0);
    /// `None` when `p` lies outside the grid's x–y extent.
    pub fn column_and_clamped_layer(&self, p: &PointWorld) -> Option<([usize; 2], usize)> {
        let mut column = [0usize; 2];
        for (a, c) in column.iter_mut().enumerate() {
            let f = (p[a] - self.min[a]) / self.resolution;
            if !(f >= 0.0 && f < self.shape[a] as f64) {
                return None;
            }
            *c = f as usize;
        }
        let fz = ((p[2] - self.min[2]) / self.resolution).floor();
        Some((column, fz.clamp(0.0, (self.shape[2] - 1) as f64) as usize))
    }

    /// The voxel containing a world point, or `None` outside the grid.
    pub fn voxel_at(&self, p: &PointWorld) -> Option<VoxelIndex> {
        let mut idx = [0usize; 3];
        for a in 0..3 {
            let f = (p[a] - self.min[a]) / self.resolution;
            if !(f >= 0.0 && f < self.shape[a] as f64) {
                return None;
            }
            idx[a] = f as usize;
        }
        Some(VoxelIndex {
            ix: idx[0],
            iy: idx[1],
            iz: idx[2],
        })
    }

    /// Iterates every voxel in C order.
    pub fn voxels(&self) -> impl Iterator<Item = VoxelIndex> + '_ {
        (0..self.len()).map(|i| self.unflat(i))
    }
}

/// Values on a voxel grid, C order.
#[derive(Debug, Clone, PartialEq)]
pub struct Grid<T> {
    spec: GridSpec,
    data: Vec<T>,
}

impl<T: Clone> Grid<T> {
    /// A grid with every voxel set to `value`.
    pub fn filled(spec: GridSpec, value: T) -> Self {
        Self {
            data: vec![value; spec.len()],
            spec,
        }
    }
}

impl<T> Grid<T> {
    /// Wraps C-order values; `None` when the length does not match the spec.
    pub fn from_vec(spec: GridSpec, data: Vec<T>) -> Option<Self> {
        (data.len() == spec.len()).then_some(Self { spec, data })
    }

    /// The grid's geometry.
    pub fn spec(&self) -> &GridSpec {
        &self.spec
    }

    /// Values in C order.
    pub fn as_slice(&self) -> &[T] {
        &self.data
    }

    /// Values in C order, mutable.
    pub fn as_mut_slice(&mut self) -> &mut [T] {
        &mut self.data
    }

    /// The values, consuming the grid.
    pub fn into_vec(self) -> Vec<T> {
        self.data
    }

    /// The value at a voxel.
    pub fn get(&self, v: VoxelIndex) -> &T {
        &self.data[self.spec.flat(v)]
    }

    /// The value at a voxel, mutable.
    pub fn get_mut(&mut self, v: VoxelIndex) -> &mut T {
        let i = self.spec.flat(v);
        &mut self.data[i]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bounds_give_whole_voxel_counts() {
        let g = GridSpec::from_bounds([0.0, -0.5, 0.0], [1.0, 0.5, 0.5], 0.025).unwrap();
        assert_eq!(g.shape(), [40, 40, 20]);
        let c = g.centre(VoxelIndex {
            ix: 0,
            iy: 0,
            iz: 0,
        });
        assert!((c.x - 0.0125).abs() < 1e-12 && (c.y + 0.4875).abs() < 1e-12);
    }

    #[test]
    fn invalid_bounds_are_rejected() {
        assert!(matches!(
            GridSpec::from_bounds([0.0; 3], [1.0; 3], 0.0),
            Err(GridError::Resolution(_))
        ));
        assert!(matches!(
            GridSpec::from_bounds([0.0, 1.0, 0.0], [1.0, 1.0, 1.0], 0.1),
            Err(GridError::Empty { axis: 'y', .. })
        ));
        assert!(GridSpec::from_bounds([0.0; 3], [f64::NAN, 1.0, 1.0], 0.1).is_err());
        assert!(matches!(
            GridSpec::from_bounds([0.0; 3], [1e6; 3], 1e-3),
            Err(GridError::TooLarge(_))
        ));
    }

    #[test]
    fn a_grid_under_the_voxel_limit_can_exceed_the_byte_budget() {
        // 1 m³ at 1 mm: 1e9 voxels, under MAX_VOXELS, but 4 GB as f32.
        let g = GridSpec::from_bounds([0.0; 3], [1.0; 3], 1e-3).unwrap();
        assert!(matches!(
            g.check_bytes(4),
            Err(GridError::TooManyBytes {
                bytes_per_voxel: 4,
                bytes: 4_000_000_000,
                ..
            })
        ));
        let small = GridSpec::from_bounds([0.0; 3], [1.0; 3], 0.025).unwrap();
        assert!(small.check_bytes(8).is_ok());
    }

    #[test]
    fn flat_index_is_c_order_and_round_trips() {
        let g = GridSpec::from_bounds([0.0; 3], [0.3, 0.2, 0.1], 0.1).unwrap();
        assert_eq!(g.shape(), [3, 2, 1]);
        for i in 0..g.len() {
            assert_eq!(g.flat(g.unflat(i)), i);
        }
        assert_eq!(
            g.flat(VoxelIndex {
                ix: 1,
                iy: 0,
                iz: 0
            }),
            2
        );
        assert_eq!(
            g.voxel_at(&Point3::new(0.25, 0.15, 0.05)),
            Some(VoxelIndex {
                ix: 2,
                iy: 1,
                iz: 0
            })
        );
        assert_eq!(g.voxel_at(&Point3::new(0.31, 0.15, 0.05)), None);
    }

    #[test]
    fn a_columns_layer_is_clamped_into_the_grid_and_its_extent_is_not() {
        let g = GridSpec::from_bounds([0.0, 0.0, 0.0], [0.3, 0.2, 0.1], 0.1).unwrap();
        let at = |x, y, z| g.column_and_clamped_layer(&Point3::new(x, y, z));
        assert_eq!(at(0.25, 0.15, 0.05), Some(([2, 1], 0)));
        assert_eq!(
            at(0.25, 0.15, 0.55),
            Some(([2, 1], 0)),
            "one layer: the top is 0"
        );
        assert_eq!(at(0.25, 0.15, -0.3), Some(([2, 1], 0)));
        assert_eq!(at(0.31, 0.15, 0.05), None);
        assert_eq!(at(0.05, -0.01, 0.05), None);
        assert_eq!(at(f64::NAN, 0.1, 0.05), None);
        let tall = GridSpec::from_bounds([0.0, 0.0, 0.0], [0.3, 0.2, 0.3], 0.1).unwrap();
        let top = tall.column_and_clamped_layer(&Point3::new(0.05, 0.05, 0.9));
        assert_eq!(top, Some(([0, 0], 2)));
        let mid = tall.column_and_clamped_layer(&Point3::new(0.05, 0.05, 0.15));
        assert_eq!(
            mid,
            tall.voxel_at(&Point3::new(0.05, 0.05, 0.15))
                .map(|v| ([v.ix, v.iy], v.iz))
        );
    }
}
