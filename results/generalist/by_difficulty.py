"""Two arms of the transfer table compared on held-out maps grouped by how hard they are.

A map's difficulty is B's success there in its first seed; the comparison uses the other seeds
alone, so that a map's group and its scores come from different runs (binning and comparing on
the same runs would favour the binning arm on the easy maps and the other one on the hard).

    python results/generalist/by_difficulty.py results/generalist/rows.csv flrn-geo dr-geo
"""

from __future__ import annotations

import argparse
from collections import defaultdict
from pathlib import Path

from dlmkit.experiments.transfer import read_rows

#: Group edges of B's first-seed success; the last group holds 1.0 too.
EDGES = (0.0, 0.5, 0.8, 0.95, 1.0)


def rates(rows: list[dict], arm: str) -> dict[str, dict[int, float]]:
    """map -> seed -> success rate of ``arm`` on the held-out (generated) maps."""
    out: dict[str, dict[int, float]] = defaultdict(dict)
    for r in rows:
        if r["arm"] == arm and r["family"]:
            out[r["map"]][int(r["seed"])] = r["rate"]
    return out


def by_difficulty(rows: list[dict], a: str, b: str) -> list[tuple[float, float, int, float, float]]:
    """(low, high, maps, mean of A, mean of B) per group of B's first-seed success, both means
    over the seeds that A and B share apart from B's first."""
    ra, rb = rates(rows, a), rates(rows, b)
    if not ra or not rb:
        raise SystemExit(f"by_difficulty: no held-out rows for {a if not ra else b}")
    first = min(s for seeds in rb.values() for s in seeds)
    groups = []
    for low, high in zip(EDGES[:-1], EDGES[1:], strict=True):
        sa, sb = [], []
        for m, seeds in rb.items():
            x = seeds.get(first)
            if x is None or not (low <= x < high or x == high == EDGES[-1]):
                continue
            rest = sorted((set(seeds) & set(ra.get(m, {}))) - {first})
            if rest:
                sa.append(sum(ra[m][s] for s in rest) / len(rest))
                sb.append(sum(seeds[s] for s in rest) / len(rest))
        if sa:
            groups.append((low, high, len(sa), sum(sa) / len(sa), sum(sb) / len(sb)))
    return groups


def main(argv=None) -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("rows", type=Path, help="rows.csv of transfer.py")
    p.add_argument("a", help="the arm compared")
    p.add_argument("b", help="the arm whose first seed groups the maps")
    args = p.parse_args(argv)
    rows = read_rows(args.rows)
    print(f"| {args.b}'s first seed | maps | {args.a} | {args.b} | difference (points) |")
    print("|---|---|---|---|---|")
    for low, high, n, ma, mb in by_difficulty(rows, args.a, args.b):
        close = "]" if high == EDGES[-1] else ")"
        diff = 100 * (ma - mb)
        print(f"| [{low:.2f}, {high:.2f}{close} | {n} | {ma:.3f} | {mb:.3f} | {diff:+.1f} |")


if __name__ == "__main__":
    main()
