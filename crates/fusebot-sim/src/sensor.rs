//! The D415-like sensor model applied to a noise-free [`Raster`]: depth noise growing with z²,
//! dropouts at depth discontinuities and at random, a range limit; colours shaded per object with
//! additive noise.

use crate::render::Raster;
use crate::scenario::CameraSpec;
use fusebot_core::{DepthImage, Intrinsics, RgbImage};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use rayon::prelude::*;

/// Colour of the table top (8-bit RGB).
pub const TABLE_RGB: [u8; 3] = [196, 186, 168];

/// The D415-like camera mode of `width × height` pixels: fx = fy = 615 · height / 480 (the
/// colour camera's 615 px at 640×480, 922.5 px at 1280×720, 1383.75 px at 1920×1080), the
/// principal point at the image centre. At 640×480 it is [`Intrinsics::d415_default`].
pub fn d4xx_intrinsics(width: usize, height: usize) -> Intrinsics {
    let f = 615.0 * height as f64 / 480.0;
    Intrinsics::pinhole(
        width,
        height,
        f,
        f,
        (width as f64 - 1.0) / 2.0,
        (height as f64 - 1.0) / 2.0,
    )
}

/// Rows per band of the sensor model; each band draws from its own stream.
const BAND_ROWS: usize = 32;

/// Turns a raster into the camera's depth (metres, 0 = no reading) and colour images.
/// `palette[id]` is the base colour of instance `id` (`palette[0]` the table's). One `u64` is
/// drawn from `rng`; row bands then use their own ChaCha streams seeded from it, in parallel, so
/// the result does not depend on the number of threads.
pub fn apply_sensor<R: Rng + ?Sized>(
    raster: &Raster,
    palette: &[[u8; 3]],
    spec: &CameraSpec,
    rng: &mut R,
) -> (DepthImage, RgbImage) {
    let (w, h) = (raster.width, raster.height);
    let frame_seed: u64 = rng.random();
    let mut depth = vec![0.0f32; w * h];
    let mut rgb = vec![0u8; 3 * w * h];
    depth
        .par_chunks_mut(BAND_ROWS * w)
        .zip(rgb.par_chunks_mut(3 * BAND_ROWS * w))
        .enumerate()
        .for_each(|(band, (d, c))| {
            let mut rng = ChaCha8Rng::seed_from_u64(
                frame_seed ^ (band as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15),
            );
            sensor_band(raster, palette, spec, band * BAND_ROWS, d, c, &mut rng);
        });
    (
        DepthImage::new(w, h, depth).expect("sizes match"),
        RgbImage::new(w, h, rgb).expect("sizes match"),
    )
}

fn sensor_band(
    raster: &Raster,
    palette: &[[u8; 3]],
    spec: &CameraSpec,
    v0: usize,
    depth: &mut [f32],
    rgb: &mut [u8],
    rng: &mut ChaCha8Rng,
) {
    let (w, h) = (raster.width, raster.height);
    let rows = depth.len() / w;
    let clean = &raster.depth;
    let thr = spec.edge_threshold_m as f32;
    let k = spec.depth_noise_per_m2 as f32;
    let max_range = spec.max_range_m as f32;
    let cn = spec.color_noise as f32;
    for r in 0..rows {
        let v = v0 + r;
        for u in 0..w {
            let i = v * w + u;
            let o = r * w + u;
            let z = clean[i];
            if z <= 0.0 {
                continue;
            }
            let differs = |j: usize| {
                let zj = clean[j];
                zj <= 0.0 || (zj - z).abs() > thr
            };
            let edge = (u > 0 && differs(i - 1))
                || (u + 1 < w && differs(i + 1))
                || (v > 0 && differs(i - w))
                || (v + 1 < h && differs(i + w));
            let p_drop = if edge {
                spec.edge_dropout
            } else {
                spec.random_dropout
            };
            let dropped = p_drop > 0.0 && rng.random::<f64>() < p_drop;
            if !dropped {
                let n: f32 = StandardNormal.sample(rng);
                let zn = z + k * z * z * n;
                if zn > 0.0 && zn <= max_range {
                    depth[o] = zn;
                }
            }
            let base = palette
                .get(raster.id[i] as usize)
                .copied()
                .unwrap_or(TABLE_RGB);
            let s = raster.shade[i];
            let n: f32 = if cn > 0.0 {
                cn * irwin_hall_normal(rng.random::<u32>())
            } else {
                0.0
            };
            for ch in 0..3 {
                rgb[3 * o + ch] = round_to_u8(base[ch] as f32 * s + n);
            }
        }
    }
}

