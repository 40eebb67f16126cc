//! 3D "same"-size convolution of a grid with a [`Kernel3`], zero outside the grid:
//! `out[x] = Σ_d k[d] · in[x − d]`. Two implementations agree to 1e-5 relative (of the output's
//! largest magnitude): a direct sum over the kernel's non-zero taps, and an FFT product on a
//! zero-padded grid. [`convolve`] picks the faster by an operation count; which one ran is a
//! tuning detail, reported only for benchmarks.

use super::kernel::Kernel3;
use crate::grid::Grid;
use rayon::prelude::*;
use realfft::RealFftPlanner;
use rustfft::FftPlanner;
use rustfft::num_complex::Complex;

/// Which implementation [`convolve`] used.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Method {
    /// Sum over the kernel's taps.
    Direct,
    /// FFT on a zero-padded grid.
    Fft,
}

/// Direct work (taps × voxels) per FFT work unit (padded voxels × log2 of that) at which both
/// take about the same time. Measured with `cargo bench -p fusebot-core --bench mapping --
/// convolution` (2026-12-14): direct ≈ 0.25–0.5 ns per tap·voxel, FFT ≈ 1.2–1.7 ns per unit.
const DIRECT_PER_FFT_UNIT: f64 = 5.0;

/// The method [`convolve`] would pick for this grid shape and kernel.
pub fn choose(shape: [usize; 3], kernel: &Kernel3) -> Method {
    let taps = kernel.taps().len() as f64;
    let n = (shape[0] * shape[1] * shape[2]) as f64;
    let padded = padded_shape(shape, kernel.radius());
    let np = (padded[0] * padded[1] * padded[2]) as f64;
    let fft_units = np * np.log2().max(1.0);
    if taps * n <= DIRECT_PER_FFT_UNIT * fft_units {
        Method::Direct
    } else {
        Method::Fft
    }
}

/// Convolves with the faster method; returns the result and the method used.
pub fn convolve(input: &Grid<f32>, kernel: &Kernel3) -> (Grid<f32>, Method) {
    match choose(input.spec().shape(), kernel) {
        Method::Direct => (convolve_direct(input, kernel), Method::Direct),
        Method::Fft => (convolve_fft(input, kernel), Method::Fft),
    }
}

/// Direct convolution: for each tap, a shifted multiply-add over the overlapping block,
/// accumulated in `f64`. Parallel over x slabs.
pub fn convolve_direct(input: &Grid<f32>, kernel: &Kernel3) -> Grid<f32> {
    let spec = *input.spec();
    let [nx, ny, nz] = spec.shape();
    let taps = kernel.taps();
    let src = input.as_slice();
    let mut out = vec![0f32; spec.len()];
    out.par_chunks_mut(ny * nz)
        .enumerate()
        .for_each(|(ix, slab)| {
            let mut acc = vec![0f64; ny * nz];
            for &(dx, dy, dz, w) in &taps {
                let sx = ix as i64 - dx;
                if sx < 0 || sx >= nx as i64 {
                    continue;
                }
                let w = w as f64;
                let src_slab = &src[sx as usize * ny * nz..(sx as usize + 1) * ny * nz];
                // Output y, z ranges whose source y − dy, z − dz lie inside the grid.
                let y0 = dy.max(0) as usize;
                let y1 = (ny as i64 + dy.min(0)).max(0) as usize;
                let z0 = dz.max(0) as usize;
                let z1 = (nz as i64 + dz.min(0)).max(0) as usize;
                if y0 >= y1 || z0 >= z1 {
                    continue;
                }
                for y in y0..y1 {
                    let sy = (y as i64 - dy) as usize;
                    let o = &mut acc[y * nz + z0..y * nz + z1];
                    let s0 = (sy * nz) as i64 + z0 as i64 - dz;
                    let s = &src_slab[s0 as usize..s0 as usize + (z1 - z0)];
                    for (a, &b) in o.iter_mut().zip(s) {
                        *a += w * b as f64;
                    }
                }
            }
            for (o, a) in slab.iter_mut().zip(&acc) {
                *o = *a as f32;
            }
        });
    Grid::from_vec(spec, out).expect("same shape")
}

/// The smallest size ≥ n whose prime factors are 2, 3 and 5.
fn smooth_size(n: usize) -> usize {
    let mut m = n.max(1);
    loop {
        let mut r = m;
        for p in [2, 3, 5] {
            while r.is_multiple_of(p) {
                r /= p;
            }
        }
        if r == 1 {
            return m;
        }
        m += 1;
    }
}

/// The zero-padded FFT shape: at least `n + r` per axis so that no wrap-around reaches the
/// output block.
fn padded_shape(shape: [usize; 3], radius: [usize; 3]) -> [usize; 3] {
    std::array::from_fn(|a| smooth_size(shape[a] + radius[a]))
}

