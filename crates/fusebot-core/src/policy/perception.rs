//! What the robot sees in its latest frame, computed once per step and shared by every policy:
//! instance masks (depth segmentation), per-pixel grasp maps (GG-CNN or the analytic model),
//! the best grasp inside each mask, and the target-colour detection.

use super::chord::ChordPoints;
use super::grasp_memory::FailedGrasps;
use super::{Belief, MaskRating, PlannedGrasp};
use crate::catalog::BoxDims;
use crate::grasp_success::{GraspFeatures, SuccessPredictor};
use crate::grid::GridSpec;
use crate::gripper::GripperSpec;
use crate::observation::Observation;
use crate::top_down_grasp::TopDownGrasp;
use crate::vision::grasp::{
    AnalyticMaskQuality, AnalyticParams, Grasp, GraspEstimator, GraspMaps, GraspModel,
};
use crate::vision::merged_target::{TargetSplit, split_merged_target};
use crate::vision::segment::metres_to_pixels;
use crate::vision::{
    DepthSegmenter, InstanceMasks, Segmenter, TargetColor, TargetDetection, VisionError,
    VisionSettings, check_target_size, detect_target,
};
use crate::world_points::WorldPoints;
use std::sync::{Arc, OnceLock};

/// The perception of one frame. Vectors indexed by mask are label − 1.
///
/// Each mask's grasp (its geometry, feasibility, features and `g_i`) and its blockers are
/// evaluated when first asked for, and kept: a policy pays only for the masks its choice reads
/// (the target, then masks in order of score), and a log that asks for every mask afterwards
/// gets the same values. Every accessor gives the value an eager evaluation would give.
#[derive(Debug, Clone)]
pub struct Perception {
    /// Instance masks (label image, 0 = table or background).
    pub masks: InstanceMasks,
    /// Grasp maps: over the whole frame, or where the masks need them
    /// ([`GraspEstimator::grasp_maps_on_masks`]: the values of every mask pixel are the
    /// whole-frame maps'); `None` when the perceiver was told no policy reads them
    /// ([`Perceiver::perceive_for`]): then `g_i` needs no map quality, or, for the analytic
    /// model, gets it mask by mask as each mask's grasp is evaluated.
    pub grasps: Option<GraspMaps>,
    /// Target-coloured pixels.
    pub detection: TargetDetection,
    /// Target-coloured pixels inside each mask.
    pub target_pixels: Vec<usize>,
    /// The target's mask as split from what the segmenter merged into it, when it was
    /// ([`crate::vision::merged_target`]); the masks above are the split ones.
    pub target_split: Option<TargetSplit>,
    /// Masks whose grasp repeats a grasp that lifted nothing, ruled out
    /// ([`Perception::rule_out_repeats`]); empty unless the belief avoids repeats.
    pub repeats_ruled_out: Vec<u16>,
    /// The gripper the mask grasps were planned for.
    pub gripper: GripperSpec,
    /// The frame's world points, computed once: the cover graph, the mask grasps and the
    /// policies' per-pixel reads (eq. 1's columns, X-Ray's heights) share them.
    pub points: Arc<WorldPoints>,
    /// What the per-mask evaluation reads besides the masks and points.
    source: Arc<GraspSource>,
    /// Each mask's grasp, evaluated on first use ([`Perception::evaluated`]).
    grasp_of: Vec<OnceLock<MaskEvaluation>>,
    /// Each mask's blockers, nearest first, found on first use.
    blockers_of: Vec<OnceLock<Vec<u16>>>,
}

/// What a mask's grasp is evaluated from, besides the masks and the world points.
#[derive(Debug)]
struct GraspSource {
    /// The frame's depth, intrinsics and pose (no colour).
    frame: Observation,
    /// The cover relations of every mask (one pass over the frame).
    cover: CoverGraph,
    /// Where each mask's grasp-map quality comes from.
    map_quality: MapQuality,
    /// How `g_i` is scored.
    scoring: GraspScoring,
    /// The robot's grasps that lifted nothing since it last lifted anything: a mask's grasp
    /// repeating one of them has [`GraspFeatures::repeats_failure`] set.
    failed: FailedGrasps,
    /// Whether a mask's grasp is planned past the failures of `failed` in which the gripper
    /// held nothing ([`mask_grasp_on`], [`Belief::replans_unheld_repeats`]).
    replan_unheld: bool,
}

/// The grasp maps a perception is made with.
enum MapSource<'a> {
    /// Maps computed (or given) for the masks.
    Maps(GraspMaps),
    /// No maps; the analytic model's quality computed mask by mask as grasps are evaluated.
    AnalyticPerMask(&'a AnalyticParams),
    /// No maps and no map quality.
    None,
}

/// Where a mask's grasp-map quality comes from.
#[derive(Debug)]
enum MapQuality {
    /// No maps: the masks' grasps have no map quality.
    None,
    /// The maps' best quality in each mask (`None`: the maps have no best pixel in the mask).
    Maps(Vec<Option<f32>>),
    /// The analytic model's, on one mask at a time when its grasp is evaluated
    /// ([`AnalyticMaskQuality::best_in_mask`]: the value the maps on every mask would hold).
    PerMask(AnalyticMaskQuality),
}

/// One mask's grasp as the perception evaluated it.
#[derive(Debug, Clone)]
struct MaskEvaluation {
    /// The planned grasp, its pixel's quality `g_i`; `None` without a depth reading.
    planned: Option<PlannedGrasp>,
    /// Whether the grasp is feasible ([`Perception::is_feasible`]).
    feasible: bool,
    /// What the robot sees of the grasp.
    features: Option<GraspFeatures>,
    /// Masks under the jaws' descent.
    jaw_blockers: Vec<u16>,
    /// The centroid of the mask's depth points (world x, y, metres).
    centroid: Option<[f64; 2]>,
}

impl MaskEvaluation {
    const NONE: Self = Self {
        planned: None,
        feasible: false,
        features: None,
        jaw_blockers: Vec::new(),
        centroid: None,
    };
}

/// How the perception turns a mask's grasp into `g_i`, the grasp quality the policies weigh.
#[derive(Debug, Clone, Default)]
pub enum GraspScoring {
    /// The raw grasp-map quality (GG-CNN's or the analytic model's) at the best pixel of a
    /// feasible mask; 0 for an infeasible one (the rule before calibrated models).
    #[default]
    RawMap,
    /// The calibrated probability that the grasp lifts its item.
    Calibrated(Arc<dyn SuccessPredictor>),
}

