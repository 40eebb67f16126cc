"""Fixtures: the `fusebot` command (`$FUSEBOT_BIN`, else `fusebot` on PATH, else the
workspace's release or debug build) and one simulated scan it rendered, shared by the tests."""

from __future__ import annotations

import os
import shutil
import subprocess
import zlib
from pathlib import Path

import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[2]


def _fusebot_bin() -> str:
    env = os.environ.get("FUSEBOT_BIN")
    if env:
        return env
    target = Path(os.environ.get("CARGO_TARGET_DIR", REPO / "target"))
    for build in ("release", "debug"):
        exe = target / build / "fusebot"
        if exe.is_file():
            return str(exe)
    found = shutil.which("fusebot")
    if found:
        return found
    raise RuntimeError(
        "no fusebot binary: build it (cargo build --release -p fusebot-cli) or set $FUSEBOT_BIN"
    )


class Cli:
    """Runs the `fusebot` command."""

    def __init__(self, exe: str):
        self.exe = exe

    def __call__(self, *args: object, check: bool = True) -> subprocess.CompletedProcess:
        p = subprocess.run(
            [self.exe, *map(str, args)], capture_output=True, text=True, check=False
        )
        if check and p.returncode != 0:
            raise AssertionError(f"fusebot {args} exited {p.returncode}: {p.stderr}")
        return p

    def error(self, *args: object) -> str:
        """The message of a failing command (its `fusebot: error: ` line)."""
        p = self(*args, check=False)
        assert p.returncode == 2, (p.returncode, p.stderr)
        line = [l for l in p.stderr.splitlines() if l.startswith("fusebot: error: ")]
        assert line, p.stderr
        return line[-1][len("fusebot: error: ") :]


@pytest.fixture(scope="session")
def cli() -> Cli:
    return Cli(_fusebot_bin())


@pytest.fixture(scope="session")
def scan_dir(cli: Cli, tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A tagged table1 scene rendered by `fusebot render` (so it has RFID reads and a catalog)."""
    root = tmp_path_factory.mktemp("scan")
    scenario = root / "scenario.toml"
    import fusebot

    scenario.write_text(fusebot.sim.Scenario("table1/tagged", seed=7).toml())
    out = root / "SCAN"
    cli("render", scenario, "--seed", 7, "--out", out)
    return out


def read_png_gray16(path: Path) -> np.ndarray:
    """A 16-bit greyscale PNG (what `fusebot segment` writes) as uint16 (h, w)."""
    data = path.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    pos, idat, width, height = 8, b"", 0, 0
    while pos < len(data):
        n = int.from_bytes(data[pos : pos + 4], "big")
        kind, body = data[pos + 4 : pos + 8], data[pos + 8 : pos + 8 + n]
        if kind == b"IHDR":
            width, height = int.from_bytes(body[0:4], "big"), int.from_bytes(body[4:8], "big")
            assert body[8] == 16 and body[9] == 0 and body[12] == 0, "16-bit grey, no interlace"
        elif kind == b"IDAT":
            idat += body
        pos += 12 + n
    raw = zlib.decompress(idat)
    bpp, stride = 2, 2 * width
    out = bytearray(height * stride)
    prev = bytearray(stride)
    for y in range(height):
        f = raw[y * (stride + 1)]
        line = bytearray(raw[y * (stride + 1) + 1 : (y + 1) * (stride + 1)])
        for i in range(stride):
            a = line[i - bpp] if i >= bpp else 0
            b, c = prev[i], (prev[i - bpp] if i >= bpp else 0)
            if f == 1:
                line[i] = (line[i] + a) & 0xFF
            elif f == 2:
                line[i] = (line[i] + b) & 0xFF
            elif f == 3:
                line[i] = (line[i] + (a + b) // 2) & 0xFF
            elif f == 4:
                p = a + b - c
                pa, pb, pc = abs(p - a), abs(p - b), abs(p - c)
                pred = a if pa <= pb and pa <= pc else (b if pb <= pc else c)
                line[i] = (line[i] + pred) & 0xFF
        out[y * stride : (y + 1) * stride] = line
        prev = line
    return np.frombuffer(bytes(out), dtype=">u2").reshape(height, width).astype(np.uint16)
