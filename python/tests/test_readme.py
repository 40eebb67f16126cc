"""The README's Python example, run as written on the library's example ROS 2 bag: only the
topics (the example bag has the RealSense driver's default ones), the `fusebot` executable and,
without GG-CNN weights, `analytic=True` are substituted."""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys

import fusebot
from conftest import REPO

TEMPLATE = """[workspace]
min = [-0.3, -0.3, 0.0]
max = [0.4, 0.3, 0.3]
resolution = 0.02
[target]
dims_m = [0.1, 0.06, 0.05]
"""


def readme_examples() -> list:
    """The ```python blocks of the README's Python section, in order."""
    text = (REPO / "README.md").read_text()
    section = text[text.index("## Python\n") :]
    section = section[: section.index("\n## ", 1)]
    return re.findall(r"```python\n(.*?)```", section, re.S)


def readme_example() -> str:
    return readme_examples()[0]


def test_the_readme_example_goes_from_a_bag_to_a_plan(cli, tmp_path):
    code = readme_example()
    assert "import-bag" in code and "fusebot.plan(scan)" in code
    code = code.replace('"fusebot", "import-bag"', f'{cli.exe!r}, "import-bag"')
    code = code.replace("/camera/camera/aligned_depth_to_color/image_raw", "/camera/camera/depth/image_rect_raw")
    code = code.replace("/camera/camera/aligned_depth_to_color/camera_info", "/camera/camera/depth/camera_info")
    analytic = [] if os.environ.get("FUSEBOT_MODELS") else ["--analytic"]
    if analytic:
        code = code.replace("fusebot.plan(scan)", "fusebot.plan(scan, analytic=True)")
    (tmp_path / "run").mkdir()
    fusebot.example_bag(tmp_path / "run" / "run_0.mcap")
    (tmp_path / "template.toml").write_text(TEMPLATE)
    (tmp_path / "example.py").write_text(code)
    p = subprocess.run(
        [sys.executable, "example.py"], cwd=tmp_path, capture_output=True, text=True, check=False
    )
    assert p.returncode == 0, p.stderr
    # What it printed is the command's decision on the scan it imported.
    cli("plan", tmp_path / "SCAN", *analytic, "--out", tmp_path / "decision.json")
    d = json.loads((tmp_path / "decision.json").read_text())
    if d["action"] == "grasp":
        g = d["chosen"]["grasp"]
        want = f"grasp at {g['position']} m, yaw {g['yaw_rad']} rad, opening {g['opening_m']} m"
    else:
        want = f"no grasp: {d['reason']}"
    assert p.stdout.splitlines()[-1] == want, p.stdout


def test_the_readme_frames_and_policy_examples_run_on_a_simulated_scan(tmp_path, monkeypatch):
    """The README's other two Python blocks, as written: frames of one's own (here a simulated
    scan's depth, K and pose, the only names the block leaves to the reader) and a policy
    written in Python, run by the simulator."""
    frames, policy = readme_examples()[1:3]
    monkeypatch.chdir(tmp_path)
    from fusebot import sim

    simulated = sim.Scenario("default", seed=1).render(tmp_path / "given")
    names = {
        "fusebot": fusebot,
        "np": __import__("numpy"),
        "depth": simulated.depth(0),
        "K": simulated.K,
        "T_world_camera": simulated.pose(0),
    }
    exec(compile(frames, "README.md (frames)", "exec"), names)
    assert names["vis"].frames == 1 and (tmp_path / "vis.npy").is_file()
    assert names["labels"].dtype.name == "uint16"
    assert set(names["maps"]) >= {"quality", "angle", "width"}
    out = __import__("io").StringIO()
    monkeypatch.setattr(sys, "stdout", out)
    exec(compile(policy, "README.md (policy)", "exec"), {"fusebot": fusebot})
    monkeypatch.undo()
    assert out.getvalue().split()[0] in ("True", "False"), out.getvalue()
    assert (tmp_path / "SIMSCAN" / "scan.toml").is_file()
