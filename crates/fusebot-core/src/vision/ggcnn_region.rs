//! GG-CNN run fully convolutionally over one rectangle of a frame: the grasp maps a search
//! step needs, in one pass, instead of GG-CNN's fixed overlapping 300×300 windows
//! ([`super::grasp::ggcnn_grasp_maps`]).
//!
//! The network has no dense layer, so it maps any input whose sides are multiples of 12 px
//! pixel for pixel ([`GgCnn::forward_image`]). The whole frame's pass covers the frame, its
//! sides rounded up to the 12-px grid by repeating the last column and row (640 → 648). A
//! search step needs values only on the instance masks: its pass covers the rectangle holding
//! them grown by [`REGION_MARGIN`] a side and snapped outwards to the same 12-px grid, and is
//! normalized by the same mean (the whole frame's), so on those pixels it gives exactly the
//! whole frame's maps (the strides make the network shift-equivariant by multiples of 12 px
//! only; the margin keeps the pixels' receptive fields and blur off the rectangle's zero
//! padding). GG-CNN's pre- and post-processing are kept: the frame is in-painted, minus its
//! mean and clipped to ±1, and the outputs blurred (σ = 2 px quality and angle, 1 px width).
//! Outside the rectangle the maps hold 0.
//!
//! Where the maps differ from the windowed ones, and why (`docs/performance.md` gives the
//! measured differences):
//! - **normalization**: each window subtracts its own mean depth, the pass the frame's. The
//!   network is not invariant to an offset (its biases and ReLUs see it), so a pixel's output
//!   shifts with the mean its window had;
//! - **window borders**: a window pads its border with zeros (depth equal to the window's
//!   mean), so pixels within the receptive field (about 33 px) of a window's border see a
//!   false edge; blending with the tent weights only dilutes it. The pass sees the real
//!   neighbours everywhere but at the frame's border;
//! - **stride phase**: the windows start at 170 and 340 px, not multiples of 12, so each
//!   samples the frame on its own phase of the strides; blending averages the phases;
//! - **blending**: the windowed maps average the raw outputs of up to four windows before the
//!   angle is taken, the pass has one output per pixel.
//!
//! Frames: pixel rectangles are `(u, v)` of the depth image; depth is metres.

use super::error::VisionError;
use super::ggcnn::{GgCnn, SIDE_MULTIPLE};
use super::grasp::{GraspMaps, GraspModel, clip_quality, ggcnn_post_process, inpaint, masks_fit};
use super::segment::{InstanceMasks, PixelRect};
use crate::image::DepthImage;

/// Pixels kept around the pixels that need a value, a side: the network's receptive field
/// reaches about 33 px either side of an output pixel, and the quality blur 8 px more.
pub const REGION_MARGIN: usize = 48;

/// The rectangle a pass covers for the pixels of `needed` in a `width × height` frame:
/// `needed` grown by [`REGION_MARGIN`] px a side and snapped outwards to multiples of 12 px,
/// within the whole frame's pass (the frame rounded up to 12 px: the rectangle's `u1`, `v1`
/// may lie past the frame, where the input repeats its last column and row). `None` for an
/// empty `needed` or frame.
pub fn pass_region(needed: PixelRect, width: usize, height: usize) -> Option<PixelRect> {
    let (u0, u1) = grow(needed.u0, needed.u1, width)?;
    let (v0, v1) = grow(needed.v0, needed.v1, height)?;
    Some(PixelRect { u0, v0, u1, v1 })
}

/// One axis of [`pass_region`]: `a0..a1` of `0..len`.
fn grow(a0: usize, a1: usize, len: usize) -> Option<(usize, usize)> {
    let a1 = a1.min(len);
    if a0 >= a1 {
        return None;
    }
    let m = SIDE_MULTIPLE;
    let lo = a0.saturating_sub(REGION_MARGIN) / m * m;
    let hi = (a1 + REGION_MARGIN).div_ceil(m) * m;
    Some((lo, hi.min(len.div_ceil(m) * m)))
}

