//! Scenes shared by the trials of a plan: every policy of a cell runs on the same scene of a
//! seed, so the scene (drawn until it hides the target, [`Simulator::new`]) is built once and
//! each trial gets a copy. A copy runs the same episode as a fresh build would (the world and
//! its random streams are copied at the same moment), so records do not change; only the
//! trials' `compute_s` does (the build is charged to the trial that made it).

use crate::{ScenarioSpec, Simulator};
use std::collections::HashMap;
use std::sync::{Arc, Mutex, OnceLock};

/// A built scene and how many planned trials still want it.
#[derive(Debug)]
struct Entry {
    /// `None` when building failed: each trial then builds afresh and records its own error.
    scene: Arc<OnceLock<Option<Simulator>>>,
    users: usize,
}

/// The scenes of a plan, each kept until its last trial has taken it.
#[derive(Debug, Default)]
pub struct SceneCache {
    entries: Mutex<HashMap<String, Entry>>,
}

/// The identity of a scene: the whole scenario, serialized.
fn key(spec: &ScenarioSpec) -> String {
    serde_json::to_string(spec).expect("a scenario serializes")
}

impl SceneCache {
    /// A cache for the trials of `specs` (one scenario per planned trial): a scene is kept
    /// only while more than one trial wants it.
    pub fn new<'a>(specs: impl IntoIterator<Item = &'a ScenarioSpec>) -> Self {
        let mut entries: HashMap<String, Entry> = HashMap::new();
        for spec in specs {
            entries
                .entry(key(spec))
                .or_insert_with(|| Entry {
                    scene: Arc::default(),
                    users: 0,
                })
                .users += 1;
        }
        entries.retain(|_, e| e.users > 1);
        Self {
            entries: Mutex::new(entries),
        }
    }

    /// A copy of the scene of `spec`, built by the first trial that asks (the others wait for
    /// it); `None` when the plan did not share this scene or building it failed (the caller
    /// builds it and meets the error itself).
    pub fn take(&self, spec: &ScenarioSpec) -> Option<Simulator> {
        let k = key(spec);
        let cell = {
            let mut entries = self.entries.lock().unwrap_or_else(|e| e.into_inner());
            let entry = entries.get_mut(&k)?;
            entry.users -= 1;
            let cell = Arc::clone(&entry.scene);
            if entry.users == 0 {
                entries.remove(&k);
            }
            cell
        };
        cell.get_or_init(|| Simulator::new(spec).ok()).clone()
    }

    /// How many scenes are waiting for a trial.
    pub fn len(&self) -> usize {
        self.entries.lock().unwrap_or_else(|e| e.into_inner()).len()
    }

    /// Whether no scene is waiting.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spec(seed: u64) -> ScenarioSpec {
        ScenarioSpec {
            seed,
            fully_occluded: false,
            ..Default::default()
        }
    }

    #[test]
    fn a_scene_is_kept_until_its_last_trial_takes_it() {
        let (a, b) = (spec(1), spec(2));
        // Three trials on scene a, one on scene b (not shared, so not kept).
        let cache = SceneCache::new([&a, &b, &a, &a]);
        assert_eq!(cache.len(), 1);
        assert!(cache.take(&b).is_none());
        let first = cache.take(&a).expect("built");
        let fresh = Simulator::new(&a).unwrap();
        assert_eq!(first.truth(), fresh.truth());
        assert!(cache.take(&a).is_some());
        assert_eq!(cache.len(), 1);
        assert!(cache.take(&a).is_some());
        assert!(cache.is_empty());
        assert!(cache.take(&a).is_none(), "no trial left: the caller builds");
    }
}
