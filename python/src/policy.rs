//! A policy written in Python, behind the library's [`Policy`] trait: the search loop calls
//! its `choose(observation)` at every decision with what a robot sees (the frame, its masks
//! and grasps, the target detection, the belief: visibility map, occupancy distribution,
//! localized tags, catalog and target), never the simulator's ground truth.

use crate::arrays::{k_matrix, pose_matrix, to_numpy};
use crate::grid::{grid_to_numpy, spec_dict};
use crate::rf::{Tag, catalog_dict, target_dict};
use fusebot_core::policy::{
    Decision, Policy, PolicyError, Step, grasp_mask, mask_scores, ratings, target_mask,
};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use std::sync::{Arc, Mutex};

/// The first Python exception a policy raised, kept to be re-raised when the episode ends.
pub type RaisedSlot = Arc<Mutex<Option<PyErr>>>;

/// A Python object with a `choose(observation)` method, as a [`Policy`].
pub struct PythonPolicy {
    object: Py<PyAny>,
    name: &'static str,
    uses_scan: bool,
    /// γ of the eq. 1 scores shown to the policy (`policy.gamma`).
    gamma: f64,
    raised: RaisedSlot,
}

impl PythonPolicy {
    /// Wraps `object` (a `fusebot.Policy`); its `name` attribute (default: the class name)
    /// names it in logs and results, and `uses_scan` (default True) whether the scan's time is
    /// charged to it. The name is kept for the program's lifetime (logs take `&'static str`).
    pub fn new(object: &Bound<'_, PyAny>, gamma: f64, raised: RaisedSlot) -> PyResult<Self> {
        let name: String = match object.getattr("name") {
            Ok(n) if !n.is_none() => n.extract()?,
            _ => object.get_type().name()?.extract()?,
        };
        let uses_scan = match object.getattr("uses_scan") {
            Ok(u) => u.is_truthy()?,
            Err(_) => true,
        };
        if !object.hasattr("choose")? {
            return Err(crate::errors::bad(format!(
                "policy {name}: has no choose(observation) method"
            )));
        }
        Ok(Self {
            object: object.clone().unbind(),
            name: Box::leak(name.into_boxed_str()),
            uses_scan,
            gamma,
            raised,
        })
    }

    /// The decision `choose` returns: a mask label to grasp (the mask's planned grasp), None
    /// to stop, or `(label or None, reason)`.
    fn decide_in_python(&self, py: Python<'_>, step: &Step<'_>) -> PyResult<Decision> {
        let observation = observation_dict(py, step, self.gamma)?;
        let answer = self
            .object
            .bind(py)
            .call_method1("choose", (observation,))?;
        let (label, reason): (Option<u16>, Option<String>) =
            if let Ok((l, r)) = answer.extract::<(Option<u16>, String)>() {
                (l, Some(r))
            } else {
                (
                    answer.extract::<Option<u16>>().map_err(|_| {
                        crate::errors::bad(format!(
                            "policy {}: choose() returned {answer}: expected a mask label \
                             (int), None, or (label, reason)",
                            self.name
                        ))
                    })?,
                    None,
                )
            };
        let rated = ratings(step.perception, &[]);
        Ok(match label {
            None => Decision::stop(reason.unwrap_or_else(|| "the policy stopped".into()), rated),
            Some(l) if rated.iter().any(|r| r.label == l) => grasp_mask(
                step,
                l,
                reason.unwrap_or_else(|| format!("{} chose mask {l}", self.name)),
                rated,
            ),
            Some(l) => {
                return Err(crate::errors::bad(format!(
                    "policy {}: choose() returned mask {l}, not a mask of this frame (labels {:?})",
                    self.name,
                    rated.iter().map(|r| r.label).collect::<Vec<_>>()
                )));
            }
        })
    }
}

impl Policy for PythonPolicy {
    fn name(&self) -> &'static str {
        self.name
    }

    fn uses_scan(&self) -> bool {
        self.uses_scan
    }

    fn decide(&mut self, step: &Step<'_>) -> Result<Decision, PolicyError> {
        Python::attach(|py| {
            self.decide_in_python(py, step).map_err(|e| {
                let message = e.to_string();
                let mut slot = self.raised.lock().unwrap_or_else(|p| p.into_inner());
                slot.get_or_insert(e);
                PolicyError::Failed(message)
            })
        })
    }
}

/// What the robot sees at one decision, as the dict `Policy.choose` receives (see
/// python/fusebot/policy.py for the keys).
fn observation_dict<'py>(
    py: Python<'py>,
    step: &Step<'_>,
    gamma: f64,
) -> PyResult<Bound<'py, PyDict>> {
    let obs = step.observation;
    let p = step.perception;
    let b = step.belief;
    let d = PyDict::new(py);
    let (w, h) = (obs.depth.width(), obs.depth.height());
    d.set_item(
        "depth",
        to_numpy(py, &[h, w], obs.depth.as_slice().to_vec()),
    )?;
    d.set_item(
        "color",
        obs.color
            .as_ref()
            .map(|c| to_numpy(py, &[h, w, 3], c.as_bytes().to_vec())),
    )?;
    d.set_item("K", k_matrix(&obs.intrinsics).map(|r| r.to_vec()).to_vec())?;
    d.set_item(
        "T_world_camera",
        pose_matrix(&obs.pose).map(|r| r.to_vec()).to_vec(),
    )?;
    d.set_item("labels", to_numpy(py, &[h, w], p.masks.labels().to_vec()))?;
    let dist = b.distribution().ok().map(|(dist, _)| dist);
    let scores = match dist {
        Some(dist) => mask_scores(&p.masks, &p.points, dist, gamma).ok(),
        None => None,
    };
    let masks = PyList::empty(py);
    for r in ratings(p, &[]) {
        let m = PyDict::new(py);
        m.set_item("label", r.label)?;
        m.set_item("pixels", r.pixels)?;
        m.set_item("grasp_quality", p.grasp_quality(r.label))?;
        m.set_item("feasible", p.is_feasible(r.label))?;
        m.set_item("target_pixels", r.target_pixels)?;
        m.set_item("blockers", p.blockers_of(r.label).to_vec())?;
        m.set_item(
            "centroid_world_xy",
            p.centroid_of(r.label).map(|c| c.to_vec()),
        )?;
        let eq1 = scores
            .as_ref()
            .and_then(|s| s.iter().find(|s| s.label == r.label))
            .map(|s| s.score);
        m.set_item("score_eq1", eq1)?;
        masks.append(m)?;
    }
    d.set_item("masks", masks)?;
    d.set_item("target_in_sight", p.detection.in_sight)?;
    d.set_item("target_mask", target_mask(p))?;
    d.set_item("grid", spec_dict(py, b.workspace())?)?;
    d.set_item("visibility", grid_to_numpy(py, b.map().classes()))?;
    d.set_item(
        "distribution",
        dist.map(|dist| grid_to_numpy(py, dist.grid().clone())),
    )?;
    let tags: Vec<Tag> = b.tags().iter().cloned().map(Tag::from_estimate).collect();
    d.set_item("tags", tags)?;
    d.set_item("catalog", catalog_dict(py, b.catalog())?)?;
    d.set_item("target", target_dict(py, b.target())?)?;
    d.set_item("frames", b.frames())?;
    Ok(d)
}
