"""``dlmkit render MAP -o episode.gif``: run the pusher env with a policy and write the episodes
as a GIF or an MP4."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any, NamedTuple

from ..choices import ROBOT_SIDES
from ..errors import CheckpointError, ConfigError
from . import HelpFormatter, build_dlm_of
from .map_options import add_map_arguments, load_map_from_args

if TYPE_CHECKING:
    from ..env_config import EnvConfig

__all__ = ["add_parser", "run", "load_policy", "load_trained"]

HELP = "run the pusher env on a map and write episodes as a GIF or MP4"
POLICIES = ("random", "push")


def add_parser(sub) -> argparse.ArgumentParser:
    p = sub.add_parser(
        "render",
        help=HELP,
        description=HELP.capitalize() + ". Needs the RL extra: pip install 'dlmkit[rl]'.",
        formatter_class=HelpFormatter,
        epilog="Example: dlmkit render examples/maps/warehouse.yaml --policy push --seed 3 "
        "-o push.gif",
    )
    add_map_arguments(p)
    p.add_argument(
        "--episodes",
        type=int,
        default=1,
        metavar="N",
        help="episodes, one after the other in the same file",
    )
    p.add_argument(
        "-o", "--output", default="episode.gif", metavar="FILE", help="output file, .gif or .mp4"
    )
    p.add_argument(
        "--policy",
        default="random",
        metavar="POLICY",
        help="random, push (a scripted pusher that knows the poses), or a trained policy: a "
        ".pt file written by dlmkit train (policy.pt, best_policy.pt, checkpoint.pt, or a "
        "copy under any name), loaded as it is, or a run directory (its policy.pt, else its "
        "last checkpoint.pt); the policy's env settings are used",
    )
    p.add_argument("--seed", type=int, default=0, help="seed of the first episode's reset")
    p.add_argument(
        "--max-steps",
        type=int,
        default=None,
        metavar="T",
        help="stop each episode after T steps (default: the env's limit, 1000)",
    )
    p.add_argument("--every", type=int, default=2, metavar="K", help="draw every K-th step")
    p.add_argument(
        "--size", type=int, default=360, metavar="PX", help="pixels along the map's longer side"
    )
    p.add_argument("--fps", type=float, default=None, help="frames per second (default: real time)")
    p.add_argument("--dlm", action="store_true", help="draw the map's DLM under the scene")
    p.add_argument(
        "--d-success",
        type=float,
        default=None,
        metavar="D",
        help="success radius in metres (default: the env's)",
    )
    p.add_argument(
        "--robot-side",
        choices=ROBOT_SIDES,
        default=None,
        help="robot start next to the object: any side or behind it (default: the run's, else any)",
    )
    p.add_argument("-q", "--quiet", action="store_true", help="no summary on stderr")
    return p


def _checkpoint(spec: str) -> Path:
    """The policy file or run directory named by ``--policy``."""
    path = Path(spec)
    if path.is_dir():
        return path
    if path.suffix != ".pt":
        raise ConfigError(
            f"--policy: {spec!r} is not one of {', '.join(POLICIES)}, a "
            "checkpoint file (.pt) or a run directory"
        )
    if not path.is_file():
        raise CheckpointError(
            f"--policy: checkpoint {spec!r} not found; check the path (e.g. runs/NAME/policy.pt)"
        )
    return path


class Trained(NamedTuple):
    """A trained policy as render uses it."""

    env_config: EnvConfig
    make_policy: Callable
    file: Path
    config: Any = None  # the run's DQNConfig: its maps


def load_trained(spec: str) -> Trained:
    """Env settings and the greedy policy factory of a trained policy: the ``.pt`` file named
    (read as it is, whatever its name), or a run directory's policy.

    Returns
    -------
    env_config : EnvConfig
        The settings of the run's envs (d_success, control_period, rewards, ...), so the
        policy acts in the env it learned.
    make_policy : callable
        ``make_policy(env)`` gives ``obs -> action`` (argmax of the Q-network); it raises
        CheckpointError for an env whose observation or actions the network does not fit.
    file : Path
        The file the policy was read from.
    config : DQNConfig
        The run's config (its map or maps).

    Raises
    ------
    CheckpointError
        If the checkpoint is missing or unreadable, or no trainer is installed.
    ConfigError
        If torch is not installed.
    """
    path = _checkpoint(spec)
    import importlib.util

    if importlib.util.find_spec("torch") is None:
        raise ConfigError("--policy: loading a checkpoint needs torch; pip install 'dlmkit[rl]'")
    try:
        from ..rl import greedy_policy
        from ..rl import load_policy as load_run
        from ..rl.checkpoint import policy_file
        from ..rl.on_map import check_fits
    except ImportError:
        raise CheckpointError(
            f"--policy: {spec!r}: this dlmkit has no trainer (dlmkit.rl) to "
            "read checkpoints with; use random or push"
        ) from None
    file = policy_file(path)  # the file named, or the run directory's policy
    config, q = load_run(file)  # raises CheckpointError itself

    def make_policy(env):
        check_fits(q, env, file)
        return greedy_policy(q)

    return Trained(config.env_config(), make_policy, file, config)


def load_policy(spec: str, env):
    """A policy ``obs -> action``: ``random``, ``push`` or a trained checkpoint.

    Raises
    ------
    CheckpointError, ConfigError
        As :func:`load_trained`.
    """
    from ..envs.render import push_policy, random_policy

    if spec == "random":
        return random_policy(env)
    if spec == "push":
        return push_policy(env)
    return load_trained(spec)[1](env)


def _note_map(config, m, path: str) -> None:
    """One line on stderr when the policy's run did not train on this map."""
    from ..rl.on_map import map_note, map_record

    note = map_note(map_record(config, m, {"map": path}))
    if note:
        print(f"render: {note}", file=sys.stderr)


