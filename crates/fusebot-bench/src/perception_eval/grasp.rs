//! The best grasp of a frame's grasp maps inside the predicted masks, executed by the
//! simulator on a rebuilt copy of the scene, and the tally of what such grasps did.

use super::error::PerceptionEvalError;
use super::segmentation::ratio;
use fusebot_core::Observation;
use fusebot_core::gripper::GripperSpec;
use fusebot_core::vision::{GraspMaps, InstanceMasks};
use fusebot_sim::{Lifted, ScenarioSpec, Simulator};
use serde_json::{Value, json};
use std::collections::BTreeMap;

/// What one model's best grasp of a scene did.
#[derive(Debug, Clone, PartialEq)]
pub struct GraspResult {
    /// `"distractor"` or `"target"` when something came up; otherwise why nothing did: the
    /// simulator's [`fusebot_sim::GraspFailure::name`], `"nothing"`, or before any grasp
    /// `"no_mask"` (no map pixel inside a mask), `"invalid_opening"` or `"no_depth"`.
    pub outcome: String,
    /// Whether the grasp lifted something (a distractor or the target).
    pub success: bool,
    /// The grasp map's quality at the chosen pixel (GG-CNN's is not bounded by 1).
    pub quality: Option<f64>,
    /// The chosen pixel `(u, v)`.
    pub pixel: Option<(usize, usize)>,
    /// The jaws' opening, metres (the map's width converted at the pixel's depth, capped at
    /// the gripper's opening).
    pub opening_m: Option<f64>,
}

impl GraspResult {
    fn failed(why: &str) -> Self {
        Self {
            outcome: why.to_owned(),
            success: false,
            quality: None,
            pixel: None,
            opening_m: None,
        }
    }

    /// Its `per_scene[].grasp_*` object of `results.json`.
    pub fn to_json(&self) -> Value {
        json!({
            "outcome": self.outcome,
            "success": self.success,
            "quality": self.quality,
            "pixel_uv": self.pixel.map(|(u, v)| [u, v]),
            "opening_m": self.opening_m,
        })
    }
}

/// The best grasp of `maps` inside the predicted `masks` of `obs`, executed with `gripper` on
/// a fresh simulator of `spec`, which must reproduce the evaluated scene (checked on `gt`, the
/// instance image from `obs.pose`). `model` names the grasp model in errors (`"GG-CNN"`,
/// `"analytic grasp"`).
pub fn best_grasp_outcome(
    model: &'static str,
    spec: &ScenarioSpec,
    obs: &Observation,
    gt: &[u16],
    masks: &InstanceMasks,
    maps: &GraspMaps,
    gripper: &GripperSpec,
) -> Result<GraspResult, PerceptionEvalError> {
    let labels = masks.labels();
    let Some(best) = maps.best_where(|i| labels[i] != 0) else {
        return Ok(GraspResult::failed("no_mask"));
    };
    let z = obs.depth.at(best.u, best.v) as f64;
    let opening = best.opening_m(z, obs.intrinsics.fx, gripper);
    let mut r = GraspResult {
        outcome: String::new(),
        success: false,
        quality: Some(best.quality as f64),
        pixel: Some((best.u, best.v)),
        opening_m: opening.is_finite().then_some(opening),
    };
    if opening.is_nan() || opening <= 0.0 {
        r.outcome = "invalid_opening".into();
        return Ok(r);
    }
    let Some(grasp) = best.lift(obs, opening, gripper.grasp_depth_m) else {
        r.outcome = "no_depth".into();
        return Ok(r);
    };
    let seed = spec.seed;
    let scene_error = |what: &'static str| {
        move |source| PerceptionEvalError::GraspScene {
            model,
            seed,
            what,
            source: Box::new(source),
        }
    };
    let mut fresh = Simulator::new(spec)
        .map_err(scene_error("rebuilding the scene"))?
        .with_gripper(gripper.clone())
        .map_err(scene_error("the configuration's [gripper]"))?;
    if fresh.instances(&obs.pose) != gt {
        return Err(PerceptionEvalError::RebuiltSceneDiffers { model, seed });
    }
    let outcome = fresh
        .execute(&grasp)
        .map_err(scene_error("executing the grasp"))?;
    r.success = matches!(outcome.lifted, Lifted::Distractor | Lifted::Target);
    r.outcome = match (outcome.lifted, &outcome.failure) {
        (Lifted::Target, _) => "target".into(),
        (Lifted::Distractor, _) => "distractor".into(),
        (Lifted::Nothing, Some(f)) => f.name().into(),
        (Lifted::Nothing, None) => "nothing".into(),
    };
    Ok(r)
}

/// Success tally of one grasp model over the scenes.
#[derive(Debug, Default, Clone, PartialEq)]
pub struct GraspTally {
    /// Scenes whose best grasp was measured.
    pub attempts: usize,
    /// Those that lifted something.
    pub successes: usize,
    /// How many of them had each [`GraspResult::outcome`].
    pub outcomes: BTreeMap<String, usize>,
}

impl GraspTally {
    /// Counts one scene's grasp.
    pub fn add(&mut self, r: &GraspResult) {
        self.attempts += 1;
        self.successes += r.success as usize;
        *self.outcomes.entry(r.outcome.clone()).or_default() += 1;
    }

    /// Successes per attempt, 0 without attempts.
    pub fn rate(&self) -> f64 {
        ratio(self.successes, self.attempts)
    }

    /// Its `grasp.<model>` object of `results.json`.
    pub fn to_json(&self, model: &str) -> Value {
        json!({
            "model": model,
            "scenes": self.attempts,
            "successes": self.successes,
            "success_rate": self.rate(),
            "outcomes": self.outcomes,
        })
    }
}
