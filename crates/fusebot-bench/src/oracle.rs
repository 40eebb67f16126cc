//! The oracle: a lower bound for the benchmark's tables, **not a robot policy**. It reads the
//! simulator's ground truth to know where the target is and removes only what covers it.
//!
//! Each step it looks from above the target, samples vertical lines through the target's
//! footprint, and finds the item each line meets first. When every line meets the target, or
//! the target's grasp would lift it by the simulator's own geometry, it grasps the target; otherwise one of the items met (or of the items lying on those) whose
//! grasp is clear, preferring those that cover most of the target.
//! The grasp is [`mask_grasp`] on that item's true pixels, so the oracle chooses perfectly and
//! grasps with the same rule as every policy. Its grasp's map quality (logged, never used to
//! choose) is the best of the step's grasp maps over the item's true pixels; an oracle given
//! the analytic model ([`Oracle::with_analytic_maps`]) scores those pixels itself, so the
//! search need not compute the frame's maps for it.

use fusebot_core::policy::{Action, Decision, PlannedGrasp, Step, mask_grasp_on, ratings};
use fusebot_core::vision::grasp::analytic_best_quality_where;
use fusebot_core::vision::{AnalyticParams, InstanceMasks};
use fusebot_core::world_points::WorldPoints;
use fusebot_core::{CameraPose, PointWorld};
use fusebot_sim::Simulator;
use nalgebra::Vector3;
use std::collections::BTreeMap;

/// The ground-truth oracle (evaluation only).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Oracle {
    /// The analytic model of the perception, when the oracle scores its grasp's map quality
    /// itself; `None`: it reads the step's grasp maps.
    maps: Option<AnalyticParams>,
}

impl Oracle {
    /// The policy name used in results.
    pub const NAME: &'static str = "oracle";

    /// An oracle that scores the map quality of its grasp itself with the analytic model
    /// `params` (the perception's own, so the value is the one the step's maps would give).
    pub fn with_analytic_maps(params: AnalyticParams) -> Self {
        Self { maps: Some(params) }
    }

    /// Whether it reads the step's grasp maps (it does unless it scores its grasp itself).
    pub fn reads_grasp_maps(&self) -> bool {
        self.maps.is_none()
    }

    /// The camera above the target's centre at the height of `home`.
    pub fn view(&self, sim: &Simulator, home: &CameraPose) -> CameraPose {
        let [x, y] = target_centre_xy(sim);
        CameraPose::looking_down(Vector3::new(x, y, home.centre_world().z))
    }

