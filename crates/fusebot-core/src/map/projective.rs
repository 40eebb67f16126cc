//! Integrating a depth frame voxel by voxel instead of ray by ray.
//!
//! Per-ray traversal (`raycast.rs`) costs one step per voxel a ray crosses, summed over all
//! rays: millions per frame, since neighbouring rays cross the same voxels again and again. This
//! integrator asks the question the other way round, once per voxel: *does some pixel's segment
//! pass through this voxel and leave it before its end?* That is exactly the set the traversal
//! marks free (it visits a voxel when the segment's exit from it comes no later than the segment's
//! end, so the end voxel is never visited), and the end points are binned per pixel as before.
//! The two differ only on sets of measure zero: where a segment grazes a voxel edge or corner
//! exactly (the traversal's axis order decides), and where an end point lies exactly on a voxel
//! face (the traversal's accumulated rounding may step one voxel past it). Both need positions
//! on the voxel lattice, such as a camera directly above a voxel edge.
//!
//! Per voxel the answer usually comes at once: the pixel under the voxel's centre sees past it
//! (free), or no pixel of the voxel's footprint sees as deep as the voxel's nearest point, found
//! with a max pyramid of the pixels' end depths (not free). Only voxels at shadow edges test the
//! pixels of their footprint one by one, skipping the tiles that cannot reach them.

use super::frame_marks::{BitSet, FrameMarks};
use super::pixel_rays::{PixelRays, RowRays};
use super::range_pyramid::{PixelRect, RangePyramid};
use super::raycast::{GridUnits, floor_i64};
use crate::grid::GridSpec;
use crate::image::DepthImage;
use crate::observation::Observation;
use nalgebra::{Matrix3, Vector3};
use rayon::prelude::*;

/// Image rows per parallel task of the per-pixel pass.
const ROWS_PER_TASK: usize = 16;
/// Bit-set words (64 voxels each) per parallel task of the per-voxel pass.
const WORDS_PER_TASK: usize = 32;
/// Every corner of the workspace must lie at least this far in front of the camera (metres);
/// otherwise the per-ray traversal handles the frame.
const MIN_DEPTH_M: f64 = 1e-3;

/// The camera seen from the grid: world-to-camera rotation and pinhole model.
struct Camera {
    /// Rows of `R_camera_world`, i.e. the camera axes in world coordinates.
    axes: Matrix3<f64>,
    fx: f64,
    fy: f64,
    ppx: f64,
    ppy: f64,
    /// Unit inward normals (camera frame) of the four planes through the camera centre and the
    /// outermost pixel centres: a ray through a pixel lies on the inner side of all four.
    sides: [Vector3<f64>; 4],
}

impl Camera {
    fn new(
        axes: Matrix3<f64>,
        k: &crate::geometry::Intrinsics,
        width: usize,
        height: usize,
    ) -> Self {
        // Pixel-centre rays span x/z ∈ [a0, a1] and y/z ∈ [b0, b1] (a focal length may be
        // negative: a mirrored image).
        let slopes = |first: f64, last: f64, c: f64, f: f64| {
            let (s0, s1) = ((first - c) / f, (last - c) / f);
            (s0.min(s1), s0.max(s1))
        };
        let (a0, a1) = slopes(0.0, width as f64 - 1.0, k.ppx, k.fx);
        let (b0, b1) = slopes(0.0, height as f64 - 1.0, k.ppy, k.fy);
        let sides = [
            Vector3::new(1.0, 0.0, -a0),
            Vector3::new(-1.0, 0.0, a1),
            Vector3::new(0.0, 1.0, -b0),
            Vector3::new(0.0, -1.0, b1),
        ]
        .map(|n| n.normalize());
        Self {
            axes,
            fx: k.fx,
            fy: k.fy,
            ppx: k.ppx,
            ppy: k.ppy,
            sides,
        }
    }