impl GraspScoring {
    /// Whether `g_i` depends on the grasp maps' quality: always for the raw maps, and for a
    /// calibrated model that reads it ([`SuccessPredictor::reads_map_quality`]).
    pub fn reads_map_quality(&self) -> bool {
        match self {
            Self::RawMap => true,
            Self::Calibrated(m) => m.reads_map_quality(),
        }
    }
}

impl GraspScoring {
    /// The name recorded in results: `"raw"` or the model's own name.
    pub fn name(&self) -> String {
        match self {
            Self::RawMap => "raw".to_owned(),
            Self::Calibrated(m) => m.name(),
        }
    }
}

/// A frame's target detection, with the split of the target's mask when one was made.
struct TargetSeen {
    detection: TargetDetection,
    split: Option<TargetSplit>,
}

impl TargetSeen {
    /// The target detection of `obs` with `target_color` (off if `None`), followed by the
    /// size check for a target of box `size.0` inside workspace `size.1` when `size` is given
    /// ([`crate::vision::target_size`]).
    fn of(
        obs: &Observation,
        target_color: Option<&TargetColor>,
        size: Option<(&BoxDims, &GridSpec)>,
    ) -> Result<Self, VisionError> {
        let Some(c) = target_color else {
            return Ok(Self::off(obs));
        };
        let mut detection = detect_target(obs, c)?;
        if let Some((dims, workspace)) = size {
            check_target_size(&mut detection, obs, dims, Some(workspace), c.min_area);
        }
        Ok(Self {
            detection,
            split: None,
        })
    }

    /// Target detection off: the target is never in sight.
    fn off(obs: &Observation) -> Self {
        Self {
            detection: TargetDetection::off(obs.depth.width(), obs.depth.height()),
            split: None,
        }
    }

    /// `masks` with the target's mask split from what was merged into it, for a target of box
    /// `dims`, pieces of at least `min_area_m2` ([`split_merged_target`]); unchanged when
    /// there is nothing to split.
    fn split(
        self,
        obs: &Observation,
        masks: InstanceMasks,
        dims: &BoxDims,
        min_area_m2: f64,
    ) -> (InstanceMasks, Self) {
        match split_merged_target(&masks, &self.detection, obs, dims, min_area_m2) {
            Some((split, report)) => (
                split,
                Self {
                    split: Some(report),
                    ..self
                },
            ),
            None => (masks, self),
        }
    }
}

impl Perception {
    /// Computes everything from masks and maps that were made elsewhere (e.g. a robot's own
    /// segmentation network), with the raw grasp-map quality as `g_i`, for the default gripper
    /// (a Robotiq 2F-85). Fails when their sizes disagree with the frame's.
    pub fn from_parts(
        obs: &Observation,
        masks: InstanceMasks,
        grasps: GraspMaps,
        target_color: &TargetColor,
    ) -> Result<Self, VisionError> {
        Self::from_parts_scored(obs, masks, grasps, target_color, &GraspScoring::RawMap)
    }

    /// As [`Perception::from_parts`], with `g_i` from `scoring`.
    pub fn from_parts_scored(
        obs: &Observation,
        masks: InstanceMasks,
        grasps: GraspMaps,
        target_color: &TargetColor,
        scoring: &GraspScoring,
    ) -> Result<Self, VisionError> {
        let gripper = GripperSpec::default();
        let seen = TargetSeen::of(obs, Some(target_color), None)?;
        Self::from_maps(obs, masks, grasps, seen, scoring, &gripper)
    }

    /// [`Perception::build`] on the grasp maps `grasps`, with no failed grasp remembered.
    fn from_maps(
        obs: &Observation,
        masks: InstanceMasks,
        grasps: GraspMaps,
        seen: TargetSeen,
        scoring: &GraspScoring,
        gripper: &GripperSpec,
    ) -> Result<Self, VisionError> {
        let none = FailedGrasps::default();
        let maps = MapSource::Maps(grasps);
        Self::build(obs, masks, maps, seen, scoring, gripper, &none, false)
    }

    /// As [`Perception::from_parts_scored`] for `gripper`, with the target's size check
    /// ([`crate::vision::target_size`]): target-coloured blobs outside `workspace` or larger
    /// than the target's box `dims` can show are not the target.
    #[allow(clippy::too_many_arguments)]
    pub fn from_parts_checked(
        obs: &Observation,
        masks: InstanceMasks,
        grasps: GraspMaps,
        target_color: &TargetColor,
        scoring: &GraspScoring,
        dims: &BoxDims,
        workspace: &GridSpec,
        gripper: &GripperSpec,
    ) -> Result<Self, VisionError> {
        let seen = TargetSeen::of(obs, Some(target_color), Some((dims, workspace)))?;
        Self::from_maps(obs, masks, grasps, seen, scoring, gripper)
    }

    /// As [`Perception::from_parts`] for `gripper` with target detection off: no pixel is the
    /// target's ([`TargetDetection::off`]), so the target is never in sight. For frames without
    /// a colour image (a depth-only scan), which [`Perception::from_parts`] refuses.
    pub fn from_parts_without_target(
        obs: &Observation,
        masks: InstanceMasks,
        grasps: GraspMaps,
        gripper: &GripperSpec,
    ) -> Result<Self, VisionError> {
        let seen = TargetSeen::off(obs);
        Self::from_maps(obs, masks, grasps, seen, &GraspScoring::RawMap, gripper)
    }

    /// The perception of `obs` on `masks` with the target detection `seen` ([`TargetSeen::of`],
    /// and the split of the target's mask when `masks` were split by it). The masks' grasps get
    /// their map quality from `maps`; `failed` are the robot's failed grasps, and
    /// `replan_unheld` whether the masks' grasps are planned past those that held nothing
    /// ([`GraspSource::replan_unheld`]).
    #[allow(clippy::too_many_arguments)]
    fn build(
        obs: &Observation,
        masks: InstanceMasks,
        maps: MapSource<'_>,
        seen: TargetSeen,
        scoring: &GraspScoring,
        gripper: &GripperSpec,
        failed: &FailedGrasps,
        replan_unheld: bool,
    ) -> Result<Self, VisionError> {
        let TargetSeen { detection, split } = seen;
        // Fails first when the masks and the maps differ in size.
        let (grasps, map_quality) = match maps {
            MapSource::Maps(g) => {
                let best = g.best_per_instance(&masks)?;
                let q = best.into_iter().map(|g| g.map(|g| g.quality)).collect();
                (Some(g), MapQuality::Maps(q))
            }
            // Checks the sizes as the maps would, before any mask is evaluated.
            MapSource::AnalyticPerMask(params) => (
                None,
                MapQuality::PerMask(AnalyticMaskQuality::new(obs, params, &masks)?),
            ),
            MapSource::None => (None, MapQuality::None),
        };
        let points = WorldPoints::of(obs);
        let cover = CoverGraph::with_points(obs, &points, &masks);
        let n = masks.count();
        let target_pixels = detection.pixels_per_instance(&masks)?;
        let frame = Observation {
            depth: obs.depth.clone(),
            color: None,
            intrinsics: obs.intrinsics.clone(),
            pose: obs.pose,
        };
        Ok(Self {
            masks,
            grasps,
            detection,
            target_pixels,
            target_split: split,
            repeats_ruled_out: Vec::new(),
            gripper: gripper.clone(),
            points: Arc::new(points),
            source: Arc::new(GraspSource {
                frame,
                cover,
                map_quality,
                scoring: scoring.clone(),
                failed: failed.clone(),
                replan_unheld,
            }),
            grasp_of: (0..n).map(|_| OnceLock::new()).collect(),
            blockers_of: (0..n).map(|_| OnceLock::new()).collect(),
        })
    }

