#!/usr/bin/env python3
"""How grasps that repeat a failure fare, from step logs: a grasp repeats a failure when, since
the episode last lifted anything, a grasp centred within 2 cm of it (horizontally) with a
closing axis within 20 degrees (modulo a half turn) lifted nothing (the rule of
`policy::grasp_memory`, recomputed here from the logged positions, so logs made before the
`repeats_failure` feature existed are read too). Prints, per policy, the first attempts and
the repeats: how many, the fraction that lifted anything, and the mean logged `quality` (the
run's calibrated probability when the run scored grasps with a model); and how many logged
`repeats_failure` flags disagree with the recomputed rule; then, over every policy but the
oracle (which plans its grasps from the simulator's ground truth), the repeats by how the
latest failure they repeat failed (the log's `grasp_failure`, its parenthesis dropped) and the
fraction that lifted. With --out DIR, writes DIR/first.jsonl
and DIR/repeat.jsonl as attempt records (docs/formats.md), and DIR/unheld.jsonl and
DIR/other.jsonl: the attempts whose logged `repeats_unheld_failure` is true, and the rest; for
`fusebot grasp-model eval MODEL DIR/repeat.jsonl --out EVAL`.
Usage: python3 scripts/repeat_attempts.py LOGDIR... [--out DIR]"""
import glob
import json
import math
import os
import re
import sys
from collections import defaultdict

RADIUS_M = 0.02
YAW_RAD = math.radians(20.0)


def same_grasp(a, b):
    d = math.hypot(a["position"][0] - b["position"][0], a["position"][1] - b["position"][1])
    dy = (a["yaw_rad"] - b["yaw_rad"]) % math.pi
    return d < RADIUS_M and min(dy, math.pi - dy) < YAW_RAD


def main():
    args = sys.argv[1:]
    out = None
    if "--out" in args:
        i = args.index("--out")
        out = args[i + 1]
        args = args[:i] + args[i + 2:]
    if not args:
        sys.exit(__doc__)
    stats = defaultdict(lambda: [0, 0, 0.0])
    by_kind = defaultdict(lambda: [0, 0])
    records = {"first": [], "repeat": [], "unheld": [], "other": []}
    disagree = 0
    for base in args:
        files = sorted(glob.glob(f"{base}/**/*.jsonl", recursive=True))
        if not files:
            sys.exit(f"{base}: no step logs")
        for path in files:
            policy, failed = None, []
            for line in open(path):
                d = json.loads(line)
                if d.get("type") == "episode":
                    policy = d.get("policy")
                if d.get("type") != "step" or not d.get("grasp"):
                    continue
                g = d["grasp"]
                lifted = d["lifted"] not in (None, "nothing")
                repeated = [why for f, why in failed if same_grasp(g, f)]
                kind = "repeat" if repeated else "first"
                if repeated and policy != "oracle":
                    k = by_kind[re.sub(r" \(.*", "", repeated[-1] or "unknown")]
                    k[0] += 1
                    k[1] += lifted
                features = g.get("features")
                if features is not None:
                    flag = features.get("repeats_failure")
                    if flag is not None and flag != (kind == "repeat"):
                        disagree += 1
                    attempt = {"type": "attempt", "lifted": lifted, "features": features}
                    records[kind].append(attempt)
                    unheld = features.get("repeats_unheld_failure", False)
                    records["unheld" if unheld else "other"].append(attempt)
                for key in ((policy, kind), ("all", kind)):
                    s = stats[key]
                    s[0] += 1
                    s[1] += lifted
                    s[2] += g.get("quality", 0.0)
                failed = [] if lifted else failed + [(g, d.get("grasp_failure"))]
    print("| policy | attempts | lifted | mean quality | repeats | lifted | mean quality |")
    print("|---|---:|---:|---:|---:|---:|---:|")
    for policy in sorted({p for p, _ in stats}, key=lambda p: (p == "all", p)):
        row = [policy]
        for kind in ("first", "repeat"):
            n, lifted, q = stats[(policy, kind)]
            row += [str(n), f"{lifted / n:.3f}" if n else "–", f"{q / n:.3f}" if n else "–"]
        print("| " + " | ".join(row) + " |")
    print(f"logged repeats_failure flags that disagree with the rule: {disagree}")
    print()
    print("| the failure repeated (policies but the oracle) | repeats | lifted |")
    print("|---|---:|---:|")
    for why, (n, lifted) in sorted(by_kind.items()):
        print(f"| {why} | {n} | {lifted / n:.2f} |")
    if out:
        os.makedirs(out, exist_ok=True)
        for kind, rows in records.items():
            with open(f"{out}/{kind}.jsonl", "w") as f:
                for r in rows:
                    f.write(json.dumps(r) + "\n")


if __name__ == "__main__":
    main()
