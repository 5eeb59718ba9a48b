"""A curriculum beyond the paper: "good starts" over DLM bins, with no stage lengths to choose.

Reverse Curriculum Generation (Florensa et al. 2017) trains from starts whose success rate is
strictly between 0.1 and 0.9: those still teach something. Here the starts are bins of a DLM
layer (by default equal-area quantile bins of the total DLM), each with a window of its recent
outcomes. Every episode picks, with a uniform exploration share, any bin; otherwise one of the
"good" bins or the frontier (the easiest bin not yet mastered), so learning starts near the goal
and spreads outwards at the pace the agent sets. The number of bins is only a resolution of the
difficulty axis, not a schedule: no N_unit, no region count, no episode lengths.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from ..errors import ConfigError
from .base import Band, check_fraction
from .binned import BinnedCurriculum, check_min_trials

__all__ = ["GoodStartsCurriculum"]


class GoodStartsCurriculum(BinnedCurriculum):
    """Sample difficulty bins whose success rate is neither ≈ 0 nor ≈ 1.

    Parameters
    ----------
    bins : int
        Number of equal bins of [0, 1]; a resolution, not a schedule (10 is plenty).
    low, high : float
        A bin is *good* while its windowed success rate r satisfies low < r < high, *mastered*
        when r >= high (Florensa et al.: 0.1 and 0.9).
    window : int
        Outcomes kept per bin.
    min_trials : int
        Outcomes a bin needs before its rate is trusted.
    explore : float
        Share of episodes drawn from a uniformly random bin (ALP-GMM uses 0.2); it keeps
        unknown bins discovered and mastered ones rehearsed.
    layer, mode : str
        How the sampler reads the bins; quantile bins hold equal numbers of start cells.
    epsilon : (float, float)
        ε decays linearly from the first to the second value over ``epsilon_episodes``.
    epsilon_episodes : int
    max_episodes : int or None
        Training budget; without one, training ends when every bin is mastered.
    seed : int, sequence of int, or None
        Seed of the curriculum's own ``numpy.random.Generator``; None draws fresh entropy
        (a run that is to be remade needs one).

    Examples
    --------
    >>> gs = GoodStartsCurriculum(bins=4, explore=0.0, min_trials=2, window=2, seed=0)
    >>> gs.band()  # nothing known yet: the frontier is the easiest bin
    (0.0, 0.25)
    >>> gs.update(True); gs.update(True)
    >>> gs.stage, gs.band()  # bin 0 mastered: the frontier moves on
    (1, (0.25, 0.5))
    """

    def __init__(
        self,
        *,
        bins: int = 10,
        low: float = 0.1,
        high: float = 0.9,
        window: int = 20,
        min_trials: int = 5,
        explore: float = 0.2,
        layer: str = "total",
        mode: str = "quantile",
        epsilon: tuple[float, float] = (1.0, 0.1),
        epsilon_episodes: int = 500,
        max_episodes: int | None = None,
        seed: int | Sequence[int] | None = None,
    ):
        super().__init__(bins, window, layer, mode, epsilon, epsilon_episodes, max_episodes, seed)
        self.low = check_fraction(low, "low")
        self.high = check_fraction(high, "high")
        if not self.low < self.high:
            raise ConfigError(f"low, high: need low < high, got {low}, {high}")
        self.min_trials = check_min_trials(min_trials, self.window)
        self.explore = check_fraction(explore, "explore")
        self._bin_windows()

    # -- what the bins say ------------------------------------------------------------------

    def rates(self) -> np.ndarray:
        """ndarray of shape (bins,): windowed success rate per bin, NaN while untrusted."""
        return self._rates(self.min_trials)

    def _mastered(self) -> np.ndarray:
        # NaN >= high is False: an unknown bin is never mastered
        return self.rates() >= self.high

    def good(self) -> np.ndarray:
        """ndarray of shape (bins,), bool: low < rate < high."""
        r = self.rates()
        return (r > self.low) & (r < self.high)

    # -- protocol ---------------------------------------------------------------------------

    @property
    def stage(self) -> int:
        """The frontier: the number of leading (easiest) bins that are mastered."""
        m = self._mastered()
        return int(np.argmin(m)) if not m.all() else self.bins

    @property
    def done(self) -> bool:
        return super().done or bool(self._mastered().all())

    def band(self) -> Band:
        candidates = np.flatnonzero(self.good())
        frontier = self.stage
        if frontier < self.bins:
            candidates = np.union1d(candidates, [frontier])
        if candidates.size == 0:  # everything mastered: rehearse anywhere
            candidates = np.arange(self.bins)
        if self._rng.random() < self.explore:
            b = int(self._rng.integers(self.bins))
        else:
            b = int(candidates[self._rng.integers(candidates.size)])
        self._last = b
        return self.bin_band(b)

    # -- state ------------------------------------------------------------------------------

    def config(self) -> dict[str, Any]:
        return {
            "bins": self.bins,
            "low": self.low,
            "high": self.high,
            "window": self.window,
            "min_trials": self.min_trials,
            "explore": self.explore,
            **super().config(),
        }

    def state_dict(self) -> dict[str, Any]:
        return self._pack(outcomes=self._saved_windows())

    def load_state_dict(self, state: Mapping[str, Any]) -> None:
        s = self._unpack(state)
        self._resume(s, self._loaded_bin_windows(s["outcomes"]))

    def __repr__(self) -> str:
        return f"GoodStartsCurriculum(bins={self.bins}, stage={self.stage}, episode={self.episode})"
