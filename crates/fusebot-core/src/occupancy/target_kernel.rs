//! The target kernel (paper §IV-C): `k(p) = exp(−‖p‖² / (2 d_s²)) / (d_s sqrt(2π))` for
//! `‖p‖ ≤ d_l / 2`, else 0, with `d_s`, `d_l` the shortest and longest side of the target's box
//! (metres). Like the RF kernel's, the paper's `‖·‖² ≤ d_l/2` mask is read as a sphere of radius
//! `d_l / 2` around the target's centre.

use super::kernel::{Kernel3, KernelTooLarge};
use crate::catalog::BoxDims;

/// The target kernel sampled at the voxel offsets of a grid of `resolution` metres; an error,
/// before anything is allocated, when a target this large at this resolution would take more
/// than [`super::kernel::MAX_KERNEL_BYTES`].
pub fn target_kernel(dims: &BoxDims, resolution: f64) -> Result<Kernel3, KernelTooLarge> {
    let (d_s, d_l) = (dims.shortest(), dims.longest());
    let reach = d_l / 2.0;
    // Saturates for absurd sizes (`as` clamps to usize::MAX); the budget check then refuses.
    let r = (reach / resolution + 1e-9).floor() as usize;
    let norm = 1.0 / (d_s * (2.0 * std::f64::consts::PI).sqrt());
    Kernel3::try_from_fn([r; 3], |dx, dy, dz| {
        let d2 = ((dx * dx + dy * dy + dz * dz) as f64) * resolution * resolution;
        if d2.sqrt() > reach + 1e-12 {
            0.0
        } else {
            ((-d2 / (2.0 * d_s * d_s)).exp() * norm) as f32
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn values_match_hand_computation() {
        // d_s = 0.05, d_l = 0.1, res = 0.025: radius 2 voxels. Centre 1/(0.05 sqrt(2π)) = 7.97885;
        // one voxel: exp(−0.000625/0.005) = exp(−0.125) → 7.04130; (1,1,0) at 0.03536 m:
        // exp(−0.25) → 6.21394; (2,0,0) at 0.05 m: exp(−0.5) → 4.83941; (2,1,0) at 0.0559 m > 0.05: 0.
        let k = target_kernel(&BoxDims::new([0.1, 0.05, 0.08]).unwrap(), 0.025).unwrap();
        assert_eq!(k.radius(), [2, 2, 2]);
        assert!((k.at(0, 0, 0) - 7.978_846).abs() < 1e-4);
        assert!((k.at(1, 0, 0) - 7.041_306).abs() < 1e-4);
        assert!((k.at(1, 1, 0) - 6.213_943).abs() < 1e-4);
        assert!((k.at(0, 0, -2) - 4.839_414).abs() < 1e-4);
        assert_eq!(k.at(2, 1, 0), 0.0);
        assert_eq!(k.taps().len(), 33);
    }

    #[test]
    fn a_target_smaller_than_a_voxel_has_one_tap() {
        let k = target_kernel(&BoxDims::new([0.02, 0.01, 0.03]).unwrap(), 0.025).unwrap();
        assert_eq!(k.taps().len(), 1);
    }

    #[test]
    fn a_huge_target_is_refused_before_allocating() {
        for side in [1e6, 1e308] {
            let e = target_kernel(&BoxDims::new([side; 3]).unwrap(), 0.025).unwrap_err();
            assert!(e.bytes > e.limit as u128, "{e}");
        }
        // 5 m at 1 mm: radius 2500 voxels, 1.1e12 bytes.
        let e = target_kernel(&BoxDims::new([5.0, 1.0, 1.0]).unwrap(), 0.001).unwrap_err();
        assert_eq!(e.radius, [2500; 3]);
    }
}