def run(args) -> int:
    out = Path(args.output)
    if out.suffix.lower() not in (".gif", ".mp4"):
        raise ConfigError(f"--output: {args.output!r} must end in .gif or .mp4")
    for name in ("episodes", "every", "size"):
        if getattr(args, name) < 1:
            raise ConfigError(f"--{name}: must be at least 1, got {getattr(args, name)}")
    if args.max_steps is not None and args.max_steps < 1:
        raise ConfigError(f"--max-steps: must be at least 1, got {args.max_steps}")
    if args.fps is not None and not args.fps > 0:
        raise ConfigError(f"--fps: must be positive, got {args.fps}")
    if not out.resolve().parent.is_dir():
        raise ConfigError(f"output: directory of {args.output!r} does not exist; create it first")
    try:
        from ..envs.cache import ENV_PLANNER
        from ..envs.pusher import PusherEnv
        from ..envs.render import distinct_frames, record_episode, write_video
    except ImportError as e:
        raise ConfigError(
            f"render needs the RL extra ({e.name} is missing); pip install 'dlmkit[rl]'"
        ) from None
    from ..env_config import EnvConfig
    from ..envs.cache import ENV_PLANNER

    trained = None
    if args.policy not in POLICIES:  # a checkpoint: its env settings come with it
        trained = load_trained(args.policy)
    m = load_map_from_args(args)
    config = trained[0] if trained else EnvConfig()
    given = {"d_success": args.d_success, "robot_side": args.robot_side}
    config = config.replace(**{k: v for k, v in given.items() if v is not None})
    kwargs = {"render_mode": "rgb_array", "render_size": args.size}
    if args.dlm:
        dlm = build_dlm_of(args.map, m, wall_band=config.wall_band, planner=ENV_PLANNER)
        kwargs.update(dlm=dlm, render_background=dlm)
    env = PusherEnv(m, config=config, **kwargs)
    policy = trained[1](env) if trained else load_policy(args.policy, env)
    if trained:  # the policy fits the env: say where it came from, and a map it never met
        if not args.quiet:
            print(f"render: policy loaded from {trained.file}", file=sys.stderr)
        _note_map(trained.config, m, args.map)
    frames = []
    for k in range(args.episodes):
        ep_frames, info = record_episode(
            env, policy, seed=args.seed + k, every=args.every, max_steps=args.max_steps
        )
        frames += ep_frames
        if not args.quiet:
            print(
                f"episode {k + 1}: {'success' if info['is_success'] else 'no success'} after "
                f"{info['length']} steps, return {info['return']:.3f}, robot travelled "
                f"{info['robot_travel']:.2f} m, object {info['object_travel']:.2f} m",
                file=sys.stderr,
            )
    fps = args.fps if args.fps is not None else 1.0 / (config.control_period * args.every)
    write_video(frames, out, fps)
    if not args.quiet:
        print(
            f"wrote {out} ({len(distinct_frames(frames))} frames, "
            f"{out.stat().st_size / 1024:.0f} KiB)",
            file=sys.stderr,
        )
    return 0
