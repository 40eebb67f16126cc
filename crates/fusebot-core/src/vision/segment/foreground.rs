//! Steps 1 and 3 of the depth segmenter: every pixel lifted to the world frame
//! ([`world_points`]), and the foreground ([`foreground`]): the world points above the table,
//! inside the workspace box when there is one.

use super::SegmentParams;
use super::TablePlane;
use crate::grid::GridSpec;
use crate::image::DepthImage;
use crate::observation::Observation;
use rayon::prelude::*;

/// The world-frame point of every pixel (metres), NaN where there is no reading.
pub(super) fn world_points(obs: &Observation) -> Vec<[f32; 3]> {
    let (w, k) = (obs.depth.width(), &obs.intrinsics);
    let iso = obs.pose.isometry();
    let r = iso.rotation.to_rotation_matrix();
    let r: [[f32; 3]; 3] = std::array::from_fn(|a| std::array::from_fn(|b| r[(a, b)] as f32));
    let t: [f32; 3] = std::array::from_fn(|a| iso.translation.vector[a] as f32);
    // Ray directions with unit depth, per column and per row.
    let xs: Vec<f32> = (0..w).map(|u| ((u as f64 - k.ppx) / k.fx) as f32).collect();
    let ys: Vec<f32> = (0..obs.depth.height())
        .map(|v| ((v as f64 - k.ppy) / k.fy) as f32)
        .collect();
    obs.depth
        .as_slice()
        .par_iter()
        .enumerate()
        .map(|(i, &d)| {
            if !DepthImage::is_valid(d) {
                return [f32::NAN; 3];
            }
            let (x, y) = (xs[i % w] * d, ys[i / w] * d);
            std::array::from_fn(|a| r[a][0] * x + r[a][1] * y + r[a][2] * d + t[a])
        })
        .collect()
}

/// Whether each pixel's world point (`points`, metres) is foreground ([`is_foreground`]), its
/// height measured from `plane`.
pub(super) fn foreground(
    points: &[[f32; 3]],
    plane: &TablePlane,
    params: &SegmentParams,
    workspace: Option<&GridSpec>,
) -> Vec<bool> {
    points
        .iter()
        .map(|q| is_foreground(params, workspace, q, plane.height(q)))
        .collect()
}

/// Whether a world point (metres) at `height` above the table plane is foreground: higher
/// than `min_height` above the table and, with a workspace, inside its box and higher than
/// `min_height` above its floor.
fn is_foreground(
    params: &SegmentParams,
    workspace: Option<&GridSpec>,
    q: &[f32; 3],
    height: f32,
) -> bool {
    let min_height = params.min_height as f32;
    if q[0].is_nan() || height <= min_height {
        return false;
    }
    let Some(ws) = workspace else {
        return true;
    };
    let (lo, hi) = (ws.min(), ws.max());
    let inside = |x: f32, a: usize| x as f64 >= lo[a] && (x as f64) < hi[a];
    inside(q[0], 0)
        && inside(q[1], 1)
        && inside(height, 2)
        && height as f64 > lo[2] + params.min_height
}
