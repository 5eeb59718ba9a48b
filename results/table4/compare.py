"""Set a ``dlmkit table4 --presets ALL`` table beside the paper's Table 4: its headline rows, the
ordering of the 24 manual curricula, whether the manual curricula differ at all beyond seed
noise, and paired differences seed by seed.

    python results/table4/compare.py results/table4/table.json
"""

from __future__ import annotations

import argparse
import itertools
import json
from pathlib import Path

import numpy as np
from scipy import stats

from dlmkit.curriculum.presets import LENGTH_CODES, PARTITION_CODES
from dlmkit.experiments.report import PAPER_TABLE4, mean_interval

MANUAL = [n for n in PAPER_TABLE4 if n not in ("NC", "PP1", "PP2")]
PARTITION_ORDER = ("uniform", "convex", "concave")  # the paper's, best first

#: Ways to group the manual curricula (name = partition + lengths, e.g. CVI2).
GROUPINGS = {
    "partition": lambda n: PARTITION_CODES[n[:-2]],
    "stage lengths": lambda n: {"U": "uniform", "I": "increasing", "D": "decreasing"}[n[-2]],
    "stages": lambda n: f"{len(LENGTH_CODES[n[-2:]])} stages",
}


def per_seed(row: dict) -> dict[int, float]:
    """Seed -> test success rate of one table row."""
    rates = [int(a) / int(b) for a, b in (s.split("/") for s in row["per_seed"])]
    return dict(zip(row["seeds"], rates, strict=True))


def paired(rows: dict[str, dict], a: str, b: str) -> str:
    """a − b in points over the seeds both rows hold, with its t 95 % interval."""
    if a not in rows or b not in rows:
        return "n/a (a row is missing)"
    return difference(per_seed(rows[a]), per_seed(rows[b]))


def group_rates(rows: dict[str, dict], members: list[str]) -> dict[int, float]:
    """Seed -> mean test success rate of a group of rows, over the seeds that every one holds."""
    each = [per_seed(rows[n]) for n in members]
    common = set.intersection(*(set(r) for r in each))
    return {s: float(np.mean([r[s] for r in each])) for s in sorted(common)}


