//! Eq. 1: `s_i = Σ_{(x,y) ∈ m_i} Σ_{z ≤ z_mi} γ^{(z_mi − z)/res} · P(x, y, z)`.
//!
//! A mask is projected to voxel columns through its pixels' depth points (world frame, with the
//! camera pose): every valid pixel's 3D point names the column `(ix, iy)` it stands on and the
//! voxel layer of the surface there. `z_mi` is the highest such layer over the mask (the top of
//! the object as seen). Each column under the mask counts once; the sum over z runs from the
//! bottom of the grid up to `z_mi`, discounted by `γ` per voxel below the top.

use crate::occupancy::Distribution;
use crate::vision::{InstanceMasks, VisionError};
use crate::world_points::WorldPoints;
use std::collections::BTreeMap;

/// The paper's discount per voxel below the mask's top (§V, footnote 4).
pub const DEFAULT_GAMMA: f64 = 0.95;

/// One mask's score.
#[derive(Debug, Clone, PartialEq)]
pub struct MaskScore {
    /// The mask's label in the label image (1..).
    pub label: u16,
    /// `s_i`, a probability mass (≤ 1).
    pub score: f64,
    /// `z_mi`: the voxel layer of the mask's highest surface point, `None` when no pixel of the
    /// mask projects into the grid.
    pub top_layer: Option<usize>,
    /// Distinct voxel columns under the mask.
    pub columns: usize,
    /// Pixels of the mask.
    pub pixels: usize,
}

/// Scores every mask of `masks` (taken on the frame whose world points are `points`,
/// [`WorldPoints::of`]) against the distribution. Returns the masks in increasing label order;
/// labels without any pixel are omitted.
pub fn mask_scores(
    masks: &InstanceMasks,
    points: &WorldPoints,
    dist: &Distribution,
    gamma: f64,
) -> Result<Vec<MaskScore>, VisionError> {
    mask_scores_below(masks, points, dist, gamma, &|_| 0)
}

