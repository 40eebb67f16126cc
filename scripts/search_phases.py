#!/usr/bin/env python3
"""Where a bench run's actions go, from its step logs: for each cell and policy, over the
successful episodes, the mean number of grasps before the first step whose frame shows the
target ("before") and from it on ("after"); and over every episode the fraction of grasp
attempts that lifted something.
Usage: python3 scripts/search_phases.py DIR [SUITE]   (SUITE default table1)"""
import glob
import statistics
import sys

from step_logs import episode, first_sighting, log_files


def main():
    base = sys.argv[1]
    suite = sys.argv[2] if len(sys.argv) > 2 else "table1"
    _, cells, policies = log_files(base, suite)
    print("| cell | policy | solved | grasps before sighting | after | grasps that lift |")
    print("|---|---|---:|---:|---:|---:|")
    for cell in cells:
        for policy in policies:
            before, after, lifts = [], [], []
            for f in sorted(glob.glob(f"{base}/logs/{suite}/{cell}/*_{policy}.jsonl")):
                _, steps, result = episode(f)
                lifts += [d["lifted"] not in (None, "nothing") for d in steps if d.get("grasp")]
                if result and result["success"]:
                    first = first_sighting(steps)
                    before.append(first)
                    after.append(len(steps) - first)
            if not lifts:
                continue
            mean = lambda xs: f"{statistics.mean(xs):.2f}" if xs else "–"
            print(
                f"| {cell} | {policy} | {len(before)} | {mean(before)} | {mean(after)} "
                f"| {sum(lifts) / len(lifts):.3f} ({len(lifts)}) |"
            )


if __name__ == "__main__":
    main()
