//! A dense 3D kernel sampled on the grid's voxel offsets.

/// Kernel values at voxel offsets `(dx, dy, dz)` with `|dx| ≤ radius[0]` etc., stored C order
/// over `(2·rx + 1, 2·ry + 1, 2·rz + 1)`; the centre is offset 0.
#[derive(Debug, Clone, PartialEq)]
pub struct Kernel3 {
    radius: [usize; 3],
    values: Vec<f32>,
}

impl Kernel3 {
    /// Samples `f(dx, dy, dz)` (offsets in voxels) over the box of the given radius.
    pub fn from_fn(radius: [usize; 3], mut f: impl FnMut(i64, i64, i64) -> f32) -> Self {
        let r = radius.map(|x| x as i64);
        let mut values =
            Vec::with_capacity(((2 * r[0] + 1) * (2 * r[1] + 1) * (2 * r[2] + 1)) as usize);
        for dx in -r[0]..=r[0] {
            for dy in -r[1]..=r[1] {
                for dz in -r[2]..=r[2] {
                    values.push(f(dx, dy, dz));
                }
            }
        }
        Self { radius, values }
    }

    /// Half-size per axis, voxels.
    pub fn radius(&self) -> [usize; 3] {
        self.radius
    }

    /// Size per axis `2·r + 1`.
    pub fn size(&self) -> [usize; 3] {
        self.radius.map(|r| 2 * r + 1)
    }

    /// Values in C order.
    pub fn values(&self) -> &[f32] {
        &self.values
    }

    /// The value at an offset (voxels), 0 outside the kernel's box.
    pub fn at(&self, dx: i64, dy: i64, dz: i64) -> f32 {
        let r = self.radius.map(|x| x as i64);
        if dx.abs() > r[0] || dy.abs() > r[1] || dz.abs() > r[2] {
            return 0.0;
        }
        let s = self.size();
        self.values
            [(((dx + r[0]) as usize * s[1]) + (dy + r[1]) as usize) * s[2] + (dz + r[2]) as usize]
    }

    /// The non-zero taps as `(dx, dy, dz, value)`.
    pub fn taps(&self) -> Vec<(i64, i64, i64, f32)> {
        let r = self.radius.map(|x| x as i64);
        let s = self.size();
        let mut out = Vec::new();
        for (i, &w) in self.values.iter().enumerate() {
            if w != 0.0 {
                let dz = (i % s[2]) as i64 - r[2];
                let dy = ((i / s[2]) % s[1]) as i64 - r[1];
                let dx = (i / (s[1] * s[2])) as i64 - r[0];
                out.push((dx, dy, dz, w));
            }
        }
        out
    }
}
