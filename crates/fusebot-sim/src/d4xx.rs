//! The D4xx-class depth effects of a dressed scene (`[dressing] sensor = "d4xx"`), applied
//! after the basic model of [`crate::sensor`] to its depth image:
//!
//! 1. **flying pixels**: a pixel at a depth discontinuity of the noise-free render (a
//!    4-neighbour's depth differs by more than `camera.edge_threshold_m`) that still reads
//!    becomes, with probability `flying_pixel_fraction`, a point between the foreground and the
//!    background: `z_near + t · (z_far − z_near)`, `t` uniform in [0, 1], `z_near`/`z_far` the
//!    nearest and farthest depths among it and its 4-neighbours (stereo matching windows
//!    straddling an edge do this);
//! 2. **disparity quantization**: depth is `f · baseline / d` for a disparity `d` in pixels
//!    quantized to steps of `subpixel_px`, so the depth step grows as
//!    `z² · subpixel_px / (f · baseline)` (`f` = fx of the frame, pixels; 1.2 mm at 0.7 m for
//!    the defaults at 640×480);
//! 3. **holes**: discs of no reading, their centres drawn per square metre of surface
//!    (`hole_density_per_m2`, scaled up on dark surfaces, oblique surfaces and at edges), their
//!    radii uniform in [0, `hole_radius_m`] metres on the surface, so that the same scene at
//!    another resolution has the same holes in metric terms.
//!
//! Depth is camera-frame z in metres, 0 = no reading. Randomness comes from the caller's stream
//! (the simulator's dressing stream, so a scene without dressing never draws from it); one
//! frame is one sequential pass, deterministic per seed.

use crate::render::Raster;
use crate::scenario::{SpecError, bad};
use crate::sensor::TABLE_RGB;
use fusebot_core::{DepthImage, Intrinsics};
use rand::Rng;
use serde::{Deserialize, Serialize};

/// Settings of the D4xx-class model (`[dressing.d4xx]`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct D4xxSpec {
    /// Stereo baseline, metres (D415: 0.055).
    pub baseline_m: f64,
    /// Disparity quantization step, pixels (the stereo matcher's subpixel resolution).
    pub subpixel_px: f64,
    /// Probability that an edge pixel which reads is a flying pixel, in [0, 1].
    pub flying_pixel_fraction: f64,
    /// Hole centres per square metre of surface facing the camera, before the gains.
    pub hole_density_per_m2: f64,
    /// Largest hole radius on the surface, metres.
    pub hole_radius_m: f64,
    /// Extra hole density on dark surfaces: × (1 + gain · (1 − luminance)²), luminance in [0, 1].
    pub dark_gain: f64,
    /// Extra hole density on oblique surfaces: × (1 + gain · (1 − cos incidence)).
    pub oblique_gain: f64,
    /// Extra hole density at depth discontinuities: × (1 + gain).
    pub edge_gain: f64,
}

impl Default for D4xxSpec {
    fn default() -> Self {
        Self {
            baseline_m: 0.055,
            subpixel_px: 0.08,
            flying_pixel_fraction: 0.5,
            hole_density_per_m2: 150.0,
            hole_radius_m: 0.008,
            dark_gain: 4.0,
            oblique_gain: 6.0,
            edge_gain: 6.0,
        }
    }
}

impl D4xxSpec {
    /// Checks the ranges; `field` in the error is relative to `[dressing.d4xx]`.
    pub fn validate(&self) -> Result<(), SpecError> {
        if !(self.baseline_m > 0.0) {
            return Err(bad("baseline_m", self.baseline_m, "must be > 0 m"));
        }
        if !(self.subpixel_px >= 0.0 && self.subpixel_px <= 1.0) {
            return Err(bad("subpixel_px", self.subpixel_px, "must be in [0, 1] px"));
        }
        if !(0.0..=1.0).contains(&self.flying_pixel_fraction) {
            return Err(bad(
                "flying_pixel_fraction",
                self.flying_pixel_fraction,
                "must be in [0, 1]",
            ));
        }
        for (name, v) in [
            ("hole_density_per_m2", self.hole_density_per_m2),
            ("hole_radius_m", self.hole_radius_m),
            ("dark_gain", self.dark_gain),
            ("oblique_gain", self.oblique_gain),
            ("edge_gain", self.edge_gain),
        ] {
            if !(v >= 0.0 && v.is_finite()) {
                return Err(bad(name, v, "must be finite and ≥ 0"));
            }
        }
        if self.hole_radius_m > 0.05 {
            return Err(bad("hole_radius_m", self.hole_radius_m, "must be ≤ 0.05 m"));
        }
        Ok(())
    }

    /// The depth step of the quantization at `z` metres for focal length `fx` pixels, metres.
    pub fn depth_step_m(&self, z: f64, fx: f64) -> f64 {
        z * z * self.subpixel_px / (fx * self.baseline_m)
    }
}

