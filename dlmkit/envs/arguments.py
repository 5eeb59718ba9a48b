"""The pusher env's constructor arguments checked, each bad one with one clear error."""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from ..choices import CONTACT_BODIES, OBSERVATIONS, ROBOT_SIDES
from ..errors import ConfigError
from .placement import OBJECT_STARTS

__all__ = ["check_arguments", "RENDER_MODES"]

RENDER_MODES = ("rgb_array",)


def check_arguments(a: Mapping[str, Any]) -> None:
    """One clear error for each bad constructor argument of :class:`PusherEnv` (the reward's own
    arguments are checked by :class:`~dlmkit.envs.rewards.Reward`)."""
    if a["render_mode"] is not None and a["render_mode"] not in RENDER_MODES:
        raise ConfigError(
            f"render_mode: {a['render_mode']!r} is not supported; use None or 'rgb_array'"
        )
    for name in ("control_period", "d_success", "linear_speed", "angular_speed"):
        v = a[name]
        if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
            raise ConfigError(f"{name}: must be a positive number, got {v!r}")
    for name in ("max_steps", "stall_steps"):
        v = a[name]
        if (v is not None or name == "max_steps") and (
            isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < 1
        ):
            raise ConfigError(f"{name}: must be a positive integer, got {v!r}")
    for name, choices in (
        ("observation", tuple(OBSERVATIONS)),
        ("contact_bodies", CONTACT_BODIES),
        ("object_start", OBJECT_STARTS),
        ("robot_side", ROBOT_SIDES),
    ):
        if a[name] not in choices:
            raise ConfigError(f"{name}: {a[name]!r} is not one of {', '.join(choices)}")
    w = a["wall_band"]
    if not (isinstance(w, (int, float)) and math.isfinite(w) and w >= 0):
        raise ConfigError(f"wall_band: must be a number >= 0, got {w!r}")
