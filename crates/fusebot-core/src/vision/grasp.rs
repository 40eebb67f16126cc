//! Per-pixel top-down grasp maps for a whole frame: quality, angle and gripper opening.
//!
//! Two models produce the same [`GraspMaps`]:
//! - [`GraspModel::GgCnn`]: the network of [`crate::vision::ggcnn`] with GG-CNN's own
//!   pre-processing (holes in-painted, minus the mean depth, clipped to ±1) and
//!   post-processing (angle = atan2(sin, cos)/2, width × 150 px, Gaussian blur σ = 2 px on
//!   quality and angle, σ = 1 px on width). [`GraspEstimator`] runs it fully convolutionally
//!   over the frame, or over the rectangle the masks need ([`super::ggcnn_region`]);
//!   [`ggcnn_grasp_maps`] runs it as trained, on overlapping 300×300 windows.
//! - [`GraspModel::Analytic`]: a fallback that needs no weights, scoring a parallel-jaw grasp
//!   from depth alone (both fingers clear, item narrower than the opening, flat contact).
//!
//! Angle convention (GG-CNN's): θ in (−π/2, π/2] radians is the direction of the jaws'
//! closing axis in the image, counter-clockwise from the +u axis as seen on screen, i.e. the
//! unit vector `(cos θ, −sin θ)` in `(u, v)` pixel coordinates. Widths are in pixels.

use super::error::VisionError;
use super::ggcnn::{GgCnn, RawOutput, WINDOW};
use super::ggcnn_region::{ggcnn_grasp_maps_full, ggcnn_grasp_maps_on_masks};
use super::segment::InstanceMasks;
use crate::geometry::{CameraPose, Intrinsics};
use crate::gripper::GripperSpec;
use crate::image::DepthImage;
use crate::observation::Observation;
use crate::top_down_grasp::TopDownGrasp;
use rayon::prelude::*;
use std::path::Path;

/// Which model produced a set of grasp maps. Serialized as `"ggcnn"` or `"analytic"`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
#[non_exhaustive]
pub enum GraspModel {
    /// GG-CNN with the Cornell weights.
    GgCnn,
    /// The analytic depth-only fallback.
    Analytic,
}

impl GraspModel {
    /// A short lower-case name: `"ggcnn"` or `"analytic"`.
    pub fn name(self) -> &'static str {
        match self {
            Self::GgCnn => "ggcnn",
            Self::Analytic => "analytic",
        }
    }
}

impl std::fmt::Display for GraspModel {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// Grasp maps over a whole frame, row-major `(v, u)`, the size of the depth image.
#[derive(Debug, Clone, PartialEq)]
pub struct GraspMaps {
    /// Image width, pixels.
    pub image_width: usize,
    /// Image height, pixels.
    pub image_height: usize,
    /// Grasp quality in [0, 1] (GG-CNN's output is clipped to it, [`clip_quality`]); 0 where
    /// depth is missing.
    pub quality: Vec<f32>,
    /// Closing-axis angle θ, radians (see the module docs for the convention).
    pub angle: Vec<f32>,
    /// Gripper opening, pixels.
    pub width: Vec<f32>,
    /// The model that produced the maps.
    pub model: GraspModel,
}

/// One grasp: where, how good, at which angle and opening.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Grasp {
    /// Image column of the grasp centre, pixels.
    pub u: usize,
    /// Image row of the grasp centre, pixels.
    pub v: usize,
    /// Quality at that pixel.
    pub quality: f32,
    /// Closing-axis angle, radians.
    pub angle: f32,
    /// Opening, pixels.
    pub width: f32,
}

impl Grasp {
    /// This image grasp of the grasp maps on `obs`, lifted into the world with the frame's
    /// depth and pose: centred on the depth point of its pixel, closing in the horizontal plane
    /// through it (the approach is straight down) along the direction the image shows along
    /// its angle on that plane, the jaws `opening_m` apart and closing `depth_m` below the
    /// item's top (metres). `None` when the pixel has no valid depth reading or lies outside
    /// the image. This is the only place an image grasp becomes a world grasp.
    pub fn lift(&self, obs: &Observation, opening_m: f64, depth_m: f64) -> Option<TopDownGrasp> {
        if self.u >= obs.depth.width() || self.v >= obs.depth.height() {
            return None;
        }
        let d = obs.depth.at(self.u, self.v);
        if !DepthImage::is_valid(d) {
            return None;
        }
        let k = &obs.intrinsics;
        let d = d as f64;
        let (u, v) = (self.u as f64, self.v as f64);
        let centre = obs.pose.camera_to_world(&k.deproject(u, v, d));
        // The maps' closing axis is (cos θ, −sin θ) in image (u, v): where the ray through the
        // pixel one step along it meets the horizontal plane through the centre. For a camera
        // looking straight down that plane is the centre's depth plane, so that point is the
        // one at the same depth.
        let (s, c) = (self.angle as f64).sin_cos();
        let along = obs.pose.camera_to_world(&k.deproject(u + c, v - s, d));
        let axis = along - centre;
        let axis = if axis.z.abs() <= 1e-12 * axis.norm() {
            axis
        } else {
            let origin = obs.pose.centre_world();
            let ray = obs.pose.camera_to_world(&k.deproject(u + c, v - s, 1.0)) - origin;
            let t = (centre.z - origin.z) / ray.z;
            if ray.z.abs() > 1e-12 && t > 0.0 {
                origin + ray * t - centre
            } else {
                axis
            }
        };
        Some(
            TopDownGrasp::along(centre, &axis, opening_m, depth_m)
                .unwrap_or_else(|| TopDownGrasp::new(centre, 0.0, opening_m, depth_m)),
        )
    }

    /// The jaw opening in metres for a grasp on a surface `depth_m` metres from a camera with
    /// focal length `fx` pixels: `width · depth_m / fx`, capped at `gripper`'s opening.
    pub fn opening_m(&self, depth_m: f64, fx: f64, gripper: &GripperSpec) -> f64 {
        (self.width as f64 * depth_m / fx).min(gripper.max_opening_m)
    }
}

impl GraspMaps {
    /// The grasp at pixel `(u, v)`. Panics outside the image.
    pub fn at(&self, u: usize, v: usize) -> Grasp {
        assert!(u < self.image_width && v < self.image_height);
        let i = v * self.image_width + u;
        Grasp {
            u,
            v,
            quality: self.quality[i],
            angle: self.angle[i],
            width: self.width[i],
        }
    }

    /// The highest-quality grasp among the pixels where `keep(index)` holds (index =
    /// `v · width + u`); the first such pixel in row-major order wins ties. `None` when no pixel
    /// is kept.
    pub fn best_where(&self, keep: impl Fn(usize) -> bool) -> Option<Grasp> {
        let mut best: Option<usize> = None;
        for (i, &q) in self.quality.iter().enumerate() {
            if keep(i) && best.is_none_or(|b| q > self.quality[b]) {
                best = Some(i);
            }
        }
        best.map(|i| self.at(i % self.image_width, i / self.image_width))
    }
}

impl GraspMaps {
    /// The best grasp inside each instance mask (element `i` is label `i + 1`; `None` for an
    /// empty mask): the `g_i = max_{(u,v) ∈ m_i} q(u, v)` of FuseBot's extraction policy, with
    /// the grasp that attains it. One pass over the image; ties go to the first pixel in
    /// row-major order. Fails when the masks and the maps differ in size.
    pub fn best_per_instance(
        &self,
        masks: &InstanceMasks,
    ) -> Result<Vec<Option<Grasp>>, VisionError> {
        masks_fit(masks, (self.image_width, self.image_height))?;
        let mut best: Vec<Option<usize>> = vec![None; masks.count()];
        for (i, &l) in masks.labels().iter().enumerate() {
            if l == 0 {
                continue;
            }
            let b = &mut best[l as usize - 1];
            if b.is_none_or(|j| self.quality[i] > self.quality[j]) {
                *b = Some(i);
            }
        }
        Ok(best
            .into_iter()
            .map(|b| b.map(|i| self.at(i % self.image_width, i / self.image_width)))
            .collect())
    }
}

