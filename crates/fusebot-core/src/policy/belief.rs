//! What the robot knows between two actions: the visibility map built from every frame so far,
//! the localized tags, the catalog of tagged items, the target's description and where the
//! target was last seen. Nothing here comes from a simulator's ground truth: it is all built
//! from [`Observation`]s, [`TagEstimate`]s and their perception.

use super::grasp_memory::FailedGrasps;
use super::{PlannedGrasp, PolicyError, TargetSighting};
use crate::catalog::{Catalog, Epc};
use crate::grid::GridSpec;
use crate::io::TargetSpec;
use crate::map::{IntegrationStats, VisibilityMap};
use crate::observation::Observation;
use crate::occupancy::{
    Distribution, DistributionError, DistributionModels, DistributionReport, RfKernelModel,
    TargetKernelModel, compute_distribution_with,
};
use crate::rf::TagEstimate;
use std::cell::OnceCell;

/// The robot's belief about the workspace (world frame, metres).
#[derive(Debug, Clone)]
pub struct Belief {
    map: VisibilityMap,
    max_range_m: f64,
    tags: Vec<TagEstimate>,
    catalog: Catalog,
    target: TargetSpec,
    frames: usize,
    models: DistributionModels,
    distribution: OnceCell<Result<(Distribution, DistributionReport), DistributionError>>,
    failed_grasps: FailedGrasps,
    avoid_repeated_grasps: bool,
    replan_unheld_repeats: bool,
    sighting: TargetSighting,
}

impl Belief {
    /// An empty belief over `workspace`; depth readings beyond `max_range_m` metres are
    /// truncated when frames are integrated.
    pub fn new(
        workspace: GridSpec,
        max_range_m: f64,
        catalog: Catalog,
        target: TargetSpec,
    ) -> Self {
        Self::from_map(VisibilityMap::new(workspace), max_range_m, catalog, target)
    }

    /// A belief starting from a map built elsewhere (e.g. from a recorded scan).
    pub fn from_map(
        map: VisibilityMap,
        max_range_m: f64,
        catalog: Catalog,
        target: TargetSpec,
    ) -> Self {
        Self {
            map,
            max_range_m,
            tags: Vec::new(),
            catalog,
            target,
            frames: 0,
            models: DistributionModels::default(),
            distribution: OnceCell::new(),
            failed_grasps: FailedGrasps::default(),
            avoid_repeated_grasps: false,
            replan_unheld_repeats: false,
            sighting: TargetSighting::default(),
        }
    }

    /// The same belief that, when `on`, makes perception treat a mask's grasp as infeasible
    /// while it repeats a grasp that lifted nothing since something was last lifted
    /// ([`super::grasp_memory`]). Default off.
    pub fn with_repeat_avoidance(mut self, on: bool) -> Self {
        self.avoid_repeated_grasps = on;
        self
    }

    /// Whether repeats of failed grasps are avoided ([`Belief::with_repeat_avoidance`]).
    pub fn avoids_repeated_grasps(&self) -> bool {
        self.avoid_repeated_grasps
    }

    /// The same belief that, when `on`, makes perception plan each mask's grasp past the
    /// remembered failures in which the gripper held nothing ([`super::mask_grasp_on`]): the
    /// mask stays choosable, with another grasp. Default off.
    pub fn with_unheld_replanning(mut self, on: bool) -> Self {
        self.replan_unheld_repeats = on;
        self
    }

    /// Whether grasps are planned past failures that held nothing
    /// ([`Belief::with_unheld_replanning`]).
    pub fn replans_unheld_repeats(&self) -> bool {
        self.replan_unheld_repeats
    }

    /// Records an executed grasp's outcome: a grasp that lifted nothing is remembered; lifting
    /// anything forgets every remembered failure (the pile has changed).
    pub fn record_grasp_outcome(&mut self, grasp: &PlannedGrasp, lifted_something: bool) {
        self.record_grasp_report(grasp, lifted_something, None);
    }

    /// [`Belief::record_grasp_outcome`] with whether the gripper had closed on an item when the
    /// grasp lifted nothing ([`crate::search::GraspReport::held`]; `None`: it cannot tell).
    pub fn record_grasp_report(
        &mut self,
        grasp: &PlannedGrasp,
        lifted_something: bool,
        held: Option<bool>,
    ) {
        if lifted_something {
            self.failed_grasps.clear();
        } else {
            self.failed_grasps.record(grasp, held);
        }
    }

