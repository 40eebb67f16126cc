//! The visibility map: per voxel, never observed, observed free, or observed surface.
//!
//! Each valid depth pixel is a ray from the camera centre to its 3D point. The voxels the ray
//! passes through are observed free and the voxel holding the point is observed surface, with
//! OctoMap's `insertPointCloud` semantics: within one frame every voxel is updated at most once
//! and a voxel that is both an end point and traversed counts as surface ("occupied wins"); a
//! point farther than `max_range` from the camera marks free space along the first `max_range`
//! metres only. Across frames the evidence is fused with OctoMap's default log-odds update
//! (hit +0.85, miss −0.41, clamped to [−2, 3.5]; surface when the log-odds is ≥ 0), so a map
//! built here classifies voxels as an OctoMap built from the same frames would. A voxel once
//! observed stays observed.
//!
//! A depth frame is integrated voxel by voxel (`projective.rs`), which computes the same free
//! and surface sets as tracing every ray (`raycast.rs`) at a fraction of the cost; the ray
//! tracer remains for point clouds, for frames whose camera is inside or beside the workspace,
//! and as the reference ([`VisibilityMap::integrate_by_rays`]).

use super::frame_marks::FrameMarks;
use super::pixel_rays::{PixelRays, Segment, clip_to_range};
use super::projective;
use super::raycast::{GridUnits, SegmentEnd};
use crate::grid::{Grid, GridSpec};
use crate::observation::Observation;
use rayon::prelude::*;

/// The class of a voxel, as saved by `fusebot map` (`uint8`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[repr(u8)]
pub enum VoxelClass {
    /// Never observed: `C = 1` (above the table).
    Unobserved = 0,
    /// Observed free space.
    Free = 1,
    /// Observed surface (a depth end point).
    Surface = 2,
}

/// The log-odds update of one observation, OctoMap's defaults.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LogOddsParams {
    /// Added for an end point (log-odds of 0.7).
    pub hit: f32,
    /// Added for a traversed voxel (log-odds of 0.4).
    pub miss: f32,
    /// Lower clamp (log-odds of 0.1192).
    pub clamp_min: f32,
    /// Upper clamp (log-odds of 0.971).
    pub clamp_max: f32,
}

fn logit(p: f64) -> f32 {
    (p / (1.0 - p)).ln() as f32
}

impl Default for LogOddsParams {
    fn default() -> Self {
        Self {
            hit: logit(0.7),
            miss: logit(0.4),
            clamp_min: logit(0.1192),
            clamp_max: logit(0.971),
        }
    }
}

/// What integrating one frame did.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct IntegrationStats {
    /// Pixels with a valid depth reading.
    pub rays: usize,
    /// Rays longer than `max_range`, truncated to free space.
    pub truncated: usize,
    /// Distinct voxels marked surface in this frame.
    pub surface_voxels: usize,
    /// Distinct voxels marked free (and not surface) in this frame.
    pub free_voxels: usize,
    /// The frame was integrated by tracing every ray voxel by voxel: the slow path, taken for
    /// point clouds and when part of the workspace is not in front of the camera.
    pub traced_rays: bool,
}

/// The 3D visibility map over a workspace grid.
#[derive(Debug, Clone)]
pub struct VisibilityMap {
    spec: GridSpec,
    params: LogOddsParams,
    /// Log-odds of occupancy; meaningful only where `observed`.
    log_odds: Vec<f32>,
    observed: Vec<bool>,
}

/// Traces one ray `o → p` (voxel units) into the frame's marks; a ray longer than
/// `range_units` clears space along its first `range_units` only.
#[inline]
fn trace_point(g: &GridUnits, o: [f64; 3], p: [f64; 3], range_units: f64, m: &mut FrameMarks) {
    if let Some(seg) = clip_to_range(o, p, range_units) {
        trace_segment_into(g, o, seg, m);
    }
}

/// Traces one pixel's segment into the frame's marks.
#[inline]
fn trace_segment_into(g: &GridUnits, o: [f64; 3], seg: Segment, m: &mut FrameMarks) {
    m.rays += 1;
    let free = &mut m.free;
    let end = g.trace(o, seg.end, |i| free.set(i));
    if seg.truncated {
        m.truncated += 1;
    } else if let SegmentEnd::InGrid(i) = end {
        m.hit.set(i);
    }
}

/// Image rows per parallel task.
const ROWS_PER_TASK: usize = 16;

impl VisibilityMap {
    /// Bytes the map keeps per voxel (an `f32` log-odds and a `bool`), for
    /// [`crate::grid::GridSpec::check_bytes`] before a map is made.
    pub const BYTES_PER_VOXEL: u64 = 5;

    /// An empty map: every voxel unobserved.
    pub fn new(spec: GridSpec) -> Self {
        Self::with_params(spec, LogOddsParams::default())
    }

    /// An empty map with a custom log-odds update.
    pub fn with_params(spec: GridSpec, params: LogOddsParams) -> Self {
        Self {
            spec,
            params,
            log_odds: vec![0.0; spec.len()],
            observed: vec![false; spec.len()],
        }
    }

    /// The grid.
    pub fn spec(&self) -> &GridSpec {
        &self.spec
    }

    /// Integrates one depth frame taken from `obs.pose`; points farther than `max_range` metres
    /// from the camera centre only clear space. Voxel by voxel when the whole workspace lies in
    /// front of the camera, else by tracing every ray ([`IntegrationStats::traced_rays`] tells
    /// which). Uses the current rayon pool (run inside a one-thread pool for single-threaded
    /// timing).
    pub fn integrate(&mut self, obs: &Observation, max_range: f64) -> IntegrationStats {
        let marks = self.trace_frame(obs, max_range);
        self.apply(marks)
    }

