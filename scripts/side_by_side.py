#!/usr/bin/env python3
"""Two policies' step logs of the same scenes, one line per step: the policy's reason (the
list of tagged masks left out), the chosen mask's grasp quality g and score s, and what the
grasp lifted (or why it failed).
Usage: python3 scripts/side_by_side.py DIR SUITE/CELL POLICY_A POLICY_B SEED [SEED ...]"""
import json
import re
import sys


def steps(base, cell, seed, policy):
    path = f"{base}/logs/{cell}/{seed}_{policy}.jsonl"
    return [d for d in map(json.loads, open(path)) if d.get("type") == "step"]


def line(d):
    reason = re.sub(r"; tagged masks.*", "", d["reason"])
    g = d.get("grasp") or {}
    rated = [m for m in d["masks"] if m.get("label") == g.get("label")]
    s = rated[0].get("score") if rated else None
    q = g.get("quality")
    q = "–" if q is None else f"{q:.2f}"
    s = "–" if s is None else f"{s:.3f}"
    return f"{reason} [g {q}, s {s}] → {d['lifted'] or d['grasp_failure']}"


def main():
    base, cell, a, b, *seeds = sys.argv[1:]
    for seed in seeds:
        print(f"{cell} seed {seed}")
        for policy in (a, b):
            st = steps(base, cell, seed, policy)
            print(f"  {policy} ({len(st)} actions):")
            for d in st:
                print(f"    {d['step']}. {line(d)}")


if __name__ == "__main__":
    main()
