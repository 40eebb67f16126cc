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
//!    normal (where two items meet at the same depth); the normals are then averaged over
//!    ±`normal_smooth_m` for the steps that follow, so that a stereo camera's noise and
//!    disparity steps do not read as tilts;
//! 5. 4-connected components of what remains, over surfaces facing up (tilted less than
//!    `wall_angle`, with a normal measurable over ±`normal_step_m`), are the instances;
//!    components smaller than `min_area_m2` merge into the neighbour they share the longest
//!    border with, or are dropped when they touch none;
//! 6. the other foreground pixels (item sides, rims) then take the label of the nearest
//!    instance they connect to, so that two items with flush sides do not merge through them;
//! 7. two instances that meet across joined edges along at least `fragment_border_m` and whose
//!    upward-facing pixels fit one plane (directions within `fragment_angle_rad`, each centroid
//!    within `fragment_offset_m` of the other's plane, each flat within `fragment_flatness_m`)
//!    are fragments of one surface and merge: a top that an item lying across it, or a hole and
//!    the band around it where normals cannot be measured, cuts apart.
//!
//! Every threshold is metric, so the result does not depend on the image's resolution: a
//! length `L` becomes `max(1, round(L · f / depth))` pixels at each pixel (`f` the mean focal
//! length, `depth` the pixel's), and a pixel counts for `(depth / fx) · (depth / fy)` square
//! metres of area (its footprint on a surface facing the camera).
//!
//! [`DepthSegmenter::segment_with_plane`] calls the steps in this order, one function each:
//! step 0 is [`super::hole_fill`], steps 1 and 3 are in `foreground.rs`, 2 in
//! `table_plane.rs`, 4 in `edges.rs`, 5 and 6 in `components.rs`, 7 in `fragments.rs`; the
//! settings and their metric conversions are in `params.rs`, the masks in `masks.rs`.
//!
//! [`segment_frame`] prefers an external label image `frames/NNN.masks.png` when a scan has
//! one (0 = background, 1..N = instances, 8- or 16-bit: the WISDOM dataset's layout; read by
//! [`crate::io::masks_png`]).

mod components;
mod edges;
mod foreground;
mod fragments;
mod masks;
mod params;
mod table_plane;

pub use crate::io::masks_png::read_external_masks;
pub use masks::{InstanceMasks, PixelRect};
pub use params::{SegmentParams, metres_to_pixels, pixel_area_m2};
pub use table_plane::TablePlane;

use super::error::VisionError;
use super::hole_fill::fill_surface_holes;
use crate::grid::GridSpec;
use crate::io::FrameFiles;
use crate::observation::Observation;
use std::borrow::Cow;
use std::path::PathBuf;

/// Anything that turns a frame into instance masks.
pub trait Segmenter {
    /// The masks of one frame; the image size is the depth image's.
    fn segment(&self, obs: &Observation) -> Result<InstanceMasks, VisionError>;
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

    /// Segments a frame and also returns the table plane it used: the steps of the module docs,
    /// in order.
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
        // Steps 0 to 3: holes filled, world points, the table, the foreground.
        let obs = with_holes_filled(obs, p);
        let points = foreground::world_points(&obs);
        let plane = self.table_plane(&points);
        let fg = foreground::foreground(&points, &plane, p, self.workspace.as_ref());
        if !fg.iter().any(|&f| f) {
            return Ok((InstanceMasks::empty(w, h), plane));
        }
        // Step 4: the joined edges; 5: the instances; 6: their sides; 7: their fragments.
        let depth = obs.depth.as_slice();
        let edges = edges::find_edges(&points, &fg, depth, k, p, (w, h));
        let cos_wall = p.wall_angle.cos() as f32;
        let seed = components::seeds(&fg, &edges.normals, cos_wall);
        let (mut labels, count) =
            components::instances(&seed, &edges, depth, k, p.min_area_m2, (w, h));
        components::label_sides(&mut labels, &fg, &seed, &edges, (w, h));
        let count = fragments::merge_fragments(
            &mut labels,
            count,
            (w, h),
            (&edges.right, &edges.down),
            &seed,
            &points,
            depth,
            k,
            p,
        );
        Ok((InstanceMasks::numbered(w, h, labels, count), plane))
    }
}

