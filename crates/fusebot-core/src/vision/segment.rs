//! Instance segmentation of one RGB-D frame into object masks.
//!
//! [`Segmenter`] is the seam for other segmenters (a learned one, say). [`DepthSegmenter`]
//! works from depth alone:
//! 0. small holes (no reading) enclosed by one surface are filled from that surface
//!    ([`super::hole_fill`], up to `hole_fill_max_m2`), so that a stereo camera's holes do not
//!    cut items in two;
//! 1. every pixel is lifted to the world frame with the intrinsics and `T_world_camera`;
//! 2. the table plane is the pose's z = 0, checked by a RANSAC plane fit over the pixels near
//!    it: when the fit finds a well-supported, nearly horizontal plane, heights are measured
//!    from the fitted plane instead (this absorbs small pose and calibration errors);
//! 3. pixels higher than `min_height` above the table, and inside the workspace box when the
//!    segmenter has one ([`DepthSegmenter::with_workspace`]), are foreground: the robot's arm,
//!    the room, bin walls or other tables outside the box are background, and so is the
//!    workspace's floor (within `min_height` of its lower face);
//! 4. neighbouring foreground pixels are separated where their 3D points jump apart (occluding
//!    edges, items of different heights touching) and at concave creases of the surface
//!    normal (where two items meet at the same depth);
//! 5. 4-connected components of what remains, over surfaces facing up (tilted less than
//!    `wall_angle`, with a normal measurable over ±`normal_step_m`), are the instances;
//!    components smaller than `min_area_m2` merge into the neighbour they share the longest
//!    border with, or are dropped when they touch none;
//! 6. the other foreground pixels (item sides, rims) then take the label of the nearest
//!    instance they connect to, so that two items with flush sides do not merge through them;
//! 7. (off by default) two instances whose non-side pixels meet across joined edges along at
//!    least `fragment_border_m` are fragments of one surface (cut apart by a hole and the band
//!    around it where normals cannot be measured) and merge.
//!
//! Every threshold is metric, so the result does not depend on the image's resolution: a
//! length `L` becomes `max(1, round(L · f / depth))` pixels at each pixel (`f` the mean focal
//! length, `depth` the pixel's), and a pixel counts for `(depth / fx) · (depth / fy)` square
//! metres of area (its footprint on a surface facing the camera).
//!
//! [`segment_frame`] prefers an external label image `frames/NNN.masks.png` when a scan has
//! one (0 = background, 1..N = instances, 8- or 16-bit: the WISDOM dataset's layout).

use super::error::VisionError;
use super::hole_fill::fill_surface_holes;
use crate::grid::GridSpec;
use crate::image::DepthImage;
use crate::io::FrameFiles;
use crate::io::ScanError;
use crate::io::png_image::read_labels_png_checked;
use crate::observation::Observation;
use rand::{Rng, SeedableRng};
use rayon::prelude::*;
use std::collections::HashMap;
use std::path::{Path, PathBuf};

/// Instance masks of one frame as a label image, row-major `(v, u)`: 0 = background,
/// 1..=count = instances.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct InstanceMasks {
    width: usize,
    height: usize,
    labels: Vec<u16>,
    count: usize,
    /// The bounding rectangle of each instance (element `i` is label `i + 1`).
    bounds: Vec<PixelRect>,
}

/// A rectangle of pixels: columns `u0..u1`, rows `v0..v1` (ends excluded).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PixelRect {
    /// First column.
    pub u0: usize,
    /// First row.
    pub v0: usize,
    /// One past the last column.
    pub u1: usize,
    /// One past the last row.
    pub v1: usize,
}

impl PixelRect {
    /// The row-major indices (`v · width + u`) of the rectangle's pixels in an image `width`
    /// pixels wide, in row-major order.
    pub fn indices(self, width: usize) -> impl Iterator<Item = usize> {
        (self.v0..self.v1).flat_map(move |v| (self.u0..self.u1).map(move |u| v * width + u))
    }
}

/// The bounding rectangle of each label 1..=count of a row-major label image.
fn label_bounds(labels: &[u16], width: usize, count: usize) -> Vec<PixelRect> {
    let mut b = vec![
        PixelRect {
            u0: usize::MAX,
            v0: usize::MAX,
            u1: 0,
            v1: 0,
        };
        count
    ];
    for (i, &l) in labels.iter().enumerate() {
        if l == 0 {
            continue;
        }
        let (u, v) = (i % width, i / width);
        let r = &mut b[l as usize - 1];
        r.u0 = r.u0.min(u);
        r.v0 = r.v0.min(v);
        r.u1 = r.u1.max(u + 1);
        r.v1 = r.v1.max(v + 1);
    }
    b
}

impl InstanceMasks {
    /// Wraps a label image. Labels are renumbered 1..=N in increasing order of their original
    /// values, so gaps in the numbering disappear. Fails when `labels.len() != width · height`.
    pub fn from_labels(width: usize, height: usize, labels: Vec<u16>) -> Result<Self, VisionError> {
        if labels.len() != width * height {
            return Err(VisionError::size(
                "label image",
                (width, height),
                (labels.len(), 1),
            ));
        }
        let mut present = vec![false; u16::MAX as usize + 1];
        for &l in &labels {
            present[l as usize] = true;
        }
        let mut map = vec![0u16; u16::MAX as usize + 1];
        let mut count = 0usize;
        for (l, &p) in present.iter().enumerate().skip(1) {
            if p {
                count += 1;
                map[l] = count as u16;
            }
        }
        let labels: Vec<u16> = labels.into_iter().map(|l| map[l as usize]).collect();
        let bounds = label_bounds(&labels, width, count);
        Ok(Self {
            width,
            height,
            labels,
            count,
            bounds,
        })
    }

    /// No instances.
    pub fn empty(width: usize, height: usize) -> Self {
        Self {
            width,
            height,
            labels: vec![0; width * height],
            count: 0,
            bounds: Vec::new(),
        }
    }

    /// The smallest rectangle holding every pixel of instance `label` (1-based); `None` for
    /// label 0 or a label above the count.
    pub fn bounds(&self, label: u16) -> Option<PixelRect> {
        let i = (label as usize).checked_sub(1)?;
        self.bounds.get(i).copied()
    }

    /// Width, pixels.
    pub fn width(&self) -> usize {
        self.width
    }

    /// Height, pixels.
    pub fn height(&self) -> usize {
        self.height
    }

    /// The number of instances N.
    pub fn count(&self) -> usize {
        self.count
    }

    /// The row-major label image.
    pub fn labels(&self) -> &[u16] {
        &self.labels
    }

    /// The label at column `u`, row `v` (0 = background). Panics outside the image.
    pub fn label_at(&self, u: usize, v: usize) -> u16 {
        self.labels[v * self.width + u]
    }