/// Applies the D4xx effects to `depth` (the basic model's output for `raster`), in place.
/// `palette[id]` is instance `id`'s base colour (for dark surfaces), `edge_threshold_m` the
/// camera's edge threshold, `k` the frame's intrinsics.
pub fn apply_d4xx<R: Rng + ?Sized>(
    raster: &Raster,
    palette: &[[u8; 3]],
    spec: &D4xxSpec,
    edge_threshold_m: f64,
    k: &Intrinsics,
    depth: &mut DepthImage,
    rng: &mut R,
) {
    let (w, h) = (raster.width, raster.height);
    let clean = &raster.depth;
    let thr = edge_threshold_m as f32;
    let out = depth.as_mut_slice();
    let fb = k.fx * spec.baseline_m;
    let neighbours = |i: usize| {
        let (u, v) = (i % w, i / w);
        [
            (u > 0).then(|| i - 1),
            (u + 1 < w).then(|| i + 1),
            (v > 0).then(|| i - w),
            (v + 1 < h).then(|| i + w),
        ]
    };
    let is_edge = |i: usize| {
        let z = clean[i];
        neighbours(i)
            .into_iter()
            .flatten()
            .any(|j| clean[j] <= 0.0 || (clean[j] - z).abs() > thr)
    };
    let mut seeds = Vec::new();
    for i in 0..w * h {
        let z = clean[i];
        if z <= 0.0 {
            continue;
        }
        let edge = is_edge(i);
        // 1. Flying pixels.
        if edge && out[i] > 0.0 && rng.random::<f64>() < spec.flying_pixel_fraction {
            let (mut near, mut far) = (z, z);
            for j in neighbours(i).into_iter().flatten() {
                if clean[j] > 0.0 {
                    near = near.min(clean[j]);
                    far = far.max(clean[j]);
                }
            }
            out[i] = near + rng.random::<f32>() * (far - near);
        }
        // 2. Quantization of the disparity.
        if out[i] > 0.0 && spec.subpixel_px > 0.0 {
            let d = fb / out[i] as f64;
            let q = (d / spec.subpixel_px).round().max(1.0) * spec.subpixel_px;
            out[i] = (fb / q) as f32;
        }
        // 3. Hole centres, per square metre of surface.
        let base = palette
            .get(raster.id[i] as usize)
            .copied()
            .unwrap_or(TABLE_RGB);
        let lum = (0.299 * base[0] as f64 + 0.587 * base[1] as f64 + 0.114 * base[2] as f64)
            / 255.0
            * raster.shade[i] as f64;
        let cos_inc = incidence_cos(clean, w, h, i, k, thr).unwrap_or(1.0);
        let mut gain = (1.0 + spec.dark_gain * (1.0 - lum.clamp(0.0, 1.0)).powi(2))
            * (1.0 + spec.oblique_gain * (1.0 - cos_inc));
        if edge {
            gain *= 1.0 + spec.edge_gain;
        }
        let area = (z as f64 / k.fx) * (z as f64 / k.fy);
        let p = spec.hole_density_per_m2 * area * gain;
        if p > 0.0 && rng.random::<f64>() < p {
            let r_m = rng.random::<f64>() * spec.hole_radius_m;
            seeds.push((i, r_m * 0.5 * (k.fx + k.fy) / z as f64));
        }
    }
    for (i, r) in seeds {
        let (cu, cv) = ((i % w) as i64, (i / w) as i64);
        let ri = r.floor() as i64;
        for v in (cv - ri).max(0)..=(cv + ri).min(h as i64 - 1) {
            for u in (cu - ri).max(0)..=(cu + ri).min(w as i64 - 1) {
                let (du, dv) = ((u - cu) as f64, (v - cv) as f64);
                if du * du + dv * dv <= r * r {
                    out[v as usize * w + u as usize] = 0.0;
                }
            }
        }
    }
}

