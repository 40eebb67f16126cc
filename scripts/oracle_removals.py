#!/usr/bin/env python3
"""What the oracle needed in a calibration run (`bench table3 --policies oracle ...`): its
successes, the median and the spread of its actions, the fraction of its grasps that lifted
something, and what it removed besides the target. The oracle's step log names each item it
takes by its 1-based id: the target is 1, the covers of `burial = "paper"` come next (2 to at
most 5), the rest of the target's pile after them, so ids of 6 and up are not covers. (Before
2026-12-25 the generator also leant covers against a side a scan view saw, after the pile: in
runs of that world high ids were mostly those, docs/results.md.)
Usage: python3 scripts/oracle_removals.py DIR [DIR ...]"""
import glob
import json
import re
import statistics
import sys


def main():
    print("| run | successes | median | actions: episodes | grasps lifted | removals | ids ≥ 6 |")
    print("|---|---:|---:|---|---:|---:|---:|")
    for base in sys.argv[1:]:
        files = sorted(glob.glob(f"{base}/logs/*/*/*_oracle.jsonl"))
        if not files:
            sys.exit(f"{base}/logs: no step logs of the oracle")
        actions, lifts, removals, late = [], [], 0, 0
        for f in files:
            for line in open(f):
                d = json.loads(line)
                if d.get("type") == "step" and d.get("grasp"):
                    lifts.append(d["lifted"] not in (None, "nothing"))
                    item = re.search(r"item (\d+)", d.get("reason") or "")
                    if d["lifted"] == "distractor" and item:
                        removals += 1
                        late += int(item.group(1)) >= 6
                elif d.get("type") == "result" and d["success"]:
                    actions.append(d["actions"])
        counts = {a: actions.count(a) for a in sorted(set(actions))}
        spread = ", ".join(f"{a}: {n}" for a, n in counts.items())
        print(f"| {base} | {len(actions)} of {len(files)} | {statistics.median(actions):g} "
              f"| {spread} | {sum(lifts)} / {len(lifts)} = {sum(lifts) / len(lifts):.3f} "
              f"| {removals} | {late} |")


if __name__ == "__main__":
    main()
