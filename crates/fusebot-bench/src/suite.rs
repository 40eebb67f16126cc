//! The benchmark's suites: which scenes (cells × scene seeds) and which policies, mirroring
//! the paper's Tables I–III and Fig. 6 (DESIGN.md §7).
//!
//! A scene is fixed by its suite, cell and seed: parameters the paper varies within a cell
//! (piles, distractors, tags) are drawn from the seed, so every policy of a cell meets the same
//! scenes. All scenes have the target fully occluded from every scan view (paper §VII-A).
//!
//! | suite | cells | scenes | policies |
//! |---|---|---|---|
//! | `table1` | `untagged`, `tagged` (the target carries a tag) | 1–3 piles, 10–40 distractors, 0–10 tagged items | fusebot, xray, oracle |
//! | `table2` | `untagged` | as table1 | fusebot, xray (time) |
//! | `table3` | `untagged` | as table1 | fusebot, naive |
//! | `fig6a` | `2x20`, `3x25`, `3x42` (piles × distractors) | 0–10 tagged items | fusebot, xray |
//! | `fig6b` | `tags_0`, `tags_1-2`, `tags_3-5`, `tags_6-9` | 3 piles, 24 distractors (25 items) | fusebot, xray |
//! | `fig6c` | `touching`, `same_pile`, `other_piles` (nearest tagged item) | 3 piles, 25 distractors, 3 tagged items | fusebot, xray |

use crate::error::BenchError;
use fusebot_sim::scenario::{NearestTag, ScenarioSpec};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Every suite name, in run order (`all` runs them all).
pub const SUITES: [&str; 6] = ["table1", "table2", "table3", "fig6a", "fig6b", "fig6c"];

