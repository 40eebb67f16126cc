//! Step 2 of the depth segmenter: the table plane from which heights are measured
//! ([`TablePlane`]), the pose's z = 0 confirmed and refined by a RANSAC plane fit over the
//! world points near it ([`DepthSegmenter::table_plane`]).

use super::DepthSegmenter;
use rand::{Rng, SeedableRng};

/// The table plane used for foreground extraction: heights are `normal · p + offset` for a
/// world point `p` (metres), `normal` a unit vector with positive z.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TablePlane {
    /// Unit normal, world frame.
    pub normal: [f64; 3],
    /// Offset, metres.
    pub offset: f64,
    /// Whether RANSAC confirmed and refined the plane (`false`: the pose's z = 0 was used).
    pub fitted: bool,
}

impl TablePlane {
    /// The pose's table, z = 0.
    pub fn from_pose() -> Self {
        Self {
            normal: [0.0, 0.0, 1.0],
            offset: 0.0,
            fitted: false,
        }
    }

    /// The height of world point `p` (metres) above the plane, metres.
    pub(super) fn height(&self, p: &[f32; 3]) -> f32 {
        (self.normal[0] * p[0] as f64
            + self.normal[1] * p[1] as f64
            + self.normal[2] * p[2] as f64
            + self.offset) as f32
    }
}

/// A plane through three points as (unit normal with z ≥ 0, offset), or `None` if degenerate.
fn plane_through(a: &[f32; 3], b: &[f32; 3], c: &[f32; 3]) -> Option<([f64; 3], f64)> {
    let d1 = [b[0] - a[0], b[1] - a[1], b[2] - a[2]].map(|x| x as f64);
    let d2 = [c[0] - a[0], c[1] - a[1], c[2] - a[2]].map(|x| x as f64);
    let mut n = [
        d1[1] * d2[2] - d1[2] * d2[1],
        d1[2] * d2[0] - d1[0] * d2[2],
        d1[0] * d2[1] - d1[1] * d2[0],
    ];
    let len = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
    if len < 1e-12 {
        return None;
    }
    let sign = if n[2] < 0.0 { -1.0 } else { 1.0 };
    n = n.map(|x| sign * x / len);
    let offset = -(n[0] * a[0] as f64 + n[1] * a[1] as f64 + n[2] * a[2] as f64);
    Some((n, offset))
}

/// Least-squares plane z = αx + βy + γ through `points`, as (unit normal, offset).
fn refine_plane(points: &[[f32; 3]]) -> Option<([f64; 3], f64)> {
    let m = nalgebra::DMatrix::from_fn(points.len(), 3, |r, c| match c {
        0 => points[r][0] as f64,
        1 => points[r][1] as f64,
        _ => 1.0,
    });
    let z = nalgebra::DVector::from_fn(points.len(), |r, _| points[r][2] as f64);
    let sol = m.svd(true, true).solve(&z, 1e-12).ok()?;
    let (a, b, g) = (sol[0], sol[1], sol[2]);
    let len = (a * a + b * b + 1.0).sqrt();
    Some(([-a / len, -b / len, 1.0 / len], -g / len))
}

impl DepthSegmenter {
    /// The table plane: the pose's z = 0, or the RANSAC fit over pixels near it when the fit is
    /// well supported and nearly horizontal. Deterministic (fixed seed).
    pub fn table_plane(&self, points: &[[f32; 3]]) -> TablePlane {
        let p = &self.params;
        let band = p.plane_band as f32;
        // At most ~4000 candidates, evenly spread, keep the fit cheap; a table spans tens of
        // thousands of pixels.
        let near = points.iter().filter(|q| q[2].abs() < band).count();
        let candidates: Vec<[f32; 3]> = points
            .iter()
            .filter(|q| q[2].abs() < band)
            .step_by(near.div_ceil(4000).max(1))
            .copied()
            .collect();
        if candidates.len() < 50 {
            return TablePlane::from_pose();
        }
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0x7ab1e);
        let inlier = p.plane_inlier as f32;
        let mut best: Option<(usize, [f64; 3], f64)> = None;
        for _ in 0..p.plane_iterations {
            let pick = [(); 3].map(|_| candidates[rng.random_range(0..candidates.len())]);
            let Some((n, d)) = plane_through(&pick[0], &pick[1], &pick[2]) else {
                continue;
            };
            if n[2] < p.plane_max_tilt.cos() {
                continue;
            }
            let plane = TablePlane {
                normal: n,
                offset: d,
                fitted: true,
            };
            let count = candidates
                .iter()
                .filter(|q| plane.height(q).abs() < inlier)
                .count();
            if best.is_none_or(|(c, _, _)| count > c) {
                best = Some((count, n, d));
            }
        }
        let Some((count, n, d)) = best else {
            return TablePlane::from_pose();
        };
        if (count as f64) < p.plane_min_support * candidates.len() as f64 {
            return TablePlane::from_pose();
        }
        let rough = TablePlane {
            normal: n,
            offset: d,
            fitted: true,
        };
        let inliers: Vec<[f32; 3]> = candidates
            .iter()
            .filter(|q| rough.height(q).abs() < inlier)
            .copied()
            .collect();
        match refine_plane(&inliers) {
            Some((normal, offset)) if normal[2] >= p.plane_max_tilt.cos() => TablePlane {
                normal,
                offset,
                fitted: true,
            },
            _ => rough,
        }
    }
}
