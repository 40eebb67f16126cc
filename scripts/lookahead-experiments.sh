#!/usr/bin/env bash
# Every benchmark run behind docs/results.md's "The lookahead planner" (issue 15), in order:
# lookahead beside fusebot, X-Ray, naive and the oracle on report seeds 0-29 of every suite,
# the same scenes for every policy; then its one parameter (the grasp-success floor) on
# calibration seeds 1000-1029. docs/results.md's runs: out/claim5 (lookahead v1, commit
# cb046f0: every suite with every policy) and out/claim6 (v2, commit c01bafe: the
# development seeds, then lookahead alone on each suite, and the floor); with today's code
# this script makes both at once.
# Usage: bash scripts/lookahead-experiments.sh [OUT]   (default out/lookahead)
set -euo pipefail
cd "$(dirname "$0")/.."
OUT=${1:-out/lookahead}
cargo build --release -p fusebot-cli
F=./target/release/fusebot
J="--jobs 2 --quiet"
# Development seeds 7000-7011 first.
$F bench table1 --trials 12 --seed 7000 --policies lookahead --out "$OUT/dev" $J
$F bench table1 --policies fusebot,lookahead,xray,oracle --out "$OUT/main" $J
$F bench table1 --burial deep --policies fusebot,lookahead,xray --out "$OUT/deep" $J
$F bench fig6a --policies fusebot,lookahead,xray --out "$OUT/fig6a" $J
$F bench table3 --policies fusebot,lookahead,naive --out "$OUT/table3" $J
$F bench fig6b --policies fusebot,lookahead,xray --out "$OUT/fig6b" $J
$F bench fig6c --policies fusebot,lookahead,xray --out "$OUT/fig6c" $J
# The floor lookahead assumes of any grasp's success (default 0.05), on calibration seeds.
$F bench table1 --policies lookahead --seed 1000 --out "$OUT/floor-0.05" $J
for v in 0.02 0.2; do
  $F bench table1 --policies lookahead --seed 1000 \
      --config "scripts/configs/lookahead-min-success-$v.toml" --out "$OUT/floor-$v" $J
done
# One decision's time (issue 15: 50 ms on one core at 2.5 cm).
cargo bench -p fusebot-core --bench policy
