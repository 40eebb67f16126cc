"""The Python package against the `fusebot` command on the same scan, byte for byte."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest

import fusebot
from conftest import read_png_gray16


@pytest.fixture(scope="module")
def scan(scan_dir: Path) -> fusebot.Scan:
    return fusebot.load_scan(scan_dir)


def test_saved_map_is_the_cli_map_byte_for_byte(cli, scan, scan_dir, tmp_path):
    cli("map", scan_dir, "--out", tmp_path / "cli.npy")
    vis = scan.map()
    vis.save(tmp_path / "py.npy")
    assert (tmp_path / "py.npy").read_bytes() == (tmp_path / "cli.npy").read_bytes()
    assert (tmp_path / "py.json").read_bytes() == (tmp_path / "cli.json").read_bytes()
    assert vis.frames == len(scan.frames) > 0


def test_numpy_frames_integrate_to_the_cli_map(cli, scan, scan_dir, tmp_path):
    # The same scan with every pose file written as the 4 x 4 matrix `scan.pose(i)` gives:
    # the command then reads the very poses the arrays hold.
    copy = tmp_path / "SCAN"
    shutil.copytree(scan_dir, copy)
    for i in scan.frames:
        pose = {"matrix": scan.pose(i).tolist()}
        (copy / "frames" / f"{i:03}.pose.json").write_text(json.dumps(pose))
    cli("map", copy, "--out", tmp_path / "cli.npy")
    ws = scan.workspace
    vis = fusebot.VisibilityMap(ws["min"], ws["max"], ws["resolution"])
    assert vis.grid["shape"] == ws["shape"]
    for i in scan.frames:
        vis.integrate(scan.depth(i), scan.K, scan.pose(i), max_range=scan.max_range)
    classes = vis.classes()
    assert classes.dtype == np.uint8 and list(classes.shape) == ws["shape"]
    assert classes.tobytes() == np.load(tmp_path / "cli.npy").tobytes()
    assert set(np.unique(classes)) <= {0, 1, 2} and (classes == 2).any()
    # Against the scan's own quaternion poses, the matrix round trip (a few 1e-16 in the
    # rotation) moves at most a handful of voxels on a lattice boundary.
    differ = int((classes != scan.map().classes()).sum())
    assert differ <= classes.size // 1000, differ


def test_fortran_order_and_strided_inputs_give_the_same_map(scan):
    ws = scan.workspace
    i = scan.frames[0]
    a = fusebot.VisibilityMap(ws["min"], ws["max"], ws["resolution"])
    b = fusebot.VisibilityMap(ws["min"], ws["max"], ws["resolution"])
    depth = scan.depth(i)
    a.integrate(depth, scan.K, scan.pose(i))
    wide = np.zeros((depth.shape[0], 2 * depth.shape[1]), np.float32)
    wide[:, ::2] = depth
    b.integrate(np.asfortranarray(wide[:, ::2]), np.asfortranarray(scan.K), scan.pose(i).T.copy().T)
    assert np.array_equal(a.classes(), b.classes())


def test_localize_gives_the_cli_tags(cli, scan, scan_dir, tmp_path):
    cli("localize", scan_dir, "--out", tmp_path / "tags.json")
    doc = json.loads((tmp_path / "tags.json").read_text())
    tags = fusebot.localize(scan.reads(), scan, warn=False)
    assert len(doc["tags"]) > 0
    assert [t.epc for t in tags] == [t["epc"] for t in doc["tags"]]
    for t, want in zip(tags, doc["tags"]):
        assert list(t.position) == want["position"]


def test_localize_takes_a_structured_array(scan):
    cols = scan.reads()
    n = len(cols["epc"])
    reads = np.zeros(
        n,
        dtype=[("epc", "U40"), ("antenna_x", "f8"), ("antenna_y", "f8"), ("antenna_z", "f8"),
               ("range_m", "f8")],
    )
    for k in reads.dtype.names:
        reads[k] = cols[k]
    by_array = fusebot.localize(reads, scan, warn=False)
    by_dict = fusebot.localize(cols, scan, warn=False)
    assert [(t.epc, t.position) for t in by_array] == [(t.epc, t.position) for t in by_dict]


def test_localize_without_a_workspace_searches_below_the_antenna(scan):
    cols = scan.reads()
    lo, hi, res = fusebot.antenna_box(cols)
    assert lo[2] < 0.0 < hi[2] == min(cols["antenna_z"])
    assert lo[0] == min(cols["antenna_x"]) - 0.5 and hi[1] == max(cols["antenna_y"]) + 0.5
    in_scan = {t.epc: t.position for t in fusebot.localize(cols, scan, warn=False)}
    alone = {t.epc: t.position for t in fusebot.localize(cols, warn=False)}
    assert alone.keys() == in_scan.keys() and alone
    for epc, p in alone.items():
        assert max(abs(a - b) for a, b in zip(p, in_scan[epc])) < 0.02, (epc, p, in_scan[epc])
    low = dict(cols, antenna_z=[-0.1] * len(cols["antenna_z"]))
    with pytest.raises(fusebot.FusebotError, match="antenna_z"):
        fusebot.localize(low)


def test_distribution_is_the_cli_distribution_byte_for_byte(cli, scan, scan_dir, tmp_path):
    cli("distribution", scan_dir, "--out", tmp_path / "p.npy")
    want = np.load(tmp_path / "p.npy")
    tags, _ = scan.tags()
    p = fusebot.distribution(scan.map(), tags, scan.catalog(), scan.target_spec)
    assert p.dtype == np.float32 and p.shape == want.shape
    assert p.tobytes() == want.tobytes()
    assert abs(float(p.sum(dtype=np.float64)) - 1.0) < 1e-4


def test_segment_is_the_cli_label_image(cli, scan, scan_dir, tmp_path):
    i = scan.frames[0]
    cli("segment", scan_dir, "--frame", i, "--ignore-masks", "--out", tmp_path / "l.png")
    want = read_png_gray16(tmp_path / "l.png")
    labels = fusebot.segment(scan.depth(i), scan.K, scan.pose(i), scan)
    assert labels.dtype == np.uint16 and labels.max() > 0
    assert np.array_equal(labels, want)
    assert np.array_equal(scan.segment(i, ignore_masks=True), want)


def test_grasp_maps_are_the_cli_maps(cli, scan, scan_dir, tmp_path):
    i = scan.frames[-1]
    cli("grasp-map", scan_dir, "--frame", i, "--analytic", "--out-dir", tmp_path)
    maps = fusebot.grasp_maps(scan.depth(i), scan.K, scan.pose(i), scan.color(i))
    assert maps["model"] == "analytic"
    for name in ("quality", "angle", "width"):
        want = np.load(tmp_path / f"{name}.npy")
        assert maps[name].dtype == np.float32
        assert maps[name].tobytes() == want.tobytes(), name
        assert scan.grasp_maps(i)[name].tobytes() == want.tobytes(), name


def test_plan_is_the_cli_decision(cli, scan, scan_dir, tmp_path):
    cli("plan", scan_dir, "--analytic", "--out", tmp_path / "decision.json")
    want = json.loads((tmp_path / "decision.json").read_text())
    got = fusebot.plan(scan, analytic=True)
    assert got == want
    assert got["action"] in ("grasp", "none") and got["grasp_model"] == "analytic"
    # The same through a path, and with options the CLI takes.
    cli("plan", scan_dir, "--analytic", "--tau", 0.5, "--out", tmp_path / "d2.json")
    assert fusebot.plan(str(scan_dir), analytic=True, tau=0.5) == json.loads(
        (tmp_path / "d2.json").read_text()
    )