/// |cos| of the angle between pixel `i`'s viewing ray and its surface normal in the noise-free
/// depth `clean` (central differences over one pixel); `None` at an edge or the image border.
fn incidence_cos(
    clean: &[f32],
    w: usize,
    h: usize,
    i: usize,
    k: &Intrinsics,
    thr: f32,
) -> Option<f64> {
    let (u, v) = (i % w, i / w);
    if u == 0 || v == 0 || u + 1 >= w || v + 1 >= h {
        return None;
    }
    let z = clean[i];
    let point = |j: usize| -> Option<[f64; 3]> {
        let zj = clean[j];
        if zj <= 0.0 || (zj - z).abs() > thr {
            return None;
        }
        let (uj, vj) = ((j % w) as f64, (j / w) as f64);
        let zj = zj as f64;
        Some([(uj - k.ppx) / k.fx * zj, (vj - k.ppy) / k.fy * zj, zj])
    };
    let (l, r, t, b) = (point(i - 1)?, point(i + 1)?, point(i - w)?, point(i + w)?);
    let dx = [r[0] - l[0], r[1] - l[1], r[2] - l[2]];
    let dy = [b[0] - t[0], b[1] - t[1], b[2] - t[2]];
    let n = [
        dx[1] * dy[2] - dx[2] * dy[1],
        dx[2] * dy[0] - dx[0] * dy[2],
        dx[0] * dy[1] - dx[1] * dy[0],
    ];
    let ray = [(u as f64 - k.ppx) / k.fx, (v as f64 - k.ppy) / k.fy, 1.0];
    let dot: f64 = (0..3).map(|c| n[c] * ray[c]).sum();
    let len =
        (n.iter().map(|x| x * x).sum::<f64>() * ray.iter().map(|x| x * x).sum::<f64>()).sqrt();
    (len > 0.0).then(|| (dot / len).abs())
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    /// A 0.6 m plane with a 0.5 m square in its right half (id 1).
    fn step_raster(w: usize, h: usize) -> Raster {
        let mut depth = vec![0.6f32; w * h];
        let mut id = vec![0u16; w * h];
        for v in 0..h {
            for u in w / 2..w {
                depth[v * w + u] = 0.5;
                id[v * w + u] = 1;
            }
        }
        Raster {
            width: w,
            height: h,
            depth,
            id,
            shade: vec![1.0; w * h],
        }
    }

    fn run(raster: &Raster, spec: &D4xxSpec, seed: u64) -> DepthImage {
        let k = Intrinsics::pinhole(raster.width, raster.height, 615.0, 615.0, 319.5, 239.5);
        let mut d = DepthImage::new(raster.width, raster.height, raster.depth.clone()).unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        apply_d4xx(
            raster,
            &[TABLE_RGB, [40, 40, 40]],
            spec,
            0.02,
            &k,
            &mut d,
            &mut rng,
        );
        d
    }

    #[test]
    fn depths_are_quantized_in_disparity_steps() {
        let spec = D4xxSpec {
            hole_density_per_m2: 0.0,
            flying_pixel_fraction: 0.0,
            ..Default::default()
        };
        let mut r = step_raster(64, 48);
        // A slanted plane: every depth between 0.55 and 0.75 m.
        for (i, z) in r.depth.iter_mut().enumerate() {
            *z = 0.55 + 0.2 * (i as f32 / (64.0 * 48.0));
        }
        r.id.fill(0);
        let d = run(&r, &spec, 3);
        let fb = 615.0 * 0.055;
        let mut distinct = std::collections::BTreeSet::new();
        for (&z, &clean) in d.as_slice().iter().zip(&r.depth) {
            let steps = fb / z as f64 / spec.subpixel_px;
            assert!(
                (steps - steps.round()).abs() < 1e-3,
                "{z} is not on a disparity step"
            );
            let step = spec.depth_step_m(clean as f64, 615.0);
            assert!(
                (z - clean).abs() as f64 <= 0.51 * step + 1e-6,
                "{z} vs {clean}"
            );
            distinct.insert((z * 1e6) as i64);
        }
        // The disparity spans 33.825/0.75 to 33.825/0.55 px: 205 steps of 0.08 px, far fewer
        // levels than the 3072 pixels.
        assert!(distinct.len() <= 206, "{}", distinct.len());
    }

    #[test]
    fn edges_get_flying_pixels_between_foreground_and_background() {
        let spec = D4xxSpec {
            hole_density_per_m2: 0.0,
            subpixel_px: 0.0,
            flying_pixel_fraction: 1.0,
            ..Default::default()
        };
        let r = step_raster(64, 48);
        let d = run(&r, &spec, 4);
        let mut between = 0;
        for v in 1..47 {
            for u in [31, 32] {
                let z = d.at(u, v);
                assert!((0.5..=0.6).contains(&z), "{z}");
                between += (z > 0.505 && z < 0.595) as usize;
            }
            // Away from the edge, untouched.
            assert_eq!(d.at(10, v), 0.6);
            assert_eq!(d.at(50, v), 0.5);
        }
        assert!(between > 60, "{between} of 92 edge pixels in between");
    }

    #[test]
    fn holes_are_deterministic_per_seed_and_denser_on_dark_surfaces() {
        let spec = D4xxSpec {
            hole_density_per_m2: 400.0,
            edge_gain: 0.0,
            ..Default::default()
        };
        let r = step_raster(640, 480);
        let a = run(&r, &spec, 5);
        assert_eq!(a, run(&r, &spec, 5));
        assert_ne!(a, run(&r, &spec, 6));
        let holes = |half: std::ops::Range<usize>| {
            (0..480)
                .flat_map(|v| half.clone().map(move |u| (u, v)))
                .filter(|&(u, v)| a.at(u, v) == 0.0)
                .count()
        };
        // Left: the light table (luminance 0.74) at 0.6 m; right: a dark item (0.16) at 0.5 m,
        // whose pixels cover less surface each.
        let (light, dark) = (holes(0..320), holes(320..640));
        assert!(light > 0, "no holes at all");
        assert!(dark > 2 * light, "dark {dark} vs light {light}");
    }
}
