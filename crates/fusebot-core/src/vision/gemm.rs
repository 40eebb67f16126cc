//! The blocked single-precision matrix product under every GG-CNN layer
//! ([`super::ggcnn`]): `c = a · b` with `a` packed by blocks of [`MR`] rows ([`pack_rows`]) and
//! `b` read by panels of [`NR`] columns, accumulated along k in order from zero. On x86-64 the
//! product uses AVX2 + FMA when the processor has them (detected at run time; a fused
//! multiply-add per step), else a multiply then an add per step; either way every output is
//! computed the same way whatever the thread count or the other outputs.

/// Rows of the matrix-product micro-kernel (output channels).
pub(super) const MR: usize = 4;
/// Columns of the micro-kernel (output pixels); column buffers are padded to a multiple.
pub(super) const NR: usize = 16;

/// A row-major `[m × k]` matrix packed by blocks of `MR` rows, interleaved along k:
/// `packed[block][kk][r]`, the order in which [`gemm`] reads it.
pub(super) fn pack_rows(a: &[f32], m: usize, k: usize) -> Vec<f32> {
    assert!(m.is_multiple_of(MR) && a.len() == m * k);
    let mut packed = vec![0.0f32; m * k];
    for (block, dst) in packed.chunks_exact_mut(MR * k).enumerate() {
        for (kk, d) in dst.chunks_exact_mut(MR).enumerate() {
            for (r, x) in d.iter_mut().enumerate() {
                *x = a[(block * MR + r) * k + kk];
            }
        }
    }
    packed
}

