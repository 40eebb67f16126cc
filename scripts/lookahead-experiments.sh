#!/usr/bin/env bash
# The runs behind docs/results.md's "The lookahead planner" (issue 15) that are not in
# scripts/claim-experiments.sh: lookahead on the development seeds 7000-7011, its one parameter
# (the grasp-success floor) on calibration seeds 1000-1029, and one decision's time. Its
# report-seed tables (every suite, lookahead beside FuseBot, X-Ray, naive and the oracle, the
# same scenes for every policy) are made by scripts/claim-experiments.sh since 2026-12-25;
# before that this script made them (out/claim5, commit cb046f0; out/claim6, commit c01bafe).
# Usage: bash scripts/lookahead-experiments.sh [OUT]   (default out/lookahead)
set -euo pipefail
cd "$(dirname "$0")/.."
OUT=${1:-out/lookahead}
cargo build --release -p fusebot-cli
F=./target/release/fusebot
J="--jobs 2 --quiet"
# Development seeds 7000-7011 first.
$F bench table1 --trials 12 --seed 7000 --policies lookahead --out "$OUT/dev" $J
# The floor lookahead assumes of any grasp's success (default 0.05), on calibration seeds.
$F bench table1 --policies lookahead --trials 30 --seed 1000 --out "$OUT/floor-0.05" $J
for v in 0.02 0.2; do
  $F bench table1 --policies lookahead --trials 30 --seed 1000 \
      --config "scripts/configs/lookahead-min-success-$v.toml" --out "$OUT/floor-$v" $J
done
# One decision's time (issue 15: 50 ms on one core at 2.5 cm).
cargo bench -p fusebot-core --bench policy
