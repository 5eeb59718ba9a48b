"""The map options of every command that reads a map (dlm, sample, render, train, eval, table4):
the map, and the goal, object and robot that a ROS map_server map lacks or that replace a
map's own. Defined here once: :func:`add_map_arguments` adds them to a command's parser,
:func:`map_changes` reads them back as the run config's fields, and :func:`load_map_from_args`
and :func:`load_run_map` load the map with the advice phrased for the command line."""

from __future__ import annotations

import argparse
import contextlib
import math
from collections.abc import Iterator
from typing import Any

from ..errors import ConfigError, MapError

__all__ = [
    "MAP_FIELDS",
    "add_map_arguments",
    "map_changes",
    "load_map_from_args",
    "load_run_map",
    "flag_advice",
]

#: The run config's fields (:class:`~dlmkit.rl.config.DQNConfig`) that these options set; the
#: config's own flags leave them out.
MAP_FIELDS = ("map", "goal", "object_size", "object_radius", "robot_radius")

#: The advice for each parameter of :func:`~dlmkit.maps.load_map` that a map error names.
_ADVICE = {"goal": "missing; add 'goal: [x, y]' to the file or pass --goal X Y"}

_BUILTIN = "or a built-in map: warehouse (the paper's) or room (4 x 3 m, for quick probes)"


def add_map_arguments(
    parser: argparse.ArgumentParser,
    *,
    positional: bool | None = True,
    map_help: str | None = None,
) -> None:
    """Add the map options to a command's parser.

    Parameters
    ----------
    parser : argparse.ArgumentParser
    positional : bool or None
        The map as the command's first argument ``MAP`` (dlm, sample, render), or as the option
        ``--map`` (train, table4, eval), which also takes a built-in map's name; None: no map
        argument, only the options for the maps a command names otherwise (cache).
    map_help : str, optional
        The help of ``--map`` (default: the map of the run, the warehouse when not given).
    """
    if positional is None:
        pass
    elif positional:
        parser.add_argument(
            "map", metavar="MAP", help="map file: dlmkit YAML or ROS map_server YAML"
        )
    else:
        parser.add_argument(
            "--map",
            metavar="MAP",
            help=map_help
            or f"map YAML (dlmkit or ROS map_server), {_BUILTIN}; default: the warehouse",
        )
    g = parser.add_argument_group(
        "map options (supply what a ROS map lacks, or replace the map's own)"
    )
    g.add_argument("--goal", type=float, nargs=2, metavar=("X", "Y"), help="goal position (m)")
    g.add_argument(
        "--object-size",
        type=float,
        nargs=2,
        metavar=("L", "W"),
        help="rectangular object footprint, length and width (m)",
    )
    g.add_argument("--object-radius", type=float, metavar="R", help="disc object footprint (m)")
    g.add_argument("--robot-radius", type=float, metavar="R", help="robot disc radius (m)")


def map_changes(args: argparse.Namespace) -> dict[str, Any]:
    """The map options given on the command line, as run config fields (:data:`MAP_FIELDS`).

    Raises
    ------
    ConfigError
        For both ``--object-size`` and ``--object-radius``, or a size that is not a positive
        finite number, or a goal that is not finite.
    """
    out: dict[str, Any] = {}
    if getattr(args, "object_size", None) and getattr(args, "object_radius", None):
        raise ConfigError("--object-size, --object-radius: give one of them, not both")
    for name in MAP_FIELDS:
        value = getattr(args, name, None)
        if value is None:
            continue
        if name != "map":
            numbers = value if isinstance(value, list) else [value]
            flag = "--" + name.replace("_", "-")
            if not all(math.isfinite(v) for v in numbers):
                raise ConfigError(f"{flag}: must be finite numbers, got {value}")
            if name != "goal" and min(numbers) <= 0:
                raise ConfigError(f"{flag}: must be positive (m), got {value}")
            value = tuple(value) if isinstance(value, list) else value
        out[name] = value
    return out


@contextlib.contextmanager
def flag_advice() -> Iterator[None]:
    """Re-raise a map error that names a parameter of :func:`~dlmkit.maps.load_map` (a ROS
    map's missing goal) with the flag that supplies it."""
    try:
        yield
    except MapError as e:
        if e.parameter not in _ADVICE:
            raise
        raise MapError(_ADVICE[e.parameter], source=e.source, field=e.field) from None


def load_map_from_args(args: argparse.Namespace):
    """The :class:`~dlmkit.maps.Map` of a command's ``MAP`` with its map options applied.

    Raises
    ------
    MapError, ConfigError
        One line each, naming the file and the field or the flag.
    """
    from ..maps import load_map, map_overrides

    changes = map_changes(args)
    path = changes.pop("map")
    with flag_advice():
        return load_map(path, **map_overrides(**changes))


def load_run_map(config: Any):
    """The map of a run config (:func:`dlmkit.rl.starts.load_task_map`), loaded before a
    command starts its work so that a bad map gives its one line first."""
    from ..rl.starts import load_task_map

    with flag_advice():
        return load_task_map(config)
