#!/usr/bin/env python3
"""Paired difference in actions per scene between two policies in one cell of bench runs, on the
scenes both solved: the mean with a percentile-bootstrap 95 % interval (10 000 resamples,
seeded, so the same input gives the same numbers) and the ratio of their medians over those
pairs. For pairs a run did not put in its summary.md, or policies of two runs of the same
scenes (each given as DIR:POLICY, DIR holding results.jsonl).
Usage: python3 scripts/paired_difference.py CELL DIR_A:POLICY_A DIR_B:POLICY_B"""
import json
import random
import statistics
import sys


def runs_of(spec, cell):
    path, policy = spec.rsplit(":", 1)
    runs = {}
    for line in open(f"{path}/results.jsonl"):
        r = json.loads(line)
        if r["cell"] == cell and r["policy"] == policy:
            runs[r["scene_seed"]] = r
    if not runs:
        sys.exit(f"{path}/results.jsonl: no record of policy {policy!r} in cell {cell!r}")
    return policy, runs


def main():
    cell, spec_a, spec_b = sys.argv[1:4]
    a, runs_a = runs_of(spec_a, cell)
    b, runs_b = runs_of(spec_b, cell)
    pairs = [
        (runs_a[s]["actions"], runs_b[s]["actions"])
        for s in sorted(runs_a)
        if s in runs_b and runs_a[s]["success"] and runs_b[s]["success"]
    ]
    if not pairs:
        sys.exit(f"no scene of cell {cell!r} solved by both {spec_a!r} and {spec_b!r}")
    diff = [x - y for x, y in pairs]
    rng = random.Random(0)
    boots = sorted(statistics.mean(rng.choice(diff) for _ in diff) for _ in range(10000))
    if a == b:
        a, b = spec_a, spec_b
    ratio = statistics.median([x for x, _ in pairs]) / statistics.median([y for _, y in pairs])
    print(
        f"{cell}: {a} − {b}: {len(pairs)} pairs, mean {statistics.mean(diff):+.2f} "
        f"[{boots[249]:+.2f}, {boots[9750]:+.2f}], median ratio {ratio:.2f}"
    )


if __name__ == "__main__":
    main()