    /// Whether a ball of `radius` metres around `p` (camera frame) lies wholly outside the
    /// image's pixel-centre frustum.
    #[inline]
    fn misses(&self, p: Vector3<f64>, radius: f64) -> bool {
        self.sides.iter().any(|n| n.dot(&p) < -radius)
    }

    #[inline]
    fn project(&self, p: Vector3<f64>) -> (f64, f64) {
        let iz = 1.0 / p.z;
        (self.fx * p.x * iz + self.ppx, self.fy * p.y * iz + self.ppy)
    }
}

/// Whether the segment `o → end` (voxel units) passes through the voxel with lower corner `cell`
/// and leaves it no later than at `end`: the voxels OctoMap's traversal visits. On an axis the
/// segment does not move along, the voxel is half-open (`[i, i + 1)`) like the traversal's floor.
#[inline]
fn leaves_before_end(o: [f64; 3], end: [f64; 3], cell: [f64; 3]) -> bool {
    let mut s_in = f64::NEG_INFINITY;
    let mut s_out = f64::INFINITY;
    for a in 0..3 {
        let d = end[a] - o[a];
        if d == 0.0 {
            if o[a] < cell[a] || o[a] >= cell[a] + 1.0 {
                return false;
            }
        } else {
            let inv = 1.0 / d;
            let t1 = (cell[a] - o[a]) * inv;
            let t2 = (cell[a] + 1.0 - o[a]) * inv;
            s_in = s_in.max(t1.min(t2));
            s_out = s_out.min(t1.max(t2));
        }
    }
    s_in < s_out && s_out > 0.0 && s_out <= 1.0
}