    /// Evaluates mask `label`'s grasp ([`mask_grasp_on`]) with its cover relations and `g_i`.
    fn evaluate(&self, label: u16) -> MaskEvaluation {
        let src = &*self.source;
        let (frame, points, masks) = (&src.frame, &*self.points, &self.masks);
        let i = label as usize;
        let avoid = src.replan_unheld.then_some(&src.failed);
        let plan =
            |q: Option<f32>| mask_grasp_on(frame, points, masks, label, q, &self.gripper, avoid);
        // With maps, a mask without a best pixel is empty; without, `mask_grasp` tells.
        let mg = match &src.map_quality {
            MapQuality::Maps(q) => q[i - 1].and_then(|g| plan(Some(g))),
            MapQuality::PerMask(analytic) => analytic
                .best_in_mask(frame, masks, label)
                .and_then(|g| plan(Some(g))),
            MapQuality::None => plan(None),
        };
        let Some(mg) = mg else {
            return MaskEvaluation::NONE;
        };
        let mut f = mg.features;
        f.covered_fraction = src.cover.covered_fraction[i];
        f.higher_neighbours = src.cover.covers[i].len() as u32;
        let (centre, yaw) = (&mg.world.centre_world, mg.world.yaw_rad);
        f.repeats_failure = src.failed.repeats(centre, yaw);
        f.repeats_unheld_failure = src.failed.repeats_unheld(centre, yaw);
        let ok = mg.clear && f.covered_fraction < MAX_COVERED_FRACTION;
        let q = match &src.scoring {
            GraspScoring::RawMap if ok => mg.grasp.quality,
            GraspScoring::RawMap => 0.0,
            GraspScoring::Calibrated(m) => m.predict(&f) as f32,
        };
        MaskEvaluation {
            planned: Some(PlannedGrasp {
                label: Some(label),
                pixel: Grasp {
                    quality: q,
                    ..mg.grasp
                },
                grasp: mg.world,
            }),
            feasible: ok,
            features: Some(f),
            jaw_blockers: mg.jaw_blockers,
            centroid: Some(mg.centroid_world),
        }
    }

    /// Mask `label`'s evaluation, made on first use; `None` for a label the frame has not.
    fn evaluation(&self, label: u16) -> Option<&MaskEvaluation> {
        let i = (label as usize).checked_sub(1)?;
        Some(self.grasp_of.get(i)?.get_or_init(|| self.evaluate(label)))
    }

    /// Mask `label`'s evaluation for a change (forced first).
    fn evaluation_mut(&mut self, label: u16) -> Option<&mut MaskEvaluation> {
        self.evaluation(label)?;
        self.grasp_of.get_mut(label as usize - 1)?.get_mut()
    }

    /// The blockers of mask `label`, nearest first (centroid to centroid), ties to the lower
    /// label: the neighbours lying on it, then the masks under its jaws not already named.
    fn find_blockers(&self, label: u16) -> Vec<u16> {
        let i = label as usize;
        let mut b: Vec<u16> = self.source.cover.covers[i]
            .iter()
            .map(|&(m, _)| m)
            .collect();
        if let Some(e) = self.evaluation(label) {
            for &m in &e.jaw_blockers {
                if !b.contains(&m) {
                    b.push(m);
                }
            }
        }
        if let Some(c) = self.centroid_of(label) {
            let d = |m: u16| {
                self.centroid_of(m)
                    .map_or(f64::INFINITY, |o| (o[0] - c[0]).hypot(o[1] - c[1]))
            };
            b.sort_by(|&x, &y| d(x).total_cmp(&d(y)).then(x.cmp(&y)));
        }
        b
    }

    /// How many masks' grasps have been evaluated so far (the rest cost nothing yet).
    pub fn evaluated(&self) -> usize {
        self.grasp_of.iter().filter(|c| c.get().is_some()).count()
    }

    /// Evaluates every mask's grasp and blockers now (a log or a caller that reads them all).
    pub fn evaluate_all(&self) {
        for l in 1..=self.masks.count() as u16 {
            self.blockers_of(l);
        }
    }

    /// Marks infeasible, with `g_i` 0, every mask whose planned grasp repeats one of `failed`
    /// ([`super::grasp_memory`]); returns their labels (also added to
    /// [`Perception::repeats_ruled_out`]).
    pub fn rule_out_repeats(&mut self, failed: &FailedGrasps) -> Vec<u16> {
        let mut out = Vec::new();
        for label in 1..=self.masks.count() as u16 {
            let Some(e) = self.evaluation_mut(label) else {
                continue;
            };
            let Some(planned) = &mut e.planned else {
                continue;
            };
            if failed.repeats(&planned.grasp.centre_world, planned.grasp.yaw_rad) {
                planned.pixel.quality = 0.0;
                e.feasible = false;
                out.push(label);
            }
        }
        self.repeats_ruled_out.extend(&out);
        out
    }

    /// Whether every mask of `rated` is ruled out as a repeat of a failed grasp
    /// ([`Perception::rule_out_repeats`]); false when nothing is ruled out.
    pub fn all_ruled_out(&self, rated: &[MaskRating]) -> bool {
        !self.repeats_ruled_out.is_empty()
            && rated
                .iter()
                .all(|r| self.repeats_ruled_out.contains(&r.label))
    }

