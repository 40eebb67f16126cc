#!/usr/bin/env bash
# Every benchmark run behind docs/results.md's current tables (issues 11 and 15), in order.
# Report seeds are 0-29 (0-49 for the README's main job, Table I, and 0-199 for its larger run);
# calibration seeds 1000-1059 (scenes and grasp physics, oracle only); grasp-model training
# seeds 5000-5079, held-out grasp-model seeds 6000-6029; development seeds 7000-7099 (policy
# variants tried before any report-seed run).
# Usage: bash scripts/claim-experiments.sh [OUT]   (default out/claim; resumable by the same
# build: records name the commit they were made by)
set -euo pipefail
cd "$(dirname "$0")/.."
OUT=${1:-out/claim}
cargo build --release -p fusebot-cli
F=./target/release/fusebot
J="--jobs 2 --quiet"
T="--trials 30"
# Calibration of the world (scenes, grasp physics) with the oracle alone, seeds 1000-1059
# (table3's cell draws the same scenes as table1's untagged cell). The oracle does not segment,
# so the segmenter's changes leave this run as it is.
$F bench table3 --policies oracle --trials 60 --seed 1000 --grasp-scoring raw --analytic --out "$OUT/calibration" $J
# The grasp-success model: attempts of policies not under test on training seeds 5000-5079,
# fitted; the fit reproduces the shipped model byte for byte (the file names its sources, so
# the training run goes to out/grasp-train whatever OUT is). After a change to the world (the
# physics, the scenes, or the segmenter, whose masks the features are measured on) the diff
# fails: the model is then refitted by these two commands and committed.
$F bench table3 --policies random,largest-first,oracle --trials 80 --seed 5000 --grasp-scoring raw --analytic --out out/grasp-train $J
$F grasp-model fit out/grasp-train/logs --out models/grasp-success.json
git diff --exit-code -- models/grasp-success.json
# Table I: the README's main job (FuseBot, X-Ray, the oracle; 50 scenes per cell) with the
# lookahead planner beside them on the same scenes.
$F bench table1 --policies fusebot,lookahead,xray,oracle --out "$OUT/main" $J
# The same on 200 report scenes per cell (seeds 0-199; the first 50 are the main job's): the
# intervals of 50 scenes do not tell FuseBot and X-Ray apart without the tag.
$F bench table1 --trials 200 --seed 0 --policies fusebot,lookahead,lookahead-shared-uncover,xray,oracle --out "$OUT/main200" $J
# The grasp model held out: policies not under test on seeds 6000-6029, GG-CNN maps; then on
# the main job's attempts.
$F bench table3 --policies random,largest-first,oracle --grasp-scoring raw $T --seed 6000 --out "$OUT/grasp-heldout" $J
$F grasp-model eval models/grasp-success.json "$OUT/grasp-heldout/logs" --out "$OUT/grasp-heldout/eval"
$F grasp-model eval models/grasp-success.json "$OUT/main/logs" --out "$OUT/main/grasp-eval"
# The same held out in the deep scenes (burial = "deep"; the model is fitted on paper burials
# only), and on the attempts of the deep suite's run below.
$F bench table3 --burial deep --policies random,largest-first,oracle --grasp-scoring raw $T --seed 6000 --out "$OUT/grasp-heldout-deep" $J
$F grasp-model eval models/grasp-success.json "$OUT/grasp-heldout-deep/logs" --out "$OUT/grasp-heldout-deep/eval"
# Ablation on the same scenes: each row adds one change (row F is the main job's fusebot).
$F bench table1 --policies fusebot-paper --grasp-scoring raw --rf-kernel paper $T --out "$OUT/abl-a-paper" $J
$F bench table1 --policies fusebot-target --grasp-scoring raw --rf-kernel paper $T --out "$OUT/abl-b-target" $J
$F bench table1 --policies fusebot-one-view --grasp-scoring raw --rf-kernel paper $T --out "$OUT/abl-c-tau" $J
$F bench table1 --policies fusebot-one-view --rf-kernel paper $T --out "$OUT/abl-d-calibrated" $J
$F bench table1 --policies fusebot-one-view $T --out "$OUT/abl-e-kernel" $J
$F grasp-model eval models/grasp-success.json "$OUT/abl-a-paper/logs" "$OUT/abl-b-target/logs" \
    "$OUT/abl-c-tau/logs" --out "$OUT/grasp-eval-ggcnn"
# The other suites with the defaults, lookahead beside FuseBot, and fig6b/fig6c with the
# paper's RF kernel too.
$F bench table3 --policies fusebot,lookahead,naive $T --out "$OUT/table3" $J
for s in fig6b fig6c; do
  $F bench $s --policies fusebot,lookahead,xray $T --out "$OUT/$s" $J
done
$F bench table1 --burial deep --policies fusebot,lookahead,lookahead-shared-uncover,xray $T --out "$OUT/deep" $J
$F grasp-model eval models/grasp-success.json "$OUT/deep/logs" --out "$OUT/deep/grasp-eval"
$F bench fig6a --policies fusebot,lookahead,xray $T --out "$OUT/fig6a" $J
for s in fig6b fig6c; do
  $F bench $s --policies fusebot --rf-kernel paper $T --out "$OUT/$s-paper-kernel" $J
done
# Variants not in the default (docs/results.md rows G and H'; last run before 2026-12-25): the fit
# target kernel; the memory of failed grasps (every policy that acts on grasp feasibility is
# affected, so X-Ray runs again too).
$F bench table1 --policies fusebot --target-kernel fit $T --out "$OUT/abl-g-fit" $J
$F bench table1 --policies fusebot,xray --config scripts/configs/avoid-repeated-grasps.toml $T --out "$OUT/abl-h-memory" $J
# Development seeds 7000-7011 (docs/results.md's development tables; last run before 2026-12-25).
$F bench table1 --trials 12 --seed 7000 --policies fusebot-one-view,fusebot,lookahead,xray --out "$OUT/dev" $J
$F bench table1 --trials 12 --seed 7000 --policies fusebot-one-view,fusebot --target-kernel fit --out "$OUT/dev-fit" $J
# Development seeds 7000-7099 (docs/results.md, "The target rule after a sighting, at the
# image's border and in merged masks", and "A grasp model that knows the jaws' hard limits"):
# the defaults, lookahead with and without its own uncovering order, and the split of merged
# target masks; and the deep scenes of seeds 7000-7039.
$F bench table1 --trials 100 --seed 7000 --policies fusebot,lookahead,lookahead-shared-uncover,xray --out "$OUT/dev100" $J
$F bench table1 --burial deep --trials 40 --seed 7000 --policies fusebot,lookahead,lookahead-shared-uncover,xray --out "$OUT/dev-deep40" $J
$F bench table1 --trials 100 --seed 7000 --policies fusebot,xray \
    --config scripts/configs/split-merged-target.toml --out "$OUT/dev100-split" $J
