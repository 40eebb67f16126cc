//! The target's mask split from what the depth segmenter merged into it. Items that touch at
//! one height show no depth edge between them, so the target and a neighbour can come out as
//! one mask; a grasp planned on that mask lands on the neighbour as often as on the target.
//! The target's colour tells them apart where depth cannot.
//!
//! The mask holding most target-coloured pixels is split when its projected area is larger
//! than the target's box can show from any direction (the size check's own limit,
//! [`SizeLimits::max_area_m2`]): its target-coloured pixels, with the pixels of the mask
//! within [`FRINGE_M`] of them (the target's edge, where shading fails the colour test), stay
//! the target's mask; every 4-connected piece of the rest at least as large as the
//! segmenter's smallest mask becomes a mask of its own, and smaller pieces stay with the
//! target. A mask the target can fill is left as it is.

use super::detect::{TargetDetection, mask_with_most_target_pixels};
use super::segment::{InstanceMasks, metres_to_pixels, pixel_area_m2};
use super::target_size::SizeLimits;
use crate::catalog::BoxDims;
use crate::image::DepthImage;
use crate::observation::Observation;
use std::collections::VecDeque;

/// How far from its target-coloured pixels a pixel of the target's mask still counts as the
/// target's edge, metres (converted to pixels at the target pixels' median depth).
pub const FRINGE_M: f64 = 0.004;

/// What [`split_merged_target`] did, for logs.
#[derive(Debug, Clone, PartialEq)]
pub struct TargetSplit {
    /// The target's mask in the split masks (its label is unchanged).
    pub target: u16,
    /// Its projected area before the split, square metres.
    pub area_m2: f64,
    /// The labels of the masks split off it.
    pub split_off: Vec<u16>,
}

/// The masks with the target's mask split from what was merged into it (see the module
/// documentation), or `None` when no mask holds target-coloured pixels, the target's mask is
/// no larger than a target of box `dims` can show, or nothing large enough splits off.
/// `detection` and `masks` are of the frame `obs` (the same size); pieces smaller than
/// `min_area_m2` (pixel footprints, [`InstanceMasks::areas_m2`]) stay with the target.
pub fn split_merged_target(
    masks: &InstanceMasks,
    detection: &TargetDetection,
    obs: &Observation,
    dims: &BoxDims,
    min_area_m2: f64,
) -> Option<(InstanceMasks, TargetSplit)> {
    let (w, h) = (masks.width(), masks.height());
    if !detection.in_sight || (detection.width, detection.height) != (w, h) {
        return None;
    }
    if (obs.depth.width(), obs.depth.height()) != (w, h) {
        return None;
    }
    let counts = detection.pixels_per_instance(masks).ok()?;
    // The target rule's target mask.
    let t = mask_with_most_target_pixels(&counts)?;
    let area_m2 = masks.areas_m2(&obs.depth, &obs.intrinsics)[t as usize - 1];
    if area_m2 <= SizeLimits::of(dims).max_area_m2 {
        return None;
    }
    let labels = masks.labels();
    let depth = obs.depth.as_slice();
    let in_t = |j: usize| labels[j] == t;
    // The target's pixels and their fringe: a breadth-first walk inside the mask.
    let seeds: Vec<usize> = (0..w * h)
        .filter(|&j| in_t(j) && detection.mask[j])
        .collect();
    let mut depths: Vec<f32> = seeds
        .iter()
        .map(|&j| depth[j])
        .filter(|&d| DepthImage::is_valid(d))
        .collect();
    if depths.is_empty() {
        return None;
    }
    depths.sort_by(f32::total_cmp);
    let reach = metres_to_pixels(FRINGE_M, depths[depths.len() / 2], &obs.intrinsics);
    let mut steps = vec![usize::MAX; w * h];
    let mut queue: VecDeque<usize> = VecDeque::new();
    for &j in &seeds {
        steps[j] = 0;
        queue.push_back(j);
    }
    while let Some(j) = queue.pop_front() {
        if steps[j] >= reach {
            continue;
        }
        for k in neighbours(j, w, h) {
            if in_t(k) && steps[k] == usize::MAX {
                steps[k] = steps[j] + 1;
                queue.push_back(k);
            }
        }
    }
    // The rest of the mask in 4-connected pieces.
    let mut out = labels.to_vec();
    let mut next = masks.count() as u16;
    let mut split_off = Vec::new();
    for start in 0..w * h {
        if !in_t(start) || steps[start] != usize::MAX {
            continue;
        }
        // Marks the piece as visited while collecting it.
        steps[start] = usize::MAX - 1;
        let mut piece = vec![start];
        let mut k = 0;
        while k < piece.len() {
            for n in neighbours(piece[k], w, h) {
                if in_t(n) && steps[n] == usize::MAX {
                    steps[n] = usize::MAX - 1;
                    piece.push(n);
                }
            }
            k += 1;
        }
        let area: f64 = piece
            .iter()
            .map(|&j| depth[j])
            .filter(|&d| DepthImage::is_valid(d))
            .map(|d| pixel_area_m2(d, &obs.intrinsics))
            .sum();
        if area >= min_area_m2 && next < u16::MAX {
            next += 1;
            for &j in &piece {
                out[j] = next;
            }
            split_off.push(next);
        }
    }
    if split_off.is_empty() {
        return None;
    }
    // New labels follow the old ones, so `from_labels` keeps every label as it was.
    let split = InstanceMasks::from_labels(w, h, out).ok()?;
    Some((
        split,
        TargetSplit {
            target: t,
            area_m2,
            split_off,
        },
    ))
}