    /// The masks of `rated` a policy may choose: those whose grasp does not repeat one that
    /// just lifted nothing ([`Perception::rule_out_repeats`]), or all of them when every one
    /// does.
    pub fn choosable<'a>(&self, rated: &'a [MaskRating]) -> Vec<&'a MaskRating> {
        let all_ruled_out = self.all_ruled_out(rated);
        rated
            .iter()
            .filter(|r| all_ruled_out || !self.repeats_ruled_out.contains(&r.label))
            .collect()
    }

    /// The grasp quality `g_i` of mask `label` (0 when it has none).
    pub fn grasp_quality(&self, label: u16) -> f64 {
        self.best_grasp(label).map_or(0.0, |g| g.quality as f64)
    }

    /// The grasp of mask `label`, in the image (its quality is `g_i`).
    pub fn best_grasp(&self, label: u16) -> Option<Grasp> {
        self.planned_grasp(label).map(|p| p.pixel)
    }

    /// The grasp of mask `label`, planned in the world.
    pub fn planned_grasp(&self, label: u16) -> Option<PlannedGrasp> {
        self.evaluation(label).and_then(|e| e.planned)
    }

    /// Whether mask `label`'s grasp is feasible: some closing axis lets both jaws descend clear
    /// of the surroundings with the item between them, and no neighbour lies on the item
    /// ([`CoverGraph::covered_fraction`] under [`MAX_COVERED_FRACTION`]).
    pub fn is_feasible(&self, label: u16) -> bool {
        self.evaluation(label).is_some_and(|e| e.feasible)
    }

    /// The masks blocking mask `label`, nearest first (centroid to centroid, ties to the lower
    /// label): neighbours lying on it (higher across its outline) and masks under its jaws'
    /// descent.
    pub fn blockers_of(&self, label: u16) -> &[u16] {
        (label as usize)
            .checked_sub(1)
            .and_then(|i| self.blockers_of.get(i))
            .map_or(&[], |c| c.get_or_init(|| self.find_blockers(label)))
    }

    /// What the robot sees of mask `label`'s grasp (`None` without a depth reading).
    pub fn features_of(&self, label: u16) -> Option<&GraspFeatures> {
        self.evaluation(label).and_then(|e| e.features.as_ref())
    }

    /// The centroid of mask `label`'s depth points (world x, y, metres; `None` without a depth
    /// reading).
    pub fn centroid_of(&self, label: u16) -> Option<[f64; 2]> {
        self.evaluation(label).and_then(|e| e.centroid)
    }

    /// How the target test decided, for logs ([`crate::vision::SightTest::describe`]), with
    /// the split of the target's mask when one was made, e.g. `"colour and size: 1 blob
    /// kept; target mask 3 (0.0104 m²) split, mask 12 split off"`.
    pub fn target_test(&self) -> String {
        let mut s = self.detection.test.describe();
        if let Some(t) = &self.target_split {
            let plural = if t.split_off.len() == 1 { "" } else { "s" };
            let off: Vec<String> = t.split_off.iter().map(u16::to_string).collect();
            s += &format!(
                "; target mask {} ({:.4} m²) split, mask{plural} {} split off",
                t.target,
                t.area_m2,
                off.join(", ")
            );
        }
        s
    }

    /// The masks with a depth point within `radius_m` of world `(x, y)` (horizontally,
    /// metres), nearest point first (ties to the lower label): what lies over that place.
    pub fn masks_near(&self, [x, y]: [f64; 2], radius_m: f64) -> Vec<u16> {
        let labels = self.masks.labels();
        let (w, _) = self.points.size();
        let mut nearest = vec![f64::INFINITY; self.masks.count() + 1];
        for (i, &l) in labels.iter().enumerate() {
            if l == 0 {
                continue;
            }
            if let Some(p) = self.points.at(i % w, i / w) {
                let d = (p.x - x).hypot(p.y - y);
                if d <= radius_m && d < nearest[l as usize] {
                    nearest[l as usize] = d;
                }
            }
        }
        let mut near: Vec<u16> = (1..nearest.len() as u16)
            .filter(|&l| nearest[l as usize].is_finite())
            .collect();
        near.sort_by(|&a, &b| {
            nearest[a as usize]
                .total_cmp(&nearest[b as usize])
                .then(a.cmp(&b))
        });
        near
    }

    /// Whether the target is in sight and some mask holds its pixels, so that the target rule
    /// has a mask to act on ([`super::target_mask`]). A target can be in sight outside every
    /// mask: a sliver at the image's border, or pixels the segmentation left out.
    pub fn target_located(&self) -> bool {
        super::target_mask(self).is_some()
    }

    /// The target-coloured pixels no mask holds, when the target is in sight: row-major pixel
    /// indices (empty when it is not in sight).
    fn unmasked_target_pixels(&self) -> Vec<usize> {
        if !self.detection.in_sight {
            return Vec::new();
        }
        let labels = self.masks.labels();
        (0..labels.len())
            .filter(|&i| self.detection.mask[i] && labels[i] == 0)
            .collect()
    }

    /// The centroid of the target's pixels with a depth reading, world x and y in metres:
    /// those in its mask when one holds them ([`super::target_mask`]), else every target
    /// pixel. `None` when the target is not in sight or none of its pixels has depth.
    pub fn target_centroid(&self) -> Option<[f64; 2]> {
        if !self.detection.in_sight {
            return None;
        }
        let labels = self.masks.labels();
        let t = super::target_mask(self);
        let (w, _) = self.points.size();
        let (mut sx, mut sy, mut n) = (0.0, 0.0, 0usize);
        for (i, &m) in self.detection.mask.iter().enumerate() {
            if !m || t.is_some_and(|t| labels[i] != t) {
                continue;
            }
            if let Some(p) = self.points.at(i % w, i / w) {
                sx += p.x;
                sy += p.y;
                n += 1;
            }
        }
        (n > 0).then(|| [sx / n as f64, sy / n as f64])
    }

    /// The masks lying on the target where it is in sight outside every mask: neighbours at
    /// least [`COVER_STEP_M`] higher right across the outline (within `COVER_REACH_M`) of the
    /// target-coloured pixels no mask holds, the test [`CoverGraph`] applies to a mask's
    /// outline. Nearest first (mask centroid to the target's, ties to the lower label); empty
    /// when the target is not in sight or a mask holds it.
    pub fn masks_over_unmasked_target(&self) -> Vec<u16> {
        if self.target_located() {
            return Vec::new();
        }
        let pixels = self.unmasked_target_pixels();
        let frame = &self.source.frame;
        let (w, h) = (self.masks.width(), self.masks.height());
        let labels = self.masks.labels();
        let is_target = |j: usize| self.detection.mask[j] && labels[j] == 0;
        let mut over: Vec<u16> = Vec::new();
        for i in pixels {
            let z = self.points.z(i);
            if z.is_nan() {
                continue;
            }
            let (u, v) = (i % w, i / w);
            let reach = metres_to_pixels(COVER_REACH_M, frame.depth.at(u, v), &frame.intrinsics);
            for j in first_outside(u, v, reach, (w, h), is_target) {
                let l = labels[j];
                if l != 0 && self.points.z(j) > z + COVER_STEP_M && !over.contains(&l) {
                    over.push(l);
                }
            }
        }
        if let Some(c) = self.target_centroid() {
            let d = |m: u16| {
                self.centroid_of(m)
                    .map_or(f64::INFINITY, |o| (o[0] - c[0]).hypot(o[1] - c[1]))
            };
            over.sort_by(|&x, &y| d(x).total_cmp(&d(y)).then(x.cmp(&y)));
        } else {
            over.sort_unstable();
        }
        over
    }

    /// Sets whether mask `label`'s grasp counts as feasible (tests of the rules built on it).
    #[cfg(test)]
    pub(crate) fn set_feasible(&mut self, label: u16, feasible: bool) {
        if let Some(e) = self.evaluation_mut(label) {
            e.feasible = feasible;
        }
    }

    /// Sets the map quality in mask `label`'s grasp features (`None` when it has none).
    fn set_map_quality(&mut self, label: u16, quality: f64) -> Option<()> {
        self.evaluation_mut(label)?.features.as_mut()?.map_quality = Some(quality);
        Some(())
    }
}