/// Step 0: `obs` with the small holes of its depth image filled ([`fill_surface_holes`], up to
/// `hole_fill_max_m2` square metres), or `obs` itself when that is 0.
fn with_holes_filled<'a>(obs: &'a Observation, p: &SegmentParams) -> Cow<'a, Observation> {
    if p.hole_fill_max_m2 > 0.0 {
        Cow::Owned(Observation {
            depth: fill_surface_holes(
                &obs.depth,
                &obs.intrinsics,
                p.hole_fill_max_m2,
                p.depth_jump,
                p.depth_jump_ratio,
            ),
            ..obs.clone()
        })
    } else {
        Cow::Borrowed(obs)
    }
}

/// Where a frame's masks came from.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum MaskSource {
    /// The scan's own label image.
    External(PathBuf),
    /// The segmenter passed in.
    Segmenter,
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
    use crate::image::DepthImage;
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
    fn fragments_of_one_surface_merge_in_step_7() {
        let (obs, _) = box_with_a_hole();
        // Step 7 is on by default and rejoins the two halves of the top.
        let border = SegmentParams::default().fragment_border_m;
        assert!(border > 0.0);
        assert_eq!(segment_with(&obs, 0.0, border), 1);
        // Their shared border (about 2 × 4 mm beside the hole) is below a 5 cm requirement.
        assert_eq!(segment_with(&obs, 0.0, 0.05), 2);
    }

    /// A camera `distance` metres from the world origin, looking at it from `tilt_deg` degrees
    /// off vertical towards +y (the image's y axis still points away from the camera's side).
    fn oblique_camera(tilt_deg: f64, distance: f64) -> CameraPose {
        let t = tilt_deg.to_radians();
        CameraPose::from_parts(
            Vector3::new(0.0, -distance * t.sin(), distance * t.cos()),
            nalgebra::UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI + t),
        )
    }

    /// The labels under the tops of `boxes` (their centres' projections).
    fn labels_under(masks: &InstanceMasks, obs: &Observation, boxes: &[SceneBox]) -> Vec<u16> {
        boxes.iter().map(|b| label_under(masks, obs, b)).collect()
    }

    #[test]
    fn a_top_cut_in_two_by_an_item_lying_across_it_is_one_mask() {
        // Seen from 45°, a 16 × 10 × 3 cm box with a 2 cm bar lying across its top, the bar's
        // front flush with the box's front: the top shows as two parts that meet only on the
        // box's front face below the bar. The left and right parts are probed as boxes of
        // their own (only their top centres are used).
        let pose = oblique_camera(45.0, 0.7);
        let k = Intrinsics::d415_default();
        let base = SceneBox::from_corners([-0.08, -0.05, 0.0], [0.08, 0.05, 0.03], [200, 30, 30]);
        let bar = SceneBox::from_corners([-0.01, -0.05, 0.03], [0.01, 0.08, 0.05], [30, 200, 30]);
        let obs = render_boxes(&k, &pose, &[base, bar.clone()]);
        let left = SceneBox::from_corners([-0.07, -0.04, 0.0], [-0.03, 0.04, 0.03], [0; 3]);
        let right = SceneBox::from_corners([0.03, -0.04, 0.0], [0.07, 0.04, 0.03], [0; 3]);
        let probes = [left, right, bar];
        let with = |fragment_border_m: f64| {
            let masks = DepthSegmenter::new(SegmentParams {
                fragment_border_m,
                ..SegmentParams::default()
            })
            .segment(&obs)
            .unwrap();
            (masks.count(), labels_under(&masks, &obs, &probes))
        };
        let (n, l) = with(SegmentParams::default().fragment_border_m);
        assert_eq!(n, 2, "labels under left, right, bar: {l:?}");
        assert!(
            l[0] > 0 && l[0] == l[1] && l[2] > 0 && l[2] != l[0],
            "{l:?}"
        );
        // Without step 7 the two parts are two masks.
        let (n, l) = with(0.0);
        assert_eq!(n, 3, "{l:?}");
        assert!(l[0] != l[1], "{l:?}");
    }

    #[test]
    fn touching_items_on_parallel_planes_stay_apart_after_step_7() {
        // From 45°, two boxes side by side with flush fronts, one 1.5 cm taller than the
        // other: their tops are parallel, and their fronts meet along a joined border.
        let pose = oblique_camera(45.0, 0.7);
        let k = Intrinsics::d415_default();
        let boxes = [
            SceneBox::from_corners([-0.08, -0.05, 0.0], [0.0, 0.05, 0.03], [200, 30, 30]),
            SceneBox::from_corners([0.0, -0.05, 0.0], [0.08, 0.05, 0.045], [30, 200, 30]),
        ];
        let obs = render_boxes(&k, &pose, &boxes);
        let masks = DepthSegmenter::default().segment(&obs).unwrap();
        let l = labels_under(&masks, &obs, &boxes);
        assert_eq!(masks.count(), 2, "{l:?}");
        assert!(l[0] > 0 && l[1] > 0 && l[0] != l[1], "{l:?}");
    }

    /// `obs` with the depth errors of a stereo camera: noise of σ = 2.4 mm · z² (z in
    /// metres), then quantized in steps of 0.08 px of disparity over a 55 mm baseline (1.9 mm
    /// at 0.9 m for a D415): the simulator's D4xx-class model without its holes.
    fn stereo_depth(mut obs: Observation) -> Observation {
        use rand::SeedableRng;
        use rand_distr::{Distribution, Normal};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
        let unit = Normal::new(0.0f32, 1.0).unwrap();
        let fb = obs.intrinsics.fx as f32 * 0.055;
        for d in obs.depth.as_mut_slice() {
            if *d > 0.0 {
                let noisy = *d + 0.0024 * *d * *d * unit.sample(&mut rng);
                let disparity = (fb / noisy / 0.08).round().max(1.0) * 0.08;
                *d = fb / disparity;
            }
        }
        obs
    }

    /// `obs` with a rectangle drawn into its depth where it is nearer than what is there: the
    /// points `origin + a · x + b · (0, cos t, sin t)`, `a` in ±`half_width`, `b` in
    /// [0, `length`] (metres, world frame), a face rising at `t = tilt_deg` from horizontal
    /// towards +y.
    fn with_ramp(
        mut obs: Observation,
        origin: Vector3<f64>,
        half_width: f64,
        length: f64,
        tilt_deg: f64,
    ) -> Observation {
        let t = tilt_deg.to_radians();
        let along = Vector3::new(0.0, t.cos(), t.sin());
        let normal = Vector3::x().cross(&along);
        let centre = obs.pose.centre_world().coords;
        let k = obs.intrinsics.clone();
        for v in 0..k.height {
            for u in 0..k.width {
                let far = obs
                    .pose
                    .camera_to_world(&k.deproject(u as f64, v as f64, 1.0));
                let ray = far.coords - centre;
                let s = (origin - centre).dot(&normal) / ray.dot(&normal);
                let q = centre + s * ray - origin;
                let (a, b) = (q.x, q.dot(&along));
                let d = obs.depth.at(u, v);
                let on_face = s > 0.0 && a.abs() <= half_width && (0.0..=length).contains(&b);
                if on_face && (d <= 0.0 || (s as f32) < d) {
                    obs.depth.set(u, v, s as f32);
                }
            }
        }
        obs
    }

    #[test]
    fn a_steep_face_in_noisy_quantized_depth_stays_one_mask() {
        // From 55° and 0.9 m, a 12 × 10 cm face rising at 50° (10° short of the wall angle),
        // in stereo depth: finite differences over a few millimetres read the noise and the
        // disparity steps as tilts of 20° and more, which turn pixels into sides and cut the
        // face's seeds apart; the averaged normals keep it one face.
        let pose = oblique_camera(55.0, 0.9);
        let k = Intrinsics::d415_default();
        let clean = with_ramp(
            render_boxes(&k, &pose, &[]),
            Vector3::new(0.0, -0.05, 0.015),
            0.06,
            0.1,
            50.0,
        );
        let obs = stereo_depth(clean);
        let count = |normal_smooth_m: f64| {
            let masks = DepthSegmenter::new(SegmentParams {
                normal_smooth_m,
                fragment_border_m: 0.0,
                ..SegmentParams::default()
            })
            .segment(&obs)
            .unwrap();
            masks.count()
        };
        assert_eq!(count(SegmentParams::default().normal_smooth_m), 1);
        assert!(
            count(0.0) > 1,
            "without smoothing the face should fall apart"
        );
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
        std::fs::remove_dir_all(dir).ok();
    }
}
