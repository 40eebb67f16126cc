#!/usr/bin/env bash
# Every benchmark run behind docs/results.md ("The claim, measured"), in order. Report seeds are
# 0-29 (the README's main job); calibration seeds 1000-1023 (scenes and grasp physics, oracle
# only); grasp-model training seeds 5000-5079, held-out grasp-model seeds 6000-6029.
# Usage: bash scripts/claim-experiments.sh [OUT]   (default out/claim; resumable)
set -euo pipefail
cd "$(dirname "$0")/.."
OUT=${1:-out/claim}
cargo build --release -p fusebot-cli
F=./target/release/fusebot
J="--jobs 2 --quiet"
# The main job: FuseBot (target rule, bounded tau, calibrated grasps, occupancy kernel), X-Ray
# and the oracle on table1.
$F bench table1 --out "$OUT/main" $J
# Ablation on the same scenes: each row adds one change.
$F bench table1 --policies fusebot-paper --grasp-scoring raw --rf-kernel paper --out "$OUT/abl-a-paper" $J
$F bench table1 --policies fusebot-target --grasp-scoring raw --rf-kernel paper --out "$OUT/abl-b-target" $J
$F bench table1 --policies fusebot --grasp-scoring raw --rf-kernel paper --out "$OUT/abl-c-tau" $J
$F bench table1 --policies fusebot --rf-kernel paper --out "$OUT/abl-d-calibrated" $J
# The other suites with the defaults, and fig6b/fig6c with the paper's kernel too.
for s in table3 fig6a fig6b fig6c; do
  $F bench $s --out "$OUT/$s" $J
done
for s in fig6b fig6c; do
  $F bench $s --policies fusebot --rf-kernel paper --out "$OUT/$s-paper-kernel" $J
done
# Today's deep scenes, for comparison.
$F bench table1 --burial deep --out "$OUT/deep" $J
# The grasp model on held-out seeds, with GG-CNN's raw quality logged beside it.
$F bench table3 --policies random,largest-first,oracle --grasp-scoring raw --trials 30 --seed 6000 --out "$OUT/grasp-heldout" $J
$F grasp-model eval models/grasp-success.json "$OUT/grasp-heldout/logs" --out "$OUT/grasp-heldout/eval"
$F grasp-model eval models/grasp-success.json "$OUT/main/logs" --out "$OUT/main/grasp-eval"
