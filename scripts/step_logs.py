"""Reading a bench run's step logs (`DIR/logs/SUITE/CELL/SEED_POLICY.jsonl`, docs/formats.md),
shared by the analysis scripts beside this file."""
import glob
import json
import sys


def episode(path):
    """The episode header, its step records in order and its result record (None for a run
    killed before it ended) of one step log."""
    header, steps, result = None, [], None
    for line in open(path):
        d = json.loads(line)
        kind = d.get("type")
        if kind == "episode":
            header = d
        elif kind == "step":
            steps.append(d)
        elif kind == "result":
            result = d
    return header, steps, result


def first_sighting(steps):
    """The index of the first step whose frame shows the target (len(steps) when none does)."""
    return next((i for i, d in enumerate(steps) if d["target_in_sight"]), len(steps))


def log_files(base, suite):
    """Every step log of SUITE in run DIR, with the cells and policies they cover, sorted;
    exits naming the folder when there is none."""
    files = sorted(glob.glob(f"{base}/logs/{suite}/*/*.jsonl"))
    if not files:
        sys.exit(f"{base}/logs/{suite}: no step logs")
    cells = sorted({f.split("/")[-2] for f in files})
    policies = sorted({f.rsplit("_", 1)[1][: -len(".jsonl")] for f in files})
    return files, cells, policies