/// A complex 3D array `(px, py, pzc)` in C order (z is the half spectrum of the real axis).
struct Spectrum {
    shape: [usize; 3],
    data: Vec<Complex<f64>>,
}

/// Forward transform of a real `(px, py, pz)` array: real FFT along z, complex along y and x.
fn forward(
    real: &mut [f64],
    padded: [usize; 3],
    planner_r: &mut RealFftPlanner<f64>,
    planner_c: &mut FftPlanner<f64>,
) -> Spectrum {
    let [px, py, pz] = padded;
    let pzc = pz / 2 + 1;
    let r2c = planner_r.plan_fft_forward(pz);
    let mut data = vec![Complex::new(0.0, 0.0); px * py * pzc];
    data.par_chunks_mut(pzc)
        .zip(real.par_chunks_mut(pz))
        .for_each_init(
            || r2c.make_scratch_vec(),
            |scratch, (out, line)| {
                r2c.process_with_scratch(line, out, scratch)
                    .expect("sizes match the plan");
            },
        );
    let mut s = Spectrum {
        shape: [px, py, pzc],
        data,
    };
    transform_yx(&mut s, planner_c, false);
    s
}

/// Complex FFTs along y then x (strided axes), in place.
fn transform_yx(s: &mut Spectrum, planner: &mut FftPlanner<f64>, inverse: bool) {
    let [px, py, pzc] = s.shape;
    let fy = if inverse {
        planner.plan_fft_inverse(py)
    } else {
        planner.plan_fft_forward(py)
    };
    let fx = if inverse {
        planner.plan_fft_inverse(px)
    } else {
        planner.plan_fft_forward(px)
    };
    // Along y: for each x slab, gather the columns.
    s.data.par_chunks_mut(py * pzc).for_each(|slab| {
        let mut line = vec![Complex::new(0.0, 0.0); py];
        let mut scratch = vec![Complex::new(0.0, 0.0); fy.get_inplace_scratch_len()];
        for z in 0..pzc {
            for y in 0..py {
                line[y] = slab[y * pzc + z];
            }
            fy.process_with_scratch(&mut line, &mut scratch);
            for y in 0..py {
                slab[y * pzc + z] = line[y];
            }
        }
    });
    // Along x: transpose to (py·pzc, px) so that x is contiguous, transform, transpose back.
    let stride = py * pzc;
    let mut t = vec![Complex::new(0.0, 0.0); px * stride];
    let data = &s.data;
    t.par_chunks_mut(px).enumerate().for_each(|(c, line)| {
        for (x, l) in line.iter_mut().enumerate() {
            *l = data[x * stride + c];
        }
    });
    t.par_chunks_mut(px).for_each_init(
        || vec![Complex::new(0.0, 0.0); fx.get_inplace_scratch_len()],
        |scratch, line| fx.process_with_scratch(line, scratch),
    );
    s.data
        .par_chunks_mut(stride)
        .enumerate()
        .for_each(|(x, slab)| {
            for (c, v) in slab.iter_mut().enumerate() {
                *v = t[c * px + x];
            }
        });
}

/// `n` zeros written out now. `vec![0.0; n]` takes lazily zeroed pages from the system, and
/// the real FFT, which works in its input, would then fault on each of them with a copy and
/// a TLB flush on every core: with two threads that was half the convolution's time.
fn zeroed_written(n: usize) -> Vec<f64> {
    let mut v = Vec::with_capacity(n);
    v.resize(n, 0.0);
    v
}