/// The first pixel outside a region in each of the four image directions from pixel `(u, v)`,
/// looking at most `reach` pixels each way in a `w` × `h` image: row-major indices, for the outline tests against higher neighbours ([`CoverGraph`]).
fn first_outside(
    u: usize,
    v: usize,
    reach: usize,
    (w, h): (usize, usize),
    inside: impl Fn(usize) -> bool,
) -> impl Iterator<Item = usize> {
    [(1i64, 0i64), (-1, 0), (0, 1), (0, -1)]
        .into_iter()
        .filter_map(move |(du, dv)| {
            (1..=reach as i64)
                .map(|step| (u as i64 + du * step, v as i64 + dv * step))
                .take_while(|&(x, y)| x >= 0 && y >= 0 && x < w as i64 && y < h as i64)
                .map(|(x, y)| y as usize * w + x as usize)
                .find(|&j| !inside(j))
        })
}

/// A mask whose edge runs under a higher neighbour over at least this fraction of its length is
/// taken to lie under that neighbour.
pub const MAX_COVERED_FRACTION: f64 = 0.15;
/// A neighbour counts as lying on a mask where it is this much higher right across the mask's
/// edge, metres.
pub const COVER_STEP_M: f64 = 0.01;
/// How far across a mask's edge a neighbour is looked for, metres (converted to pixels at the
/// edge pixel's depth, at least 1: 2 pixels at 0.54–0.9 m from a D415).
pub const COVER_REACH_M: f64 = 0.0022;
/// How far around a point's projection [`mask_grasp`] looks for the surface under it, metres
/// (at least 1 pixel: 1 pixel at 0.45–1.35 m from a D415).
pub const SURFACE_REACH_M: f64 = 0.0011;

/// Which masks lie on which, from depth: a neighbour lies on a mask where it is at least
/// [`COVER_STEP_M`] higher (world z) right across the mask's outline (within
/// [`COVER_REACH_M`]).
/// Vectors are indexed by label (index 0 unused).
#[derive(Debug, Clone, PartialEq)]
pub struct CoverGraph {
    /// The fraction of each mask's outline pixels that run under a higher neighbour.
    pub covered_fraction: Vec<f64>,
    /// For each mask, the neighbours higher across its outline with their count of outline
    /// pixels, most first (ties to the lower label).
    pub covers: Vec<Vec<(u16, usize)>>,
}

impl CoverGraph {
    /// The cover relations of `masks` on the frame `obs`.
    pub fn new(obs: &Observation, masks: &InstanceMasks) -> Self {
        Self::with_points(obs, &WorldPoints::of(obs), masks)
    }

    /// [`CoverGraph::new`] on the frame `obs` whose world points ([`WorldPoints::of`]) are
    /// already computed.
    pub fn with_points(obs: &Observation, points: &WorldPoints, masks: &InstanceMasks) -> Self {
        let (w, h) = (masks.width(), masks.height());
        let labels = masks.labels();
        let z = |i: usize| points.z(i);
        let n = masks.count() + 1;
        let (mut edge, mut covered) = (vec![0usize; n], vec![0usize; n]);
        let mut by: Vec<std::collections::BTreeMap<u16, usize>> = vec![Default::default(); n];
        for v in 0..h {
            for u in 0..w {
                let i = v * w + u;
                let l = labels[i];
                if l == 0 || z(i).is_nan() {
                    continue;
                }
                let mut on_edge = false;
                let mut over: Option<u16> = None;
                let reach = metres_to_pixels(COVER_REACH_M, obs.depth.at(u, v), &obs.intrinsics);
                for j in first_outside(u, v, reach, (w, h), |j| labels[j] == l) {
                    on_edge = true;
                    if labels[j] != 0 && z(j) > z(i) + COVER_STEP_M && over.is_none() {
                        over = Some(labels[j]);
                    }
                }
                if on_edge {
                    edge[l as usize] += 1;
                    if let Some(m) = over {
                        covered[l as usize] += 1;
                        *by[l as usize].entry(m).or_default() += 1;
                    }
                }
            }
        }
        let covered_fraction = edge
            .iter()
            .zip(&covered)
            .map(|(&e, &c)| if e == 0 { 0.0 } else { c as f64 / e as f64 })
            .collect();
        let covers = by
            .into_iter()
            .map(|m| {
                let mut v: Vec<(u16, usize)> = m.into_iter().collect();
                v.sort_by(|a, b| b.1.cmp(&a.1).then(a.0.cmp(&b.0)));
                v
            })
            .collect();
        Self {
            covered_fraction,
            covers,
        }
    }
}

/// For each label (index = label; 0 unused), the fraction of the mask's edge pixels that touch,
/// within [`COVER_REACH_M`], a pixel of another mask at least [`COVER_STEP_M`] higher (world
/// z): how much of the item's outline runs under something else.
pub fn covered_fractions(obs: &Observation, masks: &InstanceMasks) -> Vec<f64> {
    CoverGraph::new(obs, masks).covered_fraction
}

/// Closing-axis candidates tried by [`mask_grasp`], evenly over 180°.
pub const GRASP_AXES: usize = 36;
/// A chord wider than the gripper's opening less this is too wide to plan a grasp on, metres
/// (a mask's visible chord underestimates its item's).
pub const OPENING_MARGIN_M: f64 = 0.005;

