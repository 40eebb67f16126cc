"""Errors are `fusebot.FusebotError` (a ValueError) with the CLI's message."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest

import fusebot


def test_a_missing_scan_has_the_cli_message(cli, tmp_path):
    missing = tmp_path / "nope"
    want = cli.error("map", missing, "--out", tmp_path / "v.npy")
    with pytest.raises(fusebot.FusebotError) as e:
        fusebot.load_scan(missing)
    assert str(e.value) == want
    assert isinstance(e.value, ValueError)


def test_a_nan_in_a_pose_names_file_field_and_value(cli, scan_dir, tmp_path):
    bad = tmp_path / "SCAN"
    shutil.copytree(scan_dir, bad)
    pose = bad / "frames" / "000.pose.json"
    doc = json.loads(pose.read_text())
    key = "translation" if "translation" in doc else "matrix"
    text = pose.read_text().replace(str(doc[key][0]), "NaN", 1)
    pose.write_text(text)
    want = cli.error("plan", bad, "--analytic", "--out", tmp_path / "d.json")
    with pytest.raises(fusebot.FusebotError) as e:
        fusebot.plan(bad, analytic=True)
    assert str(e.value) == want
    assert "000.pose.json" in want
    with pytest.raises(fusebot.FusebotError) as e:
        fusebot.load_scan(bad).map()
    assert str(e.value) == cli.error("map", bad, "--out", tmp_path / "v.npy")


def test_bad_arrays_are_refused():
    vis = fusebot.VisibilityMap([-0.1, -0.1, 0.0], [0.1, 0.1, 0.1], 0.02)
    depth = np.ones((4, 5), np.float32)
    k = np.array([[5.0, 0, 2], [0, 5.0, 1.5], [0, 0, 1]])
    t = np.eye(4)
    t[2, 3] = 1.0
    vis.integrate(depth, k, t)
    t_bad = t.copy()
    t_bad[0, 0] = np.nan
    with pytest.raises(fusebot.FusebotError, match="T_world_camera.*matrix"):
        vis.integrate(depth, k, t_bad)
    with pytest.raises(fusebot.FusebotError, match="K"):
        vis.integrate(depth, np.eye(3) * 0, t)
    with pytest.raises(fusebot.FusebotError):
        fusebot.VisibilityMap([0, 0, 0], [0, 0, 0], 0.01)


def test_bad_reads_name_the_column(tmp_path):
    reads = {
        "epc": ["A", "A"],
        "antenna_x": [0.0, 0.1],
        "antenna_y": [0.0, 0.0],
        "antenna_z": [0.6, 0.6],
        "range_m": [0.5, float("inf")],
    }
    with pytest.raises(fusebot.FusebotError, match="range_m"):
        fusebot.localize(reads, ([-0.4, -0.4, 0.0], [0.4, 0.4, 0.3], 0.025))
    with pytest.raises(fusebot.FusebotError, match="antenna_z"):
        fusebot.localize({k: v for k, v in reads.items() if k != "antenna_z"}, ([-0.4, -0.4, 0.0], [0.4, 0.4, 0.3], 0.025))


def test_without_weights_ggcnn_looks_in_the_per_user_models_directory(monkeypatch, tmp_path):
    """After `fusebot models fetch ggcnn-cornell` (which fills the per-user models directory)
    the package finds the weights with nothing named; before it, the error says what to run."""
    monkeypatch.delenv("FUSEBOT_MODELS", raising=False)
    monkeypatch.setenv("XDG_DATA_HOME", str(tmp_path / "data"))
    user = tmp_path / "data" / "fusebot" / "models"
    depth = np.full((24, 32), 0.5, dtype=np.float32)
    K = np.array([[30.0, 0, 16], [0, 30.0, 12], [0, 0, 1]])
    T = np.eye(4)
    with pytest.raises(fusebot.FusebotError) as e:
        fusebot.grasp_maps(depth, K, T, model="ggcnn")
    assert "fusebot models fetch ggcnn-cornell" in str(e.value), e.value
    assert str(user) in str(e.value), e.value
    # A file where fetch puts the weights is the one read (this one is not safetensors).
    user.mkdir(parents=True)
    (user / "ggcnn_cornell.safetensors").write_bytes(b"not weights")
    with pytest.raises(fusebot.FusebotError) as e:
        fusebot.grasp_maps(depth, K, T, model="ggcnn")
    assert str(user / "ggcnn_cornell.safetensors") in str(e.value), e.value
