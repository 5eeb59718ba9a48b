"""What the pusher's sensing observation reads, as settings: how many range rays round the
object and the robot, the range that reads 1 and the look-ahead distances along the route.
Plain Python, so that the env config and the command line know the observation's size without
the raster code of :mod:`dlmkit.sensing`."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .errors import ConfigError

__all__ = ["SensingOptions", "check_distances"]


@dataclass(frozen=True)
class SensingOptions:
    """What :class:`MapSensing` reads; its feature count and bounds depend on nothing else.

    Attributes
    ----------
    object_rays, robot_rays : int
        Range rays round the object and the robot (0: none).
    max_range : float
        Gap (m) that reads 1.
    lookahead : tuple of float
        Distances (m) ahead along the object's route whose directions are read (empty: none).
    """

    object_rays: int = 8
    robot_rays: int = 8
    max_range: float = 1.5
    lookahead: tuple[float, ...] = (0.5, 1.5)

    def __post_init__(self):
        _check_rays(self.object_rays, "object_rays")
        _check_rays(self.robot_rays, "robot_rays")
        _check_range(self.max_range)
        object.__setattr__(self, "lookahead", check_distances(self.lookahead, empty=True))

    @property
    def size(self) -> int:
        """Number of features."""
        return self.object_rays + self.robot_rays + 2 * len(self.lookahead)

    def names(self) -> list[str]:
        """One name per feature, in order.

        Examples
        --------
        >>> SensingOptions(object_rays=2, robot_rays=0, lookahead=(0.5,)).names()
        ['object_gap_0', 'object_gap_1', 'ahead_0.5_cos', 'ahead_0.5_sin']
        """
        out = [f"object_gap_{k}" for k in range(self.object_rays)]
        out += [f"robot_gap_{k}" for k in range(self.robot_rays)]
        for d in self.lookahead:
            out += [f"ahead_{d:g}_cos", f"ahead_{d:g}_sin"]
        return out

    def bounds(self) -> tuple[list[float], list[float]]:
        """(low, high) of each feature, for a ``Box`` space.

        Examples
        --------
        >>> SensingOptions(object_rays=1, robot_rays=1, lookahead=(1.0,)).bounds()
        ([0.0, 0.0, -1.0, -1.0], [1.0, 1.0, 1.0, 1.0])
        """
        rays = self.object_rays + self.robot_rays
        return [0.0] * rays + [-1.0] * (2 * len(self.lookahead)), [1.0] * self.size


def check_distances(d, empty: bool = False) -> tuple[float, ...]:
    """``d`` as a tuple of increasing positive distances (m).

    Raises
    ------
    ConfigError
        If it is not one (or is empty, unless ``empty``).
    """
    try:
        out = tuple(float(v) for v in d)
    except (TypeError, ValueError):
        out = ()
        ok = False
    else:
        ok = all(math.isfinite(v) and v > 0 for v in out) and all(
            a < b for a, b in zip(out, out[1:], strict=False)
        )
    if not ok or (not out and not empty):
        raise ConfigError(
            f"sensing: lookahead must be increasing positive distances in metres, got {d!r}; "
            "try (0.5, 1.5)"
        )
    return out


def _check_rays(n, name: str, least: int = 0) -> None:
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < least:
        raise ConfigError(f"sensing: {name} must be an integer >= {least}, got {n!r}; try 8")


def _check_range(r) -> None:
    if isinstance(r, bool) or not isinstance(r, (int, float)) or not (math.isfinite(r) and r > 0):
        raise ConfigError(f"sensing: max_range must be a positive number of metres, got {r!r}")
