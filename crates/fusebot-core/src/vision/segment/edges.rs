//! Step 4 of the depth segmenter: which neighbouring foreground pixels belong together
//! ([`Edges`]). Two 4-neighbours are separated where their 3D points jump apart (an occluding
//! edge, items of different heights touching) or where the surface folds at a concave crease
//! (two items meeting at the same depth), judged from the surface normals `normal_step_m`
//! beyond each of them. The crease test reads the normals as measured; what follows (seeds,
//! sides, step 7) reads them averaged over ±`normal_smooth_m` ([`smooth_normals`]).

use super::{SegmentParams, metres_to_pixels};
use crate::geometry::Intrinsics;
use rayon::prelude::*;

/// The joined-edge maps of a frame and the surface normals they were judged from; every
/// vector is row-major `(v, u)` over the `w × h` image.
pub(super) struct Edges {
    /// Unit surface normal of each pixel (world frame, towards the camera), NaN where it
    /// cannot be measured ([`normals`]), averaged over ±`normal_smooth_m` ([`smooth_normals`];
    /// the crease test used them before averaging).
    pub normals: Vec<[f32; 3]>,
    /// `right[i]`: foreground pixel `i` and its right neighbour `i + 1` belong together.
    pub right: Vec<bool>,
    /// `down[i]`: foreground pixel `i` and the pixel below it, `i + w`, belong together.
    pub down: Vec<bool>,
}

/// The edges of a frame: `points` the world points (metres, NaN without a reading), `fg` the
/// foreground, `depth` the depth image (metres), `k` its intrinsics, `(w, h)` its size.
pub(super) fn find_edges(
    points: &[[f32; 3]],
    fg: &[bool],
    depth: &[f32],
    k: &Intrinsics,
    p: &SegmentParams,
    (w, h): (usize, usize),
) -> Edges {
    // `normal_step_m` in pixels at each foreground pixel's depth.
    let steps: Vec<usize> = (0..w * h)
        .map(|i| {
            if fg[i] {
                metres_to_pixels(p.normal_step_m, depth[i], k)
            } else {
                1
            }
        })
        .collect();
    let jumps = Jumps {
        depth,
        points,
        steps: &steps,
        jump: p.depth_jump as f32,
        ratio: p.depth_jump_ratio as f32,
    };
    let raw = normals(points, fg, &steps, w, h, &jumps);
    // The crease test reads the raw normals: averaging would blunt the angle across a crease.
    let creases = Creases {
        normals: &raw,
        points,
        cos_crease: p.crease_angle.cos() as f32,
    };
    let (right, down) = join(fg, &steps, &jumps, &creases, (w, h));
    // Seeds and step 7 read the averaged ones.
    let normals = if p.normal_smooth_m > 0.0 {
        let radii: Vec<u16> = (0..w * h)
            .map(|i| {
                if fg[i] {
                    metres_to_pixels(p.normal_smooth_m, depth[i], k).min(u16::MAX as usize) as u16
                } else {
                    0
                }
            })
            .collect();
        smooth_normals(&raw, &radii, (w, h))
    } else {
        raw
    };
    Edges {
        normals,
        right,
        down,
    }
}

/// The depth-jump tests between two pixels, thresholds `max(jump, ratio · depth)` metres at the
/// nearer pixel's depth.
struct Jumps<'a> {
    depth: &'a [f32],
    points: &'a [[f32; 3]],
    /// `normal_step_m` in pixels at each pixel.
    steps: &'a [usize],
    jump: f32,
    ratio: f32,
}

impl Jumps<'_> {
    /// Along the optical axis over the `normal_step_m` of a normal's finite differences (pixel
    /// `a` the centre): a steep wall changes depth quickly but smoothly, and keeps its normal.
    fn along_axis(&self, a: usize, b: usize) -> bool {
        let (da, db) = (self.depth[a], self.depth[b]);
        (da - db).abs() > self.steps[a] as f32 * self.jump.max(self.ratio * da.min(db))
    }

    /// In 3D, for neighbours: also catches an occluding edge whose two sides happen to lie at
    /// the same depth (a wall behind a lower item's far edge) but centimetres apart.
    fn in_space(&self, a: usize, b: usize) -> bool {
        let limit = self.jump.max(self.ratio * self.depth[a].min(self.depth[b]));
        let (pa, pb) = (self.points[a], self.points[b]);
        let d2: f32 = (0..3).map(|c| (pa[c] - pb[c]) * (pa[c] - pb[c])).sum();
        d2 > limit * limit
    }
}