    /// The pixel count of each instance; element `i` is label `i + 1`. See
    /// [`InstanceMasks::areas_m2`] for areas that do not depend on the resolution.
    pub fn areas(&self) -> Vec<usize> {
        let mut a = vec![0; self.count];
        for &l in &self.labels {
            if l > 0 {
                a[l as usize - 1] += 1;
            }
        }
        a
    }

    /// The metric area of each instance (element `i` is label `i + 1`), square metres: the sum
    /// of its pixels' footprints `(depth / fx) · (depth / fy)` on a surface facing the camera,
    /// over pixels with a depth reading. `depth` and `intrinsics` are the frame's.
    pub fn areas_m2(
        &self,
        depth: &DepthImage,
        intrinsics: &crate::geometry::Intrinsics,
    ) -> Vec<f64> {
        let mut a = vec![0.0; self.count];
        for (&l, &d) in self.labels.iter().zip(depth.as_slice()) {
            if l > 0 && DepthImage::is_valid(d) {
                a[l as usize - 1] += pixel_area_m2(d, intrinsics);
            }
        }
        a
    }

    /// The row-major pixel indices (`v · width + u`) of instance `label` (1-based).
    pub fn pixels(&self, label: u16) -> Vec<usize> {
        let Some(rect) = self.bounds(label) else {
            return Vec::new();
        };
        rect.indices(self.width)
            .filter(|&i| self.labels[i] == label)
            .collect()
    }

    /// The boolean mask of instance `label` (1-based), row-major.
    pub fn mask(&self, label: u16) -> Vec<bool> {
        self.labels
            .iter()
            .map(|&l| label > 0 && l == label)
            .collect()
    }
}

/// Anything that turns a frame into instance masks.
pub trait Segmenter {
    /// The masks of one frame; the image size is the depth image's.
    fn segment(&self, obs: &Observation) -> Result<InstanceMasks, VisionError>;
}

/// The footprint of one pixel at `depth` metres on a surface facing the camera, m².
pub fn pixel_area_m2(depth: f32, intrinsics: &crate::geometry::Intrinsics) -> f64 {
    let d = depth as f64;
    (d / intrinsics.fx) * (d / intrinsics.fy)
}

/// A length of `metres` at `depth` metres from the camera, in whole pixels (at least 1).
pub fn metres_to_pixels(
    metres: f64,
    depth: f32,
    intrinsics: &crate::geometry::Intrinsics,
) -> usize {
    let f = 0.5 * (intrinsics.fx + intrinsics.fy);
    let px = (metres * f / depth as f64).round();
    if px.is_finite() && px >= 1.0 {
        px.min(1e4) as usize
    } else {
        1
    }
}

/// Settings of [`DepthSegmenter`]. Lengths in metres, angles in radians, areas in square
/// metres: nothing is in pixels, so the same scene at another resolution segments the same.
///
/// The `[perception.segment]` table of a run configuration ([`crate::config`]); the names there
/// carry their unit (`min_height_m`, `crease_angle_rad`, …), every key is optional.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SegmentParams {
    /// Pixels higher than this above the table are foreground, metres. Default 0.008.
    #[serde(rename = "min_height_m")]
    pub min_height: f64,
    /// Neighbouring pixels whose 3D points lie farther apart than
    /// `max(depth_jump, depth_jump_ratio · depth)` are separated, metres. Default 0.01.
    #[serde(rename = "depth_jump_m")]
    pub depth_jump: f64,
    /// The depth-proportional part of the jump threshold (noise grows with depth), a fraction
    /// of the depth. Default 0.015.
    pub depth_jump_ratio: f64,
    /// Concave creases sharper than this separate neighbours, radians. Default 40° (0.698).
    #[serde(rename = "crease_angle_rad")]
    pub crease_angle: f64,
    /// Half-baseline of the finite differences for surface normals, metres (converted to
    /// pixels at each pixel's depth; also how far beyond an edge creases are judged). Default
    /// 0.0033.
    pub normal_step_m: f64,
    /// Components smaller than this merge into a neighbour or are dropped, m² (pixel
    /// footprints, see [`InstanceMasks::areas_m2`]). Default 1.2e-4.
    pub min_area_m2: f64,
    /// Surfaces tilted more than this from horizontal are item sides: they do not connect
    /// items and take the label of the nearest top surface, radians. Default 60° (1.047).
    #[serde(rename = "wall_angle_rad")]
    pub wall_angle: f64,
    /// RANSAC: pixels within this distance of z = 0 are plane candidates, metres. Default 0.02.
    #[serde(rename = "plane_band_m")]
    pub plane_band: f64,
    /// RANSAC: inlier distance, metres. Default 0.004.
    #[serde(rename = "plane_inlier_m")]
    pub plane_inlier: f64,
    /// RANSAC: hypotheses tried. Default 64.
    pub plane_iterations: usize,
    /// RANSAC: a fitted plane is used only if tilted less than this from horizontal, radians.
    /// Default 10° (0.175).
    #[serde(rename = "plane_max_tilt_rad")]
    pub plane_max_tilt: f64,
    /// RANSAC: a fitted plane is used only if this fraction of the candidates are inliers.
    /// Default 0.5.
    pub plane_min_support: f64,
    /// Enclosed holes up to this area (m², pixel footprints at the depth of the hole's rim)
    /// whose rim lies on one surface are filled from it before segmenting
    /// ([`super::hole_fill`]); 0 fills nothing. Default 3e-4 (a disc of 1 cm radius: the D4xx
    /// model's holes are at most 8 mm in radius).
    pub hole_fill_max_m2: f64,
    /// Two masks whose upward-facing (or normal-less) pixels meet across joined edges (no
    /// jump, no crease) along at least this much border are fragments of one surface and
    /// merge, metres; 0 merges nothing. Default 0 (off): at 0.0066 m (twice `normal_step_m`)
    /// it also merges touching items, and `perception-eval` on calibration seeds 1000–1019
    /// lost recall with it (plain 640×480 0.933 → 0.898, dressed 0.870 → 0.773).
    pub fragment_border_m: f64,
}

impl Default for SegmentParams {
    fn default() -> Self {
        Self {
            min_height: 0.008,
            depth_jump: 0.01,
            depth_jump_ratio: 0.015,
            crease_angle: 40f64.to_radians(),
            // 3 pixels at 0.58–0.81 m from a D415 (f = 615 px), the previous fixed 3 pixels.
            normal_step_m: 0.0033,
            // 100 pixels at 0.67 m from a D415: about 11 mm × 11 mm.
            min_area_m2: 1.2e-4,
            wall_angle: 60f64.to_radians(),
            plane_band: 0.02,
            plane_inlier: 0.004,
            plane_iterations: 64,
            plane_max_tilt: 10f64.to_radians(),
            plane_min_support: 0.5,
            hole_fill_max_m2: 3e-4,
            fragment_border_m: 0.0,
        }
    }
}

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

    fn height(&self, p: &[f32; 3]) -> f32 {
        (self.normal[0] * p[0] as f64
            + self.normal[1] * p[1] as f64
            + self.normal[2] * p[2] as f64
            + self.offset) as f32
    }
}