/// `c[m × np] = a[m × k] · b[k × np]`: `a` packed by [`pack_rows`], `b` and `c` row-major;
/// `m % MR == 0`, `np % NR == 0`; `panel` is scratch space.
pub(super) fn gemm(
    a: &[f32],
    m: usize,
    k: usize,
    b: &[f32],
    np: usize,
    c: &mut [f32],
    panel: &mut Vec<f32>,
) {
    #[cfg(target_arch = "x86_64")]
    if std::is_x86_feature_detected!("avx2") && std::is_x86_feature_detected!("fma") {
        // SAFETY: the processor supports both features, checked just above.
        unsafe { gemm_avx2_fma(a, m, k, b, np, c, panel) };
        return;
    }
    gemm_body::<false>(a, m, k, b, np, c, panel);
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
fn gemm_avx2_fma(
    a: &[f32],
    m: usize,
    k: usize,
    b: &[f32],
    np: usize,
    c: &mut [f32],
    panel: &mut Vec<f32>,
) {
    gemm_body::<true>(a, m, k, b, np, c, panel);
}

#[inline(always)]
fn gemm_body<const FMA: bool>(
    packed_a: &[f32],
    m: usize,
    k: usize,
    b: &[f32],
    np: usize,
    c: &mut [f32],
    panel: &mut Vec<f32>,
) {
    assert!(m.is_multiple_of(MR) && np.is_multiple_of(NR));
    assert!(packed_a.len() == m * k && b.len() >= k * np && c.len() >= m * np);
    panel.resize(k * NR, 0.0);
    // One NR-column panel of B at a time, packed contiguously so it stays in L1 while every
    // row block of A runs over it.
    for c0 in (0..np).step_by(NR) {
        for (kk, d) in panel.chunks_exact_mut(NR).enumerate() {
            d.copy_from_slice(&b[kk * np + c0..kk * np + c0 + NR]);
        }
        for (block, pa) in packed_a.chunks_exact(MR * k).enumerate() {
            let mut acc = [[0.0f32; NR]; MR];
            for (av, bv) in pa.chunks_exact(MR).zip(panel.chunks_exact(NR)) {
                for r in 0..MR {
                    for j in 0..NR {
                        acc[r][j] = if FMA {
                            av[r].mul_add(bv[j], acc[r][j])
                        } else {
                            acc[r][j] + av[r] * bv[j]
                        };
                    }
                }
            }
            for (r, acc_row) in acc.iter().enumerate() {
                let row = (block * MR + r) * np + c0;
                c[row..row + NR].copy_from_slice(acc_row);
            }
        }
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    /// `n` values in [−0.5, 0.5) from a linear congruential generator started at `seed`.
    pub(crate) fn pseudo_random(n: usize, seed: u32) -> Vec<f32> {
        let mut state = seed;
        (0..n)
            .map(|_| {
                state = state.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
                (state >> 8) as f32 / (1u32 << 24) as f32 - 0.5
            })
            .collect()
    }

    /// The textbook product of row-major `a[m × k]` and `b[k × np]`, each entry summed along
    /// k in order from 0, fused (`mul_add`) or not: the order the kernel accumulates in.
    fn naive(a: &[f32], b: &[f32], (m, k, np): (usize, usize, usize), fused: bool) -> Vec<f32> {
        (0..m * np)
            .map(|i| {
                let (r, j) = (i / np, i % np);
                (0..k).fold(0.0f32, |acc, kk| {
                    let (x, y) = (a[r * k + kk], b[kk * np + j]);
                    if fused {
                        x.mul_add(y, acc)
                    } else {
                        acc + x * y
                    }
                })
            })
            .collect()
    }

    /// Two row blocks, two column panels, an odd k, and scratch space that starts dirty.
    fn operands() -> (Vec<f32>, Vec<f32>, (usize, usize, usize)) {
        let (m, k, np) = (2 * MR, 37, 2 * NR);
        (
            pseudo_random(m * k, 1),
            pseudo_random(k * np, 2),
            (m, k, np),
        )
    }

    #[test]
    fn packing_interleaves_each_block_of_rows_along_k() {
        // 4 × 2: rows (0, 1), (2, 3), (4, 5), (6, 7) → columns first, rows interleaved.
        let a: Vec<f32> = (0..8).map(|x| x as f32).collect();
        assert_eq!(pack_rows(&a, MR, 2), vec![0., 2., 4., 6., 1., 3., 5., 7.]);
    }

    #[test]
    fn packed_gemm_matches_the_definition() {
        let (a, b, (m, k, np)) = operands();
        let mut c = vec![0.0; m * np];
        let mut panel = vec![1.0; 3];
        gemm(&pack_rows(&a, m, k), m, k, &b, np, &mut c, &mut panel);
        let want = naive(&a, &b, (m, k, np), false);
        for (i, (&got, &want)) in c.iter().zip(&want).enumerate() {
            assert!(
                (got - want).abs() < 1e-5,
                "({}, {}): {got} vs {want}",
                i / np,
                i % np
            );
        }
    }

    #[test]
    fn the_plain_kernel_multiplies_then_adds_in_order_bit_for_bit() {
        let (a, b, (m, k, np)) = operands();
        let mut c = vec![f32::NAN; m * np];
        let mut panel = vec![1.0; 3];
        gemm_body::<false>(&pack_rows(&a, m, k), m, k, &b, np, &mut c, &mut panel);
        let want = naive(&a, &b, (m, k, np), false);
        assert!(c.iter().zip(&want).all(|(x, y)| x.to_bits() == y.to_bits()));
    }

    #[test]
    fn the_fused_kernel_multiply_adds_in_order_bit_for_bit() {
        let (a, b, (m, k, np)) = operands();
        let packed = pack_rows(&a, m, k);
        let want = naive(&a, &b, (m, k, np), true);
        let same = |c: &[f32]| c.iter().zip(&want).all(|(x, y)| x.to_bits() == y.to_bits());
        let mut c = vec![f32::NAN; m * np];
        let mut panel = vec![1.0; 3];
        gemm_body::<true>(&packed, m, k, &b, np, &mut c, &mut panel);
        assert!(same(&c));
        #[cfg(target_arch = "x86_64")]
        if std::is_x86_feature_detected!("avx2") && std::is_x86_feature_detected!("fma") {
            c.fill(f32::NAN);
            // SAFETY: the processor supports both features, checked just above.
            unsafe { gemm_avx2_fma(&packed, m, k, &b, np, &mut c, &mut panel) };
            assert!(same(&c), "the AVX2 + FMA body");
            // The dispatcher takes it on this processor.
            c.fill(f32::NAN);
            gemm(&packed, m, k, &b, np, &mut c, &mut panel);
            assert!(same(&c), "gemm on an AVX2 + FMA processor");
        }
    }
}