/// The 4-neighbours of row-major pixel `j` in a `w` × `h` image.
fn neighbours(j: usize, w: usize, h: usize) -> impl Iterator<Item = usize> {
    let (u, v) = (j % w, j / w);
    [
        (u > 0).then(|| j - 1),
        (u + 1 < w).then(|| j + 1),
        (v > 0).then(|| j - w),
        (v + 1 < h).then(|| j + w),
    ]
    .into_iter()
    .flatten()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::example::{SceneBox, camera_above, render_boxes};
    use crate::geometry::Intrinsics;
    use crate::vision::{TargetColor, detect_target};

    const RED: [u8; 3] = [220, 20, 20];
    const GREEN: [u8; 3] = [40, 200, 90];

    /// A red 6 × 6 × 4 cm target and a green 10 × 6 × 4 cm box touching it at the same
    /// height, seen from 0.7 m, and one mask over both (as the segmenter merges them).
    fn merged() -> (Observation, InstanceMasks, TargetDetection) {
        let obs = render_boxes(
            &Intrinsics::d415_default(),
            &camera_above([0.0, 0.0, 0.7]),
            &[
                SceneBox::from_corners([-0.06, -0.03, 0.0], [0.0, 0.03, 0.04], RED),
                SceneBox::from_corners([0.0, -0.03, 0.0], [0.1, 0.03, 0.04], GREEN),
            ],
        );
        let c = obs.color.as_ref().unwrap();
        let labels = (0..c.height())
            .flat_map(|v| (0..c.width()).map(move |u| (u, v)))
            .map(|(u, v)| u16::from([RED, GREEN].contains(&c.at(u, v))))
            .collect();
        let masks = InstanceMasks::from_labels(c.width(), c.height(), labels).unwrap();
        let detection = detect_target(&obs, &TargetColor::default()).unwrap();
        (obs, masks, detection)
    }

    fn target_box() -> BoxDims {
        BoxDims::new([0.06, 0.06, 0.04]).unwrap()
    }

    #[test]
    fn a_mask_larger_than_the_target_can_show_is_split_by_its_colour() {
        let (obs, masks, detection) = merged();
        assert_eq!(masks.count(), 1);
        let (split, report) =
            split_merged_target(&masks, &detection, &obs, &target_box(), 1.2e-4).unwrap();
        assert_eq!(report.target, 1);
        assert_eq!(report.split_off, vec![2]);
        assert!(report.area_m2 > SizeLimits::of(&target_box()).max_area_m2);
        assert_eq!(split.count(), 2);
        let areas = split.areas_m2(&obs.depth, &obs.intrinsics);
        // The red top is 36 cm², the green 60 cm² (a few edge pixels either way).
        assert!((areas[0] - 36e-4).abs() < 6e-4, "{areas:?}");
        assert!((areas[1] - 60e-4).abs() < 8e-4, "{areas:?}");
        // Every red pixel stays in the target's mask; the green top is the new mask's.
        let c = obs.color.as_ref().unwrap();
        for v in 0..c.height() {
            for u in 0..c.width() {
                let l = split.label_at(u, v);
                if detection.mask[v * c.width() + u] {
                    assert_eq!(l, 1, "red pixel ({u}, {v})");
                }
                if c.at(u, v) == GREEN && u as f64 > 0.6 * c.width() as f64 {
                    assert_eq!(l, 2, "green pixel ({u}, {v})");
                }
            }
        }
        let counts = detection.pixels_per_instance(&split).unwrap();
        assert_eq!(counts[1], 0, "no target pixel split off");
    }

    #[test]
    fn a_mask_the_target_can_fill_or_a_target_out_of_sight_is_left_alone() {
        let (obs, masks, detection) = merged();
        // A target box large enough to show the whole merged mask.
        let big = BoxDims::new([0.16, 0.06, 0.04]).unwrap();
        assert!(split_merged_target(&masks, &detection, &obs, &big, 1.2e-4).is_none());
        // Pieces smaller than the smallest mask stay with the target.
        assert!(split_merged_target(&masks, &detection, &obs, &target_box(), 1.0).is_none());
        let off = TargetDetection::off(masks.width(), masks.height());
        assert!(split_merged_target(&masks, &off, &obs, &target_box(), 1.2e-4).is_none());
    }
}