/// One row's rays that surely end within range: writes each one's end voxel (flat index, or
/// `u32::MAX` outside the grid) to `ends` and its depth to `z`, and returns how many there were.
/// Every other pixel gets `z = +∞` (invalid, or to be checked against the range one by one).
/// Branch-free, so that it vectorizes; 4 lanes wide where the processor has AVX2 (the same
/// IEEE operations as 2 lanes, so the same results).
fn near_ends(row: &RowRays, g: &GridUnits, ends: &mut [u32], z: &mut [f32]) -> usize {
    #[cfg(target_arch = "x86_64")]
    if std::is_x86_feature_detected!("avx2") {
        // SAFETY: the processor supports AVX2, checked just above.
        return unsafe { near_ends_avx2(row, g, ends, z) };
    }
    near_ends_body(row, g, ends, z)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn near_ends_avx2(row: &RowRays, g: &GridUnits, ends: &mut [u32], z: &mut [f32]) -> usize {
    near_ends_body(row, g, ends, z)
}

#[inline(always)]
fn near_ends_body(row: &RowRays, g: &GridUnits, ends: &mut [u32], z: &mut [f32]) -> usize {
    let [nx, ny, nz] = g.shape();
    let n = [nx as f64, ny as f64, nz as f64];
    let (sx, sy) = ((ny * nz) as i32, nz as i32);
    let (o, c0, base) = (row.origin, row.c0, row.base);
    let len = row.depth.len();
    let (depth, a, ends, z) = (row.depth, &row.a[..len], &mut ends[..len], &mut z[..len]);
    let mut count = 0;
    for u in 0..len {
        let (d, au) = (depth[u], a[u]);
        let df = d as f64;
        let p = [
            o[0] + df * (au * c0[0] + base[0]),
            o[1] + df * (au * c0[1] + base[1]),
            o[2] + df * (au * c0[2] + base[2]),
        ];
        let dv = [p[0] - o[0], p[1] - o[1], p[2] - o[2]];
        let near = (dv[0] * dv[0] + dv[1] * dv[1] + dv[2] * dv[2]) <= row.near_len2;
        let ok = DepthImage::is_valid(d) & near;
        let inside = (p[0] >= 0.0)
            & (p[0] < n[0])
            & (p[1] >= 0.0)
            & (p[1] < n[1])
            & (p[2] >= 0.0)
            & (p[2] < n[2]);
        // In range for the casts whenever `inside`; the value is unused otherwise.
        // SAFETY (of the unchecked casts): clamped into [0, n], and `max` maps NaN to 0.
        let cast = |x: f64, hi: f64| unsafe { x.max(0.0).min(hi).to_int_unchecked::<i32>() };
        let flat = cast(p[0], n[0])
            .wrapping_mul(sx)
            .wrapping_add(cast(p[1], n[1]).wrapping_mul(sy))
            .wrapping_add(cast(p[2], n[2]));
        ends[u] = if ok & inside { flat as u32 } else { u32::MAX };
        z[u] = if ok { d } else { f32::INFINITY };
        count += ok as usize;
    }
    count
}

/// Corner `c` (0–7, bit `a` choosing `hi` on axis `a`) of the box `[lo, hi]`.
fn box_corner(c: usize, lo: [f64; 3], hi: [f64; 3]) -> Vector3<f64> {
    Vector3::from_fn(|a, _| if c >> a & 1 == 0 { lo[a] } else { hi[a] })
}

/// The frame's marks computed voxel by voxel, or `None` when some of the workspace is not in
/// front of the camera, the grid has 2³¹ voxels or more, or the image is empty (then the caller
/// traces rays).
pub(crate) fn frame_marks(
    spec: &GridSpec,
    g: &GridUnits,
    obs: &Observation,
    rays: &PixelRays,
) -> Option<FrameMarks> {
    let iso = obs.pose.isometry();
    let axes = iso.rotation.to_rotation_matrix().matrix().transpose();
    let centre = iso.translation.vector;
    // Flat indices are kept in `u32`/`i32` lanes; the camera model must be usable.
    let k = &obs.intrinsics;
    let finite = [k.fx, k.fy, k.ppx, k.ppy].iter().all(|x| x.is_finite());
    if spec.len() >= i32::MAX as usize
        || rays.width() == 0
        || rays.height() == 0
        || !finite
        || k.fx == 0.0
        || k.fy == 0.0
    {
        return None;
    }
    let (lo, hi) = (spec.min(), spec.max());
    for c in 0..8 {
        let x = box_corner(c, lo, hi);
        // A NaN pose goes to the fallback too.
        let depth = (axes * (x - centre)).z;
        if depth.is_nan() || depth < MIN_DEPTH_M {
            return None;
        }
    }
    let n = spec.len();
    let res = spec.resolution();
    let (w, h) = (rays.width(), rays.height());
    let cam = Camera::new(axes, k, w, h);
    let o = rays.origin;
    let z_axis = [axes[(2, 0)], axes[(2, 1)], axes[(2, 2)]];

    // Per pixel: its end voxel and the camera depth (metres) of its segment's end; -∞ where the
    // depth is invalid, so no voxel is ever reached through it.
    let mut end_depth = vec![f32::NEG_INFINITY; w * h];
    let marks = end_depth
        .par_chunks_mut(ROWS_PER_TASK * w)
        .enumerate()
        .fold(
            || FrameMarks::ends_only(n),
            |mut m, (chunk, out)| {
                let mut ends = vec![u32::MAX; w];
                for (row, line) in out.chunks_mut(w).enumerate() {
                    let v = chunk * ROWS_PER_TASK + row;
                    m.rays += near_ends(&rays.row(v), g, &mut ends, line);
                    // Rays that may be cut at the range limit, and invalid pixels.
                    for (u, z_out) in line.iter_mut().enumerate() {
                        if *z_out != f32::INFINITY {
                            continue;
                        }
                        *z_out = f32::NEG_INFINITY;
                        let Some(seg) = rays.segment(u, v) else {
                            continue;
                        };
                        m.rays += 1;
                        let e = seg.end;
                        if seg.truncated {
                            m.truncated += 1;
                            let dz = z_axis[0] * (e[0] - o[0])
                                + z_axis[1] * (e[1] - o[1])
                                + z_axis[2] * (e[2] - o[2]);
                            *z_out = (dz * res) as f32;
                        } else {
                            *z_out = rays.depth(u, v);
                            ends[u] = g.flat_of(e).map_or(u32::MAX, |i| i as u32);
                        }
                    }
                    let mut last = u32::MAX;
                    for &i in &ends {
                        if i != last && i != u32::MAX {
                            m.hit.set(i as usize);
                        }
                        last = i;
                    }
                }
                m
            },
        )
        .reduce(|| FrameMarks::ends_only(n), FrameMarks::merge);
    let pyramid = RangePyramid::new(w, h, end_depth);

    // Camera coordinates (metres) of voxel (0, 0, 0)'s centre and of one step along each axis.
    let first =
        cam.axes * (Vector3::new(lo[0], lo[1], lo[2]) + Vector3::repeat(0.5 * res) - centre);
    let step = [0, 1, 2].map(|a| cam.axes.column(a) * res);
    // The corners relative to the centre, and how far a corner can be nearer than the centre.
    let half = 0.5 * res;
    let corners: [Vector3<f64>; 8] =
        std::array::from_fn(|c| cam.axes * box_corner(c, [-half; 3], [half; 3]));
    let half_depth = half * (z_axis[0].abs() + z_axis[1].abs() + z_axis[2].abs());
    let radius = half * 3f64.sqrt();
    let [_, ny, nz] = g.shape();
    let hit = &marks.hit;

    let passes = |u: usize, v: usize, cell: [f64; 3]| {
        rays.segment(u, v)
            .is_some_and(|seg| leaves_before_end(o, seg.end, cell))
    };
    let free_voxel = |[ix, iy, iz]: [usize; 3]| -> bool {
        let cell = [ix as f64, iy as f64, iz as f64];
        let p = first + step[0] * cell[0] + step[1] * cell[1] + step[2] * cell[2];
        if cam.misses(p, radius) {
            return false;
        }
        // The pixel under the centre usually settles it.
        let (u, v) = cam.project(p);
        let (pu, pv) = (floor_i64(u + 0.5), floor_i64(v + 0.5));
        if (0..w as i64).contains(&pu)
            && (0..h as i64).contains(&pv)
            && passes(pu as usize, pv as usize, cell)
        {
            return true;
        }
        // Otherwise every pixel of the footprint's bounding box deep enough to reach the voxel.
        let (mut u_min, mut u_max, mut v_min, mut v_max) = (
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::INFINITY,
            f64::NEG_INFINITY,
        );
        for c in &corners {
            let (cu, cv) = cam.project(p + c);
            u_min = u_min.min(cu);
            u_max = u_max.max(cu);
            v_min = v_min.min(cv);
            v_max = v_max.max(cv);
        }
        // Pixel centres in the box, one more on each side against rounding; clamped first so
        // that no value is out of the integers' range.
        let (wf, hf) = (w as f64, h as f64);
        let (u0, v0) = (
            floor_i64(u_min.clamp(-1.0, wf)).max(0),
            floor_i64(v_min.clamp(-1.0, hf)).max(0),
        );
        let (u1, v1) = (
            (floor_i64(u_max.clamp(-1.0, wf)) + 1).min(w as i64 - 1),
            (floor_i64(v_max.clamp(-1.0, hf)) + 1).min(h as i64 - 1),
        );
        if u0 > u1 || v0 > v1 {
            return false;
        }
        let rect = PixelRect {
            u0: u0 as usize,
            u1: u1 as usize,
            v0: v0 as usize,
            v1: v1 as usize,
        };
        // A segment leaving the voxel ends at least as deep as the voxel's nearest corner; the
        // margin covers the f32 rounding of the stored depths.
        let nearest = p.z - half_depth;
        let threshold = (nearest - 1e-5 * nearest.abs() - 1e-6) as f32;
        pyramid.any(rect, threshold, |u, v| passes(u, v, cell))
    };

    let mut free = BitSet::new(n);
    free.0
        .par_chunks_mut(WORDS_PER_TASK)
        .enumerate()
        .for_each(|(chunk, words)| {
            // The voxel index, stepped along z (the fastest axis) without dividing per voxel.
            let first = chunk * WORDS_PER_TASK * 64;
            let mut at = [first / (ny * nz), (first / nz) % ny, first % nz];
            for (j, word) in words.iter_mut().enumerate() {
                let w0 = first + j * 64;
                let h_word = hit.0[w0 >> 6];
                for bit in 0..64.min(n - w0) {
                    if h_word >> bit & 1 == 0 && free_voxel(at) {
                        *word |= 1u64 << bit;
                    }
                    at[2] += 1;
                    if at[2] == nz {
                        at[2] = 0;
                        at[1] += 1;
                        if at[1] == ny {
                            at[1] = 0;
                            at[0] += 1;
                        }
                    }
                }
            }
        });
    Some(FrameMarks { free, ..marks })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::map::trace_segment;

    /// Uniform floats in [0, 1) from a seeded LCG.
    fn lcg(seed: u64) -> impl FnMut() -> f64 {
        let mut s = seed;
        move || {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (s >> 11) as f64 / (1u64 << 53) as f64
        }
    }

    #[test]
    fn the_voxels_a_segment_leaves_are_the_ones_traversal_visits() {
        let spec = GridSpec::from_bounds([0.0; 3], [1.0, 0.8, 0.6], 0.1).unwrap();
        let g = GridUnits::new(&spec);
        let mut rnd = lcg(42);
        let mut visited_total = 0;
        for _ in 0..2000 {
            // Origins inside and outside the grid, ends anywhere around it.
            let o = [rnd() * 1.6 - 0.3, rnd() * 1.4 - 0.3, rnd() * 1.2 - 0.3];
            let e = [rnd() * 1.6 - 0.3, rnd() * 1.4 - 0.3, rnd() * 1.2 - 0.3];
            let mut want = vec![false; spec.len()];
            trace_segment(&spec, o, e, |i| want[i] = true);
            let (ou, eu) = (g.units_of(o), g.units_of(e));
            for v in spec.voxels() {
                let cell = [v.ix as f64, v.iy as f64, v.iz as f64];
                assert_eq!(
                    leaves_before_end(ou, eu, cell),
                    want[spec.flat(v)],
                    "segment {o:?} → {e:?}, voxel {v:?}"
                );
            }
            visited_total += want.iter().filter(|&&w| w).count();
        }
        assert!(visited_total > 5000, "the segments must cross the grid");
    }

    #[test]
    fn an_axis_parallel_segment_on_a_voxel_face_belongs_to_the_upper_voxel() {
        let spec = GridSpec::from_bounds([0.0; 3], [1.0, 1.0, 1.0], 0.1).unwrap();
        let g = GridUnits::new(&spec);
        // x = 0.5 exactly: between voxels 4 and 5 along x; straight down in z.
        let (o, e) = (g.units_of([0.5, 0.25, 0.95]), g.units_of([0.5, 0.25, 0.05]));
        assert!(leaves_before_end(o, e, [5.0, 2.0, 5.0]));
        assert!(!leaves_before_end(o, e, [4.0, 2.0, 5.0]));
        // The end voxel is not left before the end.
        assert!(!leaves_before_end(o, e, [5.0, 2.0, 0.0]));
        let mut visited = Vec::new();
        trace_segment(&spec, [0.5, 0.25, 0.95], [0.5, 0.25, 0.05], |i| {
            visited.push(spec.unflat(i).ix)
        });
        assert!(visited.iter().all(|&ix| ix == 5));
    }
}