def difference(ra: dict[int, float], rb: dict[int, float]) -> str:
    """Seed-paired ra − rb in points, with its t 95 % interval."""
    common = sorted(set(ra) & set(rb))
    d = [100 * (ra[s] - rb[s]) for s in common]
    if len(d) < 2:
        return f"{d[0]:+.1f} (one seed)" if d else "n/a (no common seed)"
    m, h = mean_interval(d)
    each = ", ".join(f"{v:+.1f}" for v in d)
    return f"{m:+.1f} [{m - h:+.1f}, {m + h:+.1f}] points (seeds {each})"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("table", type=Path, help="table.json written by dlmkit table4")
    ap.add_argument(
        "--starts",
        type=Path,
        help="folder of starts.csv and outcomes.csv (export_starts.py): success by start",
    )
    ap.add_argument(
        "--extra",
        action="append",
        default=[],
        metavar="NAME=TABLE",
        help="the first row of another table.json under its own name (e.g. NC at 2000 "
        "episodes: NC2000=runs/table4-nc2000/table.json), paired with PP2",
    )
    args = ap.parse_args()
    rows = {r["preset"]: r for r in json.loads(args.table.read_text()) if "/" not in r["preset"]}
    extra = []
    for item in args.extra:
        name, _, path = item.partition("=")
        rows[name] = {**json.loads(Path(path).read_text())[0], "preset": name}
        extra.append(name)
    paper = {n: PAPER_TABLE4[n][0] / 200 for n in PAPER_TABLE4}
    manual = [n for n in MANUAL if n in rows]
    own = [n for n in rows if n not in PAPER_TABLE4 and n not in extra]  # dlmkit's curricula
    more = f" (and {len(own) + len(extra)} more: {', '.join(own + extra)})" if own or extra else ""
    print(
        f"rows: {sum(n in PAPER_TABLE4 for n in rows)} of 27{more}; manual curricula: "
        f"{len(manual)} of 24\n"
    )

    print("| row | dlmkit (mean over seeds) | paper |")
    print("|---|---|---|")
    for n in ("NC", "PP1", "PP2", *own, *extra):
        if n in rows:
            in_paper = f"{paper[n]:.3f}" if n in paper else "—"  # not a row of the paper's
            print(f"| {n} | {rows[n]['mean_rate']:.3f} | {in_paper} |")
    if manual:
        ours = sorted(manual, key=lambda n: rows[n]["mean_rate"])
        theirs = sorted(manual, key=lambda n: paper[n])
        for what, pick in (("best", -1), ("worst", 0)):
            a, b = ours[pick], theirs[pick]
            print(
                f"| {what} manual | {a} {rows[a]['mean_rate']:.3f} (paper's {b}: "
                f"{rows[b]['mean_rate']:.3f}) | {b} {paper[b]:.3f} ({a}: {paper[a]:.3f}) |"
            )
        below = sum(rows[n]["mean_rate"] < rows["NC"]["mean_rate"] for n in manual if "NC" in rows)
        paper_below = sum(paper[n] < paper["NC"] for n in manual)
        print(f"| manual rows below NC | {below} of {len(manual)} | {paper_below} |")
    print()

    if len(manual) >= 3:
        x = [rows[n]["mean_rate"] for n in manual]
        y = [paper[n] for n in manual]
        rho, p_rho = stats.spearmanr(x, y)
        tau, p_tau = stats.kendalltau(x, y)
        print(
            f"ordering of the manual curricula against the paper's: Spearman rho {rho:+.2f} "
            f"(p {_p(p_rho)}), Kendall tau {tau:+.2f} (p {_p(p_tau)})"
        )
        groups = [list(per_seed(rows[n]).values()) for n in manual]
        spread = np.ptp(x)
        if any(len(g) > 1 for g in groups):
            f, p_f = stats.f_oneway(*groups)
            within = np.sqrt(np.mean([np.var(g, ddof=1) for g in groups if len(g) > 1]))
            anova = f"F {f:.2f}, p {_p(p_f)}"
            sd = f"seed-to-seed SD within a row {100 * within:.1f} points"
        else:
            anova, sd = "n/a (one seed per row)", "no seed-to-seed SD (one seed per row)"
        print(
            f"do the manual curricula differ? one-way ANOVA over their per-seed rates: {anova}; "
            f"row means span {100 * spread:.1f} points, {sd} (paper's rows span "
            f"{100 * (max(y) - min(y)):.1f} points)"
        )
        steps = {  # the table's rows, not the controls of --extra
            n: np.mean(r["train_env_steps"])
            for n, r in rows.items()
            if r.get("train_env_steps") and n not in extra
        }
        if len(steps) >= 3:
            names = [n for n in rows if n in steps]
            rho_s, p_s = stats.spearmanr(
                [steps[n] for n in names], [rows[n]["mean_rate"] for n in names]
            )
            few = min(names, key=steps.get)
            print(
                f"training env steps against test success over {len(names)} rows: Spearman rho "
                f"{rho_s:+.2f} (p {_p(p_s)}); fewest: {few} {steps[few]:.0f} steps, "
                f"{rows[few]['mean_rate']:.3f}"
            )
        for key, group in GROUPINGS.items():
            parts, means, paper_means = [], [], []
            for g in sorted({group(n) for n in manual}, key=str):
                members = [n for n in manual if group(n) == g]
                means.append([rows[n]["mean_rate"] for n in members])
                paper_means.append([paper[n] for n in members])
                parts.append(
                    f"{g}: {np.mean(means[-1]):.3f} (paper {np.mean(paper_means[-1]):.3f}, "
                    f"{_count(members, 'row')})"
                )
            if len(means) > 1 and all(len(m) > 1 for m in means):  # rows are the replicates
                parts[-1] += (
                    f"; Kruskal-Wallis over the row means p {_p(stats.kruskal(*means)[1])} "
                    f"(paper's rows: p {_p(stats.kruskal(*paper_means)[1])})"
                )
            print(f"by {key}: " + "; ".join(parts))
        print()

    print("paired by seed:")
    best = max(manual, key=lambda n: rows[n]["mean_rate"]) if manual else None
    pairs = [("PP2", "PP1"), ("PP1", "NC"), ("PP2", "NC"), (best, "NC")]
    pairs += [(name, "NC") for name in own] + [("PP2", name) for name in extra]
    for a, b in pairs:
        if a is not None:
            print(f"  {a} - {b}: {paired(rows, a, b)}")
    partition = GROUPINGS["partition"]
    by_partition = {g: [n for n in manual if partition(n) == g] for g in PARTITION_ORDER}
    for a, b in itertools.combinations(PARTITION_ORDER, 2):  # the paper's better one first
        if by_partition[a] and by_partition[b]:
            ra, rb = group_rates(rows, by_partition[a]), group_rates(rows, by_partition[b])
            print(f"  partition {a} - {b} (mean of its rows): {difference(ra, rb)}")

    if args.starts:
        print()
        by_start(args.starts)