    /// Integrates a point cloud (world frame, metres) seen from `origin`, as OctoMap's
    /// `insertPointCloud(cloud, origin, max_range)`.
    pub fn integrate_points(
        &mut self,
        origin: [f64; 3],
        points: &[[f64; 3]],
        max_range: f64,
    ) -> IntegrationStats {
        let n = self.spec.len();
        let g = GridUnits::new(&self.spec);
        let o = g.units_of(origin);
        let range_units = max_range / self.spec.resolution();
        let marks = points
            .par_chunks(4096)
            .fold(
                || FrameMarks::new(n),
                |mut m, chunk| {
                    for p in chunk {
                        trace_point(&g, o, g.units_of(*p), range_units, &mut m);
                    }
                    m
                },
            )
            .reduce(|| FrameMarks::new(n), FrameMarks::merge);
        self.apply(FrameMarks {
            traced: true,
            ..marks
        })
    }

    /// Integrates one depth frame as [`integrate`](Self::integrate) does, but always by tracing
    /// every pixel's ray voxel by voxel (OctoMap's way). The result is the same up to lattice
    /// coincidences (a segment grazing a voxel edge exactly, an end point exactly on a voxel
    /// face); this is the reference the faster path is tested against.
    pub fn integrate_by_rays(&mut self, obs: &Observation, max_range: f64) -> IntegrationStats {
        let g = GridUnits::new(&self.spec);
        let rays = PixelRays::new(obs, &g, self.spec.resolution(), max_range);
        let marks = self.trace_rays(&g, &rays);
        self.apply(marks)
    }

    fn trace_frame(&self, obs: &Observation, max_range: f64) -> FrameMarks {
        let g = GridUnits::new(&self.spec);
        let rays = PixelRays::new(obs, &g, self.spec.resolution(), max_range);
        projective::frame_marks(&self.spec, &g, obs, &rays)
            .unwrap_or_else(|| self.trace_rays(&g, &rays))
    }

    fn trace_rays(&self, g: &GridUnits, rays: &PixelRays) -> FrameMarks {
        let n = self.spec.len();
        let (w, h) = (rays.width(), rays.height());
        let o = rays.origin;
        let bands: Vec<usize> = (0..h).step_by(ROWS_PER_TASK).collect();
        let marks = bands
            .par_iter()
            .fold(
                || FrameMarks::new(n),
                |mut m, &row0| {
                    for v in row0..(row0 + ROWS_PER_TASK).min(h) {
                        for u in 0..w {
                            if let Some(seg) = rays.segment(u, v) {
                                trace_segment_into(g, o, seg, &mut m);
                            }
                        }
                    }
                    m
                },
            )
            .reduce(|| FrameMarks::new(n), FrameMarks::merge);
        FrameMarks {
            traced: true,
            ..marks
        }
    }

    fn apply(&mut self, marks: FrameMarks) -> IntegrationStats {
        let p = self.params;
        let mut stats = IntegrationStats {
            rays: marks.rays,
            truncated: marks.truncated,
            traced_rays: marks.traced,
            ..Default::default()
        };
        for (w, (&hw, &fw)) in marks.hit.0.iter().zip(&marks.free.0).enumerate() {
            let any = hw | fw;
            if any == 0 {
                continue;
            }
            for bit in 0..64 {
                let i = (w << 6) | bit;
                if i >= self.log_odds.len() || any >> bit & 1 == 0 {
                    continue;
                }
                let lo = &mut self.log_odds[i];
                if hw >> bit & 1 == 1 {
                    *lo = (*lo + p.hit).min(p.clamp_max);
                    stats.surface_voxels += 1;
                } else {
                    *lo = (*lo + p.miss).max(p.clamp_min);
                    stats.free_voxels += 1;
                }
                self.observed[i] = true;
            }
        }
        stats
    }

    /// The class of the voxel with this flat index.
    pub fn class_at(&self, flat: usize) -> VoxelClass {
        if !self.observed[flat] {
            VoxelClass::Unobserved
        } else if self.log_odds[flat] >= 0.0 {
            VoxelClass::Surface
        } else {
            VoxelClass::Free
        }
    }

    /// Every voxel's class as `uint8` (0 unobserved, 1 free, 2 surface).
    pub fn classes(&self) -> Grid<u8> {
        let data = (0..self.spec.len())
            .map(|i| self.class_at(i) as u8)
            .collect();
        Grid::from_vec(self.spec, data).expect("one class per voxel")
    }

    /// The visual uncertainty `C`: 1 for a voxel never observed whose centre is at or above the
    /// table (z ≥ 0), 0 otherwise.
    pub fn uncertainty(&self) -> Grid<f32> {
        let spec = self.spec;
        let [_, _, nz] = spec.shape();
        let below: Vec<bool> = (0..nz).map(|iz| spec.layer_below_table(iz)).collect();
        let data = (0..spec.len())
            .map(|i| {
                if !self.observed[i] && !below[i % nz] {
                    1.0
                } else {
                    0.0
                }
            })
            .collect();
        Grid::from_vec(spec, data).expect("one value per voxel")
    }

    /// How many voxels are in each class: `[unobserved, free, surface]`.
    pub fn class_counts(&self) -> [usize; 3] {
        let mut c = [0usize; 3];
        for i in 0..self.spec.len() {
            c[self.class_at(i) as usize] += 1;
        }
        c
    }
}
