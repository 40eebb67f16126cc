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


def readme_example() -> str:
    text = (REPO / "README.md").read_text()
    section = text[text.index("## Python\n") :]
    return re.search(r"```python\n(.*?)```", section, re.S).group(1)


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