/// Fills pixels without a reading (0) from their neighbours, ring by ring from the edge of each
/// hole inwards: every pass gives each empty pixel that touches filled pixels (8-neighbourhood)
/// their mean. Deterministic; an image with no reading at all stays all zero.
pub fn inpaint(depth: &DepthImage) -> DepthImage {
    let (w, h) = (depth.width(), depth.height());
    let mut cur: Vec<f32> = depth
        .as_slice()
        .iter()
        .map(|&d| if DepthImage::is_valid(d) { d } else { 0.0 })
        .collect();
    let mut holes: Vec<usize> = (0..w * h).filter(|&i| cur[i] == 0.0).collect();
    if holes.len() == w * h {
        return DepthImage::empty(w, h);
    }
    while !holes.is_empty() {
        let fills: Vec<(usize, f32)> = holes
            .iter()
            .filter_map(|&i| {
                let (u, v) = ((i % w) as isize, (i / w) as isize);
                let (mut sum, mut n) = (0.0f32, 0u32);
                for dv in -1..=1 {
                    for du in -1..=1 {
                        let (x, y) = (u + du, v + dv);
                        if x >= 0 && y >= 0 && (x as usize) < w && (y as usize) < h {
                            let d = cur[y as usize * w + x as usize];
                            if d > 0.0 {
                                sum += d;
                                n += 1;
                            }
                        }
                    }
                }
                (n > 0).then(|| (i, sum / n as f32))
            })
            .collect();
        for &(i, d) in &fills {
            cur[i] = d;
        }
        holes.retain(|&i| cur[i] == 0.0);
    }
    DepthImage::new(w, h, cur).expect("same size")
}

/// GG-CNN's input for the 300×300 window whose top-left pixel is `(u0, v0)` of an in-painted
/// depth image (metres): the window minus its mean, clipped to [−1, 1]. Pixels of the window
/// outside the image repeat the nearest edge pixel.
pub fn normalize_window(depth: &DepthImage, u0: isize, v0: isize) -> Vec<f32> {
    normalize_window_by(depth, u0, v0, None)
}

/// [`normalize_window`] minus `mean` instead of the window's own mean when one is given.
fn normalize_window_by(depth: &DepthImage, u0: isize, v0: isize, mean: Option<f32>) -> Vec<f32> {
    let (w, h) = (depth.width() as isize, depth.height() as isize);
    let mut x: Vec<f32> = (0..WINDOW as isize)
        .flat_map(|dv| (0..WINDOW as isize).map(move |du| (du, dv)))
        .map(|(du, dv)| {
            let u = (u0 + du).clamp(0, w - 1) as usize;
            let v = (v0 + dv).clamp(0, h - 1) as usize;
            depth.at(u, v)
        })
        .collect();
    let mean =
        mean.unwrap_or_else(|| (x.iter().map(|&d| d as f64).sum::<f64>() / x.len() as f64) as f32);
    for d in &mut x {
        *d = (*d - mean).clamp(-1.0, 1.0);
    }
    x
}

/// Top-left offsets along one image axis of `len` pixels for 300-pixel windows that overlap by
/// at least 60 pixels and cover the axis; a single window at 0 when `len ≤ 300` (the window
/// then extends past the image by edge repetition).
pub fn window_origins(len: usize) -> Vec<isize> {
    if len <= WINDOW {
        return vec![0];
    }
    let span = len - WINDOW;
    let n = 1 + span.div_ceil(WINDOW - 60);
    (0..n)
        .map(|k| ((k * span) as f64 / (n - 1) as f64).round() as isize)
        .collect()
}

/// Separable Gaussian blur of a row-major `w × h` map, σ in pixels, kernel radius ⌈4σ⌉, edges
/// repeated (scikit-image's `gaussian` with `mode="nearest"`, as GG-CNN uses).
pub fn gaussian_blur(data: &[f32], w: usize, h: usize, sigma: f32) -> Vec<f32> {
    let r = (4.0 * sigma).ceil() as isize;
    let mut k: Vec<f32> = (-r..=r)
        .map(|i| (-(i * i) as f32 / (2.0 * sigma * sigma)).exp())
        .collect();
    let total: f32 = k.iter().sum();
    k.iter_mut().for_each(|x| *x /= total);
    let clamp = |i: isize, n: usize| i.clamp(0, n as isize - 1) as usize;
    let mut tmp = vec![0.0f32; w * h];
    tmp.par_chunks_mut(w).enumerate().for_each(|(v, row)| {
        for (u, out) in row.iter_mut().enumerate() {
            *out = k
                .iter()
                .enumerate()
                .map(|(j, kw)| kw * data[v * w + clamp(u as isize + j as isize - r, w)])
                .sum();
        }
    });
    let mut out = vec![0.0f32; w * h];
    out.par_chunks_mut(w).enumerate().for_each(|(v, row)| {
        for (u, o) in row.iter_mut().enumerate() {
            *o = k
                .iter()
                .enumerate()
                .map(|(j, kw)| kw * tmp[clamp(v as isize + j as isize - r, h) * w + u])
                .sum();
        }
    });
    out
}

/// Runs GG-CNN over a whole depth frame (metres).
///
/// The frame is in-painted once, then covered by overlapping 300×300 windows
/// ([`window_origins`]: 3 × 2 windows for 640×480), each normalized by its own mean. The raw
/// outputs are blended with weights that fall linearly from a window's centre to its border,
/// so every pixel is dominated by the windows in which it sits most centrally, then
/// post-processed as GG-CNN does. Quality is set to 0 where the frame has no reading.
pub fn ggcnn_grasp_maps(net: &GgCnn, depth: &DepthImage) -> Result<GraspMaps, VisionError> {
    ggcnn_grasp_maps_windowed_by(net, depth, None)
}

/// [`ggcnn_grasp_maps`] with every window minus `mean` (metres) instead of its own mean when
/// one is given: what separates the windows' normalization from their other differences to the
/// fully convolutional pass ([`super::ggcnn_region`]).
pub fn ggcnn_grasp_maps_windowed_by(
    net: &GgCnn,
    depth: &DepthImage,
    mean: Option<f32>,
) -> Result<GraspMaps, VisionError> {
    let (w, h) = (depth.width(), depth.height());
    let filled = inpaint(depth);
    let mut acc = [
        vec![0.0f32; w * h],
        vec![0.0; w * h],
        vec![0.0; w * h],
        vec![0.0; w * h],
    ];
    let mut weight_sum = vec![0.0f32; w * h];
    let tent = |i: usize| (i.min(WINDOW - 1 - i) + 1) as f32;
    for &v0 in &window_origins(h) {
        for &u0 in &window_origins(w) {
            let out = net.forward(&normalize_window_by(&filled, u0, v0, mean))?;
            let maps = [&out.pos, &out.cos, &out.sin, &out.width];
            for dv in 0..WINDOW {
                let v = v0 as usize + dv;
                if v >= h {
                    break;
                }
                for du in 0..WINDOW {
                    let u = u0 as usize + du;
                    if u >= w {
                        break;
                    }
                    let wt = tent(du) * tent(dv);
                    let (src, dst) = (dv * WINDOW + du, v * w + u);
                    for (a, m) in acc.iter_mut().zip(maps) {
                        a[dst] += wt * m[src];
                    }
                    weight_sum[dst] += wt;
                }
            }
        }
    }
    let [pos, cos, sin, width] = acc.map(|a| {
        a.iter()
            .zip(&weight_sum)
            .map(|(x, s)| x / s)
            .collect::<Vec<f32>>()
    });
    let blended = RawOutput {
        pos,
        cos,
        sin,
        width,
    };
    let [mut quality, angle, width] = ggcnn_post_process(&blended, w, h);
    clip_quality(&mut quality, depth);
    Ok(GraspMaps {
        image_width: w,
        image_height: h,
        quality,
        angle,
        width,
        model: GraspModel::GgCnn,
    })
}