/// `x.round().clamp(0.0, 255.0) as u8` (halves away from zero, NaN to 0) without the
/// library's `round`: below 0.5 the result is 0, from 255 on it is 255, and between them
/// `x − trunc(x)` is exact.
#[inline]
fn round_to_u8(x: f32) -> u8 {
    if x.is_nan() || x < 0.5 {
        return 0;
    }
    if x >= 255.0 {
        return 255;
    }
    let t = x as u32;
    (t + u32::from(x - t as f32 >= 0.5)) as u8
}

/// An approximately standard normal value from 32 random bits: the sum of four uniform bytes
/// (Irwin–Hall, mean 2, variance 1/3), centred and scaled. Good enough for colour noise and
/// much cheaper than an exact normal.
fn irwin_hall_normal(bits: u32) -> f32 {
    let b = bits.to_le_bytes();
    let sum: f32 = b.iter().map(|&x| (x as f32 + 0.5) / 256.0).sum();
    (sum - 2.0) * 3.0f32.sqrt()
}

/// An HSV colour (hue in degrees, saturation and value in `[0, 1]`) as 8-bit RGB.
pub fn hsv_to_rgb(hue_deg: f64, s: f64, v: f64) -> [u8; 3] {
    let c = v * s;
    let hp = (hue_deg.rem_euclid(360.0)) / 60.0;
    let x = c * (1.0 - (hp % 2.0 - 1.0).abs());
    let (r, g, b) = match hp as u32 {
        0 => (c, x, 0.0),
        1 => (x, c, 0.0),
        2 => (0.0, c, x),
        3 => (0.0, x, c),
        4 => (x, 0.0, c),
        _ => (c, 0.0, x),
    };
    let m = v - c;
    [r, g, b].map(|t| ((t + m) * 255.0).round().clamp(0.0, 255.0) as u8)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn colour_rounding_is_the_librarys() {
        let mut xs = vec![f32::NAN, f32::INFINITY, f32::NEG_INFINITY, -1e9, 1e9, -0.0];
        for k in -4..=1100 {
            let x = k as f32 * 0.25;
            xs.extend([x, x.next_up(), x.next_down()]);
        }
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        xs.extend((0..100_000).map(|_| rng.random_range(-20.0f32..300.0)));
        for x in xs {
            assert_eq!(round_to_u8(x), x.round().clamp(0.0, 255.0) as u8, "{x}");
        }
    }

    fn flat(z: f32, w: usize, h: usize) -> Raster {
        Raster {
            width: w,
            height: h,
            depth: vec![z; w * h],
            id: vec![0; w * h],
            shade: vec![1.0; w * h],
        }
    }

    #[test]
    fn the_640_by_480_mode_is_the_default_camera() {
        assert_eq!(d4xx_intrinsics(640, 480), Intrinsics::d415_default());
        let k = d4xx_intrinsics(1280, 720);
        assert_eq!((k.fx, k.ppx, k.ppy), (922.5, 639.5, 359.5));
    }

    #[test]
    fn depth_noise_grows_with_z_squared() {
        let spec = CameraSpec {
            random_dropout: 0.0,
            ..Default::default()
        };
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
        let sd = |z: f32, rng: &mut rand_chacha::ChaCha8Rng| {
            let (d, _) = apply_sensor(&flat(z, 64, 64), &[TABLE_RGB], &spec, rng);
            let inner: Vec<f32> = d.as_slice().iter().copied().filter(|x| *x > 0.0).collect();
            let m = inner.iter().sum::<f32>() / inner.len() as f32;
            (inner.iter().map(|x| (x - m).powi(2)).sum::<f32>() / inner.len() as f32).sqrt()
        };
        let (s1, s2) = (sd(0.5, &mut rng), sd(1.0, &mut rng));
        assert!((s1 / (0.0024 * 0.25) - 1.0).abs() < 0.1, "{s1}");
        assert!((s2 / s1 - 4.0).abs() < 0.5, "{s1} {s2}");
    }

    #[test]
    fn edges_drop_out_and_flat_areas_do_not() {
        let spec = CameraSpec {
            edge_dropout: 1.0,
            random_dropout: 0.0,
            ..Default::default()
        };
        let mut r = flat(0.6, 20, 10);
        for v in 0..10 {
            for u in 10..20 {
                r.depth[v * 20 + u] = 0.5;
            }
        }
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(2);
        let (d, _) = apply_sensor(&r, &[TABLE_RGB], &spec, &mut rng);
        assert_eq!(d.at(9, 5), 0.0);
        assert_eq!(d.at(10, 5), 0.0);
        assert!(d.at(5, 5) > 0.0 && d.at(15, 5) > 0.0);
    }
}
