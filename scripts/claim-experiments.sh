#!/usr/bin/env bash
# Every benchmark run behind docs/results.md ("The claim, measured"), in order. Report seeds are
# 0-29 (the README's main job); calibration seeds 1000-1059 (scenes and grasp physics, oracle
# only); grasp-model training seeds 5000-5079, held-out grasp-model seeds 6000-6029;
# development seeds 7000-7011 (policy variants tried before any report-seed run).
# Usage: bash scripts/claim-experiments.sh [OUT]   (default out/claim; resumable by the same build: records name the commit they were made by)
set -euo pipefail
cd "$(dirname "$0")/.."
OUT=${1:-out/claim}
cargo build --release -p fusebot-cli
F=./target/release/fusebot
J="--jobs 2 --quiet"
# Calibration of the world (scenes, grasp physics) with the oracle alone, seeds 1000-1059
# (table3's cell draws the same scenes as table1's untagged cell).
$F bench table3 --policies oracle --trials 60 --seed 1000 --grasp-scoring raw --analytic --out "$OUT/calibration" $J
# The grasp-success model: attempts of policies not under test on training seeds 5000-5079,
# fitted; the fit reproduces the shipped model byte for byte (the file names its sources, so
# the training run goes to out/grasp-train whatever OUT is).
$F bench table3 --policies random,largest-first,oracle --trials 80 --seed 5000 --grasp-scoring raw --analytic --out out/grasp-train $J
$F grasp-model fit out/grasp-train/logs --out models/grasp-success.json
git diff --exit-code -- models/grasp-success.json
# The main job: FuseBot (target rule, bounded tau, calibrated grasps, occupancy kernel, a look
# from the overview for the target), X-Ray and the oracle on table1.
$F bench table1 --out "$OUT/main" $J
# Ablation on the same scenes: each row adds one change (row F is the main job's fusebot).
$F bench table1 --policies fusebot-paper --grasp-scoring raw --rf-kernel paper --out "$OUT/abl-a-paper" $J
$F bench table1 --policies fusebot-target --grasp-scoring raw --rf-kernel paper --out "$OUT/abl-b-target" $J
$F bench table1 --policies fusebot-one-view --grasp-scoring raw --rf-kernel paper --out "$OUT/abl-c-tau" $J
$F bench table1 --policies fusebot-one-view --rf-kernel paper --out "$OUT/abl-d-calibrated" $J
$F bench table1 --policies fusebot-one-view --out "$OUT/abl-e-kernel" $J
# Variants not in the default: the fit target kernel; the memory of failed grasps (every
# policy that acts on grasp feasibility is affected, so X-Ray runs again too; with today's
# code this is docs/results.md's row H', out/claim3/abl-h2-memory).
$F bench table1 --policies fusebot --target-kernel fit --out "$OUT/abl-g-fit" $J
$F bench table1 --policies fusebot,xray --config scripts/configs/avoid-repeated-grasps.toml --out "$OUT/abl-h-memory" $J
# The other suites with the defaults, and fig6b/fig6c with the paper's RF kernel too.
for s in table3 fig6a fig6b fig6c; do
  $F bench $s --out "$OUT/$s" $J
done
for s in fig6b fig6c; do
  $F bench $s --policies fusebot --rf-kernel paper --out "$OUT/$s-paper-kernel" $J
done
$F bench table1 --burial deep --out "$OUT/deep" $J
# The grasp model held out: policies not under test on seeds 6000-6029, GG-CNN maps.
$F bench table3 --policies random,largest-first,oracle --grasp-scoring raw --trials 30 --seed 6000 --out "$OUT/grasp-heldout" $J
$F grasp-model eval models/grasp-success.json "$OUT/grasp-heldout/logs" --out "$OUT/grasp-heldout/eval"
$F grasp-model eval models/grasp-success.json "$OUT/main/logs" --out "$OUT/main/grasp-eval"
$F grasp-model eval models/grasp-success.json "$OUT/abl-a-paper/logs" "$OUT/abl-b-target/logs" \
    "$OUT/abl-c-tau/logs" --out "$OUT/grasp-eval-ggcnn"
# Development seeds 7000-7011: the policy variants of 2026-12-17 before their report-seed runs
# (docs/results.md made its development table with intermediate code of that day; these
# commands give today's code's numbers).
$F bench table1 --trials 12 --seed 7000 --policies fusebot-one-view,fusebot,xray --out "$OUT/dev" $J
$F bench table1 --trials 12 --seed 7000 --policies fusebot-one-view,fusebot --target-kernel fit --out "$OUT/dev-fit" $J