    /// The next grasp: the target once its grasp would lift it by the simulator's geometry
    /// (or nothing lies over it); until then, among the items met first over its footprint and
    /// the items on top of those, one whose grasp would take it, then one whose grasp is clear,
    /// preferring the items covering most of the target.
    pub fn decide(&self, sim: &Simulator, step: &Step<'_>) -> Decision {
        let rated = ratings(step.perception, &[]);
        if !sim.target_present() {
            return Decision::stop("the target is no longer on the table", rated);
        }
        let obs = step.observation;
        let ids = sim.instances(&obs.pose);
        let target_id = sim.target_id();
        let over_target = first_hits_over(sim, target_id);
        // The target once nothing lies over any part of it; until then, what covers it. Items
        // by truth id.
        let mut candidates: Vec<(u16, usize)> = over_target
            .iter()
            .filter(|(i, _)| **i != target_id)
            .map(|(&i, &n)| (i, n))
            .collect();
        let bare = candidates.is_empty();
        // The target itself whenever it shows: taken first once the simulator's geometry says
        // its grasp would lift it (see below), even if something still touches its footprint.
        candidates.push((target_id, if bare { usize::MAX } else { 0 }));
        // What lies on the covering items comes next (it may be what buries them).
        let level1: Vec<u16> = candidates.iter().map(|c| c.0).collect();
        for i in level1 {
            if i == target_id {
                continue;
            }
            for j in first_hits_over(sim, i).into_keys() {
                if j != target_id && !candidates.iter().any(|c| c.0 == j) {
                    candidates.push((j, 0));
                }
            }
        }
        let grasps = &step.perception.grasps;
        let labels = step.perception.masks.labels();
        // (takes its item, takes the target, clear in depth, footprint lines met): larger wins.
        type Rank = (bool, bool, bool, usize);
        let mut best: Option<(Rank, PlannedGrasp, u16)> = None;
        let points = WorldPoints::of(obs);
        for (id, hits) in candidates {
            let Ok(truth_masks) = InstanceMasks::from_labels(
                obs.depth.width(),
                obs.depth.height(),
                ids.iter().map(|&i| u16::from(i == id)).collect(),
            ) else {
                continue;
            };
            // The quality only goes into the log; it is filled in for the grasp chosen.
            let Some(mg) = mask_grasp_on(
                obs,
                &points,
                &truth_masks,
                1,
                Some(0.0),
                sim.gripper(),
                None,
            ) else {
                continue;
            };
            let (g, clear) = (mg.grasp, mg.clear);
            let label = labels[g.v * obs.depth.width() + g.u];
            let planned = PlannedGrasp {
                label: (label > 0).then_some(label),
                pixel: g,
                grasp: mg.world,
            };
            // A well-planned grasp: the simulator's own geometry says it takes this item (slip
            // aside); ground truth, as everywhere in the oracle.
            let takes_it = sim.would_hold(&planned.grasp) == Ok(id);
            let rank = (takes_it, takes_it && id == target_id, clear, hits);
            if best.as_ref().is_none_or(|b| rank > b.0) {
                best = Some((rank, planned, id));
            }
        }
        if let Some((_, g, id)) = &mut best {
            let truth = |i: usize| ids[i] == *id;
            let best = match (grasps, &self.maps) {
                (Some(m), _) => m.best_where(truth).map(|b| b.quality),
                (None, Some(params)) => {
                    analytic_best_quality_where(obs, params, &step.perception.masks, truth)
                        .ok()
                        .flatten()
                }
                (None, None) => None,
            };
            g.pixel.quality = best.unwrap_or(0.0);
        }
        match best {
            Some((_, g, id)) => Decision {
                action: Action::Grasp(g),
                reason: if id == target_id {
                    "oracle: the target is uncovered".to_owned()
                } else {
                    format!("oracle: item {id} lies on the target or on what covers it")
                },
                masks: rated,
            },
            None => Decision::stop("oracle: nothing over the target is in view", rated),
        }
    }
}

/// Sample points over item `id`'s footprint (world frame, metres): its centroid and the points
/// 40 % and 80 % of the way to each vertex, computed in the physics' single precision.
fn footprint_points(sim: &Simulator, id: u16) -> Vec<PointWorld> {
    let pts = sim.item_vertices_world(id).unwrap_or_default();
    let n = pts.len().max(1) as f32;
    let sum = pts
        .iter()
        .fold([0.0f32; 3], |a, p| [a[0] + p[0], a[1] + p[1], a[2] + p[2]]);
    let c = sum.map(|s| s / n);
    let world = |q: [f32; 3]| PointWorld::new(q[0] as f64, q[1] as f64, q[2] as f64);
    let mut out = vec![world(c)];
    for f in [0.4f32, 0.8] {
        for p in &pts {
            out.push(world([0, 1, 2].map(|k| c[k] + (p[k] - c[k]) * f)));
        }
    }
    out
}

/// How often each item (by truth id) is met first by vertical lines through item `id`'s
/// footprint (the item itself where it is exposed).
fn first_hits_over(sim: &Simulator, id: u16) -> BTreeMap<u16, usize> {
    let mut hits = BTreeMap::new();
    for p in footprint_points(sim, id) {
        if let Some(hit) = sim.first_item_below(p.x, p.y) {
            *hits.entry(hit).or_default() += 1;
        }
    }
    hits
}

/// The target's footprint centroid (world x, y, metres).
fn target_centre_xy(sim: &Simulator) -> [f64; 2] {
    let c = footprint_points(sim, sim.target_id())[0];
    [c.x, c.y]
}
