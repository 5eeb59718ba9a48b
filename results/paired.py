"""Paired differences of test success between presets of one ``dlmkit table4 --out`` folder,
seed by seed, with a t 95 % interval over seeds.

    python results/paired.py runs/wh-sparse NC PP1 GS      # every pair, the first minus the rest

``--table FILE`` adds the seeds of a committed ``table.json`` that the folder does not hold
(its rows' ``per_seed``), for a table whose earlier runs are no longer at hand.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from dlmkit.experiments.report import bounded_interval


def results(out: Path, preset: str, name: str) -> dict[int, dict]:
    found = {}
    for f in out.glob(f"*-{preset}-s*/{name}"):
        d = json.loads(f.read_text())
        found[int(d["seed"])] = d
    return found


def table_results(table: Path, preset: str) -> dict[int, dict]:
    """The per-seed results of one preset's row of a ``dlmkit table4`` table.json."""
    found = {}
    for row in json.loads(table.read_text()):
        if row["preset"] == preset:
            for seed, frac in zip(row["seeds"], row["per_seed"], strict=True):
                k, n = map(int, frac.split("/"))
                found[int(seed)] = {"successes": k, "success_rate": k / n}
    return found


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("out", type=Path)
    ap.add_argument("presets", nargs="+")
    ap.add_argument("--best", action="store_true", help="compare best-eval.json")
    ap.add_argument("--table", type=Path, help="a table.json whose other seeds to add")
    args = ap.parse_args()
    name = "best-eval.json" if args.best else "eval.json"
    runs = {p: results(args.out, p, name) for p in args.presets}
    if args.table:
        for p in args.presets:
            runs[p] = {**table_results(args.table, p), **runs[p]}
    print("| preset | per seed (successes / 200) | mean (t 95 % over seeds) |")
    print("|---|---|---|")
    for p, by_seed in runs.items():
        rates = [by_seed[s]["success_rate"] for s in sorted(by_seed)]
        print(
            f"| {p} | {', '.join(str(by_seed[s]['successes']) for s in sorted(by_seed))} | "
            f"{_mean_ci(rates)} |"
        )
    print()
    print("| difference | seeds | per seed (points) | mean (t 95 % over seeds) |")
    print("|---|---|---|---|")
    for a, b in [(args.presets[0], q) for q in args.presets[1:]] + [
        (p, q) for i, p in enumerate(args.presets[1:], 1) for q in args.presets[i + 1 :]
    ]:
        seeds = sorted(set(runs[a]) & set(runs[b]))
        diffs = [100 * (runs[b][s]["success_rate"] - runs[a][s]["success_rate"]) for s in seeds]
        print(
            f"| {b} − {a} | {', '.join(map(str, seeds))} | "
            f"{', '.join(f'{d:+.1f}' for d in diffs)} | {_mean_ci(diffs, points=True)} |"
        )


def _mean_ci(x: list[float], points: bool = False) -> str:
    """Mean and t 95 % interval, cut to what the quantity can take (as ``dlmkit table4``
    does): a rate in [0, 1], a difference of rates in [-100, +100] points."""
    if not x:
        return "n/a"
    m, lo, hi = bounded_interval(x, -100.0, 100.0) if points else bounded_interval(x)
    if lo is None:
        return f"{m:+.1f} (one seed)" if points else f"{m:.3f} (one seed)"
    if points:
        return f"{m:+.1f} [{lo:+.1f}, {hi:+.1f}]"
    return f"{m:.3f} [{lo:.2f}, {hi:.2f}]"


if __name__ == "__main__":
    main()
