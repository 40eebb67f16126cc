#!/usr/bin/env python3
"""Grasps that failed with the gripper holding nothing, and what came after them, from a bench
run's step logs (docs/results.md, 2026-12-25's sixth session). A failure held nothing when the
simulator's `grasp_failure` is jaw_blocked, off_centre, too_wide or nothing_there (the mapping
of `GraspReport::held`; read here for analysis only). Prints, per policy:
1. those failures by kind, by whether the planner had marked the grasp feasible, and by whether
   its chord was wider than the jaws open (`features.width_margin_m` < 0);
2. the grasps made within 6 cm (horizontally) of such a failure remembered since the last lift,
   by how near they came ("repeat": within 2 cm and 20 degrees, the rule of
   `policy::grasp_memory`; "same axis": the closing axis within 30 degrees; "other axis"), with
   the fraction that lifted anything;
3. the logged `reason` of each grasp whose features mark it `repeats_unheld_failure`, numbers
   replaced by N, with how many of them were planned infeasible and how many lifted.
Usage: python3 scripts/unheld_failures.py DIR [SUITE]   (SUITE default table1)"""
import math
import re
import sys
from collections import Counter, defaultdict

from step_logs import episode, log_files

UNHELD = ("jaw_blocked", "off_centre", "too_wide", "nothing_there")
NEAR_M = 0.06
REPEAT_M = 0.02
REPEAT_RAD = math.radians(20.0)
SAME_AXIS_RAD = math.radians(30.0)


def nearness(g, f):
    """Horizontal distance (m) and closing-axis angle (rad, modulo a half turn) between two
    logged grasps."""
    d = math.hypot(g["position"][0] - f["position"][0], g["position"][1] - f["position"][1])
    dy = (g["yaw_rad"] - f["yaw_rad"]) % math.pi
    return d, min(dy, math.pi - dy)


def main():
    args = sys.argv[1:]
    if not args or len(args) > 2:
        sys.exit(__doc__)
    files, _, _ = log_files(args[0], args[1] if len(args) > 1 else "table1")
    kinds = defaultdict(Counter)
    near = defaultdict(lambda: defaultdict(lambda: [0, 0]))
    reasons = defaultdict(Counter)
    for path in files:
        header, steps, _ = episode(path)
        policy = header["policy"] if header else path.rsplit("_", 1)[1][: -len(".jsonl")]
        failed = []
        for d in steps:
            g = d.get("grasp")
            if not g:
                continue
            lifted = d["lifted"] not in (None, "nothing")
            features = g.get("features") or {}
            closest = min((nearness(g, f) for f in failed), default=None)
            if closest and closest[0] < NEAR_M:
                dist, angle = closest
                if dist < REPEAT_M and angle < REPEAT_RAD:
                    how = "repeat"
                else:
                    how = "same axis" if angle < SAME_AXIS_RAD else "other axis"
                near[policy][how][0] += 1
                near[policy][how][1] += lifted
            if features.get("repeats_unheld_failure"):
                why = re.sub(r"; tagged masks .*", "", d.get("reason") or "")
                why = re.sub(r"\d+(\.\d+)?", "N", why)
                reasons[policy][(why, bool(g.get("feasible")), lifted)] += 1
            kind = re.sub(r" \(.*", "", d.get("grasp_failure") or "")
            if lifted:
                failed = []
            elif kind in UNHELD:
                failed.append(g)
                wide = features.get("width_margin_m", 0.0) < 0.0
                planned = "feasible" if g.get("feasible") else "infeasible"
                kinds[policy][(kind, planned, "wider than the jaws" if wide else "fits")] += 1
    print("| policy | failure | planned | chord | grasps |")
    print("|---|---|---|---|---:|")
    for policy in sorted(kinds):
        for (kind, planned, chord), n in kinds[policy].most_common():
            print(f"| {policy} | {kind} | {planned} | {chord} | {n} |")
    print()
    print("| policy | repeat (lifted) | same axis (lifted) | other axis (lifted) |")
    print("|---|---|---|---|")
    for policy in sorted(near):
        cells = []
        for how in ("repeat", "same axis", "other axis"):
            n, up = near[policy][how]
            cells.append(f"{n} ({up / n:.2f})" if n else "0")
        print(f"| {policy} | " + " | ".join(cells) + " |")
    print()
    print("| policy | reason of a grasp marked repeats_unheld_failure | grasps | infeasible "
          "| lifted |")
    print("|---|---|---:|---:|---:|")
    for policy in sorted(reasons):
        by_why = defaultdict(lambda: [0, 0, 0])
        for (why, feasible, lifted), n in reasons[policy].items():
            by_why[why][0] += n
            by_why[why][1] += 0 if feasible else n
            by_why[why][2] += n if lifted else 0
        for why, (n, infeasible, up) in sorted(by_why.items(), key=lambda x: -x[1][0]):
            print(f"| {policy} | {why} | {n} | {infeasible} | {up} |")


if __name__ == "__main__":
    main()
