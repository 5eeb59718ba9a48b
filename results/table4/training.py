"""What each preset of a ``dlmkit table4`` folder trained on, from the runs' log.csv: episodes
and env steps per run, and the episodes that taught nothing because the object started
within reach of the goal (a success at the first step).

    python results/table4/training.py runs/table4
"""

from __future__ import annotations

import argparse
import csv
from pathlib import Path

import numpy as np

from dlmkit.experiments.report import PAPER_TABLE4


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("runs", type=Path, help="the --out folder of dlmkit table4")
    args = ap.parse_args()
    by: dict[str, list[dict[str, float]]] = {}
    for log in sorted(args.runs.glob("*/log.csv")):
        if not (log.parent / "eval.json").exists():
            continue  # not finished
        with open(log, newline="") as fh:
            rows = list(csv.DictReader(fh))
        steps = np.array([int(r["steps"]) for r in rows])
        won = np.array([r["success"] == "1" for r in rows])
        preset = log.parent.name.split("-")[1]
        by.setdefault(preset, []).append(
            {
                "episodes": len(rows),
                "env_steps": int(steps.sum()),
                "at_goal": int(((steps == 1) & won).sum()),
                "success": float(won.mean()),
            }
        )
    print("| preset | runs | episodes | env steps (mean) | episodes started at the goal (mean) "
          "| training success |")  # fmt: skip
    print("|---|---|---|---|---|---|")
    rank = {n: i for i, n in enumerate(PAPER_TABLE4)}  # Table 4's order, then the rest
    for preset, runs in sorted(by.items(), key=lambda kv: (rank.get(kv[0], len(rank)), kv[0])):
        mean = {k: np.mean([r[k] for r in runs]) for k in runs[0]}
        print(
            f"| {preset} | {len(runs)} | {mean['episodes']:.0f} | {mean['env_steps']:.0f} | "
            f"{mean['at_goal']:.0f} ({mean['at_goal'] / mean['episodes']:.0%}) | "
            f"{mean['success']:.2f} |"
        )


if __name__ == "__main__":
    main()
