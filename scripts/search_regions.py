#!/usr/bin/env python3
"""Where a bench run's grasps before the first sighting land: for each cell and policy, over
the episodes both it and the oracle solved, the mean number of grasps before the first step
whose frame shows the target that were centred within R metres (horizontally) of the target's
place, and farther. The target's place is the oracle's grasp that lifted the target in the same
scene (the oracle reads ground truth; the policies never see this). The run must hold the
oracle's step logs beside the policies' (e.g. `bench table1 --policies fusebot,xray,oracle`).
Usage: python3 scripts/search_regions.py DIR [SUITE] [R]   (SUITE default table1, R 0.15)"""
import glob
import sys

from step_logs import episode, first_sighting, log_files


def main():
    base = sys.argv[1]
    suite = sys.argv[2] if len(sys.argv) > 2 else "table1"
    radius = float(sys.argv[3]) if len(sys.argv) > 3 else 0.15
    oracles = sorted(glob.glob(f"{base}/logs/{suite}/*/*_oracle.jsonl"))
    if not oracles:
        sys.exit(f"{base}/logs/{suite}: no step logs of the oracle")
    files, _, policies = log_files(base, suite)
    cells = sorted({f.split("/")[-2] for f in oracles})
    print(f"| cell | policy | episodes | grasps before sighting within {radius} m of the target "
          "| farther | episodes with a farther one |")
    print("|---|---|---:|---:|---:|---:|")
    for cell in cells:
        for policy in policies:
            near = far = episodes = with_far = 0
            for f in sorted(glob.glob(f"{base}/logs/{suite}/{cell}/*_oracle.jsonl")):
                _, o_steps, o_result = episode(f)
                lifts = [d for d in o_steps if d["lifted"] == "target" and d.get("grasp")]
                other = f.replace("_oracle.jsonl", f"_{policy}.jsonl")
                if not (o_result and o_result["success"] and lifts) or other not in files:
                    continue
                _, steps, result = episode(other)
                if not (result and result["success"]):
                    continue
                tx, ty = lifts[-1]["grasp"]["position"][:2]
                first = first_sighting(steps)
                n = k = 0
                for d in steps[:first]:
                    if not d.get("grasp"):
                        continue
                    x, y = d["grasp"]["position"][:2]
                    if ((x - tx) ** 2 + (y - ty) ** 2) ** 0.5 <= radius:
                        n += 1
                    else:
                        k += 1
                episodes += 1
                near += n
                far += k
                with_far += k > 0
            if episodes:
                print(f"| {cell} | {policy} | {episodes} | {near / episodes:.2f} "
                      f"| {far / episodes:.2f} | {with_far} |")


if __name__ == "__main__":
    main()