/// A mask's planned grasp with what the robot sees of it.
#[derive(Debug, Clone, PartialEq)]
pub struct MaskGrasp {
    /// The grasp in the image (quality: the grasp-map quality given, or 0 without one), for
    /// logs and pictures.
    pub grasp: Grasp,
    /// The grasp, world frame: centred on the depth point of the mask pixel nearest the
    /// planned centre, on the chosen closing axis, the jaws fully open, closing the gripper's
    /// grasp depth down.
    pub world: TopDownGrasp,
    /// Whether the chosen axis is clear (both jaws descend free) and the chord fits the gripper.
    pub clear: bool,
    /// Its features; `covered_fraction` and `higher_neighbours` are 0 here (they need every
    /// mask: see [`CoverGraph`]).
    pub features: GraspFeatures,
    /// Masks under the jaws' descent on the chosen axis (other than this one).
    pub jaw_blockers: Vec<u16>,
    /// The centroid of the mask's depth points, world x–y, metres.
    pub centroid_world: [f64; 2],
}

/// A top-down parallel-jaw grasp from a mask's shape and the depth around it. Candidate centres
/// are the centroid of the mask's depth points (world x–y) and four points along its major
/// axis; for each and each of [`GRASP_AXES`] closing axes, the jaws (fully open) are centred on
/// the mask's chord under the jaw pads, and the depth image is checked where each jaw of
/// `gripper` descends: the surface there must be lower than the mask's top minus
/// [`GripperSpec::jaw_clearance_m`], and the chord must fit the opening less
/// [`OPENING_MARGIN_M`]. Feasible grasps win, then the centre nearest the centroid, then the
/// narrowest chord. The grasp's pixel is the mask pixel nearest the centre, its width (pixels) the
/// extent; its quality is `map_quality` (0 without one). `None` when the mask has no valid
/// depth pixel.
///
/// Why not GG-CNN's own pixel and angle: on simulated piles the Cornell-trained network's best
/// pixel sits near mask edges and its angle often runs along an item's long side, so the jaws
/// land on the item; GG-CNN's quality still rates each mask (eq. 2).
pub fn mask_grasp(
    obs: &Observation,
    masks: &InstanceMasks,
    label: u16,
    map_quality: Option<f32>,
    gripper: &GripperSpec,
) -> Option<MaskGrasp> {
    mask_grasp_on(
        obs,
        &WorldPoints::of(obs),
        masks,
        label,
        map_quality,
        gripper,
        None,
    )
}

