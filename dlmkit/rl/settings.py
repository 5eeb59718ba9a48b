"""The named settings of the DQN trainer (``paper``, ``tuned``) and the command-line options
built from :class:`~dlmkit.rl.config.DQNConfig`'s fields."""

from __future__ import annotations

import argparse
import dataclasses
from collections.abc import Sequence
from typing import Any

from ..env_config import GROUPS
from ..errors import ConfigError
from ..spec import add_flags
from .config import DQNConfig

__all__ = [
    "SETTINGS",
    "TUNED_DEVIATIONS",
    "setting",
    "add_config_arguments",
    "config_from_args",
    "config_changes",
]

#: Every way ``tuned`` departs from ``paper``: field, value, and why, in a line; the
#: measurements behind each are in docs/train.md ("The tuned setting").
TUNED_DEVIATIONS: tuple[tuple[str, Any, str], ...] = (
    (
        "control_period",
        1.0,
        "DQN learns the warehouse at 1 s per action and hardly at 0.1-0.5 s per action",
    ),
    (
        "max_steps",
        100,
        "100 s per episode at 1 s per action: the time of the paper's 1000 steps at 0.1 s",
    ),
    (
        "stall_steps",
        20,
        "ends episodes pinned to a wall, which otherwise fill the replay (untested alone)",
    ),
    (
        "contact_mode",
        "add",
        "a penalty that replaces the shaping hides the progress made along a wall (untested alone)",
    ),
    ("contact_penalty", 0.05, "-0.01 was too weak to stop wall pinning (untested alone)"),
    ("robot_side", "behind", "learning appeared only with the robot starting behind the pallet"),
    ("gamma", 0.95, "0.999 and 0.99 over-estimated Q and the greedy test collapsed; 0.95 held it"),
    ("target_unit", "updates", "K = 20 episodes gave only ~15 target refreshes per run"),
    (
        "target_period",
        5000,
        "a copy every 5000 updates (~100 episodes) tested best of 500, 2500, 5000 and soft updates",
    ),
    ("double_dqn", True, "removes most of the Q over-estimation at the same returns"),
    ("lr", 0.0001, "1e-4 tested 57/100 against 12/100 at 1e-3 (room, one seed)"),
    (
        "loss",
        "huber",
        "SB3's default; bounds the gradient of large early TD errors (untested alone)",
    ),
    ("grad_clip", 10.0, "SB3's default max_grad_norm (untested alone)"),
    (
        "wall_band",
        0.3,
        "starts nearer a wall than the robot's diameter failed half the time: no room behind",
    ),
    (
        "n_step",
        3,
        "3-step returns learned twice as fast as one-step returns at ~100 episodes per target copy",
    ),
    (
        "epsilon_fraction",
        0.5,
        "epsilon at its end value after half of each unit tested 0.74 against 0.64",
    ),
    (
        "reward",
        "geodesic",
        "path-length shaping: hall 0.39 -> 0.82, warehouse NC 0.80 -> 0.89 (with the observation)",
    ),
    (
        "observation",
        "geodesic",
        "path length and direction tell the two sides of a wall apart (measured with the reward)",
    ),
    (
        "epsilon_source",
        "curriculum",
        "every preset restarts epsilon per unit or stage, so NC and PP1 explore alike",
    ),
)

#: The named settings: field values on top of the :class:`DQNConfig` defaults.
SETTINGS: dict[str, dict[str, Any]] = {
    "paper": {},
    "tuned": {name: value for name, value, _ in TUNED_DEVIATIONS},
}


def setting(name: str = "tuned", **overrides: Any) -> DQNConfig:
    """The named setting (``tuned`` when none is named: the one that learns in minutes; ``paper``
    is the paper's values literally), with some fields changed.

    Raises
    ------
    ConfigError
        For an unknown setting or field.
    """
    if name not in SETTINGS:
        raise ConfigError(f"setting: unknown {name!r}; choose one of {', '.join(SETTINGS)}")
    base = DQNConfig(setting=name)
    return base.replace(**{**SETTINGS[name], **overrides})


# -- command line -------------------------------------------------------------------------------


def add_config_arguments(
    parser: argparse.ArgumentParser, skip: Sequence[str] = ("setting",), *, grid: bool = False
) -> None:
    """One ``--field-name`` option per :meth:`DQNConfig.flat_fields` entry (default: unset, so
    that the named setting's value holds), the env's in a group per part of the env. With
    ``grid``, a number or name field takes several values (``--reward euclidean geodesic``): a
    sweep runs each of them."""

    def shown(f: dataclasses.Field) -> str:
        default = SETTINGS["paper"].get(f.name, f.default)
        tuned = SETTINGS["tuned"].get(f.name, default)
        if default is None and tuned is None:  # unset in both: the help says what that means
            return "unset"
        return f"paper {default!r}" + (f", tuned {tuned!r}" if tuned != default else "")

    wanted = [f for name, f in DQNConfig.flat_fields().items() if name not in skip]
    for group in (None, *GROUPS):
        title = "DQN settings" if group is None else f"env settings: {group}"
        part = [f for f in wanted if f.metadata["group"] == group]
        if part:
            box = parser.add_argument_group(f"{title} (default: the chosen --setting's value)")
            add_flags(box, part, dest="cfg_", shown=shown, nargs_all=grid)


def config_changes(args: argparse.Namespace) -> dict[str, Any]:
    """The ``--field`` options that were given on the command line."""
    return {k[4:]: v for k, v in vars(args).items() if k.startswith("cfg_") and v is not None}


def config_from_args(args: argparse.Namespace, base: DQNConfig | None = None) -> DQNConfig:
    """The config given by ``--setting`` (or ``base``) and the ``--field`` options that were set."""
    changes = config_changes(args)
    if base is None:
        return setting(getattr(args, "setting", "tuned") or "tuned", **changes)
    return base.replace(**changes)
