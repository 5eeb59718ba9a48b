"""``dlmkit plot RUN...``: reward and success curves of training runs (the paper's Fig. 6)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from . import HelpFormatter

__all__ = ["add_parser", "run"]

HELP = "plot reward and success curves of training runs as PNG"


def add_parser(sub) -> argparse.ArgumentParser:
    p = sub.add_parser(
        "plot",
        help=HELP,
        description=HELP.capitalize() + " (the style of the paper's Fig. 6).",
        formatter_class=HelpFormatter,
        epilog="Example: dlmkit plot runs/table4/tuned-* --group -o docs/img/curves.png",
    )
    p.add_argument("runs", nargs="+", metavar="RUN_DIR", help="run directories of dlmkit train")
    p.add_argument(
        "-o",
        "--output",
        metavar="PNG",
        help="output file (default: RUN_DIR/curves.png for one run, else curves.png)",
    )
    p.add_argument("--window", type=int, default=30, help="moving-average window (episodes)")
    p.add_argument(
        "--group",
        action="store_true",
        help="one curve per setting and curriculum: the mean over seeds, with the range shaded",
    )
    return p


def run(args: argparse.Namespace) -> int:
    from ..rl.plot import plot_runs

    out = (
        Path(args.output)
        if args.output
        else (Path(args.runs[0]) / "curves.png" if len(args.runs) == 1 else Path("curves.png"))
    )
    from ..errors import ConfigError

    if args.window < 1:
        raise ConfigError(f"--window: a number of episodes >= 1, got {args.window}")
    if out.suffix.lower() not in (".png", ".pdf", ".svg"):
        raise ConfigError(f"--output: {str(out)!r} must end in .png, .pdf or .svg")
    if not out.resolve().parent.is_dir():
        raise ConfigError(f"--output: directory of {str(out)!r} does not exist; create it first")
    plot_runs(args.runs, out, window=args.window, group=args.group)
    print(f"wrote {out}", file=sys.stderr)
    return 0
