#!/usr/bin/env bash
# Issue 14 item 6: table1 (30 scenes per cell, report seeds 0-29) for FuseBot, clean
# and under each single fault, on the same scenes. Results in OUT/<fault>/ (default
# out/faults); docs/results.md reports them.
# Usage: bash scripts/fault-experiments.sh [OUT]   (resumable by the same build)
set -euo pipefail
cd "$(dirname "$0")/.."
OUT=${1:-out/faults}
cargo build --release -p fusebot-cli
F=target/release/fusebot
for f in none tag_dropout=0.3 range_outliers=0.2 depth_holes=0.1 extra_slip=0.1 \
         dropped_frames=0.1 moved_tags=0.3; do
  $F bench table1 --policies fusebot --faults "$f" --out "$OUT/$f" --quiet --no-logs
done
