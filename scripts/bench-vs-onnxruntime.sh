#!/usr/bin/env bash
# Measures one search step and one benchmark episode of fusebot against onnxruntime running
# GG-CNN alone, one thread on each side, in the same run (issue 17's goals). Run by hand, not by
# CI:
#
#   scripts/bench-vs-onnxruntime.sh
#
# Steps: make a Python venv with onnxruntime, numpy and onnx from PyPI (kept in BENCH_VENV);
# time onnxruntime on GG-CNN (../shared/models/ggcnn_cornell.onnx, checked against
# ggcnn_reference.npz) over a 300x300 window and over whole 640x480 and 1280x720 frames
# (scripts/onnxruntime_ggcnn.py); run `cargo bench -p fusebot-sim --bench step` and fusebot's own
# whole-frame GG-CNN pass (`cargo bench -p fusebot-core --bench vision -- ggcnn`) on one thread;
# run BENCH_TRIALS scenes per cell of `fusebot bench table1` with one job on one thread; print the
# ratios against the goals:
#   - the whole fusebot step <= 0.8 x onnxruntime's pass over the same whole frame;
#   - one benchmark episode <= 27 single-thread onnxruntime 300x300 windows.
#
# Environment:
#   BENCH_VENV     the venv (default: target/onnxruntime-venv; made if missing)
#   BENCH_RUNS     onnxruntime timing repetitions per size (default 20)
#   BENCH_TRIALS   scenes per table1 cell for the episode timing (default 3: 18 episodes)
#   BENCH_TMP      working directory (default: a fresh mktemp -d, removed at exit)
#   BENCH_KEEP=1   keep the working directory
#
# Exits non-zero if any step fails; exit 3 when a goal is missed.

set -euo pipefail

ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
VENV=${BENCH_VENV:-$ROOT/target/onnxruntime-venv}
RUNS=${BENCH_RUNS:-20}
TRIALS=${BENCH_TRIALS:-3}
MODEL="$ROOT/../shared/models/ggcnn_cornell.onnx"

die() {
    echo "bench-vs-onnxruntime: $*" >&2
    exit 1
}

[[ "$RUNS" =~ ^[1-9][0-9]*$ ]] || die "BENCH_RUNS must be a positive integer, not '$RUNS'"
[[ "$TRIALS" =~ ^[1-9][0-9]*$ ]] || die "BENCH_TRIALS must be a positive integer, not '$TRIALS'"
[[ -f "$MODEL" ]] || die "no GG-CNN ONNX file at $MODEL (the shared/ folder beside the checkout)"

if [[ -n "${BENCH_TMP:-}" ]]; then
    TMP=$BENCH_TMP
    mkdir -p "$TMP"
else
    TMP=$(mktemp -d -t fusebot-onnxruntime.XXXXXX)
    if [[ "${BENCH_KEEP:-0}" != 1 ]]; then
        trap 'rm -rf "$TMP"' EXIT
    fi
fi

# --- 1. onnxruntime ----------------------------------------------------------------------------
PY="$VENV/bin/python"
if ! [[ -x "$PY" ]] || ! "$PY" -c 'import onnxruntime, numpy, onnx' 2>/dev/null; then
    echo "== installing onnxruntime numpy onnx into $VENV (PyPI)"
    command -v python3 >/dev/null || die "python3 is missing"
    python3 -m venv "$VENV" >"$TMP/venv.log" 2>&1 || { cat "$TMP/venv.log" >&2; die "python3 -m venv $VENV failed"; }
    "$PY" -m pip install --quiet onnxruntime numpy onnx >"$TMP/pip.log" 2>&1 ||
        { cat "$TMP/pip.log" >&2; die "pip install onnxruntime numpy onnx failed"; }
fi

# --- 2. fusebot --------------------------------------------------------------------------------
echo "== building fusebot and its benches (release)"
(cd "$ROOT" && cargo build --release -p fusebot-cli && cargo bench --no-run -p fusebot-sim --bench step &&
    cargo bench --no-run -p fusebot-core --bench vision) >"$TMP/build.log" 2>&1 ||
    { tail -30 "$TMP/build.log" >&2; die "cargo build failed"; }
FUSEBOT="$TMP/fusebot"
cp "$ROOT/target/release/fusebot" "$FUSEBOT"

# --- 3. the measurements, one thread on each side ------------------------------------------------
echo "== onnxruntime: GG-CNN alone, 1 thread, $RUNS runs per size"
"$PY" "$ROOT/scripts/onnxruntime_ggcnn.py" --model "$MODEL" --runs "$RUNS" --threads 1 \
    --sizes 300x300,640x480,1280x720 --json "$TMP/ort.json" | tee "$TMP/ort.txt"

