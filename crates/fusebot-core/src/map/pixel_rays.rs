//! The rays of one depth frame in the grid's voxel units: from the camera centre to each valid
//! pixel's point, cut at the range limit. Both integrators (per ray and per voxel) take their
//! segments from here, so they agree on every end point to the last bit.

use super::raycast::GridUnits;
use crate::image::DepthImage;
use crate::observation::Observation;

/// One pixel's segment, voxel units.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Segment {
    /// Where the segment ends: the pixel's point, or the point `max_range` from the camera.
    pub(crate) end: [f64; 3],
    /// The point lay beyond `max_range`; the segment clears space only.
    pub(crate) truncated: bool,
}

/// Below this fraction of the squared range a segment is surely not cut.
const NEAR: f64 = 0.999_999;

/// One image row of [`PixelRays`]: pixel `u`'s point is
/// `origin + depth[u]·(a[u]·c0 + base)`, voxel units, exactly as [`PixelRays::segment`] computes
/// it.
#[derive(Debug, Clone, Copy)]
pub(crate) struct RowRays<'a> {
    pub(crate) depth: &'a [f32],
    pub(crate) a: &'a [f64],
    pub(crate) base: [f64; 3],
    pub(crate) c0: [f64; 3],
    pub(crate) origin: [f64; 3],
    /// A point whose squared distance from `origin` is at most this is within range.
    pub(crate) near_len2: f64,
}

/// Cuts the segment `o → p` (voxel units) at `range_units` from `o`; `None` when `p` is not
/// finite.
#[inline(always)]
pub(crate) fn clip_to_range(o: [f64; 3], p: [f64; 3], range_units: f64) -> Option<Segment> {
    let dv = [p[0] - o[0], p[1] - o[1], p[2] - o[2]];
    let len2 = dv[0] * dv[0] + dv[1] * dv[1] + dv[2] * dv[2];
    // Well inside the range the square root cannot change the verdict: skip it.
    if len2 <= NEAR * range_units * range_units {
        return Some(Segment {
            end: p,
            truncated: false,
        });
    }
    let len = len2.sqrt();
    if !len.is_finite() {
        return None;
    }
    if len <= range_units {
        Some(Segment {
            end: p,
            truncated: false,
        })
    } else {
        let s = range_units / len;
        Some(Segment {
            end: [o[0] + dv[0] * s, o[1] + dv[1] * s, o[2] + dv[2] * s],
            truncated: true,
        })
    }
}

/// A depth frame's pixel rays, precomputed per row and column.
#[derive(Debug, Clone)]
pub(crate) struct PixelRays<'a> {
    depth: &'a [f32],
    width: usize,
    height: usize,
    /// `(u − ppx) / fx` per column.
    a: Vec<f64>,
    /// `((v − ppy) / fy)·R₁ + R₂` per row, voxel units per metre of depth.
    base: Vec<[f64; 3]>,
    /// `R₀` in voxel units per metre.
    c0: [f64; 3],
    /// The camera centre, voxel units.
    pub(crate) origin: [f64; 3],
    range_units: f64,
}

impl<'a> PixelRays<'a> {
    /// The rays of `obs` in the grid `g` (resolution `resolution` metres), cut at `max_range`
    /// metres.
    pub(crate) fn new(
        obs: &'a Observation,
        g: &GridUnits,
        resolution: f64,
        max_range: f64,
    ) -> Self {
        let k = &obs.intrinsics;
        let iso = obs.pose.isometry();
        let r = iso.rotation.to_rotation_matrix();
        let r = r.matrix();
        let t = iso.translation.vector;
        let inv_res = 1.0 / resolution;
        let col = |j: usize| {
            [
                r[(0, j)] * inv_res,
                r[(1, j)] * inv_res,
                r[(2, j)] * inv_res,
            ]
        };
        let (c0, c1, c2) = (col(0), col(1), col(2));
        let (width, height) = (obs.depth.width(), obs.depth.height());
        // Camera-frame ray of pixel (u, v) at unit depth is (a_u, b_v, 1); its world direction is
        // a_u·R₀ + b_v·R₁ + R₂ with Rᵢ the rotation's columns.
        let a = (0..width).map(|u| (u as f64 - k.ppx) / k.fx).collect();
        let base = (0..height)
            .map(|v| {
                let b = (v as f64 - k.ppy) / k.fy;
                [b * c1[0] + c2[0], b * c1[1] + c2[1], b * c1[2] + c2[2]]
            })
            .collect();
        Self {
            depth: obs.depth.as_slice(),
            width,
            height,
            a,
            base,
            c0,
            origin: g.units_of([t.x, t.y, t.z]),
            range_units: max_range * inv_res,
        }
    }

    /// Image width, pixels.
    pub(crate) fn width(&self) -> usize {
        self.width
    }

    /// Image height, pixels.
    pub(crate) fn height(&self) -> usize {
        self.height
    }

    /// The depth reading of pixel `(u, v)`, metres (may be invalid).
    #[inline]
    pub(crate) fn depth(&self, u: usize, v: usize) -> f32 {
        self.depth[v * self.width + u]
    }

    /// Row `v`'s depths and ray directions, for loops over whole rows.
    #[inline]
    pub(crate) fn row(&self, v: usize) -> RowRays<'_> {
        RowRays {
            depth: &self.depth[v * self.width..(v + 1) * self.width],
            a: &self.a,
            base: self.base[v],
            c0: self.c0,
            origin: self.origin,
            near_len2: NEAR * self.range_units * self.range_units,
        }
    }

    /// The segment of pixel `(u, v)`, or `None` where its depth is invalid.
    #[inline(always)]
    pub(crate) fn segment(&self, u: usize, v: usize) -> Option<Segment> {
        let d = self.depth(u, v);
        if !DepthImage::is_valid(d) {
            return None;
        }
        let d = d as f64;
        let (au, base, c0, o) = (self.a[u], self.base[v], self.c0, self.origin);
        let p = [
            o[0] + d * (au * c0[0] + base[0]),
            o[1] + d * (au * c0[1] + base[1]),
            o[2] + d * (au * c0[2] + base[2]),
        ];
        clip_to_range(o, p, self.range_units)
    }
}
