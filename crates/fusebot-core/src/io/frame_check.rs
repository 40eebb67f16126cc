//! Plausibility checks of one loaded frame against its scan, so that a frame that can only give
//! silent garbage is refused with its likely cause instead:
//!
//! - no valid depth at all (every pixel 0 or NaN);
//! - depth in the wrong units: at least [`BEYOND_RANGE_FRACTION`] of the valid readings lie beyond
//!   `max_range` (a PNG read with the wrong `depth_scale`), or a `.npy` whose median reading is
//!   above [`NPY_MAX_PLAUSIBLE_M`] (millimetres stored where metres are expected);
//! - a pose whose depth rays all miss the workspace box (an OpenGL camera convention, or
//!   `T_camera_world` given for `T_world_camera`).
//!
//! Every refusal is a [`ScanError::Field`] naming the file at fault (the depth image or the
//! pose), which the command line maps to exit code 2.

use super::error::ScanError;
use super::scan::{DepthFile, FrameFiles};
use super::scan_config::ScanConfig;
use crate::image::DepthImage;
use crate::observation::Observation;

/// A frame whose valid readings lie beyond `max_range` at least this often is refused as
/// being in the wrong units.
pub const BEYOND_RANGE_FRACTION: f64 = 0.95;
/// A float `.npy` depth whose median valid reading exceeds this many metres is refused as
/// millimetres.
pub const NPY_MAX_PLAUSIBLE_M: f64 = 20.0;
/// At most this many depth rays are tested against the workspace box.
const MAX_RAYS_TESTED: usize = 20_000;

/// Checks a frame loaded from `frame` against the scan's `config` (see the module docs).
pub fn check_frame(
    frame: &FrameFiles,
    obs: &Observation,
    config: &ScanConfig,
) -> Result<(), ScanError> {
    let depth_path = frame.depth.path();
    let mut valid: Vec<f32> = obs
        .depth
        .as_slice()
        .iter()
        .copied()
        .filter(|&d| DepthImage::is_valid(d))
        .collect();
    if valid.is_empty() {
        return Err(ScanError::field(
            depth_path,
            "depth",
            "every pixel 0 or NaN",
            "no valid depth: the frame has no reading at all (0, NaN and negative values are \
             \"no reading\")",
        ));
    }
    let n = valid.len();
    let mid = n / 2;
    let median = *valid.select_nth_unstable_by(mid, f32::total_cmp).1 as f64;
    let beyond = valid
        .iter()
        .filter(|&&d| d as f64 > config.max_range)
        .count();
    let units_hint = match &frame.depth {
        DepthFile::Png(_) => format!(
            "the depth looks like it is in other units: check `[camera] depth_scale` in \
             scan.toml (metres per unit of the 16-bit PNG, now {}; 0.001 for millimetres)",
            config.depth_scale
        ),
        DepthFile::Npy(_) => "a .npy depth must be in metres: values in the hundreds or \
                              thousands are millimetres (divide by 1000)"
            .to_owned(),
    };
    let npy_in_mm = matches!(frame.depth, DepthFile::Npy(_)) && median > NPY_MAX_PLAUSIBLE_M;
    if beyond as f64 >= BEYOND_RANGE_FRACTION * n as f64 || npy_in_mm {
        return Err(ScanError::field(
            depth_path,
            "depth",
            format!("median {median:.3} m"),
            format!(
                "{:.0} % of the {n} valid readings lie beyond max_range = {} m; {units_hint}",
                100.0 * beyond as f64 / n as f64,
                config.max_range
            ),
        ));
    }
    check_rays_reach_workspace(frame, obs, config)
}

/// Refuses a frame none of whose depth rays (camera centre to reading, cut at `max_range`)
/// passes through the workspace box.
fn check_rays_reach_workspace(
    frame: &FrameFiles,
    obs: &Observation,
    config: &ScanConfig,
) -> Result<(), ScanError> {
    let (lo, hi) = (config.workspace.min(), config.workspace.max());
    let (w, h) = (obs.depth.width(), obs.depth.height());
    let stride = ((w * h) as f64 / MAX_RAYS_TESTED as f64)
        .sqrt()
        .ceil()
        .max(1.0) as usize;
    let origin = obs.pose.centre_world();
    let mut tested = 0usize;
    for v in (0..h).step_by(stride) {
        for u in (0..w).step_by(stride) {
            let Some(end) = obs.point_world(u, v) else {
                continue;
            };
            tested += 1;
            let d = end - origin;
            let len = d.norm();
            let t_max = if len > config.max_range {
                config.max_range / len
            } else {
                1.0
            };
            if segment_hits_box(
                [origin.x, origin.y, origin.z],
                [d.x, d.y, d.z],
                t_max,
                lo,
                hi,
            ) {
                return Ok(());
            }
        }
    }
    let axis = obs.pose.isometry().rotation * nalgebra::Vector3::z();
    Err(ScanError::field(
        &frame.pose,
        "pose",
        format!(
            "camera at ({:.3}, {:.3}, {:.3}) m looking along ({:.2}, {:.2}, {:.2})",
            origin.x, origin.y, origin.z, axis.x, axis.y, axis.z
        ),
        format!(
            "no ray reaches the workspace: none of the {tested} depth rays tested passes \
             through the [workspace] box of scan.toml; the pose must be T_world_camera (camera \
             to world) with OpenCV camera axes (x right, y down, z forward): a pose in the \
             OpenGL convention (y up, z backward) or an inverted one (T_camera_world) points \
             the rays elsewhere"
        ),
    ))
}

/// Whether `origin + t·dir`, `t ∈ [0, t_max]`, meets the box `[lo, hi]` (slab test).
fn segment_hits_box(
    origin: [f64; 3],
    dir: [f64; 3],
    t_max: f64,
    lo: [f64; 3],
    hi: [f64; 3],
) -> bool {
    let (mut t0, mut t1) = (0.0f64, t_max);
    for a in 0..3 {
        if dir[a].abs() < 1e-15 {
            if origin[a] < lo[a] || origin[a] > hi[a] {
                return false;
            }
            continue;
        }
        let (mut ta, mut tb) = ((lo[a] - origin[a]) / dir[a], (hi[a] - origin[a]) / dir[a]);
        if ta > tb {
            std::mem::swap(&mut ta, &mut tb);
        }
        t0 = t0.max(ta);
        t1 = t1.min(tb);
        if t0 > t1 {
            return false;
        }
    }
    true
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn segments_meet_boxes_only_where_they_cross() {
        let (lo, hi) = ([-1.0, -1.0, 0.0], [1.0, 1.0, 1.0]);
        assert!(segment_hits_box(
            [0.0, 0.0, 2.0],
            [0.0, 0.0, -2.0],
            1.0,
            lo,
            hi
        ));
        // Upwards from above: never.
        assert!(!segment_hits_box(
            [0.0, 0.0, 2.0],
            [0.0, 0.0, 2.0],
            1.0,
            lo,
            hi
        ));
        // Cut short before the box.
        assert!(!segment_hits_box(
            [0.0, 0.0, 2.0],
            [0.0, 0.0, -2.0],
            0.4,
            lo,
            hi
        ));
        // Beside it.
        assert!(!segment_hits_box(
            [3.0, 0.0, 2.0],
            [0.0, 0.0, -2.0],
            1.0,
            lo,
            hi
        ));
    }
}