/// FFT convolution in `f64` on a grid zero-padded to 2·3·5-smooth sizes.
pub fn convolve_fft(input: &Grid<f32>, kernel: &Kernel3) -> Grid<f32> {
    let spec = *input.spec();
    let shape = spec.shape();
    let [nx, ny, nz] = shape;
    let radius = kernel.radius();
    let padded = padded_shape(shape, radius);
    let [px, py, pz] = padded;
    let mut planner_r = RealFftPlanner::<f64>::new();
    let mut planner_c = FftPlanner::<f64>::new();

    let mut a = zeroed_written(px * py * pz);
    let src = input.as_slice();
    for x in 0..nx {
        for y in 0..ny {
            let o = (x * py + y) * pz;
            let s = (x * ny + y) * nz;
            for z in 0..nz {
                a[o + z] = src[s + z] as f64;
            }
        }
    }
    let mut b = zeroed_written(px * py * pz);
    for (dx, dy, dz, w) in kernel.taps() {
        let i = |d: i64, p: usize| d.rem_euclid(p as i64) as usize;
        b[(i(dx, px) * py + i(dy, py)) * pz + i(dz, pz)] += w as f64;
    }
    let mut fa = forward(&mut a, padded, &mut planner_r, &mut planner_c);
    let fb = forward(&mut b, padded, &mut planner_r, &mut planner_c);
    fa.data
        .par_iter_mut()
        .zip(&fb.data)
        .for_each(|(x, y)| *x *= *y);
    transform_yx(&mut fa, &mut planner_c, true);
    let c2r = planner_r.plan_fft_inverse(pz);
    let pzc = pz / 2 + 1;
    let mut real = vec![0f64; px * py * pz];
    real.par_chunks_mut(pz)
        .zip(fa.data.par_chunks_mut(pzc))
        .for_each_init(
            || c2r.make_scratch_vec(),
            |scratch, (out, line)| {
                // The DC and Nyquist bins of a real signal's spectrum are real; rounding leaves a
                // tiny imaginary part that realfft rejects.
                line[0].im = 0.0;
                if pz % 2 == 0 {
                    line[pzc - 1].im = 0.0;
                }
                c2r.process_with_scratch(line, out, scratch)
                    .expect("sizes match the plan");
            },
        );
    let scale = 1.0 / (px * py * pz) as f64;
    let mut out = vec![0f32; spec.len()];
    for x in 0..nx {
        for y in 0..ny {
            let o = (x * ny + y) * nz;
            let s = (x * py + y) * pz;
            for z in 0..nz {
                out[o + z] = (real[s + z] * scale) as f32;
            }
        }
    }
    Grid::from_vec(spec, out).expect("same shape")
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grid::GridSpec;

    fn pseudo_random_grid(shape: [usize; 3], seed: u64) -> Grid<f32> {
        let spec = GridSpec::new([0.0; 3], 0.025, shape).unwrap();
        let mut s = seed;
        let data = (0..spec.len())
            .map(|_| {
                s = s
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                ((s >> 33) as f32 / (1u64 << 31) as f32) - 0.3
            })
            .collect();
        Grid::from_vec(spec, data).unwrap()
    }

    /// The definition, written as plainly as possible.
    fn reference(input: &Grid<f32>, k: &Kernel3) -> Vec<f64> {
        let [nx, ny, nz] = input.spec().shape();
        let r = k.radius().map(|x| x as i64);
        let mut out = vec![0f64; nx * ny * nz];
        for x in 0..nx as i64 {
            for y in 0..ny as i64 {
                for z in 0..nz as i64 {
                    let mut acc = 0.0;
                    for dx in -r[0]..=r[0] {
                        for dy in -r[1]..=r[1] {
                            for dz in -r[2]..=r[2] {
                                let (sx, sy, sz) = (x - dx, y - dy, z - dz);
                                if sx < 0
                                    || sy < 0
                                    || sz < 0
                                    || sx >= nx as i64
                                    || sy >= ny as i64
                                    || sz >= nz as i64
                                {
                                    continue;
                                }
                                acc += k.at(dx, dy, dz) as f64
                                    * input.as_slice()
                                        [((sx * ny as i64 + sy) * nz as i64 + sz) as usize]
                                        as f64;
                            }
                        }
                    }
                    out[((x * ny as i64 + y) * nz as i64 + z) as usize] = acc;
                }
            }
        }
        out
    }

    fn max_rel_err(a: &[f32], b: &[f64]) -> f64 {
        let scale = b.iter().fold(0f64, |m, x| m.max(x.abs())).max(1e-30);
        a.iter()
            .zip(b)
            .map(|(x, y)| (*x as f64 - y).abs())
            .fold(0.0, f64::max)
            / scale
    }

    #[test]
    fn direct_and_fft_match_the_definition() {
        // An asymmetric kernel catches a flipped (correlation instead of convolution) index.
        let k = Kernel3::from_fn([2, 1, 3], |dx, dy, dz| {
            (1 + dx + 2 * dy * dy + 3 * dz) as f32 * 0.1
        });
        for (shape, seed) in [
            ([7, 5, 9], 1),
            ([12, 3, 4], 2),
            ([1, 1, 1], 3),
            ([9, 8, 13], 4),
        ] {
            let g = pseudo_random_grid(shape, seed);
            let want = reference(&g, &k);
            let d = convolve_direct(&g, &k);
            let f = convolve_fft(&g, &k);
            assert!(max_rel_err(d.as_slice(), &want) < 1e-6, "direct {shape:?}");
            assert!(max_rel_err(f.as_slice(), &want) < 1e-6, "fft {shape:?}");
        }
    }

    #[test]
    fn smooth_sizes_have_small_factors() {
        assert_eq!(smooth_size(7), 8);
        assert_eq!(smooth_size(31), 32);
        assert_eq!(smooth_size(49), 50);
        assert_eq!(smooth_size(1), 1);
    }
}
