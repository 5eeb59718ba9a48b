"""Two arms of the transfer table compared on held-out maps grouped by how hard they are.

A map's difficulty is B's success there in its first seed; the comparison uses the other seeds
alone, so that a map's group and its scores come from different runs (binning and comparing on
the same runs would favour the binning arm on the easy maps and the other one on the hard).

    python results/generalist/by_difficulty.py results/generalist/rows.csv flrn-geo dr-geo
"""

from __future__ import annotations

import argparse
import csv
from collections import defaultdict
from pathlib import Path

EDGES = (0.0, 0.5, 0.8, 0.95, 1.01)


def rates(rows: list[dict], arm: str) -> dict[str, dict[int, float]]:
    """map -> seed -> success rate of ``arm`` on the held-out (generated) maps."""
    out: dict[str, dict[int, float]] = defaultdict(dict)
    for r in rows:
        if r["arm"] == arm and r["family"]:
            out[r["map"]][int(r["seed"])] = int(r["successes"]) / int(r["episodes"])
    return out


def by_difficulty(rows: list[dict], a: str, b: str) -> list[tuple[float, float, int, float, float]]:
    """(low, high, maps, mean of A, mean of B) per group of B's first-seed success, both means
    over the seeds that A and B share apart from B's first."""
    ra, rb = rates(rows, a), rates(rows, b)
    if not ra or not rb:
        raise SystemExit(f"by_difficulty: no held-out rows for {a if not ra else b}")
    first = min(next(iter(rb.values())))
    groups = []
    for low, high in zip(EDGES[:-1], EDGES[1:], strict=True):
        sa, sb, n = [], [], 0
        for m, seeds in rb.items():
            if not low <= seeds[first] < high:
                continue
            rest = sorted((set(seeds) & set(ra.get(m, {}))) - {first})
            if rest:
                n += 1
                sa.append(sum(ra[m][s] for s in rest) / len(rest))
                sb.append(sum(seeds[s] for s in rest) / len(rest))
        if n:
            groups.append((low, min(high, 1.0), n, sum(sa) / n, sum(sb) / n))
    return groups


def main(argv=None) -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("rows", type=Path, help="rows.csv of transfer.py")
    p.add_argument("a", help="the arm compared")
    p.add_argument("b", help="the arm whose first seed groups the maps")
    args = p.parse_args(argv)
    with args.rows.open() as f:
        rows = list(csv.DictReader(f))
    print(f"| {args.b}'s first seed | maps | {args.a} | {args.b} | difference (points) |")
    print("|---|---|---|---|---|")
    for low, high, n, ma, mb in by_difficulty(rows, args.a, args.b):
        close = "]" if high == 1.0 else ")"
        diff = 100 * (ma - mb)
        print(f"| [{low:.2f}, {high:.2f}{close} | {n} | {ma:.3f} | {mb:.3f} | {diff:+.1f} |")


if __name__ == "__main__":
    main()