    /// Remembers where the frame perceived as `perception` shows the target, if it does
    /// ([`TargetSighting::update`]). A search records every frame it looks at.
    pub fn record_sighting(&mut self, perception: &super::Perception) {
        self.sighting.update(perception);
    }

    /// Where the target was last seen in the frames recorded ([`Belief::record_sighting`]).
    pub fn target_sighting(&self) -> &TargetSighting {
        &self.sighting
    }

    /// The grasps that lifted nothing since something was last lifted.
    pub fn failed_grasps(&self) -> &FailedGrasps {
        &self.failed_grasps
    }

    /// The same belief with the RF kernels of `model` (default: [`RfKernelModel::Occupancy`]).
    pub fn with_rf_kernel(mut self, model: RfKernelModel) -> Self {
        self.models.rf_kernel = model;
        self.distribution = OnceCell::new();
        self
    }

    /// The same belief with the target kernel `model` (default: [`TargetKernelModel::Paper`]).
    pub fn with_target_kernel(mut self, model: TargetKernelModel) -> Self {
        self.models.target_kernel = model;
        self.distribution = OnceCell::new();
        self
    }

    /// The RF kernel model of the distribution.
    pub fn rf_kernel(&self) -> RfKernelModel {
        self.models.rf_kernel
    }

    /// The target kernel model of the distribution.
    pub fn target_kernel(&self) -> TargetKernelModel {
        self.models.target_kernel
    }

    /// Adds one frame to the visibility map (later frames override earlier ones where the pile
    /// has changed, by the map's log-odds fusion).
    pub fn integrate(&mut self, obs: &Observation) -> IntegrationStats {
        self.distribution = OnceCell::new();
        self.frames += 1;
        self.map.integrate(obs, self.max_range_m)
    }

    /// Replaces the tag estimates (world frame).
    pub fn set_tags(&mut self, tags: Vec<TagEstimate>) {
        self.distribution = OnceCell::new();
        self.tags = tags;
    }

    /// Forgets a tag whose item has left the workspace (e.g. read in the gripper after a
    /// grasp). Returns whether it was known.
    pub fn remove_tag(&mut self, epc: &Epc) -> bool {
        let before = self.tags.len();
        self.tags.retain(|t| &t.epc != epc);
        let removed = self.tags.len() != before;
        if removed {
            self.distribution = OnceCell::new();
        }
        removed
    }

    /// The voxel grid over the workspace.
    pub fn workspace(&self) -> &GridSpec {
        self.map.spec()
    }

    /// The visibility map.
    pub fn map(&self) -> &VisibilityMap {
        &self.map
    }

    /// Frames integrated so far.
    pub fn frames(&self) -> usize {
        self.frames
    }

    /// The tag estimates in use.
    pub fn tags(&self) -> &[TagEstimate] {
        &self.tags
    }

    /// The catalog of tagged items.
    pub fn catalog(&self) -> &Catalog {
        &self.catalog
    }

    /// What is searched for.
    pub fn target(&self) -> &TargetSpec {
        &self.target
    }

    /// The target's occupancy distribution `P` from the current map and tags (computed once per
    /// change of either). When the tags' kernels leave no voxel with positive weight, the
    /// distribution of the map alone (its report then lists no kernels).
    pub fn distribution(&self) -> Result<&(Distribution, DistributionReport), PolicyError> {
        self.distribution
            .get_or_init(|| {
                let c = self.map.uncertainty();
                compute_distribution_with(&c, &self.tags, &self.catalog, &self.target, self.models)
                    .or_else(|e| {
                        // The RF kernels can cancel every unobserved voxel (tags localized
                        // inside the only hiding places): fall back to vision alone.
                        if self.tags.is_empty() {
                            return Err(e);
                        }
                        compute_distribution_with(&c, &[], &self.catalog, &self.target, self.models)
                    })
            })
            .as_ref()
            .map_err(|e| PolicyError::Distribution(Box::new(e.clone())))
    }
}
