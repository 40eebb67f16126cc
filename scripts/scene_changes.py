#!/usr/bin/env python3
"""What changed, scene by scene, between two bench runs of the same scenes (two directories
holding results.jsonl, e.g. before and after a change to the world or a policy): for each
suite, cell and policy both ran, how many scenes changed their actions or outcome, the actions
gained (fewer) and lost (more) over the scenes both solved, and the scenes solved by one run
only.
Usage: python3 scripts/scene_changes.py OLD_DIR NEW_DIR"""
import json
import sys
from collections import defaultdict


def results(base):
    out = {}
    for line in open(f"{base}/results.jsonl"):
        r = json.loads(line)
        out[(r["suite"], r["cell"], r["policy"], r["scene_seed"])] = (r["success"], r["actions"])
    return out


def main():
    if len(sys.argv) != 3:
        sys.exit(__doc__)
    old, new = results(sys.argv[1]), results(sys.argv[2])
    rows = defaultdict(lambda: {"scenes": 0, "changed": 0, "gained": [0, 0], "lost": [0, 0],
                                "solved_now": [], "lost_now": []})
    for key in sorted(old.keys() & new.keys(), key=str):
        (s0, a0), (s1, a1) = old[key], new[key]
        row = rows[key[:3]]
        row["scenes"] += 1
        if (s0, a0) == (s1, a1):
            continue
        row["changed"] += 1
        seed = key[3]
        if s0 and s1:
            side = row["gained"] if a1 < a0 else row["lost"]
            side[0] += 1
            side[1] += abs(a1 - a0)
        elif s1:
            row["solved_now"].append(seed)
        elif s0:
            row["lost_now"].append(seed)
    print("| suite | cell | policy | scenes | changed | gained: scenes, actions | lost: scenes, "
          "actions | solved only now | solved only before |")
    print("|---|---|---|---:|---:|---|---|---|---|")
    for (suite, cell, policy), r in sorted(rows.items()):
        print(f"| {suite} | {cell} | {policy} | {r['scenes']} | {r['changed']} | "
              f"{r['gained'][0]}, {r['gained'][1]} | {r['lost'][0]}, {r['lost'][1]} | "
              f"{r['solved_now'] or '–'} | {r['lost_now'] or '–'} |")


if __name__ == "__main__":
    main()