/// The smallest rectangle holding every pixel of every mask; `None` without masks.
pub fn masks_bounds(masks: &InstanceMasks) -> Option<PixelRect> {
    (1..=masks.count() as u16)
        .filter_map(|l| masks.bounds(l))
        .filter(|r| r.u0 < r.u1 && r.v0 < r.v1)
        .reduce(|a, b| PixelRect {
            u0: a.u0.min(b.u0),
            v0: a.v0.min(b.v0),
            u1: a.u1.max(b.u1),
            v1: a.v1.max(b.v1),
        })
}

/// GG-CNN's grasp maps of a depth frame (metres) from one fully convolutional pass over
/// `region` (a [`pass_region`]: corners on the 12-px grid, inside the frame but for the edge
/// extension), its input the in-painted depth minus the whole frame's mean, clipped to ±1.
/// The maps are the frame's size and hold 0 outside `region`; quality is 0 where the frame
/// has no reading. Fails when `region` is not such a rectangle.
pub fn ggcnn_grasp_maps_in(
    net: &GgCnn,
    depth: &DepthImage,
    region: PixelRect,
) -> Result<GraspMaps, VisionError> {
    let filled = inpaint(depth);
    let input = region_input(&filled, region)?;
    let offset = frame_mean(&filled);
    let input: Vec<f32> = input
        .iter()
        .map(|d| (d - offset).clamp(-1.0, 1.0))
        .collect();
    maps_from_pass(net, depth, region, &input)
}

/// GG-CNN's maps over the whole frame in one pass ([`ggcnn_grasp_maps_in`] on the whole
/// frame's [`pass_region`]).
pub fn ggcnn_grasp_maps_full(net: &GgCnn, depth: &DepthImage) -> Result<GraspMaps, VisionError> {
    let (w, h) = (depth.width(), depth.height());
    let whole = PixelRect {
        u0: 0,
        v0: 0,
        u1: w,
        v1: h,
    };
    match pass_region(whole, w, h) {
        Some(region) => ggcnn_grasp_maps_in(net, depth, region),
        None => Ok(zero_maps(w, h)),
    }
}

/// GG-CNN's maps where `masks` need them: one pass over the [`pass_region`] of the masks'
/// bounding rectangle ([`masks_bounds`]); all 0 without masks. Fails when the masks and the
/// frame differ in size.
pub fn ggcnn_grasp_maps_on_masks(
    net: &GgCnn,
    depth: &DepthImage,
    masks: &InstanceMasks,
) -> Result<GraspMaps, VisionError> {
    let (w, h) = (depth.width(), depth.height());
    masks_fit(masks, (w, h))?;
    match masks_bounds(masks).and_then(|b| pass_region(b, w, h)) {
        Some(region) => ggcnn_grasp_maps_in(net, depth, region),
        None => Ok(zero_maps(w, h)),
    }
}

/// The pixels of `region` (row-major), columns and rows past the frame repeating its last
/// ones. Fails unless its corners lie on the 12-px grid, inside the whole frame's pass.
fn region_input(filled: &DepthImage, region: PixelRect) -> Result<Vec<f32>, VisionError> {
    let (w, h) = (filled.width(), filled.height());
    let (rw, rh) = (
        region.u1.saturating_sub(region.u0),
        region.v1.saturating_sub(region.v0),
    );
    let m = SIDE_MULTIPLE;
    let fits = |start: usize, len: usize, side: usize| {
        start < side
            && start.is_multiple_of(m)
            && len > 0
            && len.is_multiple_of(m)
            && start + len <= side.div_ceil(m) * m
    };
    if !fits(region.u0, rw, w) || !fits(region.v0, rh, h) {
        let round = |n: usize| n.div_ceil(SIDE_MULTIPLE).max(1) * SIDE_MULTIPLE;
        return Err(VisionError::size(
            format!(
                "GG-CNN pass region at ({}, {}) of a {w}×{h} frame (corners on the 12-px grid)",
                region.u0, region.v0
            ),
            (round(rw), round(rh)),
            (rw, rh),
        ));
    }
    let mut input = Vec::with_capacity(rw * rh);
    for v in region.v0..region.v1 {
        let row = v.min(h - 1) * w;
        input.extend((region.u0..region.u1).map(|u| filled.as_slice()[row + u.min(w - 1)]));
    }
    Ok(input)
}

