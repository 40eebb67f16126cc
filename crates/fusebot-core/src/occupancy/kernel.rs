//! A dense 3D kernel sampled on the grid's voxel offsets.

/// The most memory a kernel may take, bytes: its values (4 bytes each) and the tap list a
/// convolution builds from them (32 bytes each), 36 bytes per voxel offset. 512 MiB is a
/// radius of about 120 voxels.
pub const MAX_KERNEL_BYTES: u64 = 512 << 20;

/// Bytes per voxel offset counted against [`MAX_KERNEL_BYTES`].
const BYTES_PER_OFFSET: u128 = 4 + 32;

/// A kernel whose box of offsets would take more than [`MAX_KERNEL_BYTES`].
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error(
    "a kernel of radius {radius:?} voxels needs {bytes} bytes, more than the limit of {limit} bytes"
)]
pub struct KernelTooLarge {
    /// The requested half-size per axis, voxels.
    pub radius: [usize; 3],
    /// The bytes it would take (saturating).
    pub bytes: u128,
    /// [`MAX_KERNEL_BYTES`].
    pub limit: u64,
}

/// The number of voxel offsets in a box of `radius`, or an error when they would take more
/// than [`MAX_KERNEL_BYTES`] (36 bytes per offset).
pub(crate) fn check_kernel_budget(radius: [usize; 3]) -> Result<usize, KernelTooLarge> {
    let count = radius
        .iter()
        .map(|&r| 2 * r as u128 + 1)
        .fold(1u128, u128::saturating_mul);
    let bytes = count.saturating_mul(BYTES_PER_OFFSET);
    if bytes > MAX_KERNEL_BYTES as u128 {
        return Err(KernelTooLarge {
            radius,
            bytes,
            limit: MAX_KERNEL_BYTES,
        });
    }
    // Within the budget, so the count fits in memory and in usize.
    Ok(count as usize)
}

/// Kernel values at voxel offsets `(dx, dy, dz)` with `|dx| ≤ radius[0]` etc., stored C order
/// over `(2·rx + 1, 2·ry + 1, 2·rz + 1)`; the centre is offset 0.
#[derive(Debug, Clone, PartialEq)]
pub struct Kernel3 {
    radius: [usize; 3],
    values: Vec<f32>,
}

impl Kernel3 {
    /// Samples `f(dx, dy, dz)` (offsets in voxels) over the box of the given radius.
    ///
    /// # Panics
    /// When the kernel would take more than [`MAX_KERNEL_BYTES`]; see [`Self::try_from_fn`].
    pub fn from_fn(radius: [usize; 3], f: impl FnMut(i64, i64, i64) -> f32) -> Self {
        Self::try_from_fn(radius, f).expect("kernel within the byte budget")
    }

    /// Samples `f(dx, dy, dz)` (offsets in voxels) over the box of the given radius, or fails
    /// before allocating when that box would take more than [`MAX_KERNEL_BYTES`].
    pub fn try_from_fn(
        radius: [usize; 3],
        mut f: impl FnMut(i64, i64, i64) -> f32,
    ) -> Result<Self, KernelTooLarge> {
        let count = check_kernel_budget(radius)?;
        let r = radius.map(|x| x as i64);
        let mut values = Vec::with_capacity(count);
        for dx in -r[0]..=r[0] {
            for dy in -r[1]..=r[1] {
                for dz in -r[2]..=r[2] {
                    values.push(f(dx, dy, dz));
                }
            }
        }
        Ok(Self { radius, values })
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_kernel_over_the_byte_budget_is_a_typed_error() {
        let e = Kernel3::try_from_fn([usize::MAX / 4; 3], |_, _, _| 1.0).unwrap_err();
        assert_eq!(e.limit, MAX_KERNEL_BYTES);
        assert!(e.bytes > MAX_KERNEL_BYTES as u128);
        let e = Kernel3::try_from_fn([150; 3], |_, _, _| 1.0).unwrap_err();
        assert_eq!(e.bytes, 301u128.pow(3) * 36);
        assert_eq!(
            Kernel3::try_from_fn([1, 2, 0], |_, _, _| 1.0)
                .unwrap()
                .size(),
            [3, 5, 1]
        );
    }
}