/// GG-CNN's post-processing of its raw outputs over a `w × h` image (row-major), as
/// `[quality, angle, width]`: quality = `pos` blurred with σ = 2 px, angle = atan2(sin, cos)/2
/// blurred with σ = 2 px, width = `width` × 150 px blurred with σ = 1 px. The quality is not
/// clipped yet ([`clip_quality`]).
pub(crate) fn ggcnn_post_process(raw: &RawOutput, w: usize, h: usize) -> [Vec<f32>; 3] {
    let angle: Vec<f32> = raw
        .sin
        .iter()
        .zip(&raw.cos)
        .map(|(s, c)| s.atan2(*c) / 2.0)
        .collect();
    let width: Vec<f32> = raw.width.iter().map(|x| x * 150.0).collect();
    [
        gaussian_blur(&raw.pos, w, h, 2.0),
        gaussian_blur(&angle, w, h, 2.0),
        gaussian_blur(&width, w, h, 1.0),
    ]
}

/// Makes a quality map a quality in `[0, 1]`: clipped to `[0, 1]` (GG-CNN's `pos` output is a
/// regression that strays outside, up to 2 on real frames), NaN and pixels without a depth
/// reading set to 0.
pub fn clip_quality(quality: &mut [f32], depth: &DepthImage) {
    for (q, &d) in quality.iter_mut().zip(depth.as_slice()) {
        *q = if DepthImage::is_valid(d) && !q.is_nan() {
            q.clamp(0.0, 1.0)
        } else {
            0.0
        };
    }
}

/// Settings of the analytic grasp model. Lengths in metres.
///
/// The `[perception.analytic]` table of a run configuration ([`crate::config`]); the names
/// there carry their unit (`margin_m`, …), every key is optional. The jaws are the run's
/// gripper (`[gripper]`, [`GripperSpec`]): its opening, finger thickness and pad width, and
/// the depth its fingers need beside the item ([`GripperSpec::jaw_clearance_m`]), the same the
/// policies' mask grasps and the simulator use.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct AnalyticParams {
    /// The gripper the maps are for: not a key of `[perception.analytic]` but the run's
    /// `[gripper]` ([`crate::policy::Perceiver::with_gripper`] sets it). Default a Robotiq
    /// 2F-85.
    #[serde(skip)]
    pub gripper: GripperSpec,
    /// Clearance kept between each finger and the item when the jaws open, metres. Default
    /// 0.005.
    #[serde(rename = "margin_m")]
    pub margin: f64,
    /// A drop in height of at least this much, along the closing axis, ends the item, metres.
    /// Default 0.01.
    #[serde(rename = "edge_drop_m")]
    pub edge_drop: f64,
    /// Pixels lower than this above the table are never grasp centres, metres. Default 0.005.
    #[serde(rename = "min_height_m")]
    pub min_height: f64,
    /// Number of closing-axis angles tried over [0, π). Default 8.
    pub angles: usize,
    /// Height spread (standard deviation over the flatness window) at which flatness drops to
    /// e^(−1/2), metres. Default 0.004.
    #[serde(rename = "flatness_sigma_m")]
    pub flatness_sigma: f64,
    /// Half-width of the square window over which flatness is measured, metres (converted to
    /// pixels at each pixel's depth, at least 1: 2 pixels at 0.5–0.8 m from a D415). Default
    /// 0.0023.
    #[serde(rename = "flatness_radius_m")]
    pub flatness_radius: f64,
    /// Parallel lines sampled across the pads. Default 5.
    pub pad_lines: usize,
    /// Spread of the item's edge distance across the pads, averaged over the two sides, at
    /// which the face-parallelism factor drops to e^(−1), metres: faces square to the closing
    /// axis score 1. Default 0.003.
    #[serde(rename = "face_tolerance_m")]
    pub face_tolerance: f64,
    /// Grasps are scored every `stride` pixels along both axes; the pixels between take the
    /// grasp of the grid point above-left of them (1 = every pixel), pixels. Default 2.
    #[serde(rename = "stride_px")]
    pub stride: usize,
}

impl Default for AnalyticParams {
    fn default() -> Self {
        Self {
            gripper: GripperSpec::default(),
            margin: 0.005,
            edge_drop: 0.01,
            min_height: 0.005,
            angles: 8,
            flatness_sigma: 0.004,
            flatness_radius: 0.0023,
            pad_lines: 5,
            face_tolerance: 0.003,
            stride: 2,
        }
    }
}

/// Heights above the table (world z, metres) of every pixel with a reading; NaN elsewhere.
pub fn heights(depth: &DepthImage, intrinsics: &Intrinsics, pose: &CameraPose) -> Vec<f32> {
    let w = depth.width();
    depth
        .as_slice()
        .iter()
        .enumerate()
        .map(|(i, &d)| {
            if !DepthImage::is_valid(d) {
                return f32::NAN;
            }
            let p = intrinsics.deproject((i % w) as f64, (i / w) as f64, d as f64);
            pose.camera_to_world(&p).z as f32
        })
        .collect()
}

/// The analytic top-down parallel-jaw grasp maps of one frame.
///
/// For each pixel at least `min_height` above the table and each of `angles` closing axes,
/// `pad_lines` lines parallel to the axis are laid across the finger pads (the gripper's
/// `pad_width_m`). On
/// each line that starts on the item (within `edge_drop` of the centre's height), the item's
/// extent is found by walking both ways until the surface drops by `edge_drop`. The jaws,
/// centred on the pixel, must open to the farthest edge plus `margin` on both sides, within
/// the gripper's `max_opening_m`; then the quality is the product of
/// - clearance: the worse side's fraction of finger-footprint samples (the gripper's
///   `finger_thickness_m` by `pad_width_m`) lying [`GripperSpec::jaw_clearance_m`] below the
///   centre (or without a reading),
/// - centring: 1 − ½·|e₁ − e₂|/(e₁ + e₂) for the farthest edge distances e₁, e₂,
/// - contact: the fraction of pad lines that start on the item,
/// - faces: exp(−(r₁ + r₂) / (2·face_tolerance)) for the spreads r₁, r₂ of the edge distances
///   across the pads on each side (0 for faces square to the axis; a corner or a diagonal
///   grasp spreads them),
/// - flatness: exp(−½ (σ_h / flatness_sigma)²) for the height spread σ_h over the square of
///   half-width `flatness_radius` around the pixel.
///
/// The best angle gives the pixel's quality, angle and opening (pixels). Pixel sizes come
/// from the depth at the pixel and the focal length `fx`. Quality 0 means no grasp.
pub fn analytic_grasp_maps(obs: &Observation, params: &AnalyticParams) -> GraspMaps {
    analytic_maps::<true>(obs, params, None)
}

/// [`analytic_grasp_maps`] where instance masks need them: every pixel of a mask has the
/// value the whole-frame maps give it (so [`GraspMaps::best_per_instance`] is the same), and
/// grid points whose `stride`-square holds no mask pixel are not scored (quality 0 there).
/// Fails when the masks and the frame differ in size.
pub fn analytic_grasp_maps_on_masks(
    obs: &Observation,
    params: &AnalyticParams,
    masks: &InstanceMasks,
) -> Result<GraspMaps, VisionError> {
    masks_fit(masks, (obs.depth.width(), obs.depth.height()))?;
    let needed = squares_holding(params, masks.width(), masks.height(), |i| {
        masks.labels()[i] != 0
    });
    Ok(analytic_maps::<true>(obs, params, Some(needed)))
}

/// The quality [`analytic_grasp_maps_on_masks`]'s maps on `masks` hold at their best pixel
/// where `keep` holds (row-major index): the quality of their [`GraspMaps::best_where`],
/// without the maps. Only the grid points whose value a kept pixel takes are scored, and an
/// angle is dropped once it cannot beat the best found so far. `None` when no pixel is kept.
/// Fails when the masks, the depth image and the intrinsics differ in size.
pub fn analytic_best_quality_where(
    obs: &Observation,
    params: &AnalyticParams,
    masks: &InstanceMasks,
    keep: impl Fn(usize) -> bool,
) -> Result<Option<f32>, VisionError> {
    let frame = AnalyticMaskQuality::new(obs, params, masks)?;
    let (w, h) = (obs.depth.width(), obs.depth.height());
    Ok(frame.best_among(obs, (0..w * h).filter(|&i| keep(i))))
}