/// [`mask_scores`] with the top `occupied_layers(label)` voxel layers of each mask's columns
/// left out of its sum (the discount still counts from the top): where an identified item
/// itself fills the space under its surface, the target cannot be.
pub fn mask_scores_below(
    masks: &InstanceMasks,
    points: &WorldPoints,
    dist: &Distribution,
    gamma: f64,
    occupied_layers: &dyn Fn(u16) -> usize,
) -> Result<Vec<MaskScore>, VisionError> {
    let (width, height) = points.size();
    if (masks.width(), masks.height()) != (width, height) {
        return Err(VisionError::size(
            "instance masks",
            (width, height),
            (masks.width(), masks.height()),
        ));
    }
    let labels = masks.labels();
    let grid = dist.grid();
    let spec = *grid.spec();
    let [_, ny, nz] = spec.shape();
    struct Acc {
        pixels: usize,
        columns: std::collections::BTreeSet<(usize, usize)>,
        top: Option<usize>,
    }
    let mut acc: BTreeMap<u16, Acc> = BTreeMap::new();
    for v in 0..height {
        for u in 0..width {
            let label = labels[v * width + u];
            if label == 0 {
                continue;
            }
            let a = acc.entry(label).or_insert_with(|| Acc {
                pixels: 0,
                columns: Default::default(),
                top: None,
            });
            a.pixels += 1;
            let Some(p) = points.at(u, v) else {
                continue;
            };
            // A surface above the grid counts as the grid's top layer; below it, as layer 0.
            let Some(([ix, iy], layer)) = spec.column_and_clamped_layer(&p) else {
                continue;
            };
            a.columns.insert((ix, iy));
            a.top = Some(a.top.map_or(layer, |t: usize| t.max(layer)));
        }
    }
    let p = grid.as_slice();
    Ok(acc
        .into_iter()
        .map(|(label, a)| {
            let skip = occupied_layers(label);
            let score = match a.top {
                None => 0.0,
                Some(top) if skip > top => 0.0,
                Some(top) => a
                    .columns
                    .iter()
                    .map(|&(ix, iy)| {
                        let base = (ix * ny + iy) * nz;
                        (0..=top - skip)
                            .map(|iz| gamma.powi((top - iz) as i32) * p[base + iz] as f64)
                            .sum::<f64>()
                    })
                    .sum(),
            };
            MaskScore {
                label,
                score,
                top_layer: a.top,
                columns: a.columns.len(),
                pixels: a.pixels,
            }
        })
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::example::{BoxScene, SceneBox};
    use crate::grid::{Grid, GridSpec, VoxelIndex};
    use crate::{CameraPose, Intrinsics, Observation};
    use nalgebra::Vector3;

    /// A 10 cm box seen from 1 m; every pixel on the box is label 1, on the table label 2.
    fn scene() -> (Observation, InstanceMasks, GridSpec) {
        let spec = GridSpec::from_bounds([-0.2, -0.2, 0.0], [0.2, 0.2, 0.2], 0.025).unwrap();
        let b = SceneBox::from_corners([-0.05, -0.05, 0.0], [0.05, 0.05, 0.0625], [1, 1, 1]);
        let obs = BoxScene {
            boxes: vec![b],
            target: None,
        }
        .render(
            &Intrinsics::pinhole(160, 120, 150.0, 150.0, 79.5, 59.5),
            &CameraPose::looking_down(Vector3::new(0.0, 0.0, 1.0)),
        );
        let labels = obs
            .depth
            .as_slice()
            .iter()
            .map(|&d| if d < 0.99 { 1 } else { 2 })
            .collect();
        (
            obs,
            InstanceMasks::from_labels(160, 120, labels).unwrap(),
            spec,
        )
    }

    #[test]
    fn discounted_column_sums_match_eq_1() {
        let (obs, labels, spec) = scene();
        // All mass in one voxel under the box centre, two layers below its top (layer 2).
        let mut w = Grid::filled(spec, 0f32);
        *w.get_mut(VoxelIndex {
            ix: 8,
            iy: 8,
            iz: 0,
        }) = 1.0;
        let dist = Distribution::from_weights(w).unwrap();
        let s = mask_scores(&labels, &WorldPoints::of(&obs), &dist, DEFAULT_GAMMA).unwrap();
        assert_eq!(s.len(), 2);
        let boxed = &s[0];
        assert_eq!(boxed.top_layer, Some(2));
        assert_eq!(boxed.columns, 16, "a 10 cm box covers 4 × 4 columns");
        assert!(
            (boxed.score - 0.95f64.powi(2)).abs() < 1e-6,
            "{}",
            boxed.score
        );
        assert_eq!(s[1].score, 0.0, "the table mask has none of the mass");
    }

    #[test]
    fn mass_above_the_top_does_not_count() {
        let (obs, labels, spec) = scene();
        let mut w = Grid::filled(spec, 0f32);
        *w.get_mut(VoxelIndex {
            ix: 8,
            iy: 8,
            iz: 5,
        }) = 1.0;
        let dist = Distribution::from_weights(w).unwrap();
        let s = mask_scores(&labels, &WorldPoints::of(&obs), &dist, DEFAULT_GAMMA).unwrap();
        assert_eq!(s[0].score, 0.0);
    }

    #[test]
    fn layers_an_item_fills_are_left_out() {
        let (obs, labels, spec) = scene();
        let mut w = Grid::filled(spec, 0f32);
        // Layer 2 is the box's top, layer 0 the bottom.
        *w.get_mut(VoxelIndex {
            ix: 8,
            iy: 8,
            iz: 2,
        }) = 0.5;
        *w.get_mut(VoxelIndex {
            ix: 8,
            iy: 8,
            iz: 0,
        }) = 0.5;
        let dist = Distribution::from_weights(w).unwrap();
        let all = mask_scores(&labels, &WorldPoints::of(&obs), &dist, 1.0).unwrap();
        assert!((all[0].score - 1.0).abs() < 1e-6, "{}", all[0].score);
        let below = mask_scores_below(&labels, &WorldPoints::of(&obs), &dist, 1.0, &|l| {
            if l == 1 { 1 } else { 0 }
        })
        .unwrap();
        assert!((below[0].score - 0.5).abs() < 1e-6, "{}", below[0].score);
        let none = mask_scores_below(&labels, &WorldPoints::of(&obs), &dist, 1.0, &|_| 3).unwrap();
        assert_eq!(none[0].score, 0.0);
    }
}
