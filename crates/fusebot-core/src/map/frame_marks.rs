//! What one frame says about each voxel before it is fused into the map: traversed (free) and
//! end point (hit), one bit each.

/// One bit per voxel, indexed by the grid's flat index.
#[derive(Debug, Clone, PartialEq, Eq)]
pub(crate) struct BitSet(pub(crate) Vec<u64>);

impl BitSet {
    pub(crate) fn new(n: usize) -> Self {
        Self(vec![0; n.div_ceil(64)])
    }

    #[inline]
    pub(crate) fn set(&mut self, i: usize) {
        self.0[i >> 6] |= 1u64 << (i & 63);
    }

    pub(crate) fn union(mut self, other: &Self) -> Self {
        for (a, b) in self.0.iter_mut().zip(&other.0) {
            *a |= *b;
        }
        self
    }
}

/// Free and surface marks of one frame, with its ray counts.
#[derive(Debug, Clone)]
pub(crate) struct FrameMarks {
    /// Voxels some ray passed through (end voxel excluded); may overlap `hit`, which wins.
    pub(crate) free: BitSet,
    /// Voxels holding some ray's end point.
    pub(crate) hit: BitSet,
    /// Valid rays.
    pub(crate) rays: usize,
    /// Rays longer than the range limit.
    pub(crate) truncated: usize,
    /// The marks came from tracing every ray (not from the per-voxel integrator).
    pub(crate) traced: bool,
}

impl FrameMarks {
    pub(crate) fn new(n: usize) -> Self {
        Self {
            free: BitSet::new(n),
            hit: BitSet::new(n),
            rays: 0,
            truncated: 0,
            traced: false,
        }
    }

    /// Marks with an empty `free` set (no storage): for a pass that finds end points only
    /// and leaves the free set to be filled in afterwards.
    pub(crate) fn ends_only(n: usize) -> Self {
        Self {
            free: BitSet(Vec::new()),
            hit: BitSet::new(n),
            rays: 0,
            truncated: 0,
            traced: false,
        }
    }

    pub(crate) fn merge(mut self, other: Self) -> Self {
        self.free = self.free.union(&other.free);
        self.hit = self.hit.union(&other.hit);
        self.rays += other.rays;
        self.truncated += other.truncated;
        self.traced |= other.traced;
        self
    }
}
