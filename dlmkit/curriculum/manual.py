"""Fixed schedules: the paper's manual curricula (§VII-B, eq. 12, Tables 3 and 4) and no
curriculum at all.
"""

from __future__ import annotations

import bisect
import math
from collections.abc import Callable, Mapping, Sequence
from itertools import accumulate
from typing import Any

from ..errors import ConfigError
from .base import (
    Band,
    CurriculumBase,
    check_choice,
    check_int,
    linear_epsilon,
    pack_state,
    unpack_state,
)

__all__ = ["PARTITIONS", "partition_bounds", "ManualCurriculum", "NoCurriculum", "FixedBand"]

#: Eq. (12): region boundaries f(n / N_max) for n = 0 … N_max.
PARTITIONS: dict[str, Callable[[float], float]] = {
    "uniform": lambda t: t,
    "convex": lambda t: t * t,
    "concave": math.sqrt,
}


def partition_bounds(partition: str, regions: int) -> list[float]:
    """The N_max + 1 boundaries f(n / N_max) of a partition of [0, 1] (eq. 12).

    Examples
    --------
    >>> [round(b, 4) for b in partition_bounds("convex", 4)]
    [0.0, 0.0625, 0.25, 0.5625, 1.0]
    """
    f = PARTITIONS[check_choice(partition, tuple(PARTITIONS), "partition")]
    return [f(n / regions) for n in range(regions + 1)]


class ManualCurriculum(CurriculumBase):
    """Stage n runs ``lengths[n]`` episodes in the band [f(n/N), f((n+1)/N)), N = len(lengths).

    Parameters
    ----------
    lengths : sequence of int
        Episodes per stage, e.g. (300, 700); their number is N_max.
    partition : {"uniform", "convex", "concave"}
        f of eq. (12): identity, square, square root.
    layer, mode : str
        How the sampler reads the bands; the paper's manual curricula use the Euclidean distance
        ratio by value.
    epsilon : (float, float)
        Linear ε decay from the first to the second value.
    epsilon_period : int or None
        The ε decay restarts every ``epsilon_period`` episodes; None (default) restarts it at
        the start of each stage, as ADE does per unit.
    episodes : int or None
        The training budget; None (default) is the schedule's length, ``sum(lengths)``. A
        longer budget keeps the last band after the schedule ends.

    Examples
    --------
    >>> c = ManualCurriculum((1, 3), "concave")
    >>> bands = []
    >>> while not c.done:
    ...     bands.append(tuple(round(b, 2) for b in c.band()))
    ...     c.update(True)
    >>> bands
    [(0.0, 0.71), (0.71, 1.0), (0.71, 1.0), (0.71, 1.0)]
    """

    def __init__(
        self,
        lengths: Sequence[int],
        partition: str = "uniform",
        *,
        layer: str = "euclidean",
        mode: str = "value",
        epsilon: tuple[float, float] = (1.0, 0.1),
        epsilon_period: int | None = None,
        episodes: int | None = None,
    ):
        if isinstance(lengths, (str, bytes)) or not isinstance(lengths, Sequence) or not lengths:
            raise ConfigError(
                f"lengths: expected a non-empty list of episode counts, got {lengths!r}"
            )
        self.lengths = tuple(check_int(n, f"lengths[{i}]") for i, n in enumerate(lengths))
        self.partition = check_choice(partition, tuple(PARTITIONS), "partition")
        self.epsilon_period = (
            None if epsilon_period is None else check_int(epsilon_period, "epsilon_period")
        )
        self.bounds = tuple(partition_bounds(self.partition, len(self.lengths)))
        self._starts = (0, *accumulate(self.lengths))  # first episode of each stage, then total
        budget = self._starts[-1] if episodes is None else check_int(episodes, "episodes")
        super().__init__(layer, mode, epsilon, budget)

    @property
    def total(self) -> int:
        """Episodes in the whole schedule."""
        return self._starts[-1]

    @property
    def stage(self) -> int:
        return min(bisect.bisect_right(self._starts, self._episode) - 1, len(self.lengths) - 1)

    def band(self) -> Band:
        # After the schedule ends the last band is kept, so that envs still running in a vector
        # env get a sensible start.
        n = self.stage
        return self.bounds[n], self.bounds[n + 1]

    def update(self, success: bool, band: Band | None = None) -> None:
        self._episode += 1

    def exploration(self) -> float:
        if self.epsilon_period is None:
            n = self.stage
            return linear_epsilon(self._episode - self._starts[n], self.lengths[n], *self.epsilon)
        return linear_epsilon(
            self._episode % self.epsilon_period, self.epsilon_period, *self.epsilon
        )

    def config(self) -> dict[str, Any]:
        return {
            "lengths": list(self.lengths),
            "partition": self.partition,
            "layer": self.layer,
            "mode": self.mode,
            "epsilon": list(self.epsilon),
            "epsilon_period": self.epsilon_period,
            "episodes": self.max_episodes,
        }

    def state_dict(self) -> dict[str, Any]:
        return pack_state(type(self).__name__, self.config(), episode=self._episode)

    def load_state_dict(self, state: Mapping[str, Any]) -> None:
        self._episode = int(unpack_state(state, type(self).__name__, self.config())["episode"])

    def __repr__(self) -> str:
        return (
            f"ManualCurriculum({list(self.lengths)}, {self.partition!r}, layer={self.layer!r},"
            f" stage={self.stage}, episode={self.episode})"
        )


class NoCurriculum(ManualCurriculum):
    """The whole map for every episode (the paper's NC): one band [0, 1].

    Parameters
    ----------
    episodes : int
        Length of training (paper: 1000).
    epsilon_period : int or None
        Period of the ε decay; None decays once over all ``episodes``.

    Examples
    --------
    >>> nc = NoCurriculum(episodes=3)
    >>> nc.band(), nc.done
    ((0.0, 1.0), False)
    """

    def __init__(
        self,
        episodes: int = 1000,
        *,
        layer: str = "total",
        mode: str = "value",
        epsilon: tuple[float, float] = (1.0, 0.1),
        epsilon_period: int | None = None,
    ):
        super().__init__(
            (check_int(episodes, "episodes"),),
            "uniform",
            layer=layer,
            mode=mode,
            epsilon=epsilon,
            epsilon_period=epsilon_period,
        )

    def config(self) -> dict[str, Any]:
        cfg = super().config()
        del cfg["lengths"], cfg["partition"]
        return cfg

    def __repr__(self) -> str:
        return f"{type(self).__name__}(episodes={self.total}, episode={self.episode})"


class FixedBand(NoCurriculum):
    """Every episode in one band of a layer (for easy settings, probes and tests).

    Examples
    --------
    >>> c = FixedBand((0.0, 0.2), episodes=2)
    >>> c.band(), c.done
    ((0.0, 0.2), False)
    """

    def __init__(self, band: tuple[float, float], episodes: int = 1000, **options: Any):
        lo, hi = (float(b) for b in band)
        if not 0 <= lo < hi <= 1:
            raise ConfigError(f"band: need 0 <= low < high <= 1, got {band!r}")
        super().__init__(episodes, **options)
        self._band = (lo, hi)

    def band(self) -> Band:
        return self._band

    def config(self) -> dict[str, Any]:
        return {**super().config(), "band": list(self._band)}
