#!/usr/bin/env python3
"""Mean actions of two policies by the scene's number of piles, on the scenes of one cell that
both solved (the pairs of `summary.md`, split by `piles`).
Usage: python3 scripts/by_piles.py DIR CELL POLICY_A POLICY_B"""
import json
import statistics
import sys


def main():
    if len(sys.argv) != 5:
        sys.exit(__doc__)
    base, cell, a, b = sys.argv[1:5]
    runs = {}
    for line in open(f"{base}/results.jsonl"):
        r = json.loads(line)
        if r["cell"] == cell and r["policy"] in (a, b):
            runs.setdefault(r["scene_seed"], {})[r["policy"]] = r
    by = {}
    for pair in runs.values():
        if all(p in pair and pair[p]["success"] for p in (a, b)):
            by.setdefault(pair[a]["piles"], []).append(pair)
    if not by:
        sys.exit(f"{base}/results.jsonl: no scene of cell {cell!r} solved by both {a} and {b}")
    print(f"| piles | scenes | {a} (mean actions) | {b} |")
    print("|---:|---:|---:|---:|")
    for piles in sorted(by):
        pairs = by[piles]
        ma = statistics.mean(p[a]["actions"] for p in pairs)
        mb = statistics.mean(p[b]["actions"] for p in pairs)
        print(f"| {piles} | {len(pairs)} | {ma:.2f} | {mb:.2f} |")


if __name__ == "__main__":
    main()
