"""Bar chart of the transfer table: success per family of held-out maps and on each named map,
one bar per arm (mean over its seeds, with the 95 % interval where it has several) and the
no-learning references, with each named map's specialist marked.

    python results/generalist/figure.py results/generalist/transfer.json \
        -o results/generalist/transfer.png [--arms dr-geo mlrn-geo field ...]
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

#: Specialists: tuned NC with the path-length field trained on that map alone, mean test
#: success over seeds (docs/experiments.md: the warehouse 5 seeds, the hall 8). An arm of the
#: summary tested on named maps only (no held-out figures) is a specialist too.
SPECIALISTS = {"warehouse": 0.89, "hall": 0.819}


def main(argv=None) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("summary", type=Path)
    p.add_argument("-o", "--output", type=Path, required=True)
    p.add_argument("--arms", nargs="+", metavar="ARM", help="arms drawn, in order (default: all)")
    args = p.parse_args(argv)
    every = json.loads(args.summary.read_text())["arms"]
    unknown = sorted(set(args.arms or ()) - set(every))
    if unknown:
        p.error(f"--arms: no arm {', '.join(unknown)} in {args.summary}")
    drawn = args.arms or list(every)
    arms = {k: every[k] for k in drawn if "generated" in every[k]["figures"]}
    if not arms:
        p.error("no arm drawn was tested on the held-out maps")
    specialists = dict(SPECIALISTS)
    for a in every.values():
        if "generated" not in a["figures"]:
            specialists.update({k: v[0] for k, v in a["figures"].items() if k != "generated_maps"})
    first = next(iter(arms.values()))["figures"]
    fams = sorted(k for k in first if k.startswith("family:"))
    cols = ["generated", "worst_10", *fams, "warehouse", "hall", "depot"]
    labels = [c.replace("family:", "").replace("_", " ") for c in cols]
    fig, ax = plt.subplots(figsize=(11, 4))
    width = 0.8 / len(arms)
    for k, (name, a) in enumerate(arms.items()):
        f = a["figures"]
        xs = [i + (k - (len(arms) - 1) / 2) * width for i in range(len(cols))]
        ms = [f[c][0] if c in f else 0 for c in cols]
        err = [
            [
                m - f[c][1] if c in f and f[c][1] is not None else 0
                for m, c in zip(ms, cols, strict=True)
            ],
            [
                f[c][2] - m if c in f and f[c][2] is not None else 0
                for m, c in zip(ms, cols, strict=True)
            ],
        ]
        colour = plt.cm.tab20(k % 20)  # more arms than the default cycle's 10 colours
        ax.bar(
            xs, ms, width, yerr=err, capsize=2, color=colour, label=f"{name} ({len(a['seeds'])})"
        )
    for name, rate in specialists.items():
        i = cols.index(name)
        ax.plot([i - 0.45, i + 0.45], [rate, rate], "k--", lw=1)
    ax.set_xticks(range(len(cols)), labels, rotation=20)
    ax.set_ylim(0, 1)
    ax.set_ylabel("test success, zero-shot")
    ax.legend(fontsize=8, ncol=3, loc="lower left")
    ax.set_title("Held-out maps and named maps (dashed: the map's own specialist)")
    fig.tight_layout()
    fig.savefig(args.output, dpi=120)


if __name__ == "__main__":
    main()
