//! Filling the small holes of a depth frame that lie inside one surface.
//!
//! Stereo depth cameras (RealSense D4xx) lose small patches of depth on dark, shiny or oblique
//! surfaces. A hole inside an item's top, with the band around it where surface normals cannot
//! be measured, can cut a narrow item in two. [`fill_surface_holes`] fills such a hole when it
//! is enclosed (a 4-connected patch of pixels without a reading, not touching the image
//! border), small (at most `max_area_m2` square metres of pixel footprints at the depth of its
//! rim) and its rim lies on one plane: the plane `1/z = α + β·u + γ·v` (a plane in 3D is affine
//! in inverse depth over the image) fitted to the rim's pixels by least squares leaves depth
//! residuals of at most 0.3 times the depth-jump limit `max(jump_m, jump_ratio · z̄)` metres in
//! RMS and at most 1 times it at the worst pixel (`z̄` the rim's mean depth, metres). A hole across an occluding edge has a rim on two
//! surfaces and stays a hole. Filled pixels get the plane's depth.
//!
//! Depth is camera-frame z in metres, 0 = no reading; the image is row-major `(v, u)`. Every
//! threshold is metric, so the same scene at another resolution fills the same holes.

use super::segment::pixel_area_m2;
use crate::geometry::Intrinsics;
use crate::image::DepthImage;

/// The largest RMS residual of a hole's rim about its plane, as a fraction of the jump limit.
const RIM_RMS_FRACTION: f64 = 0.3;

/// `depth` with its small enclosed holes on one surface filled (see the module docs).
/// `max_area_m2 ≤ 0` fills nothing.
pub fn fill_surface_holes(
    depth: &DepthImage,
    k: &Intrinsics,
    max_area_m2: f64,
    jump_m: f64,
    jump_ratio: f64,
) -> DepthImage {
    let (w, h) = (depth.width(), depth.height());
    let mut out = depth.clone();
    if max_area_m2.is_nan() || max_area_m2 <= 0.0 || w < 3 || h < 3 {
        return out;
    }
    let d = depth.as_slice();
    let valid = |i: usize| DepthImage::is_valid(d[i]);
    // 0 = unvisited; holes get their own stamp, rims the same stamp to deduplicate.
    let mut seen = vec![0u32; w * h];
    let mut rim_stamp = vec![0u32; w * h];
    let mut stack = Vec::new();
    let mut hole = Vec::new();
    let mut rim = Vec::new();
    let mut stamp = 0u32;
    for start in 0..w * h {
        if valid(start) || seen[start] != 0 {
            continue;
        }
        stamp += 1;
        hole.clear();
        rim.clear();
        let mut enclosed = true;
        seen[start] = stamp;
        stack.push(start);
        while let Some(i) = stack.pop() {
            hole.push(i);
            let (u, v) = (i % w, i / w);
            if u == 0 || v == 0 || u + 1 == w || v + 1 == h {
                enclosed = false;
            }
            let neighbours = [
                (u > 0).then(|| i - 1),
                (u + 1 < w).then(|| i + 1),
                (v > 0).then(|| i - w),
                (v + 1 < h).then(|| i + w),
            ];
            for j in neighbours.into_iter().flatten() {
                if valid(j) {
                    if rim_stamp[j] != stamp {
                        rim_stamp[j] = stamp;
                        rim.push(j);
                    }
                } else if seen[j] == 0 {
                    seen[j] = stamp;
                    stack.push(j);
                }
            }
        }
        if !enclosed || rim.len() < 4 {
            continue;
        }
        let z_mean = rim.iter().map(|&j| d[j] as f64).sum::<f64>() / rim.len() as f64;
        if hole.len() as f64 * pixel_area_m2(z_mean as f32, k) > max_area_m2 {
            continue;
        }
        let Some(plane) = fit_inverse_depth_plane(&rim, d, w) else {
            continue;
        };
        let limit = jump_m.max(jump_ratio * z_mean);
        let mut sum_sq = 0.0;
        let mut worst = 0.0f64;
        for &j in &rim {
            let r = d[j] as f64 - plane.depth_at(j % w, j / w);
            sum_sq += r * r;
            worst = worst.max(r.abs());
        }
        let rms = (sum_sq / rim.len() as f64).sqrt();
        if !(rms <= RIM_RMS_FRACTION * limit && worst <= limit) {
            continue;
        }
        let data = out.as_mut_slice();
        for &i in &hole {
            let z = plane.depth_at(i % w, i / w);
            if z.is_finite() && z > 0.0 {
                data[i] = z as f32;
            }
        }
    }
    out
}

