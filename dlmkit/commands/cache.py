"""``dlmkit cache``: where the DLM cache is, what it holds, filling it ahead of a run, and
emptying it."""

from __future__ import annotations

import argparse
import os
import sys
import time

from . import HelpFormatter
from .map_options import add_map_arguments, flag_advice, map_changes

__all__ = ["add_parser", "run"]

HELP = "show, fill or clear the cache of built DLMs"


def add_parser(sub) -> argparse.ArgumentParser:
    from ..dlm_options import DlmOptions
    from ..rl.settings import SETTINGS

    tuned = SETTINGS["tuned"]["wall_band"]
    p = sub.add_parser(
        "cache",
        help=HELP,
        description=HELP.capitalize() + ". Entries are kept per map content and DLM options, "
        "in $DLMKIT_CACHE if set, else the platform's user cache folder (~/.cache/dlmkit on "
        "Linux).",
        formatter_class=HelpFormatter,
        epilog="Examples: dlmkit cache --build all:200@1000 --jobs 2 (the DLMs of a run's "
        "1000 generated maps, before `dlmkit train --maps all:200@1000`);  dlmkit cache --clear",
    )
    g = p.add_mutually_exclusive_group()
    g.add_argument("--info", action="store_true", help="where the cache is and its size (default)")
    g.add_argument(
        "--build",
        nargs="+",
        metavar="SPEC",
        help="make these maps (train's --maps specs: files, folders, globs, family specs) and "
        "keep their DLMs, as a run on them would",
    )
    g.add_argument("--clear", action="store_true", help="delete every entry")
    p.add_argument("--jobs", type=int, default=os.cpu_count() or 1, help="processes for --build")
    p.add_argument(
        "--wall-band",
        type=float,
        default=tuned,
        help=f"the run's wall band (m), for --build: {tuned:g} in the tuned setting, "
        f"{DlmOptions.wall_band:g} in paper",
    )
    add_map_arguments(p, positional=None)
    return p


def run(args: argparse.Namespace) -> int:
    from ..cache import DlmCache

    cache = DlmCache()
    if args.clear:
        n = cache.clear()
        print(f"deleted {n} files from {cache.root}")
        return 0
    if args.build:
        return _build(args, cache)
    info = cache.info()
    print(f"{info.root}: {info.disk_entries} DLMs, {info.disk_bytes / 2**20:.1f} MiB")
    return 0


def _build(args: argparse.Namespace, cache) -> int:
    from ..errors import ConfigError
    from ..many_maps import build_dlms, resolve_maps
    from ..maps import map_overrides

    if args.jobs < 1:
        raise ConfigError(f"--jobs: must be at least 1, got {args.jobs}")
    changes = map_changes(args)
    changes.pop("map", None)
    overrides = map_overrides(**changes)
    with flag_advice():  # a ROS map without a goal: the flag that gives one
        refs = resolve_maps(args.build, overrides)
    before, t = cache.info().disk_entries, time.perf_counter()
    step = max(len(refs) // 10, 1)

    def report(done: int, total: int) -> None:
        if done % step == 0 or done == total:
            print(f"cache: {done}/{total} maps", file=sys.stderr, flush=True)

    n = build_dlms(
        refs,
        wall_band=args.wall_band,
        overrides=overrides,
        jobs=args.jobs,
        root=cache.root,
        report=report,
    )
    info = cache.info()
    print(
        f"{info.root}: {len(refs)} maps ready, {info.disk_entries - before} DLMs built, "
        f"{time.perf_counter() - t:.1f} s on {n} process{'es' if n > 1 else ''}"
    )
    return 0