/// Unit surface normals (world frame, towards the camera) from central differences over
/// ±`steps[i]` pixels at each pixel `i`; NaN where a difference would cross a depth jump
/// ([`Jumps::along_axis`]), leave the foreground or the image.
fn normals(
    points: &[[f32; 3]],
    fg: &[bool],
    steps: &[usize],
    w: usize,
    h: usize,
    jumps: &Jumps<'_>,
) -> Vec<[f32; 3]> {
    let mut n = vec![[f32::NAN; 3]; w * h];
    n.par_chunks_mut(w).enumerate().for_each(|(v, row)| {
        for (u, out) in row.iter_mut().enumerate() {
            let i = v * w + u;
            if !fg[i] {
                continue;
            }
            let s = steps[i].max(1);
            if v < s || v + s >= h || u < s || u + s >= w {
                continue;
            }
            let (l, r, t, b) = (i - s, i + s, i - s * w, i + s * w);
            if [l, r, t, b]
                .iter()
                .any(|&j| !fg[j] || jumps.along_axis(i, j))
            {
                continue;
            }
            let dx: [f32; 3] = std::array::from_fn(|c| points[r][c] - points[l][c]);
            let dy: [f32; 3] = std::array::from_fn(|c| points[b][c] - points[t][c]);
            let c = [
                dx[1] * dy[2] - dx[2] * dy[1],
                dx[2] * dy[0] - dx[0] * dy[2],
                dx[0] * dy[1] - dx[1] * dy[0],
            ];
            let len = (c[0] * c[0] + c[1] * c[1] + c[2] * c[2]).sqrt();
            if len > 0.0 {
                // Orient towards the camera: with image x right and y down, dx × dy points
                // away from the camera for a surface facing it.
                *out = c.map(|x| -x / len);
            }
        }
    });
    n
}

/// The normals averaged over a window: each measurable normal becomes the normalized sum of
/// the measurable normals within `radii[i]` pixels of pixel `i` (a square window, clipped to
/// the image); NaN normals, and pixels of radius 0, are kept as they are.
///
/// One box filter per distinct radius (a frame's radii vary with depth: a few values), over the
/// rows that radius needs: running sums along each row, then a running sum of those down each
/// column.
fn smooth_normals(normals: &[[f32; 3]], radii: &[u16], (w, h): (usize, usize)) -> Vec<[f32; 3]> {
    let valid = |n: &[f32; 3]| !n[0].is_nan();
    // For each radius, the first and last row of its pixels.
    let mut bands: std::collections::BTreeMap<usize, (usize, usize)> = Default::default();
    for (i, (&r, n)) in radii.iter().zip(normals).enumerate() {
        if r > 0 && valid(n) {
            let (r, v) = (r as usize, i / w);
            let band = bands.entry(r).or_insert((v, v));
            band.1 = v;
        }
    }
    let mut out = normals.to_vec();
    // The row sums of one band at a time (its rows `top..bottom`), sized for the tallest.
    let tallest = bands
        .iter()
        .map(|(&r, &(first, last))| (last + r + 1).min(h) - first.saturating_sub(r))
        .max()
        .unwrap_or(0);
    let mut rows = vec![[0f32; 3]; tallest * w];
    let mut column = vec![[0f64; 3]; w];
    let add = |acc: &mut [f64; 3], n: &[f32; 3], sign: f64| {
        if valid(n) {
            for c in 0..3 {
                acc[c] += sign * n[c] as f64;
            }
        }
    };
    for (&r, &(first, last)) in &bands {
        // Row sums over [u − r, u + r], on the rows [first − r, last + r].
        let (top, bottom) = (first.saturating_sub(r), (last + r + 1).min(h));
        rows[..(bottom - top) * w]
            .par_chunks_mut(w)
            .enumerate()
            .for_each(|(dv, row)| {
                let line = &normals[(top + dv) * w..(top + dv + 1) * w];
                let mut acc = [0f64; 3];
                for n in &line[..r.min(w)] {
                    add(&mut acc, n, 1.0);
                }
                for u in 0..w {
                    if u + r < w {
                        add(&mut acc, &line[u + r], 1.0);
                    }
                    if u > r {
                        add(&mut acc, &line[u - r - 1], -1.0);
                    }
                    row[u] = acc.map(|x| x as f32);
                }
            });
        // Column sums of the row sums over [v − r, v + r], sliding down from `first`.
        column.fill([0.0; 3]);
        let add_row = |column: &mut [[f64; 3]], v: usize, sign: f64| {
            let dv = v - top;
            for (acc, s) in column.iter_mut().zip(&rows[dv * w..(dv + 1) * w]) {
                for c in 0..3 {
                    acc[c] += sign * s[c] as f64;
                }
            }
        };
        for v in first.saturating_sub(r)..(first + r + 1).min(h) {
            add_row(&mut column, v, 1.0);
        }
        for v in first..=last {
            for (u, acc) in column.iter().enumerate() {
                let i = v * w + u;
                if radii[i] as usize != r || !valid(&normals[i]) {
                    continue;
                }
                let len = (acc[0] * acc[0] + acc[1] * acc[1] + acc[2] * acc[2]).sqrt();
                if len > 0.0 {
                    out[i] = acc.map(|x| (x / len) as f32);
                }
            }
            if v == last {
                break;
            }
            if v + r + 1 < bottom {
                add_row(&mut column, v + r + 1, 1.0);
            }
            if v >= r {
                add_row(&mut column, v - r, -1.0);
            }
        }
    }
    out
}

