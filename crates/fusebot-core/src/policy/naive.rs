//! The naive extraction policy of the paper's Table III (§VIII-B.3): the single most probable
//! voxel of the RF-Visual distribution, and the best grasp near its projection on the pile.

use super::{
    Action, Belief, Decision, PlannedGrasp, Policy, PolicyError, Step, grasp_mask,
    grasp_target_in_sight, ratings,
};
use crate::geometry::{CameraPose, Intrinsics};

/// Grasps within this horizontal distance of the most probable voxel count, metres (paper: 5 cm).
pub const NAIVE_RADIUS_M: f64 = 0.05;

/// The naive policy: find the voxel with the highest probability, then take the best grasp
/// (highest quality) among mask pixels whose depth point lies within `radius_m` of the voxel's
/// vertical line (its projection on the pile's surface); when none does, the best grasp of the
/// mask nearest to it. The target once in sight. It uses the same map, distribution and camera
/// moves as [`super::FuseBot`]; only the extraction rule differs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Naive {
    /// Search radius around the voxel's projection, metres.
    pub radius_m: f64,
    /// Move the camera over the most likely region first, as FuseBot does.
    pub move_camera: bool,
}

impl Default for Naive {
    fn default() -> Self {
        Self {
            radius_m: NAIVE_RADIUS_M,
            move_camera: true,
        }
    }
}

impl Policy for Naive {
    fn name(&self) -> &'static str {
        "naive"
    }

    /// As FuseBot's: the same camera moves, so the same second look for the target.
    fn looks_from_home_for_target(&self) -> bool {
        true
    }

    fn view(
        &mut self,
        belief: &Belief,
        home: &CameraPose,
        intrinsics: &Intrinsics,
    ) -> Result<CameraPose, PolicyError> {
        super::sighting_or_region_view(
            Some(belief.target_sighting()),
            self.move_camera,
            belief,
            home,
            intrinsics,
        )
    }

    fn decide(&mut self, step: &Step<'_>) -> Result<Decision, PolicyError> {
        let p = step.perception;
        let maps = p.grasps.as_ref().ok_or(PolicyError::NoGraspMaps("naive"))?;
        let rated = ratings(p, &[]);
        if let Some(d) = grasp_target_in_sight(step, &rated, super::TargetRule::Uncover) {
            return Ok(d);
        }
        if rated.is_empty() {
            return Ok(Decision::stop("no masks in this frame", rated));
        }
        let (dist, _) = step.belief.distribution()?;
        let (voxel, _) = dist.argmax();
        let peak = dist.grid().spec().centre(voxel);
        let obs = step.observation;
        let (w, h) = (obs.depth.width(), obs.depth.height());
        let labels = p.masks.labels();
        let mut within: Option<(usize, f32)> = None;
        let mut nearest: Option<(usize, f64)> = None;
        for v in 0..h {
            for u in 0..w {
                let i = v * w + u;
                if labels[i] == 0 {
                    continue;
                }
                let Some(q) = p.points.at(u, v) else {
                    continue;
                };
                let r = (q.x - peak.x).hypot(q.y - peak.y);
                if nearest.is_none_or(|(_, b)| r < b) {
                    nearest = Some((i, r));
                }
                let quality = maps.quality[i];
                if r <= self.radius_m && within.is_none_or(|(_, b)| quality > b) {
                    within = Some((i, quality));
                }
            }
        }
        if let Some((i, _)) = within {
            let g = maps.at(i % w, i / w);
            let label = labels[i];
            let reason = format!(
                "best grasp within {:.0} cm of the most probable voxel",
                self.radius_m * 100.0
            );
            if let Some(planned) = PlannedGrasp::on_frame(obs, &g, Some(label), &p.gripper) {
                return Ok(Decision {
                    action: Action::Grasp(planned),
                    reason,
                    masks: rated,
                });
            }
        }
        Ok(match nearest {
            Some((i, _)) => grasp_mask(
                step,
                labels[i],
                "no grasp near the most probable voxel: the nearest mask",
                rated,
            ),
            None => Decision::stop("no masks in this frame", rated),
        })
    }
}
