"""The simulator from Python: scenarios, rendered scans, searches with built-in and Python
policies, judged by the library's search loop and benchmark record."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

import fusebot
from fusebot import sim

#: Wall-clock fields of the step log: not deterministic, never part of a result.
TIMING_KEYS = {"timings", "compute_s"}


def without_timings(v):
    if isinstance(v, dict):
        return {k: without_timings(x) for k, x in v.items() if k not in TIMING_KEYS}
    if isinstance(v, list):
        return [without_timings(x) for x in v]
    return v


def test_render_writes_the_cli_scan(cli, tmp_path):
    scenario = sim.Scenario("default", seed=4)
    scan = scenario.render(tmp_path / "py")
    cli("render", "--seed", 4, "--out", tmp_path / "cli")
    files = sorted(p.relative_to(tmp_path / "cli") for p in (tmp_path / "cli").rglob("*") if p.is_file())
    assert files == sorted(p.relative_to(tmp_path / "py") for p in (tmp_path / "py").rglob("*") if p.is_file())
    for f in files:
        assert (tmp_path / "py" / f).read_bytes() == (tmp_path / "cli" / f).read_bytes(), f
    assert isinstance(scan, fusebot.Scan) and len(scan.frames) > 0
    with pytest.raises(fusebot.FusebotError, match="not empty"):
        scenario.render(tmp_path / "py")


def test_scenario_names_as_the_cli():
    assert sim.Scenario("table1/untagged", seed=3).seed == 3
    with pytest.raises(fusebot.FusebotError, match="no cell"):
        sim.Scenario("table1/nope")
    with pytest.raises(fusebot.FusebotError):
        sim.Scenario("default", faults="tag_dropout=7")


def test_a_builtin_policy_logs_what_fusebot_run_logs(cli, tmp_path):
    cli("run", "table1/untagged", "--seed", 3, "--policy", "largest-first", "--analytic",
        "--no-pictures", "--out", tmp_path)
    want = [json.loads(l) for l in (tmp_path / "log.jsonl").read_text().splitlines()]
    got = sim.run_episode(sim.Scenario("table1/untagged", seed=3), "largest-first", analytic=True)
    assert without_timings(got["log"]) == without_timings(want)
    assert got["result"] == got["log"][-1] and got["result"]["actions"] >= 1


class Largest(fusebot.Policy):
    """Largest-first, in Python: the target when in sight, else the mask with most pixels."""

    name = "py-largest"

    def __init__(self):
        self.seen = []

    def choose(self, obs):
        self.seen.append(obs)
        if obs["target_mask"] is not None:
            return obs["target_mask"], "target in sight"
        if not obs["masks"]:
            return None
        best = max(obs["masks"], key=lambda m: (m["pixels"], -m["label"]))
        return best["label"]


def test_a_python_policy_runs_the_search_and_sees_only_robot_data():
    policy = Largest()
    out = sim.run_episode(sim.Scenario("table1/untagged", seed=3), policy, analytic=True)
    header, steps, result = out["log"][0], out["log"][1:-1], out["result"]
    assert result["policy"] == "py-largest" and header["policy"] == "py-largest"
    assert len(policy.seen) == len(steps)
    assert result["actions"] >= 1
    obs = policy.seen[0]
    assert set(obs) == {
        "depth", "color", "K", "T_world_camera", "labels", "masks", "target_in_sight",
        "target_mask", "grid", "visibility", "distribution", "tags", "catalog", "target",
        "frames",
    }
    assert obs["depth"].dtype == np.float32 and obs["labels"].dtype == np.uint16
    assert obs["depth"].shape == obs["labels"].shape
    assert obs["distribution"].shape == tuple(obs["grid"]["shape"])
    assert abs(float(obs["distribution"].sum(dtype=np.float64)) - 1.0) < 1e-4
    assert {m["label"] for m in obs["masks"]} <= set(np.unique(obs["labels"]).tolist())


def test_run_trial_is_the_benchmark_record():
    record = sim.run_trial("table1/untagged", 3, Largest(), analytic=True)
    episode = sim.run_episode(sim.Scenario("table1/untagged", seed=3), Largest(), analytic=True)
    for k in ("success", "actions", "time_s", "scan_time_s", "n_tags", "n_localized"):
        assert record[k] == episode["result"][k], k
    assert record["policy"] == "py-largest" and record["suite"] == "table1"
    builtin = sim.run_trial("table1/untagged", 3, "largest-first", analytic=True)
    assert set(record) == set(builtin)
    assert record["config_hash"] == builtin["config_hash"] and record["cell"] == "untagged"


class Boom(fusebot.Policy):
    def choose(self, obs):
        raise KeyError("boom")


class Wrong(fusebot.Policy):
    def choose(self, obs):
        return 60000


def test_a_policy_exception_comes_back():
    with pytest.raises(KeyError, match="boom"):
        sim.run_episode(sim.Scenario("table1/untagged", seed=3), Boom(), analytic=True)
    with pytest.raises(fusebot.FusebotError, match="not a mask of this frame"):
        sim.run_episode(sim.Scenario("table1/untagged", seed=3), Wrong(), analytic=True)