/// The mean depth of the whole frame's pass input: the in-painted frame with its last column
/// and row repeated up to the 12-px grid, summed in f64.
fn frame_mean(filled: &DepthImage) -> f32 {
    let (w, h) = (filled.width(), filled.height());
    let (pw, ph) = (
        w.div_ceil(SIDE_MULTIPLE) * SIDE_MULTIPLE,
        h.div_ceil(SIDE_MULTIPLE) * SIDE_MULTIPLE,
    );
    let d = filled.as_slice();
    let row_sum = |v: usize| -> f64 {
        let row = &d[v * w..(v + 1) * w];
        row.iter().map(|&x| x as f64).sum::<f64>() + (pw - w) as f64 * row[w - 1] as f64
    };
    let sum: f64 = (0..h).map(row_sum).sum::<f64>() + (ph - h) as f64 * row_sum(h - 1);
    (sum / (pw * ph) as f64) as f32
}

/// Runs the network on the normalized `input` of `region` and post-processes its outputs into
/// the frame's maps.
fn maps_from_pass(
    net: &GgCnn,
    depth: &DepthImage,
    region: PixelRect,
    input: &[f32],
) -> Result<GraspMaps, VisionError> {
    let (w, h) = (depth.width(), depth.height());
    let (rw, rh) = (region.u1 - region.u0, region.v1 - region.v0);
    let out = net.forward_image(input, rw, rh)?;
    let region_maps = ggcnn_post_process(&out, rw, rh);
    let mut maps = zero_maps(w, h);
    let frame_maps = [&mut maps.quality, &mut maps.angle, &mut maps.width];
    for (dst, src) in frame_maps.into_iter().zip(&region_maps) {
        for v in region.v0..region.v1.min(h) {
            let (from, to) = ((v - region.v0) * rw, v * w + region.u0);
            let n = region.u1.min(w) - region.u0;
            dst[to..to + n].copy_from_slice(&src[from..from + n]);
        }
    }
    clip_quality(&mut maps.quality, depth);
    Ok(maps)
}

