//! Scenes shared by the trials of a plan: every policy of a cell runs on the same scene of a
//! seed, so the scene (drawn until it hides the target, [`Simulator::new`]) is built once and
//! each trial gets a copy. A copy runs the same episode as a fresh build would (the world and
//! its random streams are copied at the same moment), so records do not change; only the
//! trials' `compute_s` does (the build is charged to the trial that made it).
//!
//! No trial ever waits for another: one that finds its scene still being built builds its own.
//! (Waiting could deadlock: a build runs rayon jobs, and a rayon thread waiting for its own jobs
//! may pick up another trial of the same scene.)

use crate::{ScenarioSpec, Simulator};
use std::collections::HashMap;
use std::sync::Mutex;

/// Where a shared scene stands.
#[derive(Debug)]
enum Slot {
    /// No trial has asked yet.
    Empty,
    /// The first trial is building it.
    Building,
    /// Built; `None` when building failed (each trial then builds afresh and records its own
    /// error).
    Ready(Option<Box<Simulator>>),
}

/// A shared scene and how many planned trials still want it.
#[derive(Debug)]
struct Entry {
    slot: Slot,
    users: usize,
}

/// The scenes of a plan, each kept until its last trial has asked for it.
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
                .or_insert(Entry {
                    slot: Slot::Empty,
                    users: 0,
                })
                .users += 1;
        }
        entries.retain(|_, e| e.users > 1);
        Self {
            entries: Mutex::new(entries),
        }
    }

    fn lock(&self) -> std::sync::MutexGuard<'_, HashMap<String, Entry>> {
        self.entries.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// The scene of `spec` for one trial: built by the first trial that asks, copied for the
    /// others. `None` when the plan does not share this scene, when its build failed, or while
    /// another trial is still building it: the caller then builds it itself (and meets any
    /// error itself).
    pub fn take(&self, spec: &ScenarioSpec) -> Option<Simulator> {
        let k = key(spec);
        {
            let mut entries = self.lock();
            let entry = entries.get_mut(&k)?;
            entry.users -= 1;
            match &entry.slot {
                Slot::Building => return None,
                Slot::Ready(scene) if entry.users > 0 => return scene.as_deref().cloned(),
                Slot::Ready(_) => {
                    let Some(Entry {
                        slot: Slot::Ready(scene),
                        ..
                    }) = entries.remove(&k)
                    else {
                        unreachable!("the entry was ready")
                    };
                    return scene.map(|s| *s);
                }
                Slot::Empty => entry.slot = Slot::Building,
            }
        }
        // Built outside the lock; the others get a copy if any still want it.
        let built = Simulator::new(spec).ok();
        let mut entries = self.lock();
        if let Some(entry) = entries.get_mut(&k) {
            if entry.users > 0 {
                entry.slot = Slot::Ready(built.clone().map(Box::new));
            } else {
                entries.remove(&k);
            }
        }
        built
    }

    /// How many scenes are still wanted by a trial.
    pub fn len(&self) -> usize {
        self.lock().len()
    }

    /// Whether no scene is wanted any more.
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

    #[test]
    fn a_trial_never_waits_for_a_scene_being_built() {
        let a = spec(3);
        let cache = SceneCache::new([&a, &a, &a]);
        // As if another trial had started building it.
        cache.lock().get_mut(&key(&a)).unwrap().slot = Slot::Building;
        assert!(cache.take(&a).is_none(), "the caller builds its own");
        assert_eq!(cache.lock()[&key(&a)].users, 2);
    }
}
