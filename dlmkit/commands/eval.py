"""``dlmkit eval RUN``: the paper's test of a trained policy (objects started anywhere)."""

from __future__ import annotations

import argparse
import json
import sys

from . import HelpFormatter
from .map_options import MAP_FIELDS, add_map_arguments, flag_advice, map_changes

__all__ = ["add_parser", "run"]

HELP = (
    "test a trained policy: successes / total with a 95%% interval, travelled distances, the "
    "object's SPL"
)


def add_parser(sub) -> argparse.ArgumentParser:
    p = sub.add_parser(
        "eval",
        help=HELP,
        description="Test a trained policy: successes / total with a 95% interval, travelled "
        "distances, and the object's SPL (success x shortest / max(shortest, travelled), the "
        "shortest being the DLM path length of the object's start; mean with a 95% t "
        "interval). Writes eval.json into each run directory (eval-on-MAP.json for a test with "
        "map options: on another map, or with another goal, object or robot); a test on a map "
        "the run did not train on says so in one line on stderr.",
        formatter_class=HelpFormatter,
        epilog="Example: dlmkit eval runs/pp1-s0 runs/nc-s0 --episodes 200 --json",
    )
    p.add_argument("runs", nargs="+", metavar="RUN_DIR", help="run directories of dlmkit train")
    p.add_argument("--episodes", type=int, default=200, help="test episodes (paper: 200)")
    p.add_argument(
        "--seed",
        type=int,
        default=12345,
        help="seed of the test starts (the same for every run tested with it)",
    )
    p.add_argument(
        "--band",
        type=float,
        nargs=2,
        default=[0.0, 1.0],
        metavar=("LOW", "HIGH"),
        help="band of the total DLM to start in; 0 1 is anywhere (the paper's test)",
    )
    p.add_argument(
        "--random",
        action="store_true",
        help="test a uniformly random policy with the run's env settings (baseline)",
    )
    p.add_argument(
        "--scripted",
        action="store_true",
        help="test a scripted pusher that reads the poses and knows no obstacles (what the "
        "physics allows without learning)",
    )
    p.add_argument(
        "--field",
        action="store_true",
        help="test a field-following pusher: the scripted pusher aimed 1 m ahead along the "
        "object's shortest path round the obstacles (a reference that knows the map, without "
        "learning)",
    )
    p.add_argument(
        "--epsilon", type=float, default=0.0, help="share of random actions in the test (0: greedy)"
    )
    p.add_argument(
        "--best",
        action="store_true",
        help="test best_policy.pt (the best greedy test during training, runs "
        "with --eval-every) instead of the final policy",
    )
    p.add_argument("--json", action="store_true", help="print one JSON object per run")
    add_map_arguments(
        p,
        positional=False,
        map_help="test on this map instead of the run's own: a map YAML (dlmkit or ROS "
        "map_server), or a built-in map: warehouse or room",
    )
    return p


def run(args: argparse.Namespace) -> int:
    from ..errors import ConfigError
    from ..rl.evaluation import evaluate
    from ..rl.on_map import map_note

    if args.episodes < 1:
        raise ConfigError(f"--episodes: must be >= 1, got {args.episodes}")
    if not 0 <= args.epsilon <= 1:
        raise ConfigError(f"--epsilon: a share of random actions in [0, 1], got {args.epsilon:g}")
    baselines = [f"--{k}" for k in ("random", "scripted", "field") if getattr(args, k)]
    if len(baselines) > 1:
        raise ConfigError(f"{' and '.join(baselines)}: choose one baseline")
    on_map = map_changes(args)
    if "map" in on_map:  # another map: its own goal, object and robot unless given here
        on_map = {**dict.fromkeys(MAP_FIELDS), **on_map}
    for path in args.runs:
        with flag_advice():  # a test map without a goal: the flag that gives one
            res = evaluate(
                path,
                episodes=args.episodes,
                seed=args.seed,
                band=tuple(args.band),
                random_policy=args.random,
                scripted_policy=args.scripted,
                field_policy=args.field,
                epsilon=args.epsilon,
                policy="best" if args.best else "final",
                map_changes=on_map,
            )
        note = None if baselines else map_note(res["test_map"])  # a baseline learnt nothing
        if note:
            print(f"{path}: {note}", file=sys.stderr, flush=True)
        print(json.dumps(res) if args.json else _line(path, res))
        sys.stdout.flush()
    return 0


def _line(path: str, res: dict) -> str:
    """The printed result of one run's test."""
    spl = ""
    if res.get("spl") is not None:
        ci = res["spl_ci"]
        shown = f" [95% {ci[0]:.3f}, {ci[1]:.3f}]" if ci else ""
        spl = f"; object SPL {res['spl']:.3f}{shown}"
    return (
        f"{path} ({res['policy']} policy): {res['successes']}/{res['total']} = "
        f"{res['success_rate']:.3f} [95% {res['ci_low']:.3f}, {res['ci_high']:.3f}]{spl}; "
        f"mean travel robot {res['robot_travel']:.2f} m, object {res['object_travel']:.2f} m"
    )
