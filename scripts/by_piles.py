#!/usr/bin/env python3
"""Mean actions of two policies by the scene's number of piles, on the scenes of one cell that
both solved (the pairs of `summary.md`, split by `piles`).
Usage: python3 scripts/by_piles.py DIR CELL POLICY_A POLICY_B"""
import statistics
import sys

from paired_difference import runs_of


def main():
    if len(sys.argv) != 5:
        sys.exit(__doc__)
    base, cell, a, b = sys.argv[1:5]
    _, runs_a = runs_of(f"{base}:{a}", cell)
    _, runs_b = runs_of(f"{base}:{b}", cell)
    by = {}
    for seed, ra in runs_a.items():
        rb = runs_b.get(seed)
        if ra["success"] and rb and rb["success"]:
            by.setdefault(ra["piles"], []).append({a: ra, b: rb})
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
