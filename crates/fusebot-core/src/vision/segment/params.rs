//! The depth segmenter's settings ([`SegmentParams`], every one metric) and the conversions that
//! keep them so: a length in metres to pixels at a pixel's depth ([`metres_to_pixels`]), and a
//! pixel's footprint in square metres ([`pixel_area_m2`]).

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

/// Settings of [`super::DepthSegmenter`]. Lengths in metres, angles in radians, areas in square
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
    /// After the crease test, each pixel's unit normal is replaced by the mean of the
    /// measurable normals in a square window of this half-width around it (metres, converted at
    /// the pixel's depth) for the seeds, the sides and step 7, so that a stereo camera's depth
    /// steps (disparity quantization, a few millimetres at a metre) do not flip single pixels
    /// between top and side; the crease test reads the normals as measured (averaging would
    /// blunt a crease); 0 averages nothing. Default 0.00165 (half `normal_step_m`: the window
    /// stays inside the normal's own differences).
    pub normal_smooth_m: f64,
    /// Components smaller than this merge into a neighbour or are dropped, m² (pixel
    /// footprints, see [`super::InstanceMasks::areas_m2`]). Default 1.2e-4.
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
    /// ([`crate::vision::hole_fill`]); 0 fills nothing. Default 3e-4 (a disc of 1 cm radius:
    /// the D4xx model's holes are at most 8 mm in radius).
    pub hole_fill_max_m2: f64,
    /// Step 7: two masks that meet across joined edges (no jump, no crease) along at least
    /// this much border, metres, and whose upward-facing pixels lie on one plane (below) are
    /// fragments of one surface (an item's top cut apart by what lies across it, or by a sensor
    /// hole) and merge; 0 merges nothing. Default 0.0066 (twice `normal_step_m`).
    pub fragment_border_m: f64,
    /// Step 7: the two planes fitted to the masks' upward-facing points differ in direction by
    /// at most this, radians. Default 10° (0.175).
    #[serde(rename = "fragment_angle_rad")]
    pub fragment_angle: f64,
    /// Step 7: each mask's centroid lies within this distance of the other's plane, metres.
    /// Default 0.005 (an item lying flat on another has its top its thickness higher: parallel
    /// but apart).
    pub fragment_offset_m: f64,
    /// Step 7: each mask's points deviate from its plane by at most this RMS, metres (curved
    /// tops never merge). Default 0.004.
    pub fragment_flatness_m: f64,
    /// After segmenting, a search splits the mask holding most target-coloured pixels, when it
    /// is larger than the target can show, into the target's pixels and the pieces merged into
    /// it ([`crate::vision::merged_target`]). Default false (on the development seeds it cost
    /// FuseBot actions: docs/results.md, "The target rule after a sighting, at the image's
    /// border and in merged masks").
    pub split_merged_target: bool,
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
            normal_smooth_m: 0.00165,
            // 100 pixels at 0.67 m from a D415: about 11 mm × 11 mm.
            min_area_m2: 1.2e-4,
            wall_angle: 60f64.to_radians(),
            plane_band: 0.02,
            plane_inlier: 0.004,
            plane_iterations: 64,
            plane_max_tilt: 10f64.to_radians(),
            plane_min_support: 0.5,
            hole_fill_max_m2: 3e-4,
            fragment_border_m: 0.0066,
            fragment_angle: 10f64.to_radians(),
            fragment_offset_m: 0.005,
            fragment_flatness_m: 0.004,
            split_merged_target: false,
        }
    }
}
