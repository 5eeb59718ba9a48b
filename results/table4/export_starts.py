"""Write the test starts of a ``dlmkit table4`` folder and every run's outcome on each of them as
two small CSV files, so that the table can be taken apart without the run folders.

    python results/table4/export_starts.py runs/table4 --out results/table4

``starts.csv``: one row per test start (index, object and robot pose, the total DLM and
the Euclidean distance ratio of the start's cell — the layer the manual curricula train on —
and its clearance). Every run of a sweep faces the same starts (one test seed); the script
checks that. ``outcomes.csv``: one row per run (preset, seed, successes, then a string of
200 characters, ``1`` for a success on start i, ``0`` for a failure).
"""

from __future__ import annotations

import argparse
import csv
import json
from pathlib import Path

import numpy as np

from dlmkit.rl.config import DQNConfig
from dlmkit.rl.starts import PusherTask


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("runs", type=Path, help="the --out folder of dlmkit table4")
    ap.add_argument(
        "--out", type=Path, required=True, help="folder for starts.csv and outcomes.csv"
    )
    ap.add_argument("--file", default="eval.json", help="the test to export (default eval.json)")
    args = ap.parse_args()
    found = sorted(args.runs.glob(f"*/{args.file}"))
    if not found:
        raise SystemExit(f"{args.runs}: no run folder holds {args.file}")
    tests = [json.loads(f.read_text()) for f in found]
    poses = [np.array([e["object_pose"] for e in t["episodes"]]) for t in tests]
    if any(p.shape != poses[0].shape or not np.allclose(p, poses[0]) for p in poses):
        raise SystemExit(f"{args.runs}: the runs were tested on different starts")
    task = PusherTask(DQNConfig.load(found[0].parent / "config.json"))
    euclid = task.sampler.value_of(poses[0], "euclidean")
    first = tests[0]["episodes"]
    with open(args.out / "starts.csv", "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(
            [
                "start",
                "x",
                "y",
                "yaw",
                "robot_x",
                "robot_y",
                "robot_yaw",
                "total_dlm",
                "euclidean_ratio",
                "clearance",
            ]
        )
        for i, (e, r) in enumerate(zip(first, euclid, strict=True)):
            w.writerow(
                [
                    i,
                    *(f"{v:.4f}" for v in e["object_pose"] + e["robot_pose"]),
                    f"{e['start_difficulty']:.4f}",
                    f"{r:.4f}",
                    f"{e['start_clearance']:.4f}",
                ]
            )
    with open(args.out / "outcomes.csv", "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["preset", "seed", "successes", "outcomes"])
        for t in tests:
            w.writerow(
                [
                    t["curriculum"],
                    t["seed"],
                    t["successes"],
                    "".join("1" if e["success"] else "0" for e in t["episodes"]),
                ]
            )
    print(f"{len(tests)} runs, {len(first)} starts -> {args.out}/starts.csv, outcomes.csv")


if __name__ == "__main__":
    main()
