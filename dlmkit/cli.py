"""The ``dlmkit`` command line. Each sub-command lives in ``dlmkit.commands.<name>`` with
``add_parser(subparsers)`` and ``run(args) -> int``; this module only dispatches and turns
dlmkit's errors into one line on stderr and exit code 2."""

from __future__ import annotations

import argparse
import importlib
import importlib.util
import shlex
import sys
from collections.abc import Sequence

from . import __version__
from .commands.advice import run_flag_advice
from .errors import DlmkitError

__all__ = ["main", "build_parser"]

#: Sub-commands in the order ``dlmkit --help`` lists them.
COMMANDS = ("dlm", "sample", "render", "train", "eval", "plot", "table4", "maps", "cache")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="dlmkit",
        description="Difficulty level maps (DLMs) and automatic curricula for robots that push "
        "objects to a goal.",
        epilog="Run 'dlmkit COMMAND --help' for the options of a command.",
    )
    parser.add_argument("--version", action="version", version=f"dlmkit {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for name in COMMANDS:
        if importlib.util.find_spec(f"dlmkit.commands.{name}") is None:
            continue
        module = importlib.import_module(f"dlmkit.commands.{name}")
        p = module.add_parser(sub)
        p.set_defaults(_run=module.run)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        with run_flag_advice():  # the library's advice about a run directory, as flags
            return int(args._run(args) or 0)
    except DlmkitError as e:
        print(f"dlmkit {args.command}: error: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        run_dir = shlex.quote(str(getattr(args, "resume", None) or getattr(args, "out", None)))
        kept = {
            "train": f"; the last checkpoint is kept: dlmkit train --resume {run_dir} goes on",
            "table4": "; finished runs are kept: the same command goes on with the rest",
        }
        print(f"dlmkit {args.command}: interrupted{kept.get(args.command, '')}", file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
