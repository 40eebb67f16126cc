#!/usr/bin/env python3
"""Paired difference in actions per scene between two policies of one bench results.jsonl cell,
on the scenes both solved: the mean with a percentile-bootstrap 95 % interval (10 000
resamples, seeded, so the same input gives the same numbers) and the ratio of their medians
over those pairs. For pairs the run itself did not put in its summary.md.
Usage: python3 scripts/paired_difference.py DIR CELL POLICY_A POLICY_B"""
import json
import random
import statistics
import sys


def main():
    path, cell, a, b = sys.argv[1:5]
    runs = {}
    for line in open(f"{path}/results.jsonl"):
        r = json.loads(line)
        if r["cell"] == cell:
            runs[(r["scene_seed"], r["policy"])] = r
    seeds = sorted({s for s, _ in runs})
    pairs = [
        (runs[(s, a)]["actions"], runs[(s, b)]["actions"])
        for s in seeds
        if (s, a) in runs and (s, b) in runs and runs[(s, a)]["success"] and runs[(s, b)]["success"]
    ]
    if not pairs:
        sys.exit(f"{path}: no scene of cell {cell!r} solved by both {a!r} and {b!r}")
    diff = [x - y for x, y in pairs]
    rng = random.Random(0)
    boots = sorted(statistics.mean(rng.choice(diff) for _ in diff) for _ in range(10000))
    ratio = statistics.median([x for x, _ in pairs]) / statistics.median([y for _, y in pairs])
    print(
        f"{cell}: {a} − {b}: {len(pairs)} pairs, mean {statistics.mean(diff):+.2f} "
        f"[{boots[249]:+.2f}, {boots[9750]:+.2f}], median ratio {ratio:.2f}"
    )


if __name__ == "__main__":
    main()
