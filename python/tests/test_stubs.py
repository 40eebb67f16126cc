"""The type stubs (fusebot/_fusebot.pyi) say what the native module has: every class,
function, parameter and default (mypy's stubtest)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path


def test_the_stubs_match_the_native_module():
    allow = Path(__file__).with_name("stubtest-allowlist.txt")
    p = subprocess.run(
        [sys.executable, "-m", "mypy.stubtest", "fusebot._fusebot", "--allowlist", str(allow)],
        capture_output=True,
        text=True,
        check=False,
    )
    assert p.returncode == 0, p.stdout + p.stderr