/// [`analytic_best_quality_where`] for one mask at a time of one frame, with what every mask
/// shares (the pixels' heights, the grid squares holding a mask pixel) computed once.
#[derive(Debug, Clone)]
pub struct AnalyticMaskQuality {
    params: AnalyticParams,
    /// World heights per pixel ([`heights`]).
    z: Vec<f32>,
    /// The grid points whose square holds a mask pixel ([`squares_holding`]).
    on_masks: Vec<bool>,
}

impl AnalyticMaskQuality {
    /// What the masks of `obs` share; fails when the masks, the depth image and the intrinsics
    /// differ in size.
    pub fn new(
        obs: &Observation,
        params: &AnalyticParams,
        masks: &InstanceMasks,
    ) -> Result<Self, VisionError> {
        depth_fits_intrinsics(obs)?;
        let (w, h) = (obs.depth.width(), obs.depth.height());
        masks_fit(masks, (w, h))?;
        let labels = masks.labels();
        Ok(Self {
            params: params.clone(),
            z: heights(&obs.depth, &obs.intrinsics, &obs.pose),
            on_masks: squares_holding(params, w, h, |i| labels[i] != 0),
        })
    }

    /// The best quality the analytic maps on every mask hold inside mask `label` of `masks`
    /// (the masks and frame `obs` this was made for); `None` when the mask has no pixel, or
    /// when `obs` or `masks` is not the size this was made for.
    pub fn best_in_mask(
        &self,
        obs: &Observation,
        masks: &InstanceMasks,
        label: u16,
    ) -> Option<f32> {
        let (w, h) = (obs.depth.width(), obs.depth.height());
        if (masks.width(), masks.height()) != (w, h) || w * h != self.z.len() {
            return None;
        }
        let labels = masks.labels();
        let rect = masks.bounds(label)?;
        self.best_among(
            obs,
            rect.indices(masks.width()).filter(|&i| labels[i] == label),
        )
    }

    /// The best quality the maps hold at the pixels `kept` (row-major indices); `None` when
    /// there are none.
    fn best_among(&self, obs: &Observation, kept: impl Iterator<Item = usize>) -> Option<f32> {
        let params = &self.params;
        let depth = &obs.depth;
        let w = depth.width();
        let stride = params.stride.max(1);
        let scorer = AnalyticScorer::new(obs, params, &self.z);
        // The grid points whose value some kept pixel takes in the maps: its own, or its
        // square's when it is not a grid point but could be grasped (see the end of
        // `analytic_maps`), scored in row-major order.
        let mut takes = Vec::new();
        let mut any = false;
        for i in kept {
            any = true;
            let (u, v) = (i % w, i / w);
            let g = (v - v % stride) * w + (u - u % stride);
            if self.on_masks[g] && (i == g || scorer.scorable(u, v)) {
                takes.push(g);
            }
        }
        if !any {
            return None;
        }
        takes.sort_unstable();
        takes.dedup();
        // Every other kept pixel holds 0, the lowest quality.
        let mut best = 0.0f32;
        let mut starts = Vec::with_capacity(params.pad_lines.max(1));
        let mut last_best = None;
        for g in takes {
            let (u, v) = (g % w, g / w);
            if !scorer.scorable(u, v) {
                continue;
            }
            if let Some(b) = scorer.best_at::<true>((u, v), best, last_best, &mut starts) {
                last_best = Some(b.k);
                // `clip_quality`, as the maps have it.
                let q = if DepthImage::is_valid(depth.at(u, v)) && !b.quality.is_nan() {
                    b.quality.clamp(0.0, 1.0)
                } else {
                    0.0
                };
                best = best.max(q);
            }
        }
        Some(best)
    }
}

/// Per pixel (row-major, `w` × `h`): whether it is a grid point of `params.stride` whose
/// square holds a pixel where `holds` is true.
fn squares_holding(
    params: &AnalyticParams,
    w: usize,
    h: usize,
    holds: impl Fn(usize) -> bool,
) -> Vec<bool> {
    let stride = params.stride.max(1);
    let mut needed = vec![false; w * h];
    for i in (0..w * h).filter(|&i| holds(i)) {
        let (u, v) = (i % w, i / w);
        needed[(v - v % stride) * w + (u - u % stride)] = true;
    }
    needed
}

/// Fails unless `masks` are `size` (width, height) pixels.
pub(crate) fn masks_fit(masks: &InstanceMasks, size: (usize, usize)) -> Result<(), VisionError> {
    let found = (masks.width(), masks.height());
    if found != size {
        return Err(VisionError::size("instance masks", size, found));
    }
    Ok(())
}

/// Fails unless the depth image of `obs` is the size its intrinsics say.
fn depth_fits_intrinsics(obs: &Observation) -> Result<(), VisionError> {
    let k = &obs.intrinsics;
    let found = (obs.depth.width(), obs.depth.height());
    if found != (k.width, k.height) {
        return Err(VisionError::size("depth image", (k.width, k.height), found));
    }
    Ok(())
}

/// The analytic model's scoring of single grid points of one frame.
struct AnalyticScorer<'a> {
    obs: &'a Observation,
    params: &'a AnalyticParams,
    /// World heights per pixel ([`heights`]).
    z: &'a [f32],
    /// Per angle index: the angle in GG-CNN's (−π/2, π/2] and the image-axis steps (du, dv).
    axes: Vec<(f32, f64, f64)>,
}

/// The best angle of a grid point: its quality, angle index, angle (radians) and opening
/// (pixels).
#[derive(Debug, Clone, Copy)]
struct PointBest {
    quality: f32,
    k: usize,
    theta: f32,
    width_px: f32,
}

impl<'a> AnalyticScorer<'a> {
    fn new(obs: &'a Observation, params: &'a AnalyticParams, z: &'a [f32]) -> Self {
        let angles = params.angles.max(1);
        let axes = (0..angles)
            .map(|k| {
                let theta = std::f64::consts::PI * k as f64 / angles as f64;
                // Wrap into GG-CNN's (−π/2, π/2].
                let wrapped = if theta > std::f64::consts::FRAC_PI_2 {
                    theta - std::f64::consts::PI
                } else {
                    theta
                };
                (wrapped as f32, theta.cos(), -theta.sin())
            })
            .collect();
        Self {
            obs,
            params,
            z,
            axes,
        }
    }

    /// Whether grid point `(u, v)` is scored at all: a valid height at least `min_height`.
    fn scorable(&self, u: usize, v: usize) -> bool {
        let h0 = self.z[v * self.obs.depth.width() + u];
        !h0.is_nan() && h0 >= self.params.min_height as f32
    }