/// `1/z = a + b·u + c·v` over pixel coordinates.
struct InversePlane {
    a: f64,
    b: f64,
    c: f64,
}

impl InversePlane {
    fn depth_at(&self, u: usize, v: usize) -> f64 {
        1.0 / (self.a + self.b * u as f64 + self.c * v as f64)
    }
}

/// The least-squares inverse-depth plane through the pixels `rim` of `d` (row-major, width `w`),
/// centred on their mean pixel for conditioning; `None` when degenerate (collinear pixels).
fn fit_inverse_depth_plane(rim: &[usize], d: &[f32], w: usize) -> Option<InversePlane> {
    let n = rim.len() as f64;
    let (mu, mv) = rim.iter().fold((0.0, 0.0), |(a, b), &j| {
        (a + (j % w) as f64 / n, b + (j / w) as f64 / n)
    });
    let (mut suu, mut suv, mut svv, mut s1, mut su1, mut sv1) = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0);
    for &j in rim {
        let (u, v) = ((j % w) as f64 - mu, (j / w) as f64 - mv);
        let y = 1.0 / d[j] as f64;
        suu += u * u;
        suv += u * v;
        svv += v * v;
        s1 += y;
        su1 += u * y;
        sv1 += v * y;
    }
    // With centred coordinates the intercept decouples: a = mean(y); [suu suv; suv svv]·[b c] =
    // [su1 sv1].
    let det = suu * svv - suv * suv;
    if det.abs() < 1e-9 * (suu * svv).max(1e-12) {
        return None;
    }
    let b = (su1 * svv - sv1 * suv) / det;
    let c = (sv1 * suu - su1 * suv) / det;
    let a = s1 / n - b * mu - c * mv;
    Some(InversePlane { a, b, c })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn k() -> Intrinsics {
        Intrinsics::d415_default()
    }

    /// A tilted plane: depth 0.6 m at the centre, rising 0.1 mm per column.
    fn tilted() -> DepthImage {
        let (w, h) = (640, 480);
        let data = (0..w * h)
            .map(|i| {
                let u = (i % w) as f64;
                (0.6 + 0.0001 * (u - 320.0)) as f32
            })
            .collect();
        DepthImage::new(w, h, data).unwrap()
    }

    fn punch(d: &mut DepthImage, cu: usize, cv: usize, r: usize) {
        for v in cv - r..=cv + r {
            for u in cu - r..=cu + r {
                if (u as i64 - cu as i64).pow(2) + (v as i64 - cv as i64).pow(2) <= (r * r) as i64 {
                    d.set(u, v, 0.0);
                }
            }
        }
    }

    #[test]
    fn a_small_hole_inside_a_surface_is_filled_with_the_surface() {
        let clean = tilted();
        let mut d = clean.clone();
        punch(&mut d, 200, 200, 6);
        let f = fill_surface_holes(&d, &k(), 3e-4, 0.01, 0.015);
        for v in 190..=210 {
            for u in 190..=210 {
                assert!((f.at(u, v) - clean.at(u, v)).abs() < 1e-5, "{u} {v}");
            }
        }
    }

    #[test]
    fn large_holes_border_holes_and_holes_across_an_edge_stay_holes() {
        // Large: a 15 px radius hole at 0.6 m is about 7e-4 m².
        let mut d = tilted();
        punch(&mut d, 300, 300, 15);
        let f = fill_surface_holes(&d, &k(), 3e-4, 0.01, 0.015);
        assert_eq!(f.at(300, 300), 0.0);
        // On the image border.
        let mut d = tilted();
        punch(&mut d, 5, 100, 5);
        let f = fill_surface_holes(&d, &k(), 3e-4, 0.01, 0.015);
        assert_eq!(f.at(5, 100), 0.0);
        // Across a 3 cm step (an item's edge): its rim lies on two surfaces.
        let mut d = tilted();
        for v in 0..480 {
            for u in 400..640 {
                d.set(u, v, d.at(u, v) - 0.03);
            }
        }
        punch(&mut d, 400, 200, 6);
        let f = fill_surface_holes(&d, &k(), 3e-4, 0.01, 0.015);
        assert_eq!(f.at(400, 200), 0.0);
        // Nothing to do with the filling off.
        let mut d = tilted();
        punch(&mut d, 200, 200, 3);
        assert_eq!(fill_surface_holes(&d, &k(), 0.0, 0.01, 0.015), d);
    }
}