/// The concave-crease test between two neighbouring foreground pixels.
struct Creases<'a> {
    normals: &'a [[f32; 3]],
    points: &'a [[f32; 3]],
    /// The cosine of `crease_angle`.
    cos_crease: f32,
}

impl Creases<'_> {
    /// Whether the edge between two neighbouring foreground pixels is a concave crease, judged
    /// from the normals at `a_side` and `b_side`, `normal_step_m` beyond each of them (their
    /// difference windows do not overlap the edge); `None` (no such foreground pixel) is no
    /// crease.
    fn between(&self, a_side: Option<usize>, b_side: Option<usize>) -> bool {
        let (Some(i), Some(j)) = (a_side, b_side) else {
            return false;
        };
        let (ni, nj) = (self.normals[i], self.normals[j]);
        if ni[0].is_nan() || nj[0].is_nan() {
            return false;
        }
        let dot = ni[0] * nj[0] + ni[1] * nj[1] + ni[2] * nj[2];
        if dot > self.cos_crease {
            return false;
        }
        let (pi, pj) = (self.points[i], self.points[j]);
        let convexity: f32 = (0..3).map(|c| (ni[c] - nj[c]) * (pi[c] - pj[c])).sum();
        convexity <= 0.0
    }
}

/// The joined-edge maps `(right, down)`: neighbouring foreground pixels belong together unless
/// their points jump apart ([`Jumps::in_space`]) or a concave crease separates them
/// ([`Creases::between`]).
fn join(
    fg: &[bool],
    steps: &[usize],
    jumps: &Jumps<'_>,
    creases: &Creases<'_>,
    (w, h): (usize, usize),
) -> (Vec<bool>, Vec<bool>) {
    let mut joined_right = vec![false; w * h];
    let mut joined_down = vec![false; w * h];
    for v in 0..h {
        for u in 0..w {
            let i = v * w + u;
            if !fg[i] {
                continue;
            }
            let s = steps[i];
            if u + 1 < w && fg[i + 1] && !jumps.in_space(i, i + 1) {
                let a = (u >= s).then(|| i - s);
                let b = (u + 1 + s < w).then(|| i + 1 + s);
                joined_right[i] = !creases.between(a.filter(|&x| fg[x]), b.filter(|&x| fg[x]));
            }
            if v + 1 < h && fg[i + w] && !jumps.in_space(i, i + w) {
                let a = (v >= s).then(|| i - s * w);
                let b = (v + 1 + s < h).then(|| i + (1 + s) * w);
                joined_down[i] = !creases.between(a.filter(|&x| fg[x]), b.filter(|&x| fg[x]));
            }
        }
    }
    (joined_right, joined_down)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    #[test]
    fn smoothed_normals_are_the_normalized_window_sums() {
        // 23 × 17 random normals, some NaN, radii 0–3 varying by row: every output equals the
        // brute-force sum over its clipped window.
        let (w, h) = (23, 17);
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let normals: Vec<[f32; 3]> = (0..w * h)
            .map(|_| {
                if rng.random::<f64>() < 0.15 {
                    [f32::NAN; 3]
                } else {
                    let n: [f32; 3] = std::array::from_fn(|_| rng.random_range(-1.0..1.0));
                    let len = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
                    n.map(|x| x / len)
                }
            })
            .collect();
        // Radii by row: 0–3 in turn (bands spanning the image), then 2 on rows 3–8 only (a
        // band ending well above the last row).
        let by_row: [&dyn Fn(usize) -> u16; 2] = [&|v| (v % 4) as u16, &|v| {
            if (3..=8).contains(&v) { 2 } else { 0 }
        }];
        for radius_of_row in by_row {
            let radii: Vec<u16> = (0..w * h).map(|i| radius_of_row(i / w)).collect();
            let got = smooth_normals(&normals, &radii, (w, h));
            for i in 0..w * h {
                let (u, v, r) = (i % w, i / w, radii[i] as usize);
                if normals[i][0].is_nan() || r == 0 {
                    assert_eq!(
                        got[i].map(f32::to_bits),
                        normals[i].map(f32::to_bits),
                        "{i}"
                    );
                    continue;
                }
                let mut sum = [0f64; 3];
                for vv in v.saturating_sub(r)..(v + r + 1).min(h) {
                    for uu in u.saturating_sub(r)..(u + r + 1).min(w) {
                        let n = normals[vv * w + uu];
                        if !n[0].is_nan() {
                            (0..3).for_each(|c| sum[c] += n[c] as f64);
                        }
                    }
                }
                let len = (sum[0] * sum[0] + sum[1] * sum[1] + sum[2] * sum[2]).sqrt();
                for c in 0..3 {
                    let want = (sum[c] / len) as f32;
                    assert!(
                        (got[i][c] - want).abs() < 1e-4,
                        "{i}: {:?} vs sum {sum:?}",
                        got[i]
                    );
                }
            }
        }
    }
}