    /// The best angle of grid point `(u, v)` with a quality above `floor` (ties to the lowest
    /// angle index, as if the angles were tried in order and only a strictly better one
    /// replaced the best), or `None` when no angle beats `floor`. With `PRUNE`, angle `first`
    /// is tried first and an angle is dropped as soon as a factor known so far shows it cannot
    /// win; the result is the same as without. `starts` is a buffer reused across calls.
    fn best_at<const PRUNE: bool>(
        &self,
        (u, v): (usize, usize),
        floor: f32,
        first: Option<usize>,
        starts: &mut Vec<(f64, f64)>,
    ) -> Option<PointBest> {
        let (obs, params, z, axes) = (self.obs, self.params, self.z, &self.axes[..]);
        let depth = &obs.depth;
        let (w, h) = (depth.width(), depth.height());
        let fx = obs.intrinsics.fx;
        let jaws = &params.gripper;
        let jaw_depth = jaws.jaw_clearance_m();
        let lines = params.pad_lines.max(1);
        let sample = |u: f64, v: f64| -> Option<f32> {
            let (ui, vi) = (round_half_away(u), round_half_away(v));
            if ui < 0 || vi < 0 || ui >= w as i64 || vi >= h as i64 {
                return None;
            }
            Some(z[vi as usize * w + ui as usize])
        };
        let h0 = z[v * w + u];
        let px_per_m = fx / depth.at(u, v) as f64;
        let radius = crate::vision::segment::metres_to_pixels(
            params.flatness_radius,
            depth.at(u, v),
            &obs.intrinsics,
        );
        let flat = flatness(z, w, h, u, v, radius, params.flatness_sigma);
        let max_half_px = jaws.max_opening_m / 2.0 * px_per_m;
        let margin_px = params.margin * px_per_m;
        let finger_px = (jaws.finger_thickness_m * px_per_m).max(1.0);
        let (uf, vf) = (u as f64, v as f64);
        let pad_px = jaws.pad_width_m * px_per_m;
        let tol_px = params.face_tolerance * px_per_m;
        let item_floor = h0 - params.edge_drop as f32;
        let on_item = |s: Option<f32>| s.is_some_and(|s| !s.is_nan() && s >= item_floor);
        // The best so far: its quality (`floor` until an angle beats it) and the angle.
        let mut best_q = floor;
        let mut best: Option<PointBest> = None;
        let first = first.filter(|_| PRUNE);
        let order = first
            .into_iter()
            .chain((0..axes.len()).filter(|&k| Some(k) != first));
        for k in order {
            let (theta, du, dv) = axes[k];
            let best_k = best.map(|b| b.k);
            // Could an angle whose quality is at most `b` be the result?
            let may_win = |b: f32, best: f32, best_k: Option<usize>| {
                b > best || (b == best && best_k.is_some_and(|bk| k < bk))
            };
            let may_win_bounded =
                |b: f32, best: f32, best_k: Option<usize>| !PRUNE || may_win(b, best, best_k);
            // Parallel lines across the finger pads, offset along the perpendicular.
            starts.clear();
            let mut contact = 0usize;
            // The two outer lines first: the faces bound below then knows the widest spread
            // after two walks (nothing else depends on the lines' order).
            let line_order = (0..lines).map(|i| match i {
                0 => 0,
                1 => lines - 1,
                i => i - 1,
            });
            for j in line_order {
                let o = if lines == 1 {
                    0.0
                } else {
                    (j as f64 / (lines - 1) as f64 - 0.5) * pad_px
                };
                let s = (uf - o * dv, vf + o * du);
                contact += usize::from(on_item(sample(s.0, s.1)));
                starts.push(s);
            }
            // Every factor of the quality lies in [0, 1] and a rounded product of such factors
            // is at most each of them, so an angle is dropped as soon as a factor known so far
            // shows it cannot be the result: the maps are the same as without these bounds.
            let contact_bound = (contact as f64 / lines as f64).min(flat);
            if contact == 0 || !may_win_bounded(contact_bound as f32, best_q, best_k) {
                continue;
            }
            // Distance from a line's start to where the item ends, along ±axis.
            let edge = |(su, sv): (f64, f64), sign: f64| -> Option<f64> {
                let mut t = 1.0;
                while t + margin_px <= max_half_px {
                    if !on_item(sample(su + sign * t * du, sv + sign * t * dv)) {
                        return Some(t);
                    }
                    t += 1.0;
                }
                None
            };
            let (mut e1, mut e2) = ([f64::MAX, 0.0f64], [f64::MAX, 0.0f64]);
            let mut too_wide = false;
            for &(su, sv) in starts.iter() {
                if !on_item(sample(su, sv)) {
                    continue;
                }
                match (edge((su, sv), 1.0), edge((su, sv), -1.0)) {
                    (Some(a), Some(b)) => {
                        e1 = [e1[0].min(a), e1[1].max(a)];
                        e2 = [e2[0].min(b), e2[1].max(b)];
                    }
                    _ => {
                        too_wide = true;
                        break;
                    }
                }
                // The spreads only grow with more lines, so the faces factor of the lines so
                // far bounds the final one (the slack covers `exp`'s last bit).
                let faces_so_far = (-((e1[1] - e1[0]) + (e2[1] - e2[0])) / (2.0 * tol_px)).exp();
                let b = contact_bound.min(faces_so_far * (1.0 + 1e-9));
                if !may_win_bounded(b as f32, best_q, best_k) {
                    too_wide = true;
                    break;
                }
            }
            if too_wide {
                continue;
            }
            let half = e1[1].max(e2[1]) + margin_px;
            if half > max_half_px {
                continue;
            }
            let clear = |sign: f64| -> f64 {
                let steps = finger_px.ceil() as usize + 1;
                let mut ok = 0usize;
                for &(su, sv) in starts.iter() {
                    for j in 0..steps {
                        let t = half + finger_px * j as f64 / (steps - 1).max(1) as f64;
                        match sample(su + sign * t * du, sv + sign * t * dv) {
                            None => ok += 1,
                            Some(s) if s.is_nan() || s <= h0 - jaw_depth as f32 => ok += 1,
                            Some(_) => {}
                        }
                    }
                }
                ok as f64 / (steps * starts.len()) as f64
            };
            let centring = 1.0 - 0.5 * (e1[1] - e2[1]).abs() / (e1[1] + e2[1]);
            let contact = contact as f64 / lines as f64;
            let faces = (-((e1[1] - e1[0]) + (e2[1] - e2[0])) / (2.0 * tol_px)).exp();
            // The same bound, before each side's clearance is sampled.
            let bound = centring.min(faces).min(contact).min(flat);
            if !may_win_bounded(bound as f32, best_q, best_k) {
                continue;
            }
            let one_side = clear(1.0);
            if !may_win_bounded(bound.min(one_side) as f32, best_q, best_k) {
                continue;
            }
            let clearance = one_side.min(clear(-1.0));
            let q = (clearance * centring * flat * contact * faces) as f32;
            // Without the bounds, the angles are tried in order and only a strictly better one
            // replaces the best: the rule `may_win` reproduces.
            let wins = if PRUNE {
                may_win(q, best_q, best_k)
            } else {
                q > best_q
            };
            if wins {
                best_q = q;
                best = Some(PointBest {
                    quality: q,
                    k,
                    theta,
                    width_px: (2.0 * half) as f32,
                });
            }
        }
        best
    }
}

/// The analytic maps, scored at every grid point or only at those `needed` says (per pixel of
/// the frame, row-major; [`squares_holding`]). With `PRUNE` (always, but in the test that
/// checks it changes nothing) an angle is dropped once it cannot be a pixel's best.
fn analytic_maps<const PRUNE: bool>(
    obs: &Observation,
    params: &AnalyticParams,
    needed: Option<Vec<bool>>,
) -> GraspMaps {
    let depth = &obs.depth;
    let (w, h) = (depth.width(), depth.height());
    let stride = params.stride.max(1);
    let z = heights(&obs.depth, &obs.intrinsics, &obs.pose);
    let scorer = AnalyticScorer::new(obs, params, &z);
    let mut quality = vec![0.0f32; w * h];
    let mut angle = vec![0.0f32; w * h];
    let mut width = vec![0.0f32; w * h];
    quality
        .par_chunks_mut(w)
        .zip(angle.par_chunks_mut(w))
        .zip(width.par_chunks_mut(w))
        .enumerate()
        .for_each(|(v, ((q_row, a_row), w_row))| {
            if !v.is_multiple_of(stride) {
                return;
            }
            // The pad lines' starts, a buffer reused across pixels and angles.
            let mut starts: Vec<(f64, f64)> = Vec::with_capacity(params.pad_lines.max(1));
            // The best angle of the last grid point scored in this row: neighbours on one item
            // usually share it, so it is tried first and its quality prunes the others.
            let mut last_best: Option<usize> = None;
            for u in (0..w).step_by(stride) {
                if !scorer.scorable(u, v) || needed.as_ref().is_some_and(|n| !n[v * w + u]) {
                    continue;
                }
                if let Some(b) = scorer.best_at::<PRUNE>((u, v), 0.0, last_best, &mut starts) {
                    q_row[u] = b.quality;
                    a_row[u] = b.theta;
                    w_row[u] = b.width_px;
                    last_best = Some(b.k);
                }
            }
        });
    let z = &scorer.z;
    // A product of factors in [0, 1]; clipped all the same, as GG-CNN's is.
    clip_quality(&mut quality, depth);
    // Pixels between grid points take their grid point's grasp, when they could be grasped.
    if stride > 1 {
        for v in 0..h {
            for u in 0..w {
                let (gu, gv) = (u - u % stride, v - v % stride);
                let (i, g) = (v * w + u, gv * w + gu);
                if i == g || z[i].is_nan() || z[i] < params.min_height as f32 {
                    continue;
                }
                quality[i] = quality[g];
                angle[i] = angle[g];
                width[i] = width[g];
            }
        }
    }
    GraspMaps {
        image_width: w,
        image_height: h,
        quality,
        angle,
        width,
        model: GraspModel::Analytic,
    }
}