/// [`mask_grasp`] on the frame `obs` whose world points ([`WorldPoints::of`]) are already
/// computed (each pixel deprojected once for all the frame's masks), passing over the candidate
/// grasps that repeat a failure of `avoid` in which the gripper held nothing
/// ([`FailedGrasps::repeats_unheld`]): among candidates equally feasible, one that repeats no
/// such failure wins, then the ranking of [`mask_grasp`]. A failure of that kind (a jaw on a
/// neighbour, an item wider than the opening, nothing between the jaws) stays on the unchanged
/// pile, so the same grasp would meet it again; a slip is a draw of the hold and is not
/// avoided. The test is on a candidate's chord centre, the grasp's centre on the nearest mask
/// pixel. With `avoid` `None` (or a memory without such a failure near the mask), the grasp of
/// [`mask_grasp`].
pub fn mask_grasp_on(
    obs: &Observation,
    points: &WorldPoints,
    masks: &InstanceMasks,
    label: u16,
    map_quality: Option<f32>,
    gripper: &GripperSpec,
    avoid: Option<&FailedGrasps>,
) -> Option<MaskGrasp> {
    let jaw_depth = gripper.jaw_clearance_m();
    let jaw_half_width = gripper.pad_half_width_m();
    let (w, h) = (masks.width(), masks.height());
    let labels = masks.labels();
    let k = &obs.intrinsics;
    let world = |u: usize, v: usize| points.at(u, v);
    let mut pts: Vec<(usize, crate::geometry::PointWorld)> = Vec::new();
    let mut mask_pixels = 0usize;
    let mut at_border = false;
    let mut area = 0.0;
    for i in masks.bounds(label)?.indices(w) {
        if labels[i] == label {
            let (u, v) = (i % w, i / w);
            mask_pixels += 1;
            at_border |= u == 0 || v == 0 || u + 1 == w || v + 1 == h;
            if let Some(p) = world(u, v) {
                let d = obs.depth.at(u, v) as f64;
                area += (d / k.fx).abs() * (d / k.fy).abs();
                pts.push((i, p));
            }
        }
    }
    if pts.is_empty() {
        return None;
    }
    let n = pts.len() as f64;
    let (cx, cy) = pts
        .iter()
        .fold((0.0, 0.0), |(a, b), (_, p)| (a + p.x, b + p.y));
    let (cx, cy) = (cx / n, cy / n);
    let top = pts
        .iter()
        .map(|(_, p)| p.z)
        .fold(f64::NEG_INFINITY, f64::max);
    // The surface height (world z) under a world x–y point, from the depth image: the highest
    // valid reading within SURFACE_REACH_M of its projection at the item's top height, and its
    // label.
    let surface = |x: f64, y: f64| -> Option<(f64, u16)> {
        let p_cam = obs.pose.world_to_camera(&nalgebra::Point3::new(x, y, top));
        let (pu, pv) = k.project(&p_cam)?;
        let (pu, pv) = (pu.round() as i64, pv.round() as i64);
        let r = metres_to_pixels(SURFACE_REACH_M, p_cam.z as f32, k) as i64;
        let mut best: Option<(f64, u16)> = None;
        for dv in -r..=r {
            for du in -r..=r {
                let (u, v) = (pu + du, pv + dv);
                if u < 0 || v < 0 || u >= w as i64 || v >= h as i64 {
                    continue;
                }
                let (u, v) = (u as usize, v as usize);
                if let Some(p) = world(u, v)
                    && best.is_none_or(|b| p.z > b.0)
                {
                    best = Some((p.z, labels[v * w + u]));
                }
            }
        }
        best
    };
    // Candidate centres: the centroid and points along the mask's major axis, so that a mask
    // holding two items (or an item partly hidden) can still be taken by one part.
    let (mut sxx, mut sxy, mut syy) = (0.0, 0.0, 0.0);
    for (_, p) in &pts {
        let (dx, dy) = (p.x - cx, p.y - cy);
        sxx += dx * dx;
        sxy += dx * dy;
        syy += dy * dy;
    }
    let major = 0.5 * (2.0 * sxy).atan2(sxx - syy);
    let (mx, my) = (major.cos(), major.sin());
    let (mlo, mhi) = pts
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), (_, p)| {
            let s = (p.x - cx) * mx + (p.y - cy) * my;
            (lo.min(s), hi.max(s))
        });
    let mut centres = vec![(0.0, [cx, cy])];
    for f in [-2.0 / 3.0, -1.0 / 3.0, 1.0 / 3.0, 2.0 / 3.0] {
        let off = if f < 0.0 { -f * mlo } else { f * mhi };
        centres.push((off.abs(), [cx + off * mx, cy + off * my]));
    }
    // (blocked or too wide, repeats a failure that held nothing, distance from the centroid,
    // width): smaller is better.
    type Rank = (bool, bool, f64, f64);
    let mut best: Option<(Rank, f64, [f64; 2], f64)> = None;
    let reach = gripper.open_jaw_offset_m();
    let jaw_points = |centre: [f64; 2], ax: f64, ay: f64| {
        [-1.0, 1.0].into_iter().flat_map(move |side| {
            [-jaw_half_width, 0.0, jaw_half_width]
                .into_iter()
                .map(move |t| {
                    (
                        centre[0] + side * reach * ax - t * ay,
                        centre[1] + side * reach * ay + t * ax,
                    )
                })
        })
    };
    // The points' x and y, bucketed: the chord loop below asks for 5 · GRASP_AXES chords.
    let (xs, ys): (Vec<f64>, Vec<f64>) = pts.iter().map(|(_, p)| (p.x, p.y)).unzip();
    let chords = ChordPoints::new(&xs, &ys, jaw_half_width);
    for &(offset, [ox, oy]) in &centres {
        for a in 0..GRASP_AXES {
            let phi = a as f64 * std::f64::consts::PI / GRASP_AXES as f64;
            let (ax, ay) = (phi.cos(), phi.sin());
            // The chord under the jaws' band through the candidate centre: the extent along
            // the axis of the points within the pads' half-width of it. Points outside the
            // band count as ±∞ (no branch to mispredict; min and max are unchanged by them).
            let (lo, hi) = chords.extent([ox, oy], [ax, ay], jaw_half_width);
            if lo > hi {
                continue;
            }
            let width = hi - lo;
            let mid = 0.5 * (lo + hi);
            let centre = [ox + mid * ax, oy + mid * ay];
            let too_wide = width > gripper.max_opening_m - OPENING_MARGIN_M;
            let blocked = jaw_points(centre, ax, ay)
                .any(|(x, y)| surface(x, y).is_some_and(|(z, _)| z > top - jaw_depth));
            let repeats = avoid.is_some_and(|f| {
                f.repeats_unheld(
                    &crate::geometry::PointWorld::new(centre[0], centre[1], top),
                    phi,
                )
            });
            let key = (blocked || too_wide, repeats, offset, width);
            if best.is_none_or(|(b, ..)| key.partial_cmp(&b) == Some(std::cmp::Ordering::Less)) {
                best = Some((key, phi, centre, width));
            }
        }
    }
    let ((infeasible, ..), phi, centre, width) = best?;
    // What the chosen axis's jaws meet.
    let (ax, ay) = (phi.cos(), phi.sin());
    let mut clearance = 0.1f64;
    let mut highest_jaw = f64::NEG_INFINITY;
    let mut jaw_blockers = Vec::new();
    for (x, y) in jaw_points(centre, ax, ay) {
        if let Some((z, l)) = surface(x, y) {
            clearance = clearance.min(top - jaw_depth - z);
            highest_jaw = highest_jaw.max(z);
            if z > top - jaw_depth && l != 0 && l != label && !jaw_blockers.contains(&l) {
                jaw_blockers.push(l);
            }
        }
    }
    let (centre_index, _) = *pts
        .iter()
        .min_by(|a, b| {
            let da = (a.1.x - centre[0]).powi(2) + (a.1.y - centre[1]).powi(2);
            let db = (b.1.x - centre[0]).powi(2) + (b.1.y - centre[1]).powi(2);
            da.total_cmp(&db)
        })
        .expect("non-empty");
    let (u, v) = (centre_index % w, centre_index / w);
    let d = obs.depth.at(u, v) as f64;
    let c_world = obs
        .pose
        .camera_to_world(&k.deproject(u as f64, v as f64, d));
    let along = nalgebra::Point3::new(
        c_world.x + 0.01 * phi.cos(),
        c_world.y + 0.01 * phi.sin(),
        c_world.z,
    );
    let (pu, pv) = k.project(&obs.pose.world_to_camera(&along))?;
    // The grasp maps' convention: the axis is (cos θ, −sin θ) in (u, v); θ in (−π/2, π/2].
    let angle = (-(pv - v as f64)).atan2(pu - u as f64);
    let angle = if angle > std::f64::consts::FRAC_PI_2 {
        angle - std::f64::consts::PI
    } else if angle <= -std::f64::consts::FRAC_PI_2 {
        angle + std::f64::consts::PI
    } else {
        angle
    };
    // The spread of the mask across and along its major axis.
    let tr = sxx + syy;
    let det = sxx * syy - sxy * sxy;
    let disc = (0.25 * tr * tr - det).max(0.0).sqrt();
    let (l_max, l_min) = (0.5 * tr + disc, (0.5 * tr - disc).max(0.0));
    let roundness = if l_max > 0.0 {
        (l_min / l_max).sqrt()
    } else {
        1.0
    };
    let features = GraspFeatures {
        map_quality: map_quality.map(feature_quality),
        jaw_clearance_m: clearance.clamp(-0.1, 0.1),
        chord_width_m: width,
        width_margin_m: gripper.max_opening_m - width,
        covered_fraction: 0.0,
        higher_neighbours: 0,
        mask_area_m2: area,
        top_height_m: top,
        height_above_jaws_m: if highest_jaw.is_finite() {
            top - highest_jaw
        } else {
            top
        },
        centre_offset_m: (centre[0] - cx).hypot(centre[1] - cy),
        roundness,
        valid_depth_fraction: pts.len() as f64 / mask_pixels as f64,
        at_image_border: at_border,
        repeats_failure: false,
        repeats_unheld_failure: false,
    };
    Some(MaskGrasp {
        world: TopDownGrasp::new(c_world, phi, gripper.max_opening_m, gripper.grasp_depth_m),
        grasp: Grasp {
            u,
            v,
            quality: map_quality.unwrap_or(0.0),
            angle: angle as f32,
            width: (width * k.fx / d) as f32,
        },
        clear: !infeasible,
        features,
        jaw_blockers,
        centroid_world: [cx, cy],
    })
}