/// One condition of a suite.
#[derive(Debug, Clone, PartialEq)]
pub struct Cell {
    /// The suite's name.
    pub suite: &'static str,
    /// The condition's name.
    pub name: &'static str,
    /// The policies that run on its scenes.
    pub policies: Vec<&'static str>,
    kind: CellKind,
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum CellKind {
    /// Table I's mix; the target tagged or not.
    Mixed { target_tagged: bool },
    /// Fixed piles × distractors, 0–10 tags.
    Complexity { piles: usize, distractors: usize },
    /// 3 piles, 24 distractors, tags in `[lo, hi]`.
    Tags { lo: usize, hi: usize },
    /// 3 piles, 25 distractors, 3 tags in the given category.
    Nearest(NearestTag),
}

impl Cell {
    /// The scene of `scene_seed` in this cell.
    pub fn scenario(&self, scene_seed: u64) -> ScenarioSpec {
        // The within-cell draws come from their own stream of the seed, so they do not move
        // when the simulator's own use of the seed changes.
        let mut rng = ChaCha8Rng::seed_from_u64(scene_seed ^ 0xBE7C_0000_0000_0001);
        let mut spec = ScenarioSpec {
            seed: scene_seed,
            fully_occluded: true,
            // Small piles rarely hide the target from all eight views: allow more draws.
            max_attempts: 1000,
            ..ScenarioSpec::default()
        };
        match self.kind {
            CellKind::Mixed { target_tagged } => {
                spec.piles = rng.random_range(1..=3);
                spec.distractors = rng.random_range(10..=40);
                spec.tagged = rng.random_range(0..=10);
                spec.target.tagged = target_tagged;
            }
            CellKind::Complexity { piles, distractors } => {
                spec.piles = piles;
                spec.distractors = distractors;
                spec.tagged = rng.random_range(0..=10);
            }
            CellKind::Tags { lo, hi } => {
                spec.piles = 3;
                spec.distractors = 24;
                spec.tagged = rng.random_range(lo..=hi);
            }
            CellKind::Nearest(n) => {
                spec.piles = 3;
                spec.distractors = 25;
                spec.tagged = 3;
                spec.nearest_tag = n;
            }
        }
        spec
    }
}

fn cell(
    suite: &'static str,
    name: &'static str,
    policies: &[&'static str],
    kind: CellKind,
) -> Cell {
    Cell {
        suite,
        name,
        policies: policies.to_vec(),
        kind,
    }
}

/// The cells of a suite (`all`: of every suite, in [`SUITES`] order).
pub fn suite_cells(name: &str) -> Result<Vec<Cell>, BenchError> {
    const VS_XRAY: &[&str] = &["fusebot", "xray"];
    let untagged = CellKind::Mixed {
        target_tagged: false,
    };
    Ok(match name {
        "table1" => vec![
            cell(
                "table1",
                "untagged",
                &["fusebot", "xray", "oracle"],
                untagged,
            ),
            cell(
                "table1",
                "tagged",
                &["fusebot", "xray", "oracle"],
                CellKind::Mixed {
                    target_tagged: true,
                },
            ),
        ],
        "table2" => vec![cell("table2", "untagged", VS_XRAY, untagged)],
        "table3" => vec![cell("table3", "untagged", &["fusebot", "naive"], untagged)],
        "fig6a" => [("2x20", 2, 20), ("3x25", 3, 25), ("3x42", 3, 42)]
            .into_iter()
            .map(|(n, piles, distractors)| {
                cell(
                    "fig6a",
                    n,
                    VS_XRAY,
                    CellKind::Complexity { piles, distractors },
                )
            })
            .collect(),
        "fig6b" => [
            ("tags_0", 0, 0),
            ("tags_1-2", 1, 2),
            ("tags_3-5", 3, 5),
            ("tags_6-9", 6, 9),
        ]
        .into_iter()
        .map(|(n, lo, hi)| cell("fig6b", n, VS_XRAY, CellKind::Tags { lo, hi }))
        .collect(),
        "fig6c" => [
            ("touching", NearestTag::Touching),
            ("same_pile", NearestTag::SamePile),
            ("other_piles", NearestTag::OtherPiles),
        ]
        .into_iter()
        .map(|(n, k)| cell("fig6c", n, VS_XRAY, CellKind::Nearest(k)))
        .collect(),
        "all" => {
            let mut all = Vec::new();
            for s in SUITES {
                all.extend(suite_cells(s)?);
            }
            all
        }
        other => {
            return Err(BenchError::UnknownSuite {
                name: other.to_owned(),
                known: format!("{}, all", SUITES.join(", ")),
            });
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_suite_has_cells_with_valid_scenes() {
        for s in SUITES {
            let cells = suite_cells(s).unwrap();
            assert!(!cells.is_empty(), "{s}");
            for c in &cells {
                for seed in 0..20 {
                    let spec = c.scenario(seed);
                    spec.validate()
                        .unwrap_or_else(|e| panic!("{s}/{}: {e}", c.name));
                    assert_eq!(spec, c.scenario(seed), "deterministic");
                }
            }
        }
        assert_eq!(suite_cells("all").unwrap().len(), 2 + 1 + 1 + 3 + 4 + 3);
        assert!(suite_cells("table9").is_err());
        let b = &suite_cells("fig6b").unwrap()[2];
        assert!((0..20).all(|s| (3..=5).contains(&b.scenario(s).tagged)));
        let t = &suite_cells("table1").unwrap()[1];
        assert!(t.scenario(4).target.tagged);
    }
}

/// A scenario name that names no scenario (its message names it and says why).
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{0}")]
pub struct ScenarioNameError(pub String);

/// The scenario named by `name`: a scenario TOML file, a benchmark cell `SUITE/CELL` (e.g.
/// `table1/untagged`, at scene `seed`, else 0) or `default`; with `seed` applied.
pub fn resolve_scenario(name: &str, seed: Option<u64>) -> Result<ScenarioSpec, ScenarioNameError> {
    let bad = |m: String| ScenarioNameError(m);
    let path = std::path::Path::new(name);
    let mut spec = if path.is_file() {
        let text = std::fs::read_to_string(path)
            .map_err(|e| bad(format!("cannot read scenario {}: {e}", path.display())))?;
        ScenarioSpec::from_toml_str(&text)
            .map_err(|e| bad(format!("scenario {}: {e}", path.display())))?
    } else if name == "default" {
        ScenarioSpec::default()
    } else if let Some((suite, cell)) = name.split_once('/') {
        let cells = suite_cells(suite).map_err(|e| bad(format!("scenario {name}: {e}")))?;
        let c = cells.iter().find(|c| c.name == cell).ok_or_else(|| {
            let known: Vec<&str> = cells.iter().map(|c| c.name).collect();
            bad(format!(
                "scenario {name}: suite {suite} has no cell `{cell}` (cells: {})",
                known.join(", ")
            ))
        })?;
        c.scenario(seed.unwrap_or(0))
    } else {
        return Err(bad(format!(
            "scenario {name}: no such file, and not `default` or a benchmark cell SUITE/CELL"
        )));
    };
    if let Some(s) = seed {
        spec.seed = s;
    }
    Ok(spec)
}