/// GG-CNN maps of a `w × h` frame holding 0 everywhere.
fn zero_maps(w: usize, h: usize) -> GraspMaps {
    GraspMaps {
        image_width: w,
        image_height: h,
        quality: vec![0.0; w * h],
        angle: vec![0.0; w * h],
        width: vec![0.0; w * h],
        model: GraspModel::GgCnn,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rect(u0: usize, v0: usize, u1: usize, v1: usize) -> PixelRect {
        PixelRect { u0, v0, u1, v1 }
    }

    #[test]
    fn a_region_is_the_needed_pixels_with_a_margin_on_the_12_px_grid() {
        // Room on every side: 48 px a side, snapped outwards to the grid.
        let r = pass_region(rect(100, 100, 150, 130), 640, 480).unwrap();
        assert_eq!(r, rect(48, 48, 204, 180));
        // The margin is clipped at the frame's top and runs to the whole pass's right end.
        let r = pass_region(rect(600, 10, 640, 20), 640, 480).unwrap();
        assert_eq!(r, rect(552, 0, 648, 72));
        assert_eq!(
            pass_region(rect(0, 0, 640, 480), 640, 480),
            Some(rect(0, 0, 648, 480))
        );
        // A frame narrower than 12 px.
        assert_eq!(
            pass_region(rect(0, 0, 5, 5), 5, 5),
            Some(rect(0, 0, 12, 12))
        );
        assert_eq!(pass_region(rect(3, 3, 3, 9), 640, 480), None);
        for (a0, a1, len) in [(0, 1, 13), (7, 300, 301), (250, 260, 300), (0, 1280, 1280)] {
            let (lo, hi) = grow(a0, a1, len).unwrap();
            assert!(lo <= a0.saturating_sub(REGION_MARGIN) && hi >= (a1 + 48).min(len));
            assert!(lo % 12 == 0 && hi % 12 == 0 && lo < len && hi < len + 12);
        }
    }

    #[test]
    fn a_region_off_the_grid_is_refused() {
        let d = DepthImage::new(40, 30, vec![0.5; 1200]).unwrap();
        let err = region_input(&d, rect(0, 0, 20, 24))
            .unwrap_err()
            .to_string();
        assert!(err.contains("24") && err.contains("20"), "{err}");
        assert!(region_input(&d, rect(36, 24, 48, 36)).is_ok());
        // Off the grid, or past the whole pass (48 × 36 px).
        assert!(region_input(&d, rect(30, 0, 42, 12)).is_err());
        assert!(region_input(&d, rect(36, 0, 60, 12)).is_err());
        // Past the frame, the last column and row repeat.
        let mut d = DepthImage::new(13, 13, vec![0.5; 169]).unwrap();
        d.set(12, 12, 0.9);
        let x = region_input(&d, rect(12, 12, 24, 24)).unwrap();
        assert!(x.iter().all(|&v| v == 0.9));
    }

    /// The masks of `obs` whose label passes `keep`, renumbered.
    fn masks_of(obs: &crate::Observation, keep: impl Fn(u16) -> bool) -> InstanceMasks {
        use crate::vision::{DepthSegmenter, Segmenter};
        let all = DepthSegmenter::default().segment(obs).unwrap();
        let labels = all
            .labels()
            .iter()
            .map(|&l| if l != 0 && keep(l) { l } else { 0 })
            .collect();
        InstanceMasks::from_labels(all.width(), all.height(), labels).unwrap()
    }

    #[test]
    fn the_pass_on_masks_is_the_whole_frames_on_every_mask_pixel() {
        let Some((net, _)) = crate::vision::ggcnn::tests::reference_model() else {
            return;
        };
        for (seed, right_end) in [(1, 360), (2, 640)] {
            let obs = crate::vision::grasp::tests::noisy_piles(seed, 0.004);
            // The masks that end left of `right_end`, and every third mask.
            let all = masks_of(&obs, |_| true);
            let masks = masks_of(&obs, |l| {
                all.bounds(l).is_some_and(|b| b.u1 <= right_end) && l % 3 != 1
            });
            assert!(masks.count() >= 3, "seed {seed}: {} masks", masks.count());
            let whole = ggcnn_grasp_maps_full(&net, &obs.depth).unwrap();
            let part = ggcnn_grasp_maps_on_masks(&net, &obs.depth, &masks).unwrap();
            let region = pass_region(masks_bounds(&masks).unwrap(), 640, 480).unwrap();
            let on = masks.labels().iter().filter(|&&l| l != 0).count();
            eprintln!("seed {seed}: pass {region:?} for {on} mask pixels");
            for (i, _) in masks.labels().iter().enumerate().filter(|(_, l)| **l != 0) {
                for (a, b) in [
                    (part.quality[i], whole.quality[i]),
                    (part.angle[i], whole.angle[i]),
                    (part.width[i], whole.width[i]),
                ] {
                    assert!((a - b).abs() <= 1e-6, "seed {seed}, pixel {i}: {a} vs {b}");
                }
            }
            assert_eq!(
                whole.best_per_instance(&masks).unwrap(),
                part.best_per_instance(&masks).unwrap()
            );
            // Outside the pass the maps are 0, and the pass does not cover the whole frame.
            let outside: Vec<usize> = (0..640 * 480)
                .filter(|&i| {
                    let (u, v) = (i % 640, i / 640);
                    u < region.u0 || u >= region.u1 || v < region.v0 || v >= region.v1
                })
                .collect();
            assert!(!outside.is_empty(), "seed {seed}: {region:?}");
            assert!(
                outside
                    .iter()
                    .all(|&i| (part.quality[i], part.angle[i], part.width[i]) == (0.0, 0.0, 0.0))
            );
        }
        let none = InstanceMasks::empty(640, 480);
        let obs = crate::vision::grasp::tests::noisy_piles(1, 0.004);
        let maps = ggcnn_grasp_maps_on_masks(&net, &obs.depth, &none).unwrap();
        assert!(maps.quality.iter().all(|&q| q == 0.0));
        let small = InstanceMasks::empty(320, 240);
        let err = ggcnn_grasp_maps_on_masks(&net, &obs.depth, &small).unwrap_err();
        assert!(err.to_string().contains("320"), "{err}");
    }

    /// The fully convolutional maps against the windowed ones on the same frames, and the
    /// windowed ones with the frame's mean in every window (which takes the normalization out
    /// of the difference): printed, and held to what docs/performance.md reports.
    #[test]
    fn the_pass_agrees_with_the_windows_where_it_matters() {
        use crate::vision::grasp::{ggcnn_grasp_maps, ggcnn_grasp_maps_windowed_by};
        let Some((net, _)) = crate::vision::ggcnn::tests::reference_model() else {
            return;
        };
        for seed in [1, 2, 3] {
            let obs = crate::vision::grasp::tests::noisy_piles(seed, 0.004);
            let masks = masks_of(&obs, |_| true);
            let windowed = ggcnn_grasp_maps(&net, &obs.depth).unwrap();
            let mean = frame_mean(&inpaint(&obs.depth));
            let same_mean = ggcnn_grasp_maps_windowed_by(&net, &obs.depth, Some(mean)).unwrap();
            let pass = ggcnn_grasp_maps_full(&net, &obs.depth).unwrap();
            let on: Vec<usize> = (0..640 * 480).filter(|&i| masks.labels()[i] != 0).collect();
            let gap = |a: &GraspMaps, b: &GraspMaps| {
                let d = on.iter().map(|&i| (a.quality[i] - b.quality[i]).abs());
                d.sum::<f32>() / on.len() as f32
            };
            let (all, normalization, rest) = (
                gap(&pass, &windowed),
                gap(&same_mean, &windowed),
                gap(&pass, &same_mean),
            );
            let a = windowed.best_per_instance(&masks).unwrap();
            let b = pass.best_per_instance(&masks).unwrap();
            let best_gap = a
                .iter()
                .zip(&b)
                .filter_map(|(a, b)| Some((a.as_ref()?.quality - b.as_ref()?.quality).abs()))
                .fold(0.0f32, f32::max);
            let first = |g: &[Option<crate::vision::Grasp>]| {
                let q = |k: usize| g[k].map_or(0.0, |g| g.quality);
                (0..g.len()).reduce(|x, y| if q(y) > q(x) { y } else { x })
            };
            eprintln!(
                "seed {seed}: {} masks; mean |quality difference| on mask pixels: pass vs \
                 windowed {all:.4}, of which the window means {normalization:.4} and the \
                 windows' borders, stride phase and blending {rest:.4}; the best quality per \
                 mask differs by at most {best_gap:.4}; best mask windowed {:?}, pass {:?}",
                masks.count(),
                first(&a),
                first(&b)
            );
            assert!(all < 0.06 && best_gap < 0.3, "seed {seed}");
            assert!(normalization < rest, "seed {seed}");
        }
    }
}