/// A grasp map's quality as a grasp feature: clamped to [0, 2] (GG-CNN's raw output can pass 1).
fn feature_quality(q: f32) -> f64 {
    (q as f64).clamp(0.0, 2.0)
}

/// The perception pipeline: a depth segmenter, a grasp estimator and the target's colour.
#[derive(Debug)]
pub struct Perceiver {
    segmenter: DepthSegmenter,
    estimator: GraspEstimator,
    target_color: TargetColor,
    scoring: GraspScoring,
    gripper: GripperSpec,
}

impl Perceiver {
    /// A pipeline from perception settings and a grasp estimator, planning mask grasps for the
    /// default gripper (a Robotiq 2F-85).
    pub fn new(settings: VisionSettings, estimator: GraspEstimator) -> Self {
        Self {
            segmenter: DepthSegmenter::new(settings.segment),
            estimator,
            target_color: settings.target,
            scoring: GraspScoring::RawMap,
            gripper: GripperSpec::default(),
        }
    }

    /// The same pipeline planning mask grasps for `gripper` (the run configuration's
    /// `[gripper]`). A simulated search executes its grasps with the same gripper.
    /// The analytic grasp maps are computed for the same gripper.
    pub fn with_gripper(mut self, gripper: GripperSpec) -> Self {
        if let GraspEstimator::Analytic(p) = &mut self.estimator {
            p.gripper = gripper.clone();
        }
        Self { gripper, ..self }
    }

    /// The gripper mask grasps are planned for.
    pub fn gripper(&self) -> &GripperSpec {
        &self.gripper
    }

    /// The same pipeline with `g_i` from `scoring`.
    pub fn with_scoring(self, scoring: GraspScoring) -> Self {
        Self { scoring, ..self }
    }

    /// How `g_i` is scored.
    pub fn scoring(&self) -> &GraspScoring {
        &self.scoring
    }

    /// The grasp-map source.
    pub fn estimator(&self) -> &GraspEstimator {
        &self.estimator
    }

    /// The grasp model in use.
    pub fn grasp_model(&self) -> GraspModel {
        self.estimator.model()
    }

    /// Perceives one frame for a search in `belief`'s workspace: masks only inside the
    /// workspace box, the target only where a target-coloured blob inside it has a size its
    /// box can show (it needs a colour image for the target detection).
    pub fn perceive(&self, obs: &Observation, belief: &Belief) -> Result<Perception, VisionError> {
        self.perceive_for(obs, belief, true)
    }

    /// As [`Perceiver::perceive`]; the grasp maps are computed only when `maps_read` (the
    /// chooser reads them, [`crate::policy::Policy::reads_grasp_maps`]) or when `g_i` depends
    /// on them ([`GraspScoring::reads_map_quality`]) and the model is GG-CNN; the analytic
    /// model's quality is then computed on each mask as its grasp is evaluated. Without either
    /// the masks' features have no map quality; [`Perceiver::fill_map_quality`] adds it to the
    /// mask a grasp was chosen on. Every decision is the same either way.
    pub fn perceive_for(
        &self,
        obs: &Observation,
        belief: &Belief,
        maps_read: bool,
    ) -> Result<Perception, VisionError> {
        self.perceive_with(obs, belief, maps_read, None)
    }

    /// As [`Perceiver::perceive_for`], on `masks` when they are given (a robot's own
    /// segmentation, [`crate::search::Robot::instance_masks`]) instead of segmenting `obs`.
    /// A frame without a colour image is perceived with target detection off: the target is
    /// never in sight.
    pub fn perceive_with(
        &self,
        obs: &Observation,
        belief: &Belief,
        maps_read: bool,
        masks: Option<InstanceMasks>,
    ) -> Result<Perception, VisionError> {
        let masks = match masks {
            Some(m) => m,
            None => {
                let segmenter = self.segmenter.clone().with_workspace(*belief.workspace());
                segmenter.segment(obs)?
            }
        };
        // When only `g_i` reads the maps, the analytic model's quality is computed on the masks
        // whose grasps are evaluated, one at a time; GG-CNN runs once over all the masks (one
        // pass over their rectangle costs less than a pass per mask with its margin).
        let (masks, seen) = match obs.color {
            Some(_) => {
                let dims = &belief.target().dims;
                let seen = TargetSeen::of(
                    obs,
                    Some(&self.target_color),
                    Some((dims, belief.workspace())),
                )?;
                let params = &self.segmenter.params;
                if params.split_merged_target {
                    seen.split(obs, masks, dims, params.min_area_m2)
                } else {
                    (masks, seen)
                }
            }
            None => (masks, TargetSeen::off(obs)),
        };
        let maps = match &self.estimator {
            _ if maps_read => MapSource::Maps(self.estimator.grasp_maps_on_masks(obs, &masks)?),
            _ if !self.scoring.reads_map_quality() => MapSource::None,
            GraspEstimator::Analytic(p) => MapSource::AnalyticPerMask(p),
            GraspEstimator::GgCnn(_) => {
                MapSource::Maps(self.estimator.grasp_maps_on_masks(obs, &masks)?)
            }
        };
        let failed = belief.failed_grasps();
        let replan = belief.replans_unheld_repeats();
        let mut p = Perception::build(
            obs,
            masks,
            maps,
            seen,
            &self.scoring,
            &self.gripper,
            failed,
            replan,
        )?;
        if belief.avoids_repeated_grasps() {
            p.rule_out_repeats(failed);
        }
        Ok(p)
    }

    /// Adds the grasp maps' quality to the features of mask `label` of a perception of `obs`
    /// made without maps ([`Perceiver::perceive_for`]): the best map quality inside the mask,
    /// the same value the maps would have given it, computed on that mask alone. Nothing
    /// changes when the perception has maps, or the mask has no features or already has its
    /// map quality (the analytic model's, computed per mask for raw scoring).
    pub fn fill_map_quality(
        &self,
        obs: &Observation,
        perception: &mut Perception,
        label: u16,
    ) -> Result<(), VisionError> {
        let has = perception
            .features_of(label)
            .map(|f| f.map_quality.is_some());
        if perception.grasps.is_some() || has.is_none_or(|has| has) {
            return Ok(());
        }
        let labels = perception.masks.labels();
        let best = self
            .estimator
            .best_quality_where(obs, &perception.masks, |p| labels[p] == label)?;
        if let Some(q) = best {
            perception.set_map_quality(label, feature_quality(q));
        }
        Ok(())
    }
}
