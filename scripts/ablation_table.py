#!/usr/bin/env python3
"""Markdown tables from bench results.jsonl files: per (cell, policy) success and actions
p10/median/p90 over successful trials (numpy's linear interpolation), one row per input.
Usage: python3 scripts/ablation_table.py LABEL=DIR [LABEL=DIR ...]"""
import json
import sys


def pct(xs, q):
    xs = sorted(xs)
    if not xs:
        return float("nan")
    k = (len(xs) - 1) * q / 100.0
    lo = int(k)
    hi = min(lo + 1, len(xs) - 1)
    return xs[lo] + (xs[hi] - xs[lo]) * (k - lo)


def main():
    print("| run | cell | policy | trials | success (%) | p10 | median | p90 | made with |")
    print("|---|---|---|---:|---:|---:|---:|---:|---|")
    for arg in sys.argv[1:]:
        label, path = arg.split("=", 1)
        rows = {}
        for line in open(f"{path}/results.jsonl"):
            r = json.loads(line)
            rows.setdefault((r["suite"], r["cell"], r["policy"]), []).append(r)
        for (suite, cell, policy), rs in rows.items():
            ok = [r["actions"] for r in rs if r["success"]]
            p = rs[0]
            made = f'{p.get("grasp_model")}, {p.get("rf_kernel")}, target {p.get("target_kernel")}, tau {p.get("tau")}, {p.get("burial")}'
            print(
                f"| {label} | {suite}/{cell} | {policy} | {len(rs)} | {100.0 * len(ok) / len(rs):.1f} "
                f"| {pct(ok, 10):.1f} | {pct(ok, 50):.1f} | {pct(ok, 90):.1f} | {made} |"
            )


if __name__ == "__main__":
    main()
