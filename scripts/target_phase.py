#!/usr/bin/env python3
"""What a bench run's grasps after the first sighting of the target do: for each cell and
policy, over the successful episodes, the mean number of grasps per episode aimed at the
target's own mask (the target rule's "target in sight", the oracle's "the target is
uncovered") that lifted the target, lifted another item or lifted nothing, and the other
grasps from the first frame that shows the target on (blockers the target rule removes); and
in how many of the grasps on the target that lifted another item the mask was larger than
1.2 times the target's largest face (so not the target alone).
Usage: python3 scripts/target_phase.py DIR [SUITE]   (SUITE default table1)"""
import glob
import sys

from step_logs import episode, first_sighting, log_files

ON_TARGET = ("target in sight", "oracle: the target is uncovered")


def main():
    base = sys.argv[1]
    suite = sys.argv[2] if len(sys.argv) > 2 else "table1"
    _, cells, policies = log_files(base, suite)
    print("| cell | policy | solved | grasps on the target: lifted it | lifted another item "
          "| lifted nothing | other grasps after the sighting | another item: mask > 1.2 × the face |")
    print("|---|---|---:|---:|---:|---:|---:|---:|")
    for cell in cells:
        for policy in policies:
            n, lifted, other_item, nothing, other, large = 0, 0, 0, 0, 0, 0
            for f in sorted(glob.glob(f"{base}/logs/{suite}/{cell}/*_{policy}.jsonl")):
                header, steps, result = episode(f)
                sides = sorted(header["target_dims_m"], reverse=True)
                face = sides[0] * sides[1]
                if not (result and result["success"]):
                    continue
                n += 1
                first = first_sighting(steps)
                for d in steps[first:]:
                    if not d.get("grasp"):
                        continue
                    if (d.get("reason") or "") in ON_TARGET:
                        if d["lifted"] == "target":
                            lifted += 1
                        elif d["lifted"] in (None, "nothing"):
                            nothing += 1
                        else:
                            other_item += 1
                            large += d["grasp"]["features"]["mask_area_m2"] > 1.2 * face
                    else:
                        other += 1
            if n:
                print(f"| {cell} | {policy} | {n} | {lifted / n:.2f} | {other_item / n:.2f} "
                      f"| {nothing / n:.2f} | {other / n:.2f} | {large} of {other_item} |")


if __name__ == "__main__":
    main()
