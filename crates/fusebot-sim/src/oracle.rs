//! The oracle: a lower bound for the benchmark's tables, **not a robot policy**. It reads the
//! simulator's ground truth to know where the target is and removes only what covers it.
//!
//! Each step it looks from above the target, samples vertical lines through the target's
//! footprint, and finds the item each line meets first. If the target itself is met, it grasps
//! the target; otherwise it grasps the item met most often (the top of what covers the target).
//! The grasp is the best of the perception's grasp map over that item's true pixels, so the
//! oracle chooses perfectly but grasps with the same planner as every policy.

use crate::physics::STATIC_USER_DATA;
use crate::sim::Simulator;
use fusebot_core::policy::{Action, Decision, PlannedGrasp, Step, ratings};
use fusebot_core::{CameraPose, PointWorld};
use nalgebra::Vector3;
use rapier3d::glamx::Vec3;
use std::collections::BTreeMap;

/// The ground-truth oracle (evaluation only).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Oracle;

impl Oracle {
    /// The policy name used in results.
    pub const NAME: &'static str = "oracle";

    /// The camera above the target's centre at the height of `home`.
    pub fn view(&self, sim: &Simulator, home: &CameraPose) -> CameraPose {
        let [x, y] = target_centre_xy(sim);
        CameraPose::looking_down(Vector3::new(x, y, home.centre_world().z))
    }

    /// The next grasp: the target when nothing covers part of it, else the item on top of it.
    pub fn decide(&self, sim: &Simulator, step: &Step<'_>) -> Decision {
        let rated = ratings(step.perception, &[]);
        let Some(object) = top_item_over_target(sim) else {
            return Decision::stop("the target is no longer on the table", rated);
        };
        let target_id = sim.objects[sim.target].id;
        let id = sim.objects[object].id;
        let ids = sim.instances(&step.observation.pose);
        let grasps = &step.perception.grasps;
        let best = grasps.best_where(|i| ids[i] == id);
        let reason = if id == target_id {
            "oracle: the target is uncovered".to_owned()
        } else {
            format!("oracle: item {id} lies on the target")
        };
        let labels = step.perception.masks.labels();
        match best.and_then(|g| {
            let label = labels[g.v * grasps.image_width + g.u];
            PlannedGrasp::on_frame(step.observation, &g, (label > 0).then_some(label))
        }) {
            Some(g) => Decision {
                action: Action::Grasp(g),
                reason,
                masks: rated,
            },
            None => Decision::stop(format!("{reason}, but it is not in view"), rated),
        }
    }
}

fn target_points(sim: &Simulator) -> Vec<PointWorld> {
    let t = &sim.objects[sim.target];
    let pose = sim.physics.pose(t.body);
    let pts: Vec<Vec3> = t
        .mesh
        .vertices
        .iter()
        .map(|v| pose.transform_point(Vec3::from_array(*v)))
        .collect();
    let n = pts.len().max(1) as f32;
    let c = pts.iter().fold(Vec3::ZERO, |a, p| a + *p) / n;
    let mut out = vec![PointWorld::new(c.x as f64, c.y as f64, c.z as f64)];
    for f in [0.4f32, 0.8] {
        for p in &pts {
            let q = c + (*p - c) * f;
            out.push(PointWorld::new(q.x as f64, q.y as f64, q.z as f64));
        }
    }
    out
}

fn target_centre_xy(sim: &Simulator) -> [f64; 2] {
    let c = target_points(sim)[0];
    [c.x, c.y]
}

/// The object index met most often by vertical lines through the target's footprint; the
/// target's own index as soon as one line meets it first. `None` once the target is gone.
fn top_item_over_target(sim: &Simulator) -> Option<usize> {
    if !sim.target_present() {
        return None;
    }
    let mut hits: BTreeMap<usize, usize> = BTreeMap::new();
    for p in target_points(sim) {
        if let Some((u, _)) = sim.first_below(p.x, p.y)
            && u != STATIC_USER_DATA
        {
            let index = u as usize;
            if index == sim.target {
                return Some(index);
            }
            *hits.entry(index).or_default() += 1;
        }
    }
    hits.into_iter()
        .max_by_key(|&(i, n)| (n, std::cmp::Reverse(i)))
        .map(|(i, _)| i)
        .or(Some(sim.target))
}
