//! Step 4 of the depth segmenter: which neighbouring foreground pixels belong together
//! ([`Edges`]). Two 4-neighbours are separated where their 3D points jump apart (an occluding
//! edge, items of different heights touching) or where the surface folds at a concave crease
//! (two items meeting at the same depth), judged from the surface normals `normal_step_m`
//! beyond each of them.

use super::{SegmentParams, metres_to_pixels};
use crate::geometry::Intrinsics;
use rayon::prelude::*;

/// The joined-edge maps of a frame and the surface normals they were judged from; every
/// vector is row-major `(v, u)` over the `w × h` image.
pub(super) struct Edges {
    /// Unit surface normal of each pixel (world frame, towards the camera), NaN where it
    /// cannot be measured ([`normals`]).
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
    let normals = normals(points, fg, &steps, w, h, &jumps);
    let creases = Creases {
        normals: &normals,
        points,
        cos_crease: p.crease_angle.cos() as f32,
    };
    let (right, down) = join(fg, &steps, &jumps, &creases, (w, h));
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