/// The depth-only segmenter described in the module docs.
#[derive(Debug, Clone, Default)]
pub struct DepthSegmenter {
    /// Its settings.
    pub params: SegmentParams,
    /// The workspace box (`scan.toml` `[workspace]`, world frame, metres): pixels whose world
    /// point lies outside `[min, max)` are background. Heights (z) are measured from the table
    /// plane the segmenter uses ([`TablePlane`]), x and y from the pose. `None`: every pixel
    /// above the table may be foreground.
    pub workspace: Option<GridSpec>,
}

impl Segmenter for DepthSegmenter {
    fn segment(&self, obs: &Observation) -> Result<InstanceMasks, VisionError> {
        self.segment_with_plane(obs).map(|(m, _)| m)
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
    /// A segmenter with the given settings.
    pub fn new(params: SegmentParams) -> Self {
        Self {
            params,
            workspace: None,
        }
    }

    /// The same segmenter keeping only pixels inside `workspace` (see
    /// [`DepthSegmenter::workspace`]).
    pub fn with_workspace(self, workspace: GridSpec) -> Self {
        Self {
            workspace: Some(workspace),
            ..self
        }
    }

    /// Whether a world point (metres) at `height` above the table plane is foreground: higher
    /// than `min_height` above the table and, with a workspace, inside its box and higher than
    /// `min_height` above its floor.
    fn is_foreground(&self, q: &[f32; 3], height: f32) -> bool {
        let min_height = self.params.min_height as f32;
        if q[0].is_nan() || height <= min_height {
            return false;
        }
        let Some(ws) = &self.workspace else {
            return true;
        };
        let (lo, hi) = (ws.min(), ws.max());
        let inside = |x: f32, a: usize| x as f64 >= lo[a] && (x as f64) < hi[a];
        inside(q[0], 0)
            && inside(q[1], 1)
            && inside(height, 2)
            && height as f64 > lo[2] + self.params.min_height
    }

    /// The world-frame point of every pixel (metres), NaN where there is no reading.
    fn world_points(obs: &Observation) -> Vec<[f32; 3]> {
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

    /// Segments a frame and also returns the table plane it used.
    pub fn segment_with_plane(
        &self,
        obs: &Observation,
    ) -> Result<(InstanceMasks, TablePlane), VisionError> {
        let p = &self.params;
        let (w, h) = (obs.depth.width(), obs.depth.height());
        let k = &obs.intrinsics;
        if (w, h) != (k.width, k.height) {
            return Err(VisionError::size(
                "depth image",
                (k.width, k.height),
                (w, h),
            ));
        }
        let filled;
        let obs = if p.hole_fill_max_m2 > 0.0 {
            filled = Observation {
                depth: fill_surface_holes(
                    &obs.depth,
                    k,
                    p.hole_fill_max_m2,
                    p.depth_jump,
                    p.depth_jump_ratio,
                ),
                ..obs.clone()
            };
            &filled
        } else {
            obs
        };
        let points = Self::world_points(obs);
        let plane = self.table_plane(&points);
        let depth = obs.depth.as_slice();
        let fg: Vec<bool> = points
            .iter()
            .map(|q| self.is_foreground(q, plane.height(q)))
            .collect();
        if !fg.iter().any(|&f| f) {
            return Ok((InstanceMasks::empty(w, h), plane));
        }
        let (jump, ratio) = (p.depth_jump as f32, p.depth_jump_ratio as f32);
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
        // Along the optical axis over the `normal_step_m` of a normal's finite differences
        // (pixel `a` the centre): a steep wall changes depth quickly but smoothly, and keeps
        // its normal.
        let depth_jumps = |a: usize, b: usize| {
            let (da, db) = (depth[a], depth[b]);
            (da - db).abs() > steps[a] as f32 * jump.max(ratio * da.min(db))
        };
        // In 3D, for neighbours: also catches an occluding edge whose two sides happen to lie at
        // the same depth (a wall behind a lower item's far edge) but centimetres apart.
        let jumps = |a: usize, b: usize| {
            let limit = jump.max(ratio * depth[a].min(depth[b]));
            let (pa, pb) = (points[a], points[b]);
            let d2: f32 = (0..3).map(|c| (pa[c] - pb[c]) * (pa[c] - pb[c])).sum();
            d2 > limit * limit
        };
        let normals = Self::normals(&points, &fg, &steps, w, h, &depth_jumps);
        let cos_crease = p.crease_angle.cos() as f32;
        // Whether the edge between two neighbouring foreground pixels is a concave crease, judged
        // from the normals `normal_step_m` beyond each of them (their difference windows do not
        // overlap the edge).
        let crease = |a_side: Option<usize>, b_side: Option<usize>| -> bool {
            let (Some(i), Some(j)) = (a_side, b_side) else {
                return false;
            };
            let (ni, nj) = (normals[i], normals[j]);
            if ni[0].is_nan() || nj[0].is_nan() {
                return false;
            }
            let dot = ni[0] * nj[0] + ni[1] * nj[1] + ni[2] * nj[2];
            if dot > cos_crease {
                return false;
            }
            let (pi, pj) = (points[i], points[j]);
            let convexity: f32 = (0..3).map(|c| (ni[c] - nj[c]) * (pi[c] - pj[c])).sum();
            convexity <= 0.0
        };
        // joined_right[i]: pixel i and its right neighbour belong together; joined_down likewise.
        let mut joined_right = vec![false; w * h];
        let mut joined_down = vec![false; w * h];
        for v in 0..h {
            for u in 0..w {
                let i = v * w + u;
                if !fg[i] {
                    continue;
                }
                let s = steps[i];
                if u + 1 < w && fg[i + 1] && !jumps(i, i + 1) {
                    let a = (u >= s).then(|| i - s);
                    let b = (u + 1 + s < w).then(|| i + 1 + s);
                    joined_right[i] = !crease(a.filter(|&x| fg[x]), b.filter(|&x| fg[x]));
                }
                if v + 1 < h && fg[i + w] && !jumps(i, i + w) {
                    let a = (v >= s).then(|| i - s * w);
                    let b = (v + 1 + s < h).then(|| i + (1 + s) * w);
                    joined_down[i] = !crease(a.filter(|&x| fg[x]), b.filter(|&x| fg[x]));
                }
            }
        }
        // Steep surfaces (item sides) and pixels without a reliable normal (within
        // `normal_step_m` of an edge) neither seed nor join components: two items whose sides
        // are flush would otherwise merge through them. They join a component afterwards.
        let cos_wall = p.wall_angle.cos() as f32;
        let seed: Vec<bool> = (0..w * h)
            .map(|i| fg[i] && normals[i][2] >= cos_wall)
            .collect();
        let seed_right: Vec<bool> = (0..w * h)
            .map(|i| joined_right[i] && seed[i] && seed[i + 1])
            .collect();
        let seed_down: Vec<bool> = (0..w * h)
            .map(|i| joined_down[i] && seed[i] && seed[i + w])
            .collect();
        let mut comp = vec![u32::MAX; w * h];
        let mut areas: Vec<f64> = Vec::new();
        let mut stack = Vec::new();
        for start in 0..w * h {
            if !seed[start] || comp[start] != u32::MAX {
                continue;
            }
            let id = areas.len() as u32;
            comp[start] = id;
            stack.push(start);
            let mut area = 0.0;
            while let Some(i) = stack.pop() {
                area += pixel_area_m2(depth[i], k);
                for (j, joined) in neighbours(i, w, h, &seed_right, &seed_down) {
                    if joined && comp[j] == u32::MAX {
                        comp[j] = id;
                        stack.push(j);
                    }
                }
            }
            areas.push(area);
        }
        let owner = merge_small(&comp, &seed, &areas, w, h, p.min_area_m2);
        // Labels 1..N in order of first appearance (row-major); 0 for dropped components.
        let mut label_of_root = vec![0u16; areas.len()];
        let mut count = 0usize;
        let mut labels = vec![0u16; w * h];
        for (i, &c) in comp.iter().enumerate() {
            if c == u32::MAX {
                continue;
            }
            let Some(root) = owner[c as usize] else {
                continue;
            };
            let l = &mut label_of_root[root as usize];
            if *l == 0 {
                let Ok(next) = u16::try_from(count + 1) else {
                    continue;
                };
                count += 1;
                *l = next;
            }
            labels[i] = *l;
        }
        // Sides take the label of the nearest labelled pixel, first across joined edges only,
        // then across any foreground neighbour (a side cut off by jumps on both edges).
        for respect_cuts in [true, false] {
            let mut queue: std::collections::VecDeque<usize> =
                (0..w * h).filter(|&i| labels[i] > 0).collect();
            while let Some(i) = queue.pop_front() {
                for (j, joined) in neighbours(i, w, h, &joined_right, &joined_down) {
                    let open = if respect_cuts { joined } else { fg[j] };
                    if open && labels[j] == 0 && fg[j] && !seed[j] {
                        labels[j] = labels[i];
                        queue.push_back(j);
                    }
                }
            }
        }
        let not_side: Vec<bool> = normals
            .iter()
            .map(|n| n[0].is_nan() || n[2] >= cos_wall)
            .collect();
        let count = merge_fragments(
            &mut labels,
            count,
            (w, h),
            (&joined_right, &joined_down),
            &not_side,
            depth,
            k,
            p.fragment_border_m,
        );
        let bounds = label_bounds(&labels, w, count);
        Ok((
            InstanceMasks {
                width: w,
                height: h,
                labels,
                count,
                bounds,
            },
            plane,
        ))
    }

    /// Unit surface normals (world frame, towards the camera) from central differences over
    /// ±`steps[i]` pixels at each pixel `i`; NaN where a difference would cross a depth jump,
    /// leave the foreground or the image.
    fn normals(
        points: &[[f32; 3]],
        fg: &[bool],
        steps: &[usize],
        w: usize,
        h: usize,
        jumps: &(dyn Fn(usize, usize) -> bool + Sync),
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
                if [l, r, t, b].iter().any(|&j| !fg[j] || jumps(i, j)) {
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
}

/// Step 7 of the segmenter: labels whose pixels meet across joined edges (no depth jump, no
/// crease) between pixels that are not item sides (facing up, or without a measurable normal)
/// along at least `min_border_m` metres of border (each such edge counts `depth / f` metres)
/// are one surface cut apart (by a sensor hole and the band around it where normals cannot be
/// measured) and merge. Labels are renumbered 1..N in order of first appearance; returns N.
#[allow(clippy::too_many_arguments)]
fn merge_fragments(
    labels: &mut [u16],
    count: usize,
    (w, h): (usize, usize),
    (right, down): (&[bool], &[bool]),
    not_side: &[bool],
    depth: &[f32],
    k: &crate::geometry::Intrinsics,
    min_border_m: f64,
) -> usize {
    if min_border_m.is_nan() || min_border_m <= 0.0 || count < 2 {
        return count;
    }
    let f = 0.5 * (k.fx + k.fy);
    let mut border: std::collections::BTreeMap<(u16, u16), f64> = Default::default();
    for i in 0..w * h {
        let a = labels[i];
        if a == 0 || !not_side[i] {
            continue;
        }
        let across = [
            (right[i] && i % w + 1 < w).then_some(i + 1),
            (down[i] && i + w < w * h).then_some(i + w),
        ];
        for j in across.into_iter().flatten() {
            let b = labels[j];
            if b == 0 || b == a || !not_side[j] {
                continue;
            }
            *border.entry((a.min(b), a.max(b))).or_default() += depth[i] as f64 / f;
        }
    }
    let mut parent: Vec<u16> = (0..=count as u16).collect();
    fn root(parent: &mut [u16], mut x: u16) -> u16 {
        while parent[x as usize] != x {
            parent[x as usize] = parent[parent[x as usize] as usize];
            x = parent[x as usize];
        }
        x
    }
    let mut merged = false;
    for (&(a, b), &len) in &border {
        if len >= min_border_m {
            let (ra, rb) = (root(&mut parent, a), root(&mut parent, b));
            if ra != rb {
                parent[ra.max(rb) as usize] = ra.min(rb);
                merged = true;
            }
        }
    }
    if !merged {
        return count;
    }
    let mut new_of_root = vec![0u16; count + 1];
    let mut n = 0u16;
    for l in labels.iter_mut().filter(|l| **l > 0) {
        let r = root(&mut parent, *l) as usize;
        if new_of_root[r] == 0 {
            n += 1;
            new_of_root[r] = n;
        }
        *l = new_of_root[r];
    }
    n as usize
}

/// The 4-neighbours of pixel `i` in a `w × h` image with whether the edge to each is joined
/// (`right[i]`: `i` and `i + 1`; `down[i]`: `i` and `i + w`).
fn neighbours(
    i: usize,
    w: usize,
    h: usize,
    right: &[bool],
    down: &[bool],
) -> impl Iterator<Item = (usize, bool)> {
    let (u, v) = (i % w, i / w);
    [
        (u + 1 < w).then(|| (i + 1, right[i])),
        (u > 0).then(|| (i - 1, right[i - 1])),
        (v + 1 < h).then(|| (i + w, down[i])),
        (v > 0).then(|| (i - w, down[i - w])),
    ]
    .into_iter()
    .flatten()
}

/// Merges components below `min_area` (m²) into the neighbouring component with which they
/// share the longest border (smallest first), or drops them when they touch none. Returns,
/// for each component, the component it ends up in, or `None` when dropped.
fn merge_small(
    comp: &[u32],
    fg: &[bool],
    areas: &[f64],
    w: usize,
    h: usize,
    min_area: f64,
) -> Vec<Option<u32>> {
    let n = areas.len();
    let mut parent: Vec<u32> = (0..n as u32).collect();
    let mut area = areas.to_vec();
    let mut border: Vec<HashMap<u32, usize>> = vec![HashMap::new(); n];
    let small = |c: u32| areas[c as usize] < min_area;
    for v in 0..h {
        for u in 0..w {
            let i = v * w + u;
            if !fg[i] {
                continue;
            }
            for j in [(u + 1 < w).then(|| i + 1), (v + 1 < h).then(|| i + w)]
                .into_iter()
                .flatten()
            {
                let (a, b) = (comp[i], comp[j]);
                if fg[j] && a != b && (small(a) || small(b)) {
                    *border[a as usize].entry(b).or_default() += 1;
                    *border[b as usize].entry(a).or_default() += 1;
                }
            }
        }
    }
    fn find(parent: &mut [u32], mut c: u32) -> u32 {
        while parent[c as usize] != c {
            let g = parent[parent[c as usize] as usize];
            parent[c as usize] = g;
            c = g;
        }
        c
    }
    let mut dropped = vec![false; n];
    let mut order: Vec<u32> = (0..n as u32).filter(|&c| small(c)).collect();
    order.sort_by(|&a, &b| {
        areas[a as usize]
            .total_cmp(&areas[b as usize])
            .then(a.cmp(&b))
    });
    for c in order {
        let root = find(&mut parent, c);
        if area[root as usize] >= min_area {
            continue;
        }
        let mut totals: HashMap<u32, usize> = HashMap::new();
        for (&other, &len) in &border[c as usize] {
            let r = find(&mut parent, other);
            if r != root && !dropped[r as usize] {
                *totals.entry(r).or_default() += len;
            }
        }
        // Longest border wins; the lower id breaks ties, for determinism.
        match totals
            .into_iter()
            .max_by_key(|&(r, len)| (len, std::cmp::Reverse(r)))
        {
            Some((target, _)) => {
                parent[root as usize] = target;
                area[target as usize] += area[root as usize];
            }
            None => dropped[root as usize] = true,
        }
    }
    (0..n as u32)
        .map(|c| {
            let r = find(&mut parent, c);
            (!dropped[r as usize] && area[r as usize] >= min_area).then_some(r)
        })
        .collect()
}

/// Where a frame's masks came from.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum MaskSource {
    /// The scan's own label image.
    External(PathBuf),
    /// The segmenter passed in.
    Segmenter,
}

/// Reads an external label image (8- or 16-bit greyscale PNG, 0 = background, 1..N =
/// instances) and checks that it is `width × height` pixels.
pub fn read_external_masks(
    path: &Path,
    width: usize,
    height: usize,
) -> Result<InstanceMasks, VisionError> {
    // Checked from the PNG header, before a pixel is decoded.
    let size = |w: usize, h: usize| {
        if (w, h) == (width, height) {
            Ok(())
        } else {
            Err(ScanError::field(
                path,
                "width × height",
                format!("{w}×{h}"),
                format!("instance masks must be {width}×{height} pixels, the depth image's size"),
            ))
        }
    };
    let (w, h, labels) = read_labels_png_checked(path, "instance masks", Some(&size))?;
    InstanceMasks::from_labels(w, h, labels)
}

/// The masks of one frame of a scan: its `frames/NNN.masks.png` when present, else
/// `segmenter`'s output on `obs` (the frame's loaded observation).
pub fn segment_frame(
    frame: &FrameFiles,
    obs: &Observation,
    segmenter: &dyn Segmenter,
) -> Result<(InstanceMasks, MaskSource), VisionError> {
    match &frame.masks {
        Some(path) => Ok((
            read_external_masks(path, obs.depth.width(), obs.depth.height())?,
            MaskSource::External(path.clone()),
        )),
        None => Ok((segmenter.segment(obs)?, MaskSource::Segmenter)),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::example::{SceneBox, render_boxes};
    use crate::geometry::{CameraPose, Intrinsics};
    use nalgebra::{Point3, Vector3};

    fn camera() -> (Intrinsics, CameraPose) {
        (
            Intrinsics::d415_default(),
            CameraPose::looking_down(Vector3::new(0.0, 0.0, 0.7)),
        )
    }

    /// The label under the top-face centre of a box.
    fn label_under(masks: &InstanceMasks, obs: &Observation, b: &SceneBox) -> u16 {
        let centre = Point3::new(b.centre.x, b.centre.y, b.centre.z + b.half[2]);
        let (u, v) = obs
            .intrinsics
            .project(&obs.pose.world_to_camera(&centre))
            .unwrap();
        masks.label_at(u.round() as usize, v.round() as usize)
    }

    #[test]
    fn each_mask_has_its_bounding_rectangle() {
        // 4 × 3: label 7 at (1, 0) and (2, 2), label 3 at (0, 1); renumbered 3 → 1, 7 → 2.
        let labels = vec![0, 7, 0, 0, 3, 0, 0, 0, 0, 0, 7, 0];
        let m = InstanceMasks::from_labels(4, 3, labels).unwrap();
        let rect = |u0, v0, u1, v1| Some(PixelRect { u0, v0, u1, v1 });
        assert_eq!(m.bounds(1), rect(0, 1, 1, 2));
        assert_eq!(m.bounds(2), rect(1, 0, 3, 3));
        assert_eq!((m.bounds(0), m.bounds(3)), (None, None));
        assert_eq!(m.pixels(2), vec![1, 10]);
        assert_eq!(m.bounds(2).unwrap().indices(4).count(), 6);
        assert_eq!(InstanceMasks::empty(4, 3).bounds(1), None);
        // The segmenter's masks carry theirs too.
        let (k, pose) = camera();
        let b = SceneBox::on_table(0.05, -0.03, [0.08, 0.06, 0.05], [200, 30, 30]);
        let obs = render_boxes(&k, &pose, std::slice::from_ref(&b));
        let masks = DepthSegmenter::default().segment(&obs).unwrap();
        let l = label_under(&masks, &obs, &b);
        let r = masks.bounds(l).unwrap();
        let inside = r
            .indices(masks.width())
            .filter(|&i| masks.labels()[i] == l)
            .count();
        assert_eq!(inside, masks.areas()[l as usize - 1]);
        assert!(r.u0 > 0 && r.v0 > 0 && r.u1 < masks.width() && r.v1 < masks.height());
    }

    #[test]
    fn separated_boxes_give_one_mask_each() {
        let (k, pose) = camera();
        let boxes = [
            SceneBox::on_table(-0.15, -0.1, [0.08, 0.06, 0.05], [200, 30, 30]),
            SceneBox::on_table(0.1, -0.08, [0.1, 0.05, 0.03], [30, 200, 30]),
            SceneBox::on_table(0.0, 0.12, [0.06, 0.06, 0.08], [30, 30, 200]),
            SceneBox::on_table(0.17, 0.1, [0.05, 0.12, 0.02], [200, 200, 30]),
        ];
        let obs = render_boxes(&k, &pose, &boxes);
        let (masks, plane) = DepthSegmenter::default().segment_with_plane(&obs).unwrap();
        assert!(
            plane.fitted,
            "the table fills most of the view: RANSAC must confirm it"
        );
        assert_eq!(masks.count(), boxes.len(), "areas {:?}", masks.areas());
        let mut seen: Vec<u16> = boxes.iter().map(|b| label_under(&masks, &obs, b)).collect();
        seen.sort();
        assert_eq!(seen, vec![1, 2, 3, 4]);
        // Each mask covers its box's top face: compare with the projected top area.
        for b in &boxes {
            let l = label_under(&masks, &obs, b);
            let area = masks.areas()[l as usize - 1] as f64;
            let d = 0.7 - (b.centre.z + b.half[2]);
            let top = 4.0 * b.half[0] * b.half[1] * (615.0 / d).powi(2);
            assert!(
                area > 0.9 * top && area < 1.6 * top,
                "area {area} vs top {top}"
            );
        }
    }

    #[test]
    fn noisy_millimetre_depth_still_gives_one_mask_per_box() {
        use rand::SeedableRng;
        use rand_distr::{Distribution, Normal};
        let (k, pose) = camera();
        let boxes = [
            SceneBox::on_table(-0.15, -0.1, [0.08, 0.06, 0.05], [200, 30, 30]),
            SceneBox::on_table(0.1, -0.08, [0.1, 0.05, 0.03], [30, 200, 30]),
            SceneBox::on_table(0.0, 0.12, [0.06, 0.06, 0.08], [30, 30, 200]),
            SceneBox::on_table(0.06, 0.12, [0.06, 0.06, 0.05], [200, 200, 30]),
        ];
        let mut obs = render_boxes(&k, &pose, &boxes);
        // Noise growing with depth² (σ = 1.5 mm at 1 m), then stored in millimetres as a
        // 16-bit depth PNG would be.
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        let unit = Normal::new(0.0f32, 1.0).unwrap();
        for d in obs.depth.as_mut_slice() {
            let noisy = *d + 0.0015 * *d * *d * unit.sample(&mut rng);
            *d = (noisy * 1000.0).round() / 1000.0;
        }
        let masks = DepthSegmenter::default().segment(&obs).unwrap();
        assert_eq!(masks.count(), boxes.len(), "areas {:?}", masks.areas());
        let mut seen: Vec<u16> = boxes.iter().map(|b| label_under(&masks, &obs, b)).collect();
        seen.sort();
        assert_eq!(seen, vec![1, 2, 3, 4]);
    }

    #[test]
    fn touching_boxes_of_different_heights_are_split() {
        let (k, pose) = camera();
        let boxes = [
            SceneBox::on_table(-0.04, 0.0, [0.08, 0.08, 0.05], [200, 30, 30]),
            SceneBox::on_table(0.04, 0.0, [0.08, 0.08, 0.08], [30, 200, 30]),
        ];
        let obs = render_boxes(&k, &pose, &boxes);
        let masks = DepthSegmenter::default().segment(&obs).unwrap();
        assert_eq!(masks.count(), 2, "areas {:?}", masks.areas());
        let (a, b) = (
            label_under(&masks, &obs, &boxes[0]),
            label_under(&masks, &obs, &boxes[1]),
        );
        assert!(a > 0 && b > 0 && a != b);
    }

    #[test]
    fn touching_boxes_with_flush_sides_seen_obliquely_are_split() {
        // Near the top of the image the shared front plane y = 0.17 of the two boxes is
        // visible and continuous; only the tops tell them apart.
        let (k, pose) = camera();
        let boxes = [
            SceneBox::on_table(0.02, 0.2, [0.06, 0.06, 0.05], [30, 200, 30]),
            SceneBox::on_table(0.08, 0.2, [0.06, 0.06, 0.08], [30, 30, 200]),
        ];
        let obs = render_boxes(&k, &pose, &boxes);
        let masks = DepthSegmenter::default().segment(&obs).unwrap();
        assert_eq!(masks.count(), 2, "areas {:?}", masks.areas());
        let (a, b) = (
            label_under(&masks, &obs, &boxes[0]),
            label_under(&masks, &obs, &boxes[1]),
        );
        assert!(a > 0 && b > 0 && a != b);
    }

    fn workspace(min: [f64; 3], max: [f64; 3]) -> GridSpec {
        GridSpec::from_bounds(min, max, 0.025).unwrap()
    }

    fn segment_in(obs: &Observation, ws: GridSpec) -> InstanceMasks {
        DepthSegmenter::default()
            .with_workspace(ws)
            .segment(obs)
            .unwrap()
    }

    #[test]
    fn pixels_outside_the_workspace_box_are_background() {
        let (k, pose) = camera();
        // One box inside the workspace, one beyond its x edge, and a tall "arm" beyond its
        // y edge.
        let inside = SceneBox::on_table(0.05, 0.0, [0.06, 0.06, 0.05], [30, 200, 30]);
        let boxes = [
            inside.clone(),
            SceneBox::on_table(-0.2, 0.0, [0.06, 0.06, 0.05], [30, 30, 200]),
            SceneBox::on_table(0.05, 0.2, [0.05, 0.05, 0.2], [200, 200, 30]),
        ];
        let obs = render_boxes(&k, &pose, &boxes);
        let all = DepthSegmenter::default().segment(&obs).unwrap();
        assert_eq!(all.count(), 3, "areas {:?}", all.areas());
        let ws = workspace([-0.1, -0.15, 0.0], [0.2, 0.15, 0.3]);
        let masks = segment_in(&obs, ws);
        assert_eq!(masks.count(), 1, "areas {:?}", masks.areas());
        assert_eq!(label_under(&masks, &obs, &inside), 1);
        // Every labelled pixel's world point lies inside the box.
        for (i, &l) in masks.labels().iter().enumerate() {
            if l > 0 {
                let p = obs.point_world(i % k.width, i / k.width).unwrap();
                assert!(
                    p.x >= -0.1 && p.x < 0.2 && p.y >= -0.15 && p.y < 0.15,
                    "{p:?}"
                );
            }
        }
    }

    #[test]
    fn a_workspace_below_the_table_gives_no_masks() {
        let (k, pose) = camera();
        let boxes = [
            SceneBox::on_table(-0.1, 0.0, [0.06, 0.06, 0.05], [30, 200, 30]),
            SceneBox::on_table(0.1, 0.0, [0.06, 0.06, 0.08], [30, 30, 200]),
        ];
        let obs = render_boxes(&k, &pose, &boxes);
        let ws = workspace([-0.4, -0.3, -0.3], [0.4, 0.3, -0.01]);
        let masks = segment_in(&obs, ws);
        assert_eq!(masks.count(), 0, "areas {:?}", masks.areas());
    }

    #[test]
    fn the_workspace_floor_is_background() {
        // A 5 cm platform whose top is the workspace's floor, with a small box on it: only the
        // box is an instance, the platform top (the floor) is not.
        let (k, pose) = camera();
        let small = SceneBox::from_corners([-0.03, -0.03, 0.05], [0.03, 0.03, 0.09], [30, 200, 30]);
        let boxes = [
            SceneBox::from_corners([-0.2, -0.15, 0.0], [0.2, 0.15, 0.05], [120, 120, 120]),
            small.clone(),
        ];
        let obs = render_boxes(&k, &pose, &boxes);
        let ws = workspace([-0.2, -0.15, 0.05], [0.2, 0.15, 0.3]);
        let masks = segment_in(&obs, ws);
        assert_eq!(masks.count(), 1, "areas {:?}", masks.areas());
        assert_eq!(label_under(&masks, &obs, &small), 1);
    }

    /// `obs` at twice its resolution: every pixel repeated 2 × 2, with the intrinsics that
    /// keep each new pixel's ray (focal lengths doubled, principal point at 2·p + 0.5).
    fn upsampled_2x(obs: &Observation) -> Observation {
        let k = &obs.intrinsics;
        let (w, h) = (2 * k.width, 2 * k.height);
        let data = (0..w * h)
            .map(|i| obs.depth.at((i % w) / 2, (i / w) / 2))
            .collect();
        Observation {
            depth: DepthImage::new(w, h, data).unwrap(),
            color: None,
            intrinsics: Intrinsics::pinhole(
                w,
                h,
                2.0 * k.fx,
                2.0 * k.fy,
                2.0 * k.ppx + 0.5,
                2.0 * k.ppy + 0.5,
            ),
            pose: obs.pose,
        }
    }

    #[test]
    fn the_same_scene_at_twice_the_resolution_gives_the_same_masks() {
        let (k, pose) = camera();
        // Four boxes, one of them an 8 mm crumb below the minimum area at any resolution.
        let boxes = [
            SceneBox::on_table(-0.15, -0.1, [0.08, 0.06, 0.05], [200, 30, 30]),
            SceneBox::on_table(0.1, -0.08, [0.1, 0.05, 0.03], [30, 200, 30]),
            SceneBox::on_table(0.0, 0.12, [0.06, 0.06, 0.08], [30, 30, 200]),
            SceneBox::on_table(-0.1, 0.1, [0.008, 0.008, 0.03], [200, 200, 30]),
        ];
        let base = render_boxes(&k, &pose, &boxes);
        let k2 = Intrinsics::pinhole(1280, 960, 1230.0, 1230.0, 639.5, 479.5);
        let seg = DepthSegmenter::default();
        let measure = |obs: &Observation| {
            let masks = seg.segment(obs).unwrap();
            let mut a = masks.areas_m2(&obs.depth, &obs.intrinsics);
            a.sort_by(f64::total_cmp);
            a
        };
        let want = measure(&base);
        assert_eq!(want.len(), 3, "areas {want:?} m²");
        for (what, obs) in [
            ("rendered at 1280×960", render_boxes(&k2, &pose, &boxes)),
            ("upsampled 2×", upsampled_2x(&base)),
        ] {
            let got = measure(&obs);
            assert_eq!(got.len(), want.len(), "{what}: {got:?} vs {want:?} m²");
            for (g, w) in got.iter().zip(&want) {
                assert!((g - w).abs() < 0.05 * w, "{what}: {got:?} vs {want:?} m²");
            }
        }
    }

    #[test]
    fn all_zero_depth_gives_no_masks() {
        let (k, pose) = camera();
        let obs = Observation {
            depth: DepthImage::empty(k.width, k.height),
            color: None,
            intrinsics: k,
            pose,
        };
        let masks = DepthSegmenter::default().segment(&obs).unwrap();
        assert_eq!(masks.count(), 0);
        assert!(masks.labels().iter().all(|&l| l == 0));
    }

    #[test]
    fn a_table_offset_in_the_pose_is_absorbed_by_ransac() {
        let (k, _) = camera();
        // The camera really is 12 mm higher than its pose says: the table appears at z = −12 mm.
        let true_pose = CameraPose::looking_down(Vector3::new(0.0, 0.0, 0.712));
        let told_pose = CameraPose::looking_down(Vector3::new(0.0, 0.0, 0.7));
        let boxes = [SceneBox::on_table(
            0.0,
            0.0,
            [0.06, 0.06, 0.015],
            [200, 30, 30],
        )];
        let mut obs = render_boxes(&k, &true_pose, &boxes);
        obs.pose = told_pose;
        let (masks, plane) = DepthSegmenter::default().segment_with_plane(&obs).unwrap();
        assert!(plane.fitted);
        assert!(
            (plane.offset - 0.012).abs() < 1e-3,
            "offset {}",
            plane.offset
        );
        assert_eq!(masks.count(), 1, "areas {:?}", masks.areas());
    }

    /// A narrow box (2.4 cm × 10 cm, top 0.65 m from the camera) with a stereo hole of
    /// 7 px (≈ 7.4 mm) radius in the middle of its top: the hole and the band around it where
    /// normals cannot be measured cut the top's seed pixels in two.
    fn box_with_a_hole() -> (Observation, SceneBox) {
        let (k, pose) = camera();
        let b = SceneBox::on_table(0.0, 0.0, [0.024, 0.1, 0.05], [200, 30, 30]);
        let mut obs = render_boxes(&k, &pose, std::slice::from_ref(&b));
        let centre = Point3::new(b.centre.x, b.centre.y, b.centre.z + b.half[2]);
        let (cu, cv) = k.project(&pose.world_to_camera(&centre)).unwrap();
        let (cu, cv) = (cu.round() as i64, cv.round() as i64);
        for v in cv - 7..=cv + 7 {
            for u in cu - 7..=cu + 7 {
                if (u - cu).pow(2) + (v - cv).pow(2) <= 49 {
                    obs.depth.set(u as usize, v as usize, 0.0);
                }
            }
        }
        (obs, b)
    }

    fn segment_with(obs: &Observation, hole_fill_max_m2: f64, fragment_border_m: f64) -> usize {
        DepthSegmenter::new(SegmentParams {
            hole_fill_max_m2,
            fragment_border_m,
            ..SegmentParams::default()
        })
        .segment(obs)
        .unwrap()
        .count()
    }

    #[test]
    fn a_hole_that_cuts_an_item_in_two_splits_it_without_steps_0_and_7() {
        let (obs, _) = box_with_a_hole();
        assert_eq!(segment_with(&obs, 0.0, 0.0), 2);
    }

    #[test]
    fn hole_filling_keeps_an_item_with_a_hole_in_one_piece() {
        let (obs, b) = box_with_a_hole();
        assert_eq!(
            segment_with(&obs, SegmentParams::default().hole_fill_max_m2, 0.0),
            1
        );
        // The filled top is labelled, centre included.
        let masks = DepthSegmenter::new(SegmentParams {
            fragment_border_m: 0.0,
            ..SegmentParams::default()
        })
        .segment(&obs)
        .unwrap();
        assert_eq!(label_under(&masks, &obs, &b), 1);
        // A hole larger than the limit is left alone.
        assert_eq!(segment_with(&obs, 1e-4, 0.0), 2);
    }

    #[test]
    fn fragments_of_one_surface_merge_when_step_7_is_on() {
        let (obs, _) = box_with_a_hole();
        // Step 7 is off by default.
        assert_eq!(SegmentParams::default().fragment_border_m, 0.0);
        assert_eq!(segment_with(&obs, 0.0, 0.0066), 1);
        // Their shared border (about 2 × 4 mm beside the hole) is below a 5 cm requirement.
        assert_eq!(segment_with(&obs, 0.0, 0.05), 2);
    }

    #[test]
    fn merge_fragments_needs_a_joined_border_of_upward_pixels_long_enough() {
        // Labels 1 | 2 | 3 side by side in 30 × 20 px at 0.6 m (≈ 1 mm per pixel): 1 and 2
        // meet along 20 px ≈ 19.5 mm; 2 and 3 meet only where `not_side` allows.
        let (w, h) = (30, 20);
        let k = Intrinsics {
            width: w,
            height: h,
            ..Intrinsics::d415_default()
        };
        let labels: Vec<u16> = (0..w * h).map(|i| 1 + (i % w / 10) as u16).collect();
        let depth = vec![0.6f32; w * h];
        let joined = vec![true; w * h];
        let run = |not_side: &[bool], right: &[bool], border_m: f64| {
            let mut l = labels.clone();
            let n = merge_fragments(
                &mut l,
                3,
                (w, h),
                (right, &joined),
                not_side,
                &depth,
                &k,
                border_m,
            );
            (n, l)
        };
        let up = vec![true; w * h];
        // Everything joined and facing up: one surface.
        let (n, l) = run(&up, &joined, 0.0066);
        assert_eq!(n, 1);
        assert!(l.iter().all(|&x| x == 1));
        // Off, or a border requirement longer than the 19.5 mm they share: nothing merges.
        assert_eq!(run(&up, &joined, 0.0).0, 3);
        assert_eq!(run(&up, &joined, 0.03).0, 3);
        // Column 20 (label 3's first) an item side in all but 3 rows: 2 and 3 share ~3 mm.
        let mut side = up.clone();
        for v in 3..h {
            side[v * w + 20] = false;
        }
        let (n, l) = run(&side, &joined, 0.0066);
        assert_eq!(n, 2);
        assert_eq!((l[0], l[10], l[20]), (1, 1, 2));
        // The edges between columns 19 and 20 cut (a jump or a crease): 2 and 3 stay apart.
        let mut right = joined.clone();
        for v in 0..h {
            right[v * w + 19] = false;
        }
        assert_eq!(run(&up, &right, 0.0066).0, 2);
    }

    #[test]
    fn fragments_below_min_area_are_dropped() {
        let (k, pose) = camera();
        // An 8 mm × 8 mm box covers about 55 pixels of top and a sliver of side wall at this
        // range: below the 100-pixel minimum.
        let boxes = [
            SceneBox::on_table(-0.1, 0.0, [0.008, 0.008, 0.03], [200, 30, 30]),
            SceneBox::on_table(0.1, 0.0, [0.05, 0.05, 0.03], [30, 200, 30]),
        ];
        let obs = render_boxes(&k, &pose, &boxes);
        let masks = DepthSegmenter::default().segment(&obs).unwrap();
        assert_eq!(masks.count(), 1, "areas {:?}", masks.areas());
        assert_eq!(label_under(&masks, &obs, &boxes[0]), 0);
    }

    #[test]
    fn external_masks_replace_the_segmenter_and_are_renumbered() {
        let (k, pose) = camera();
        let obs = render_boxes(&k, &pose, &[]);
        let dir = std::env::temp_dir().join(format!("fusebot-masks-{}", std::process::id()));
        let path = dir.join("000.masks.png");
        let mut labels = vec![0u16; k.width * k.height];
        labels[10] = 7;
        labels[20] = 300;
        crate::io::png_image::write_gray16(&path, k.width, k.height, &labels).unwrap();
        let frame = FrameFiles {
            index: 0,
            depth: crate::io::scan::DepthFile::Npy(dir.join("000.depth.npy")),
            pose: dir.join("000.pose.json"),
            color: None,
            masks: Some(path.clone()),
        };
        let (masks, source) = segment_frame(&frame, &obs, &DepthSegmenter::default()).unwrap();
        assert_eq!(source, MaskSource::External(path.clone()));
        assert_eq!(masks.count(), 2);
        assert_eq!((masks.labels()[10], masks.labels()[20]), (1, 2));
        // A label image of the wrong size names the file and both sizes.
        let small = dir.join("small.masks.png");
        crate::io::png_image::write_gray8(&small, 4, 3, &[0; 12]).unwrap();
        let err = read_external_masks(&small, 640, 480)
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("small.masks.png") && err.contains("4×3") && err.contains("640×480"),
            "{err}"
        );
        // Checked from the header: this one declares 8000×6000 and holds no pixels.
        let bomb = dir.join("bomb.masks.png");
        std::fs::write(
            &bomb,
            crate::io::png_image::tests::header_only_png(
                8000,
                6000,
                png::BitDepth::Sixteen,
                png::ColorType::Grayscale,
            ),
        )
        .unwrap();
        let err = read_external_masks(&bomb, 640, 480)
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("bomb.masks.png") && err.contains("8000×6000"),
            "{err}"
        );
        std::fs::remove_dir_all(dir).ok();
    }
}