def by_start(folder: Path) -> None:
    """Success on the near and far half of the starts by Euclidean distance ratio (the layer
    the manual curricula train on), and how much the runs fail on the same starts."""
    import csv

    with open(folder / "starts.csv") as fh:
        starts = list(csv.DictReader(fh))
    ratio = np.array([float(r["euclidean_ratio"]) for r in starts])
    clearance = np.array([float(r["clearance"]) for r in starts])
    runs: dict[str, list[np.ndarray]] = {}
    with open(folder / "outcomes.csv") as fh:
        for r in csv.DictReader(fh):
            runs.setdefault(r["preset"], []).append(np.array([c == "1" for c in r["outcomes"]]))
    far = ratio >= 0.5
    print(f"success by start (Euclidean ratio < 0.5: {(~far).sum()} starts, >= 0.5: {far.sum()}):")
    rows = [n for n in PAPER_TABLE4 if n in runs] + [n for n in runs if n not in PAPER_TABLE4]
    groups = {n: [n] for n in rows}  # every row, the paper's first, then the groupings
    for key, group in GROUPINGS.items():
        for n in runs:
            if n in MANUAL:
                groups.setdefault(f"{key} {group(n)}", []).append(n)
    for label, names in groups.items():
        won = np.array([o for n in names for o in runs.get(n, [])])
        if len(won):
            print(
                f"  {label}: near {won[:, ~far].mean():.3f}, far {won[:, far].mean():.3f} "
                f"({_count(won, 'run')})"
            )
    every = np.array([o for v in runs.values() for o in v])
    fail = 1 - every.mean(axis=0)  # share of runs that fail each start
    hard = fail >= 0.5
    print(
        f"  {hard.sum()} of {len(fail)} starts are failed by at least half of the {len(every)} "
        f"runs and hold {(1 - every[:, hard]).sum() / max((1 - every).sum(), 1):.0%} of all "
        f"failures; {(fail == 0).sum()} starts are solved by every run"
    )
    print(
        f"  median clearance (m) of those starts {np.median(clearance[hard]):.2f}, of the others "
        f"{np.median(clearance[~hard]):.2f}; median Euclidean ratio {np.median(ratio[hard]):.2f} "
        f"and {np.median(ratio[~hard]):.2f}"
    )


def _p(p: float) -> str:
    return f"{p:.3f}" if p < 0.01 else f"{p:.2f}"


def _count(things, noun: str) -> str:
    return f"{len(things)} {noun}{'' if len(things) == 1 else 's'}"


if __name__ == "__main__":
    main()
