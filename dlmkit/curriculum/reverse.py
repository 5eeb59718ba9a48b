"""A reverse curriculum: starts that grow outward from the goal along the path length.

Reverse Curriculum Generation (Florensa et al. 2017) begins at the goal and moves the starts
out as they become solvable: a start is *good* while its success rate lies in [R_min, R_max]
(0.1 and 0.9), new starts are drawn next to good ones, and a share of old starts is replayed so
that the near ones are not forgotten. Here "next to" is along the DDLM, the object's path
length to the goal: its bins are opened one at a time, from the goal outward, and the outermost
open bin (the frontier) opens the next one as soon as its success rate reaches R_min.

Unlike :class:`~dlmkit.curriculum.GoodStartsCurriculum`, which also draws any bin of the map
with a uniform share, this one never draws beyond its frontier.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from ..errors import CheckpointError, ConfigError
from .base import Band, check_fraction
from .binned import BinnedCurriculum, check_min_trials

__all__ = ["ReverseCurriculum"]


class ReverseCurriculum(BinnedCurriculum):
    """Train on the open bins nearest the goal; open the next bin out once the frontier is
    solvable.

    Bins 0 … F are open (bin 0 touches the goal); F is the frontier and starts at 0. After each
    outcome in the frontier bin, if it holds at least ``min_trials`` outcomes and their rate is
    at least ``r_min``, bin F + 1 opens. The frontier never moves back. Each episode is drawn

    - with probability ``replay`` (once F > 0), uniformly from the bins behind the frontier,
      0 … F - 1: the replay of old starts;
    - otherwise uniformly from the open bins not yet mastered (rate >= ``r_max`` with at least
      ``min_trials`` outcomes), the frontier always among them.

    Parameters
    ----------
    bins : int
        Number of equal bins of [0, 1] of the layer: how fine the growth steps are.
    r_min, r_max : float
        The frontier opens the next bin at a rate >= r_min; an open bin at >= r_max is
        mastered and left to the replay (Florensa et al.: 0.1 and 0.9).
    window : int
        Outcomes kept per bin.
    min_trials : int
        Outcomes a bin needs before its rate is trusted.
    replay : float
        Share of episodes drawn from the bins behind the frontier (Florensa et al. mix old
        starts into every batch of new ones so that they are not forgotten).
    layer, mode : str
        The layer the growth follows: the DDLM (path length), in bins of equal area.
    epsilon : (float, float)
        ε decays linearly from the first to the second value over ``epsilon_episodes``.
    epsilon_episodes : int
    max_episodes : int or None
        Training budget; without one, training ends when every bin is mastered.
    seed : int or None
        Seed of the curriculum's own ``numpy.random.Generator``.

    Examples
    --------
    >>> rc = ReverseCurriculum(bins=4, min_trials=2, window=4, seed=0)
    >>> rc.band(), rc.stage
    ((0.0, 0.25), 0)
    >>> rc.update(False); rc.update(True)  # 1/2 >= r_min: bin 1 opens
    >>> rc.stage, rc.open_bins()
    (1, [0, 1])
    """

    def __init__(
        self,
        *,
        bins: int = 10,
        r_min: float = 0.1,
        r_max: float = 0.9,
        window: int = 20,
        min_trials: int = 5,
        replay: float = 0.3,
        layer: str = "ddlm",
        mode: str = "quantile",
        epsilon: tuple[float, float] = (1.0, 0.1),
        epsilon_episodes: int = 500,
        max_episodes: int | None = None,
        seed: int | None = None,
    ):
        super().__init__(bins, window, layer, mode, epsilon, epsilon_episodes, max_episodes, seed)
        self.r_min = check_fraction(r_min, "r_min")
        self.r_max = check_fraction(r_max, "r_max")
        if not self.r_min < self.r_max:
            raise ConfigError(f"r_min, r_max: need r_min < r_max, got {r_min}, {r_max}")
        self.min_trials = check_min_trials(min_trials, self.window)
        self.replay = check_fraction(replay, "replay")
        self._bin_windows()
        self._frontier = 0

    # -- what the bins say ------------------------------------------------------------------

    def rates(self) -> np.ndarray:
        """ndarray of shape (bins,): windowed success rate per bin, NaN while untrusted."""
        return self._rates(self.min_trials)

    def open_bins(self) -> list[int]:
        """The bins training may draw from: 0 … frontier."""
        return list(range(self._frontier + 1))

    def _mastered(self) -> np.ndarray:
        # NaN >= r_max is False: an untried bin is never mastered
        return self.rates() >= self.r_max

    # -- protocol ---------------------------------------------------------------------------

    @property
    def stage(self) -> int:
        """The frontier: the outermost open bin."""
        return self._frontier

    @property
    def done(self) -> bool:
        return super().done or bool(self._mastered().all())

    def band(self) -> Band:
        f = self._frontier
        # two draws every time, so that the stream does not depend on which branch is taken
        u, v = self._rng.random(2)
        if f > 0 and u < self.replay:
            b = int(v * f)
        else:
            mastered = self._mastered()
            active = [b for b in range(f + 1) if not mastered[b]] or self.open_bins()
            b = active[int(v * len(active))]
        self._last = b
        return self.bin_band(b)

    def update(self, success: bool, band: Band | None = None) -> None:
        b = self._key(band)
        if b > self._frontier:
            raise ConfigError(
                f"update: bin {b} {self.bin_band(b)} is beyond the frontier (bin "
                f"{self._frontier}); report only episodes started in bands this curriculum gave"
            )
        self._record(b, success)
        rate = self.rates()[self._frontier]
        if self._frontier < self.bins - 1 and rate >= self.r_min:  # NaN: not yet trusted
            self._frontier += 1

    # -- state ------------------------------------------------------------------------------

    def config(self) -> dict[str, Any]:
        return {
            "bins": self.bins,
            "r_min": self.r_min,
            "r_max": self.r_max,
            "window": self.window,
            "min_trials": self.min_trials,
            "replay": self.replay,
            **super().config(),
        }

    def state_dict(self) -> dict[str, Any]:
        return self._pack(frontier=self._frontier, outcomes=self._saved_windows())

    def load_state_dict(self, state: Mapping[str, Any]) -> None:
        s = self._unpack(state)
        windows = self._loaded_bin_windows(s["outcomes"])
        frontier = int(s["frontier"])
        if not 0 <= frontier < self.bins:
            raise CheckpointError(
                f"curriculum state: frontier {frontier} saved, outside the {self.bins} bins"
            )
        self._resume(s, windows)
        self._frontier = frontier

    def __repr__(self) -> str:
        return (
            f"ReverseCurriculum(bins={self.bins}, frontier={self._frontier}, "
            f"episode={self.episode})"
        )