/// `x.round()` (halves away from zero) as an integer, for the pixel coordinates of the edge
/// walks: the same value as the floating-point `round`, which is a library call on baseline
/// x86-64, for every `|x| < 2^62` (`x − trunc(x)` is exact there). NaN gives 0.
#[inline]
fn round_half_away(x: f64) -> i64 {
    let i = x as i64;
    let f = x - i as f64;
    if f >= 0.5 {
        i.saturating_add(1)
    } else if f <= -0.5 {
        i.saturating_sub(1)
    } else {
        i
    }
}

/// exp(−½ (σ/sigma)²) for the standard deviation σ of the valid heights in the
/// (2·radius + 1)² pixels around (u, v).
fn flatness(z: &[f32], w: usize, h: usize, u: usize, v: usize, radius: usize, sigma: f64) -> f64 {
    let (mut n, mut sum, mut sum2) = (0.0f64, 0.0f64, 0.0f64);
    for y in v.saturating_sub(radius)..(v + radius + 1).min(h) {
        for x in u.saturating_sub(radius)..(u + radius + 1).min(w) {
            let s = z[y * w + x];
            if !s.is_nan() {
                n += 1.0;
                sum += s as f64;
                sum2 += (s as f64) * (s as f64);
            }
        }
    }
    let var = (sum2 / n - (sum / n).powi(2)).max(0.0);
    (-0.5 * var / (sigma * sigma)).exp()
}

/// A grasp-map source: GG-CNN when its weights are available, else the analytic model.
#[derive(Debug)]
pub enum GraspEstimator {
    /// GG-CNN with loaded weights.
    GgCnn(Box<GgCnn>),
    /// The analytic model.
    Analytic(AnalyticParams),
}

impl GraspEstimator {
    /// GG-CNN with the weights of `models`: a models directory holding
    /// [`super::weights::WEIGHTS_FILE`], or the weights file itself. A place without weights is
    /// an error naming it; nothing else is searched.
    pub fn ggcnn(models: &Path) -> Result<Self, VisionError> {
        let file = super::weights::weights_in(models);
        if !file.is_file() {
            return Err(VisionError::model(file, "no GG-CNN weights here"));
        }
        Ok(Self::GgCnn(Box::new(GgCnn::load(&file)?)))
    }

    /// The model this estimator runs.
    pub fn model(&self) -> GraspModel {
        match self {
            Self::GgCnn(_) => GraspModel::GgCnn,
            Self::Analytic(_) => GraspModel::Analytic,
        }
    }

    /// The grasp maps of one frame (checks that the depth image matches the intrinsics).
    pub fn grasp_maps(&self, obs: &Observation) -> Result<GraspMaps, VisionError> {
        depth_fits_intrinsics(obs)?;
        match self {
            Self::GgCnn(net) => ggcnn_grasp_maps_full(net, &obs.depth),
            Self::Analytic(p) => Ok(analytic_grasp_maps(obs, p)),
        }
    }

    /// The grasp maps of one frame where `masks` need them: as [`GraspEstimator::grasp_maps`]
    /// on every mask pixel. The analytic model scores only the masks
    /// ([`analytic_grasp_maps_on_masks`]); GG-CNN runs once over the rectangle around them
    /// ([`ggcnn_grasp_maps_on_masks`]).
    pub fn grasp_maps_on_masks(
        &self,
        obs: &Observation,
        masks: &InstanceMasks,
    ) -> Result<GraspMaps, VisionError> {
        depth_fits_intrinsics(obs)?;
        match self {
            Self::Analytic(p) => analytic_grasp_maps_on_masks(obs, p, masks),
            Self::GgCnn(net) => ggcnn_grasp_maps_on_masks(net, &obs.depth, masks),
        }
    }

