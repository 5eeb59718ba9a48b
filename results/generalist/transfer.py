"""Test policies, unchanged, on held-out generated maps and on the named maps; write the rows
(one per policy and map), summary.json and table.md. Interrupted, the same command goes on.

    python results/generalist/transfer.py OUT --heldout DIR --runs LABEL=RUN_DIR ... \\
        [--episodes 10] [--references scripted field] [--named-episodes 100]
    python results/generalist/transfer.py OUT --runs depot-nc-s0=RUN --named depot  # one map
    python results/generalist/transfer.py OUT --merge DIR ... [--paired A:B ...]  # tests together

A label ARM-sSEED puts a run in arm ARM with training seed SEED (intervals over seeds).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))

#: The named maps: never trained on, tested with more starts each.
NAMED = (
    ("examples/maps/warehouse.yaml", {}),
    ("examples/maps/hall.yaml", {}),
    ("examples/maps/nav2/depot.yaml", {"goal": (5.0, 7.5)}),
)


def fmt(v) -> str:
    if isinstance(v, list):
        m, lo, hi = v
        return f"{m:.3f}" if lo is None else f"{m:.3f} [{lo:.2f}, {hi:.2f}]"
    return f"{v:.3f}"


def table(summary: dict) -> str:
    arms = summary["arms"]
    cols = ["generated", "worst_10", "spl", "warehouse", "hall", "depot"]
    fams = sorted({k for a in arms.values() for k in a["figures"] if k.startswith("family:")})
    head = ["arm", "seeds", *cols, *(f[7:] for f in fams)]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for name, a in arms.items():
        f = a["figures"]
        cells = [name, str(len(a["seeds"]))]
        cells += [fmt(f[c]) if c in f else "" for c in cols + fams]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def main(argv=None) -> None:
    from dlmkit.experiments.transfer import TestMap, play_maps

    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("out", type=Path)
    p.add_argument("--heldout", type=Path, help="folder of generated maps")
    p.add_argument("--runs", nargs="+", default=[], metavar="LABEL=RUN_DIR")
    p.add_argument(
        "--merge",
        nargs="+",
        type=Path,
        default=[],
        metavar="DIR",
        help="summarise the rows.csv of these folders together (tests run apart)",
    )
    p.add_argument(
        "--paired",
        nargs="*",
        default=[],
        metavar="A:B",
        help="with --merge: arm A minus arm B on the main figures, paired by training seed",
    )
    p.add_argument("--episodes", type=int, default=10, help="starts per held-out map")
    p.add_argument("--named-episodes", type=int, default=100, help="starts per named map")
    p.add_argument("--references", nargs="*", default=["scripted", "field"])
    p.add_argument(
        "--named",
        nargs="*",
        default=[Path(f).stem for f, _ in NAMED],
        metavar="NAME",
        help="the named maps to test on (default: all; none: --named with no name)",
    )
    p.add_argument("--seed", type=int, default=12345)
    args = p.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    rows = args.out / "rows.csv"
    if args.merge:
        parts = [(d / "rows.csv").read_text().splitlines() for d in args.merge]
        lines = parts[0][:1] + [line for part in parts for line in part[1:]]
        rows.write_text("\n".join(lines) + "\n")
        return write(args.out, rows, args.paired)
    if not args.runs:
        p.error("--runs is needed (or --merge)")
    policies = dict(r.split("=", 1) for r in args.runs)
    named = [TestMap(str(ROOT / f), "", c) for f, c in NAMED if Path(f).stem in args.named]
    found = sorted(args.heldout.glob("*.yaml")) if args.heldout else []
    held = [TestMap(str(f), f.stem.split("-")[0]) for f in found]
    common = dict(references=args.references, seed=args.seed, log=lambda s: print(s, flush=True))
    play_maps(policies, named, rows, episodes=args.named_episodes, **common)
    play_maps(policies, held, rows, episodes=args.episodes, **common)
    write(args.out, rows)


#: The figures compared between arms, paired by training seed: the held-out mean, its worst
#: 10 %, the named maps, and the two hardest families alone.
PAIRED_FIGURES = (
    "generated",
    "worst_10",
    "warehouse",
    "hall",
    "depot",
    "family:clutter",
    "family:halls",
)


def paired_table(rows: list[dict], pairs: list[str]) -> tuple[dict, str]:
    """Arm A minus arm B on each figure, paired by training seed, for each ``A-B`` of
    ``pairs``: the JSON part and the markdown table (points)."""
    from dlmkit.errors import ConfigError
    from dlmkit.experiments.transfer import paired

    out, lines = {}, ["| A − B (points) | " + " | ".join(PAIRED_FIGURES) + " |"]
    lines.append("|" + "---|" * (len(PAIRED_FIGURES) + 1))
    for pair in pairs:
        a, b = pair.split(":")
        diffs = {}
        for f in PAIRED_FIGURES:
            try:
                diffs[f] = paired(rows, a, b, f)
            except ConfigError:  # a figure one of the arms was not tested on
                continue
        out[f"{a}-{b}"] = diffs
        cells = []
        for f in PAIRED_FIGURES:
            if f not in diffs:
                cells.append("")
                continue
            m, lo, hi = diffs[f]
            cells.append(
                f"{100 * m:+.1f}" + ("" if lo is None else f" [{100 * lo:+.1f}, {100 * hi:+.1f}]")
            )
        lines.append(f"| {a} − {b} | " + " | ".join(cells) + " |")
    return out, "\n".join(lines) + "\n"


def write(out: Path, rows: Path, pairs: list[str] = ()) -> None:
    from dlmkit.experiments.transfer import read_rows, summarise

    read = read_rows(rows)
    summary, text = summarise(read), table(summarise(read))
    if pairs:
        summary["paired"], more = paired_table(read, pairs)
        text += "\nPaired by training seed, 95 % t intervals over the shared seeds:\n\n" + more
    (out / "summary.json").write_text(json.dumps(summary, indent=1) + "\n")
    (out / "table.md").write_text(text)
    print(text)


if __name__ == "__main__":
    main()