echo "== fusebot: one step (cargo bench -p fusebot-sim --bench step), 1 thread"
(cd "$ROOT" && RAYON_NUM_THREADS=1 cargo bench -q -p fusebot-sim --bench step) 2>&1 | tee "$TMP/step.txt"

echo "== fusebot: GG-CNN over the whole frame (cargo bench -p fusebot-core --bench vision -- ggcnn), 1 thread"
(cd "$ROOT" && RAYON_NUM_THREADS=1 cargo bench -q -p fusebot-core --bench vision -- ggcnn) 2>&1 | tee "$TMP/ggcnn.txt"

echo "== fusebot: table1, $TRIALS scenes per cell, 1 job, 1 thread"
start=$(date +%s.%N)
RAYON_NUM_THREADS=1 "$FUSEBOT" bench table1 --trials "$TRIALS" --jobs 1 --out "$TMP/episodes" >"$TMP/episodes.log" 2>&1 ||
    { tail -20 "$TMP/episodes.log" >&2; die "fusebot bench table1 failed"; }
end=$(date +%s.%N)

# --- 4. the ratios -------------------------------------------------------------------------------
"$PY" - "$TMP" "$start" "$end" <<'EOF'
import json, re, statistics, sys
from pathlib import Path

tmp, start, end = Path(sys.argv[1]), float(sys.argv[2]), float(sys.argv[3])
ort = {(r["width"], r["height"]): r["median_ms"] for r in json.loads((tmp / "ort.json").read_text())["results"]}
UNITS = {"ns": 1e-6, "µs": 1e-3, "us": 1e-3, "ms": 1.0, "s": 1e3}

def medians(text):
    """divan's tree: `├─ name  fastest │ slowest │ median │ ...`, arguments nested under their
    bench (`│  ├─ 640x480 ...`). Keys: (bench, argument) for nested rows, (bench, "") else."""
    out, group = {}, None
    for line in text.splitlines():
        m = re.match(r"^([│ ]*)[├╰]─ (\S+)(.*)$", line)
        if not m:
            continue
        nested, name = len(m.group(1)) > 0, m.group(2)
        cells = [c.strip() for c in m.group(3).split("│")]
        median = cells[2] if len(cells) >= 3 else ""
        if not nested:
            group = name
        if median:
            value, unit = median.split()
            out[(group, name) if nested else (name, "")] = float(value) * UNITS[unit]
    return out

step = medians((tmp / "step.txt").read_text())
ggcnn = medians((tmp / "ggcnn.txt").read_text())
records = [json.loads(l) for l in (tmp / "episodes" / "results.jsonl").read_text().splitlines() if l.strip()]
compute = [r["compute_s"] for r in records]
missed = []
print()
print("| what | fusebot, 1 thread | onnxruntime GG-CNN pass, 1 thread | ratio | goal |")
print("|---|---|---|---|---|")
for size in [(640, 480), (1280, 720)]:
    name = f"{size[0]}x{size[1]}"
    ours = step.get(("whole_step", name))
    if ours is None:
        sys.exit(f"bench-vs-onnxruntime: no whole_step {name} row in the step bench's output")
    ratio = ours / ort[size]
    ok = ratio <= 0.8
    missed += [] if ok else [f"step {name}"]
    print(f"| whole step {name} | {ours:.1f} ms | {ort[size]:.1f} ms | {ratio:.2f} | <= 0.80 {'met' if ok else 'MISSED'} |")
for (bench, name), ms in sorted(ggcnn.items()):
    if bench and "full" in bench and name in ("640x480", "1280x720"):
        w, h = map(int, name.split("x"))
        print(f"| GG-CNN pass alone {name} ({bench}) | {ms:.1f} ms | {ort[(w, h)]:.1f} ms | {ms / ort[(w, h)]:.2f} | (none) |")
window = ort[(300, 300)]
median_episode = statistics.median(compute) * 1e3
wall = (end - start) * 1e3 / len(records)
for what, ms in [("median episode compute_s", median_episode), ("wall time per episode (incl. scene builds)", wall)]:
    windows = ms / window
    ok = windows <= 27
    missed += [] if ok else [what]
    print(f"| {what}, {len(records)} episodes | {ms:.0f} ms | 300x300 window {window:.1f} ms | {windows:.1f} windows | <= 27 windows {'met' if ok else 'MISSED'} |")
if missed:
    print(f"\nmissed: {', '.join(missed)}")
    sys.exit(3)
EOF