    /// The quality the maps of [`GraspEstimator::grasp_maps_on_masks`] hold at their best
    /// pixel where `keep` holds (row-major index), `None` when no pixel is kept. The analytic
    /// model finds it without the maps ([`analytic_best_quality_where`]).
    pub fn best_quality_where(
        &self,
        obs: &Observation,
        masks: &InstanceMasks,
        keep: impl Fn(usize) -> bool,
    ) -> Result<Option<f32>, VisionError> {
        match self {
            Self::Analytic(p) => analytic_best_quality_where(obs, p, masks, keep),
            Self::GgCnn(_) => Ok(self
                .grasp_maps_on_masks(obs, masks)?
                .best_where(keep)
                .map(|g| g.quality)),
        }
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::example::{SceneBox, render_boxes};
    use crate::geometry::{CameraPose, Intrinsics};
    use nalgebra::{Point3, Vector3};

    fn scene(boxes: &[SceneBox]) -> Observation {
        render_boxes(
            &Intrinsics::d415_default(),
            &CameraPose::looking_down(Vector3::new(0.0, 0.0, 0.7)),
            boxes,
        )
    }

    fn pixel_of(obs: &Observation, x: f64, y: f64, z: f64) -> (usize, usize) {
        let (u, v) = obs
            .intrinsics
            .project(&obs.pose.world_to_camera(&Point3::new(x, y, z)))
            .unwrap();
        (u.round() as usize, v.round() as usize)
    }

    #[test]
    fn the_integer_rounding_is_f64_round() {
        let mut xs = vec![
            0.0,
            -0.0,
            0.5,
            -0.5,
            1.5,
            -1.5,
            2.5,
            -2.5,
            0.49999999999999994,
        ];
        xs.extend([
            -0.49999999999999994,
            4503599627370495.5,
            -4503599627370495.5,
            1e15 + 0.5,
        ]);
        let mut state = 0x9e37_79b9_7f4a_7c15u64;
        for _ in 0..100_000 {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            let x = (state >> 11) as f64 / (1u64 << 53) as f64;
            xs.push((x - 0.5) * 2000.0);
            xs.push(((x - 0.5) * 4000.0).round() / 2.0);
        }
        for x in xs {
            assert_eq!(round_half_away(x), x.round() as i64, "{x}");
        }
        assert_eq!(round_half_away(f64::NAN), 0);
    }

    #[test]
    fn quality_is_clipped_to_the_unit_interval() {
        let mut depth = DepthImage::new(4, 1, vec![0.5; 4]).unwrap();
        depth.set(3, 0, 0.0);
        let mut q = vec![2.0, -0.3, f32::NAN, 0.9];
        clip_quality(&mut q, &depth);
        assert_eq!(q, vec![1.0, 0.0, 0.0, 0.0]);
    }

    #[test]
    fn an_opening_is_capped_at_the_grippers() {
        let g = Grasp {
            u: 0,
            v: 0,
            quality: 1.0,
            angle: 0.0,
            width: 100.0,
        };
        // 100 px at 0.6 m with fx 600: 0.1 m, wider than either gripper opens.
        let default = GripperSpec::default();
        assert_eq!(g.opening_m(0.6, 600.0, &default), default.max_opening_m);
        let narrow = GripperSpec {
            max_opening_m: 0.04,
            pad_width_m: 0.02,
            ..GripperSpec::default()
        };
        assert_eq!(g.opening_m(0.6, 600.0, &narrow), 0.04);
        assert!((g.opening_m(0.12, 600.0, &narrow) - 0.02).abs() < 1e-12);
    }

    #[test]
    fn windows_cover_a_d415_frame_with_overlap() {
        assert_eq!(window_origins(640), vec![0, 170, 340]);
        assert_eq!(window_origins(480), vec![0, 180]);
        assert_eq!(window_origins(300), vec![0]);
        assert_eq!(window_origins(120), vec![0]);
        for len in [301, 541, 800, 1280] {
            let o = window_origins(len);
            assert_eq!(*o.last().unwrap() as usize + WINDOW, len);
            assert!(o.windows(2).all(|p| p[1] - p[0] <= (WINDOW - 60) as isize));
        }
    }

    #[test]
    fn blur_keeps_constants_and_mass() {
        let flat = gaussian_blur(&[2.5; 50 * 40], 50, 40, 2.0);
        assert!(flat.iter().all(|x| (x - 2.5).abs() < 1e-5));
        let mut spike = vec![0.0f32; 41 * 41];
        spike[20 * 41 + 20] = 1.0;
        let b = gaussian_blur(&spike, 41, 41, 2.0);
        assert!((b.iter().sum::<f32>() - 1.0).abs() < 1e-5);
        assert!(b[20 * 41 + 20] > b[20 * 41 + 22] && b[20 * 41 + 22] > b[20 * 41 + 24]);
    }

    #[test]
    fn inpainting_fills_holes_from_their_border() {
        let mut d = DepthImage::new(5, 5, vec![0.5; 25]).unwrap();
        for i in [6, 7, 8, 11, 12, 13, 16, 17, 18] {
            d.as_mut_slice()[i] = 0.0;
        }
        d.as_mut_slice()[0] = 0.7;
        let f = inpaint(&d);
        assert!(f.as_slice().iter().all(|&x| x > 0.49 && x < 0.71));
        assert!(
            inpaint(&DepthImage::empty(4, 4))
                .as_slice()
                .iter()
                .all(|&x| x == 0.0)
        );
    }

    #[test]
    fn normalized_window_has_zero_mean_and_is_clipped() {
        let mut d = DepthImage::new(310, 305, vec![0.6; 310 * 305]).unwrap();
        d.set(5, 5, 3.0);
        let x = normalize_window(&d, 0, 0);
        assert_eq!(x.len(), WINDOW * WINDOW);
        assert!(x.iter().all(|v| v.abs() <= 1.0));
        assert_eq!(x[5 * WINDOW + 5], 1.0);
    }

    #[test]
    fn analytic_grasp_is_best_at_the_centre_of_a_graspable_box_across_its_narrow_side() {
        // 4 cm along x (image u), 12 cm along y: the jaws must close along u (θ ≈ 0).
        let b = SceneBox::on_table(0.02, 0.03, [0.04, 0.12, 0.05], [200, 30, 30]);
        let obs = scene(&[b]);
        let maps = analytic_grasp_maps(&obs, &AnalyticParams::default());
        assert_eq!(maps.model, GraspModel::Analytic);
        let best = maps.best_where(|_| true).unwrap();
        let (cu, cv) = pixel_of(&obs, 0.02, 0.03, 0.05);
        assert!(best.quality > 0.8, "{best:?}");
        assert!(best.u.abs_diff(cu) <= 2, "{best:?} vs centre ({cu}, {cv})");
        assert!(best.angle.abs() < 0.2, "{best:?}");
        // Opening: the 4 cm side plus 5 mm each side, at 615/0.65 pixels per metre.
        let want = 0.05 * 615.0 / 0.65;
        assert!(
            (best.width - want as f32).abs() < 4.0,
            "{best:?}, want {want}"
        );
        // The table is never a grasp.
        let (tu, tv) = pixel_of(&obs, -0.2, -0.15, 0.0);
        assert_eq!(maps.at(tu, tv).quality, 0.0);
    }

    #[test]
    fn analytic_maps_are_for_the_gripper_given() {
        // A 7 cm wide box: at its centre the default 8.5 cm opening takes it across its width,
        // a 6 cm one cannot.
        let b = SceneBox::on_table(0.0, 0.0, [0.07, 0.16, 0.05], [200, 30, 30]);
        let obs = scene(&[b]);
        let (cu, cv) = pixel_of(&obs, 0.0, 0.0, 0.05);
        let wide = analytic_grasp_maps(&obs, &AnalyticParams::default());
        assert!(wide.at(cu, cv).quality > 0.5, "{:?}", wide.at(cu, cv));
        let narrow = AnalyticParams {
            gripper: GripperSpec {
                max_opening_m: 0.06,
                ..GripperSpec::default()
            },
            ..AnalyticParams::default()
        };
        let maps = analytic_grasp_maps(&obs, &narrow);
        assert_eq!(maps.at(cu, cv).quality, 0.0, "{:?}", maps.at(cu, cv));
    }

    #[test]
    fn best_grasp_per_instance_stays_inside_its_mask() {
        let boxes = [
            SceneBox::on_table(-0.1, 0.0, [0.04, 0.08, 0.05], [200, 30, 30]),
            SceneBox::on_table(0.1, 0.0, [0.12, 0.12, 0.03], [30, 200, 30]),
        ];
        let obs = scene(&boxes);
        let masks = crate::vision::DepthSegmenter::default()
            .segment_with_plane(&obs)
            .unwrap()
            .0;
        assert_eq!(masks.count(), 2);
        let maps = analytic_grasp_maps(&obs, &AnalyticParams::default());
        let best = maps.best_per_instance(&masks).unwrap();
        let (u, v) = pixel_of(&obs, -0.1, 0.0, 0.05);
        let narrow = masks.label_at(u, v) as usize - 1;
        let g = best[narrow].unwrap();
        assert_eq!(masks.label_at(g.u, g.v) as usize, narrow + 1);
        assert!(g.quality > 0.8, "{g:?}");
        // The 12 cm box is wider than the gripper every way: its best grasp is poor.
        let wide = 1 - narrow;
        assert!(
            best[wide].is_none_or(|g| g.quality < 0.3),
            "{:?}",
            best[wide]
        );
        let small = InstanceMasks::empty(3, 3);
        assert!(maps.best_per_instance(&small).is_err());
    }

    #[test]
    fn analytic_model_refuses_items_wider_than_the_gripper() {
        let obs = scene(&[SceneBox::on_table(
            0.0,
            0.0,
            [0.12, 0.12, 0.05],
            [200, 30, 30],
        )]);
        let maps = analytic_grasp_maps(&obs, &AnalyticParams::default());
        let (u, v) = pixel_of(&obs, 0.0, 0.0, 0.05);
        assert_eq!(maps.at(u, v).quality, 0.0);
    }

    #[test]
    fn analytic_model_needs_room_for_the_fingers() {
        // Two 4 cm boxes 3 mm apart: no room for a 10 mm finger between them.
        let obs = scene(&[
            SceneBox::on_table(-0.0215, 0.0, [0.04, 0.04, 0.05], [200, 30, 30]),
            SceneBox::on_table(0.0215, 0.0, [0.04, 0.04, 0.05], [30, 200, 30]),
        ]);
        let maps = analytic_grasp_maps(&obs, &AnalyticParams::default());
        let (u, v) = pixel_of(&obs, -0.0215, 0.0, 0.05);
        let g = maps.at(u, v);
        // Closing along u would put a finger in the gap; only the free v direction remains.
        assert!(g.quality > 0.8, "{g:?}");
        assert!(
            (g.angle.abs() - std::f32::consts::FRAC_PI_2).abs() < 0.2,
            "{g:?}"
        );
    }

    #[test]
    fn ggcnn_maps_cover_the_whole_frame() {
        let Some((net, _)) = crate::vision::ggcnn::tests::reference_model() else {
            return;
        };
        let b = SceneBox::on_table(0.0, 0.0, [0.05, 0.1, 0.05], [200, 30, 30]);
        let mut obs = scene(&[b]);
        obs.depth.set(3, 3, 0.0);
        let est = GraspEstimator::GgCnn(Box::new(net));
        let maps = est.grasp_maps(&obs).unwrap();
        assert_eq!(maps.model, GraspModel::GgCnn);
        assert_eq!((maps.image_width, maps.image_height), (640, 480));
        assert_eq!(maps.quality.len(), 640 * 480);
        assert!(
            maps.quality
                .iter()
                .chain(&maps.angle)
                .chain(&maps.width)
                .all(|x| x.is_finite())
        );
        assert_eq!(maps.at(3, 3).quality, 0.0);
        assert!(maps.quality.iter().all(|q| (0.0..=1.0).contains(q)));
        assert!(
            maps.angle
                .iter()
                .all(|a| a.abs() <= std::f32::consts::FRAC_PI_2 + 1e-4)
        );
        // GG-CNN rates the isolated box higher than the empty table far from it.
        let (cu, cv) = pixel_of(&obs, 0.0, 0.0, 0.05);
        let on_box = maps.at(cu, cv).quality;
        let table = maps.at(40, 40).quality;
        assert!(on_box > table, "box {on_box} vs table {table}");
    }

    /// Piles of rotated, stacked boxes with uniform depth noise of `noise` metres (peak to
    /// peak): edges at every angle, faces that are not square to any axis, jaws blocked by
    /// neighbours.
    pub(crate) fn noisy_piles(seed: u64, noise: f64) -> Observation {
        let mut state = seed.wrapping_mul(0x9e37_79b9_7f4a_7c15) | 1;
        let mut next = move || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 11) as f64 / (1u64 << 53) as f64
        };
        let mut boxes = Vec::new();
        for _ in 0..30 {
            let side = 0.02 + 0.1 * next();
            let size = [side, 0.02 + 0.1 * next(), 0.01 + 0.08 * next()];
            // Without noise: square, axis-aligned boxes, whose angles tie.
            let size = if noise == 0.0 {
                [side, side, size[2]]
            } else {
                size
            };
            let mut b = SceneBox::on_table(0.5 * next() - 0.25, 0.4 * next() - 0.2, size, [90; 3]);
            b.centre.z += 0.06 * next().powi(2);
            b.yaw = if noise == 0.0 {
                0.0
            } else {
                std::f64::consts::PI * next()
            };
            boxes.push(b);
        }
        let mut obs = scene(&boxes);
        for d in obs.depth.as_mut_slice() {
            if *d > 0.0 {
                *d += (noise * (next() - 0.5)) as f32;
            }
        }
        obs
    }

    #[test]
    fn the_bounds_on_the_analytic_quality_change_no_map() {
        // Clean frames have exact ties between angles (the lower index must win them); a
        // square box right under the camera ties its two axes.
        let square = scene(&[SceneBox::on_table(0.0, 0.0, [0.05, 0.05, 0.04], [90; 3])]);
        let frames = [(1, 0.004), (2, 0.004), (3, 0.0), (5, 0.0)]
            .map(|(seed, noise)| (seed, noise, noisy_piles(seed, noise)));
        for (seed, noise, obs) in frames.into_iter().chain([(0, 0.0, square)]) {
            for stride in [1, 2] {
                let p = AnalyticParams {
                    stride,
                    ..Default::default()
                };
                let pruned = analytic_maps::<true>(&obs, &p, None);
                let full = analytic_maps::<false>(&obs, &p, None);
                assert!(pruned.quality.iter().filter(|&&q| q > 0.0).count() > 100);
                assert_eq!(pruned, full, "seed {seed}, noise {noise}, stride {stride}");
            }
        }
    }

    #[test]
    fn maps_on_masks_are_the_frames_on_every_mask_pixel() {
        use crate::vision::{DepthSegmenter, Segmenter};
        let obs = noisy_piles(4, 0.004);
        let all = DepthSegmenter::default().segment(&obs).unwrap();
        assert!(all.count() > 5);
        // Every other mask: the maps are needed around half of the items.
        let kept = all.labels().iter().map(|&l| if l % 2 == 1 { l } else { 0 });
        let masks = InstanceMasks::from_labels(all.width(), all.height(), kept.collect()).unwrap();
        let p = AnalyticParams::default();
        let frame = analytic_grasp_maps(&obs, &p);
        let on_masks = analytic_grasp_maps_on_masks(&obs, &p, &masks).unwrap();
        let mut outside_scored = 0;
        for (i, &l) in masks.labels().iter().enumerate() {
            let same = (frame.quality[i], frame.angle[i], frame.width[i])
                == (on_masks.quality[i], on_masks.angle[i], on_masks.width[i]);
            if l != 0 {
                assert!(same, "pixel {i} of mask {l}");
            } else if on_masks.quality[i] > 0.0 {
                outside_scored += 1;
            }
        }
        let outside = frame
            .quality
            .iter()
            .zip(masks.labels())
            .filter(|(q, l)| **q > 0.0 && **l == 0);
        let outside = outside.count();
        assert!(
            2 * outside_scored < outside,
            "the region outside the masks is skipped: {outside_scored} of {outside} scored"
        );
        assert_eq!(
            frame.best_per_instance(&masks).unwrap(),
            on_masks.best_per_instance(&masks).unwrap()
        );
        let small = InstanceMasks::empty(4, 4);
        assert!(analytic_grasp_maps_on_masks(&obs, &p, &small).is_err());
    }

    #[test]
    fn the_best_quality_on_a_mask_is_the_maps_best() {
        use crate::vision::{DepthSegmenter, Segmenter};
        let mut compared = 0;
        for (seed, noise) in [(4, 0.004), (6, 0.004), (3, 0.0)] {
            let obs = noisy_piles(seed, noise);
            let masks = DepthSegmenter::default().segment(&obs).unwrap();
            for stride in [1, 2, 3] {
                let p = AnalyticParams {
                    stride,
                    ..Default::default()
                };
                let maps = analytic_grasp_maps_on_masks(&obs, &p, &masks).unwrap();
                let per_mask = AnalyticMaskQuality::new(&obs, &p, &masks).unwrap();
                let labels = masks.labels();
                for label in 1..=masks.count() as u16 {
                    let keep = |i: usize| labels[i] == label;
                    let from_maps = maps.best_where(keep).map(|g| g.quality);
                    let direct = analytic_best_quality_where(&obs, &p, &masks, keep).unwrap();
                    assert_eq!(
                        direct, from_maps,
                        "seed {seed}, stride {stride}, mask {label}"
                    );
                    assert_eq!(
                        per_mask.best_in_mask(&obs, &masks, label),
                        from_maps,
                        "seed {seed}, stride {stride}, mask {label}, one mask at a time"
                    );
                    compared += usize::from(from_maps.is_some_and(|q| q > 0.0));
                }
            }
            // A mask that keeps nothing has no best; one that keeps every pixel, the frame's.
            let p = AnalyticParams::default();
            assert_eq!(
                analytic_best_quality_where(&obs, &p, &masks, |_| false).unwrap(),
                None
            );
            let maps = analytic_grasp_maps_on_masks(&obs, &p, &masks).unwrap();
            assert_eq!(
                analytic_best_quality_where(&obs, &p, &masks, |_| true).unwrap(),
                maps.best_where(|_| true).map(|g| g.quality)
            );
        }
        assert!(compared > 20, "only {compared} masks with a grasp");
        let obs = noisy_piles(4, 0.004);
        let small = InstanceMasks::empty(4, 4);
        let p = AnalyticParams::default();
        assert!(analytic_best_quality_where(&obs, &p, &small, |_| true).is_err());
        assert!(AnalyticMaskQuality::new(&obs, &p, &small).is_err());
        let masks = crate::vision::DepthSegmenter::default()
            .segment(&obs)
            .unwrap();
        let per_mask = AnalyticMaskQuality::new(&obs, &p, &masks).unwrap();
        assert_eq!(per_mask.best_in_mask(&obs, &masks, 0), None);
        // Masks of another frame's size are refused, not indexed out of bounds.
        let other = InstanceMasks::from_labels(4, 4, vec![1; 16]).unwrap();
        assert_eq!(per_mask.best_in_mask(&obs, &other, 1), None);
        assert_eq!(
            per_mask.best_in_mask(&obs, &masks, masks.count() as u16 + 1),
            None
        );
    }

    #[test]
    fn a_models_path_without_weights_is_an_error() {
        let err = GraspEstimator::ggcnn(Path::new("/nonexistent/models"))
            .unwrap_err()
            .to_string();
        assert!(err.contains("/nonexistent/models"), "{err}");
    }
}
